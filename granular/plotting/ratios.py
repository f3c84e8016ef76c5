"""The figures of the separation check, from separation.nc alone (it keeps its samples' inputs): the
ratio's distribution, the worst ratio against each input and against the slopes, and the failure region."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .notation import axis_label, label, scene_text
from .style import (
    bottom_legend,
    footer,
    grid_of,
    hide_unused,
    log_ticks,
    panel_title,
    panels,
    suptitle,
    title,
    wave_speed_variants,
)

_THRESHOLD = "C3"
_GID = "threshold"  # tests find the threshold's mark in every ratio panel by this


def _ratio_label(ds: xr.Dataset) -> str:
    """The ratio in the paper's notation, from its long_name (``t_e / t_flow (...)``)."""
    num, den = ds["ratio"].attrs["long_name"].split(" (")[0].split(" / ")
    return label(f"{num}_over_{den}")


def _ratio_limits(thr: float, data_lo: float, data_hi: float):
    """(lo, hi, log, shown): the ratio axis on the data, stretched to the threshold when it lies within
    the data's own span of them (an axis stretched further squeezes the data into a sliver)."""
    log = data_hi > 10 * data_lo
    f = np.log10 if log else (lambda v: v)
    span = max(f(data_hi) - f(data_lo), 1e-300)
    lo, hi = f(data_lo) - 0.06 * span, f(data_hi) + 0.06 * span
    shown = lo - span <= f(thr) <= hi + span
    if shown:
        lo, hi = min(lo, f(thr) - 0.04 * span), max(hi, f(thr) + 0.04 * span)
    return ((10**lo, 10**hi) if log else (lo, hi)), log, shown


