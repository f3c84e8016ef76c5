"""The paper's figures: the curves of Figs. 1-4 of Jenkins & Berzi (2016) and the figures drawn from them.

Two layers, as everywhere in ``granular``: :mod:`.curves` computes (model in, Dataset out, no
files), :mod:`.figures` takes those Datasets and returns matplotlib Figures (no files either);
:mod:`.steps` writes both through :mod:`granular.io`, one function of files per rule (imported on its
own: ``from granular.paper import steps``).
"""

from .curves import (
    APPROACH_TOL,
    FIDELITIES,
    FROM_REST_PHI1,
    FRONTIER_THRESHOLD,
    GLASS_BEAD_TIME_UNIT,
    MEASURE_DEFINITIONS,
    PHI0,
    RISE_FRACTION,
    STEP_PHI1,
    approach_time,
    from_rest_curves,
    frontier_curves,
    parameter_attrs,
    printed_erosion_coefficient,
    rise_time,
    step_curves,
    timescale_curves,
)
from .figures import caption, plot_bed, plot_flux, plot_from_rest, plot_frontier, plot_timescales

__all__ = [
    "APPROACH_TOL",
    "FIDELITIES",
    "FRONTIER_THRESHOLD",
    "FROM_REST_PHI1",
    "GLASS_BEAD_TIME_UNIT",
    "MEASURE_DEFINITIONS",
    "PHI0",
    "RISE_FRACTION",
    "STEP_PHI1",
    "approach_time",
    "caption",
    "from_rest_curves",
    "frontier_curves",
    "parameter_attrs",
    "plot_bed",
    "plot_flux",
    "plot_from_rest",
    "plot_frontier",
    "plot_timescales",
    "printed_erosion_coefficient",
    "rise_time",
    "step_curves",
    "timescale_curves",
]
