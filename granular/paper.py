"""The curves of Figs. 1-4 of Jenkins & Berzi (2016), as xarray Datasets, and the figures drawn from them.

Two layers, as everywhere in ``granular``: the ``*_curves`` functions compute (model in, Dataset
out, no files), the ``plot_*`` functions take those Datasets and return matplotlib Figures (no
files either; the workflow scripts write both). Every curve comes from the full switching bed-flow
model with the reduced slow-manifold model (Eq. 33) beside it, in the paper's dimensionless units:
time in (d/g)^1/2, lengths in d, flux in d (g d)^1/2.

Derived measures (definitions also written into the variables' ``definition`` attributes):

* ``t_within_1pct``: the time after which |q(t) - q_inf| <= 0.01 q_inf for good.
* ``t_rise_90`` (from rest): the first time at which q(t) >= 0.9 q_inf.
* ``t_flow``, ``t_bed``, ``t_e``, ``t_d``, ``tau_lin``: as in :mod:`granular.model`.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")  # figures are written to files, never shown; keeps tests headless

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from . import __version__  # noqa: E402
from . import closures as cl  # noqa: E402
from .model import DEFINITIONS, FLUX_UNITS, LENGTH_UNITS, TIME_UNITS, timescales  # noqa: E402
from .parameters import Parameters  # noqa: E402
from .scenes import Scene  # noqa: E402
from .simulate import simulate  # noqa: E402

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

_STYLE = {"full": "-", "reduced": "--"}
_COLOR = {"erosion": "C3", "deposition": "C0"}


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


def _measure_run(scene, params, fidelity, wave_speed, t_end):
    """A long, finely sampled run for the derived measures (so they exist even past the plotted span)."""
    tau = float(timescales(scene, params, wave_speed=wave_speed, fidelity="closed_form").tau_lin)
    horizon = max(t_end, 15.0 * tau)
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


def caption(params: Parameters, wave_speed: str = "isothermal") -> str:
    """The two-line parameter caption printed on every figure."""
    p = params
    return (
        f"e = {p.e:g}, α = {p.alpha:g}, ν = {p.nu:g}, μ_w = {p.mu_w:g}, W = {p.W:g} d, Z = {p.Z:g}, "
        f"S = {p.S:.3g} ρ_s g d, ψ = {p.psi:g}, ĉ = {p.c_hat:g}, ξ = {p.xi:g}; deposition wave speed: {wave_speed}\n"
        f"full bed-flow model solid, reduced slow-manifold model (Eq. 33) dashed; "
        f"time in (d/g)^½, lengths in d, flux in d (g d)^½; granular {__version__}"
    )


def _style_handles():
    """Legend proxies for the two fidelities (solid full, dashed reduced)."""
    from matplotlib.lines import Line2D

    return [Line2D([], [], color="0.3", ls=_STYLE[f], label=f"{f} model") for f in FIDELITIES]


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
    shape = (len(cases), len(FIDELITIES))
    series = {k: np.empty(shape + (time.size,)) for k in ("q", "b", "H", "mu_b")}
    early = {k: np.empty(shape + (t_early.size,)) for k in ("q", "b", "mu_b")}
    mode = np.empty((len(cases), time.size), dtype=np.int8)
    mode_early = np.empty((len(cases), t_early.size), dtype=np.int8)
    per_fid = {k: np.empty(shape) for k in ("t_flow", "t_within_1pct")}
    per_case = {k: np.empty(len(cases)) for k in ("q0", "q_inf", "H0", "H_inf", "t_bed", "t_wave", "tau_lin")}
    effects = np.empty(shape, dtype=object)
    for i, (case, sc) in enumerate(scenes.items()):
        cf = timescales(sc, params, wave_speed=wave_speed, fidelity="closed_form")
        per_case["t_wave"][i] = float(cf["t_e" if case == "erosion" else "t_d"])
        per_case["tau_lin"][i] = float(cf.tau_lin)
        for j, fid in enumerate(FIDELITIES):
            tr = simulate(sc, params, fidelity=fid, wave_speed=wave_speed, times=time)
            te = simulate(sc, params, fidelity=fid, wave_speed=wave_speed, times=t_early)
            for k in series:
                series[k][i, j] = tr[k].values
            for k in early:
                early[k][i, j] = te[k].values
            long = _measure_run(sc, params, fid, wave_speed, t_end)
            per_fid["t_flow"][i, j] = tr.attrs["t_flow"]
            per_fid["t_within_1pct"][i, j] = approach_time(long.time.values, long.q.values, tr.attrs["q_inf"])
            effects[i, j] = tr.attrs["effects"]
            if fid == "full":
                mode[i] = tr["mode"].values
                mode_early[i] = te["mode"].values
                per_case["t_bed"][i] = tr.attrs["t_bed"]
                for k in ("q0", "q_inf", "H0", "H_inf"):
                    per_case[k][i] = tr.attrs[k]
    d3 = ("case", "fidelity", "time")
    e3 = ("case", "fidelity", "time_early")
    ds = xr.Dataset(
        {
            "q": (d3, series["q"], {"long_name": "particle flux", "units": FLUX_UNITS}),
            "b": (d3, series["b"], {"long_name": "bed position (b = 0 at t = 0)", "units": LENGTH_UNITS}),
            "H": (d3, series["H"], {"long_name": "flow depth h - b", "units": LENGTH_UNITS}),
            "mu_b": (d3, series["mu_b"], {"long_name": "basal stress ratio, Eq. (14)", "units": "1"}),
            "h": (
                ("case",),
                per_case["H0"].copy(),
                {"long_name": "free-surface position (fixed, Eq. 22), h = H0 with b(0) = 0", "units": LENGTH_UNITS},
            ),
            "mode": (
                ("case", "time"),
                mode,
                {
                    "long_name": "bed mode of the full model",
                    "units": "1",
                    "flag_values": np.array([-1, 0, 1], dtype=np.int8),
                    "flag_meanings": "deposition sliding erosion",
                },
            ),
            "q_early": (e3, early["q"], {"long_name": "particle flux, early times", "units": FLUX_UNITS}),
            "b_early": (e3, early["b"], {"long_name": "bed position, early times", "units": LENGTH_UNITS}),
            "mu_b_early": (e3, early["mu_b"], {"long_name": "basal stress ratio, early times", "units": "1"}),
            "mode_early": (
                ("case", "time_early"),
                mode_early,
                {
                    "long_name": "bed mode of the full model, early times",
                    "units": "1",
                    "flag_values": np.array([-1, 0, 1], dtype=np.int8),
                    "flag_meanings": "deposition sliding erosion",
                },
            ),
            "q0": (("case",), per_case["q0"], {"long_name": "flux before the step, Eq. (24)", "units": FLUX_UNITS}),
            "q_inf": (("case",), per_case["q_inf"], {"long_name": "final steady flux", "units": FLUX_UNITS}),
            "H0": (("case",), per_case["H0"], {"long_name": "flow depth before the step", "units": LENGTH_UNITS}),
            "H_inf": (("case",), per_case["H_inf"], {"long_name": "final steady depth", "units": LENGTH_UNITS}),
            "t_bed": (
                ("case",),
                per_case["t_bed"],
                {"long_name": "time for the bed to first reach mu_b = alpha (full model)", "units": TIME_UNITS},
            ),
            "t_wave": (
                ("case",),
                per_case["t_wave"],
                {
                    "long_name": "bed-wave time scale: t_e (Eq. 28) for erosion, t_d (Eq. 32) for deposition",
                    "units": TIME_UNITS,
                },
            ),
            "tau_lin": (
                ("case",),
                per_case["tau_lin"],
                {
                    "long_name": "linearised flux relaxation time",
                    "units": TIME_UNITS,
                    "definition": DEFINITIONS["tau_lin"],
                },
            ),
            "t_flow": (
                ("case", "fidelity"),
                per_fid["t_flow"],
                {"long_name": "flux relaxation time", "units": TIME_UNITS, "definition": DEFINITIONS["t_flow"]},
            ),
            "t_within_1pct": (
                ("case", "fidelity"),
                per_fid["t_within_1pct"],
                {
                    "long_name": "time to get within 1 % of q_inf",
                    "units": TIME_UNITS,
                    "definition": MEASURE_DEFINITIONS["t_within_1pct"],
                },
            ),
        },
        coords={
            "case": ("case", list(cases), {"long_name": "step case"}),
            "fidelity": ("fidelity", list(FIDELITIES), {"long_name": "model fidelity"}),
            "phi0": ((), float(phi0), {"long_name": "slope before the step", "units": "degree"}),
            "phi1": (
                ("case",),
                np.array(list(cases.values())),
                {"long_name": "slope after the step", "units": "degree"},
            ),
            "time": ("time", time, {"long_name": "time since the step", "units": TIME_UNITS}),
            "time_early": (
                "time_early",
                t_early,
                {"long_name": "time since the step (log-spaced)", "units": TIME_UNITS},
            ),
        },
    )
    ds.attrs.update(parameter_attrs(params, wave_speed))
    ds.attrs["title"] = "Figs. 1-2 of Jenkins & Berzi (2016): bed, free surface and flux after a step of slope"
    ds.attrs["scenes"] = "; ".join(sc.label() for sc in scenes.values())
    ds.attrs.update(_effects_attrs(ds.case.values, effects))
    return ds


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
    full model's t_bed (first time at mu_b = alpha) and t_flow at both fidelities.
    """
    params = _check_single(params)
    tan0 = math.tan(math.radians(phi0))
    k = float(cl.dense_limit_slope(params.e))
    if not params.alpha < tan0 < k:
        raise ValueError(f"timescale_curves: need alpha < tan(phi0) < k, got tan(phi0) = {tan0:.4g}")
    grids = {
        "e": _interior(tan0, k, n, margin),
        "d": _interior(params.alpha, tan0, n, margin),
    }
    names = {
        "e": [("t_e", "isothermal", "closed_form", "t_e")],
        "d": [
            ("t_d", "isothermal", "closed_form", "t_d"),
            ("t_d_isentropic", "isentropic", "closed_form", "t_d"),
        ],
    }
    if with_full:
        names["e"] += [("t_bed_e", "isothermal", "full", "t_bed"), ("t_flow_e_full", "isothermal", "full", "t_flow")]
        names["e"] += [("t_flow_e_reduced", "isothermal", "reduced", "t_flow")]
        names["d"] += [
            ("t_bed_d", "isothermal", "full", "t_bed"),
            ("t_bed_d_isentropic", "isentropic", "full", "t_bed"),
            ("t_flow_d_full", "isothermal", "full", "t_flow"),
            ("t_flow_d_reduced", "isothermal", "reduced", "t_flow"),
        ]
    long_names = {
        "t_e": "erosion time scale, Eq. (28) (A_e derived, Eq. 26 corrected)",
        "t_d": "deposition time scale, Eq. (32), isothermal wave speed",
        "t_d_isentropic": "deposition time scale, Eq. (32), isentropic wave speed",
        "t_bed_e": "full model: time for the bed to first reach mu_b = alpha (erosion)",
        "t_bed_d": "full model: time for the bed to first reach mu_b = alpha (deposition, isothermal)",
        "t_bed_d_isentropic": "full model: time for the bed to first reach mu_b = alpha (deposition, isentropic)",
        "t_flow_e_full": "flux relaxation time, full model (erosion)",
        "t_flow_e_reduced": "flux relaxation time, reduced model (erosion)",
        "t_flow_d_full": "flux relaxation time, full model (deposition)",
        "t_flow_d_reduced": "flux relaxation time, reduced model (deposition)",
    }
    data = {}
    for side, grid in grids.items():
        dim = f"tan_phi1_{side}"
        cols = {name: np.empty(grid.size) for name, *_ in names[side]}
        for i, t1 in enumerate(grid):
            sc = Scene.step(phi0, math.degrees(math.atan(t1)))
            cache = {}
            for name, ws, fid, var in names[side]:
                key = (ws, fid)
                if key not in cache:
                    cache[key] = timescales(sc, params, wave_speed=ws, fidelity=fid)
                cols[name][i] = float(cache[key][var])
        for name, col in cols.items():
            attrs = {"long_name": long_names[name], "units": TIME_UNITS}
            base = name.split("_")[0] + "_" + name.split("_")[1]
            if base in DEFINITIONS:
                attrs["definition"] = DEFINITIONS[base]
            data[name] = ((dim,), col, attrs)
    # Eq. (26) as printed, (1 - psi cos phi1) inside the 1/6 power and no cos phi1 factor, for comparison
    t1e = grids["e"]
    cos1 = 1.0 / np.sqrt(1.0 + t1e**2)
    a_printed = printed_erosion_coefficient(cos1, params.Z, params.S, params.psi)
    a_derived = cl.erosion_coefficient(cos1, params.Z, params.S, params.psi, 0.0)
    data["t_e_eq26_as_printed"] = (
        ("tan_phi1_e",),
        cl.erosion_time(tan0, t1e, params.alpha, params.mu_w, params.W, a_printed),
        {
            "long_name": "erosion time scale with A_e of Eq. (26) as printed (misprint, perfect slip)",
            "units": TIME_UNITS,
            "comment": f"uses xi = 0 regardless of param_xi; derived A_e / printed A_e at xi = 0: "
            f"{float(np.min(a_derived / a_printed)):.4f}..{float(np.max(a_derived / a_printed)):.4f}",
        },
    )
    coords = {}
    for side, grid in grids.items():
        dim = f"tan_phi1_{side}"
        coords[dim] = (dim, grid, {"long_name": "tan of the slope after the step", "units": "1"})
        coords[f"phi1_{side}"] = (
            (dim,),
            np.degrees(np.arctan(grid)),
            {"long_name": "slope after the step", "units": "degree"},
        )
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
    """Flux q(t) and depth H(t) of a flow starting from rest (tan phi0 = alpha) at each phi1 (Fig. 4)."""
    params = _check_single(params)
    phi1 = np.asarray(phi1, float)
    time = np.linspace(0.0, t_end, int(n_out))
    shape = (phi1.size, len(FIDELITIES))
    q = np.empty(shape + (time.size,))
    H = np.empty(shape + (time.size,))
    per_fid = {k: np.empty(shape) for k in ("t_flow", "t_within_1pct", "t_rise_90")}
    per_phi = {k: np.empty(phi1.size) for k in ("q_inf", "H_inf", "t_bed", "t_e", "tau_lin")}
    effects = np.empty(shape, dtype=object)
    for i, ang in enumerate(phi1):
        sc = Scene.from_rest(float(ang))
        cf = timescales(sc, params, fidelity="closed_form")
        per_phi["t_e"][i] = float(cf.t_e)
        per_phi["tau_lin"][i] = float(cf.tau_lin)
        for j, fid in enumerate(FIDELITIES):
            tr = simulate(sc, params, fidelity=fid, times=time)
            q[i, j], H[i, j] = tr.q.values, tr.H.values
            long = _measure_run(sc, params, fid, "isothermal", t_end)
            q_inf = tr.attrs["q_inf"]
            per_fid["t_flow"][i, j] = tr.attrs["t_flow"]
            per_fid["t_within_1pct"][i, j] = approach_time(long.time.values, long.q.values, q_inf)
            per_fid["t_rise_90"][i, j] = rise_time(long.time.values, long.q.values, q_inf)
            effects[i, j] = tr.attrs["effects"]
            if fid == "full":
                per_phi["t_bed"][i] = tr.attrs["t_bed"]
                per_phi["q_inf"][i], per_phi["H_inf"][i] = q_inf, tr.attrs["H_inf"]
    d3 = ("phi1", "fidelity", "time")
    d2 = ("phi1", "fidelity")
    k = float(cl.dense_limit_slope(params.e))
    ds = xr.Dataset(
        {
            "q": (d3, q, {"long_name": "particle flux", "units": FLUX_UNITS}),
            "H": (d3, H, {"long_name": "flow depth h - b", "units": LENGTH_UNITS}),
            "q_inf": (("phi1",), per_phi["q_inf"], {"long_name": "final steady flux", "units": FLUX_UNITS}),
            "H_inf": (("phi1",), per_phi["H_inf"], {"long_name": "final steady depth", "units": LENGTH_UNITS}),
            "t_bed": (
                ("phi1",),
                per_phi["t_bed"],
                {"long_name": "time for the bed to first reach mu_b = alpha (full model)", "units": TIME_UNITS},
            ),
            "t_e": (("phi1",), per_phi["t_e"], {"long_name": "erosion time scale, Eq. (28)", "units": TIME_UNITS}),
            "tau_lin": (
                ("phi1",),
                per_phi["tau_lin"],
                {
                    "long_name": "linearised flux relaxation time",
                    "units": TIME_UNITS,
                    "definition": DEFINITIONS["tau_lin"],
                },
            ),
            "t_flow": (
                d2,
                per_fid["t_flow"],
                {"long_name": "flux relaxation time", "units": TIME_UNITS, "definition": DEFINITIONS["t_flow"]},
            ),
            "t_within_1pct": (
                d2,
                per_fid["t_within_1pct"],
                {
                    "long_name": "time to get within 1 % of q_inf",
                    "units": TIME_UNITS,
                    "definition": MEASURE_DEFINITIONS["t_within_1pct"],
                },
            ),
            "t_rise_90": (
                d2,
                per_fid["t_rise_90"],
                {
                    "long_name": "time to reach 90 % of q_inf",
                    "units": TIME_UNITS,
                    "definition": MEASURE_DEFINITIONS["t_rise_90"],
                },
            ),
            "tan_phi1_over_k": (
                ("phi1",),
                np.tan(np.radians(phi1)) / k,
                {"long_name": "tan(phi1) / k(e), the closeness to the dense limit of Eq. (16)", "units": "1"},
            ),
        },
        coords={
            "phi1": ("phi1", phi1, {"long_name": "slope after the start", "units": "degree"}),
            "fidelity": ("fidelity", list(FIDELITIES), {"long_name": "model fidelity"}),
            "time": ("time", time, {"long_name": "time since the start", "units": TIME_UNITS}),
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


# --------------------------------------------------------------------------- figures


def _params_from_attrs(ds) -> Parameters:
    return Parameters(**{k: ds.attrs[f"param_{k}"] for k in Parameters.names()})


def _caption(fig, ds, wave_speed):
    fig.text(0.5, 0.008, caption(_params_from_attrs(ds), wave_speed), ha="center", va="bottom", fontsize=7)


def plot_bed(ds: xr.Dataset) -> Figure:
    """Fig. 1: bed b(t) and free surface h for erosion and deposition, plus mu_b(t) and b(t) at early times."""
    fig = plt.figure(figsize=(11, 5.2), dpi=100)
    gs = fig.add_gridspec(2, 2, width_ratios=(1.35, 1), left=0.06, right=0.98, top=0.93, bottom=0.16, hspace=0.38)
    ax = fig.add_subplot(gs[:, 0])
    ax_mu = fig.add_subplot(gs[0, 1])
    ax_b = fig.add_subplot(gs[1, 1], sharex=ax_mu)
    t = ds.time.values
    for case in ds.case.values:
        c = _COLOR[str(case)]
        sel = ds.sel(case=case)
        phi1 = float(sel.phi1)
        for fid in FIDELITIES:
            lab = f"b(t), {case} {float(ds.phi0):g}° → {phi1:g}°" if fid == "full" else None
            ax.plot(t, sel.b.sel(fidelity=fid), _STYLE[fid], color=c, label=lab)
            te = ds.time_early.values
            ax_mu.semilogx(te, sel.mu_b_early.sel(fidelity=fid), _STYLE[fid], color=c)
            ax_b.semilogx(te, np.abs(sel.b_early.sel(fidelity=fid)), _STYLE[fid], color=c)
        for a in (ax_mu, ax_b):
            a.axvline(float(sel.t_bed), color=c, ls=":", lw=1)
            a.axvline(float(sel.t_wave), color=c, ls="-.", lw=1)
    h = float(ds.h.isel(case=0))
    ax.axhline(h, color="k", lw=1.5, label=f"free surface h = {h:.2f} (fixed)")
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(-3.0, h + 1.5)
    ax.set_xlabel("time t  [(d/g)$^{1/2}$]")
    ax.set_ylabel("position normal to the bed  [d]")
    ax.set_title("(a) bed and free surface (Fig. 1)", fontsize=10)
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + _style_handles(), loc="center right", fontsize=8)
    late = ds.time >= 1.0
    gap = float(np.nanmax(np.abs(ds.b.sel(fidelity="full") - ds.b.sel(fidelity="reduced")).where(late)))
    jump = float(np.nanmax(np.abs(ds.b.sel(fidelity="reduced").isel(time=0))))
    ax.text(
        0.22,
        0.205,
        f"full and reduced coincide: |b_full - b_reduced| < {gap:.1e} d for t ≥ 1\n"
        f"(at t = 0+ the reduced bed jumps by up to {jump:.3f} d, panel c)",
        transform=ax.transAxes,
        fontsize=8,
        color="0.3",
        va="center",
    )
    alpha = ds.attrs["param_alpha"]
    ax_mu.axhline(alpha, color="k", lw=0.8)
    ax_mu.set_ylabel(r"$\mu_b$")
    ax_mu.set_title(r"(b) $\mu_b \to \alpha$ at $t_{bed}$ (dotted); $t_e$, $t_d$ (dash-dot)", fontsize=9)
    ax_b.set_ylabel("|b|  [d]")
    ax_b.set_yscale("log")
    ax_b.set_xlabel("time t  [(d/g)$^{1/2}$], log scale")
    ax_b.set_title(r"(c) early bed motion; the reduced model jumps to $\mu_b = \alpha$ at t = 0+", fontsize=9)
    _caption(fig, ds, ds.attrs["wave_speed"])
    return fig


def plot_flux(ds: xr.Dataset) -> Figure:
    """Fig. 2: flux q(t) for erosion and deposition, with q_inf, t_flow and the 1 % time marked."""
    fig, ax = plt.subplots(figsize=(8, 5), dpi=100)
    fig.subplots_adjust(left=0.09, right=0.97, top=0.93, bottom=0.17)
    t = ds.time.values
    for case in ds.case.values:
        c = _COLOR[str(case)]
        sel = ds.sel(case=case)
        for fid in FIDELITIES:
            lab = f"{case} {float(ds.phi0):g}° → {float(sel.phi1):g}°, {fid}"
            ax.plot(t, sel.q.sel(fidelity=fid), _STYLE[fid], color=c, label=lab)
        q_inf = float(sel.q_inf)
        ax.axhline(q_inf, color=c, lw=0.7, ls=":")
        qf = sel.q.sel(fidelity="full")
        tf = float(sel.t_flow.sel(fidelity="full"))
        t1 = float(sel.t_within_1pct.sel(fidelity="full"))
        ax.plot([tf], [np.interp(tf, t, qf)], "o", color=c, ms=5)
        if t1 <= t[-1]:
            ax.plot([t1], [np.interp(t1, t, qf)], "v", color=c, ms=6)
        ax.annotate(
            f"t_flow = {tf:.1f}, 1 % of q∞ at t = {t1:.0f}",
            (t[-1], q_inf),
            xytext=(-5, 6 if case == "erosion" else -12),
            textcoords="offset points",
            ha="right",
            fontsize=8,
            color=c,
        )
    ax.set_xlim(t[0], t[-1])
    span = float(ds.q_inf.max() - ds.q_inf.min())
    ax.set_ylim(float(ds.q_inf.min()) - 0.08 * span, float(ds.q_inf.max()) + 0.08 * span)
    ax.set_xlabel("time t  [(d/g)$^{1/2}$]")
    ax.set_ylabel("particle flux q  [d (g d)$^{1/2}$]")
    ax.set_title("Fig. 2: flux after a step of slope (o: t_flow, ▽: within 1 % of q∞)", fontsize=10)
    ax.legend(fontsize=8, loc="center right")
    _caption(fig, ds, ds.attrs["wave_speed"])
    return fig


def plot_timescales(ds: xr.Dataset) -> Figure:
    """Fig. 3: t_e and t_d against tan(phi1), with the full model's t_bed and the flux relaxation time."""
    fig, ax = plt.subplots(figsize=(8, 5.4), dpi=100)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.93, bottom=0.17)
    xe, xd = ds.tan_phi1_e.values, ds.tan_phi1_d.values
    ax.semilogy(xe, ds.t_e, "-", color=_COLOR["erosion"], label="t_e, Eq. (28)")
    ax.semilogy(xd, ds.t_d, "-", color=_COLOR["deposition"], label="t_d, Eq. (32), isothermal")
    if "t_d_isentropic" in ds:
        ax.semilogy(xd, ds.t_d_isentropic, "-.", color=_COLOR["deposition"], label="t_d, isentropic")
    if "t_bed_e" in ds:
        ax.semilogy(xe, ds.t_bed_e, "o", color=_COLOR["erosion"], ms=3, mfc="none", label="t_bed, full model")
        ax.semilogy(xd, ds.t_bed_d, "o", color=_COLOR["deposition"], ms=3, mfc="none", label="t_bed, full, isothermal")
        ax.semilogy(xd, ds.t_bed_d_isentropic, "x", color=_COLOR["deposition"], ms=3, label="t_bed, full, isentropic")
        for side in ("e", "d"):
            x = ds[f"tan_phi1_{side}"].values
            lab = (
                {"full": "t_flow, full", "reduced": "t_flow, reduced"}
                if side == "e"
                else {"full": None, "reduced": None}
            )
            ax.semilogy(x, ds[f"t_flow_{side}_full"], "-", color="0.3", label=lab["full"])
            ax.semilogy(x, ds[f"t_flow_{side}_reduced"], "--", color="k", label=lab["reduced"])
    tan0, alpha, k = ds.attrs["tan_phi0"], ds.attrs["alpha"], ds.attrs["dense_limit_slope_k"]
    for x, name in ((alpha, "α"), (tan0, f"tan {ds.attrs['phi0']:g}°"), (k, "k")):
        ax.axvline(x, color="0.5", lw=0.8, ls=":")
        ax.text(x, 0.97, " " + name, transform=ax.get_xaxis_transform(), ha="left", va="top", fontsize=8)
    ax.set_xlim(alpha - 0.005, k + 0.005)
    ax.set_xlabel("tan φ1")
    ax.set_ylabel("time  [(d/g)$^{1/2}$]")
    ax.set_title(f"Fig. 3: time scales against the final slope, φ0 = {ds.attrs['phi0']:g}°", fontsize=10)
    ax.legend(fontsize=7, loc="lower left", ncol=2)
    _caption(fig, ds, "isothermal/isentropic")
    return fig


