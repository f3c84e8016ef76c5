"""Work precision of one scene: error in q(t) and t_flow against the verified reference, vs CPU time.

Runs (dimension ``run``): the project's integrator at a range of tolerances; scipy ``solve_ivp``
with each method and tolerance on the plain switching right-hand side and on its tanh blends; and
scipy DOP853 mode-wise with events (the reference method at looser tolerances).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .. import units
from ..model import FLUX_UNITS, TIME_UNITS
from ..parameters import Parameters
from ..units import cf as cf_units
from .baselines import scipy_run
from .case import T_END, Case, make_case, output_times
from .project import project_problem, project_trajectory
from .timing import cpu_time
from .verified import REFERENCE_METHOD, REFERENCE_RTOL, reference

PROJECT_RTOLS = tuple(10.0**-k for k in range(3, 13))
SCIPY_METHODS = ("LSODA", "Radau", "BDF", "RK45")
SCIPY_RTOLS = (1e-3, 1e-5, 1e-7, 1e-9)
SMOOTHING_WIDTHS = (1e-4, 1e-6, 1e-8)
DEFINITIONS = {
    "err_t_flow": "|t_flow - t_flow_ref| / t_flow_ref",
    "err_q": "max over the output grid of |q(t) - q_ref(t)| / |q_inf - q0|",
    "cpu_time": "time.process_time of one run (minimum over repeats for cheap runs)",
    "t_flow": "first t with |q(t) - q_inf| <= |q0 - q_inf| / exp(1)",
}
_ROW_ATTRS = {
    "solver": ("integrator", "1"),
    "variant": ("right-hand side: hybrid_sliding, mode_wise, switching or smoothed", "1"),
    "eps": ("width of the tanh blend in mu_b - alpha (NaN: none)", "1"),
    "rtol": ("relative tolerance", "1"),
    "cpu_time": ("CPU time of one run", "s"),
    "err_t_flow": ("relative error in t_flow", "1"),
    "err_q": ("max error in q(t) relative to |q_inf - q0|", "1"),
    "t_flow": ("flux relaxation time", TIME_UNITS),
    "capped": ("run stopped at the CPU time cap", "1"),
    "t_reached": ("largest model time the run reached", TIME_UNITS),
    "n_work": ("steps (granular) or right-hand-side evaluations (scipy)", "1"),
    "status": ("outcome of the run", "1"),
}


def _errors(c: Case, ref: dict, q, t_flow):
    scale = abs(c.q_inf - c.q0)
    err_q = float(np.max(np.abs(np.asarray(q) - ref["q"]))) / scale if np.all(np.isfinite(q)) else math.nan
    err_t = abs(t_flow - ref["t_flow"]) / ref["t_flow"] if math.isfinite(t_flow) else math.nan
    return err_q, err_t


class _Rows:
    """The runs of the study, one dict per run, errors against the reference."""

    def __init__(self, c: Case, ref: dict):
        self.c, self.ref, self.rows = c, ref, []

    def add(self, solver, variant, eps, rtol, cpu, q, tf, capped=False, t_reached=math.nan, n=0, status="ok"):
        err_q, err_t = _errors(self.c, self.ref, q, tf)
        self.rows.append(
            dict(
                solver=solver,
                variant=variant,
                eps=math.nan if eps is None else eps,
                rtol=rtol,
                cpu_time=cpu,
                err_t_flow=err_t,
                err_q=err_q,
                t_flow=tf,
                capped=capped,
                t_reached=t_reached,
                n_work=n,
                status=status,
            )
        )


def _scipy_runs(rows: _Rows, c: Case, times, methods, rtols, widths, cap, min_total) -> None:
    """Every scipy method on the switching and smoothed right-hand sides, tolerances loosest first.

    A method/variant that hits the cap at one tolerance is not run at tighter ones (they cost
    more); those rows are kept with status ``skipped``.
    """
    variants = [("switching", None)] + [("smoothed", e) for e in widths]
    for method in methods:
        for variant, eps in variants:
            hit = False
            for rtol in rtols:
                if hit:
                    rows.add(f"scipy_{method}", variant, eps, rtol, math.nan, [math.nan], math.nan, status="skipped")
                    continue
                r = scipy_run(c, method, rtol, eps, cap, times)
                cpu = r["cpu_time"]
                if not r["capped"] and cpu < min_total:
                    cpu = min(
                        cpu, cpu_time(lambda m=method, rt=rtol, e=eps: scipy_run(c, m, rt, e, cap, times), min_total)
                    )
                rows.add(
                    f"scipy_{method}",
                    variant,
                    eps,
                    rtol,
                    cpu,
                    r["q"],
                    r["t_flow"],
                    r["capped"],
                    r["t_reached"],
                    r["n_rhs"],
                    r["status"],
                )
                hit = r["capped"]


def work_precision(
    scene: str,
    params: Parameters | None = None,
    *,
    project_rtols=PROJECT_RTOLS,
    scipy_methods=SCIPY_METHODS,
    scipy_rtols=SCIPY_RTOLS,
    smoothing_widths=SMOOTHING_WIDTHS,
    cap: float = 2.0,
    times: np.ndarray | None = None,
    min_total: float = 0.05,
) -> xr.Dataset:
    """Error in q(t) and t_flow against the verified reference, vs CPU time, for one scene.

    Runs (dimension ``run``): the project's integrator at ``project_rtols``; scipy ``solve_ivp`` with
    each of ``scipy_methods`` at ``scipy_rtols`` on the plain switching right-hand side (variant
    ``switching``) and on the tanh blend of each width in ``smoothing_widths`` (``smoothed``); and
    scipy DOP853 mode-wise with events (``mode_wise``, the reference method at looser tolerances).
    A scipy method/variant that hits the cap at one tolerance is not run at tighter ones (they cost
    more); those rows are kept with status ``skipped``.
    """
    c = make_case(scene, params)
    times = output_times() if times is None else np.asarray(times, dtype=float)
    ref = reference(c, times)
    best = project_trajectory(c, REFERENCE_RTOL, times)
    rows = _Rows(c, ref)
    for rtol in project_rtols:
        run = project_trajectory(c, rtol, times)
        cpu = cpu_time(project_problem(c, rtol).timed_call(times), min_total)
        rows.add("granular", "hybrid_sliding", None, rtol, cpu, run.q, run.t_flow, n=run.n_steps, t_reached=T_END)
    for rtol in (1e-4, 1e-7, 1e-10):
        cpu = cpu_time(lambda r=rtol: reference(c, times, r, checks=False), min_total)
        r = reference(c, times, rtol)
        rows.add("scipy_DOP853", "mode_wise", None, rtol, cpu, r["q"], r["t_flow"], t_reached=T_END)
    _scipy_runs(rows, c, times, scipy_methods, scipy_rtols, smoothing_widths, cap, min_total)
    ds = _rows_to_dataset(rows.rows, "run")
    ds["t"] = ("t", times, {"long_name": "time since the step", **units.cf(TIME_UNITS)})
    ds["q_ref"] = ("t", ref["q"], {"long_name": "reference flux q(t) (independent method)", **units.cf(FLUX_UNITS)})
    ds["q_project_1e13"] = (
        "t",
        best.q,
        {"long_name": "flux q(t) of the project's integrator at rtol 1e-13", **units.cf(FLUX_UNITS)},
    )
    ds.attrs.update(_attrs(scene, c, ref, best, cap))
    return ds


def _attrs(scene: str, c: Case, ref: dict, best, cap: float) -> dict:
    """The scene, the reference and its checks against quadrature and the project's integrator at 1e-13."""
    scale = abs(c.q_inf - c.q0)
    return dict(
        scene=scene,
        scene_label=c.scene.label(),
        t_flow_ref=ref["t_flow"],
        t_flow_ref_quadrature=ref["t_flow_quad"],
        t_flow_project_1e13=best.t_flow,
        t_bed_ref=ref["t_bed"],
        t_bed_project_1e13=best.t_bed,
        reference_method=REFERENCE_METHOD,
        reference_check_quadrature_rel=abs(ref["t_flow_quad"] - ref["t_flow"]) / ref["t_flow"],
        reference_check_project_t_flow_rel=abs(best.t_flow - ref["t_flow"]) / ref["t_flow"],
        reference_check_project_q=float(np.max(np.abs(best.q - ref["q"]))) / scale,
        reference_sliding_admissible=int(ref["admissible"]),
        time_cap_s=cap,
        q0=c.q0,
        q_inf=c.q_inf,
        **{f"definition_{k}": v for k, v in DEFINITIONS.items()},
    )


def _rows_to_dataset(rows: list[dict], dim: str) -> xr.Dataset:
    ds = xr.Dataset()
    for key in rows[0]:
        vals = [r[key] for r in rows]
        arr = np.array(vals, dtype=object if isinstance(vals[0], str) else None)
        if arr.dtype == object:
            arr = arr.astype(str)
        long_name, units = _ROW_ATTRS.get(key, (key, "1"))
        attrs = {"long_name": long_name, **cf_units(units)}
        if key in DEFINITIONS:
            attrs["definition"] = DEFINITIONS[key]
        ds[key] = (dim, arr, attrs)
    return ds
