"""Figures of the accuracy study: functions that take its datasets and return matplotlib Figures (no files)."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from .calibration import power_of_two_at_least  # noqa: E402

_STYLE = {
    ("granular", "hybrid_sliding"): dict(color="k", marker="o", lw=2),
    ("scipy_DOP853", "mode_wise"): dict(color="0.5", marker="s", lw=1.5),
}
_COLORS = {"scipy_LSODA": "C0", "scipy_Radau": "C1", "scipy_BDF": "C2", "scipy_RK45": "C3"}
_EPS_MARK = {"switching": "x", 1e-4: "^", 1e-6: "v", 1e-8: "D"}


def _label(solver, variant, eps):
    if variant == "smoothed":
        return f"{solver.removeprefix('scipy_')} smoothed eps={eps:.0e}"
    if variant == "switching":
        return f"{solver.removeprefix('scipy_')} switching"
    if variant == "mode_wise":
        return "scipy DOP853 mode-wise (events)"
    return "granular hybrid sliding mode"


def work_precision_figure(ds: xr.Dataset) -> plt.Figure:
    """Error in t_flow and in q(t) against CPU time for every run of one scene; capped/failed runs marked."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 6), sharex=True)
    solver = ds.solver.values.astype(str)
    variant = ds.variant.values.astype(str)
    eps = ds.eps.values
    status = ds.status.values.astype(str)
    keys = []
    for s, v, e in zip(solver, variant, eps, strict=True):
        k = (s, v, None if math.isnan(e) else float(e))
        if k not in keys:
            keys.append(k)
    cap = float(ds.attrs.get("time_cap_s", np.nan))
    for ax, var, title in zip(
        axes, ("err_t_flow", "err_q"), ("relative error in t_flow", "max |q - q_ref| / |q_inf - q0|"), strict=True
    ):
        y_all = ds[var].values
        finite = y_all[np.isfinite(y_all) & (y_all > 0)]
        top = 10 ** math.ceil(math.log10(max(finite.max(), 1.0))) if finite.size else 1.0
        for s, v, e in keys:
            sel = (solver == s) & (variant == v) & ((np.isnan(eps)) if e is None else np.isclose(eps, e))
            x = ds.cpu_time.values[sel]
            y = np.clip(y_all[sel], 1e-16, None)
            st = status[sel]
            style = _STYLE.get((s, v))
            if style is None:
                style = dict(
                    color=_COLORS.get(s, "C4"),
                    marker=_EPS_MARK.get(v if e is None else e, "o"),
                    lw=1,
                    ls="--" if v == "smoothed" else ":",
                )
            ok = np.array([t == "ok" for t in st]) & np.isfinite(y)
            if ok.any():
                ax.plot(x[ok], y[ok], label=_label(s, v, e), ms=5, **style)
            bad = np.array([t != "ok" and t != "skipped" for t in st])
            if bad.any():
                kw = {k: style[k] for k in ("color",)}
                ax.plot(
                    x[bad],
                    np.full(bad.sum(), top * 3),
                    ls="none",
                    marker="X" if "capped" in st[bad][0] else "v",
                    ms=8,
                    mfc="none",
                    **kw,
                )
        ax.axhline(top * 3, color="0.8", lw=0.8)
        ax.text(
            0.01,
            0.985,
            "capped (X) or failed (v): no answer",
            transform=ax.transAxes,
            va="top",
            fontsize=8,
            color="0.4",
        )
        if math.isfinite(cap):
            ax.axvline(cap, color="r", lw=0.8, ls=":")
        ax.set(xscale="log", yscale="log", xlabel="CPU time per run [s]", ylabel=title)
        ax.grid(True, which="major", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=4)
    fig.suptitle(
        f"Work precision, {ds.attrs.get('scene_label', ds.attrs.get('scene'))}: reference t_flow = "
        f"{ds.attrs['t_flow_ref']:.12g} (checked to {max(ds.attrs['reference_check_project_t_flow_rel'], ds.attrs['reference_check_quadrature_rel']):.1e}),"
        f" cap {cap:g} s",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return fig


def reduced_resolution_figure(ds: xr.Dataset) -> plt.Figure:
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
    for sc in ds.scene.values:
        d = ds.sel(scene=sc)
        a.plot(d.nodes, np.clip(d.err_max, 1e-17, None), "o-", label=f"{sc} (max)")
        a.plot(d.nodes, np.clip(d.err_median, 1e-17, None), ".:", color=a.lines[-1].get_color(), label=f"{sc} (median)")
        b.plot(d.nodes, d.time_per_sample * 1e6, "o-", label=str(sc))
    a.set(xscale="log", yscale="log", xlabel="Gauss-Legendre nodes", ylabel="relative error in t_flow (vs 1000 nodes)")
    b.set(xscale="log", xlabel="Gauss-Legendre nodes", ylabel="CPU time per sample [us]")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Reduced model: quadrature resolution over the box ({ds.attrs['n_samples']} samples)")
    fig.tight_layout()
    return fig


def ladder_figure(ds: xr.Dataset) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(7.5, 5))
    markers = dict(zip(ds.fidelity.values, "osDv^<>", strict=False))
    for k, sc in enumerate(ds.scene.values):
        d = ds.sel(scene=sc)
        for fid in ds.fidelity.values:
            e = d.sel(fidelity=fid)
            ax.errorbar(
                float(e.time_per_sample) * 1e6,
                max(float(e.err_median), 1e-16),
                yerr=[[0], [max(float(e.err_max), 1e-16) - max(float(e.err_median), 1e-16)]],
                marker=markers[fid],
                color=f"C{k}",
                ls="none",
                capsize=3,
                label=f"{sc}: {fid}",
            )
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="CPU time per sample [us]",
        ylabel="relative error in t_flow (median, bar to max)",
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    ax.set_title(f"Fidelity ladder over the box ({ds.attrs['n_samples']} samples), reference full @ 1e-13")
    fig.tight_layout()
    return fig


