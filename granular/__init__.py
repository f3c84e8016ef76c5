"""granular: the Jenkins & Berzi (2016) model of erosion and deposition under dense granular flows.

Units: lengths in grain diameters d, velocities in (g d)^1/2, times in (d/g)^1/2, stresses in
rho_s g d. Angles are in degrees at the public boundary (``Scene``).
"""

from ._version import __version__ as __version__  # the package version, public as granular.__version__
from .lazy_names import attach as _attach

__all__ = ["EFFECTS", "STATUS", "Parameters", "Scene", "closures", "run_study", "simulate", "timescales"]

# Each public name's module, imported on first use: ``import granular`` costs nothing until a name is
# used, so the workflow's parse and its scripts import only what they call (numba with the kernels,
# xarray with the datasets).
_HOME = {
    "EFFECTS": ("scenes",),
    "STATUS": ("flag_codes",),
    "Parameters": ("parameters",),
    "Scene": ("scenes",),
    "closures": ("closures",),
    "run_study": ("pipeline.run",),
    "simulate": ("trajectory",),
    "timescales": ("model",),
}
__getattr__, __dir__ = _attach(globals(), _HOME)
