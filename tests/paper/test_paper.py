"""The paper's figures (granular.paper and the paper workflow scripts): the curves behave as the paper says."""

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

import granular  # noqa: E402
from granular import closures as cl  # noqa: E402
from granular import io, paper  # noqa: E402
from granular.paper import steps as paper_steps  # noqa: E402

P = granular.Parameters()


def _final_state(phi1, p=P):
    """H_inf from Eq. (A4) with s/p = alpha and q_inf from Eq. (14) at mu_b = alpha, independent of the curves."""
    tan1, cos1 = math.tan(math.radians(phi1)), math.cos(math.radians(phi1))
    H = cl.steady_depth(tan1, p.alpha, p.mu_w, p.W)
    q = cl.flux_at_stress_ratio(H, p.alpha, cos1, p.alpha, p.mu_w, p.W, p.nu, p.e, p.c_hat)
    return float(q), float(H)


@pytest.fixture(scope="module")
def steps_long():
    """Steps of Figs. 1-2 run long enough (15 relaxation times) to sit on the final state."""
    return paper.step_curves(P, t_end=1000.0, n_out=2001, early_times=np.logspace(-8, 0, 41))


@pytest.fixture(scope="module")
def rest_long():
    return paper.from_rest_curves(P, t_end=1500.0, n_out=3001)


@pytest.fixture(scope="module")
def scales():
    return paper.timescale_curves(P, n=8)


# --------------------------------------------------------------------------- measures


def test_rise_and_approach_times_of_an_exponential():
    tau, q_inf = 50.0, 7.0
    t = np.linspace(0.0, 1000.0, 100001)
    q = q_inf * (1.0 - np.exp(-t / tau))
    assert paper.rise_time(t, q, q_inf, 0.9) == pytest.approx(tau * math.log(10.0), rel=1e-6)
    assert paper.approach_time(t, q, q_inf, 0.01) == pytest.approx(tau * math.log(100.0), rel=1e-6)
    assert math.isnan(paper.approach_time(t[:100], q[:100], q_inf))  # not reached within the run
    assert math.isnan(paper.rise_time(t[:100], q[:100], q_inf))


# --------------------------------------------------------------------------- Figs. 1 and 2


@pytest.mark.parametrize("case", ["erosion", "deposition"])
@pytest.mark.parametrize("fidelity", ["full", "reduced"])
def test_steps_end_at_the_analytic_final_state(steps_long, case, fidelity):
    sel = steps_long.sel(case=case, fidelity=fidelity)
    q_inf, H_inf = _final_state(float(sel.phi1))
    assert float(sel.q_inf) == pytest.approx(q_inf, rel=1e-10)
    assert float(sel.q[-1]) == pytest.approx(q_inf, rel=1e-4)
    assert float(sel.H[-1]) == pytest.approx(H_inf, rel=1e-4)
    # the free surface is fixed (Eq. 22): h = b + H throughout, with b(0) = 0 in the full model
    np.testing.assert_allclose(sel.b + sel.H, float(sel.h_surface), rtol=1e-12)


def test_bed_is_monotone_down_for_erosion_and_up_for_deposition(steps_long):
    # allow integrator noise at the solver tolerance (rtol = 1e-8) once the bed is at rest
    tol = 1e-7 * float(np.abs(steps_long.b).max())
    for fid in ("full", "reduced"):
        for var in ("b", "b_early"):
            assert np.all(np.diff(steps_long[var].sel(case="erosion", fidelity=fid)) <= tol)
            assert np.all(np.diff(steps_long[var].sel(case="deposition", fidelity=fid)) >= -tol)
    ero, dep = steps_long.sel(case="erosion"), steps_long.sel(case="deposition")
    assert float(ero.b.sel(fidelity="full")[-1]) < 0.0 < float(dep.b.sel(fidelity="full")[-1])


def test_full_and_reduced_agree_to_within_a_few_bed_times(steps_long):
    """The full curve lags the reduced one by at most a few t_e / t_d: |dq| <= 3 t_wave max|dq/dt|."""
    for case in ("erosion", "deposition"):
        sel = steps_long.sel(case=case)
        q_full, q_red = sel.q.sel(fidelity="full").values, sel.q.sel(fidelity="reduced").values
        slope = np.max(np.abs(np.gradient(q_red, sel.t.values)))
        assert np.max(np.abs(q_full - q_red)) <= 3.0 * float(sel.t_wave) * slope
        t_flow = sel.t_flow.values
        assert abs(t_flow[0] - t_flow[1]) <= 3.0 * float(sel.t_wave)


