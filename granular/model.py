"""Public entry points: :func:`timescales` and :func:`simulate`, at three fidelities.

Definitions used throughout (also written into the output metadata):

* ``t_e`` (Eq. 28), ``t_d`` (Eq. 32): time for the bed wave (erosion) or the flow wave
  (deposition) alone to carry the depth from its phi0 to its phi1 steady value. ``t_d`` uses
  A_d of Eq. (30) with G_b at mu_b = alpha.
* ``tau_lin``: the linearised relaxation time of Eq. (33) at the final state,
  tau_lin = -1 / (d(dq/dt)/dq) at q_inf = Q'(H_inf) W / (nu cos(phi1) mu_w H_inf).
* ``t_flow``: the flux relaxation time, the first time at which
  |q(t) - q_inf| <= |q0 - q_inf| / exp(1), computed at the chosen fidelity (exp(1) is Euler's
  number, not the restitution coefficient). At ``closed_form`` it is tau_lin, its small-step limit.
* ``t_bed`` (full model only): the first time at which the bed reaches mu_b = alpha.
* ``t_arrest``: when tan(phi1) <= alpha, the time at which the flow depth reaches zero.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from . import _full, _reduced
from . import closures as cl
from .parameters import Parameters
from .scenes import Scene, check_fidelity, check_wave_speed

TIME_UNITS = "(d/g)^(1/2)"
LENGTH_UNITS = "d"
FLUX_UNITS = "d (g d)^(1/2)"

STATUS = {
    0: "flowing",
    1: "arrests",
    2: "final_slope_at_or_above_dense_limit_k",
    3: "initial_slope_at_or_above_dense_limit_k",
    4: "no_initial_flow_tan_phi0_at_or_below_alpha",
    5: "full_model_step_limit_reached",
    6: "full_model_left_its_domain",
    7: "full_model_needed_an_effect_the_scene_lacks",
    8: "reduced_model_root_not_converged",
    9: "full_model_did_not_relax_before_t_end",
}
VALID_STATUS = (0, 1)

DEFINITIONS = {
    "t_e": "Eq. (28): time for the bed pressure wave alone to carry H from its phi0 to its phi1 steady value",
    "t_d": "Eq. (32): time for the flow pressure wave alone to carry H from its phi0 to its phi1 steady value"
    " (A_d of Eq. 30 with G_b at mu_b = alpha)",
    "tau_lin": "linearised relaxation time of Eq. (33) at the final state: Q'(H_inf) W / (nu cos phi1 mu_w H_inf)",
    "t_flow": "flux relaxation time: first t with |q(t) - q_inf| <= |q0 - q_inf| / exp(1) (Euler's number)",
    "t_bed": "first time at which the bed reaches mu_b = alpha (full model)",
    "t_arrest": "time at which the flow depth reaches zero when tan phi1 <= alpha",
}

DEFAULT_QUADRATURE_NODES = 16  # round-off in t_flow and t_arrest already at 12 (tests)
FROM_REST_HANDOVER = 1e-6  # fraction of t_e spent on the exact erosion branch before integrating


def _flat(params: Parameters, scene: Scene) -> dict[str, np.ndarray]:
    arrs = {k: np.ascontiguousarray(v, dtype=float).ravel() for k, v in params.broadcast().items()}
    tan0, cos0, tan1, cos1 = scene.angles(arrs["alpha"])
    arrs.update(tan0=tan0, cos0=cos0, tan1=tan1, cos1=cos1)
    return arrs


def _status(a: dict[str, np.ndarray], scene: Scene) -> np.ndarray:
    k = cl.dense_limit_slope(a["e"])
    status = np.zeros(a["e"].shape, dtype=np.int8)
    status[a["tan1"] <= a["alpha"]] = 1
    if scene.kind != "from_rest":
        status[a["tan0"] <= a["alpha"]] = 4
        status[a["tan0"] >= k] = 3
    status[a["tan1"] >= k] = 2
    return status


def _subset(a: dict[str, np.ndarray], idx: np.ndarray) -> dict[str, np.ndarray]:
    return {k: np.ascontiguousarray(v[idx]) for k, v in a.items()}


def _steady_states(a) -> dict[str, np.ndarray]:
    """Closed-form states on valid samples: q0 (Eq. 24), H0, q_inf, H_inf (Eq. A4) and tau_lin."""
    args = (a["alpha"], a["mu_w"], a["W"])
    H0 = np.maximum(cl.steady_depth(a["tan0"], *args), 0.0)
    Hv = cl.steady_depth(a["tan1"], *args)
    H_inf = np.maximum(Hv, 0.0)
    rheo = (a["alpha"], a["mu_w"], a["W"], a["nu"], a["e"], a["c_hat"])
    q0 = np.where(H0 > 0.0, cl.initial_flux(a["tan0"], a["cos0"], *rheo), 0.0)
    C = cl.manifold_flux_coefficient(a["cos1"], a["nu"], a["e"], a["c_hat"])
    m = a["mu_w"] / a["W"]
    q_inf = np.where(H_inf > 0.0, cl.manifold_flux(H_inf, C, a["alpha"], m), 0.0)
    flowing = Hv > 0.0
    H_safe = np.where(flowing, Hv, 1.0)
    tau = cl.manifold_flux_slope(H_safe, C, a["alpha"], m) / (a["nu"] * a["cos1"] * m * H_safe)
    return {"q0": q0, "H0": H0, "q_inf": q_inf, "H_inf": H_inf, "tau_lin": np.where(flowing, tau, np.nan)}


def _wave_scales(a, scene: Scene, wave_speed: str) -> dict[str, np.ndarray]:
    """t_e and A_e (erosion scenes) or t_d and A_d (deposition scenes) on valid samples."""
    args = (a["alpha"], a["mu_w"], a["W"])
    if scene.regime == "erosion":
        A_e = cl.erosion_coefficient(a["cos1"], a["Z"], a["S"], a["psi"], a["xi"])
        return {"A_e": A_e, "t_e": cl.erosion_time(a["tan0"], a["tan1"], *args, A_e)}
    coeff = cl.deposition_coefficient_isothermal if wave_speed == "isothermal" else cl.deposition_coefficient_isentropic
    A_d = coeff(a["cos1"], a["alpha"], a["e"], a["c_hat"])
    return {"A_d": A_d, "t_d": cl.deposition_time(a["tan0"], a["tan1"], *args, A_d)}


def _closed_form(a, scene: Scene, wave_speed: str) -> dict[str, np.ndarray]:
    """All closed-form quantities on valid samples: states, tau_lin, and t_e or t_d."""
    return {**_steady_states(a), **_wave_scales(a, scene, wave_speed)}


def _reduced_eval(a, nodes: int) -> dict[str, np.ndarray]:
    x, w = _reduced.gauss_legendre(nodes)
    out = np.empty((a["e"].size, 9))
    _reduced.reduced_kernel(
        a["tan0"],
        a["cos0"],
        a["tan1"],
        a["cos1"],
        a["alpha"],
        a["mu_w"],
        a["W"],
        a["nu"],
        a["e"],
        a["c_hat"],
        x,
        w,
        out,
    )
    return {
        "q0": out[:, 0],
        "H0": out[:, 1],
        "q_inf": out[:, 2],
        "H_inf": out[:, 3],
        "H_start": out[:, 4],
        "tau_lin": out[:, 5],
        "t_flow": out[:, 6],
        "t_arrest": out[:, 7],
        "converged": out[:, 8] > 0.5,
    }


def _parameter_matrix(a, wave_speed: str) -> np.ndarray:
    n = a["e"].size
    P = np.empty((n, _full.N_PAR))
    P[:, _full.P_TAN1] = a["tan1"]
    P[:, _full.P_COS1] = a["cos1"]
    P[:, _full.P_ALPHA] = a["alpha"]
    P[:, _full.P_MUW] = a["mu_w"]
    P[:, _full.P_W] = a["W"]
    P[:, _full.P_NU] = a["nu"]
    P[:, _full.P_E] = a["e"]
    P[:, _full.P_CHAT] = a["c_hat"]
    P[:, _full.P_Z] = a["Z"]
    P[:, _full.P_S] = a["S"]
    P[:, _full.P_PSI] = a["psi"]
    P[:, _full.P_XI] = a["xi"]
    P[:, _full.P_ISEN] = 1.0 if wave_speed == "isentropic" else 0.0
    P[:, _full.P_C] = cl.manifold_flux_coefficient(a["cos1"], a["nu"], a["e"], a["c_hat"])
    H_v = cl.steady_depth(a["tan1"], a["alpha"], a["mu_w"], a["W"])
    P[:, _full.P_HREF] = np.maximum(H_v, 0.0)
    P[:, _full.P_DHV] = P[:, _full.P_HREF] - H_v
    return P


def _full_eval(a, scene: Scene, wave_speed: str, rtol: float, red: dict, t_wave: np.ndarray) -> dict[str, np.ndarray]:
    n = a["e"].size
    P = _parameter_matrix(a, wave_speed)
    arrest = red["H_inf"] <= 0.0
    t_red = np.where(arrest, red["t_arrest"], red["t_flow"])
    t_end = 50.0 * t_red + 100.0 * t_wave
    erosion = scene.regime == "erosion"
    allow_e = np.full(n, erosion)
    allow_d = np.full(n, not erosion)
    dq_target = np.abs(red["q0"] - red["q_inf"]) / math.e
    handover = FROM_REST_HANDOVER * t_wave
    out = np.zeros((n, 9))
    counts = np.zeros((n, 3), dtype=np.int64)
    _full.full_kernel(
        red["q0"],
        red["H0"],
        P,
        t_end,
        float(rtol),
        red["q_inf"],
        dq_target,
        allow_e,
        allow_d,
        arrest,
        handover,
        out,
        counts,
    )
    status = out[:, 0].astype(np.int8)
    status[(status == 0) & np.isnan(out[:, 1])] = 9
    return {
        "status": status,
        "t_flow": out[:, 1],
        "t_bed": out[:, 2],
        "t_arrest": out[:, 8],
        "n_steps": out[:, 6].astype(np.int64),
        "n_switch": out[:, 7].astype(np.int64),
        "n_eval_deposition": counts[:, 0],
        "n_eval_sliding": counts[:, 1],
        "n_eval_erosion": counts[:, 2],
    }


_ATTRS = {
    "q0": ("flux before the step, Eq. (24)", FLUX_UNITS),
    "H0": ("flow depth before the step, h - b at t = 0", LENGTH_UNITS),
    "q_inf": ("final steady flux at phi1", FLUX_UNITS),
    "H_inf": ("final steady flow depth at phi1, Eq. (A4)", LENGTH_UNITS),
    "eroded_depth": ("depth of bed eroded by the end, H_inf - H0", LENGTH_UNITS),
    "deposit": ("thickness deposited on the bed by the end, H0 - H_inf (all of H0 on arrest)", LENGTH_UNITS),
    "t_e": ("erosion time scale, Eq. (28)", TIME_UNITS),
    "t_d": ("deposition time scale, Eq. (32)", TIME_UNITS),
    "A_e": ("erosion coefficient A_e, Eq. (26) derived from Eq. (19)", "(g d)^(1/2) d^(-1/6)"),
    "A_d": ("deposition coefficient A_d, Eq. (30) at mu_b = alpha", "(g d)^(1/2) d^(-1/2)"),
    "tau_lin": ("linearised flux relaxation time of Eq. (33) at the final state", TIME_UNITS),
    "t_flow": ("flux relaxation time (first e-folding of |q - q_inf|)", TIME_UNITS),
    "t_bed": ("time for the bed to first reach mu_b = alpha", TIME_UNITS),
    "t_arrest": ("arrest time (flow depth reaches zero)", TIME_UNITS),
    "n_steps": ("integrator steps of the full model", "1"),
    "n_switch": ("mode changes of the full model (surface reached or left)", "1"),
    "n_eval_erosion": ("right-hand-side evaluations in the erosion mode", "1"),
    "n_eval_deposition": ("right-hand-side evaluations in the deposition mode", "1"),
    "n_eval_sliding": ("right-hand-side evaluations on the sliding surface", "1"),
}


def timescales(
    scene: Scene,
    params: Parameters | None = None,
    wave_speed: str = "isothermal",
    fidelity: str = "reduced",
    *,
    rtol: float = 1e-8,
    quadrature_nodes: int = DEFAULT_QUADRATURE_NODES,
) -> xr.Dataset:
    """Time scales of a scene for one parameter set or a whole ensemble.

    Parameters
    ----------
    scene : Scene
        ``Scene.step(phi0, phi1)``, ``Scene.from_rest(phi1)`` or ``Scene.arrest(phi0, phi1)``.
    params : Parameters, optional
        Paper values by default; array fields evaluate an ensemble in one call.
    wave_speed : {"isothermal", "isentropic"}
        Flow sound speed of the deposition wave (only deposition scenes use it).
    fidelity : {"closed_form", "reduced", "full"}
        ``closed_form``: Eqs. (28)/(32) and tau_lin (t_flow = tau_lin). ``reduced``: Eq. (33) on
        the slow manifold by quadrature. ``full``: the switching bed-flow system.
    rtol : float
        Relative tolerance of the full-model integrator.
    quadrature_nodes : int
        Gauss-Legendre nodes of the reduced-model quadrature.

    Returns
    -------
    xarray.Dataset
        ``q0, H0, q_inf, H_inf, tau_lin, t_flow`` and ``t_e`` (erosion scenes) or ``t_d``
        (deposition scenes, with ``t_arrest``); ``t_bed`` and solver counters at ``full``.
        ``valid`` is True where the sample lies inside the model; ``status`` says why not (CF
        flag_values / flag_meanings). Values of invalid samples are NaN and explained there.
        Definitions: see the module docstring and each variable's ``definition`` attribute.
    """
    check_fidelity(fidelity)
    check_wave_speed(wave_speed)
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a granular.Scene, got {type(scene).__name__}")
    params = Parameters() if params is None else params
    if not (isinstance(rtol, float | int) and 1e-14 <= rtol <= 1e-2):
        raise ValueError(f"rtol = {rtol!r} is outside the allowed range 1e-14 <= rtol <= 1e-2")
    if not (isinstance(quadrature_nodes, int) and 2 <= quadrature_nodes <= 1000):
        raise ValueError(f"quadrature_nodes = {quadrature_nodes!r} is outside the allowed range 2..1000")
    a = _flat(params, scene)
    status = _status(a, scene)
    good = np.flatnonzero(status <= 1)
    sub = _subset(a, good)
    values = _wave_scales(sub, scene, wave_speed)
    if fidelity == "closed_form":
        values.update(_steady_states(sub))
        values["t_flow"] = values["tau_lin"].copy()
    else:
        red = _reduced_eval(sub, quadrature_nodes)
        bad = ~red.pop("converged")
        status[good[bad]] = 8
        values.update({k: red[k] for k in ("q0", "H0", "q_inf", "H_inf", "tau_lin", "t_flow")})
        if scene.regime == "deposition":
            values["t_arrest"] = red["t_arrest"]
        if fidelity == "full":
            t_wave = values["t_e"] if scene.regime == "erosion" else values["t_d"]
            full = _full_eval(sub, scene, wave_speed, rtol, red, t_wave)
            if scene.regime == "erosion":
                full.pop("t_arrest")  # an erosion scene cannot arrest
            code = full.pop("status")
            status[good[code != 0]] = code[code != 0]
            values.update(full)
    # what the bed gains (deposition, the whole layer on arrest) or loses (erosion) by the end
    if scene.regime == "erosion":
        values["eroded_depth"] = values["H_inf"] - values["H0"]
    else:
        values["deposit"] = values["H0"] - values["H_inf"]
    n = a["e"].size
    shape = params.shape
    dims = _dims(shape)
    ds = xr.Dataset()
    for name, v in values.items():
        fill = np.nan if v.dtype.kind == "f" else 0
        full_arr = np.full(n, fill, dtype=v.dtype)
        full_arr[good] = v
        if v.dtype.kind == "f":
            full_arr[status > 1] = np.nan
        long_name, units = _ATTRS[name]
        attrs = {"long_name": long_name, "units": units}
        if name in DEFINITIONS:
            attrs["definition"] = DEFINITIONS[name]
        ds[name] = (dims, full_arr.reshape(shape), attrs)
    ds["status"] = (
        dims,
        status.reshape(shape),
        {
            "long_name": "validity status of the sample",
            "flag_values": np.array(list(STATUS), dtype=np.int8),
            "flag_meanings": " ".join(STATUS.values()),
        },
    )
    ds["valid"] = (dims, np.isin(status, VALID_STATUS).reshape(shape), {"long_name": "sample lies inside the model"})
    ds.attrs.update(
        scene=scene.label(),
        scene_kind=scene.kind,
        regime=scene.regime,
        fidelity=fidelity,
        effects=", ".join(scene.effects(fidelity, wave_speed)),
        time_units=TIME_UNITS,
    )
    if scene.regime == "deposition":
        ds.attrs["wave_speed"] = wave_speed
    if fidelity == "full":
        ds.attrs["rtol"] = float(rtol)
    if fidelity != "closed_form":
        ds.attrs["quadrature_nodes"] = int(quadrature_nodes)
    return ds


def _dims(shape: tuple) -> tuple[str, ...]:
    if len(shape) == 0:
        return ()
    if len(shape) == 1:
        return ("sample",)
    return tuple(f"sample_{i}" for i in range(len(shape)))
