"""The paper's rules as functions of files: :func:`curves` (rule paper_curves: the model -> one
netCDF of curves) and :func:`figure` (rule paper_figure: that netCDF -> one PNG). Each workflow
script (``workflow/scripts/paper_*.py``) is one call of one of these; the tests call them the same way.
"""

from __future__ import annotations

from collections.abc import Callable

from .. import io
from ..parameters import Parameters
from . import curves as curve_builders
from . import figures as figure_painters

Log = Callable[[str], None]

#: curves name -> the function that computes them
KINDS = {
    "steps": curve_builders.step_curves,  # Figs. 1 and 2
    "timescales": curve_builders.timescale_curves,  # Fig. 3
    "from_rest": curve_builders.from_rest_curves,  # Fig. 4
    "frontier": curve_builders.frontier_curves,  # where the separation claim stops holding
}
#: figure name -> the function that draws it from its curves
FIGURES = {
    "fig1_bed": figure_painters.plot_bed,
    "fig2_flux": figure_painters.plot_flux,
    "fig3_timescales": figure_painters.plot_timescales,
    "fig4_from_rest": figure_painters.plot_from_rest,
    "fig_frontier": figure_painters.plot_frontier,
}


def curves(kind: str, path_out, parameters: dict | None = None, options: dict | None = None, log: Log = print):
    """The ``kind`` curves (a key of :data:`KINDS`) with ``options`` (keyword arguments of the paper
    function; an unknown one is an error) at ``parameters`` (paper values otherwise) -> ``path_out``."""
    if kind not in KINDS:
        raise ValueError(f"paper_curves: kind = {kind!r} is not one of {tuple(KINDS)}")
    options = dict(options or {})
    ds = KINDS[kind](Parameters(**(parameters or {})), **options)
    path = io.write_netcdf(
        ds, path_out, io.provenance(paper_curves=kind, **{f"option_{k}": str(v) for k, v in options.items()})
    )
    log(f"paper curves {kind} -> {path}")
    return path


def figure(name: str, path_in, path_out, dpi: int = 100, log: Log = print):
    """Draw figure ``name`` (a key of :data:`FIGURES`) from the curves in ``path_in`` -> ``path_out``."""
    if name not in FIGURES:
        raise ValueError(f"paper_figure: figure = {name!r} is not one of {tuple(FIGURES)}")
    path = io.write_figure(FIGURES[name](io.read_netcdf(path_in)), path_out, dpi=dpi)
    log(f"{name} -> {path}")
    return path
