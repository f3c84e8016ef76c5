"""Trajectories q(t), b(t), H(t), mu_b(t) of one parameter set after a step change of slope."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from . import _full, _reduced
from . import closures as cl
from .model import (
    DEFAULT_QUADRATURE_NODES,
    FLUX_UNITS,
    FROM_REST_HANDOVER,
    LENGTH_UNITS,
    STATUS,
    TIME_UNITS,
    _flat,
    _parameter_matrix,
    _reduced_eval,
    _status,
    _wave_scales,
)
from .parameters import Parameters
from .scenes import Scene, check_fidelity, check_wave_speed

MODE_NAMES = {_full.MODE_D: "deposition", _full.MODE_S: "sliding", _full.MODE_E: "erosion"}


def simulate(
    scene: Scene,
    params: Parameters | None = None,
    fidelity: str = "full",
    wave_speed: str = "isothermal",
    t_end: float = 300.0,
    *,
    times=None,
    n_out: int = 601,
    rtol: float = 1e-8,
    max_steps: int = 2_000_000,
) -> xr.Dataset:
    """Integrate one parameter set of a scene and return the trajectory as an xarray.Dataset.

    ``fidelity="full"`` integrates the switching bed-flow system (Eq. 23 with 19/20);
    ``"reduced"`` integrates Eq. (33) with the bed on the slow manifold, jumping there at t = 0+.
    Output at ``times`` (default ``n_out`` points on [0, t_end]). Variables: ``q`` flux,
    ``H`` depth h - b, ``b`` bed position (b = 0 before the step, free surface fixed at h = H0),
    ``mu_b`` basal stress ratio Eq. (14), and ``mode`` (full: -1 deposition, 0 sliding on
    mu_b = alpha, 1 erosion). mu_b is undefined (NaN) only where H = 0 (t = 0 from rest).
    At ``reduced`` fidelity the bed sits on the manifold from t = 0+, so the output at t = 0 is the
    state just after that jump (b(0) = H0 - H*(q0), not 0); the full model starts from b = 0.
    """
    check_fidelity(fidelity)
    check_wave_speed(wave_speed)
    if fidelity == "closed_form":
        raise ValueError("simulate: fidelity = 'closed_form' has no trajectory; use 'reduced' or 'full'")
    params = Parameters() if params is None else params
    if params.size != 1:
        raise ValueError(f"simulate: needs one parameter set, got shape {params.shape}; use timescales for ensembles")
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"simulate: t_end = {t_end!r} is outside the allowed range t_end > 0")
    if not (1e-14 <= rtol <= 1e-2):
        raise ValueError(f"simulate: rtol = {rtol!r} is outside the allowed range 1e-14 <= rtol <= 1e-2")
    t_out = np.linspace(0.0, t_end, int(n_out)) if times is None else np.asarray(times, dtype=float)
    if t_out.ndim != 1 or t_out.size == 0 or np.any(np.diff(t_out) < 0) or t_out[0] < 0:
        raise ValueError("simulate: times must be a non-empty, non-decreasing 1-D array of t >= 0")
    a = _flat(params, scene)
    code = int(_status(a, scene)[0])
    if code > 1:
        raise ValueError(f"simulate: this parameter set lies outside the model: {STATUS[code]}")
    red = {k: v[0] for k, v in _reduced_eval(a, DEFAULT_QUADRATURE_NODES).items()}
    P = _parameter_matrix(a, wave_speed)[0]
    q_inf = float(red["q_inf"])
    dq_target = abs(float(red["q0"]) - q_inf) / math.e
    erosion = scene.regime == "erosion"
    arrest = red["H_inf"] <= 0.0
    H_floor = _full.ARREST_FLOOR * red["H0"] if arrest else 0.0
    q_floor = _full.ARREST_FLOOR * red["q0"] if arrest else 0.0
    t_int = t_out[-1]
    q = np.full(t_out.size, np.nan)
    H = np.full(t_out.size, np.nan)
    mode = np.zeros(t_out.size, dtype=np.int64)
    H0 = float(red["H0"])
    if fidelity == "full":
        if H0 <= 0.0:
            t_h = FROM_REST_HANDOVER * float(_wave_scales(a, scene, wave_speed)["t_e"][0])
            t0, q_s, H_s = _full.from_rest_start(t_h, P)
            early = t_out < t0
            for j in np.flatnonzero(early):
                q[j], H[j] = _full.erosion_branch(t_out[j], 0.0, 0.0, P)
            mode[early] = _full.MODE_E
            mode0 = _full.MODE_E
        else:
            t0, q_s, H_s = 0.0, float(red["q0"]), H0
            sig = q_s - _full.manifold_flux(H_s, P)
            mode0 = _full.MODE_E if sig > 0 else (_full.MODE_D if sig < 0 else _full.MODE_S)
    else:
        # reduced: the bed jumps to the manifold at t = 0+; from rest the first stretch is the
        # exact quadrature t(H) of Eq. (33), which has no singularity (q ~ t^(5/3)).
        H_s = float(red["H_start"])
        t0 = 0.0
        if H_s <= 0.0:
            H_s = 1e-6 * float(red["H_inf"])
            x, w = _reduced.gauss_legendre(DEFAULT_QUADRATURE_NODES)
            Hv = float(cl.steady_depth(a["tan1"][0], a["alpha"][0], a["mu_w"][0], a["W"][0]))
            t0 = _reduced.manifold_time(0.0, Hv, H_s, Hv - H_s, Hv, float(red["tau_lin"]), x, w, *_manifold_args(P))
            early = t_out < t0
            q[early] = 0.0
            H[early] = 0.0
            # inside the first stretch, H follows from inverting the same quadrature
            for j in np.flatnonzero(early & (t_out > 0)):
                H[j] = _invert_manifold_time(t_out[j], H_s, Hv, float(red["tau_lin"]), x, w, P)
                q[j] = _full.manifold_flux(H[j], P)
        q_s = _full.manifold_flux(H_s, P)
        mode0 = _full.MODE_S
    if H0 <= 0.0 and t_out[0] == 0.0:
        q[0], H[0] = 0.0, 0.0
    rest = t_out >= t0
    sub_t = np.ascontiguousarray(t_out[rest])
    q_sub = np.full(sub_t.size, np.nan)
    H_sub = np.full(sub_t.size, np.nan)
    m_sub = np.zeros(sub_t.size, dtype=np.int64)
    res = _full.integrate(
        q_s,
        H_s,
        t0,
        mode0,
        P,
        max(t_int, t0),
        float(rtol),
        q_inf,
        dq_target,
        erosion and fidelity == "full",
        (not erosion) and fidelity == "full",
        H_floor,
        q_floor,
        False,
        sub_t,
        q_sub,
        H_sub,
        m_sub,
        int(max_steps),
    )
    status, t_flow, t_bed, t_final = res[0], res[1], res[2], res[3]
    if status != 0:
        raise RuntimeError(f"simulate: the integrator stopped at t = {t_final:.6g}: {STATUS[status]}")
    q[rest], H[rest], mode[rest] = q_sub, H_sub, m_sub
    if arrest and res[9] == res[9]:  # arrested: depth zero from t_arrest on
        after = t_out > res[9]
        q[after], H[after] = 0.0, 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        mub = np.where(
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
    ds = xr.Dataset(
        {
            "q": ("time", q, {"long_name": "particle flux", "units": FLUX_UNITS}),
            "H": ("time", H, {"long_name": "flow depth h - b", "units": LENGTH_UNITS}),
            "b": (
                "time",
                H0 - H,
                {"long_name": "bed position (b = 0 at t = 0, free surface h = H0 fixed)", "units": LENGTH_UNITS},
            ),
            "mu_b": (
                "time",
                mub,
                {"long_name": "basal stress ratio, Eq. (14)", "units": "1", "comment": "undefined where H = 0"},
            ),
            "mode": (
                "time",
                mode.astype(np.int8),
                {
                    "long_name": "bed mode",
                    "flag_values": np.array(list(MODE_NAMES), dtype=np.int8),
                    "flag_meanings": " ".join(MODE_NAMES.values()),
                },
            ),
        },
        coords={"time": ("time", t_out, {"long_name": "time since the step", "units": TIME_UNITS})},
    )
    ds.attrs.update(
        scene=scene.label(),
        fidelity=fidelity,
        effects=", ".join(scene.effects(fidelity, wave_speed)),
        rtol=float(rtol),
        t_flow=float(t_flow),
        q0=float(red["q0"]),
        q_inf=q_inf,
        H0=H0,
        H_inf=float(red["H_inf"]),
        n_steps=int(res[6]),
        n_switch=int(res[7]),
    )
    if scene.regime == "deposition":
        ds.attrs["wave_speed"] = wave_speed
    if fidelity == "full":
        ds.attrs["t_bed"] = float(t_bed)
    if arrest:
        ds.attrs["t_arrest"] = float(res[9])
    return ds


def _manifold_args(P):
    """(C, alpha, m, rate) of _reduced.manifold_time from a full-model parameter vector."""
    m = P[_full.P_MUW] / P[_full.P_W]
    return P[_full.P_C], P[_full.P_ALPHA], m, P[_full.P_NU] * P[_full.P_COS1] * m


def _invert_manifold_time(t, H_hi, Hv, tau, x, w, P):
    """H in (0, H_hi) with manifold_time(0 -> H) = t, by bisection on the monotone quadrature."""
    args = _manifold_args(P)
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
