"""The benchmark: each entry's value is what its own measurements say (no timing thresholds), the JSON
holds the run, the rule's step measures in process only and the command line adds the study's wall time."""

import json
import math

import pytest

from granular import accuracy
from granular.accuracy import __main__ as cli
from granular.accuracy import benchmark as bench
from granular.accuracy import steps

KEYS = (
    "reduced_samples_per_s",
    "full_samples_per_s",
    "single_simulation_s",
    "naive_full_samples_per_s",
    "scipy_alternatives",
    "speedup_full_vs_naive",
    "default_study_s",
)


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """One quick run of ``python -m granular.accuracy`` (no study): the dict it returns and the JSON it wrote."""
    out = tmp_path_factory.mktemp("benchmark") / "benchmark.json"
    res = cli.main(["--quick", "--cap", "0.2", "--out", str(out)])
    return res, json.loads(out.read_text())


def test_the_json_is_the_run(measured):
    res, data = measured
    assert data == json.loads(json.dumps(bench._finite(res), default=bench._json_default))
    assert [k for k in data if k in KEYS] == list(KEYS)
    for key in KEYS:
        assert {"value", "rel_error_t_flow", "note"} <= set(data[key]), key
    assert data["box"] == accuracy.default_box() and data["targets"] == bench.TARGETS


def test_throughputs_are_samples_over_their_cpu_time(measured):
    _, data = measured
    red = data["reduced_samples_per_s"]
    assert red["n_samples"] == 10_000  # --quick
    for d in red["per_scene"].values():
        assert d["seconds"] > 0 and d["samples_per_s"] == pytest.approx(red["n_samples"] / d["seconds"], rel=1e-12)
    assert red["value"] == min(d["samples_per_s"] for d in red["per_scene"].values())  # the slower scene
    assert red["rel_error_t_flow"] == max(d["rel_error_t_flow"] for d in red["per_scene"].values())
    assert 0 < red["rel_error_t_flow"] < 1e-5  # the reduced model ignores the off-manifold transient only
    full = data["full_samples_per_s"]
    assert set(full["per_scene"]) == {"erosion", "deposition", "from_rest"}
    for d in full["per_scene"].values():
        assert d["samples_per_s"] == pytest.approx(full["n_samples"] / d["seconds"], rel=1e-12)
        assert d["rtol"] in bench.CANDIDATE_RTOLS and d["rel_error_t_flow"] <= bench.FULL_ACCURACY
    assert full["value"] == full["per_scene"]["erosion"]["samples_per_s"]
    assert full["rtol"] == full["per_scene"]["erosion"]["rtol"]


def test_single_simulation_is_accurate(measured):
    _, data = measured
    s = data["single_simulation_s"]
    assert s["value"] > 0 and s["kernel_s"] > 0 and s["n_steps"] > 10
    assert s["rel_error_t_flow"] < 1e-6 and s["err_q"] < 1e-6  # rtol 1e-8 against the independent reference


def test_naive_baseline_is_capped_and_its_pace_extrapolated(measured):
    _, data = measured
    naive = data["naive_full_samples_per_s"]
    assert naive["time_cap_s"] == 0.2
    ls = naive["per_method"]["LSODA"]
    assert ls["capped"] and 0 < ls["fraction_of_t_flow_reached"] < 0.5
    assert ls["estimated_s_per_sample"] == pytest.approx(ls["cpu_time_s"] * ls["t_flow_needed"] / ls["t_reached"])
    assert naive["value"] == pytest.approx(1.0 / ls["estimated_s_per_sample"], rel=1e-12)
    assert naive["rel_error_t_flow"] is None  # it reaches no t_flow
    speedup = data["speedup_full_vs_naive"]
    assert speedup["value"] == pytest.approx(data["full_samples_per_s"]["value"] / naive["value"], rel=1e-12)


def test_default_study_is_measured_only_when_asked(measured, capsys):
    res, data = measured
    assert data["default_study_s"] == bench.not_measured("not measured in this run: pass --with-study")
    table = bench.table(res)
    assert table.splitlines()[0].startswith("quantity") and "default_study_s" in table
    reduced_row = next(line for line in table.splitlines() if line.startswith("reduced_samples_per_s"))
    assert f"{data['reduced_samples_per_s']['value']:.3g}" in reduced_row


def test_the_rule_measures_in_process_only(tmp_path, monkeypatch):
    """steps.benchmark (rule accuracy_benchmark) runs the measurements and leaves the study's wall time to the CLI."""
    canned = json.loads(json.dumps({"reduced_samples_per_s": {"value": 1.0}}))
    calls = []
    monkeypatch.setattr(bench, "run", lambda cap, quick: calls.append((cap, quick)) or {**canned, "default_study_s": 0})
    monkeypatch.setattr(bench, "table", lambda res: "line one\nline two")
    monkeypatch.setattr(cli, "time_default_study", lambda root: pytest.fail("the rule timed the study"))
    lines = []
    out = tmp_path / "benchmark.json"
    res = steps.benchmark(str(out), cap=0.5, log=lines.append)
    assert calls == [(0.5, False)]
    assert res["default_study_s"]["value"] is None and "--with-study" in res["default_study_s"]["note"]
    assert json.loads(out.read_text()) == res
    assert lines == ["line one", "line two", f"benchmark -> {out}"]


def test_the_command_line_times_the_study_when_asked(tmp_path, monkeypatch, capsys):
    timed = {"value": 12.5, "rel_error_t_flow": None, "note": "timed"}
    monkeypatch.setattr(bench, "run", lambda cap, quick: {"default_study_s": bench.not_measured("x"), "after": 1})
    monkeypatch.setattr(bench, "table", lambda res: "table")
    monkeypatch.setattr(cli, "time_default_study", lambda root: timed)
    res = cli.main(["--with-study", "--out", str(tmp_path / "b.json")])
    assert res == {"default_study_s": timed, "after": 1}  # in the run's place
    assert json.loads((tmp_path / "b.json").read_text()) == res


def test_no_snakefile_no_study_time(tmp_path):
    assert cli.time_default_study(tmp_path) == bench.not_measured(f"no Snakefile at {tmp_path}")


def test_json_writes_inf_and_nan_as_null(tmp_path):
    path = bench.write_json({"a": math.inf, "b": [math.nan, 1.0], "c": {"d": -math.inf}}, tmp_path / "x.json")
    assert json.loads(path.read_text()) == {"a": None, "b": [None, 1.0], "c": {"d": None}}
