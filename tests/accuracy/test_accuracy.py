"""The accuracy study: its reference is right, its errors behave, its baselines fail the way they must."""

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

import granular
from granular import _full, accuracy, io, study
from granular import closures as cl
from granular.accuracy import plots, steps


@pytest.fixture(scope="module")
def cases():
    return {name: accuracy.make_case(name) for name in accuracy.SCENES}


@pytest.fixture(scope="module")
def refs(cases):
    return {name: accuracy.reference(c) for name, c in cases.items()}


@pytest.mark.parametrize("name", list(accuracy.SCENES))
def test_reference_methods_agree(cases, refs, name):
    """DOP853 on the sliding mode, adaptive quadrature and the project's integrator at 1e-13 agree."""
    c, ref = cases[name], refs[name]
    assert ref["admissible"]
    assert 0 < ref["t_bed"] < 10 * c.t_wave
    assert abs(ref["t_flow_quad"] - ref["t_flow"]) / ref["t_flow"] < 1e-11
    run = accuracy.project_trajectory(c, accuracy.REFERENCE_RTOL)
    assert abs(run.t_flow - ref["t_flow"]) / ref["t_flow"] < 1e-10
    assert np.max(np.abs(run.q - ref["q"])) / abs(c.q_inf - c.q0) < 1e-9


def test_reference_reaches_the_final_state(cases, refs):
    for name, c in cases.items():
        q = refs[name]["q"]
        assert abs(q[-1] - c.q_inf) < 0.05 * abs(c.q_inf - c.q0)
        assert q[0] == pytest.approx(c.q0, abs=1e-12)


@pytest.mark.parametrize("name", ["erosion", "deposition"])
def test_project_error_falls_with_tolerance(cases, refs, name):
    c, ref = cases[name], refs[name]
    errs = []
    for rtol in (1e-4, 1e-7, 1e-10):
        run = accuracy.project_trajectory(c, rtol)
        err_t = abs(run.t_flow - ref["t_flow"]) / ref["t_flow"]
        err_q = np.max(np.abs(run.q - ref["q"])) / abs(c.q_inf - c.q0)
        assert err_t < 100 * rtol and err_q < 100 * rtol
        errs.append(err_t)
    assert errs[0] > errs[1] > errs[2]


def test_project_trajectory_is_what_simulate_returns(cases):
    c = cases["deposition"]
    run = accuracy.project_trajectory(c, 1e-8)
    sim = granular.simulate(c.scene, c.params, rtol=1e-8, t_end=accuracy.T_END, n_out=accuracy.N_OUT)
    np.testing.assert_allclose(run.q, sim.q.values, rtol=1e-12)
    assert run.t_flow == pytest.approx(sim.attrs["t_flow"], rel=1e-12)
    # the timed call runs the same compiled integration
    raw = accuracy.project_problem(c, 1e-8).timed_call(run.time)()
    assert raw[1] == run.t_flow


def test_erosion_branch_matches_core_and_solves_the_ode(cases):
    c = cases["erosion"]
    t = np.array([1e-7, 1e-5, 1e-3])
    q, H = accuracy.erosion_branch(c, t, c.q0, c.H0)
    for k in range(t.size):
        qc, Hc = _full.erosion_branch(t[k], c.q0, c.H0, c.P)
        assert q[k] == pytest.approx(qc, rel=1e-12) and H[k] == pytest.approx(Hc, rel=1e-12)
    # dq/dt = F(H; alpha), dH/dt = A_e H^(1/6) by central differences
    h = 1e-9
    qp, Hp = accuracy.erosion_branch(c, 1e-5 + h, c.q0, c.H0)
    qm, Hm = accuracy.erosion_branch(c, 1e-5 - h, c.q0, c.H0)
    Hmid = float(H[1])
    assert (Hp - Hm) / (2 * h) == pytest.approx(accuracy.erosion_speed(c, Hmid), rel=1e-5)
    assert (qp - qm) / (2 * h) == pytest.approx(accuracy.flux_source(c, Hmid, c.a["alpha"]), rel=1e-4)


def test_complex_step_slope_matches_the_core_derivative(cases):
    c = cases["erosion"]
    H = np.array([0.1, 3.0, 10.0, 30.0])
    a = c.a
    C = cl.manifold_flux_coefficient(a["cos1"], a["nu"], a["e"], a["c_hat"])
    core = cl.manifold_flux_slope(H, C, a["alpha"], a["mu_w"] / a["W"])
    np.testing.assert_allclose(accuracy.manifold_slope(c, H), core, rtol=1e-12)


def test_plain_switching_rhs_chatters_and_is_capped(cases):
    c = cases["erosion"]
    r = accuracy.scipy_run(c, "LSODA", 1e-3, None, cap=0.3)
    assert r["capped"] and r["status"].startswith("capped")
    assert 0 < r["t_reached"] < 0.5 * c.q_inf  # nowhere near t_flow ~ 67
    assert math.isnan(r["t_flow"])


def test_smoothed_switch_error_scales_with_its_width(cases, refs):
    """The tanh blend is a different system: its error in t_flow is O(eps), not O(rtol)."""
    c, ref = cases["erosion"], refs["erosion"]
    errs = []
    for eps in (1e-4, 1e-6):
        r = accuracy.scipy_run(c, "BDF", 1e-9, eps, cap=10.0)
        assert r["status"] == "ok"
        errs.append(abs(r["t_flow"] - ref["t_flow"]) / ref["t_flow"])
    assert errs[0] > 1e-3  # far above rtol
    assert 30 < errs[0] / errs[1] < 300  # ~ linear in eps


