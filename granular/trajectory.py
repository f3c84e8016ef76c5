"""Trajectories q(t), b(t), H(t), mu_b(t) of one parameter set after a step change of slope."""

from __future__ import annotations

import numpy as np
import xarray as xr

from . import _reduced, flat_ensemble, full, input_rules, reduced, units
from . import closures as cl
from .model import FLUX_UNITS, LENGTH_UNITS, STATUS, TIME_UNITS, checked_scene_and_parameters
from .parameters import Parameters
from .reduced import DEFAULT_QUADRATURE_NODES
from .scenes import FIDELITIES, RTOL_RANGE, WAVE_SPEEDS, Scene, check_fidelity, check_wave_speed

MODE_NAMES = full.MODE_NAMES
#: Allowed output point counts (default times) and integrator step limits (an int64 in the kernel).
N_OUT_RANGE = (2, 100_000_000)
MAX_STEPS_RANGE = (1, 2**63 - 1)


@input_rules.keyword_options(fidelity=FIDELITIES, wave_speed=WAVE_SPEEDS)
def simulate(
    scene: Scene,
    params: Parameters | None = None,
    *,
    fidelity: str = "full",
    wave_speed: str = "isothermal",
    t_end: float = 300.0,
    times=None,
    n_out: int = 601,
    rtol: float = 1e-8,
    max_steps: int = 2_000_000,
) -> xr.Dataset:
    """Integrate one parameter set of a scene and return the trajectory as an xarray.Dataset.

    ``fidelity="full"`` integrates the switching bed-flow system (Eq. 23 with 19/20);
    ``"reduced"`` integrates Eq. (33) with the bed on the slow manifold, jumping there at t = 0+.
    At ``reduced`` fidelity the bed sits on the manifold from t = 0+, so the output at t = 0 is the
    state just after that jump (b(0) = H0 - H*(q0), not 0); the full model starts from b = 0.

    Parameters
    ----------
    scene : Scene
        ``Scene.step(phi0, phi1)``, ``Scene.from_rest(phi1)`` or ``Scene.arrest(phi0, phi1)``, one slope.
    params : Parameters, optional
        One parameter set (paper values by default).
    fidelity : {"full", "reduced"}
        The model integrated. This and every option below are keyword-only (a positional one is a
        TypeError naming the call to write).
    wave_speed : {"isothermal", "isentropic"}
        Flow sound speed of the deposition wave (only deposition scenes use it).
    t_end : float
        End of the default output times, in (d/g)^(1/2) (0 < t_end, finite).
    times : array_like, optional
        Output times in (d/g)^(1/2): finite, non-negative, non-decreasing; replaces ``t_end``/``n_out``.
    n_out : int
        Number of default output times on [0, t_end] (2 to 1e8).
    rtol : float
        Relative tolerance of the integrator (1e-14 to 1e-2).
    max_steps : int
        Largest number of integrator steps (at least 1).

    Returns
    -------
    xarray.Dataset
        Over ``time``: ``q`` flux in d (g d)^(1/2), ``H`` depth h - b and ``b`` bed position in d
        (b = 0 before the step, free surface fixed at h = H0), ``mu_b`` basal stress ratio Eq. (14)
        (NaN only where H = 0, t = 0 from rest) and ``mode`` (full: -1 deposition, 0 sliding on
        mu_b = alpha, 1 erosion); ``t_flow``, ``q0``, ``q_inf``, ``H0``, ``H_inf`` and solver counts
        as attributes (``t_bed`` at full fidelity, ``t_arrest`` where the flow stops).

    Raises
    ------
    TypeError, ValueError
        An argument of the wrong type or out of range (the message names it, its value and the
        allowed range); a parameter set outside the model (e.g. an arrest scene whose flow does not
        arrest, tan phi1 > alpha, or a step whose flow arrests, tan phi1 <= alpha: ``Scene.arrest``).
    """
    params, t_out, rtol, max_steps = _checked(scene, params, fidelity, wave_speed, t_end, rtol, times, n_out, max_steps)
    a = flat_ensemble.flatten(params, scene)
    status = flat_ensemble.validity_status(a, scene)
    flat_ensemble.refuse_broken_regime(a, scene, status, "simulate: ")
    code = int(status[0])
    if code > 1:
        raise ValueError(f"simulate: this parameter set lies outside the model: {STATUS[code]}")
    red, problem, run = _integrate(a, scene, fidelity, wave_speed, t_out, rtol, max_steps)
    ds = _dataset(run, float(red["H0"]), _basal_stress_ratio(a, run.q, run.H))
    ds.attrs.update(_run_attrs(scene, fidelity, wave_speed, rtol, red, run, problem.arrests))
    return ds


