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

import numpy as np
import xarray as xr

from . import cf, flat_ensemble, full, input_rules, reduced, units
from .flag_codes import STATUS, VALID, Status
from .parameters import Parameters
from .reduced import DEFAULT_QUADRATURE_NODES
from .scenes import FIDELITIES, RTOL_RANGE, WAVE_SPEEDS, Scene, check_fidelity, check_wave_speed

# the scales of the nondimensional quantities (CF files: units "1", the scale in its own attribute)
TIME_UNITS = units.TIME_SCALE
LENGTH_UNITS = units.LENGTH_SCALE
FLUX_UNITS = units.FLUX_SCALE

#: Allowed Gauss-Legendre node counts of the reduced model's quadrature.
QUADRATURE_NODES_RANGE = (2, 1000)

#: The status codes of a valid sample (``granular.STATUS``, from :mod:`granular.flag_codes`, gives every code's meaning).
VALID_STATUS = tuple(int(s) for s in VALID)

#: What the time scales mean (the table lives in :mod:`granular.cf`, with the variables' metadata).
DEFINITIONS = cf.DEFINITIONS


@input_rules.keyword_options(fidelity=FIDELITIES, wave_speed=WAVE_SPEEDS)
def timescales(
    scene: Scene,
    params: Parameters | None = None,
    *,
    fidelity: str = "reduced",
    wave_speed: str = "isothermal",
    rtol: float = 1e-8,
    quadrature_nodes: int = DEFAULT_QUADRATURE_NODES,
    refuse_broken_regime: bool = True,
) -> xr.Dataset:
    """Time scales of a scene for one parameter set or a whole ensemble.

    Parameters
    ----------
    scene : Scene
        ``Scene.step(phi0, phi1)``, ``Scene.from_rest(phi1)`` or ``Scene.arrest(phi0, phi1)``.
    params : Parameters, optional
        Paper values by default; array fields evaluate an ensemble in one call. Fields and the
        scene's angles given as ``xarray.DataArray`` objects broadcast by dim name, and the results carry
        those dims and coordinates (``t_flow(S, e)``); numpy arrays give ``sample`` or ``sample_i``.
    fidelity : {"closed_form", "reduced", "full"}
        ``closed_form``: Eqs. (28)/(32) and tau_lin (t_flow = tau_lin). ``reduced``: Eq. (33) on
        the slow manifold by quadrature. ``full``: the switching bed-flow system. This and every
        option below are keyword-only (a positional one is a TypeError naming the call to write).
    wave_speed : {"isothermal", "isentropic"}
        Flow sound speed of the deposition wave (only deposition scenes use it).
    rtol : float
        Relative tolerance of the full-model integrator (1e-14 to 1e-2).
    quadrature_nodes : int
        Gauss-Legendre nodes of the reduced-model quadrature (2 to 1000).
    refuse_broken_regime : bool
        True (default): ValueError when the samples break their scene kind's regime (below). False:
        those samples get their status all the same, for a caller that drops invalid samples (the
        study evaluates any subset of a design, e.g. its audit rows, with ``invalid_samples: drop``).

    Returns
    -------
    xarray.Dataset
        ``q0, H0, q_inf, H_inf, tau_lin, t_flow`` and ``t_e`` (erosion scenes) or ``t_d``
        (deposition scenes, with ``t_arrest``); ``t_bed`` and solver counters at ``full``.
        ``valid`` is True where the sample lies inside the model; ``status`` says why not (CF
        flag_values / flag_meanings). Values of invalid samples are NaN and explained there.
        Definitions: see the module docstring and each variable's ``definition`` attribute.

    Raises
    ------
    TypeError, ValueError
        An argument of the wrong type or out of range (the message names it, its value and the
        allowed range); ValueError also when every sample breaks its scene kind's regime (an arrest
        scene whose flow does not arrest, tan phi1 > alpha, or a start from rest with
        tan phi1 <= alpha; where only some samples break it they get status 10 or 11, NaN outputs),
        and when a step's flow arrests (tan phi1 <= alpha) in any sample: that is ``Scene.arrest``,
        as the study config says (``kind: arrest``). TypeError for an option given by position.
    """
    params = checked_scene_and_parameters("", scene, params)
    params, scene, labels = flat_ensemble.unlabelled(params, scene)
    check_fidelity(fidelity)
    check_wave_speed(wave_speed)
    rtol = input_rules.real_number("", "rtol", rtol, *RTOL_RANGE)
    quadrature_nodes = input_rules.integer("", "quadrature_nodes", quadrature_nodes, *QUADRATURE_NODES_RANGE)
    a = flat_ensemble.flatten(params, scene)
    status = flat_ensemble.validity_status(a, scene)
    if not isinstance(refuse_broken_regime, bool):
        raise TypeError(f"refuse_broken_regime = {refuse_broken_regime!r} must be True or False")
    if refuse_broken_regime:
        flat_ensemble.refuse_broken_regime(a, scene, status)
    good = np.flatnonzero(np.isin(status, VALID_STATUS))
    sub = flat_ensemble.subset(a, good)
    values = _model_values(sub, scene, fidelity, wave_speed, rtol, quadrature_nodes, status, good)
    # what the bed gains (deposition, the whole layer on arrest) or loses (erosion) by the end
    if scene.regime == "erosion":
        values["eroded_depth"] = values["H_inf"] - values["H0"]
    else:
        values["deposit"] = values["H0"] - values["H_inf"]
    ds = _ensemble_dataset(values, status, good, flat_ensemble.ensemble_shape(params, scene), labels)
    ds.attrs.update(_run_attrs(scene, wave_speed, fidelity, rtol, quadrature_nodes))
    return ds


