"""granular.run_study's result (issue 27): a read-only mapping of scene name -> scene result, with a
KeyError that lists the scenes, a short repr, and a log that names no directory gone after the call."""

import re
from collections.abc import Mapping
from pathlib import Path

import pytest

import granular

STUDY = {
    "study": "q",
    "N": 64,
    "fidelity": "closed_form",
    "scenes": {"ease": None, "steepen": None},
}


@pytest.fixture(scope="module")
def ran():
    lines: list[str] = []
    result = granular.run_study(STUDY, log=lines.append)
    return result, lines


def test_the_result_is_a_mapping_of_its_scenes(ran):
    result, _ = ran
    names = list(result.study.scenes)
    assert isinstance(result, Mapping)
    assert list(result) == names and len(result) == len(names) and set(result.keys()) == set(names)
    assert "erosion" in result and "erosoin" not in result and 0 not in result
    assert dict(result) == dict(result.scenes)
    assert result["erosion"].sobol.sizes["parameter"] > 0  # the documented use
    for name, scene in result.items():
        assert scene is result[name] and scene.ensemble.sizes["sample"] > 0


def test_the_result_is_read_only(ran):
    result, _ = ran
    with pytest.raises(TypeError):
        result["x"] = result["erosion"]
    with pytest.raises(TypeError):
        result.scenes["x"] = result["erosion"]
    with pytest.raises(AttributeError):
        result.holds = False


@pytest.mark.parametrize(("key", "nearest"), [("erosoin", "erosion"), ("Deposition", "deposition"), (0, None)])
def test_an_unknown_scene_names_the_scenes_and_the_nearest(ran, key, nearest):
    result, _ = ran
    with pytest.raises(KeyError) as err:
        result[key]
    message = str(err.value)
    assert all(name in message for name in result), message
    assert repr(key) in message and not message.startswith(("'", '"'))
    assert (f"did you mean {nearest!r}" in message) == (nearest is not None), message


def test_the_repr_is_a_few_lines_naming_the_scenes(ran):
    result, _ = ran
    text = repr(result)
    lines = text.splitlines()
    assert len(lines) <= len(result) + 3 and len(text) < 200 * len(lines), text
    assert f"N = {result.study.N}" in text and "files not kept" in text
    for name in result:
        (row,) = [line for line in lines if line.lstrip().startswith(repr(name))]
        assert f"{result[name].samples.sizes['sample']} samples" in row, row
    assert len(repr(result["erosion"])) < 300 and str(result) == text


def _paths(lines):
    return [Path(m) for line in lines for m in re.findall(r"(\S+\.(?:nc|txt|png))", line)]


def test_the_log_names_no_directory_that_is_gone(ran):
    _, lines = ran
    paths = _paths(lines)
    assert paths, lines
    assert all(not p.is_absolute() for p in paths), [p for p in paths if p.is_absolute()]
    assert any("temporary directory" in line for line in lines)


def test_kept_files_are_named_where_they_are(tmp_path):
    lines: list[str] = []
    result = granular.run_study({**STUDY, "scenes": {**STUDY["scenes"], "deposition": None}}, tmp_path / "kept",
                                log=lines.append)  # fmt: skip
    paths = _paths(lines)
    assert paths and all(p.exists() and (tmp_path / "kept") in p.parents for p in paths), lines
    assert f"files in {tmp_path / 'kept'}" in repr(result) and list(result) == ["erosion"]
