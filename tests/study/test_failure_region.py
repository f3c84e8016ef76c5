"""Where the claim fails: the failure indicator's Sobol' indices and the PRIM boxes, on synthetic failing
sets with known answers (run through the study's separation check, on the study's own design) and on the
ease scene at the paper's values, against the root of t_d / t_flow = threshold found by brentq."""

from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml
from scipy.optimize import brentq

import granular
from granular import io, study
from granular.study import prim

ROOT = Path(__file__).resolve().parents[2]
STEP = {"kind": "step", "phi0": 28.0, "phi1": 27.0}
# c_hat uniform, S lognormal (thin tails, which the failure never depends on), Z uniform
PARAMETERS = {
    "c_hat": {"distribution": "uniform", "lower": 0.25, "upper": 1.0},
    "S": {"distribution": "lognormal", "median": 1.0e9, "sigma": 1.2, "lower": 1.0e7, "upper": 1.0e11},
    "Z": {"distribution": "uniform", "lower": 4.0, "upper": 6.0},
}


def config(N=1024, scenes=None, parameters=PARAMETERS, **changes):
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    cfg.update(N=N, shards=1, fidelity="reduced", scenes=scenes or {"step": STEP}, parameters=parameters, **changes)
    return study.resolve_config(cfg)


def synthetic(cfg, failing):
    """The separation check of scene ``step`` on an ensemble whose t_d / t_flow exceeds the threshold
    exactly where ``failing(samples)`` is true (0.02 against 0.001, threshold 0.01)."""
    samples = study.sample(cfg, "step")
    fails = np.asarray(failing(samples), dtype=bool)
    n = samples.sizes["sample"]
    ens = xr.Dataset(
        {
            "t_d": ("sample", np.where(fails, 0.02, 0.001), {"units": "1"}),
            "t_flow": ("sample", np.ones(n), {"units": "1"}),
            "valid": ("sample", np.ones(n, dtype=bool)),
            "status": ("sample", np.zeros(n, dtype=np.int8), granular.cf.attrs("status")),
        },
        coords={"sample": samples["sample"].values},
    )
    return samples, fails, study.separation(cfg, "step", samples, ens)


def boxes(sep):
    """The boxes found: (lower, upper) by input (NaN: no bound on that side), coverage, density."""
    found = np.flatnonzero(sep["box_found"].values)
    names = list(sep["parameter"].values)
    return [
        (
            {n: (float(sep["box_lower"][i, j]), float(sep["box_upper"][i, j])) for j, n in enumerate(names)},
            float(sep["box_coverage"][i]),
            float(sep["box_density"][i]),
        )
        for i in found
    ]


def restricted(bounds):
    return {n for n, (lo, hi) in bounds.items() if np.isfinite(lo) or np.isfinite(hi)}


@pytest.mark.parametrize("second_order", [False, True])
def test_one_deciding_input_beside_a_thin_tailed_irrelevant_one(second_order):
    cfg = config(second_order=second_order)
    samples, fails, sep = synthetic(cfg, lambda s: s["c_hat"].values > 0.7)
    assert not bool(sep["claim_holds"])
    st = sep["failure_ST"].to_series()
    assert st["c_hat"] > 0.9 and st["S"] == 0.0 and st["Z"] == 0.0  # the indicator ignores S and Z exactly
    assert list(sep["parameter"].values[sep["failure_ST_above_noise"].values]) == ["c_hat"]
    (bounds, cov, dens), *more = boxes(sep)
    assert not more and restricted(bounds) == {"c_hat"}
    lo = bounds["c_hat"][0]
    c = samples["c_hat"].values
    assert lo == c[c > 0.7].min() and np.isnan(bounds["c_hat"][1])  # the first failing value, no upper bound
    assert cov == 1.0 and dens == 1.0
    verdict = sep.attrs["verdict"]
    assert f"fails where c_hat > {lo:.4g} (the box holds 100 % of the failures; 100 % of its samples fail)" in verdict
    assert "failure decided by c_hat (ST " in verdict and "S (" not in verdict and "S in" not in verdict
    # the old bounding box of the failing samples: S's failing samples span less than 0.9 of its samples' span
    # by chance of its thin tails, which is what named S before; the box does not
    s_span = float(np.ptp(samples["S"].values))
    ex = sep["exceed_max"].sel(parameter="S") - sep["exceed_min"].sel(parameter="S")
    assert float(ex) <= s_span


def test_a_failure_needing_two_inputs_jointly_restricts_both():
    cfg = config()
    _, fails, sep = synthetic(cfg, lambda s: (s["c_hat"].values > 0.6) & (s["Z"].values < 4.8))
    (bounds, cov, dens), *more = boxes(sep)
    assert restricted(bounds) == {"c_hat", "Z"}
    assert dens >= 0.9 and cov >= 0.9
    assert bounds["c_hat"][0] == pytest.approx(0.6, abs=0.01) and bounds["Z"][1] == pytest.approx(4.8, abs=0.02)
    assert " and " in sep.attrs["verdict"].split("fails where ")[1].split("(the box")[0]


