"""Study figures: each function takes datasets (sobol.nc, separation.nc, samples.nc) and returns a Figure.

Nothing here reads or writes files; :mod:`granular.steps` saves the Figures (``figures.format``). Every
figure states in its title the scene, the fidelity and, where blocks were dropped because samples
fell outside the model, how many.
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .study.attrs import dropped_text


def _variants(ds: xr.Dataset):
    """(label, 1-D dataset) per wave speed, or one unlabelled entry."""
    if "wave_speed" in ds.dims:
        return [(f"{w} wave speed", ds.sel(wave_speed=w)) for w in ds["wave_speed"].values.tolist()]
    return [("", ds)]


def _dropped_note(ds: xr.Dataset) -> str:
    if "n_blocks_dropped" not in ds:
        return ""
    dropped = int(np.atleast_1d(ds["n_blocks_dropped"].values).max())
    return f"\n{dropped_text(dropped, ds.attrs['N'])}" if dropped else ""


def _title(ds: xr.Dataset, what: str) -> str:
    transform = ds.attrs.get("transform", "none")
    of = f" of {transform} of each output" if transform != "none" else ""
    return f"{what}{of}: {ds.attrs.get('scene', '')}, {ds.attrs.get('fidelity', '')} fidelity{_dropped_note(ds)}"


_INDEX_COLORS = {"S1": "C0", "ST": "C1"}


# Every tick is an object matplotlib lays out on each draw, and the figures are most of a scene job's
# time at the default N: log axes keep the minor ticks only where they carry the labels.
def _lean_log_ticks(axis, span: float) -> None:
    """Minor ticks of a log axis spanning ``span`` (a factor): none beyond two decades, at 2 and 5 below."""
    from matplotlib.ticker import LogLocator, NullLocator

    axis.set_minor_locator(NullLocator() if span >= 100 else LogLocator(subs=(2.0, 5.0)))


def _ticks_at(axis, values) -> None:
    """Ticks at ``values`` only, labelled as powers of two (the nested prefixes N/4, N/2, N)."""
    from matplotlib.ticker import NullLocator

    axis.set_ticks(values, [f"2^{int(round(np.log2(v)))}" for v in values])
    axis.set_minor_locator(NullLocator())


def _index_legend(fig: Figure, ncol: int = 4) -> None:
    """One legend for the figure, built from proxies (a bar's own hatching would mislabel S1 and ST)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Patch(facecolor=_INDEX_COLORS["S1"], label="S1 (first order)"),
        Patch(facecolor=_INDEX_COLORS["ST"], label="ST (total)"),
        Patch(facecolor="white", edgecolor="0.3", hatch="///", label="not distinguishable from zero"),
        Line2D([], [], ls="none", marker="v", color="0.3", mfc="white", label="(marked below the axis)"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=ncol, fontsize=8, frameon=False)


def sobol_indices(sobol: xr.Dataset) -> Figure:
    """S1 and ST with their confidence bars, one panel per output (rows: wave speeds).

    An index not distinguishable from zero (``*_above_noise`` false: its lower bound does not clear the
    dummy's noise floor or the round-off floor) is drawn as an open, hatched bar and marked with an open
    triangle below the axis, so it shows however small the bar.
    """
    variants = _variants(sobol)
    outputs = sobol["output"].values.tolist()
    params = sobol["parameter"].values.tolist()
    fig = Figure(figsize=(3.2 * len(outputs), 2.9 * len(variants) + 1.0), layout="constrained")
    axes = fig.subplots(len(variants), len(outputs), squeeze=False, sharey=True)
    x = np.arange(len(params))
    w = 0.38
    level = f"{100 * float(sobol.attrs.get('confidence_level', 0.95)):g} %"
    for row, (label, ds) in enumerate(variants):
        for col, out in enumerate(outputs):
            ax = axes[row, col]
            for name, shift in (("S1", -w / 2), ("ST", w / 2)):
                color = _INDEX_COLORS[name]
                val = ds[name].sel(output=out).values
                err = ds[f"{name}_conf"].sel(output=out).values
                above = ds[f"{name}_above_noise"].sel(output=out).values.astype(bool)
                ax.bar(x[above] + shift, val[above], w, yerr=err[above], color=color, capsize=2)
                ax.bar(
                    x[~above] + shift,
                    val[~above],
                    w,
                    yerr=err[~above],
                    facecolor="white",
                    edgecolor=color,
                    hatch="///",
                    capsize=2,
                    ecolor="0.3",
                )
                ax.plot(x[~above] + shift, np.full((~above).sum(), -0.035), "v", color=color, mfc="white", ms=4)
            ax.axhline(0.0, color="k", lw=0.6)
            ax.set_xticks(x, params, rotation=45, ha="right")
            ax.set_title(f"{out}" + (f"\n{label}" if label else ""), fontsize=9)
            ax.set_ylim(min(-0.07, ax.get_ylim()[0]), 1.1)
            if col == 0:
                ax.set_ylabel(f"Sobol' index ({level} interval)")
    _index_legend(fig)
    fig.suptitle(_title(sobol, "Sobol' indices"), fontsize=9)
    return fig


def second_order(sobol: xr.Dataset) -> Figure:
    """S2 as a heatmap per output (upper triangle; rows: wave speeds); pairs below the noise floor are greyed."""
    from matplotlib.colors import TwoSlopeNorm

    variants = _variants(sobol)
    outputs = sobol["output"].values.tolist()
    params = sobol["parameter"].values.tolist()
    D = len(params)
    fig = Figure(figsize=(2.9 * len(outputs) + 0.8, 2.8 * len(variants) + 0.8), layout="constrained")
    axes = fig.subplots(len(variants), len(outputs), squeeze=False)
    s2 = sobol["S2"].values
    vmax = max(float(np.nanmax(np.abs(s2))) if np.isfinite(s2).any() else 0.0, 1e-3)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-vmax, vmax=vmax)
    for row, (label, ds) in enumerate(variants):
        for col, out in enumerate(outputs):
            ax = axes[row, col]
            val = ds["S2"].sel(output=out).values
            above = ds["S2_above_noise"].sel(output=out).values.astype(bool)
            im = ax.imshow(np.where(np.isfinite(val), val, np.nan), cmap="RdBu_r", norm=norm)
            for i in range(D):
                for j in range(i + 1, D):
                    if np.isfinite(val[i, j]):
                        ax.text(
                            j,
                            i,
                            f"{val[i, j]:.2f}",
                            ha="center",
                            va="center",
                            fontsize=6,
                            color="k" if above[i, j] else "0.6",
                            fontweight="bold" if above[i, j] else "normal",
                        )
            ax.set_xticks(range(D), params, rotation=45, ha="right", fontsize=7)
            ax.set_yticks(range(D), params, fontsize=7)
            ax.set_title(f"{out}" + (f"\n{label}" if label else ""), fontsize=9)
    fig.colorbar(im, ax=axes, shrink=0.8, label="S2")
    fig.suptitle(_title(sobol, "Second-order Sobol' indices") + "\nbold: above the noise floor; grey: not", fontsize=9)
    return fig


