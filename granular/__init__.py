"""granular: the Jenkins & Berzi (2016) model of erosion and deposition under dense granular flows.

Units: lengths in grain diameters d, velocities in (g d)^1/2, times in (d/g)^1/2, stresses in
rho_s g d. Angles are in degrees at the public boundary (``Scene``).
"""

import importlib

from ._version import __version__ as __version__  # the package version, public as granular.__version__

__all__ = ["EFFECTS", "STATUS", "Parameters", "Scene", "closures", "run_study", "simulate", "timescales"]

# Each public name's module, imported on first use: ``import granular`` costs nothing until a name is
# used, so the workflow's parse and its scripts import only what they call (numba with the kernels,
# xarray with the datasets).
_HOME = {
    "EFFECTS": ".scenes",
    "STATUS": ".flag_codes",
    "Parameters": ".parameters",
    "Scene": ".scenes",
    "closures": ".closures",
    "run_study": ".pipeline.run",
    "simulate": ".trajectory",
    "timescales": ".model",
}


def __getattr__(name):
    if name in _HOME:
        module = importlib.import_module(_HOME[name], __name__)
        value = module if name == "closures" else getattr(module, name)
        globals()[name] = value
        return value
    try:  # a submodule: granular.model
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as err:
        if err.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted({*globals(), *__all__})
