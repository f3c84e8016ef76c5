"""How the study figures look: :class:`StudyFigure`, a matplotlib Figure with public settings that make a
scene's figures cheaper to draw and save, and the furniture every figure shares (its fixed layout, titles,
legend and footer). What the figures show is :mod:`granular.plotting`'s; matplotlib draws the rest its
own way.

- Text unhinted (``text.hinting``): FreeType's hinter runs on every glyph, for its layout and again for
  its rendering; unhinted text looks the same at 130 dpi and does not change with FreeType's version.
- PNG at zlib level 3 (``pil_kwargs`` of ``savefig``): about as small as the default 6, encoded faster.
- :func:`young_garbage_only` while a job draws: the collector's full passes would walk the job's heap
  (numba, xarray, pandas objects) again and again for the figures' few cycles.
- The panels laid out by hand, in inches (:func:`panels`): constrained layout was a third of each
  figure's CPU, and the figures were most of a scene job's time at the default N.
"""

from __future__ import annotations

import contextlib
import re
from os import PathLike
from pathlib import Path

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .._version import __version__
from ..study.attrs import dropped_text
from .notation import scene_text, sci

_RC = {"text.hinting": "no_hinting"}
_PNG = {"compress_level": 3}


class StudyFigure(Figure):
    """A Figure drawn with unhinted text and saved as PNG at zlib level 3; otherwise a Figure."""

    #: inches at the bottom that the footer takes (:func:`panels` sets it from the footer's lines)
    footer_inches = 0.2

    def draw(self, renderer):
        with mpl.rc_context(_RC):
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


def _dropped_note(ds: xr.Dataset) -> str:
    if "n_blocks_dropped" not in ds:
        return ""
    dropped = int(np.atleast_1d(ds["n_blocks_dropped"].values).max())
    return f"\n{dropped_text(dropped, ds.attrs['N'])}" if dropped else ""


def title(ds: xr.Dataset, what: str) -> str:
    transform = ds.attrs.get("transform", "none")
    of = f" of {transform} of each output" if transform != "none" else ""
    scene = scene_text(str(ds.attrs.get("scene", "")))
    return f"{what}{of}: {scene}, {ds.attrs.get('fidelity', '')} fidelity{_dropped_note(ds)}"


#: The attributes of sobol.nc that say how a run to a target (``sobol.target``) ended.
_TARGET_ATTRS = ("target_halfwidth", "target_N_max", "target_wall_seconds", "N_start", "N_reached", "stop_reason")


def target_attrs(sobol: xr.Dataset) -> dict:
    """How sobol.nc's run to a target ended (empty for a fixed N), with the largest judged half-width of
    its last look: for the footers of the figures drawn from the scene's other files, which do not say."""
    if "target_halfwidth" not in sobol.attrs:
        return {}
    out = {k: sobol.attrs[k] for k in _TARGET_ATTRS if k in sobol.attrs}
    if "look_halfwidth" in sobol:
        out["largest_halfwidth"] = float(sobol["look_halfwidth"].values[-1])
    return out


def _target_text(a) -> str:
    """The target of a run to one, whether it was met, the N reached and why the run stopped there."""
    if "target_halfwidth" not in a:
        return ""
    largest = f", largest judged {float(a['largest_halfwidth']):.2g}" if "largest_halfwidth" in a else ""
    head = f"target half-width {float(a['target_halfwidth']):g}"
    ran = f"N = {a['N_start']} doubled to {a['N_reached']}" if a["N_reached"] != a["N_start"] else f"N = {a['N_start']}"
    if a["stop_reason"] == "target":
        return f"{head} met ({ran}{largest})"
    why = {
        "N_max": f"the budget N_max = {a.get('target_N_max')}",
        "wall": f"the wall-time budget {a.get('target_wall_seconds')} s",
    }
    return f"{head} NOT met: {ran}, stopped by {why.get(a['stop_reason'], a['stop_reason'])}{largest}"


def footer_lines(ds: xr.Dataset | None) -> list[str]:
    """The footer's lines: the design (study, N, intervals, seed, version), then a run to a target's end."""
    a = {**ds.attrs, **target_attrs(ds)} if ds is not None else {}
    design = f"N = {a['N']} base rows" if "N" in a else ""
    if a.get("interval") == "bootstrap":
        design += f", bootstrap intervals ({a.get('bootstrap_resamples')} resamples)"
    elif a.get("replicates"):
        design += f" in {a['replicates']} scramblings"
    parts = [
        f"study {a['study']}" if a.get("study") else "",
        design,
        f"{100 * float(a['confidence_level']):g} % intervals" if "confidence_level" in a else "",
        f"seed {a['seed']}" if "seed" in a else "",
        f"granular {__version__}",
    ]
    target = _target_text(a)
    return [", ".join(p for p in parts if p), *([target] if target else [])]