def test_work_precision_small(cases):
    ds = accuracy.work_precision(
        "erosion",
        project_rtols=(1e-4, 1e-8),
        scipy_methods=("LSODA",),
        scipy_rtols=(1e-3, 1e-5),
        smoothing_widths=(1e-4,),
        cap=0.2,
        min_total=0.0,
    )
    g = ds.where(ds.solver == "granular", drop=True)
    assert (g.err_t_flow.values < 100 * g.rtol.values).all()
    sw = ds.where((ds.variant == "switching"), drop=True)
    assert bool(sw.capped.values[0]) and str(sw.status.values[1]) == "skipped"
    assert ds.attrs["reference_check_project_t_flow_rel"] < 1e-10
    fig = plots.work_precision_figure(ds)
    assert len(fig.axes) == 2
    plt.close(fig)


def test_the_accuracy_box_is_the_default_studys():
    """One box: the accuracy study and the benchmark sample what the default study samples."""
    box = accuracy.default_box()
    assert box == study.parameter_box(study.default_study())
    cfg = study.default_study()
    for name, spec in box.items():
        assert spec == cfg.parameters[name]
    # the points map as the study maps them (its inverse CDFs), column by column in box order
    u = np.random.default_rng(1).random((16, len(box)))
    p = accuracy.box_unit_to_params(box, u)
    for j, (name, spec) in enumerate(box.items()):
        np.testing.assert_array_equal(getattr(p, name), study.transform(spec, u[:, j]))


def test_box_samples_are_log_uniform_where_asked():
    p = accuracy.box_samples({"S": {"distribution": "loguniform", "lower": 1e6, "upper": 1e12}}, 1000)
    assert p.S.min() >= 1e6 and p.S.max() <= 1e12
    assert np.mean(np.log10(p.S) < 9) == pytest.approx(0.5, abs=0.02)


@pytest.fixture(scope="module")
def small_studies():
    box = accuracy.default_box()
    red = accuracy.reduced_resolution(box, n=64, nodes=(2, 8, 32), n_check=2)
    lad = accuracy.fidelity_ladder(box, n=32, n_check=1)
    sob = accuracy.cost_ladder(
        box, "deposition", exponents=(8, 9, 10), seeds=range(1, 3), methods=(("replicates", 4),), reference_N=2**10
    )
    wp = accuracy.work_precision(
        "deposition", project_rtols=(1e-6,), scipy_methods=(), smoothing_widths=(), cap=0.1, min_total=0.0
    )
    return red, lad, sob, wp


def test_small_studies_and_table(small_studies):
    red, lad, sob, wp = small_studies
    assert red.attrs["reference_check_max_rel"] < 1e-11
    e = red.err_max.sel(scene="from_rest").values
    assert e[0] > e[1] > 0 and e[2] < 1e-12
    assert lad.attrs["reference_check_max_rel"] < 1e-10
    err = lad.err_max.sel(scene="erosion")
    assert float(err.sel(fidelity="closed_form")) > float(err.sel(fidelity="reduced"))
    assert float(err.sel(fidelity="full@1e-10")) < float(err.sel(fidelity="full@1e-06"))
    text = accuracy.markdown_summary({"deposition": wp}, red, lad, {"deposition": sob}, None)
    assert "| deposition |" in text and "Fidelity ladder" in text


def test_table_step_writes_the_markdown_from_the_study_files(small_studies, tmp_path, cf_check):
    red, lad, sob, wp = small_studies
    paths = {}
    for name, ds in (("work_precision_deposition", wp), ("reduced_resolution", red), ("fidelity_ladder", lad),
                     ("sobol_cost_deposition", sob)):  # fmt: skip
        paths[name] = io.write_netcdf(ds, tmp_path / f"{name}.nc")
        cf_check(paths[name])
    bench = io.write_json({"reduced_samples_per_s": {"value": 1.5e6, "rel_error_t_flow": 1e-9, "note": "n"}},
                          tmp_path / "benchmark.json")  # fmt: skip
    out = tmp_path / "accuracy.md"
    lines = []
    steps.table(
        work=[paths["work_precision_deposition"]],
        reduced=paths["reduced_resolution"],
        ladder=paths["fidelity_ladder"],
        sobol=[paths["sobol_cost_deposition"]],
        benchmark=bench,
        out_md=out,
        log=lines.append,
    )
    text = out.read_text()
    assert text == accuracy.markdown_summary(
        {"deposition": io.read_netcdf(paths["work_precision_deposition"])},
        io.read_netcdf(paths["reduced_resolution"]),
        io.read_netcdf(paths["fidelity_ladder"]),
        {"deposition": io.read_netcdf(paths["sobol_cost_deposition"])},
        {"reduced_samples_per_s": {"value": 1.5e6, "rel_error_t_flow": 1e-9, "note": "n"}},
    )
    assert "## Sobol' estimation cost: deposition" in text and "| reduced_samples_per_s | 1.5e+06 |" in text
    assert lines == [f"accuracy tables -> {out}"]