def _integrate(a: dict, scene: Scene, fidelity: str, wave_speed: str, t_out, rtol: float, max_steps: int):
    """(reduced-model states, problem, run) of one parameter set integrated at ``fidelity`` to ``t_out``."""
    red = {k: v[0] for k, v in reduced.evaluate(a, DEFAULT_QUADRATURE_NODES).items()}
    P = full.parameter_matrix(a, wave_speed)[0]
    if fidelity == "full":
        t_wave = float(flat_ensemble.wave_time(a, scene, wave_speed)[0])
        problem = full.step_problem(
            P, red["q0"], red["H0"], red["q_inf"], red["H_inf"], t_wave, scene.regime == "erosion",
            rtol=rtol, max_steps=max_steps,
        )  # fmt: skip
        run = problem.integrate(t_out)
    else:
        problem, early = _reduced_problem(a, red, P, t_out, rtol, max_steps)
        run = problem.integrate(t_out)
        for j, (qj, Hj) in early.items():
            run.q[j], run.H[j] = qj, Hj
    if not run.ok:
        raise RuntimeError(f"simulate: the integrator stopped at t = {run.t_final:.6g}: {STATUS[run.status]}")
    if red["H0"] <= 0.0 and t_out[0] == 0.0:
        run.q[0], run.H[0] = 0.0, 0.0
    return red, problem, run


def _run_attrs(scene: Scene, fidelity: str, wave_speed: str, rtol: float, red: dict, run, arrests: bool) -> dict:
    """The global attributes of a :func:`simulate` trajectory: what was run, and what it measured."""
    attrs = {
        "scene": scene.label(),
        "fidelity": fidelity,
        "effects": ", ".join(scene.effects(fidelity, wave_speed)),
        "rtol": float(rtol),
        "t_flow": run.t_flow,
        **{k: float(red[k]) for k in ("q0", "q_inf", "H0", "H_inf")},
        "n_steps": run.n_steps,
        "n_switch": run.n_switch,
    }
    if scene.regime == "deposition":
        attrs["wave_speed"] = wave_speed
    if fidelity == "full":
        attrs["t_bed"] = run.t_bed
    if arrests:
        attrs["t_arrest"] = run.t_arrest
    return attrs


def _checked(scene, params, fidelity, wave_speed, t_end, rtol, times, n_out, max_steps):
    """The arguments of :func:`simulate` checked: (params, output times, rtol, max_steps)."""
    where = "simulate: "
    params = checked_scene_and_parameters(where, scene, params)
    check_fidelity(fidelity)
    check_wave_speed(wave_speed)
    if fidelity == "closed_form":
        raise ValueError("simulate: fidelity = 'closed_form' has no trajectory; use 'reduced' or 'full'")
    if params.size != 1:
        raise ValueError(f"simulate: needs one parameter set, got shape {params.shape}; use timescales for ensembles")
    if int(np.prod(scene.shape)) != 1:
        raise ValueError(f"simulate: needs one slope, got angles of shape {scene.shape}; use timescales for ensembles")
    t_end = input_rules.real_number(where, "t_end", t_end, 0.0, np.inf, lo_inc=False)
    rtol = input_rules.real_number(where, "rtol", rtol, *RTOL_RANGE)
    n_out = input_rules.integer(where, "n_out", n_out, *N_OUT_RANGE)
    max_steps = input_rules.integer(where, "max_steps", max_steps, *MAX_STEPS_RANGE)
    t_out = np.linspace(0.0, t_end, n_out) if times is None else input_rules.output_times(where, times)
    return params, t_out, rtol, max_steps


