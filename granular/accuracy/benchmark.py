"""The benchmark: what this project costs against the obvious alternatives, measured side by side in
one process (rule ``accuracy_benchmark``, and ``python -m granular.accuracy``, which can add the whole
study's wall time, ``default_study_s``, measured outside the rule graph).

Timings are CPU time (``time.process_time``), the minimum over repeats, of single-threaded code:
samples per second per core. Each entry records the accuracy at which it was measured
(relative error in t_flow against the full model at rtol 1e-13, itself checked against the
independent reference of :mod:`granular.accuracy`). Every number comes from one run on one machine;
the ratios are the quantities to compare across machines, not the absolute values.
"""

from __future__ import annotations

import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

from .. import io
from ..model import timescales
from ..trajectory import simulate
from .baselines import scipy_run
from .box import box_samples, default_box
from .case import SCENES, make_case, output_times
from .project import project_problem, project_trajectory
from .timing import cpu_time
from .verified import REFERENCE_RTOL, reference

TARGETS = {
    "reduced_samples_per_s": 1e6,
    "full_samples_per_s": 1e3,
    "speedup_full_vs_naive": 1e4,
    "single_simulation_s": 2e-3,
}
FULL_ACCURACY = 1e-6
CANDIDATE_RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)


def _rel_err(x, ref, ok):
    return float(np.max(np.abs(x[ok] - ref[ok]) / ref[ok]))


def bench_reduced(box: dict, n: int = 100_000, n_acc: int = 1024, repeats: int = 5) -> dict:
    """Reduced fidelity on n box samples per scene: (t_e, t_flow, tau_lin) and (t_d, t_flow, tau_lin)."""
    params = box_samples(box, n, seed=1)
    small = box_samples(box, n_acc, seed=2)
    per_scene = {}
    for name in ("erosion", "deposition"):
        scene = SCENES[name]
        t = cpu_time(lambda s=scene: timescales(s, params, fidelity="reduced"), min_total=0.0, max_repeats=repeats)
        ref = timescales(scene, small, fidelity="full", rtol=REFERENCE_RTOL)
        red = timescales(scene, small, fidelity="reduced")
        ok = ref.valid.values & red.valid.values
        per_scene[name] = {
            "samples_per_s": n / t,
            "seconds": t,
            "outputs": ["t_e" if name == "erosion" else "t_d", "t_flow", "tau_lin"],
            "rel_error_t_flow": _rel_err(red.t_flow.values, ref.t_flow.values, ok),
        }
    worst = min(per_scene.values(), key=lambda d: d["samples_per_s"])
    return {
        "value": worst["samples_per_s"],
        "rel_error_t_flow": max(d["rel_error_t_flow"] for d in per_scene.values()),
        "n_samples": n,
        "per_scene": per_scene,
        "note": (
            "granular.timescales(fidelity='reduced') (16 quadrature nodes, the default) end to end (validation, kernel, xarray),"
            f" {n} samples of the default box per scene, single thread; value = slower scene. rel_error_t_flow:"
            f" max over {n_acc} box samples against the full model at rtol 1e-13 (the reduced model's own"
            " error: it ignores the off-manifold transient; its quadrature error is < 1e-15)"
        ),
    }


