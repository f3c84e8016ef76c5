"""The full bed-flow model: the hybrid sliding-mode integrator against independent computations."""

import math

import numpy as np
import pytest
from scipy import integrate, optimize

import granular
from granular import Parameters, Scene, _full, flat_ensemble, full, reduced
from granular import closures as cl

P0 = Parameters()
ALPHA, MU_W, W, NU, E, C_HAT, Z, S, PSI = 0.4, 0.25, 19.0, 0.6, 0.6, 0.5, 5.0, 1e9, 0.2


def state(scene):
    a = flat_ensemble.flatten(P0, scene)
    red = {k: v[0] for k, v in reduced.evaluate(a, 64).items()}
    return a, red, full.parameter_matrix(a, "isothermal")[0]


def rates(phi1):
    tan1, cos1 = np.tan(np.deg2rad(phi1)), np.cos(np.deg2rad(phi1))

    def Q(H):
        return cl.flux_at_stress_ratio(H, ALPHA, cos1, ALPHA, MU_W, W, NU, E, C_HAT)

    def erosion(t, y):
        q, H = y
        return [cl.momentum_source(H, tan1, cos1, ALPHA, MU_W, W, NU), cl.erosion_speed(H, cos1, Z, S, PSI, 0.0)]

    def deposition(t, y):
        q, H = y
        mu = cl.basal_stress_ratio(q, H, cos1, ALPHA, MU_W, W, NU, E, C_HAT)
        return [
            cl.momentum_source(H, tan1, cos1, mu, MU_W, W, NU),
            -cl.deposition_speed_isothermal(H, mu, cos1, E, C_HAT),
        ]

    def sliding(t, y):
        (H,) = y
        C = cl.manifold_flux_coefficient(cos1, NU, E, C_HAT)
        return [cl.momentum_source(H, tan1, cos1, ALPHA, MU_W, W, NU) / cl.manifold_flux_slope(H, C, ALPHA, MU_W / W)]

    return Q, erosion, deposition, sliding


@pytest.mark.parametrize("phi0, phi1", [(28.0, 29.0), (28.0, 27.0)])
def test_full_trajectory_equals_modewise_scipy_reference(phi0, phi1):
    # Independent reference: scipy DOP853 in the off-surface mode with an event at mu_b = alpha,
    # then the sliding equation dH/dt = F(H) / Q'(H); compare t_bed and q(t) from the project's solver.
    scene = Scene.step(phi0, phi1)
    a, red, _ = state(scene)
    Q, erosion, deposition, sliding = rates(phi1)
    q0, H0 = red["q0"], red["H0"]
    off = erosion if phi1 > phi0 else deposition
    sign = 1.0 if phi1 > phi0 else -1.0

    def surface(t, y):
        return sign * (y[0] - Q(y[1]))

    surface.terminal = True
    first = integrate.solve_ivp(off, (0, 1.0), [q0, H0], method="DOP853", rtol=1e-13, atol=1e-16, events=surface)
    t_bed = first.t_events[0][0]
    H_bed = first.y_events[0][0][1]
    times = np.array([1.0, 10.0, 50.0, 150.0])
    second = integrate.solve_ivp(
        sliding, (t_bed, 200.0), [H_bed], method="DOP853", rtol=1e-13, atol=1e-14, t_eval=times
    )
    q_ref = Q(second.y[0])
    traj = granular.simulate(scene, P0, fidelity="full", times=times, rtol=1e-11)
    assert traj.attrs["t_bed"] == pytest.approx(t_bed, rel=1e-7)
    assert np.allclose(traj.q.values, q_ref, rtol=1e-9)
    assert np.all(traj.mode.values == _full.MODE_S)


def test_erosion_branch_closed_form_equals_ode():
    _, red, P = state(Scene.from_rest(28.85))
    _, erosion, _, _ = rates(28.85)
    t = np.array([1e-9, 1e-8, 1e-7, 4e-7])
    q_cf, H_cf = np.array([_full.erosion_branch(ti, 0.0, 0.0, P) for ti in t]).T
    # start the ODE from the closed form at its first point (H = 0 is not Lipschitz)
    sol = integrate.solve_ivp(
        erosion, (t[0], t[-1]), [q_cf[0], H_cf[0]], t_eval=t, method="DOP853", rtol=1e-13, atol=1e-30
    )
    assert np.allclose(sol.y[1], H_cf, rtol=1e-10)
    assert np.allclose(sol.y[0], q_cf, rtol=1e-9)
    # Eq. (27) with zero initial depth: H = (5/6 A_e t)^(6/5)
    A_e = cl.erosion_coefficient(np.cos(np.deg2rad(28.85)), Z, S, PSI, 0.0)
    assert np.allclose(H_cf, (5 / 6 * A_e * t) ** 1.2, rtol=1e-13)


