"""Hard cases that must stay numerically stable (numpy warnings are errors in this suite)."""

import numpy as np
import pytest

import granular
from granular import Parameters, Scene
from granular import closures as cl

FIDELITIES = ("closed_form", "reduced", "full")


def angle(tan_phi):
    return float(np.rad2deg(np.arctan(tan_phi)))


def wave_time(r):
    return r.t_e.item() if "t_e" in r else r.t_d.item()


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_final_slope_within_1e6_of_k(fidelity):
    k = cl.dense_limit_slope(0.6)
    inside = granular.timescales(Scene.step(28.0, angle(k - 1e-6)), fidelity=fidelity)
    assert inside.valid.item()
    for name in ("t_e", "t_flow", "tau_lin", "q_inf"):
        assert np.isfinite(inside[name].item()) and inside[name].item() > 0
    outside = granular.timescales(Scene.step(28.0, angle(k + 1e-6)), fidelity=fidelity)
    assert not outside.valid.item() and outside.status.item() == 2
    assert np.isnan(outside.t_flow.item())


def test_final_slope_towards_alpha_from_above():
    t_flow, tau = [], []
    for gap in (1e-2, 1e-4, 1e-6, 1e-9):
        for fidelity in FIDELITIES:
            r = granular.timescales(Scene.step(28.0, angle(0.4 + gap)), fidelity=fidelity)
            assert r.valid.item() and r.status.item() == 0
            assert 0 < r.t_flow.item() < np.inf and 0 < r.tau_lin.item() < np.inf
        red = granular.timescales(Scene.step(28.0, angle(0.4 + gap)), fidelity="reduced")
        full = granular.timescales(Scene.step(28.0, angle(0.4 + gap)), fidelity="full")
        assert abs(full.t_flow.item() - red.t_flow.item()) <= 3 * wave_time(full)
        t_flow.append(red.t_flow.item())
        tau.append(red.tau_lin.item())
    # the final depth shrinks to zero: tau_lin ~ H_inf^(1/2) -> 0, t_flow tends to a finite limit
    assert tau[-1] / tau[-2] == pytest.approx(np.sqrt(1e-9 / 1e-6), rel=1e-2)
    assert np.all(np.diff(t_flow) < 0) and t_flow[-1] > 0.5 * t_flow[0]


@pytest.mark.parametrize("fidelity", ("reduced", "full"))
def test_final_slope_at_and_below_alpha_arrests(fidelity):
    for phi1 in (angle(0.4), angle(0.4 - 1e-9), 21.0, 10.0):
        r = granular.timescales(Scene.arrest(28.0, phi1), fidelity=fidelity)  # a step there is refused
        assert r.valid.item() and granular.STATUS[r.status.item()] == "arrests"
        assert 0 < r.t_flow.item() < r.t_arrest.item() < np.inf
        assert r.q_inf.item() == 0.0 and r.H_inf.item() == 0.0
        assert np.isnan(r.tau_lin.item())  # no linear relaxation onto q = 0; status says why


def test_restitution_towards_zero_and_one():
    for fidelity in FIDELITIES:
        r = granular.timescales(Scene.step(28.0, 29.0), Parameters(e=1e-9), fidelity=fidelity)
        assert r.valid.item() and np.isfinite(r.t_flow.item()) and r.t_flow.item() > 0
        # e -> 1: k(e) -> 0, every slope lies outside the dense theory, reported as such
        r = granular.timescales(Scene.step(28.0, 29.0), Parameters(e=1 - 1e-9), fidelity=fidelity)
        assert not r.valid.item() and r.status.item() == 2


def test_perfect_stick_and_poisson_ratio_near_half():
    base = granular.timescales(Scene.step(28.0, 29.0), Parameters(xi=0.0, psi=0.2), fidelity="full")
    stick = granular.timescales(Scene.step(28.0, 29.0), Parameters(xi=1.0, psi=0.2), fidelity="full")
    assert base.t_e.item() / stick.t_e.item() == pytest.approx(cl.stick_slip_speed_ratio(0.2), rel=1e-12)
    for psi in (0.499999, 0.5 - 1e-12):
        r = granular.timescales(Scene.step(28.0, 29.0), Parameters(xi=1.0, psi=psi), fidelity="full")
        assert r.valid.item() and np.isfinite(r.t_e.item()) and np.isfinite(r.t_flow.item())
        assert abs(r.t_flow.item() - base.t_flow.item()) < 3 * r.t_e.item() + 3 * base.t_e.item()


def test_shear_modulus_over_six_decades():
    S = np.logspace(6, 12, 13)
    r = granular.timescales(Scene.step(28.0, 29.0), Parameters(S=S), fidelity="full", rtol=1e-10)
    red = granular.timescales(Scene.step(28.0, 29.0), Parameters(S=S), fidelity="reduced")
    assert r.valid.all()
    # A_e ~ S^(1/2) S^(-1/6): t_e ~ S^(-1/3) exactly
    assert np.allclose(r.t_e.values * S ** (1 / 3), r.t_e.values[0] * S[0] ** (1 / 3), rtol=1e-12)
    assert np.all(np.diff(r.t_bed.values) < 0)
    assert np.all(np.abs(r.t_flow.values - red.t_flow.values) <= 3 * r.t_e.values)
    # the reduced model cannot see S at all
    assert np.ptp(red.t_flow.values) == 0.0


@pytest.mark.parametrize("sign", (1, -1))
def test_step_of_1e6_degree(sign):
    sc = Scene.step(28.0, 28.0 + sign * 1e-6)
    cf = granular.timescales(sc, fidelity="closed_form")
    red = granular.timescales(sc, fidelity="reduced")
    full = granular.timescales(sc, fidelity="full", rtol=1e-10)
    t_wave = wave_time(cf)
    assert 0 < t_wave < 1e-6
    # a 1e-6 deg step relaxes linearly: t_flow -> tau_lin
    assert red.t_flow.item() == pytest.approx(red.tau_lin.item(), rel=1e-5)
    assert full.valid.item() and full.t_flow.item() == pytest.approx(red.t_flow.item(), rel=1e-6)
    # t_e, t_d scale linearly with the step (no cancellation noise)
    cf2 = granular.timescales(Scene.step(28.0, 28.0 + sign * 2e-6), fidelity="closed_form")
    assert wave_time(cf2) / t_wave == pytest.approx(2.0, rel=1e-5)


def test_a_whole_hard_ensemble_at_once():
    rng = np.random.default_rng(11)
    n = 400
    p = Parameters(
        e=rng.uniform(1e-6, 0.64, n),
        xi=rng.uniform(0.0, 1.0, n),
        psi=rng.uniform(0.0, 0.4999, n),
        S=10 ** rng.uniform(6, 12, n),
        Z=rng.uniform(3.0, 7.0, n),
        c_hat=rng.uniform(0.2, 1.0, n),
    )
    for scene in (Scene.step(28.0, 29.0), Scene.step(28.0, 27.0), Scene.from_rest(29.5), Scene.arrest(28.0, 20.0)):
        r = granular.timescales(scene, p, fidelity="full")
        ok = r.valid.values
        assert ok.sum() > n // 2
        for name in ("t_flow", "t_bed"):
            v = r[name].values
            assert np.all(np.isfinite(v[ok])) and np.all(v[ok] >= 0)
            assert np.all(np.isnan(v[~ok]))