def convergence(sobol: xr.Dataset) -> Figure:
    """ST (solid) and S1 (dashed) against the base sample size of the nested prefixes N/4, N/2, N."""
    variants = _variants(sobol)
    outputs = sobol["output"].values.tolist()
    params = sobol["parameter"].values.tolist()
    fig = Figure(figsize=(3.2 * len(outputs), 2.6 * len(variants) + 0.6), layout="constrained")
    axes = fig.subplots(len(variants), len(outputs), squeeze=False, sharey=True)
    n = sobol["n_base"].values
    for row, (label, ds) in enumerate(variants):
        for col, out in enumerate(outputs):
            ax = axes[row, col]
            for i, p in enumerate(params):
                st = ds["ST_convergence"].sel(output=out, parameter=p).values
                ci = ds["ST_conf_convergence"].sel(output=out, parameter=p).values
                s1 = ds["S1_convergence"].sel(output=out, parameter=p).values
                ax.errorbar(n, st, yerr=ci, color=f"C{i}", marker="o", ms=3, capsize=2, label=p)
                ax.plot(n, s1, color=f"C{i}", ls="--", lw=0.8)
            ax.set_xscale("log", base=2)
            _ticks_at(ax.xaxis, n)
            ax.set_xlabel("base sample size N")
            ax.set_title(f"{out}" + (f"\n{label}" if label else ""), fontsize=9)
            if col == 0:
                ax.set_ylabel("ST (solid), S1 (dashed)")
    axes[0, -1].legend(fontsize=7, loc="best")
    fig.suptitle(_title(sobol, "Convergence on nested prefixes"), fontsize=9)
    return fig