def test_mu_b_reaches_alpha_at_t_bed_and_stays(steps_long):
    alpha = P.alpha
    for case, sign in (("erosion", 1.0), ("deposition", -1.0)):
        sel = steps_long.sel(case=case, fidelity="full")
        mu = sel.mu_b_early.values
        t = steps_long.t_early.values
        before, after = t < 0.5 * float(sel.t_bed), t > 2.0 * float(sel.t_bed)
        assert np.all(sign * (mu[before] - alpha) > 0.0)
        np.testing.assert_allclose(mu[after], alpha, rtol=1e-6)
        assert 0.0 < float(sel.t_bed) <= float(sel.t_wave)


def test_one_percent_time_matches_its_definition(steps_long):
    for case in ("erosion", "deposition"):
        sel = steps_long.sel(case=case, fidelity="full")
        t1, q_inf = float(sel.t_within_1pct), float(sel.q_inf)
        dev = np.abs(sel.q.values - q_inf) / q_inf
        t = steps_long.t.values
        assert np.all(dev[t > t1 + 1.0] <= 0.01)
        assert np.all(dev[t < t1 - 1.0] > 0.01)
        assert t1 > float(sel.t_flow)


# --------------------------------------------------------------------------- Fig. 3


def test_timescales_follow_eqs_28_and_32_and_are_far_below_the_flow_time(scales):
    tan0 = math.tan(math.radians(paper.PHI0))
    x = scales.tan_phi1_e.values
    A_e = cl.erosion_coefficient(1.0 / np.sqrt(1.0 + x**2), P.Z, P.S, P.psi, P.xi)
    np.testing.assert_allclose(scales.t_e, cl.erosion_time(tan0, x, P.alpha, P.mu_w, P.W, A_e), rtol=1e-12)
    assert np.all(np.diff(scales.t_e) > 0.0)  # steeper final slope: more to erode
    assert np.all(np.diff(scales.t_d) < 0.0)  # final slope closer to phi0: less to deposit
    assert np.all(scales.t_d_isentropic < scales.t_d)  # the isentropic wave is faster
    assert np.all(scales.t_bed_e <= scales.t_e) and np.all(scales.t_bed_d <= scales.t_d)
    assert np.all(scales.t_flow_e_full > 100.0 * scales.t_e)
    assert np.all(scales.t_flow_d_full > 10.0 * scales.t_d)
    assert x.max() < cl.dense_limit_slope(P.e) and scales.tan_phi1_d.min() > P.alpha


def test_printed_eq26_differs_from_the_derived_coefficient_by_the_cosine_placement():
    cos1, psi = math.cos(math.radians(29.0)), P.psi
    ratio = cl.erosion_coefficient(cos1, P.Z, P.S, psi, 0.0) / paper.printed_erosion_coefficient(cos1, P.Z, P.S, psi)
    assert ratio == pytest.approx(((1.0 - psi) * cos1 / (1.0 - psi * cos1)) ** (1.0 / 6.0), rel=1e-12)
    assert paper.printed_erosion_coefficient(1.0, P.Z, P.S, psi) == pytest.approx(
        cl.erosion_coefficient(1.0, P.Z, P.S, psi, 0.0), rel=1e-12
    )


# --------------------------------------------------------------------------- Fig. 4


def test_flux_from_rest_starts_at_zero_and_rises_to_the_final_state(rest_long):
    for ang in rest_long.phi1.values:
        q_inf, H_inf = _final_state(float(ang))
        for fid in ("full", "reduced"):
            sel = rest_long.sel(phi1=ang, fidelity=fid)
            assert float(sel.q[0]) == 0.0 and float(sel.H[0]) == 0.0
            assert np.all(np.diff(sel.q) >= -1e-7 * q_inf)  # rising, up to solver noise at q_inf
            assert float(sel.q[-1]) == pytest.approx(q_inf, rel=1e-4)
            assert float(sel.H[-1]) == pytest.approx(H_inf, rel=1e-4)
        gap = np.abs(rest_long.q.sel(phi1=ang, fidelity="full") - rest_long.q.sel(phi1=ang, fidelity="reduced"))
        assert float(gap.max()) <= 1e-3 * q_inf
        t90 = rest_long.t_rise_90.sel(phi1=ang).values
        assert t90[0] == pytest.approx(t90[1], abs=1.0)


