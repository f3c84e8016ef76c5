"""An ensemble as flat arrays, and what follows from it in closed form, shared by every fidelity.

:func:`flatten` turns ``Parameters`` and a ``Scene`` into a dict of 1-D float arrays (the ten
parameters plus ``tan0, cos0, tan1, cos1`` of the slopes before and after the step), the form the
compiled kernels of :mod:`granular.reduced` and :mod:`granular.full` read. On those arrays:
:func:`validity_status` (the codes of :data:`granular.model.STATUS` that are decided before any
integration, one per rule of :mod:`granular.input_rules`) and :func:`refuse_broken_regime`,
:func:`steady_states` (Eqs. 24 and A4, tau_lin) and :func:`wave_scales` (t_e of Eq. 28 or t_d of
Eq. 32 with their coefficients).
"""

from __future__ import annotations

import numpy as np

from . import closures as cl
from . import input_rules, xarray_inputs
from .flag_codes import Status
from .parameters import Parameters
from .scenes import Scene

# validity codes decided here (the others come from the integrators; see granular.flag_codes.Status)
FLOWING, ARRESTS = Status.FLOWING, Status.ARRESTS
FINAL_AT_DENSE_LIMIT = Status.FINAL_SLOPE_AT_OR_ABOVE_DENSE_LIMIT_K
INITIAL_AT_DENSE_LIMIT = Status.INITIAL_SLOPE_AT_OR_ABOVE_DENSE_LIMIT_K
NO_INITIAL_FLOW = Status.NO_INITIAL_FLOW_TAN_PHI0_AT_OR_BELOW_ALPHA
DOES_NOT_ARREST = Status.FLOW_DOES_NOT_ARREST_IN_AN_ARREST_SCENE_TAN_PHI1_ABOVE_ALPHA
NO_FLOW_FROM_REST = Status.NO_FLOW_FROM_REST_TAN_PHI1_AT_OR_BELOW_ALPHA


def unlabelled(params: Parameters, scene: Scene) -> tuple[Parameters, Scene, xarray_inputs.Labels | None]:
    """The parameters and the scene with plain numpy fields, and the labels of the ensemble (None if no
    field or angle is an xarray.DataArray). Labelled fields and angles broadcast by dim name, so the
    numpy ones returned all have the ensemble's shape, in the labels' dim order."""
    values = {**params.as_dict(), "phi1": scene.phi1, "phi0": scene.phi0}
    values, labels = xarray_inputs.broadcast(values, "the parameters and the scene")
    if labels is None:
        return params, scene, None
    plain = {k: xarray_inputs.values_of(v) for k, v in values.items()}
    return (
        Parameters(**{n: plain[n] for n in Parameters.names()}),
        Scene(scene.kind, plain["phi1"], plain["phi0"]),
        labels,
    )


def flatten(params: Parameters, scene: Scene) -> dict[str, np.ndarray]:
    """The parameters broadcast to one flat float array each, with tan and cos of the scene's slopes.

    Array angles of the scene broadcast with the parameters: the ensemble has the shape of
    :func:`ensemble_shape`.
    """
    shape = ensemble_shape(params, scene)
    arrs = {
        k: np.ascontiguousarray(np.broadcast_to(v, shape), dtype=float).ravel() for k, v in params.broadcast().items()
    }
    tan0, cos0, tan1, cos1 = scene.angles(arrs["alpha"].reshape(shape))
    tan0, cos0, tan1, cos1 = (np.ascontiguousarray(x, dtype=float).ravel() for x in (tan0, cos0, tan1, cos1))
    arrs.update(tan0=tan0, cos0=cos0, tan1=tan1, cos1=cos1)
    return arrs


def ensemble_shape(params: Parameters, scene: Scene) -> tuple:
    """The shape of an ensemble: the parameters' shape broadcast with the scene's angles'."""
    try:
        return np.broadcast_shapes(params.shape, scene.shape)
    except ValueError:
        raise ValueError(
            f"the scene's angles (shape {scene.shape}) do not broadcast with the parameters (shape {params.shape})"
        ) from None


def validity_status(a: dict[str, np.ndarray], scene: Scene) -> np.ndarray:
    """Per sample, int8: 0 flowing, 1 arrests (tan phi1 <= alpha), 2/3 a slope at or above the dense
    limit k(e) of Eq. (16), 4 no flow before the step (tan phi0 <= alpha), 10 an arrest scene whose
    flow does not arrest (tan phi1 > alpha), 11 no flow after a start from rest (tan phi1 <= alpha).

    Each code is one rule of :mod:`granular.input_rules`; a later rule overrides an earlier one.
    """
    status = np.zeros(a["e"].shape, dtype=np.int8)
    status[input_rules.no_flow_after(a["tan1"], a["alpha"])] = ARRESTS
    if scene.kind == "arrest":
        status[input_rules.does_not_arrest(a["tan1"], a["alpha"])] = DOES_NOT_ARREST
    if scene.kind == "from_rest":
        status[input_rules.no_flow_after(a["tan1"], a["alpha"])] = NO_FLOW_FROM_REST
    else:
        status[input_rules.no_flow_before(a["tan0"], a["alpha"])] = NO_INITIAL_FLOW
        status[input_rules.at_or_above_dense_limit(a["tan0"], a["e"])] = INITIAL_AT_DENSE_LIMIT
    status[input_rules.at_or_above_dense_limit(a["tan1"], a["e"])] = FINAL_AT_DENSE_LIMIT
    return status


