"""Material and geometric parameters of the model, with validation and broadcasting."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from . import xarray_inputs

# Random close packing of identical spheres: the bed cannot be denser.
RANDOM_CLOSE_PACKING = 0.64

# (name, lower, lower_inclusive, upper, upper_inclusive, description)
_RANGES = {
    "e": (0.0, False, 1.0, False, "coefficient of normal restitution"),
    "alpha": (0.0, False, np.inf, False, "yield stress ratio at the top of the bed"),
    "nu": (0.0, False, RANDOM_CLOSE_PACKING, False, "solid volume fraction"),
    "mu_w": (0.0, False, np.inf, False, "sidewall friction coefficient"),
    "W": (0.0, False, np.inf, False, "sidewall spacing in grain diameters"),
    "Z": (0.0, False, np.inf, False, "coordination number"),
    "S": (0.0, False, np.inf, False, "grain shear modulus in rho_s g d"),
    "psi": (0.0, True, 0.5, False, "Poisson's ratio of the grains"),
    "c_hat": (0.0, False, np.inf, False, "material coefficient c-hat of Eq. (15)"),
    "xi": (0.0, True, 1.0, True, "transverse contact stiffness (0 slip, 1 stick)"),
}


def _known(name: str) -> str:
    if name not in _RANGES:
        raise KeyError(f"unknown parameter {name!r}; known: {', '.join(_RANGES)}")
    return name


def _range_text(name: str) -> str:
    lo, lo_inc, hi, hi_inc, _ = _RANGES[name]
    left = f"{lo:g} {'<=' if lo_inc else '<'} {name}"
    if np.isinf(hi):
        return f"{left} < inf (finite)"
    return f"{left} {'<=' if hi_inc else '<'} {hi:g}"


@dataclass(frozen=True)
class Parameters:
    """Parameters of the Jenkins & Berzi (2016) model, defaults from Sec. III of the paper.

    Every field may be a float or a numpy array; arrays broadcast against each other, so one
    call of the model evaluates a whole ensemble. Fields may also be ``xarray.DataArray`` objects, which
    broadcast by dimension name (``granular.xarray_inputs``); the results then carry their dims. Units:
    lengths in grain diameters d, stresses in rho_s g d (``S``), everything else dimensionless.

    Parameters
    ----------
    e : float, array or DataArray
        Coefficient of normal restitution, 0 < e < 1 (0.6).
    alpha : float, array or DataArray
        Yield stress ratio at the top of the bed, α > 0 (0.4).
    nu : float, array or DataArray
        Solid volume fraction ν, below random close packing (0.6).
    mu_w : float, array or DataArray
        Sidewall friction coefficient μ_w > 0 (0.25).
    W : float, array or DataArray
        Sidewall spacing [d] (19).
    Z : float, array or DataArray
        Coordination number (5).
    S : float, array or DataArray
        Grain shear modulus [ρ_s g d] (1e9).
    psi : float, array or DataArray
        Poisson's ratio ψ of the grains, 0 ≤ ψ < 0.5 (0.2).
    c_hat : float, array or DataArray
        Material coefficient ĉ of Eq. (15) (0.5).
    xi : float, array or DataArray
        Transverse contact stiffness ξ, 0 perfect slip (the paper) to 1 perfect stick (0).

    Raises
    ------
    ValueError
        Naming the parameter, the offending value, where in the array and the allowed range.
    """

    e: float | np.ndarray = 0.6
    alpha: float | np.ndarray = 0.4
    nu: float | np.ndarray = 0.6
    mu_w: float | np.ndarray = 0.25
    W: float | np.ndarray = 19.0
    Z: float | np.ndarray = 5.0
    S: float | np.ndarray = 1.0e9
    psi: float | np.ndarray = 0.2
    c_hat: float | np.ndarray = 0.5
    xi: float | np.ndarray = 0.0
    _shape: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        # DataArray fields broadcast by dim name first (granular.xarray_inputs); the checks see their values
        given, _ = xarray_inputs.broadcast({name: getattr(self, name) for name in _RANGES}, "Parameters")
        arrays = {}
        for name in _RANGES:
            arr = _as_numbers(name, xarray_inputs.values_of(given[name]))
            _check_range(name, arr)
            arrays[name] = arr
        try:
            shape = np.broadcast_shapes(*(a.shape for a in arrays.values()))
        except ValueError as err:
            shapes = {k: a.shape for k, a in arrays.items() if a.shape}
            raise ValueError(f"Parameters: array shapes do not broadcast: {shapes}") from err
        for name, arr in arrays.items():
            keep = given[name] if xarray_inputs.is_labelled(given[name]) else arr if arr.ndim else float(arr)
            object.__setattr__(self, name, keep)
        object.__setattr__(self, "_shape", shape)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The parameter names, in order."""
        return tuple(_RANGES)

    @staticmethod
    def description(name: str) -> str:
        """A one-line description of a parameter and its allowed range."""
        return f"{_RANGES[_known(name)][4]} ({_range_text(name)})"

    @staticmethod
    def bounds(name: str) -> tuple[float, bool, float, bool]:
        """The allowed range of a parameter: (lower, lower included, upper, upper included)."""
        lo, lo_inc, hi, hi_inc, _ = _RANGES[_known(name)]
        return lo, lo_inc, hi, hi_inc

    @staticmethod
    def range_text(name: str) -> str:
        """The allowed range of a parameter as text: ``0 < e < 1``, ``0 < S < inf (finite)``."""
        return _range_text(_known(name))

    @staticmethod
    def check(name: str, value) -> None:
        """Raise ValueError if ``value`` is outside the allowed range of parameter ``name``."""
        if name not in _RANGES:
            raise KeyError(f"unknown parameter {name!r}; known: {', '.join(_RANGES)}")
        _check_range(name, _as_numbers(name, value))

    @property
    def shape(self) -> tuple:
        """The broadcast shape of all fields (``()`` for a single parameter set)."""
        return self._shape

    @property
    def size(self) -> int:
        """The number of samples: the product of the broadcast shape (1 for scalars)."""
        return int(np.prod(self._shape, dtype=int))

    def replace(self, **changes) -> Parameters:
        """A copy with some fields changed (validated again)."""
        unknown = set(changes) - set(_RANGES)
        if unknown:
            raise TypeError(f"Parameters: unknown field(s) {sorted(unknown)}; known: {', '.join(_RANGES)}")
        return dataclasses.replace(self, **changes)

    def broadcast(self) -> dict[str, np.ndarray]:
        """All fields as float arrays of the common shape (read-only views)."""
        return {name: np.broadcast_to(np.asarray(getattr(self, name), float), self._shape) for name in _RANGES}

    def as_dict(self) -> dict:
        """The fields by name, in the order of :meth:`names`."""
        return {name: getattr(self, name) for name in _RANGES}