def plot_from_rest(ds: xr.Dataset) -> Figure:
    """Fig. 4: flux from rest at each phi1, with q_inf and the 90 % rise time marked."""
    fig, ax = plt.subplots(figsize=(8, 5.2), dpi=100)
    fig.subplots_adjust(left=0.09, right=0.97, top=0.86, bottom=0.17)
    t = ds.time.values
    for i, ang in enumerate(ds.phi1.values):
        c = f"C{i}"
        sel = ds.sel(phi1=ang)
        for fid in FIDELITIES:
            lab = f"φ1 = {ang:g}°" if fid == "full" else None
            ax.plot(t, sel.q.sel(fidelity=fid), _STYLE[fid], color=c, label=lab)
        ax.axhline(float(sel.q_inf), color=c, lw=0.7, ls=":")
        t90 = float(sel.t_rise_90.sel(fidelity="full"))
        ax.plot([t90], [0.9 * float(sel.q_inf)], "v", color=c, ms=6)
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time t  [(d/g)$^{1/2}$]")
    ax.set_ylabel("particle flux q  [d (g d)$^{1/2}$]")
    secax = ax.secondary_xaxis(
        "top", functions=(lambda x: x * GLASS_BEAD_TIME_UNIT, lambda s: s / GLASS_BEAD_TIME_UNIT)
    )
    secax.set_xlabel("time [s] for 0.53 mm glass beads", fontsize=8)
    ax.set_title("Fig. 4: flux from rest (tan φ0 = α); dotted: q∞, ▽: 90 % of q∞", fontsize=10)
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + _style_handles(), fontsize=8, loc="upper left")
    _caption(fig, ds, "isothermal")
    return fig