# --------------------------------------------------------------------------- files


def test_steps_write_self_describing_netcdf_and_drawn_figures(tmp_path, cf_check, drawn_png):
    open_before = plt.get_fignums()
    small = {
        "steps": {"t_end": 50.0, "n_out": 51},
        "timescales": {"n": 4, "with_full": True},
        "from_rest": {"t_end": 50.0, "n_out": 51},
        "frontier": {"phi0": [24.0, 28.0]},
    }
    for kind, opts in small.items():
        nc = paper_steps.curves(kind, tmp_path / f"{kind}.nc", {}, opts)
        cf_check(nc)  # CF-1.10: units UDUNITS parses, scales in their own attribute, no fill on coordinates
        with xr.open_dataset(nc) as ds:
            for name, var in ds.data_vars.items():
                assert "units" in var.attrs and "long_name" in var.attrs, name
            assert ds.attrs["param_alpha"] == P.alpha and "granular_version" in ds.attrs
    for name, kind in (
        ("fig1_bed", "steps"),
        ("fig2_flux", "steps"),
        ("fig3_timescales", "timescales"),
        ("fig4_from_rest", "from_rest"),
        ("fig_frontier", "frontier"),
    ):
        png = paper_steps.figure(name, tmp_path / f"{kind}.nc", tmp_path / f"{name}.png", dpi=50)
        with io.open_netcdf(tmp_path / f"{kind}.nc") as ds:
            fig = paper_steps.FIGURES[name](ds)
        drawn_png(png, size=tuple(int(round(50 * x)) for x in fig.get_size_inches()))  # the figure's size at 50 dpi
        plt.close(fig)
    assert not list(tmp_path.glob(".*"))  # written atomically: no temporary file left behind
    assert plt.get_fignums() == open_before  # and every figure it drew closed


def test_steps_refuse_unknown_kinds_and_options(tmp_path):
    with pytest.raises(ValueError, match="kind"):
        paper_steps.curves("fig5", tmp_path / "x.nc")
    with pytest.raises(ValueError, match="figure"):
        paper_steps.figure("fig5", tmp_path / "x.nc", tmp_path / "x.png")
    with pytest.raises(TypeError, match="phi1_erosion"):  # an option of another kind is an error, not ignored
        paper_steps.curves("from_rest", tmp_path / "x.nc", {}, {"phi1_erosion": 30.0})
    assert not (tmp_path / "x.nc").exists()


def test_the_frontier_is_the_root_of_the_reduced_model():
    """phi1*(phi0) where t_d / t_flow = 0.01, from the vectorised bisection, against brentq on one slope at a time."""
    from scipy.optimize import brentq

    phi0 = np.array([23.0, 28.0, 30.0])
    ds = paper.frontier_curves(phi0=phi0)
    for ws in ("isothermal", "isentropic"):
        for i, p0 in enumerate(phi0):

            def excess(phi1, p0=p0, ws=ws):
                ts = granular.timescales(granular.Scene.step(float(p0), phi1), wave_speed=ws)
                return float(ts.t_d / ts.t_flow) - 0.01

            root = brentq(excess, ds.attrs["angle_of_repose"] + 1e-4, p0 - 1e-6, xtol=1e-12)
            assert float(ds[f"phi1_deposition_{ws}"][i]) == pytest.approx(root, abs=1e-8)
    # the faster isentropic wave fails over a narrower range; erosion never reaches the threshold
    assert np.all(ds.phi1_deposition_isentropic < ds.phi1_deposition_isothermal)
    assert np.all(np.isnan(ds.phi1_erosion)) and float(ds.max_erosion_ratio.max()) < 1e-3
    assert float(ds.phi1_deposition_isothermal.sel(phi0=28.0)) == pytest.approx(23.690, abs=1e-3)


def test_caption_states_the_parameters():
    text = paper.caption(P.replace(alpha=0.41), "isentropic")
    for piece in ("e = 0.6", "α = 0.41", "ν = 0.6", "μ_w = 0.25", "W = 19", "Z = 5", "ψ = 0.2", "ĉ = 0.5", "ξ = 0"):
        assert piece in text
    assert "isentropic" in text
