"""How the study figures draw: :class:`StudyFigure`, a matplotlib Figure with the settings that make a
scene's figures cheap to draw and save (measured by ``python -m granular.bench.figures``).

- Text unhinted: FreeType's hinter was a sixth of the drawing (glyphs are hinted for layout and again
  for rendering); unhinted text looks the same at 130 dpi and does not change with FreeType's version.
- One mathtext parser for every figure: Agg gives each renderer its own, whose cache then misses on the
  labels every figure shares.
- Light ticks: matplotlib makes a Tick (two lines, a grid line and two texts, each with its properties
  copied from the axis's first tick) for every location a locator returns; ticks were most of a figure's
  drawing. A light axis draws the same marks, grid lines and labels at the same places from one Line2D
  of marks, one of grid lines and a Text per label, at the locations in view. Axes whose ticks this does
  not cover (ticks on the top or right, as a colorbar's; an offset text) keep matplotlib's drawing with
  their locations cut to the view.
- PNG at zlib level 3: as small as the default 6 in half the time.
- :func:`young_garbage_only` while a job draws: the garbage collector's full passes over the heap of
  a job (numba, xarray, pandas: about a million objects) were ~9 % of a scene's figures.
"""

from __future__ import annotations

import contextlib
from os import PathLike
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure
from matplotlib.mathtext import MathTextParser

_RC = {"text.hinting": "no_hinting"}
_PNG = {"compress_level": 3}
_PARSERS: dict = {}


class StudyFigure(Figure):
    """A Figure drawn with the study's settings (unhinted text, one mathtext parser for every figure,
    light ticks) and saved as PNG at zlib level 3; otherwise a Figure."""

    def draw(self, renderer):
        if isinstance(getattr(renderer, "mathtext_parser", None), MathTextParser):
            renderer.mathtext_parser = _PARSERS.setdefault(type(renderer), renderer.mathtext_parser)
        with mpl.rc_context(_RC), light_ticks(self):
            super().draw(renderer)

    def savefig(self, fname, **kwargs):
        fmt = kwargs.get("format") or (Path(fname).suffix[1:] if isinstance(fname, str | PathLike) else "")
        if (fmt or mpl.rcParams["savefig.format"]).lower() == "png":
            kwargs["pil_kwargs"] = {**_PNG, **(kwargs.get("pil_kwargs") or {})}
        return super().savefig(fname, **kwargs)


@contextlib.contextmanager
def young_garbage_only():
    """The objects alive on entry frozen (``gc.freeze``: the collector's passes skip them) until exit:
    the figures' own cyclic garbage (a Figure and its Axes refer to each other) is still collected."""
    import gc

    if gc.get_freeze_count():  # the caller froze its own: leave that to it
        yield
        return
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def in_view(axis, locs):
    """The locations among ``locs`` that ``axis`` shows (as matplotlib picks the ticks it draws)."""
    t, locs = axis.get_transform(), np.asarray(locs, float)
    lo, hi = np.sort(t.transform(np.asarray(axis.get_view_interval(), float)))
    with np.errstate(invalid="ignore", divide="ignore"):
        at, tol = t.transform(locs), 1e-10 * (hi - lo)
    return locs[np.isfinite(at) & (at >= lo - tol) & (at <= hi + tol)]


def fixed_ticks(axis, locs, labels) -> None:
    """Ticks at ``locs`` labelled ``labels``, as ``Axis.set_ticks`` sets them but without making a Tick
    for each (and without widening the view to them: set the limits to include them)."""
    from matplotlib.ticker import FixedFormatter, FixedLocator

    axis.set_major_locator(FixedLocator(np.asarray(locs, float)))
    axis.set_major_formatter(FixedFormatter(list(labels)))


def _side(axis) -> tuple[str, str]:
    return ("bottom", "top") if axis.axis_name == "x" else ("left", "right")


def is_light(axis) -> bool:
    """Whether the light drawing covers ``axis``: ticks out, on the bottom or left only, its label there."""
    one, two = _side(axis)
    for which in ("major", "minor"):
        p = axis.get_tick_params(which=which)
        if p.get(two) or p.get(f"label{two}") or p.get("direction", "out") != "out" or p.get("labelrotation"):
            return False
    return axis.get_label_position() == one


def _style(axis, which: str) -> dict:
    """The tick style of ``which`` ticks, as a Tick would resolve it from the axis's params and rcParams."""
    p, name = axis.get_tick_params(which=which), f"{axis.axis_name}tick"
    rc = mpl.rcParams
    color = p.get("color", rc[f"{name}.color"])
    label_color = p.get("labelcolor", rc[f"{name}.labelcolor"])
    one = _side(axis)[0]
    return {
        "size": p.get("length", p.get("size", rc[f"{name}.{which}.size"])),
        "width": p.get("width", rc[f"{name}.{which}.width"]),
        "pad": p.get("pad", rc[f"{name}.{which}.pad"]),
        "color": color,
        "labelcolor": color if str(label_color) == "inherit" else label_color,
        "labelsize": p.get("labelsize", rc[f"{name}.labelsize"]),
        "tick": p.get(one, True),
        "label": p.get(f"label{one}", True),
        "grid": p.get("gridOn", False),
        "grid_color": p.get("grid_color", rc["grid.color"]),
        "grid_lw": p.get("grid_lw", p.get("grid_linewidth", rc["grid.linewidth"])),
        "grid_ls": p.get("grid_ls", p.get("grid_linestyle", rc["grid.linestyle"])),
        "grid_alpha": p.get("grid_alpha", rc["grid.alpha"]),
    }