def _ratio_name(ds: xr.Dataset) -> str:
    """The ratio's own name, t_e / t_flow or t_d / t_flow (from its long_name)."""
    return ds["ratio"].attrs["long_name"].split(" (")[0]


def _mark_threshold(ax, thr: float, data_lo: float, data_hi: float, axis: str) -> bool:
    """Zoom ``axis`` to the ratios and mark the threshold: a line when it lies near the data, else a note
    saying how many decades away it is (an axis stretched to a far threshold squeezes the data into a
    sliver). The axis is logarithmic when the data span more than a decade. Returns whether it is."""
    log = data_hi > 10 * data_lo
    f = np.log10 if log else (lambda v: v)
    span = max(f(data_hi) - f(data_lo), 1e-300)
    lo, hi = f(data_lo) - 0.06 * span, f(data_hi) + 0.06 * span
    t = f(thr)
    if lo - 0.5 * span <= t <= hi + 0.5 * span:
        lo, hi = min(lo, t - 0.03 * span), max(hi, t + 0.03 * span)
        line = ax.axvline if axis == "x" else ax.axhline
        line(thr, color="C3", lw=1.5, ls="--", label=f"threshold {thr:g}")
    else:
        decades = np.log10(thr / data_hi) if thr > data_hi else np.log10(data_lo / thr)
        side = "above the largest" if thr > data_hi else "below the smallest"
        ax.annotate(
            f"threshold {thr:g}: {decades:.1f} decades {side} value",
            xy=(0.98, 0.96) if axis == "x" else (0.03, 0.96),
            xycoords="axes fraction",
            ha="right" if axis == "x" else "left",
            va="top",
            fontsize=7,
            color="C3",
        )
    if log:
        (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
        _lean_log_ticks(ax.xaxis if axis == "x" else ax.yaxis, data_hi / data_lo)
    else:
        ax.ticklabel_format(axis=axis, style="sci", scilimits=(-2, 3))
    (ax.set_xlim if axis == "x" else ax.set_ylim)((10**lo, 10**hi) if log else (lo, hi))
    return log


def ratio_distribution(separation: xr.Dataset) -> Figure:
    """Histogram of t_wave / t_flow over the valid samples (log axis zoomed to the data), with the threshold."""
    variants = _variants(separation)
    fig = Figure(figsize=(5.5, 3.2 * len(variants) + 0.4), layout="constrained")
    axes = fig.subplots(len(variants), 1, squeeze=False)[:, 0]
    thr = float(separation["threshold"].values.ravel()[0])
    for ax, (label, ds) in zip(axes, variants, strict=True):
        r = ds["ratio"].values[ds["valid"].values.astype(bool)]
        lo, hi = float(r.min()), float(r.max())
        log = hi > 10 * lo
        bins = (np.logspace(np.log10(lo), np.log10(hi), 61) if log else np.linspace(lo, hi, 61)) if hi > lo else 10
        ax.hist(r, bins=bins, color="C0", alpha=0.8)
        ax.axvline(hi, color="k", ls=":", lw=1, label=f"max {hi:.3g}")
        _mark_threshold(ax, thr, lo, hi, "x")
        frac = float(ds["fraction_above_threshold"])
        ax.set_xlabel(_ratio_name(ds))
        ax.set_ylabel("samples")
        n_inv = int(ds["n_invalid"])
        extra = f", {n_inv} invalid samples excluded" if n_inv else ""
        ax.set_title(f"{label + ': ' if label else ''}{100 * frac:.2f} % above threshold{extra}", fontsize=9)
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle(_title(separation, "Separation of time scales"), fontsize=9)
    return fig


def _scatter_samples(ds: xr.Dataset, rng, at_most: int = 4000):
    """(valid mask, ratio, indices to draw): the valid samples, thinned to ``at_most`` for the scatter."""
    ok = ds["valid"].values.astype(bool)
    idx = np.flatnonzero(ok)
    if idx.size > at_most:
        idx = np.sort(rng.choice(idx, at_most, replace=False))
    return ok, ds["ratio"].values, idx


def worst_ratio(separation: xr.Dataset, samples: xr.Dataset) -> Figure:
    """The ratio against each parameter: samples (grey), largest ratio per equal-count bin (line), threshold."""
    variants = _variants(separation)
    params = separation["parameter"].values.tolist()
    fig = Figure(figsize=(2.8 * len(params), 2.7 * len(variants) + 0.7), layout="constrained")
    axes = fig.subplots(len(variants), len(params), squeeze=False, sharey="row")
    thr = float(separation["threshold"].values.ravel()[0])
    rng = np.random.default_rng(0)  # only thins the scatter for drawing
    for row, (label, ds) in enumerate(variants):
        ok, r, idx = _scatter_samples(ds, rng)
        for col, p in enumerate(params):
            ax = axes[row, col]
            x = samples[p].values
            ax.scatter(x[idx], r[idx], s=2, color="0.6", rasterized=True)
            lo = ds["bin_lower"].sel(parameter=p).values
            hi = ds["bin_upper"].sel(parameter=p).values
            mx = ds["max_ratio_in_bin"].sel(parameter=p).values
            ax.step(np.r_[lo, hi[-1]], np.r_[mx, mx[-1]], where="post", color="C3", label="max in bin")
            if samples[p].attrs.get("distribution", "").startswith("distribution = log"):
                ax.set_xscale("log")
                _lean_log_ticks(ax.xaxis, float(np.nanmax(x) / np.nanmin(x)))
            if col == 0:
                _mark_threshold(ax, thr, float(np.nanmin(r[ok])), float(np.nanmax(r[ok])), "y")
            units = samples[p].attrs.get("units", "1")
            ax.set_xlabel(p if units == "1" else f"{p} [{units}]")
            if col == 0:
                ax.set_ylabel(_ratio_name(ds) + (f" ({label})" if label else ""))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=7, frameon=False)
    fig.suptitle(_title(separation, "Worst ratio against each parameter"), fontsize=9)
    return fig


