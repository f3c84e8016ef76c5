"""granular.run_study's study loading: the merge Snakemake applies to --configfile, and the names."""

import copy

import pytest
import yaml
from snakemake.utils import update_config

from granular import study
from granular.pipeline import run

CASES = [
    {"N": 2048},
    {"study": "x", "parameters": {"xi": {"distribution": "constant", "value": 0.0, "lower": None, "upper": None}}},
    {"study": "y", "scenes": {"ease": None, "erosion": {"kind": "from_rest", "phi0": None, "phi1": 28.85}}},
    {"study": "z", "sobol": {"R": 8}, "separation": {"threshold": 0.02}, "parameters": None},
]


@pytest.mark.parametrize("given", CASES)
def test_the_merge_is_snakemakes(given):
    default = study.default_study().config()
    expected = copy.deepcopy(default)
    update_config(expected, copy.deepcopy(given))
    assert run.merge_onto(default, given) == expected


def test_a_study_file_is_merged_and_named_after_itself(tmp_path):
    path = tmp_path / "wide.slopes.yaml"
    path.write_text(yaml.safe_dump({"N": 256, "scenes": {"ease": None}}))
    s = run.load_study(path)
    assert s.name == "wide.slopes" and s.N == 256 and "ease" not in s.scenes and "steepen" in s.scenes
    assert s == study.resolve_config({**run.merge_onto(study.default_study().config(), {"N": 256}),
                                      "study": "wide.slopes", "scenes": {k: v for k, v in
                                      study.default_study().config()["scenes"].items() if k != "ease"}})  # fmt: skip


def test_the_default_study_runs_with_no_argument():
    assert run.load_study() == study.default_study() == run.load_study({})


@pytest.mark.parametrize(
    ("source", "message"),
    [
        ({"N": 256}, "a study given as a dict must set its name"),
        ({"study": "q", "N": 1000}, "N = 1000 is not a power of two"),
        ({"study": "q", "parameters": {"S": {"distribution": "normal", "lower": 1, "upper": 2}}}, "did you mean"),
    ],
)
def test_a_bad_study_is_refused_before_anything_runs(source, message, tmp_path):
    with pytest.raises(study.ConfigError, match=message):
        run.run_study(source, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_study_file_that_is_not_a_mapping_or_missing_is_refused(tmp_path):
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(study.ConfigError, match="holds a list, not a mapping"):
        run.load_study(tmp_path / "list.yaml")
    with pytest.raises(study.ConfigError, match="No such file"):
        run.load_study(tmp_path / "missing.yaml")


def test_figures_need_a_directory_to_go_into():
    with pytest.raises(ValueError, match="figures=True needs out"):
        run.run_study({"study": "q", "N": 64}, figures=True)