@pytest.mark.parametrize(
    "scene", [Scene.step(28, 29), Scene.step(28, 27), Scene.from_rest(28.85), Scene.arrest(28, 21)]
)
def test_converges_under_tolerance_refinement(scene):
    ref = granular.timescales(scene, P0, fidelity="full", rtol=1e-13).t_flow.item()
    rtols = (1e-5, 1e-7, 1e-9, 1e-11)
    errs = [abs(granular.timescales(scene, P0, fidelity="full", rtol=r).t_flow.item() - ref) / ref for r in rtols]
    # the global error is bounded by a modest multiple of the local tolerance, all the way down
    for r, err in zip(rtols, errs, strict=True):
        assert err <= 100 * r
    assert errs[-1] <= 1e-9


@pytest.mark.parametrize("scene", [Scene.step(28, 29), Scene.step(28, 27)])
def test_no_chatter_at_rtol_1e_10(scene):
    traj = granular.simulate(scene, P0, fidelity="full", t_end=300, n_out=3001, rtol=1e-10)
    # one switch onto the surface, then it stays there: mu_b = alpha to round-off
    assert traj.attrs["n_switch"] == 1
    assert traj.attrs["n_steps"] < 500
    sliding = traj.mode.values == _full.MODE_S
    assert sliding[1:].all()
    assert np.max(np.abs(traj.mu_b.values[sliding] - ALPHA)) < 1e-12
    assert np.all(np.isfinite(traj.q.values))


def test_from_rest_does_not_depend_on_how_t0_is_left(monkeypatch):
    results = []
    for handover in (1e-12, 1e-9, 1e-6, 1e-2, 10.0):
        monkeypatch.setattr(full, "FROM_REST_HANDOVER", handover)
        r = granular.timescales(Scene.from_rest(28.85), P0, fidelity="full", rtol=1e-11)
        results.append((r.t_flow.item(), r.t_bed.item()))
    t_flow, t_bed = np.array(results).T
    assert np.ptp(t_flow) <= 1e-10 * t_flow[0]
    assert np.ptp(t_bed) <= 1e-7 * t_bed[0]


def test_from_rest_power_laws():
    # Reduced model: q ~ t^(5/3) near t = 0 (Eq. 33 with H^(5/2) in Eq. 14). Full model: the bed wave
    # erodes first, H ~ t^(6/5) (Eq. 27) and q ~ t^(11/5), until mu_b falls to alpha.
    t = np.logspace(-8, -6, 5)
    red = granular.simulate(Scene.from_rest(28.85), P0, fidelity="reduced", times=t)
    slope = np.polyfit(np.log(t), np.log(red.q.values), 1)[0]
    assert slope == pytest.approx(5 / 3, rel=1e-3)
    full = granular.simulate(Scene.from_rest(28.85), P0, fidelity="full", times=t[:1] / 100 * np.array([1, 2, 4]))
    slope = np.polyfit(np.log(full.time.values), np.log(full.q.values), 1)[0]
    assert slope == pytest.approx(11 / 5, rel=1e-3)
    assert np.all(full.mode.values == _full.MODE_E) and np.all(full.mu_b.values > ALPHA)


def test_arrest_reaches_zero_depth():
    sc = Scene.arrest(28.0, 21.0)
    red = granular.timescales(sc, P0, fidelity="reduced")
    full = granular.timescales(sc, P0, fidelity="full")
    assert red.status.item() == 1 and full.status.item() == 1 and red.valid.item()
    assert 0 < red.t_flow.item() < red.t_arrest.item()
    # the full model calls the flow arrested when the flux is a millionth of q0, a little before zero
    assert full.t_arrest.item() == pytest.approx(red.t_arrest.item(), rel=3e-3)
    assert full.t_arrest.item() <= red.t_arrest.item()
    traj = granular.simulate(sc, P0, fidelity="full", t_end=60, n_out=601)
    assert traj.q.values[-1] == 0.0 and traj.H.values[-1] == 0.0
    assert np.all(np.diff(traj.q.values) <= 0)
    assert traj.b.values[-1] == pytest.approx(traj.attrs["H0"])  # the whole layer is deposited
    assert full.deposit.item() == traj.attrs["H0"]