def test_a_failing_set_in_two_parts_gives_two_boxes():
    cfg = config()
    _, fails, sep = synthetic(cfg, lambda s: (s["c_hat"].values < 0.4) | (s["c_hat"].values > 0.85))
    found = boxes(sep)
    assert len(found) == 2
    assert all(restricted(b) == {"c_hat"} for b, _, _ in found)
    assert sum(cov for _, cov, _ in found) == pytest.approx(1.0) and all(d >= 0.9 for _, _, d in found)
    sides = sorted((b["c_hat"] for b, _, _ in found), key=lambda lohi: np.nan_to_num(lohi[0], nan=-1))
    assert np.isnan(sides[0][0]) and sides[0][1] == pytest.approx(0.4, abs=0.01)  # c_hat < 0.4
    assert sides[1][0] == pytest.approx(0.85, abs=0.01) and np.isnan(sides[1][1])  # c_hat > 0.85
    assert ") or where c_hat" in sep.attrs["verdict"]


def test_a_failure_without_structure_has_no_simple_region():
    """Failures scattered at random over the box: the indicator depends on every input through the noise,
    and no box of them is mostly failing; the verdict says so instead of naming a box."""
    cfg = config(N=256)
    rng = np.random.default_rng(3)
    # a hash of each row's inputs: a function of the inputs (so the design's structure holds), no region
    _, _, sep = synthetic(
        cfg, lambda s: np.isin(np.round(s["c_hat"].values * 1e6).astype(np.int64) % 7, rng.permutation(7)[:2])
    )
    assert not bool(sep["box_useful"].any())
    assert "the failure has no simple region" in sep.attrs["verdict"]


def test_the_trajectory_is_kept_and_the_file_is_written(tmp_path, cf_check):
    cfg = config(N=256)
    _, fails, sep = synthetic(cfg, lambda s: s["c_hat"].values > 0.7)
    cov = sep["trajectory_coverage"].isel(box=0).dropna("peel").values
    dens = sep["trajectory_density"].isel(box=0).dropna("peel").values
    assert cov[0] == 1.0 and dens[0] == pytest.approx(fails.mean())  # the whole box first
    assert np.all(np.diff(cov) <= 0) and cov.size > 2  # peeling only ever loses failures
    path = io.write_netcdf(sep, tmp_path / "separation.nc", provenance=study.provenance(cfg, "step"))
    cf_check(path)
    back = io.read_netcdf(path)
    np.testing.assert_array_equal(back["box_upper"].values, sep["box_upper"].values)


def test_prim_finds_each_case_on_plain_arrays():
    """The PRIM core alone on uniform samples, every input open to peeling: the irrelevant input's
    restrictions fail the quasi-p test or are never peeled."""
    rng = np.random.default_rng(0)
    x = rng.random((8000, 3))
    x[:, 1] = np.clip(rng.normal(0.5, 0.05, 8000), 0, 1)  # thin-tailed, irrelevant
    (one,) = prim.find_boxes(x, x[:, 0] < 0.3)
    assert list(one.restricted) == [True, False, False] and one.upper[0] == x[x[:, 0] < 0.3, 0].max()
    (joint,) = prim.find_boxes(x, (x[:, 0] > 0.7) & (x[:, 2] > 0.6))
    assert list(joint.restricted) == [True, False, True] and joint.density == 1.0 and joint.coverage == 1.0
    two = prim.find_boxes(x, (x[:, 0] < 0.2) | (x[:, 0] > 0.8))
    assert len(two) == 2 and sum(b.coverage for b in two) == 1.0


def test_quasi_p_is_the_binomial_tail():
    """EMA's quasi-p-value is scipy's one-sided binomial test; here through the incomplete beta function."""
    from scipy.stats import binomtest

    rng = np.random.default_rng(1)
    x = rng.random((500, 2))
    y = (x[:, 0] < 0.5) & (rng.random(500) < 0.8)
    lo, hi = np.array([-np.inf, 0.2]), np.array([0.5, np.inf])
    p = prim.quasi_p(x, y, lo, hi)
    for j in (0, 1):
        l2, h2 = lo.copy(), hi.copy()
        l2[j], h2[j] = -np.inf, np.inf
        n_j, f_j = prim.stats(x, y, l2, h2)
        n, f = prim.stats(x, y, lo, hi)
        assert p[j] == pytest.approx(binomtest(f, n, f_j / n_j, alternative="greater").pvalue, rel=1e-9)


