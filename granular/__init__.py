"""granular: the Jenkins & Berzi (2016) model of erosion and deposition under dense granular flows.

Units: lengths in grain diameters d, velocities in (g d)^1/2, times in (d/g)^1/2, stresses in
rho_s g d. Angles are in degrees at the public boundary (``Scene``).
"""

from . import closures
from ._version import __version__ as __version__  # the package version, public as granular.__version__
from .model import STATUS, timescales
from .parameters import Parameters
from .scenes import EFFECTS, Scene
from .simulate import simulate

__all__ = ["EFFECTS", "STATUS", "Parameters", "Scene", "closures", "run_study", "simulate", "timescales"]


def __getattr__(name):
    # run_study reads and writes files (granular.io, granular.pipeline.steps): imported on first use, so that
    # ``import granular`` stays the model alone
    if name == "run_study":
        from .pipeline.run import run_study

        return run_study
    raise AttributeError(f"module 'granular' has no attribute {name!r}")