def _mark_threshold(ax, thr: float, data_lo: float, data_hi: float, axis: str) -> None:
    """Zoom ``axis`` to the ratios and mark the threshold: a dashed line when it lies near the data, else
    an arrow on the edge of the panel towards it, the legend saying how many decades away it is."""
    (lo, hi), log, shown = _ratio_limits(thr, data_lo, data_hi)
    if shown:
        line = ax.axvline if axis == "x" else ax.axhline
        line(thr, color=_THRESHOLD, lw=1.3, ls="--", label=f"threshold {thr:g}", gid=_GID)
    else:
        above = thr > data_hi
        decades = np.log10(thr / data_hi) if above else np.log10(data_lo / thr)
        where = "above" if above else "below"
        text = f"threshold {thr:g}: {decades:.1f} decades {where} the {'largest' if above else 'smallest'} value"
        pos = (1.0 if above else 0.0, 0.985) if axis == "x" else (0.985, 1.0 if above else 0.0)
        marker = (">" if above else "<") if axis == "x" else ("^" if above else "v")
        ax.plot(*pos, marker, color=_THRESHOLD, ms=7, transform=ax.transAxes, clip_on=False, ls="none",
                label=text, gid=_GID)  # fmt: skip
    if log:
        (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
        log_ticks(ax.xaxis if axis == "x" else ax.yaxis, data_hi / data_lo)
    else:
        from matplotlib.ticker import MaxNLocator

        (ax.xaxis if axis == "x" else ax.yaxis).set_major_locator(MaxNLocator(5, steps=[1, 2, 5, 10]))
        ax.ticklabel_format(axis=axis, style="sci", scilimits=(-2, 3), useMathText=True)
    (ax.set_xlim if axis == "x" else ax.set_ylim)(lo, hi)


def ratio_distribution(separation: xr.Dataset) -> Figure:
    """Histogram of t_wave / t_flow over the valid samples (log axis zoomed to the data), with the threshold."""
    variants = wave_speed_variants(separation)
    fig, axes = panels(len(variants), 1, (4.8, 2.3), (0.75, 0.35, 0.55, 0.75), (0.3, 0.75), separation)
    thr = float(separation["threshold"].values.ravel()[0])
    for ax, (lab, ds) in zip(axes[:, 0], variants, strict=True):
        r = ds["ratio"].values[ds["valid"].values.astype(bool)]
        lo, hi = float(r.min()), float(r.max())
        log = hi > 10 * lo
        edges = (np.geomspace(lo, hi, 61) if log else np.linspace(lo, hi, 61)) if hi > lo else np.array([lo, lo + 1])
        counts, _ = np.histogram(r, bins=edges)
        ax.stairs(counts, edges, fill=True, color="C0", alpha=0.8, label="valid samples")
        ax.axvline(hi, color="k", ls=":", lw=1, label=f"largest {hi:.3g}")
        _mark_threshold(ax, thr, lo, hi, "x")
        ax.set_ylim(0, 1.45 * counts.max())  # room for the legend
        frac = float(ds["fraction_above_threshold"])
        ax.set_xlabel(_ratio_label(ds), fontsize=9)
        ax.set_ylabel("samples", fontsize=8)
        ax.tick_params(labelsize=7.5)
        n_inv = int(ds["n_invalid"])
        extra = f", {n_inv} invalid samples excluded" if n_inv else ""
        panel_title(ax, f"{lab + ': ' if lab else ''}{100 * frac:.2f} % above the threshold{extra}", 8.5)
        ax.legend(fontsize=7, loc="upper left", frameon=False)
    suptitle(fig, title(separation, "Separation of time scales"))
    footer(fig, separation)
    return fig


def _scatter_samples(ds: xr.Dataset, rng, at_most: int = 2000):
    """(valid mask, ratio, indices to draw): the valid samples, thinned to ``at_most`` for the scatter
    (2000 points show the cloud's shape; the bins' maxima carry the extremes)."""
    ok = ds["valid"].values.astype(bool)
    idx = np.flatnonzero(ok)
    if idx.size > at_most:
        idx = np.sort(rng.choice(idx, at_most, replace=False))
    return ok, ds["ratio"].values, idx


def _ratio_legend(fig: Figure, axes, ncol=None) -> None:
    """The legend of the ratio panels: each label once, a scatter shown by a marker one can see."""
    from matplotlib.collections import PathCollection
    from matplotlib.lines import Line2D

    handles, labels = [], []
    for ax in axes:  # the shaded range may be in one panel only
        for h, t in zip(*ax.get_legend_handles_labels(), strict=True):
            if t not in labels:
                dot = Line2D([], [], ls="none", marker="o", ms=3, color="0.6")
                handles.append(dot if isinstance(h, PathCollection) else h)
                labels.append(t)
    bottom_legend(fig, handles, labels, ncol)


def worst_ratio(separation: xr.Dataset) -> Figure:
    """The ratio against each parameter: samples (grey), largest ratio per equal-probability bin (line), threshold."""
    variants = wave_speed_variants(separation)
    params = separation["parameter"].values.tolist()
    cols = min(len(params), 3)
    cells = grid_of(variants, params, cols)
    fig, axes = panels(
        cells[-1][3] + 1, cols, (2.5, 1.75), (0.75, 0.15, 0.55, 0.8), (0.2, 0.6), separation, sharey="row"
    )
    thr = float(separation["threshold"].values.ravel()[0])
    rng = np.random.default_rng(0)  # only thins the scatter for drawing
    used = []
    for _, ds in variants:
        ok, r, idx = _scatter_samples(ds, rng)
        lo_r, hi_r = float(np.nanmin(r[ok])), float(np.nanmax(r[ok]))
        for lab_, _, p, row, col in (c for c in cells if c[1] is ds):
            ax = axes[row, col]
            used.append(ax)
            x = ds[p].values
            ax.scatter(x[idx], r[idx], s=1.5, color="0.6", rasterized=True, label="samples", lw=0)
            lo = ds["bin_lower"].sel(parameter=p).values
            hi = ds["bin_upper"].sel(parameter=p).values
            mx = ds["max_ratio_in_bin"].sel(parameter=p).values
            ax.step(np.r_[lo, hi[-1]], np.r_[mx, mx[-1]], where="post", color="C0", lw=1.2, label="largest in bin")
            if _log_distributed(ds[p].attrs):
                ax.set_xscale("log")
                log_ticks(ax.xaxis, float(np.nanmax(x) / np.nanmin(x)))
            _mark_threshold(ax, thr, lo_r, hi_r, "y")
            ax.set_xlabel(axis_label(p, ds[p].attrs), fontsize=8, labelpad=1)
            ax.tick_params(labelsize=7.5)
            if col == 0:
                ax.set_ylabel(_ratio_label(ds) + (f"\n{lab_}" if lab_ else ""), fontsize=9)
    hide_unused(axes, used)
    _ratio_legend(fig, used)
    suptitle(fig, title(separation, "Largest ratio against each parameter"))
    footer(fig, separation)
    return fig


def _varying_angles(separation: xr.Dataset) -> list[str]:
    return [a for a in ("phi0", "phi1") if a in separation and np.ptp(separation[a].values) > 0]


def _angle_panel(ax, ds: xr.Dataset, a: str, ok, r, idx) -> None:
    """The ratio against one slope: samples, the largest in 30 equal-width bins, the exceeded range shaded."""
    x = ds[a].values
    ax.scatter(x[idx], r[idx], s=1.5, color="0.6", rasterized=True, label="samples", lw=0)
    edges = np.linspace(x[ok].min(), x[ok].max(), 31)
    which = np.clip(np.searchsorted(edges, x[ok], side="right") - 1, 0, 29)
    mx = np.full(30, -np.inf)
    np.maximum.at(mx, which, r[ok])
    mx[~np.isfinite(mx)] = np.nan
    ax.step(edges, np.r_[mx, mx[-1]], where="post", color="C0", lw=1.2, label="largest in bin")
    if a in ds["parameter"].values.tolist():
        lo, hi = float(ds["exceed_min"].sel(parameter=a)), float(ds["exceed_max"].sel(parameter=a))
        if np.isfinite(lo):
            ax.axvspan(lo, hi, color=_THRESHOLD, alpha=0.12, lw=0, label=f"exceeds: [{lo:.3g}, {hi:.3g}]°")
    ax.set_xlabel(axis_label(a, ds[a].attrs), fontsize=8)  # as worst_ratio's: one mathtext parse


def ratio_against_angle(separation: xr.Dataset) -> Figure:
    """The ratio against each slope of the scene that varies (phi1, and phi0 where it varies): samples
    (grey), the largest ratio in equal-width angle bins, the threshold and the range of the angle where
    it is exceeded (shaded, from ``exceed_min``/``exceed_max``). A scene whose slopes are fixed gets
    :func:`ratio_at_fixed_slope` instead (one vertical strip would say nothing)."""
    angles = _varying_angles(separation)
    if not angles:
        return ratio_at_fixed_slope(separation)
    variants = wave_speed_variants(separation)
    # 0.9 in below: at 0.8 the slope's label touched the legend under it (ease, at report size)
    fig, axes = panels(
        len(variants), len(angles), (4.2, 2.4), (0.8, 0.2, 0.55, 0.9), (0.3, 0.7), separation, sharey="row"
    )
    thr = float(separation["threshold"].values.ravel()[0])
    rng = np.random.default_rng(0)  # only thins the scatter for drawing
    for row, (lab, ds) in enumerate(variants):
        ok, r, idx = _scatter_samples(ds, rng)
        for col, a in enumerate(angles):
            ax = axes[row, col]
            _angle_panel(ax, ds, a, ok, r, idx)
            _mark_threshold(ax, thr, float(np.nanmin(r[ok])), float(np.nanmax(r[ok])), "y")
            ax.tick_params(labelsize=7.5)
            if col == 0:
                ax.set_ylabel(_ratio_label(ds) + (f"\n{lab}" if lab else ""), fontsize=9)
        frac = float(ds["fraction_above_threshold"])
        panel_title(axes[row, 0], f"{lab + ': ' if lab else ''}{100 * frac:.2f} % above the threshold", 8.5)
    _ratio_legend(fig, axes.flat)
    suptitle(fig, title(separation, "Ratio against the slope"))
    footer(fig, separation)
    return fig


def ratio_at_fixed_slope(separation: xr.Dataset) -> Figure:
    """For a scene whose slopes are fixed: the ratio's spread at that slope (samples, median, 99 % and the
    largest value), the threshold (on the axis, or an arrow towards it) and the margin, threshold / largest."""
    variants = wave_speed_variants(separation)
    # the legend in two rows: its five entries in one were wider than the figure
    fig, axes = panels(1, 1, (5.2, 0.55 + 0.5 * len(variants)), (1.3, 0.25, 0.55, 1.05), footer=separation)
    ax = axes[0, 0]
    thr = float(separation["threshold"].values.ravel()[0])
    rng = np.random.default_rng(0)  # only thins and jitters the strip for drawing
    lo_all, hi_all = np.inf, -np.inf
    for k, (_, ds) in enumerate(variants):
        ok, r, idx = _scatter_samples(ds, rng)
        y = k + rng.uniform(-0.28, 0.28, idx.size)
        ax.scatter(r[idx], y, s=1.5, color="0.6", rasterized=True, lw=0, label="samples" if k == 0 else None)
        q50, q99, top = np.quantile(r[ok], [0.5, 0.99, 1.0])
        for v, style, name in ((q50, "-", "median"), (q99, "--", "99 %"), (top, ":", "largest")):
            ax.plot([v, v], [k - 0.38, k + 0.38], style, color="C0", lw=1.3, label=name if k == 0 else None)
        margin = thr / top
        say = f"{margin:.3g}× below" if margin > 1 else f"{1 / margin:.3g}× above"
        ax.text(0.01, k + 0.42, f"largest {top:.3g}: {say} the threshold", fontsize=7.5, va="bottom", color="C0",
                transform=ax.get_yaxis_transform())  # fmt: skip
        lo_all, hi_all = min(lo_all, float(r[ok].min())), max(hi_all, top)
    _mark_threshold(ax, thr, lo_all, hi_all, "x")
    ax.set_ylim(-0.6, len(variants) - 0.4 + 0.35)
    names = [lab.replace(" wave speed", "") or scene_text(f"{separation.attrs.get('scene', '')}").split(" (")[0]
             for lab, _ in variants]  # fmt: skip
    ax.set_yticks(range(len(variants)), names)
    if variants[0][0]:
        ax.set_ylabel("wave speed", fontsize=8)
    ax.set_xlabel(_ratio_label(separation), fontsize=9)
    ax.tick_params(labelsize=7.5)
    _ratio_legend(fig, [ax], ncol=3)
    fixed = ", ".join(
        f"{label(a)} = {float(np.nanmean(separation[a].values)):g}°" for a in ("phi0", "phi1") if a in separation
    )
    suptitle(fig, title(separation, f"Ratio at the scene's fixed slope ({fixed})"))
    footer(fig, separation)
    return fig


def _log_distributed(attrs) -> bool:
    return any(d in str(attrs.get("distribution", "")) for d in ("loguniform", "lognormal"))


def _deciders(ds: xr.Dataset) -> list[str]:
    """The inputs by the failure indicator's total index, largest first (all of them: ties in order)."""
    st = np.nan_to_num(ds["failure_ST"].values, nan=-1.0)
    names = ds["parameter"].values.tolist()
    return [names[i] for i in sorted(range(len(names)), key=lambda i: (-st[i], i))]


def _box_patch(ax, ds: xr.Dataset, i: int, xs: str, ys: str | None, limits, style) -> str:
    """Box ``i`` drawn over inputs ``xs`` (and ``ys``; else the ratio's whole axis); its legend text."""
    from matplotlib.patches import Rectangle

    def side(p, k, fallback):
        v = float(ds[k].isel(box=i).sel(parameter=p))
        return v if np.isfinite(v) else fallback

    (x0, x1), (y0, y1) = limits
    xl, xh = side(xs, "box_lower", x0), side(xs, "box_upper", x1)
    yl, yh = (side(ys, "box_lower", y0), side(ys, "box_upper", y1)) if ys else (y0, y1)
    ax.add_patch(Rectangle((xl, yl), xh - xl, yh - yl, fill=False, ec="k", lw=1.2, ls=style, zorder=3))
    shown = {xs, ys}
    lo, hi = ds["box_lower"].isel(box=i), ds["box_upper"].isel(box=i)
    hidden = [
        p
        for p in ds["parameter"].values.tolist()
        if p not in shown and (lo.sel(parameter=p).notnull() | hi.sel(parameter=p).notnull())
    ]
    cov, dens = float(ds["box_coverage"][i]), float(ds["box_density"][i])
    text = f"box {i + 1}: holds {100 * cov:.0f} % of the failures; {100 * dens:.0f} % of its samples fail"
    return text + (f" (also bounds {', '.join(label(p) for p in hidden)})" if hidden else "")


def failure_region(separation: xr.Dataset) -> Figure:
    """Where the claim fails: the failing and passing samples over the two inputs that decide the failure
    most (by the failure indicator's total index; one input: against the ratio), with the PRIM boxes
    drawn and their coverage and density in the legend."""
    from matplotlib.lines import Line2D

    variants = wave_speed_variants(separation)
    fig, axes = panels(len(variants), 1, (4.4, 3.0), (0.85, 0.25, 0.55, 1.0), (0.3, 0.75), separation)
    rng = np.random.default_rng(0)  # only thins the scatter for drawing
    handles = {}
    for row, (lab, ds) in enumerate(variants):
        ax = axes[row, 0]
        top = _deciders(ds)[:2]
        xs, ys = top[0], (top[1] if len(top) > 1 else None)
        ok, r, idx = _scatter_samples(ds, rng, at_most=4000)
        thr = float(ds["threshold"])
        x = ds[xs].values
        y = ds[ys].values if ys else r
        fails = r[idx] > thr
        for mask, color, what in ((~fails, "0.65", "passing samples"), (fails, _THRESHOLD, "failing samples")):
            if not mask.any():
                continue
            ax.scatter(x[idx][mask], y[idx][mask], s=2, color=color, lw=0, rasterized=True)
            handles[what] = Line2D([], [], ls="none", marker="o", ms=3, color=color)
        limits = (
            (float(np.nanmin(x[ok])), float(np.nanmax(x[ok]))),
            (float(np.nanmin(y[ok])), float(np.nanmax(y[ok]))),
        )
        for i, style in zip(np.flatnonzero(ds["box_found"].values), ("-", "--", ":"), strict=False):
            handles[_box_patch(ax, ds, i, xs, ys, limits, style)] = Line2D([], [], color="k", lw=1.2, ls=style)
        for axis, p in ((ax.xaxis, xs), (ax.yaxis, ys)):
            if p and _log_distributed(ds[p].attrs):
                (ax.set_xscale if axis is ax.xaxis else ax.set_yscale)("log")
                log_ticks(axis, float(np.nanmax(ds[p].values) / np.nanmin(ds[p].values)))
        if not ys:
            ax.set_yscale("log")
            _mark_threshold(ax, thr, limits[1][0], limits[1][1], "y")
        ax.set_xlabel(axis_label(xs, ds[xs].attrs), fontsize=8.5)
        ax.set_ylabel(
            (axis_label(ys, ds[ys].attrs) if ys else _ratio_label(ds)) + (f"\n{lab}" if lab else ""), fontsize=8.5
        )
        ax.tick_params(labelsize=7.5)
        st = ds["failure_ST"]
        ranked = ", ".join(f"{label(p)} {float(st.sel(parameter=p)):.2f}" for p in top)
        frac = float(ds["fraction_above_threshold"])
        head = f"{100 * frac:.2f} % fail; failure's total index: {ranked}" if frac > 0 else "no sample fails"
        panel_title(ax, head, 8.5)
    bottom_legend(fig, list(handles.values()), list(handles), ncol=2 if len(handles) > 2 else None)
    holds = bool(np.all(separation["claim_holds"].values))
    suptitle(fig, title(separation, "The claim holds in every sample" if holds else "Where the claim fails"))
    footer(fig, separation)
    return fig
