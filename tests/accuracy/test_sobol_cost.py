"""The Sobol' estimation cost (issue 9): the real error of the indices against an independent reference
and the reported half-width, against N and CPU time, for SALib's bootstrap and for R replicates.

Invariants, not recorded numbers: the bootstrap's half-width on one scrambled design is many times its
real error, the replicate interval's is 0.6-2 x (a Student-t interval on R - 1 = 3 dof averages
t_3 c_4(4) / 1.96 = 1.5 x an interval of known sigma); the error of one design falls at least at the
Monte Carlo rate; what the model ignores (the dummy; S, Z and xi in the reduced t_flow) has zero error.
"""

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest
from scipy import stats

from granular import accuracy, io, study
from granular.accuracy import calibration as cal
from granular.accuracy import plots, report, steps

EXPONENTS = (9, 10, 11, 12)
SEEDS = range(1, 17)
METHODS = (("bootstrap", 1), ("replicates", 4))


@pytest.fixture(scope="module")
def ladder():
    return accuracy.cost_ladder(
        accuracy.default_box(),
        "erosion",
        exponents=EXPONENTS,
        seeds=SEEDS,
        methods=METHODS,
        reference_N=2**15,
        bootstrap=50,
    )


def largest_st(ds, output):
    return ds.sel(output=output, kind="ST", parameter=str(ds.largest_index.sel(output=output).values))


def width_ratio(d):
    """Mean reported half-width / (z x real RMS error), z of the 95 % normal interval (scipy, not the dataset)."""
    return d.mean_half_width / (stats.norm.ppf(0.975) * d.rms_error)


@pytest.mark.statistical
def test_layout_and_reference(ladder):
    assert ladder["rms_error"].dims == ("interval", "N", "output", "kind", "parameter")
    assert list(ladder.interval.values) == ["bootstrap (50)", "replicates R = 4"]
    assert list(ladder.replicates.values) == [1, 4]
    assert list(ladder.N.values) == [2**k for k in EXPONENTS]
    assert ladder.attrs["exponents"] == list(EXPONENTS) and ladder.attrs["seeds"] == list(SEEDS)
    ref = ladder.reference_index
    assert str(ladder.largest_index.sel(output="t_flow").values) == "c_hat"
    assert float(ref.sel(output="t_flow", kind="ST", parameter="c_hat")) > 0.9
    for o in ladder.output.values:  # the largest index is the reference's largest ST
        big = str(ladder.largest_index.sel(output=o).values)
        assert float(ref.sel(output=o, kind="ST", parameter=big)) == float(ref.sel(output=o, kind="ST").max())


@pytest.mark.statistical
@pytest.mark.parametrize("output", ["t_e_over_t_flow", "t_flow"])
def test_bootstrap_overstates_the_error_and_replicates_track_it(ladder, output):
    d = largest_st(ladder, output).isel(N=-1)
    assert float(width_ratio(d.sel(interval="bootstrap (50)"))) > 3.0
    assert 0.6 <= float(width_ratio(d.sel(interval="replicates R = 4"))) <= 2.0


@pytest.mark.statistical
@pytest.mark.parametrize("output", ["t_e_over_t_flow", "t_flow"])
def test_real_error_of_one_design_falls_with_n(ladder, output):
    err = largest_st(ladder, output).sel(interval="bootstrap (50)").rms_error.values
    assert np.all(np.diff(err) < 0), err
    assert err[-1] < err[0] / math.sqrt(2 ** (EXPONENTS[-1] - EXPONENTS[0]))  # at least the Monte Carlo rate


@pytest.mark.statistical
def test_coverage_is_a_fraction_and_what_the_model_ignores_has_no_error(ladder):
    cov = ladder.coverage.values
    assert np.all((cov >= 0) & (cov <= 1))
    # a fraction of the 16 seeds
    np.testing.assert_allclose(cov * len(SEEDS), np.round(cov * len(SEEDS)), atol=1e-9)
    dummy = ladder.sel(parameter=study.DUMMY)
    assert float(abs(dummy.rms_error).max()) == 0.0 and float(abs(dummy.mean_half_width).max()) == 0.0
    assert np.all(dummy.coverage.values == 1.0)
    # the reduced t_flow depends on the box only through C(e, c_hat): S, Z and xi have zero total index
    ignored = ladder.sel(output="t_flow", kind="ST", parameter=["S", "Z", "xi"])
    assert float(ignored.rms_error.max()) < 1e-12
    assert float(abs(ignored.reference_index).max()) < 1e-12