def bench_full(box: dict, n: int = 2048, target: float = FULL_ACCURACY, repeats: int = 3) -> dict:
    """Full fidelity over the box at the loosest rtol whose max t_flow error is <= target, per scene."""
    params = box_samples(box, n, seed=3)
    per_scene = {}
    for name in ("erosion", "deposition", "from_rest"):
        scene = SCENES[name]
        ref = timescales(scene, params, fidelity="full", rtol=REFERENCE_RTOL)
        chosen = None
        for rtol in CANDIDATE_RTOLS:
            out = timescales(scene, params, fidelity="full", rtol=rtol)
            ok = ref.valid.values & out.valid.values
            err = _rel_err(out.t_flow.values, ref.t_flow.values, ok)
            if err <= target:
                chosen = (rtol, err)
                break
        rtol, err = chosen if chosen else (CANDIDATE_RTOLS[-1], err)
        t = cpu_time(
            lambda s=scene, r=rtol: timescales(s, params, fidelity="full", rtol=r), min_total=0.0, max_repeats=repeats
        )
        per_scene[name] = {"samples_per_s": n / t, "rtol": rtol, "rel_error_t_flow": err, "seconds": t}
    e = per_scene["erosion"]
    return {
        "value": e["samples_per_s"],
        "rel_error_t_flow": e["rel_error_t_flow"],
        "rtol": e["rtol"],
        "n_samples": n,
        "per_scene": per_scene,
        "note": (
            "granular.timescales(fidelity='full') end to end, erosion 28->29 over the default box (value); rtol"
            f" the loosest of {list(CANDIDATE_RTOLS)} whose max relative error in t_flow over the {n} samples is"
            f" <= {target:g} against rtol 1e-13"
        ),
    }


def bench_single_simulation(repeats: int = 50) -> dict:
    """One full simulation of the 28 -> 29 step to t = 300 at rtol 1e-8: public API and kernel alone."""
    scene = SCENES["erosion"]
    t_api = cpu_time(lambda: simulate(scene, rtol=1e-8, t_end=300.0), min_total=0.2, max_repeats=repeats)
    c = make_case("erosion")
    run = project_trajectory(c, 1e-8)
    t_kernel = cpu_time(project_problem(c, 1e-8).timed_call(run.time), min_total=0.2, max_repeats=1000)
    ref = reference(c)
    return {
        "value": t_api,
        "kernel_s": t_kernel,
        "n_steps": run.n_steps,
        "rel_error_t_flow": abs(run.t_flow - ref["t_flow"]) / ref["t_flow"],
        "err_q": float(np.max(np.abs(run.q - ref["q"]))) / abs(c.q_inf - c.q0),
        "note": (
            "granular.simulate(Scene.step(28, 29), rtol=1e-8, t_end=300, 601 output times): value is the public call"
            " (setup, compiled integration, xarray Dataset); kernel_s the compiled integration alone. Errors"
            " against the independent reference (err_q: max |q - q_ref| / |q_inf - q0|)"
        ),
    }


def bench_naive(cap: float = 3.0, methods=("LSODA", "RK45", "Radau", "BDF", "DOP853")) -> dict:
    """Per-sample scipy solve_ivp on the plain switching right-hand side, erosion 28 -> 29, under a CPU cap."""
    c = make_case("erosion")
    ref = reference(c)
    runs = {}
    for m in methods:
        r = scipy_run(c, m, 1e-3, None, cap)
        done = not r["capped"] and r["status"] == "ok"
        t_needed = ref["t_flow"]
        if done:
            est = r["cpu_time"]
        elif r["capped"] and r["t_reached"] > 0:
            est = r["cpu_time"] * t_needed / r["t_reached"]
        else:
            est = math.inf
        runs[m] = {
            "rtol": 1e-3,
            "capped": r["capped"],
            "status": r["status"],
            "cpu_time_s": r["cpu_time"],
            "t_reached": r["t_reached"],
            "t_flow_needed": t_needed,
            "fraction_of_t_flow_reached": min(1.0, r["t_reached"] / t_needed),
            "n_rhs": r["n_rhs"],
            "estimated_s_per_sample": est,
            "rel_error_t_flow": (abs(r["t_flow"] - ref["t_flow"]) / ref["t_flow"])
            if math.isfinite(r["t_flow"])
            else None,
        }
    ls = runs["LSODA"]
    value = 1.0 / ls["estimated_s_per_sample"] if math.isfinite(ls["estimated_s_per_sample"]) else 0.0
    return {
        "value": value,
        "rel_error_t_flow": ls["rel_error_t_flow"],
        "time_cap_s": cap,
        "per_method": runs,
        "note": (
            "scipy.integrate.solve_ivp(method='LSODA', rtol=1e-3) per sample on the plain switching right-hand side"
            f" (erosion 28->29, paper values), stopped at a {cap:g} s CPU cap. It chatters on mu_b = alpha and does"
            " not reach t_flow: value = t_reached / (t_flow * cpu_time), i.e. samples/s if it kept the pace it had"
            " when stopped, at rtol 1e-3 (no accuracy reached: rel_error_t_flow null). An optimistic estimate:"
            " tighter tolerances only cost more"
        ),
    }


