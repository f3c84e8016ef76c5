"""The accuracy-on-demand benchmark (benchmarks/adaptive.py) at tiny sizes: its pieces against exact Sobol'
indices of functions whose indices are known, its reference reproduced by independent seeds, and a whole
run's records and files. No timings asserted."""

import csv
import json

import numpy as np
import pytest

from benchmarks import adaptive
from granular import study as st
from granular.study.distributions import transform

pytest.importorskip("openturns")  # the bench extra, which the test extra pulls in


@pytest.fixture(scope="module")
def erosion():
    return adaptive.box()


def _known_box(erosion):
    """The erosion box's parameters and dummy, with functions of the unit cube whose indices are exact:
    y1 = u0 + 2 u1 (additive: S1 = ST = 1/5, 4/5) and y2 = u0 u2 (S1 = 3/7 each, ST = 4/7 each)."""

    def evaluate(U):
        return {"additive": U[:, 0] + 2 * U[:, 1], "product": U[:, 0] * U[:, 2]}

    exact = {"S1": np.zeros((2, 5)), "ST": np.zeros((2, 5))}
    for k in ("S1", "ST"):
        exact[k][0, :2] = (0.2, 0.8)
        exact[k][1, [0, 2]] = 3 / 7 if k == "S1" else 4 / 7
    return adaptive.Box(erosion.names, erosion.specs, ("additive", "product"), evaluate), exact


def test_the_openturns_points_are_the_box_mapped_from_the_unit_cube(erosion):
    import openturns as ot

    ot.RandomGenerator.SetSeed(3)
    X = np.array(adaptive.ot_distribution(erosion).getSample(4000))
    U = adaptive.unit_rows(erosion, X)
    assert U.shape == (4000, len(erosion.names)) and np.all(U[:, -1] == 0.5)
    assert np.all((U >= 0) & (U <= 1))
    # uniform on the unit cube: each column's mean 1/2 within 5 standard errors (1 / sqrt(12 n))
    assert np.all(np.abs(U[:, :-1].mean(axis=0) - 0.5) < 5 / np.sqrt(12 * 4000))
    for j, spec in enumerate(erosion.specs):
        np.testing.assert_allclose(transform(spec, U[:, j]), X[:, j], rtol=1e-12)
    assert {s["distribution"] for s in erosion.specs} == {"uniform", "loguniform"}


def test_a_distribution_openturns_is_not_given_is_refused(erosion):
    specs = (*erosion.specs[:-1], {"distribution": "truncnormal", "lower": 0.5, "upper": 0.6, "mean": 0.55, "sd": 1})
    bx = adaptive.Box(erosion.names, specs, erosion.outputs, erosion.evaluate)
    with pytest.raises(ValueError, match="parameter e: distribution 'truncnormal'"):
        adaptive.ot_distribution(bx)


@pytest.mark.parametrize("tool", [adaptive.openturns_run, adaptive.granular_run])
def test_each_tool_reaches_the_half_width_and_holds_the_exact_indices(erosion, tool):
    bx, exact = _known_box(erosion)
    run = tool(bx, 0.05, 1, N_max=2**16)
    assert run.stop == "target" and run.S1.shape == run.ST.shape == (2, 5)
    P = len(bx.specs)
    if tool is adaptive.openturns_run:
        # it stops when every interval of every output is short enough, and evaluates whole batches
        assert max(run.S1_conf.max(), run.ST_conf.max()) <= 0.05
        assert run.runs % (adaptive.EXPERIMENT_SIZE * (P + 2)) == 0 and run.runs >= run.N * (P + 2)
    else:
        assert run.runs == run.N * (P + 3)  # one design of blocks of D + 2 (the dummy a column) for both outputs
    for k in ("S1", "ST"):
        # an honest 95 % interval misses by three of its half-widths (5.9 sigma) essentially never
        assert np.all(np.abs(getattr(run, k) - exact[k]) <= 3 * getattr(run, f"{k}_conf") + 1e-12), k
    s = adaptive.score(run, exact)
    assert s["intervals"] == 20 and s["covered"] >= 15
    assert s["error"] == pytest.approx(max(np.abs(getattr(run, k) - exact[k]).max() for k in ("S1", "ST")))


def test_the_reference_is_reproduced_by_independent_seeds(erosion):
    bx, exact = _known_box(erosion)
    ref = adaptive.reference(bx, 2**10, seeds=(11, 12))
    assert max(np.abs(ref[k] - exact[k]).max() for k in ("S1", "ST")) <= 3 * ref["error"]
    # the real box: two references from four other seeds agree within a few of their own errors
    a = adaptive.reference(erosion, 2**12, seeds=(21, 22))
    b = adaptive.reference(erosion, 2**12, seeds=(23, 24))
    assert a["S1"].shape == (2, 5) and 0 < a["error"] < 0.05
    assert max(np.abs(a[k] - b[k]).max() for k in ("S1", "ST")) <= 3 * max(a["error"], b["error"])


def test_a_whole_tiny_run_records_every_run_and_writes_its_table(tmp_path):
    lines = []
    results = adaptive.run(
        (0.05,), seeds=2, ot_seeds={0.05: 1}, uncorrected_seeds=1, reference_N=2**10, N_max=2**14, log=lines.append
    )
    records = results["records"]
    methods = [(r["method"], r["seed"]) for r in records]
    assert methods == [("granular", 0), ("openturns", 0), ("granular_uncorrected", 0), ("granular", 1)]
    assert len(lines) == 3 and results["outputs"] == ["t_e_over_t_flow", "t_flow"]
    # the same seed's designs are nested: without the correction the run stops at the first look that
    # reaches the target, with it at that look or a later one
    assert records[2]["N"] <= records[0]["N"] and records[2]["runs"] == records[2]["N"] * 8
    rows = results["summary"]
    assert [(r["method"], r["seeds"]) for r in rows] == [("granular", 2), ("openturns", 1), ("granular_uncorrected", 1)]
    g = [r for r in records if r["method"] == "granular"]
    assert rows[0]["runs_median"] == pytest.approx(np.median([r["runs"] for r in g]))
    assert rows[0]["coverage"] == sum(r["covered"] for r in g) / sum(r["intervals"] for r in g)
    text = adaptive.table(rows, results["reference"])
    assert text.count("\n| 0.05 |") == 3 and "2^10" in text
    adaptive.write(results, tmp_path)
    assert json.loads((tmp_path / "adaptive_benchmark.json").read_text())["summary"] == rows
    with open(tmp_path / "adaptive_benchmark.csv") as f:
        assert len(list(csv.DictReader(f))) == len(records)
    assert st.DUMMY not in results["parameters"]
