"""What accuracy costs: work-precision studies of the three fidelities and of the obvious alternatives.

Pure functions that compute the studies and return ``xarray.Dataset``; files are written by
:mod:`.steps` (one function of files per rule, each workflow script ``workflow/scripts/accuracy_*.py``
one call of one) through :mod:`granular.io`. One stage per module:

* :mod:`.case` — a case (one parameter set of one scene, :func:`make_case`) and the output grid;
* :mod:`.box` — the parameter box, the default study's (:func:`default_box`), and samples of it;
* :mod:`.rates` — the model's right-hand sides written independently of the compiled core;
* :mod:`.verified` — the verified reference (:func:`reference`, :func:`reduced_t_flow`);
* :mod:`.project` — the project's integrator on a case (:func:`project_trajectory`);
* :mod:`.baselines` — scipy ``solve_ivp`` on the switching and smoothed right-hand sides;
* :mod:`.timing` — CPU time of a run;
* the studies :mod:`.precision` (:func:`work_precision`), :mod:`.quadrature`
  (:func:`reduced_resolution`), :mod:`.ladder` (:func:`fidelity_ladder`) and :mod:`.calibration`
  (:func:`cost_ladder`, the Sobol' estimation cost: the real error of the indices against an
  independent high-N reference and the reported half-width, against N and CPU time, for SALib's
  bootstrap and for R replicates; also the interval calibration on Ishigami and Sobol' G);
* :mod:`.benchmark` — the benchmark's measurements (``python -m granular.accuracy`` is the command);
* :mod:`.report` — the Markdown tables (:func:`markdown_summary`); :mod:`.plots` — the figures and
  :mod:`.steps` — the rules (each imported on its own, ``from granular.accuracy import plots``: they load matplotlib).

Definitions used throughout (also written into the datasets' attributes):

* **error in t_flow**: ``|t_flow - t_flow_ref| / t_flow_ref`` (relative).
* **error in q(t)**: ``max_t |q(t) - q_ref(t)| / |q_inf - q0|`` over the output grid (601 points on
  [0, 300]), i.e. relative to the size of the transient, not to q.
* **CPU time**: ``time.process_time`` of one run (the minimum over repeats where a run is cheap),
  so time lost to other processes on a shared machine is not counted.
* **time cap**: a run of a scipy integrator whose CPU time exceeds the cap is stopped; it is
  recorded with ``capped = True`` and ``t_reached``, the largest time its right-hand side saw.

The reference (:func:`reference`) is computed independently of the project's integrator: the
exact erosion branch (Eq. 27 and the quadrature of Eq. 23 in closed form) or, for deposition,
scipy's DOP853 on the deposition mode with an event at mu_b = alpha (rtol 1e-13), then the sliding
mode mu_b = alpha, where the state obeys Eq. (33), integrated with DOP853 at rtol 1e-13 and, for
t_flow, by adaptive quadrature of Q'(H)/F(H). It is checked against the project's integrator at
rtol 1e-13.
"""

from ..model import TIME_UNITS
from .baselines import scipy_run, switching_rhs
from .box import box_samples, box_unit_to_params, default_box, sample_of
from .calibration import LADDER_METHODS, cost_ladder
from .case import N_OUT, SCENES, T_END, Case, make_case, output_times
from .ladder import LADDER, fidelity_ladder
from .precision import DEFINITIONS, PROJECT_RTOLS, SCIPY_METHODS, SCIPY_RTOLS, SMOOTHING_WIDTHS, work_precision
from .project import project_problem, project_trajectory
from .quadrature import reduced_resolution
from .rates import (
    basal_stress_ratio,
    deposition_speed,
    erosion_branch,
    erosion_speed,
    flux_source,
    manifold_flux,
    manifold_slope,
    sliding_speed,
)
from .report import markdown_summary
from .timing import cpu_time, time_per_sample
from .verified import REFERENCE_RTOL, reduced_t_flow, reference

__all__ = [
    "DEFINITIONS",
    "LADDER",
    "LADDER_METHODS",
    "N_OUT",
    "PROJECT_RTOLS",
    "REFERENCE_RTOL",
    "SCENES",
    "SCIPY_METHODS",
    "SCIPY_RTOLS",
    "SMOOTHING_WIDTHS",
    "TIME_UNITS",
    "T_END",
    "Case",
    "basal_stress_ratio",
    "box_samples",
    "box_unit_to_params",
    "cost_ladder",
    "cpu_time",
    "default_box",
    "deposition_speed",
    "erosion_branch",
    "erosion_speed",
    "fidelity_ladder",
    "flux_source",
    "make_case",
    "manifold_flux",
    "manifold_slope",
    "markdown_summary",
    "output_times",
    "project_problem",
    "project_trajectory",
    "reduced_resolution",
    "reduced_t_flow",
    "reference",
    "sample_of",
    "scipy_run",
    "sliding_speed",
    "switching_rhs",
    "time_per_sample",
    "work_precision",
]