_FOOTER_LINE = 0.1  # in: a line of the footer's 6 pt text


def footer(fig: Figure, ds: xr.Dataset) -> None:
    """The design under the figure, as the paper's figures print their parameters (what the file says)."""
    text = "\n".join(footer_lines(ds))
    fig.text(0.5, 0.1 / fig.get_figheight(), text, ha="center", va="bottom", fontsize=6, color="0.35")


def panels(rows, cols, panel=(2.6, 2.0), margins=(0.75, 0.2, 0.6, 0.75), gaps=(0.3, 0.6), footer=None, **kw):
    """A Figure of ``rows`` x ``cols`` panels of ``panel`` inches, ``margins`` (left, right, top, bottom) and
    ``gaps`` (between columns, rows) in inches: the layout is fixed, so no layout engine runs on draw.
    ``footer``: the dataset whose footer the figure prints; each line past the first widens the bottom
    margin, and :func:`bottom_legend` sits above them (``fig.footer_inches``)."""
    (pw, ph), (left, right, top, bottom), (gw, gh) = panel, margins, gaps
    extra = _FOOTER_LINE * (len(footer_lines(footer)) - 1)
    bottom += extra
    # whole tenths of an inch: whole pixels at the usual dpi (130, 100, 300)
    w = round(left + right + cols * pw + (cols - 1) * gw, 1)
    h = round(top + bottom + rows * ph + (rows - 1) * gh, 1)
    fig = StudyFigure(figsize=(w, h))
    fig.footer_inches = 0.2 + extra
    grid = dict(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h, wspace=gw / pw, hspace=gh / ph)
    axes = fig.subplots(rows, cols, squeeze=False, gridspec_kw=grid, **kw)
    return fig, axes


def grid_of(variants, names, cols):
    """[(variant label, dataset, name, row, col)] laying ``names`` out ``cols`` to a row, per variant."""
    per = -(-len(names) // cols)
    return [
        (lab, ds, n, v * per + i // cols, i % cols) for v, (lab, ds) in enumerate(variants) for i, n in enumerate(names)
    ]


def hide_unused(axes, used) -> None:
    for ax in axes.flat:
        if ax not in used:
            ax.set_visible(False)


def log_ticks(axis, span: float) -> None:
    """Ticks of a log axis spanning ``span`` (a factor): decades, plus 2 and 5 (labelled) within two
    decades; every tick is objects matplotlib lays out on each draw."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter, NullLocator

    axis.set_major_locator(LogLocator(numticks=8))
    axis.set_major_formatter(FuncFormatter(sci))
    axis.set_minor_locator(NullLocator() if span >= 100 else LogLocator(subs=(2.0, 5.0)))
    axis.set_minor_formatter(FuncFormatter(sci) if span < 10 else NullFormatter())


def panel_title(ax, text: str, size: float = 9) -> None:
    """A title at a fixed height: matplotlib would otherwise lay out the tick labels an extra time to
    place it above them."""
    ax.set_title(text, fontsize=size, y=1.0, pad=3)


def suptitle(fig: Figure, text: str) -> None:
    """The figure's title, wrapped at the figure's edges where a long scene name would run past them.
    Only a title that may be that long is wrapped (at 0.5 em a character, about the font's mean; a
    mathtext symbol as two): matplotlib measures every word of a wrapped text on each draw, parsing its
    mathtext again."""
    longest = max(len(re.sub(r"\$[^$]*\$", "xx", line)) for line in text.split("\n"))
    wrap = longest * 0.5 * 9 > 0.92 * 72 * fig.get_figwidth()
    fig.suptitle(text, fontsize=9, y=1 - 0.08 / fig.get_figheight(), va="top", wrap=wrap)


def bottom_legend(fig: Figure, handles, labels, ncol=None) -> None:
    """One legend under the panels, above the footer."""
    fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, fig.footer_inches / fig.get_figheight()),
               ncol=ncol or len(labels), fontsize=8, frameon=False, handlelength=1.8)  # fmt: skip


def wave_speed_variants(ds: xr.Dataset):
    """(label, 1-D dataset) per wave speed, or one unlabelled entry: a figure's panels, one per variant."""
    if "wave_speed" in ds.dims:
        return [(f"{w} wave speed", ds.sel(wave_speed=w)) for w in ds["wave_speed"].values.tolist()]
    return [("", ds)]