def bench_alternatives(cap: float = 3.0) -> dict:
    """The better scipy alternatives: the smoothed switch (implicit methods) and the mode-wise method."""
    c = make_case("erosion")
    ref = reference(c)
    out = {}
    for m in ("LSODA", "BDF"):
        for eps in (1e-6, 1e-8):
            for rtol in (1e-8, 1e-10):
                r = scipy_run(c, m, rtol, eps, cap)
                err = abs(r["t_flow"] - ref["t_flow"]) / ref["t_flow"] if math.isfinite(r["t_flow"]) else None
                cpu = r["cpu_time"]
                if r["status"] == "ok" and cpu < 0.05:
                    cpu = cpu_time(lambda m=m, e=eps, rt=rtol: scipy_run(c, m, rt, e, cap), 0.05, 20)
                out[f"{m}_smoothed_eps{eps:.0e}_rtol{rtol:.0e}"] = {
                    "samples_per_s": 1.0 / cpu if r["status"] == "ok" else 0.0,
                    "rel_error_t_flow": err,
                    "status": r["status"],
                }
    for rtol in (1e-6, 1e-7, 1e-8):
        t = cpu_time(lambda r=rtol: reference(c, output_times(300.0, 3), r, checks=False), 0.1, 20)
        tf = reference(c, output_times(300.0, 3), rtol, checks=False)["t_flow"]
        out[f"DOP853_mode_wise_rtol{rtol:.0e}"] = {
            "samples_per_s": 1.0 / t,
            "rel_error_t_flow": abs(tf - ref["t_flow"]) / ref["t_flow"],
            "status": "ok",
        }
    return out


def not_measured(note: str) -> dict:
    """A benchmark entry that holds no measurement, and says why in ``note``."""
    return {"value": None, "rel_error_t_flow": None, "note": note}


def run(cap: float = 3.0, quick: bool = False) -> dict:
    """All in-process measurements of the benchmark, in one run; returns the JSON-ready dict. Its
    ``default_study_s`` is :func:`not_measured`: the whole study's wall time is measured from the command
    line (``python -m granular.accuracy --with-study``), which fills it in."""
    box = default_box()
    _warm_up(box)
    n_red = 10_000 if quick else 100_000
    res = {
        "reduced_samples_per_s": bench_reduced(box, n_red),
        "full_samples_per_s": bench_full(box, 256 if quick else 2048),
        "single_simulation_s": bench_single_simulation(),
        "naive_full_samples_per_s": bench_naive(cap),
    }
    res["scipy_alternatives"] = {
        "value": None,
        "rel_error_t_flow": None,
        "per_variant": bench_alternatives(cap),
        "note": "erosion 28->29 at the paper's values; samples/s = 1 / CPU time of one run to t = 300",
    }
    naive = res["naive_full_samples_per_s"]["value"]
    full = res["full_samples_per_s"]["value"]
    res["speedup_full_vs_naive"] = {
        "value": full / naive if naive > 0 else None,
        "rel_error_t_flow": res["full_samples_per_s"]["rel_error_t_flow"],
        "naive_rel_error_t_flow": None,
        "note": (
            "full_samples_per_s / naive_full_samples_per_s; the full model at the accuracy given, the naive"
            " baseline at rtol 1e-3 without reaching t_flow (its pace when capped, optimistic): a lower bound"
        ),
    }
    res["default_study_s"] = not_measured("not measured in this run: pass --with-study")
    res["targets"] = TARGETS
    res["machine"] = {
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "cpu_count": os.cpu_count(),
        "timer": "time.process_time (CPU time), min over repeats; default_study_s is wall time",
    }
    res["box"] = box
    return res