def ratio_against_angle(separation: xr.Dataset) -> Figure:
    """The ratio against each slope of the scene (phi1, and phi0 where it varies): samples (grey), the
    largest ratio in equal-width angle bins (red), the threshold and the region where it is exceeded
    (shaded, from ``exceed_min``/``exceed_max``)."""
    variants = _variants(separation)
    angles = [a for a in ("phi0", "phi1") if a in separation and np.ptp(separation[a].values) > 0] or ["phi1"]
    fig = Figure(figsize=(max(6.5, 4.2 * len(angles)), 2.9 * len(variants) + 0.7), layout="constrained")
    axes = fig.subplots(len(variants), len(angles), squeeze=False, sharey="row")
    thr = float(separation["threshold"].values.ravel()[0])
    rng = np.random.default_rng(0)  # only thins the scatter for drawing
    for row, (label, ds) in enumerate(variants):
        ok, r, idx = _scatter_samples(ds, rng)
        for col, a in enumerate(angles):
            ax = axes[row, col]
            x = ds[a].values
            ax.scatter(x[idx], r[idx], s=2, color="0.6", rasterized=True, label="samples")
            if np.ptp(x[ok]) > 0:
                edges = np.linspace(x[ok].min(), x[ok].max(), 31)
                which = np.clip(np.searchsorted(edges, x[ok], side="right") - 1, 0, 29)
                mx = np.array([r[ok][which == b].max() if np.any(which == b) else np.nan for b in range(30)])
                ax.step(edges, np.r_[mx, mx[-1]], where="post", color="C3", lw=1, label="max in bin")
            params = ds["parameter"].values.tolist()
            if a in params:
                lo, hi = float(ds["exceed_min"].sel(parameter=a)), float(ds["exceed_max"].sel(parameter=a))
                if np.isfinite(lo):
                    ax.axvspan(lo, hi, color="C3", alpha=0.12, label=f"exceeds: [{lo:.3g}, {hi:.3g}] deg")
            if col == 0:
                _mark_threshold(ax, thr, float(np.nanmin(r[ok])), float(np.nanmax(r[ok])), "y")
                ax.set_ylabel(_ratio_name(ds) + (f" ({label})" if label else ""))
            ax.set_xlabel(f"{a} [deg]")
            ax.legend(fontsize=7, loc="best")
        frac = float(ds["fraction_above_threshold"])
        axes[row, 0].set_title(f"{label + ': ' if label else ''}{100 * frac:.2f} % above threshold", fontsize=9)
    fig.suptitle(_title(separation, "Ratio against the slope"), fontsize=9)
    return fig