def independent_fit_n(Ns, values, target):
    """N where the least-squares line through (log N, log value) reaches log target, by the normal equations."""
    x, y = np.log(np.asarray(Ns, dtype=float)), np.log(np.asarray(values, dtype=float))
    slope = np.sum((x - x.mean()) * (y - y.mean())) / np.sum((x - x.mean()) ** 2)
    return math.exp(x.mean() + (math.log(target) - y.mean()) / slope)


def independent_n_needed(Ns, values, target):
    """The N beyond which the values stay <= target: the power law through the last point above it and the
    next, the fit to the three largest N when the largest is above it, the smallest N when none is."""
    above = [k for k, v in enumerate(values) if v > target]
    if not above:
        return Ns[0], 2
    j = above[-1]
    if j == len(Ns) - 1:
        return independent_fit_n(Ns[-3:], values[-3:], target), 1
    t = math.log(values[j] / target) / math.log(values[j] / values[j + 1])
    return Ns[j] * (Ns[j + 1] / Ns[j]) ** t, 0


@pytest.mark.parametrize(("target", "how"), [(0.3, 0), (0.01, 1), (1.0, 2)])
def test_n_needed_of_an_exact_power_law(target, how):
    """2 N^-1/2 on N = 16 .. 1024 (0.5 .. 0.0625): 0.3 is reached inside, 0.01 beyond, 1.0 before the range."""
    Ns = 2.0 ** np.arange(4, 11)
    N, got = cal.n_needed(Ns, 2.0 / np.sqrt(Ns), target)
    assert got == how
    assert N == (Ns[0] if how == 2 else pytest.approx((2.0 / target) ** 2, rel=1e-12))  # 2 N^-1/2 = target


@pytest.mark.statistical
def test_n_needed_is_where_the_values_stay_below_the_target(ladder):
    target, z = ladder.attrs["target_half_width"], stats.norm.ppf(0.975)
    Ns = [int(n) for n in ladder.N.values]
    seen = set()
    for o in ladder.output.values:
        d = largest_st(ladder, o)
        for m in ladder.interval.values:
            e = d.sel(interval=m)
            for var, values in (("N_needed", e.mean_half_width.values), ("N_needed_error", z * e.rms_error.values)):
                N, how = independent_n_needed(Ns, values, target)
                got = ladder.sel(interval=m, output=o)
                assert float(got[var]) == pytest.approx(N, rel=1e-9) and int(got[f"{var}_how"]) == how
                seen.add(how)
    assert seen <= {0, 1, 2} and 1 in seen  # the bootstrap's half-width is above 0.01 at the largest N
    # the bootstrap's overstated half-width asks for more N than its real error does
    boot = ladder.sel(interval="bootstrap (50)")
    assert np.all(boot.N_needed.values > boot.N_needed_error.values)


@pytest.mark.statistical
def test_cpu_per_estimate_is_a_measured_time(ladder):
    """A positive, finite CPU time per estimate, per method and N; no ordering asserted (CPU times on a shared
    machine are not ordered reliably)."""
    cpu = ladder.cpu_per_estimate
    assert cpu.dims == ("interval", "N") and cpu.attrs["units"] == "s"
    assert np.all(np.isfinite(cpu.values) & (cpu.values > 0))


def test_the_reference_seed_is_not_an_estimates_seed():
    with pytest.raises(ValueError, match="reference seed 7"):
        accuracy.cost_ladder(accuracy.default_box(), exponents=(8,), seeds=[6, 7], reference_seed=7)


def test_power_of_two_at_least():
    assert [cal.power_of_two_at_least(n) for n in (0.5, 1, 2, 3, 1024, 1025)] == [0, 0, 1, 2, 10, 11]
    assert cal.power_of_two_at_least(float("nan")) is None and cal.power_of_two_at_least(-1.0) is None