def _warm_up(box: dict) -> None:
    """Compile or load every numba kernel once, so no timing includes it."""
    p = box_samples(box, 8, seed=9)
    for name, scene in SCENES.items():
        for fid in ("closed_form", "reduced", "full"):
            timescales(scene, p, fidelity=fid)
        c = make_case(name)
        project_trajectory(c, 1e-6)
    simulate(SCENES["erosion"])


def table(res: dict) -> str:
    """The printed summary: value, accuracy, target, verdict."""

    def fmt(x):
        return "null" if x is None else (f"{x:.3g}" if isinstance(x, float | int) else str(x))

    lines = [f"{'quantity':<40} {'value':>12} {'rel err t_flow':>15} {'target':>10}  verdict / note", "-" * 100]

    def row(key, value, err, target, higher_better=True, note=""):
        if target is None or value is None:
            verdict = ""
        else:
            verdict = "meets" if (value >= target if higher_better else value <= target) else "MISSES"
        lines.append(f"{key:<40} {fmt(value):>12} {fmt(err):>15} {fmt(target):>10}  {verdict} {note}".rstrip())

    r = res["reduced_samples_per_s"]
    row("reduced_samples_per_s", r["value"], r["rel_error_t_flow"], TARGETS["reduced_samples_per_s"])
    f = res["full_samples_per_s"]
    row(
        "full_samples_per_s",
        f["value"],
        f["rel_error_t_flow"],
        TARGETS["full_samples_per_s"],
        note=f"(rtol {f['rtol']:g})",
    )
    for name, d in f["per_scene"].items():
        row(f"  full {name}", d["samples_per_s"], d["rel_error_t_flow"], None, note=f"(rtol {d['rtol']:g})")
    s = res["single_simulation_s"]
    row(
        "single_simulation_s",
        s["value"],
        s["rel_error_t_flow"],
        TARGETS["single_simulation_s"],
        False,
        note=f"(kernel alone {s['kernel_s']:.3g} s, {s['n_steps']} steps)",
    )
    n = res["naive_full_samples_per_s"]
    row("naive_full_samples_per_s", n["value"], n["rel_error_t_flow"], None, note="(LSODA, estimate; capped)")
    for m, d in n["per_method"].items():
        what = f"capped at t = {d['t_reached']:.3g} of {d['t_flow_needed']:.3g}" if d["capped"] else d["status"][:50]
        est = d["estimated_s_per_sample"]
        row(
            f"  switching {m}",
            1.0 / est if math.isfinite(est) else 0.0,
            d["rel_error_t_flow"],
            None,
            note=f"({what}, {d['cpu_time_s']:.2g} s)",
        )
    for k, d in res["scipy_alternatives"]["per_variant"].items():
        row(
            f"  {k}"[:40],
            d["samples_per_s"],
            d["rel_error_t_flow"],
            None,
            note=d["status"][:40] if d["status"] != "ok" else "",
        )
    sp = res["speedup_full_vs_naive"]
    row(
        "speedup_full_vs_naive",
        sp["value"],
        sp["rel_error_t_flow"],
        TARGETS["speedup_full_vs_naive"],
        note="(lower bound)",
    )
    d = res["default_study_s"]
    row("default_study_s", d["value"], None, None, note=d["note"][:60] if d["value"] is None else "")
    return "\n".join(lines)


def _json_default(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(type(x).__name__)


def write_json(res: dict, path: Path) -> Path:
    """The benchmark's results as JSON (inf and NaN as null), atomically through granular.io."""
    return io.write_json(_finite(res), path, default=_json_default)


def _finite(x):
    """JSON has no inf/NaN: write them as null."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    if isinstance(x, float | np.floating) and not math.isfinite(float(x)):
        return None
    return x