def refuse_broken_regime(a: dict[str, np.ndarray], scene: Scene, status: np.ndarray, where: str = "") -> None:
    """ValueError when every sample breaks the regime of its scene kind (status 10 or 11): a call that
    could only return NaN is a mistake in the call, not a result. Names phi1, tan phi1 and alpha.

    A step is refused when its flow arrests in any sample (rule :func:`granular.input_rules.no_flow_after`,
    status 1), as the study config refuses a step whose box arrests anywhere: those samples would
    come back valid, with numbers, under a kind that says the flow goes on.
    """
    if scene.kind == "step" and np.any(status == ARRESTS):
        raise ValueError(where + _arresting_step(a, status == ARRESTS))
    if not status.size or not (np.all(status == DOES_NOT_ARREST) or np.all(status == NO_FLOW_FROM_REST)):
        return
    tan1, alpha = a["tan1"], a["alpha"]
    phi1 = np.rad2deg(np.arctan(tan1))
    every = "" if status.size == 1 else f" in all {status.size} samples"
    values = f"phi1 = {_span(phi1)} deg, tan phi1 = {_span(tan1, '.4f')}, alpha = {_span(alpha)}{every}"
    repose = _span(np.rad2deg(np.arctan(alpha)), ".4g")
    if status.flat[0] == DOES_NOT_ARREST:
        raise ValueError(
            f"{where}the flow does not arrest: an arrest scene needs tan phi1 <= alpha, but {values};"
            f" use Scene.step(phi0, phi1) for a flow that keeps going at phi1, or phi1 <= atan(alpha) = {repose} deg"
        )
    raise ValueError(
        f"{where}no flow starts from rest: Scene.from_rest needs tan phi1 > alpha, but {values};"
        f" choose phi1 > atan(alpha) = {repose} deg"
    )


def _arresting_step(a: dict[str, np.ndarray], arrests: np.ndarray) -> str:
    """The refusal of a step whose flow arrests (tan phi1 <= alpha) in the samples ``arrests``."""
    tan1, alpha = a["tan1"][arrests], a["alpha"][arrests]
    phi1 = np.rad2deg(np.arctan(tan1))
    values = f"phi1 = {_span(phi1)} deg, tan phi1 = {_span(tan1, '.4f')}, alpha = {_span(alpha)}"
    n, size = int(arrests.sum()), arrests.size
    where = "" if size == 1 else f" in {n} of {size} samples (first at flat index {int(np.flatnonzero(arrests)[0])})"
    ensemble = "" if size == 1 else "; timescales(..., refuse_broken_regime=False) keeps them as status 1 (arrests)"
    repose = _span(np.rad2deg(np.arctan(a["alpha"])), ".4g")
    call = "phi0, phi1" if size > 1 else f"{_span(np.rad2deg(np.arctan(a['tan0'])))}, {_span(phi1)}"
    return (
        f"the flow arrests: a step needs tan phi1 > alpha (allowed range phi1 > atan(alpha) = {repose} deg),"
        f" but {values}{where}; use Scene.arrest({call}) for a flow that stops (kind: arrest in a study"
        f" config){ensemble}"
    )


def _span(x: np.ndarray, fmt: str = "g") -> str:
    lo, hi = float(np.min(x)), float(np.max(x))
    return f"{lo:{fmt}}" if f"{lo:{fmt}}" == f"{hi:{fmt}}" else f"{lo:{fmt}}..{hi:{fmt}}"


def subset(a: dict[str, np.ndarray], idx: np.ndarray) -> dict[str, np.ndarray]:
    """The samples ``idx`` of flat inputs (contiguous copies, as the kernels want them)."""
    return {k: np.ascontiguousarray(v[idx]) for k, v in a.items()}


def steady_states(a) -> dict[str, np.ndarray]:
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


def wave_scales(a, scene: Scene, wave_speed: str) -> dict[str, np.ndarray]:
    """t_e and A_e (erosion scenes) or t_d and A_d (deposition scenes) on valid samples.

    Only the wave the scene calls for is evaluated (a scene selects its effects).
    """
    args = (a["alpha"], a["mu_w"], a["W"])
    if scene.regime == "erosion":
        A_e = cl.erosion_coefficient(a["cos1"], a["Z"], a["S"], a["psi"], a["xi"])
        return {"A_e": A_e, "t_e": cl.erosion_time(a["tan0"], a["tan1"], *args, A_e)}
    coeff = cl.deposition_coefficient_isothermal if wave_speed == "isothermal" else cl.deposition_coefficient_isentropic
    A_d = coeff(a["cos1"], a["alpha"], a["e"], a["c_hat"])
    return {"A_d": A_d, "t_d": cl.deposition_time(a["tan0"], a["tan1"], *args, A_d)}


def wave_time(a, scene: Scene, wave_speed: str) -> np.ndarray:
    """The scene's bed-wave time: t_e (Eq. 28) for erosion, t_d (Eq. 32) for deposition."""
    scales = wave_scales(a, scene, wave_speed)
    return scales["t_e"] if scene.regime == "erosion" else scales["t_d"]


def closed_form(a, scene: Scene, wave_speed: str) -> dict[str, np.ndarray]:
    """All closed-form quantities on valid samples: states, tau_lin, and t_e or t_d."""
    return {**steady_states(a), **wave_scales(a, scene, wave_speed)}
