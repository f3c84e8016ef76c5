"""The figures of the Sobol' indices (sobol.nc): the indices with their intervals, the second-order
matrix and the convergence on nested prefixes of the design."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .notation import label, power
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

_INDEX_COLORS = {"S1": "C0", "ST": "C1"}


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
    variants = wave_speed_variants(sobol)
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

    variants = wave_speed_variants(sobol)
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

    variants = wave_speed_variants(sobol)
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
