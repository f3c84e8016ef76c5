"""Study figures: each function takes datasets (sobol.nc, separation.nc, samples.nc) and returns a Figure.

Nothing here reads or writes files; :mod:`granular.pipeline.steps` saves the Figures (``figures.format``). Every
figure names its inputs and outputs in the paper's notation (:func:`granular.plotting.notation.label`), states in its title the
scene, the fidelity and, where blocks were dropped because samples fell outside the model, how many, and
carries a footer with the design (study, N, scramblings, seed) and the package version.

The layout, titles, legends and footers every figure shares are :mod:`granular.plotting.style`'s (each
figure a :class:`~granular.plotting.style.StudyFigure`, its panels laid out by hand in inches).
"""

from .indices import convergence, second_order, sobol_indices
from .notation import SYMBOLS, UNITS, axis_label, label, power, scene_text, sci
from .ratios import failure_region, ratio_against_angle, ratio_at_fixed_slope, ratio_distribution, worst_ratio

__all__ = [
    "sobol_indices",
    "second_order",
    "convergence",
    "ratio_distribution",
    "worst_ratio",
    "ratio_against_angle",
    "ratio_at_fixed_slope",
    "failure_region",
    "SYMBOLS",
    "UNITS",
    "axis_label",
    "label",
    "power",
    "scene_text",
    "sci",
]