@pytest.mark.parametrize(("wave_speed", "frontier"), [("isothermal", 23.690), ("isentropic", 22.89)])
def test_ease_at_the_paper_values_ends_at_the_analytic_frontier(wave_speed, frontier):
    """Every parameter at the paper's value, phi1 uniform in [22, 27.5]: the box's phi1 bound within
    0.05 deg of the root of t_d / t_flow = threshold (23.690 deg isothermal, 22.89 isentropic: docs/paper.md),
    the indicator's ST of phi1 1."""
    ease = {"kind": "step", "phi0": 28.0, "phi1": {"distribution": "uniform", "lower": 22.0, "upper": 27.5}}
    cfg = config(N=256, scenes={"ease": ease}, parameters={}, wave_speed=wave_speed)
    samples = study.sample(cfg, "ease")
    ens = study.gather([study.evaluate(cfg, "ease", samples)], samples.sizes["sample"])
    sep = study.separation(cfg, "ease", samples, ens)
    sep = sep.isel(wave_speed=0) if "wave_speed" in sep.dims else sep

    def excess(phi1):
        ts = granular.timescales(granular.Scene.step(28.0, phi1), fidelity="reduced", wave_speed=wave_speed)
        return float(ts["t_d"] / ts["t_flow"]) - float(sep["threshold"])

    root = brentq(excess, 22.0, 27.5, xtol=1e-10)
    assert root == pytest.approx(frontier, abs=0.005)
    (bounds, cov, dens), *more = boxes(sep)
    assert not more and restricted(bounds) == {"phi1"}
    assert abs(bounds["phi1"][1] - root) < 0.05 and np.isnan(bounds["phi1"][0])
    assert cov == 1.0 and dens == 1.0
    assert float(sep["failure_ST"].sel(parameter="phi1")) == pytest.approx(1.0, abs=0.02)


def test_the_figure_draws_the_box_over_the_two_deciding_inputs(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.patches import Rectangle

    from granular import plotting

    cfg = config(N=256)
    samples, _, sep = synthetic(cfg, lambda s: (s["c_hat"].values > 0.6) & (s["Z"].values < 4.8))
    fig = plotting.failure_region(sep)
    ax = fig.axes[0]
    assert {ax.get_xlabel(), ax.get_ylabel()} == {r"$\hat c$", "$Z$"}  # the two deciding inputs, not S
    (rect,) = [p for p in ax.patches if isinstance(p, Rectangle)]
    lo_c = float(sep["box_lower"].isel(box=0).sel(parameter="c_hat"))
    assert (rect.get_x() if ax.get_xlabel() == r"$\hat c$" else rect.get_y()) == lo_c
    (legend,) = fig.legends
    texts = [t.get_text() for t in legend.get_texts()]
    cov, dens = float(sep["box_coverage"][0]), float(sep["box_density"][0])
    assert f"box 1: holds {100 * cov:.0f} % of the failures; {100 * dens:.0f} % of its samples fail" in texts
    assert "failing samples" in texts and "passing samples" in texts
    path = io.write_figure(fig, tmp_path / "failure_region.png")
    assert path.stat().st_size > 10_000


@pytest.mark.parametrize("seed", [3, 6])
def test_a_lognormal_stiffness_is_not_named_where_the_ease_scene_fails(seed):
    """The issue's case: the ease scene with S lognormal (a thin-tailed prior on an input t_d / t_flow
    ignores). At these seeds the bounding box of the failing samples spans less than 0.9 of S's samples,
    which named S in the verdict; S's indicator ST is exactly 0, and the region does not restrict it."""
    ease = {"kind": "step", "phi0": 28.0, "phi1": {"distribution": "uniform", "lower": 22.0, "upper": 27.5}}
    parameters = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["parameters"]
    parameters["S"] = PARAMETERS["S"]
    cfg = config(scenes={"ease": ease}, parameters=parameters, seed=seed)
    samples = study.sample(cfg, "ease")
    ens = study.gather([study.evaluate(cfg, "ease", samples)], samples.sizes["sample"])
    sep = study.separation(cfg, "ease", samples, ens).isel(wave_speed=0)
    span = np.ptp(samples["S"].values)
    assert float(sep["exceed_max"].sel(parameter="S") - sep["exceed_min"].sel(parameter="S")) < 0.9 * span
    assert float(sep["failure_ST"].sel(parameter="S")) == 0.0
    (bounds, cov, dens), *_ = boxes(sep)
    assert restricted(bounds) == {"phi1"} and cov > 0.95 and dens > 0.95
    verdict = sep.attrs["verdict"]
    assert "S in" not in verdict and "S <" not in verdict and "S >" not in verdict and "S (" not in verdict


def test_a_failure_almost_everywhere_that_no_input_decides_is_said_so():
    """90 % of the rows fail at random, a function of no input (the dummy's floor then as high as any
    index): no input is peeled, and the one box is the whole box, said as such."""
    cfg = config(N=256)
    rng = np.random.default_rng(5)
    _, fails, sep = synthetic(cfg, lambda s: rng.random(s.sizes["sample"]) < 0.9)
    assert not bool(sep["failure_ST_above_noise"].any())
    assert "failure decided by no input above the noise" in sep.attrs["verdict"]
    share = 100 * fails.mean()
    assert (
        f"fails across the whole box (the box holds 100 % of the failures; {share:.0f} % of its samples fail)"
        in (sep.attrs["verdict"])
    )