@pytest.mark.statistical
def test_figure_plots_the_real_error_and_the_half_width(ladder):
    fig = plots.sobol_figure(ladder)
    axes = fig.axes
    assert len(axes) == 2 * ladder.sizes["output"]
    z = ladder.attrs["z"]
    for i, o in enumerate(ladder.output.values):
        d = largest_st(ladder, o)
        for ax, x in zip(axes[2 * i : 2 * i + 2], ("N", "cpu"), strict=True):
            lines = ax.get_lines()
            assert len(lines) == 2 * ladder.sizes["interval"] + 1  # solid and dashed per method, the target
            for k, m in enumerate(ladder.interval.values):
                e = d.sel(interval=m)
                xs = ladder.N.values if x == "N" else e.cpu_per_estimate.values
                np.testing.assert_allclose(lines[2 * k].get_xdata(), xs)
                np.testing.assert_allclose(lines[2 * k].get_ydata(), z * e.rms_error.values)
                np.testing.assert_allclose(lines[2 * k + 1].get_ydata(), e.mean_half_width.values)
            assert lines[-1].get_ydata()[0] == ladder.attrs["target_half_width"]
        texts = [t.get_text() for t in axes[2 * i].get_legend().get_texts()]
        assert all("N needed" in t and "(real error)" in t for t in texts)
    plt.close(fig)


@pytest.mark.statistical
def test_table_lists_every_n_method_and_n_needed(ladder):
    lines = report.sobol_table("erosion", ladder)
    text = "\n".join(lines)
    assert lines[0].startswith("## Sobol' estimation cost: erosion")
    assert "| output (largest ST) | N | bootstrap (50) | replicates R = 4 |" in text
    rows = [line for line in lines if line.count(" / ") == 2 * ladder.sizes["interval"]]
    assert len(rows) == ladder.sizes["output"] * ladder.sizes["N"]
    d = largest_st(ladder, "t_flow").sel(interval="replicates R = 4").isel(N=-1)
    cell = f"{float(d.rms_error):.1e} / {float(d.mean_half_width):.1e} / {100 * float(d.coverage):.0f} %"
    assert any(cell in r and f"| {2 ** EXPONENTS[-1]} |" in r for r in rows)
    head = lines.index("| output | method | N needed (half-width) | N needed (real error) |")
    needed = [line for line in lines[head + 2 :] if line.startswith("| ")]
    assert len(needed) == ladder.sizes["output"] * ladder.sizes["interval"]
    for line in needed:
        o, m, *cells = (c.strip() for c in line.strip("|").split("|"))
        for var, cell in zip(("N_needed", "N_needed_error"), cells, strict=True):
            how = int(ladder[f"{var}_how"].sel(interval=m, output=o))
            assert cell.startswith("≤ ") == (how == 2) and ("extrapolated" in cell) == (how == 1), (line, how)


def test_step_writes_the_study_cf_clean(tmp_path, cf_check, drawn_png):
    cfg = study.default_study().config()  # what Snakemake hands the script
    nc, png = tmp_path / "sobol_cost_deposition.nc", tmp_path / "figures" / "sobol_cost_deposition.png"
    lines = []
    steps.sobol_cost(
        cfg, "deposition", str(nc), str(png), exponents=(8, 9, 10), n_seeds=2, reference_exponent=11, log=lines.append
    )
    cf_check(nc)
    drawn_png(png)
    ds = io.read_netcdf(nc)
    seed = cfg["seed"]
    assert ds.attrs["scene"] == "deposition" and ds.attrs["exponents"].tolist() == [8, 9, 10]
    assert ds.attrs["seeds"].tolist() == [seed, seed + 1] and ds.attrs["reference_N"] == 2**11
    assert ds.attrs["bootstrap"] == cfg["sobol"]["bootstrap"]
    assert ds.attrs["confidence_level"] == cfg["sobol"]["confidence_level"]
    assert list(ds.interval.values) == [
        cal.method_label(iv, R, cfg["sobol"]["bootstrap"]) for iv, R in cal.LADDER_METHODS
    ]
    assert str(ds.largest_index.sel(output="t_d_over_t_flow").values) == "e"
    assert len(lines) == 1 and lines[0].endswith(f"-> {nc}") and "deposition: Sobol' cost" in lines[0]