def _reduced_problem(a, red, P, t_out, rtol, max_steps):
    """The reduced model's run: the bed jumps to the manifold at t = 0+ and slides there.

    From rest the first stretch is the exact quadrature t(H) of Eq. (33), which has no singularity
    (q ~ t^(5/3)); it is not integrated. Returns the problem and ``{index: (q, H)}`` of the output
    times inside that stretch.
    """
    H_s = float(red["H_start"])
    t0 = 0.0
    early = {}
    if H_s <= 0.0:
        H_s = 1e-6 * float(red["H_inf"])
        x, w = _reduced.gauss_legendre(DEFAULT_QUADRATURE_NODES)
        Hv = float(cl.steady_depth(a["tan1"][0], a["alpha"][0], a["mu_w"][0], a["W"][0]))
        tau = float(red["tau_lin"])
        t0 = _reduced.manifold_time(0.0, Hv, H_s, Hv - H_s, Hv, tau, x, w, *full.manifold_coefficients(P))
        for j in np.flatnonzero(t_out < t0):
            # inside the first stretch, H follows from inverting the same quadrature
            H = _invert_manifold_time(t_out[j], H_s, Hv, tau, x, w, P) if t_out[j] > 0 else 0.0
            early[j] = (full.manifold_flux(H, P) if t_out[j] > 0 else 0.0, H)
    q_inf = float(red["q_inf"])
    H_floor, q_floor = full.arrest_floors(red["q0"], red["H0"], red["H_inf"])
    start = full.Start(t0, full.manifold_flux(H_s, P), H_s, full.MODE_SLIDING)
    problem = full.Problem(
        P, start, q_inf, full.flux_target(float(red["q0"]), q_inf), False, False, H_floor, q_floor,
        arrests=bool(red["H_inf"] <= 0.0), rtol=float(rtol), max_steps=int(max_steps),
    )  # fmt: skip
    return problem, early


def _basal_stress_ratio(a, q, H):
    """mu_b of Eq. (14) along a trajectory; NaN where H = 0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(
            H > 0.0,
            cl.basal_stress_ratio(
                q,
                np.where(H > 0, H, 1.0),
                a["cos1"][0],
                a["alpha"][0],
                a["mu_w"][0],
                a["W"][0],
                a["nu"][0],
                a["e"][0],
                a["c_hat"][0],
            ),
            np.nan,
        )


def _dataset(run: full.Result, H0: float, mub: np.ndarray) -> xr.Dataset:
    ds = xr.Dataset(
        {
            "q": ("time", run.q, {"long_name": "particle flux", **units.cf(FLUX_UNITS)}),
            "H": ("time", run.H, {"long_name": "flow depth h - b", **units.cf(LENGTH_UNITS)}),
            "b": (
                "time",
                H0 - run.H,
                {"long_name": "bed position (b = 0 at t = 0, free surface h = H0 fixed)", **units.cf(LENGTH_UNITS)},
            ),
            "mu_b": (
                "time",
                mub,
                {"long_name": "basal stress ratio, Eq. (14)", "units": "1", "comment": "undefined where H = 0"},
            ),
            "mode": (
                "time",
                run.mode.astype(np.int8),
                {
                    "long_name": "bed mode",
                    "flag_values": np.array(list(MODE_NAMES), dtype=np.int8),
                    "flag_meanings": " ".join(MODE_NAMES.values()),
                },
            ),
        },
        coords={"time": ("time", run.time, {"long_name": "time since the step", **units.cf(TIME_UNITS)})},
    )
    return units.name_scales(ds)


def _invert_manifold_time(t, H_hi, Hv, tau, x, w, P):
    """H in (0, H_hi) with manifold_time(0 -> H) = t, by bisection on the monotone quadrature."""
    args = full.manifold_coefficients(P)
    lo, hi = 0.0, H_hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        tm = _reduced.manifold_time(0.0, Hv, mid, Hv - mid, Hv, tau, x, w, *args)
        if tm < t:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    return 0.5 * (lo + hi)
