"""The curves of Figs. 1-4 of Jenkins & Berzi (2016) as xarray Datasets (model in, Dataset out, no files).

Every curve comes from the full switching bed-flow model with the reduced slow-manifold model
(Eq. 33) beside it, in the paper's dimensionless units: time in (d/g)^1/2, lengths in d, flux in
d (g d)^1/2. :mod:`granular.paper.figures` draws them. The time axes are ``t`` and ``t_early``, not
``time``: CF tools take a dimension named ``time`` for calendar time (units "<unit> since <epoch>").

Derived measures (definitions also written into the variables' ``definition`` attributes):

* ``t_within_1pct``: the time after which |q(t) - q_inf| <= 0.01 q_inf for good.
* ``t_rise_90`` (from rest): the first time at which q(t) >= 0.9 q_inf.
* ``t_flow``, ``t_bed``, ``t_e``, ``t_d``, ``tau_lin``: as in :mod:`granular.model`.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .. import closures as cl
from .._version import __version__
from ..cf import DEFINITIONS, Variable, defined, var
from ..model import FLUX_UNITS, LENGTH_UNITS, TIME_UNITS, timescales
from ..parameters import Parameters
from ..scenes import Scene
from ..trajectory import simulate

FIDELITIES = ("full", "reduced")
PHI0 = 28.0  # deg, the initial slope of Figs. 1-3
STEP_PHI1 = {"erosion": 29.0, "deposition": 27.0}  # deg, Figs. 1-2
FROM_REST_PHI1 = (26.1, 28.0, 28.85, 29.5)  # deg, Fig. 4
APPROACH_TOL = 0.01  # t_within_1pct: |q - q_inf| <= 1 % of q_inf
RISE_FRACTION = 0.9  # t_rise_90: q >= 90 % of q_inf
# One time unit (d/g)^1/2 for the 0.53 mm glass beads of Jop et al. (2005), in seconds.
GLASS_BEAD_TIME_UNIT = math.sqrt(0.53e-3 / 9.81)

MEASURE_DEFINITIONS = {
    "t_within_1pct": "time after which |q(t) - q_inf| <= 0.01 q_inf for good (linear interpolation between outputs)",
    "t_rise_90": "first time at which q(t) >= 0.9 q_inf (linear interpolation between outputs)",
}

_T, _L, _Q = TIME_UNITS, LENGTH_UNITS, FLUX_UNITS

#: The variables of the curves of Figs. 1, 2 and 4 and of the frontier (CF metadata, :mod:`granular.cf`).
VARIABLES = {
    "q": Variable("particle flux", _Q),
    "b": Variable("bed position", _L, comment="b = 0 at t = 0"),
    "H": Variable("flow depth h - b", _L),
    "mu_b": Variable("basal stress ratio, Eq. (14)"),
    "h_surface": Variable("free-surface position h", _L, comment="fixed, Eq. (22): h = H0 with b(0) = 0"),
    "mode": Variable("bed mode of the full model"),
    "q_early": Variable("particle flux, early times", _Q),
    "b_early": Variable("bed position, early times", _L),
    "mu_b_early": Variable("basal stress ratio, early times"),
    "mode_early": Variable("bed mode of the full model, early times"),
    "q0": Variable("flux before the step, Eq. (24)", _Q),
    "q_inf": Variable("final steady flux", _Q),
    "H0": Variable("flow depth before the step", _L),
    "H_inf": Variable("final steady depth", _L),
    "t_bed": Variable("time for the bed to first reach mu_b = alpha", _T, comment="full model"),
    "t_wave": Variable("bed-wave time scale", _T, "t_e (Eq. 28) for erosion, t_d (Eq. 32) for deposition"),
    "t_e": Variable("erosion time scale, Eq. (28)", _T),
    "tau_lin": defined("tau_lin", "linearised flux relaxation time", _T),
    "t_flow": defined("t_flow", "flux relaxation time", _T),
    "t_within_1pct": Variable("time to get within 1 % of q_inf", _T, MEASURE_DEFINITIONS["t_within_1pct"]),
    "t_rise_90": Variable("time to reach 90 % of q_inf", _T, MEASURE_DEFINITIONS["t_rise_90"]),
    "tan_phi1_over_k": Variable("tan(phi1) / k(e), the closeness to the dense limit of Eq. (16)"),
    "case": Variable("step case", None),
    "fidelity": Variable("model fidelity", None),
    "phi0": Variable("slope before the step", "degree"),
    "phi1": Variable("slope after the step", "degree"),
    "t": Variable("time since the step", _T),
    "t_early": Variable("time since the step, log-spaced", _T),
    "phi1_deposition": Variable(
        "phi1 at which t_d / t_flow reaches the threshold, {ws}",
        "degree",
        comment="deposition, {ws} wave speed: the claim fails for alpha < tan phi1 below it",
    ),
    "ratio_at_repose": Variable(
        "t_d / t_flow at the angle of repose, {ws}", definition="the limit as tan phi1 -> alpha (a thin final flow)"
    ),
    "phi1_erosion": Variable(
        "phi1 at which t_e / t_flow reaches the threshold",
        "degree",
        comment="erosion; NaN where the ratio stays below the threshold",
    ),
    "max_erosion_ratio": Variable("largest t_e / t_flow over {n_scan} slopes", comment="phi0 < phi1 < atan k"),
}
#: Fig. 4 starts from rest: its slope and time are counted from the start, not from a step.
FROM_REST_VARIABLES = {
    **VARIABLES,
    "phi1": Variable("slope after the start", "degree"),
    "t": Variable("time since the start", _T),
}
#: Fig. 3's curves: name -> (tan phi1 axis, wave speed, fidelity, the variable of ``timescales`` it shows).
TIMESCALE_CURVES = {
    "t_e": ("e", "isothermal", "closed_form", "t_e"),
    "t_d": ("d", "isothermal", "closed_form", "t_d"),
    "t_d_isentropic": ("d", "isentropic", "closed_form", "t_d"),
    "t_bed_e": ("e", "isothermal", "full", "t_bed"),
    "t_flow_e_full": ("e", "isothermal", "full", "t_flow"),
    "t_flow_e_reduced": ("e", "isothermal", "reduced", "t_flow"),
    "t_bed_d": ("d", "isothermal", "full", "t_bed"),
    "t_bed_d_isentropic": ("d", "isentropic", "full", "t_bed"),
    "t_flow_d_full": ("d", "isothermal", "full", "t_flow"),
    "t_flow_d_reduced": ("d", "isothermal", "reduced", "t_flow"),
}
_BED_AT = "bed's time to reach mu_b = alpha"
#: Fig. 3's variables; each curve keeps the definition of the time scale it shows.
TIMESCALE_VARIABLES = {
    name: Variable(text, _T, DEFINITIONS[TIMESCALE_CURVES[name][3]], comment)
    for name, (text, comment) in {
        "t_e": ("erosion time scale, Eq. (28)", "A_e derived, Eq. (26) corrected"),
        "t_d": ("deposition time scale, isothermal", "isothermal wave speed"),
        "t_d_isentropic": ("deposition time scale, isentropic", "isentropic wave speed"),
        "t_bed_e": (f"{_BED_AT}, erosion", "full model, erosion"),
        "t_bed_d": (f"{_BED_AT}, isothermal", "full model, deposition, isothermal wave speed"),
        "t_bed_d_isentropic": (f"{_BED_AT}, isentropic", "full model, deposition, isentropic wave speed"),
        "t_flow_e_full": ("flux relaxation time, full, erosion", "full model, erosion"),
        "t_flow_e_reduced": ("flux relaxation time, reduced, erosion", "reduced model, erosion"),
        "t_flow_d_full": ("flux relaxation time, full, deposition", "full model, deposition"),
        "t_flow_d_reduced": ("flux relaxation time, reduced, deposition", "reduced model, deposition"),
    }.items()
} | {
    "t_e_eq26_as_printed": Variable(
        "erosion time scale, Eq. (26) as printed", _T, "Eq. (28) with A_e of Eq. (26) as printed, perfect slip"
    ),
    "tan_phi1": Variable("tan of the slope after the step"),
    "phi1": Variable("slope after the step", "degree"),
}


# --------------------------------------------------------------------------- measures on a curve


def approach_time(time, q, q_inf, tol=APPROACH_TOL):
    """Time after which |q - q_inf| <= tol * |q_inf| for good, by linear interpolation (NaN if never).

    ``time`` and ``q`` are 1-D arrays; the last output must lie inside the band, else NaN.
    """
    time = np.asarray(time, float)
    dev = np.abs(np.asarray(q, float) - q_inf) - tol * abs(q_inf)
    if not dev.size or not dev[-1] <= 0.0:
        return math.nan
    outside = np.flatnonzero(~(dev <= 0.0))
    if outside.size == 0:
        return float(time[0])
    i = outside[-1]
    d0, d1 = dev[i], dev[i + 1]
    return float(time[i] + (time[i + 1] - time[i]) * d0 / (d0 - d1))


def rise_time(time, q, q_inf, fraction=RISE_FRACTION):
    """First time at which q >= fraction * q_inf, by linear interpolation (NaN if never)."""
    time = np.asarray(time, float)
    q = np.asarray(q, float)
    target = fraction * q_inf
    above = np.flatnonzero(q >= target)
    if above.size == 0:
        return math.nan
    i = above[0]
    if i == 0:
        return float(time[0])
    return float(time[i - 1] + (time[i] - time[i - 1]) * (target - q[i - 1]) / (q[i] - q[i - 1]))


def _measure_run(scene, params, fidelity, wave_speed, t_end, tau_lin):
    """A long, finely sampled run for the derived measures (so they exist even past the plotted span):
    to ``t_end`` or 15 closed-form ``tau_lin``, whichever is later."""
    horizon = max(t_end, 15.0 * float(tau_lin))
    return simulate(scene, params, fidelity=fidelity, wave_speed=wave_speed, t_end=horizon, n_out=30001)


# --------------------------------------------------------------------------- provenance


def parameter_attrs(params: Parameters, wave_speed: str) -> dict:
    """Global attributes recording the parameter set, wave speed and package version."""
    attrs = {f"param_{k}": float(v) for k, v in params.as_dict().items()}
    attrs.update(
        wave_speed=wave_speed,
        granular_version=__version__,
        dense_limit_slope_k=float(cl.dense_limit_slope(params.e)),
        time_units=TIME_UNITS,
        length_units=LENGTH_UNITS,
        flux_units=FLUX_UNITS,
        units_note="lengths in grain diameters d, velocities in (g d)^1/2, times in (d/g)^1/2",
        source="Jenkins & Berzi (2016), Phys. Rev. E 94, 052904",
    )
    return attrs


def _check_single(params):
    params = Parameters() if params is None else params
    if params.size != 1:
        raise ValueError(f"paper curves need one parameter set, got shape {params.shape}")
    return params


# --------------------------------------------------------------------------- Figs. 1 and 2


def step_curves(
    params: Parameters | None = None,
    phi0: float = PHI0,
    phi1_erosion: float = STEP_PHI1["erosion"],
    phi1_deposition: float = STEP_PHI1["deposition"],
    wave_speed: str = "isothermal",
    t_end: float = 300.0,
    n_out: int = 1201,
    early_times=None,
) -> xr.Dataset:
    """Bed b(t), free surface h, flux q(t) and mu_b(t) after a step of slope (Figs. 1 and 2).

    Two cases, erosion phi0 -> phi1_erosion and deposition phi0 -> phi1_deposition (deg), at both
    fidelities, on a linear time axis [0, t_end] and on a log-spaced ``early_times`` axis
    (default 1e-8 .. 10) that resolves the bed's first approach to mu_b = alpha (t_bed).
    """
    params = _check_single(params)
    cases = {"erosion": phi1_erosion, "deposition": phi1_deposition}
    scenes = {c: Scene.step(phi0, phi1) for c, phi1 in cases.items()}
    if scenes["erosion"].regime != "erosion" or scenes["deposition"].regime != "deposition":
        raise ValueError("step_curves: need phi1_erosion > phi0 > phi1_deposition")
    t_early = np.logspace(-8, 1, 181) if early_times is None else np.asarray(early_times, float)
    time = np.linspace(0.0, t_end, int(n_out))
    runs = _step_runs(scenes, params, wave_speed, time, t_early, t_end)
    ds = _step_dataset(runs, cases, phi0, time, t_early)
    ds.attrs.update(parameter_attrs(params, wave_speed))
    ds.attrs["title"] = "Figs. 1-2 of Jenkins & Berzi (2016): bed, free surface and flux after a step of slope"
    ds.attrs["scenes"] = "; ".join(sc.label() for sc in scenes.values())
    ds.attrs.update(_effects_attrs(ds.case.values, runs["effects"]))
    return ds


def _step_runs(scenes: dict, params, wave_speed, time, t_early, t_end) -> dict:
    """Every simulation of the step cases at both fidelities, on both time axes, and their measures."""
    shape = (len(scenes), len(FIDELITIES))
    runs = {k: np.empty(shape + (time.size,)) for k in ("q", "b", "H", "mu_b")}
    runs.update({f"{k}_early": np.empty(shape + (t_early.size,)) for k in ("q", "b", "mu_b")})
    runs["mode"] = np.empty((len(scenes), time.size), dtype=np.int8)
    runs["mode_early"] = np.empty((len(scenes), t_early.size), dtype=np.int8)
    runs.update({k: np.empty(shape) for k in ("t_flow", "t_within_1pct")})
    runs.update({k: np.empty(len(scenes)) for k in ("q0", "q_inf", "H0", "H_inf", "t_bed", "t_wave", "tau_lin")})
    runs["effects"] = np.empty(shape, dtype=object)
    for i, (case, sc) in enumerate(scenes.items()):
        cf = timescales(sc, params, wave_speed=wave_speed, fidelity="closed_form")
        runs["t_wave"][i] = float(cf["t_e" if case == "erosion" else "t_d"])
        runs["tau_lin"][i] = float(cf.tau_lin)
        for j, fid in enumerate(FIDELITIES):
            tr = simulate(sc, params, fidelity=fid, wave_speed=wave_speed, times=time)
            te = simulate(sc, params, fidelity=fid, wave_speed=wave_speed, times=t_early)
            for k in ("q", "b", "H", "mu_b"):
                runs[k][i, j] = tr[k].values
            for k in ("q", "b", "mu_b"):
                runs[f"{k}_early"][i, j] = te[k].values
            long = _measure_run(sc, params, fid, wave_speed, t_end, runs["tau_lin"][i])
            runs["t_flow"][i, j] = tr.attrs["t_flow"]
            runs["t_within_1pct"][i, j] = approach_time(long.time.values, long.q.values, tr.attrs["q_inf"])
            runs["effects"][i, j] = tr.attrs["effects"]
            if fid == "full":
                runs["mode"][i] = tr["mode"].values
                runs["mode_early"][i] = te["mode"].values
                runs["t_bed"][i] = tr.attrs["t_bed"]
                for k in ("q0", "q_inf", "H0", "H_inf"):
                    runs[k][i] = tr.attrs[k]
    return runs


_MODE_FLAGS = {"flag_values": np.array([-1, 0, 1], dtype=np.int8), "flag_meanings": "deposition sliding erosion"}


def _step_dataset(runs: dict, cases: dict, phi0, time, t_early) -> xr.Dataset:
    d3, e3, c, cf = ("case", "fidelity", "t"), ("case", "fidelity", "t_early"), ("case",), ("case", "fidelity")
    layout = {"q": d3, "b": d3, "H": d3, "mu_b": d3, "h_surface": c, "mode": ("case", "t")}
    layout |= {"q_early": e3, "b_early": e3, "mu_b_early": e3, "mode_early": ("case", "t_early")}
    layout |= dict.fromkeys(("q0", "q_inf", "H0", "H_inf", "t_bed", "t_wave", "tau_lin"), c)
    layout |= {"t_flow": cf, "t_within_1pct": cf}
    values = {**runs, "h_surface": runs["H0"].copy()}
    flags = {"mode": _MODE_FLAGS, "mode_early": _MODE_FLAGS}
    data = {name: var(name, d, values[name], VARIABLES, **flags.get(name, {})) for name, d in layout.items()}
    coords = {
        "case": var("case", "case", list(cases), VARIABLES),
        "fidelity": var("fidelity", "fidelity", list(FIDELITIES), VARIABLES),
        "phi0": var("phi0", (), float(phi0), VARIABLES),
        "phi1": var("phi1", ("case",), np.array(list(cases.values())), VARIABLES),
        "t": var("t", "t", time, VARIABLES),
        "t_early": var("t_early", "t_early", t_early, VARIABLES),
    }
    return xr.Dataset(data, coords=coords)


# --------------------------------------------------------------------------- Fig. 3


def timescale_curves(
    params: Parameters | None = None,
    phi0: float = PHI0,
    n: int = 40,
    margin: float = 5e-4,
    with_full: bool = True,
) -> xr.Dataset:
    """t_e and t_d against tan(phi1) for a fixed phi0 (Fig. 3), with what the full model measures.

    Erosion on ``n`` slopes tan(phi0) < tan(phi1) < k(e), deposition on ``n`` slopes
    alpha < tan(phi1) < tan(phi0), each kept ``margin`` away from the ends. Besides the paper's
    closed-form t_e (Eq. 28) and t_d (Eq. 32, isothermal and isentropic), ``with_full`` adds the
    full model's t_bed (first time at mu_b = alpha) and t_flow at both fidelities
    (:data:`TIMESCALE_CURVES`). Each side is one ``timescales`` call per wave speed and fidelity over
    all its slopes.
    """
    params = _check_single(params)
    tan0 = math.tan(math.radians(phi0))
    k = float(cl.dense_limit_slope(params.e))
    if not params.alpha < tan0 < k:
        raise ValueError(f"timescale_curves: need alpha < tan(phi0) < k, got tan(phi0) = {tan0:.4g}")
    grids = {"e": _interior(tan0, k, n, margin), "d": _interior(params.alpha, tan0, n, margin)}
    curves = {name: c for name, c in TIMESCALE_CURVES.items() if with_full or c[2] == "closed_form"}
    data, coords = {}, {}
    for side, grid in grids.items():
        dim, phi1 = f"tan_phi1_{side}", np.degrees(np.arctan(grid))
        scene, runs = Scene.step(phi0, phi1), {}
        for name, (on, ws, fid, quantity) in curves.items():
            if on == side:
                if (ws, fid) not in runs:
                    runs[ws, fid] = timescales(scene, params, wave_speed=ws, fidelity=fid)
                data[name] = var(name, (dim,), runs[ws, fid][quantity].values, TIMESCALE_VARIABLES)
        coords[dim] = var("tan_phi1", dim, grid, TIMESCALE_VARIABLES)
        coords[f"phi1_{side}"] = var("phi1", (dim,), phi1, TIMESCALE_VARIABLES)
    data["t_e_eq26_as_printed"] = _printed_erosion_curve(params, tan0, grids["e"])
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(parameter_attrs(params, "isothermal and isentropic (see variables)"))
    ds.attrs.update(
        title="Fig. 3 of Jenkins & Berzi (2016): bed time scales against the final slope",
        phi0=float(phi0),
        tan_phi0=tan0,
        alpha=float(params.alpha),
        margin=float(margin),
    )
    return ds


def _printed_erosion_curve(params, tan0, tan1) -> tuple:
    """t_e with Eq. (26) as printed, (1 - psi cos phi1) inside the 1/6 power and no cos phi1 factor, for comparison."""
    cos1 = 1.0 / np.sqrt(1.0 + tan1**2)
    a_printed = printed_erosion_coefficient(cos1, params.Z, params.S, params.psi)
    a_derived = cl.erosion_coefficient(cos1, params.Z, params.S, params.psi, 0.0)
    ratio = a_derived / a_printed
    comment = (
        "uses xi = 0 regardless of param_xi; derived A_e / printed A_e at xi = 0:"
        f" {float(np.min(ratio)):.4f}..{float(np.max(ratio)):.4f}"
    )
    t_e = cl.erosion_time(tan0, tan1, params.alpha, params.mu_w, params.W, a_printed)
    return var("t_e_eq26_as_printed", ("tan_phi1_e",), t_e, TIMESCALE_VARIABLES, comment=comment)


def _interior(lo, hi, n, margin):
    return np.linspace(lo + margin, hi - margin, int(n))


def printed_erosion_coefficient(cos_phi, Z, S, psi):
    """A_e of Eq. (26) exactly as printed (a misprint, kept only to measure its effect).

    (11/(15 pi) Z S/(1 - psi))^(1/2) (3 pi/2 (1 - psi cos phi)/Z / S)^(1/6); the derivation from
    Eq. (19) gives (1 - psi) cos phi in place of (1 - psi cos phi): ``closures.erosion_coefficient``.
    """
    return np.sqrt(11.0 / (15.0 * np.pi) * Z / (1.0 - psi) * S) * (1.5 * np.pi * (1.0 - psi * cos_phi) / Z / S) ** (
        1.0 / 6.0
    )


# --------------------------------------------------------------------------- Fig. 4


def from_rest_curves(
    params: Parameters | None = None,
    phi1=FROM_REST_PHI1,
    t_end: float = 300.0,
    n_out: int = 1201,
) -> xr.Dataset:
    """Flux q(t) and depth H(t) of a flow starting from rest (tan phi0 = alpha) at each phi1 (Fig. 4).

    The closed-form time scales of every phi1 come from one ``timescales`` call; the trajectories
    from one ``simulate`` run per slope and fidelity (and a long one for the derived measures).
    """
    params = _check_single(params)
    phi1 = np.asarray(phi1, float)
    time = np.linspace(0.0, t_end, int(n_out))
    shape = (phi1.size, len(FIDELITIES))
    closed = timescales(Scene.from_rest(phi1), params, fidelity="closed_form")
    runs = {"t_e": closed["t_e"].values.reshape(-1), "tau_lin": closed["tau_lin"].values.reshape(-1)}
    runs.update({k: np.empty(shape + (time.size,)) for k in ("q", "H")})
    runs.update({k: np.empty(shape) for k in ("t_flow", "t_within_1pct", "t_rise_90")})
    runs.update({k: np.empty(phi1.size) for k in ("q_inf", "H_inf", "t_bed")})
    effects = np.empty(shape, dtype=object)
    for i, ang in enumerate(phi1):
        sc = Scene.from_rest(float(ang))
        for j, fid in enumerate(FIDELITIES):
            tr = simulate(sc, params, fidelity=fid, times=time)
            runs["q"][i, j], runs["H"][i, j] = tr.q.values, tr.H.values
            long = _measure_run(sc, params, fid, "isothermal", t_end, runs["tau_lin"][i])
            q_inf = tr.attrs["q_inf"]
            runs["t_flow"][i, j] = tr.attrs["t_flow"]
            runs["t_within_1pct"][i, j] = approach_time(long.time.values, long.q.values, q_inf)
            runs["t_rise_90"][i, j] = rise_time(long.time.values, long.q.values, q_inf)
            effects[i, j] = tr.attrs["effects"]
            if fid == "full":
                runs["t_bed"][i] = tr.attrs["t_bed"]
                runs["q_inf"][i], runs["H_inf"][i] = q_inf, tr.attrs["H_inf"]
    runs["tan_phi1_over_k"] = np.tan(np.radians(phi1)) / float(cl.dense_limit_slope(params.e))
    d3, d2, d1 = ("phi1", "fidelity", "t"), ("phi1", "fidelity"), ("phi1",)
    layout = {"q": d3, "H": d3} | dict.fromkeys(("q_inf", "H_inf", "t_bed", "t_e", "tau_lin"), d1)
    layout |= dict.fromkeys(("t_flow", "t_within_1pct", "t_rise_90"), d2) | {"tan_phi1_over_k": d1}
    ds = xr.Dataset(
        {name: var(name, d, runs[name], FROM_REST_VARIABLES) for name, d in layout.items()},
        coords={
            "phi1": var("phi1", "phi1", phi1, FROM_REST_VARIABLES),
            "fidelity": var("fidelity", "fidelity", list(FIDELITIES), FROM_REST_VARIABLES),
            "t": var("t", "t", time, FROM_REST_VARIABLES),
        },
    )
    ds.attrs.update(parameter_attrs(params, "isothermal (unused: erosion only)"))
    ds.attrs.update(
        title="Fig. 4 of Jenkins & Berzi (2016): flux of a flow starting from rest (tan phi0 = alpha)",
        glass_bead_time_unit_s=GLASS_BEAD_TIME_UNIT,
    )
    ds.attrs.update(_effects_attrs([f"phi1_{a:g}".replace(".", "p") for a in phi1], effects))
    return ds


def _effects_attrs(rows, effects) -> dict:
    """Global attributes ``effects_<row>_<fidelity>``: the physical effects each run used."""
    return {f"effects_{row}_{fid}": effects[i, j] for i, row in enumerate(rows) for j, fid in enumerate(FIDELITIES)}


# --------------------------------------------------------------------------- the frontier of the claim

FRONTIER_THRESHOLD = 0.01  # the study's separation.threshold: "much shorter" = two orders of magnitude


def _ratio(phi0, phi1, params, wave_speed, fidelity="reduced"):
    """t_wave / t_flow of steps phi0 -> phi1 (arrays that broadcast), one vectorised call."""
    ds = timescales(Scene.step(phi0, phi1), params, wave_speed=wave_speed, fidelity=fidelity)
    wave = ds["t_e"] if "t_e" in ds else ds["t_d"]
    return (wave / ds["t_flow"]).values


def _bisect(f, lo, hi, iterations=60):
    """Vectorised bisection of f(x) = 0 on [lo, hi] per element (f(lo) > 0 > f(hi)); NaN without a sign change."""
    flo, fhi = f(lo), f(hi)
    bracket = (flo > 0) & (fhi < 0)
    lo, hi = lo.copy(), hi.copy()
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        above = f(mid) > 0
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    return np.where(bracket, 0.5 * (lo + hi), np.nan)


def frontier_curves(
    params: Parameters | None = None,
    phi0=None,
    threshold: float = FRONTIER_THRESHOLD,
    margin: float = 1e-6,
    n_scan: int = 64,
) -> xr.Dataset:
    """Where the separation claim stops holding: the phi1 at which t_wave / t_flow = ``threshold``, against phi0.

    Deposition (both wave speeds): the ratio t_d / t_flow of a step phi0 -> phi1 grows as phi1 falls
    towards the angle of repose (tan phi1 = alpha, where the flow left is thin); the frontier phi1*(phi0)
    is its root, found by a vectorised bisection on the reduced model (one call for every phi0 per
    iteration) between tan phi1 = alpha (1 + ``margin``) and phi0. Below phi1* the claim fails. Erosion:
    the same root of t_e / t_flow between phi0 and the dense limit k(e); NaN where the ratio stays below
    the threshold, with the largest ratio over ``n_scan`` slopes in (phi0, k) beside it. Default phi0:
    33 slopes between 22 deg and just below k.
    """
    params = _check_single(params)
    k = float(cl.dense_limit_slope(params.e))
    repose, limit = math.degrees(math.atan(params.alpha)), math.degrees(math.atan(k))
    if phi0 is None:
        phi0 = np.linspace(22.0, math.floor(10 * limit - 1e-9) / 10, 33)
    phi0 = np.asarray(phi0, dtype=float)
    if np.any(phi0 <= repose) or np.any(phi0 >= limit):
        raise ValueError(f"frontier_curves: need {repose:.4f} < phi0 < {limit:.4f} deg (alpha < tan phi0 < k)")
    low = math.degrees(math.atan(params.alpha * (1.0 + margin)))
    lo_d, hi_d = np.full_like(phi0, low), phi0 - 1e-9
    lo_e, hi_e = phi0 + 1e-9, np.full_like(phi0, math.degrees(math.atan(k * (1.0 - margin))))
    data = {}
    for ws in ("isothermal", "isentropic"):
        root = _bisect(lambda x, ws=ws: _ratio(phi0, x, params, ws) - threshold, lo_d, hi_d)
        data[f"phi1_deposition_{ws}"] = var("phi1_deposition", ("phi0",), root, VARIABLES, fill={"ws": ws})
        ratio = _ratio(phi0, lo_d, params, ws)
        data[f"ratio_at_repose_{ws}"] = var("ratio_at_repose", ("phi0",), ratio, VARIABLES, fill={"ws": ws})
    # erosion rises away from phi0 and may never reach the threshold: root where it does, its maximum beside
    root = _bisect(lambda x: threshold - _ratio(phi0, x, params, "isothermal"), lo_e, hi_e)
    data["phi1_erosion"] = var("phi1_erosion", ("phi0",), root, VARIABLES)
    frac = (np.arange(n_scan) + 0.5) / n_scan
    scan = phi0[:, None] + frac[None, :] * (hi_e - phi0)[:, None]
    ratio_e = _ratio(phi0[:, None], scan, params, "isothermal")
    largest = np.nanmax(ratio_e, axis=1)
    data["max_erosion_ratio"] = var("max_erosion_ratio", ("phi0",), largest, VARIABLES, fill={"n_scan": n_scan})
    ds = xr.Dataset(data, coords={"phi0": var("phi0", "phi0", phi0, VARIABLES)})
    ds.attrs.update(parameter_attrs(params, "isothermal and isentropic (see variables)"))
    ds.attrs.update(
        title="Where the separation claim of Jenkins & Berzi (2016) stops holding: t_wave / t_flow = threshold",
        threshold=float(threshold),
        angle_of_repose=repose,
        dense_limit_angle=limit,
        fidelity="reduced",
        method="vectorised bisection on the reduced model (60 halvings), all phi0 in one call per halving",
        margin=float(margin),
    )
    return ds
