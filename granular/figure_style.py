"""How the study figures draw: :class:`StudyFigure`, a matplotlib Figure with public settings that make a
scene's figures cheaper to draw and save; matplotlib draws everything else its own way.

- Text unhinted (``text.hinting``): FreeType's hinter runs on every glyph, for its layout and again for
  its rendering; unhinted text looks the same at 130 dpi and does not change with FreeType's version.
- PNG at zlib level 3 (``pil_kwargs`` of ``savefig``): about as small as the default 6, encoded faster.
- :func:`young_garbage_only` while a job draws: the collector's full passes would walk the job's heap
  (numba, xarray, pandas objects) again and again for the figures' few cycles.
"""

from __future__ import annotations

import contextlib
from os import PathLike
from pathlib import Path

import matplotlib as mpl
from matplotlib.figure import Figure

_RC = {"text.hinting": "no_hinting"}
_PNG = {"compress_level": 3}


class StudyFigure(Figure):
    """A Figure drawn with unhinted text and saved as PNG at zlib level 3; otherwise a Figure."""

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