def _model_values(sub, scene, fidelity, wave_speed, rtol, quadrature_nodes, status, good) -> dict:
    """The outputs of the valid samples ``sub`` (rows ``good`` of the ensemble) at ``fidelity``;
    ``status`` gets the codes of rows the reduced or the full model could not finish (in place)."""
    values = flat_ensemble.wave_scales(sub, scene, wave_speed)
    if fidelity == "closed_form":
        values.update(flat_ensemble.steady_states(sub))
        values["t_flow"] = values["tau_lin"].copy()
    else:
        red = reduced.evaluate(sub, quadrature_nodes)
        bad = ~red.pop("converged")
        status[good[bad]] = Status.REDUCED_MODEL_ROOT_NOT_CONVERGED
        values.update({k: red[k] for k in ("q0", "H0", "q_inf", "H_inf", "tau_lin", "t_flow")})
        if scene.regime == "deposition":
            values["t_arrest"] = red["t_arrest"]
        if fidelity == "full":
            t_wave = values["t_e"] if scene.regime == "erosion" else values["t_d"]
            measured = full.evaluate(sub, scene, wave_speed, rtol, red, t_wave)
            if scene.regime == "erosion":
                measured.pop("t_arrest")  # an erosion scene cannot arrest
            code = measured.pop("status")
            failed = code != Status.FLOWING
            status[good[failed]] = code[failed]
            values.update(measured)
    return values


def _run_attrs(scene: Scene, wave_speed: str, fidelity: str, rtol: float, quadrature_nodes: int) -> dict:
    """The global attributes of a :func:`timescales` result: what was run, and with which settings."""
    attrs = {
        "scene": scene.label(),
        "scene_kind": scene.kind,
        "regime": scene.regime,
        "fidelity": fidelity,
        "effects": ", ".join(scene.effects(fidelity, wave_speed)),
        "time_units": TIME_UNITS,
    }
    if scene.regime == "deposition":
        attrs["wave_speed"] = wave_speed
    if fidelity == "full":
        attrs["rtol"] = float(rtol)
    if fidelity != "closed_form":
        attrs["quadrature_nodes"] = int(quadrature_nodes)
    return attrs


def _ensemble_dataset(values: dict, status: np.ndarray, good: np.ndarray, shape: tuple, labels=None) -> xr.Dataset:
    """The values computed on the ``good`` samples spread over the ensemble (NaN where the status is not
    valid), with their metadata, ``status`` and ``valid``; over the labels' dims and coordinates when
    the inputs were DataArrays, else ``sample`` (1-D) or ``sample_0, sample_1, ...``."""
    n, dims = status.size, (labels.dims if labels is not None else _dims(shape))
    data = {}
    for name, v in values.items():
        fill = np.nan if v.dtype.kind == "f" else 0
        every = np.full(n, fill, dtype=v.dtype)
        every[good] = v
        if v.dtype.kind == "f":
            every[status > 1] = np.nan
        data[name] = cf.var(name, dims, every.reshape(shape))
    flags = {"flag_values": np.array(list(STATUS), dtype=np.int8), "flag_meanings": " ".join(STATUS.values())}
    data["status"] = cf.var("status", dims, status.reshape(shape), **flags)
    data["valid"] = cf.var("valid", dims, np.isin(status, VALID_STATUS).reshape(shape))
    # one Dataset of all the variables: assigning them one at a time merges and aligns at each, and a
    # study builds one per chunk of its rows
    ds = xr.Dataset(data)
    return ds if labels is None else ds.assign_coords(labels.coords)


def checked_scene_and_parameters(where: str, scene, params) -> Parameters:
    """TypeError unless ``scene`` is a Scene and ``params`` Parameters or None; the parameters (paper values for None)."""
    if not isinstance(scene, Scene):
        raise TypeError(
            f"{where}scene = {scene!r} must be a granular.Scene (Scene.step, Scene.from_rest or Scene.arrest),"
            f" got {type(scene).__name__}"
        )
    if params is None:
        return Parameters()
    if not isinstance(params, Parameters):
        raise TypeError(f"{where}params = {params!r} must be granular.Parameters or None, got {type(params).__name__}")
    return params


def _dims(shape: tuple) -> tuple[str, ...]:
    if len(shape) == 0:
        return ()
    if len(shape) == 1:
        return ("sample",)
    return tuple(f"sample_{i}" for i in range(len(shape)))