def _locations(axis):
    """(major, minor) locations in view; minor ones on a major one dropped, as matplotlib does."""
    major = in_view(axis, axis.get_majorticklocs())
    return major, in_view(axis, axis.get_minorticklocs())


def _tick_artists(axis, which: str, locs, labels) -> list:
    """The marks, grid lines and labels of one kind of tick, as artists to draw with the axis."""
    from matplotlib.lines import TICKDOWN, TICKLEFT, Line2D
    from matplotlib.text import Text

    ax, s, x_axis = axis.axes, _style(axis, which), axis.axis_name == "x"
    fig = ax.get_figure(root=False)
    out = []
    if s["grid"] and locs.size:
        seg = np.c_[locs, locs, np.full(locs.size, np.nan)].ravel()
        edge = np.tile([0.0, 1.0, np.nan], locs.size)
        grid = Line2D(*((seg, edge) if x_axis else (edge, seg)), color=s["grid_color"], lw=s["grid_lw"],
                      ls=s["grid_ls"], alpha=s["grid_alpha"], marker="")  # fmt: skip
        grid.set_transform(ax.get_xaxis_transform("grid") if x_axis else ax.get_yaxis_transform("grid"))
        grid.set_clip_path(ax.patch)
        out.append(grid)
    if s["tick"] and locs.size and s["size"] > 0:
        zero = np.zeros(locs.size)
        marks = Line2D(*((locs, zero) if x_axis else (zero, locs)), ls="none", color=s["color"],
                       marker=TICKDOWN if x_axis else TICKLEFT, markeredgecolor=s["color"],
                       markersize=s["size"], markeredgewidth=s["width"])  # fmt: skip
        marks.set_transform(ax.get_xaxis_transform("tick1") if x_axis else ax.get_yaxis_transform("tick1"))
        out.append(marks)
    if s["label"]:
        pad = s["pad"] + s["size"]
        trans, va, ha = ax.get_xaxis_text1_transform(pad) if x_axis else ax.get_yaxis_text1_transform(pad)
        for loc, text in zip(locs, labels, strict=True):  # empty ones too: their place bounds the label's
            xy = (loc, 0) if x_axis else (0, loc)
            out.append(Text(*xy, text, fontsize=s["labelsize"], color=s["labelcolor"], va=va, ha=ha, transform=trans))
    for a in out:
        a.set_figure(fig)
    return out


def _draw_light(axis, renderer) -> None:
    """An axis's drawing (``Axis.draw``) with light ticks: marks, grid lines, labels, then its label
    placed clear of the labels as matplotlib places it."""
    from matplotlib.lines import TICKDOWN, TICKLEFT, Line2D
    from matplotlib.text import Text

    if not axis.get_visible():
        return
    major, minor = _locations(axis)
    major_labels = axis.major.formatter.format_ticks(major)
    if axis.major.formatter.get_offset():  # an offset text ("×10⁻⁴"): matplotlib places it
        with _cut_to_view([axis]):
            type(axis).draw(axis, renderer)
        return
    minor_labels = axis.minor.formatter.format_ticks(minor)
    renderer.open_group("axis", gid=axis.get_gid())
    artists = _tick_artists(axis, "major", major, major_labels) + _tick_artists(axis, "minor", minor, minor_labels)
    for a in artists:
        a.draw(renderer)
    # the label clear of the tick labels and marks, as Axis._update_label_position places it (the
    # spine's own extent would make matplotlib's Ticks again to measure their marks)
    boxes = [a.get_window_extent(renderer) for a in artists if isinstance(a, Text)]
    ax, label, dpi = axis.axes, axis.label, axis.get_figure(root=True).dpi
    marks = [a.get_markersize() for a in artists if isinstance(a, Line2D) and a.get_marker() in (TICKDOWN, TICKLEFT)]
    out = max(marks, default=0.0) * dpi / 72
    x, y = label.get_position()
    if axis.axis_name == "x":
        edge = min([ax.bbox.y0 - out, *(b.y0 for b in boxes)])
        label.set_position((x, edge - axis.labelpad * dpi / 72))
    else:
        edge = min([ax.bbox.x0 - out, *(b.x0 for b in boxes)])
        label.set_position((edge - axis.labelpad * dpi / 72, y))
    label.draw(renderer)
    renderer.close_group("axis")
    axis.stale = False


@contextlib.contextmanager
def _cut_to_view(axes):
    """Each axis's tick locators replaced by its in-view locations, then given back: matplotlib makes a
    Tick for every location a locator returns, drawn or not."""
    from matplotlib.ticker import FixedFormatter, FixedLocator, NullLocator

    saved = []
    for axis in axes:
        for ticker in (axis.major, axis.minor):  # shared axes share these
            loc = ticker.locator
            if isinstance(loc, FixedLocator | NullLocator) or isinstance(ticker.formatter, FixedFormatter):
                continue
            saved.append((ticker, loc))
            ticker.locator = FixedLocator(in_view(axis, loc()))
            ticker.locator.set_axis(axis)
    try:
        yield
    finally:
        for ticker, loc in reversed(saved):
            ticker.locator = loc


@contextlib.contextmanager
def light_ticks(fig: Figure):
    """While ``fig`` draws, each axis the light drawing covers draws light ticks (:func:`_draw_light`),
    every other one matplotlib's ticks at the locations in view; afterwards each axis is as it was."""
    axes = [a for ax in fig.axes if ax.get_visible() for a in (ax.xaxis, ax.yaxis)]
    light = [a for a in axes if is_light(a)]
    for axis in light:
        axis.draw = _draw_light.__get__(axis)  # this axis's draw only, not the class's
    try:
        with _cut_to_view([a for a in axes if a not in light]):
            yield
    finally:
        for axis in light:
            del axis.draw