def test_exit_from_the_surface_when_the_bed_cannot_keep_up():
    # Arrest: near H -> 0 the manifold asks dH/dt ~ -H^(-1/2) while the flow wave gives ~H^(1/2), so
    # below some depth sliding is not admissible and the state must leave the surface into deposition.
    sc = Scene.arrest(28.0, 21.0)
    _, red, P = state(sc)

    def gap(h):
        return _full.sliding_speed(h, P) + _full.deposition_speed(h, ALPHA, P)

    H_exit = optimize.brentq(gap, 1e-8, 1.0, xtol=1e-15)
    t = np.linspace(red["t_arrest"] - 0.5, red["t_arrest"], 50001)
    # floors far below the exit depth, so that the exit is what ends the sliding
    problem = full.Problem(
        P,
        full.Start(0.0, red["q0"], red["H0"], full.MODE_DEPOSITION),
        q_inf=0.0,
        dq_target=red["q0"] / math.e,
        allow_erosion=False,
        allow_deposition=True,
        H_floor=1e-12,
        q_floor=1e-14,
        rtol=1e-10,
        max_steps=10**6,
    )
    run = problem.integrate(t)
    assert run.ok and run.status == _full.OK
    H, mode = run.H, run.mode
    dep = np.flatnonzero(mode == _full.MODE_D)
    assert dep.size > 0
    first = dep[0]
    assert H[first] <= H_exit and H[first - 1] >= H_exit * 0.99
    assert np.all(mode[:first] == _full.MODE_S)


def test_full_kernel_counts_match_a_single_run():
    # the ensemble kernel and simulate run the same integrator: same t_flow to the last bit
    sc = Scene.step(28.0, 29.0)
    ens = granular.timescales(sc, P0, fidelity="full", rtol=1e-9)
    traj = granular.simulate(sc, P0, fidelity="full", t_end=ens.t_flow.item() * 1.5, rtol=1e-9)
    assert traj.attrs["t_flow"] == ens.t_flow.item()
    assert math.isfinite(traj.attrs["t_bed"])


def test_step_problem_is_what_simulate_and_the_ensemble_run():
    """One setup of the full model: its Result names what simulate and timescales report, to the last bit."""
    sc = Scene.step(28.0, 29.0)
    a, red, P = state(sc)
    t_e = float(flat_ensemble.wave_time(a, sc, "isothermal")[0])
    times = np.linspace(0.0, 300.0, 301)
    run = full.step_problem(P, red["q0"], red["H0"], red["q_inf"], red["H_inf"], t_e, True, rtol=1e-9).integrate(times)
    traj = granular.simulate(sc, P0, fidelity="full", times=times, rtol=1e-9)
    np.testing.assert_array_equal(run.q, traj.q.values)
    np.testing.assert_array_equal(run.mode, traj.mode.values)
    assert (run.t_flow, run.t_bed, run.n_steps, run.n_switch) == (
        traj.attrs["t_flow"],
        traj.attrs["t_bed"],
        traj.attrs["n_steps"],
        traj.attrs["n_switch"],
    )
    assert run.n_eval_erosion > 0 and run.n_eval_deposition == 0 and run.n_eval_sliding > 0
    assert run.t_final == pytest.approx(300.0) and math.isnan(run.t_arrest)


def test_a_start_the_scene_cannot_make_is_reported_not_integrated():
    # an erosion step starts in the erosion mode; without the bed wave the run must refuse, as the ensemble does
    sc = Scene.step(28.0, 29.0)
    a, red, P = state(sc)
    t_e = float(flat_ensemble.wave_time(a, sc, "isothermal")[0])
    start = full.start(P, red["q0"], red["H0"], t_e, allow_erosion=False, allow_deposition=True)
    assert start.mode == full.MODE_EROSION and start.status == 7  # full_model_needed_an_effect_the_scene_lacks
    run = full.Problem(P, start, red["q_inf"], full.flux_target(red["q0"], red["q_inf"]), False, True).integrate(
        np.linspace(0.0, 10.0, 11)
    )
    assert not run.ok and run.status == 7 and run.n_steps == 0
    assert np.all(np.isnan(run.q)) and math.isnan(run.t_flow)
    assert granular.STATUS[run.status] == "full_model_needed_an_effect_the_scene_lacks"