def _pow2(n: float, how: int) -> str:
    """A needed N as the next power of two at or above it, "2^13"; "≤ 2^8" when the smallest N measured
    suffices; "2^17 extrap." beyond the largest N measured."""
    k = power_of_two_at_least(n)
    return "—" if k is None else f"≤ 2^{k}" if how == 2 else f"2^{k}" + (" extrap." if how == 1 else "")


def sobol_figure(ds: xr.Dataset) -> plt.Figure:
    """The Sobol' estimation cost (:func:`granular.accuracy.cost_ladder`): for each output, the largest
    ST's real error (z x RMS over seeds, solid) and mean reported half-width (dashed) against N and
    against CPU time per estimate, one colour per method, the target half-width as a line."""
    outputs = list(ds.output.values)
    fig, axes = plt.subplots(len(outputs), 2, figsize=(12, 4.8 * len(outputs)), squeeze=False)
    z, target = float(ds.attrs["z"]), float(ds.attrs["target_half_width"])
    N = ds.N.values
    for i, out in enumerate(outputs):
        big = str(ds.largest_index.sel(output=out).values)
        d = ds.sel(output=out, kind="ST", parameter=big)
        for k, m in enumerate(ds.interval.values):
            e = d.sel(interval=m)
            color = "k" if int(e.replicates) == 1 else f"C{k - 1}"
            label = (
                f"{m}: N needed {_pow2(float(e.N_needed), int(e.N_needed_how))} (half-width),"
                f" {_pow2(float(e.N_needed_error), int(e.N_needed_error_how))} (real error)"
            )
            for ax, x in zip(axes[i], (N, e.cpu_per_estimate.values), strict=True):
                ax.plot(x, z * e.rms_error.values, "o-", color=color, ms=4, label=label)
                ax.plot(x, e.mean_half_width.values, "s--", color=color, ms=3, mfc="none")
        ref = float(d.reference_index)
        for ax, xlabel in zip(axes[i], ("base sample size N", "CPU time per estimate [s]"), strict=True):
            ax.axhline(target, color="r", lw=0.8, ls=":")
            ax.set(xscale="log", yscale="log", xlabel=xlabel, ylabel=f"ST({big}): error / half-width")
            ax.set_title(f"{out}: largest ST({big}) = {ref:.2f}", fontsize=9)
            ax.grid(True, which="major", alpha=0.3)
        axes[i, 0].set_xscale("log", base=2)
        axes[i, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle(
        f"Sobol' estimation cost, {ds.attrs['scene']} (reduced fidelity): real error over {ds.attrs['n_seeds']}"
        f" independent seeds against a reference of N = 2^{round(math.log2(ds.attrs['reference_N']))}\n"
        f"solid: {z:.2f} x real RMS error; dashed: mean reported half-width; dotted: target {target:g}",
        fontsize=10,
    )
    fig.tight_layout()
    return fig
