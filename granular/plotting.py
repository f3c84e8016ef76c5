"""Study figures: each function takes datasets (sobol.nc, separation.nc, samples.nc) and returns a Figure.

Nothing here reads or writes files; :mod:`granular.steps` saves the Figures (``figures.format``). Every
figure names its inputs and outputs in the paper's notation (:func:`granular.notation.label`), states in its title the
scene, the fidelity and, where blocks were dropped because samples fell outside the model, how many, and
carries a footer with the design (study, N, scramblings, seed) and the package version.

The layout, titles, legends and footers every figure shares are :mod:`granular.figure_style`'s (each
figure a :class:`~granular.figure_style.StudyFigure`, its panels laid out by hand in inches).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

# the furniture every figure shares
from .figure_style import bottom_legend, footer, grid_of, hide_unused, log_ticks, panel_title, panels, suptitle, title
from .notation import SYMBOLS, UNITS, axis_label, label, power, scene_text, sci  # noqa: F401 (the notation here too)

_INDEX_COLORS = {"S1": "C0", "ST": "C1"}
_THRESHOLD = "C3"
_GID = "threshold"  # tests find the threshold's mark in every ratio panel by this


def _variants(ds: xr.Dataset):
    """(label, 1-D dataset) per wave speed, or one unlabelled entry."""
    if "wave_speed" in ds.dims:
        return [(f"{w} wave speed", ds.sel(wave_speed=w)) for w in ds["wave_speed"].values.tolist()]
    return [("", ds)]


#: How an index is drawn where it is not above the noise: open at its value, a triangle on the axis when
#: below it, a cross on the axis when it is zero to round-off (:func:`_structural_zero`).
_MARKS = {"open": None, "below": "v", "zero": "x"}


def _index_legend(fig: Figure, floor: float, drawn: set[str]) -> None:
    """One legend for the figure, from proxies: filled markers above the noise floor, then each kind of
    mark of ``drawn`` (keys of :data:`_MARKS`) the panels use."""
    from matplotlib.lines import Line2D

    def mark(name, open_, marker=None, text=""):
        c = _INDEX_COLORS[name]
        m = marker or ("o" if name == "S1" else "s")
        return Line2D([], [], ls="none", marker=m, color=c, mfc="white" if open_ else c, ms=5, label=text)

    below = power(10, int(round(np.log10(floor))))
    texts = {
        "open": "open: not distinguishable from zero",
        "below": f"below {below} (on the axis)",
        "zero": "zero to round-off (on the axis)",
    }
    handles = [mark("S1", False, text="S1 (first order)"), mark("ST", False, text="ST (total)")]
    handles += [mark("S1" if k == "open" else "ST", True, _MARKS[k], texts[k]) for k in _MARKS if k in drawn]
    ncol = len(handles) if len(handles) <= 4 else 3
    bottom_legend(fig, handles, [h.get_label() for h in handles], ncol=ncol)


def _structural_zero(ds: xr.Dataset, name: str) -> np.ndarray:
    """Where index ``name`` and its whole interval lie within the round-off floor: all that an input the
    output does not depend on can show (a structural zero, and the dummy's), unlike a small real index."""
    key = f"roundoff_floor_{name}"
    floor = ds[key] if key in ds else 0.0
    return (np.abs(ds[name]) + ds[f"{name}_conf"] <= floor).values


def _index_kinds(ds: xr.Dataset, name: str, floor: float) -> dict[str, np.ndarray]:
    """How each index ``name`` of ``ds`` is drawn on an axis from ``floor``: filled ("") or open at its
    value, or on the axis as below it or zero to round-off (the keys of :data:`_MARKS`)."""
    val, above = ds[name].values, ds[f"{name}_above_noise"].values.astype(bool)
    on = above | (val > floor)
    zero = ~on & _structural_zero(ds, name)
    return {"": on & above, "open": on & ~above, "below": ~on & ~zero, "zero": zero}


def _index_floor(sobol: xr.Dataset) -> float:
    """The bottom of the index axis: a decade under the smallest index above the noise floor, kept
    between 1e-6 and 1e-3 (smaller ones are noise the dummy and round-off floors cannot tell from zero)."""
    vals = [sobol[k].values[sobol[f"{k}_above_noise"].values.astype(bool)] for k in ("S1", "ST")]
    pos = np.concatenate([v[v > 0] for v in vals])
    smallest = float(pos.min()) if pos.size else 1e-3
    return float(10.0 ** np.clip(np.floor(np.log10(smallest)) - 1, -6, -3))


def _draw_indices(ax, ds: xr.Dataset, out: str, floor: float) -> None:
    """S1 and ST of one output: markers with their interval, open where not distinguishable from zero,
    on the axis where below it (:func:`_index_kinds`). The intervals of both are one collection, under
    the markers, and a marker kind no point uses is not drawn: each artist was a share of the figure's CPU."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import to_rgba

    x, one = np.arange(ds.sizes["parameter"]), ds.sel(output=out)
    kinds = [(name, shift, *(one[k].values for k in (name, f"{name}_conf", f"{name}_above_noise")))
             for name, shift in (("S1", -0.17), ("ST", 0.17))]  # fmt: skip
    segments = [((xi, a), (xi, b)) for _, shift, val, err, _ in kinds
                for xi, a, b in zip(x + shift, np.maximum(val - err, floor), np.maximum(val + err, floor), strict=True)]  # fmt: skip
    colors = [to_rgba(_INDEX_COLORS[name], 1.0 if ok else 0.55) for name, *_, above in kinds for ok in above]
    ax.add_collection(LineCollection(segments, colors=colors, lw=1.0))
    for name, shift, val, *_ in kinds:
        c, marker = _INDEX_COLORS[name], "o" if name == "S1" else "s"
        for kind, where in _index_kinds(one, name, floor).items():
            if not where.any():
                continue
            if kind in ("", "open"):
                ax.plot(x[where] + shift, val[where], marker, color=c, mfc=c if kind == "" else "white", ms=4.5,
                        ls="none")  # fmt: skip
            else:
                ax.plot(x[where] + shift, np.full(where.sum(), floor), _MARKS[kind], color=c, mfc="white", ms=4.5,
                        ls="none", clip_on=False)  # fmt: skip


def sobol_indices(sobol: xr.Dataset) -> Figure:
    """S1 and ST with their intervals on a log axis, one panel per output (rows: wave speeds).

    The log axis shows the small indices the text quotes (10^-4 and up). An index not distinguishable
    from zero (``*_above_noise`` false: its lower bound does not clear the dummy's noise floor or the
    round-off floor) is an open marker with its interval; one below the axis is an open triangle on it,
    and one that is zero to round-off (the output does not depend on the input, as on the dummy) a cross.
    """
    variants = _variants(sobol)
    outputs = sobol["output"].values.tolist()
    params = sobol["parameter"].values.tolist()
    cols = min(len(outputs), 2)
    cells = grid_of(variants, outputs, cols)
    pw = max(2.9, 0.42 * len(params))
    floor = _index_floor(sobol)
    drawn = {k for n in ("S1", "ST") for k, where in _index_kinds(sobol, n, floor).items() if k and where.any()}
    bottom = 0.8 if len(drawn) < 3 else 0.95  # five legend entries take two rows
    fig, axes = panels(cells[-1][3] + 1, cols, (pw, 1.9), (0.7, 0.15, 0.55, bottom), (0.25, 0.55), footer=sobol)
    level = f"{100 * float(sobol.attrs.get('confidence_level', 0.95)):g} %"
    used = []
    for lab, ds, out, row, col in cells:
        ax = axes[row, col]
        used.append(ax)
        _draw_indices(ax, ds, out, floor)
        ax.set_yscale("log")
        ax.set_ylim(floor, 1.6)
        log_ticks(ax.yaxis, 1e6)
        ax.yaxis.grid(True, color="0.9", lw=0.6)
        ax.set_axisbelow(True)
        ax.set_xlim(-0.6, len(params) - 0.4)
        # the inputs at 8 pt, as every other figure names them: each (symbol, size) is one mathtext parse
        ax.set_xticks(np.arange(len(params)), [label(p) for p in params])
        ax.tick_params(axis="x", labelsize=8)
        ax.tick_params(axis="y", labelsize=7.5)
        panel_title(ax, label(out) + (f", {lab}" if lab else ""))
        if col == 0:
            ax.set_ylabel(f"Sobol' index ({level} interval)", fontsize=8)
        else:
            ax.tick_params(labelleft=False)
    hide_unused(axes, used)
    _index_legend(fig, floor, drawn)
    suptitle(fig, title(sobol, "Sobol' indices"))
    footer(fig, sobol)
    return fig


def _s2_colors(val, above, norm, cmap):
    """RGBA cells: the colour map above the noise floor, light grey below it, white off the upper triangle."""
    rgba = cmap(norm(np.nan_to_num(val)))
    rgba[np.isfinite(val) & ~above] = (0.88, 0.88, 0.88, 1.0)
    rgba[~np.isfinite(val)] = (1.0, 1.0, 1.0, 0.0)
    return rgba


def _s2_text(value: float, above: bool) -> str:
    """A cell's value: two decimals, or two significant digits below 0.01 where the pair is
    distinguishable from zero (two decimals would print an S2 of 0.0034 +- 0.0005 as 0.00)."""
    if not above or abs(value) >= 0.01:
        return f"{value:.2f}".replace("-0.00", "0.00")
    if abs(value) >= 1e-3:
        return f"{value:.2g}"
    exp = int(np.floor(np.log10(abs(value))))
    return f"{value / 10.0**exp:.1f}×{power(10, exp)}"


def second_order(sobol: xr.Dataset) -> Figure:
    """S2 as a heat map per output (upper triangle, values written in; rows: wave speeds); pairs not
    distinguishable from zero are grey cells with grey values, and those that are keep two significant
    digits however small (:func:`_s2_text`)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.patches import Patch

    variants = _variants(sobol)
    outputs = sobol["output"].values.tolist()
    params = sobol["parameter"].values.tolist()
    D = len(params)
    cols = min(len(outputs), 2)
    cells = grid_of(variants, outputs, cols)
    side = max(2.2, 0.45 * (D - 1))  # rows: the first D - 1 inputs, columns: the last D - 1 (the triangle only)
    fig, axes = panels(cells[-1][3] + 1, cols, (side, side), (0.75, 1.0, 0.6, 0.7), (0.5, 0.75), footer=sobol)
    s2 = sobol["S2"].values
    vmax = max(float(np.nanmax(np.abs(s2))) if np.isfinite(s2).any() else 0.0, 1e-3)
    norm, cmap = TwoSlopeNorm(vcenter=0.0, vmin=-vmax, vmax=vmax), colormaps["RdBu_r"]
    size = float(np.clip(72 * side / (D - 1) / 3.6, 5.0, 8.0))  # "-0.03" fits its cell
    names = [label(p) for p in params]
    used = []
    for lab, ds, out, row, col in cells:
        ax = axes[row, col]
        used.append(ax)
        val = ds["S2"].sel(output=out).values[:-1, 1:]
        above = ds["S2_above_noise"].sel(output=out).values.astype(bool)[:-1, 1:]
        ax.imshow(_s2_colors(val, above, norm, cmap), interpolation="nearest")
        for i, j in zip(*np.nonzero(np.isfinite(val)), strict=True):
            strong = above[i, j] and abs(norm(val[i, j]) - 0.5) > 0.35
            shade = ("w" if strong else "k") if above[i, j] else "0.45"
            text = _s2_text(val[i, j], above[i, j])
            # "-0.03" fits its cell at ``size``; a longer value is written smaller to fit too
            ax.text(j, i, text, ha="center", va="center", fontsize=size * min(1.0, 5 / len(text)), color=shade)
        ax.set_xticks(range(D - 1), names[1:])
        ax.set_yticks(range(D - 1), names[:-1])
        ax.tick_params(length=0, labelsize=8)
        panel_title(ax, label(out) + (f", {lab}" if lab else ""))
    hide_unused(axes, used)
    bar = fig.add_axes((1 - 0.8 / fig.get_figwidth(), 0.25, 0.12 / fig.get_figwidth(), 0.5))
    fig.colorbar(ScalarMappable(norm, cmap), cax=bar).set_label("S2", fontsize=8)
    bar.tick_params(labelsize=7.5)
    grey = Patch(facecolor=(0.88, 0.88, 0.88), edgecolor="none", label="grey: not distinguishable from zero")
    bottom_legend(fig, [grey], [grey.get_label()])
    suptitle(fig, title(sobol, "Second-order Sobol' indices"))
    footer(fig, sobol)
    return fig


def _segments(n, values, floor: float):
    """(segments, input of each): the lines between consecutive prefixes of each input (a column of
    ``values``), where both ends lie above ``floor``: a log axis cannot draw zero or a negative S1."""
    ok = values > floor
    segs, which = [], []
    for i in range(values.shape[1]):
        for k in np.flatnonzero(ok[:-1, i] & ok[1:, i]):
            segs.append(np.c_[n[k : k + 2], values[k : k + 2, i]])
            which.append(i)
    return segs, which


def _convergence_lines(ax, n, st, ci, s1, colors, floor: float) -> None:
    """ST (solid, dots, intervals) and S1 (dashed) of every input above ``floor``, as three collections
    and one scatter: a Line2D per input and index was most of the panel's drawing."""
    from matplotlib.collections import LineCollection

    for values, style in ((st, dict(lw=1.2)), (s1, dict(lw=0.8, linestyles="--"))):
        segs, which = _segments(n, values, floor)
        ax.add_collection(LineCollection(segs, colors=[colors[i] for i in which], **style))
    on = (st > floor).ravel()
    x, c = np.repeat(n, st.shape[1])[on], [cc for cc, o in zip(colors * n.size, on, strict=True) if o]
    ax.vlines(x, np.maximum(st - ci, floor).ravel()[on], (st + ci).ravel()[on], colors=c, lw=0.8)
    ax.scatter(x, st.ravel()[on], s=9, c=c, zorder=3, lw=0)


def convergence(sobol: xr.Dataset) -> Figure:
    """ST (solid, with its interval) and S1 (dashed) against the base sample size of the nested prefixes,
    on the log axis of :func:`sobol_indices` (small indices stay apart from zero); lines end where an index
    falls below it."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import NullLocator

    variants = _variants(sobol)
    outputs = sobol["output"].values.tolist()
    params = sobol["parameter"].values.tolist()
    cols = min(len(outputs), 2)
    cells = grid_of(variants, outputs, cols)
    fig, axes = panels(cells[-1][3] + 1, cols, (3.0, 1.8), (0.7, 0.15, 0.55, 0.95), (0.25, 0.65), sobol, sharey=True)
    n = sobol["n_base"].values
    colors = [f"C{i % 10}" for i in range(len(params))]
    floor = _index_floor(sobol)
    used = []
    for lab, ds, out, row, col in cells:
        ax = axes[row, col]
        used.append(ax)
        sel = dict(output=out)
        st, ci = ds["ST_convergence"].sel(sel).values, ds["ST_conf_convergence"].sel(sel).values
        s1 = ds["S1_convergence"].sel(sel).values
        _convergence_lines(ax, n, st, ci, s1, colors, floor)
        ax.set_yscale("log")
        ax.set_ylim(floor, 1.6)
        log_ticks(ax.yaxis, 1e6)
        ax.yaxis.grid(True, color="0.9", lw=0.6)
        ax.set_axisbelow(True)
        ax.set_xscale("log", base=2)
        ax.set_xticks(n, [power(2, int(round(np.log2(v)))) for v in n])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xlim(n[0] / 1.25, n[-1] * 1.25)
        ax.tick_params(labelsize=7.5)
        panel_title(ax, label(out) + (f", {lab}" if lab else ""))
        if col == 0:
            ax.set_ylabel("ST (solid), S1 (dashed)", fontsize=8)
        if row == cells[-1][3] or (row + 1) * cols + col >= len(outputs) * len(variants):
            ax.set_xlabel("base sample size N", fontsize=8)
    hide_unused(axes, used)
    handles = [Line2D([], [], color=c, marker="o", ms=3, label=label(p)) for p, c in zip(params, colors, strict=True)]
    handles.append(Line2D([], [], ls="none", label=f"(below {power(10, int(round(np.log10(floor))))}: not drawn)"))
    bottom_legend(fig, handles, [h.get_label() for h in handles])
    suptitle(fig, title(sobol, "Convergence on nested prefixes N/4, N/2, N"))
    footer(fig, sobol)
    return fig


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
    variants = _variants(separation)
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


def worst_ratio(separation: xr.Dataset, samples: xr.Dataset) -> Figure:
    """The ratio against each parameter: samples (grey), largest ratio per equal-count bin (line), threshold."""
    variants = _variants(separation)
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
            x = samples[p].values
            ax.scatter(x[idx], r[idx], s=1.5, color="0.6", rasterized=True, label="samples", lw=0)
            lo = ds["bin_lower"].sel(parameter=p).values
            hi = ds["bin_upper"].sel(parameter=p).values
            mx = ds["max_ratio_in_bin"].sel(parameter=p).values
            ax.step(np.r_[lo, hi[-1]], np.r_[mx, mx[-1]], where="post", color="C0", lw=1.2, label="largest in bin")
            if _log_distributed(samples[p].attrs):
                ax.set_xscale("log")
                log_ticks(ax.xaxis, float(np.nanmax(x) / np.nanmin(x)))
            _mark_threshold(ax, thr, lo_r, hi_r, "y")
            ax.set_xlabel(axis_label(p, samples[p].attrs), fontsize=8, labelpad=1)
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
    variants = _variants(separation)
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
    variants = _variants(separation)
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


def failure_region(separation: xr.Dataset, samples: xr.Dataset) -> Figure:
    """Where the claim fails: the failing and passing samples over the two inputs that decide the failure
    most (by the failure indicator's total index; one input: against the ratio), with the PRIM boxes
    drawn and their coverage and density in the legend."""
    from matplotlib.lines import Line2D

    variants = _variants(separation)
    fig, axes = panels(len(variants), 1, (4.4, 3.0), (0.85, 0.25, 0.55, 1.0), (0.3, 0.75), separation)
    rng = np.random.default_rng(0)  # only thins the scatter for drawing
    handles = {}
    for row, (lab, ds) in enumerate(variants):
        ax = axes[row, 0]
        top = _deciders(ds)[:2]
        xs, ys = top[0], (top[1] if len(top) > 1 else None)
        ok, r, idx = _scatter_samples(ds, rng, at_most=4000)
        thr = float(ds["threshold"])
        x = samples[xs].values
        y = samples[ys].values if ys else r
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
            if p and _log_distributed(samples[p].attrs):
                (ax.set_xscale if axis is ax.xaxis else ax.set_yscale)("log")
                log_ticks(axis, float(np.nanmax(samples[p].values) / np.nanmin(samples[p].values)))
        if not ys:
            ax.set_yscale("log")
            _mark_threshold(ax, thr, limits[1][0], limits[1][1], "y")
        ax.set_xlabel(axis_label(xs, samples[xs].attrs), fontsize=8.5)
        ax.set_ylabel(
            (axis_label(ys, samples[ys].attrs) if ys else _ratio_label(ds)) + (f"\n{lab}" if lab else ""), fontsize=8.5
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