def _as_numbers(name: str, value) -> np.ndarray:
    """``value`` as a float array if it is a real number or a non-empty array of them, else TypeError.

    Refused: bool (True is not 1.0 here), strings (also "0.6" and lists of them), None, complex,
    object arrays and empty arrays, each with the field, the value and the allowed range.
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # e.g. a ragged list
        arr = np.asarray(None)
    if arr.dtype.kind not in "iuf" or arr.size == 0:
        kind = "an empty array" if arr.size == 0 else f"of dtype {arr.dtype}"
        raise TypeError(
            f"Parameters: {name} must be a number or array of numbers, got {value!r} ({kind});"
            f" allowed range {_range_text(name)}"
        )
    return arr.astype(float)


def _check_range(name: str, arr: np.ndarray) -> None:
    lo, lo_inc, hi, hi_inc, _ = _RANGES[name]
    ok = np.isfinite(arr)
    ok &= (arr >= lo) if lo_inc else (arr > lo)
    if np.isfinite(hi):
        ok &= (arr <= hi) if hi_inc else (arr < hi)
    if not np.all(ok):
        bad = np.flatnonzero(~ok.ravel())
        first = float(arr.ravel()[bad[0]])
        where = "" if arr.ndim == 0 else f" (first at flat index {bad[0]}, {bad.size} of {arr.size} bad)"
        raise ValueError(
            f"Parameters: {name} = {first!r}{where} is outside the allowed range {_range_text(name)}"
            f" [{_RANGES[name][4]}]"
        )
