"""Scenes: the situations the model is run for, and the physical effects each one needs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import xarray_inputs

KINDS = ("step", "from_rest", "arrest")
FIDELITIES = ("closed_form", "reduced", "full")
WAVE_SPEEDS = ("isothermal", "isentropic")
#: Allowed relative tolerances of the full model's integrator (round-off below, no accuracy above).
RTOL_RANGE = (1e-14, 1e-2)

# The effects the model is assembled from (docs/model.md).
EFFECTS = {
    "erosion_wave": "pressure wave in the bed carries the interface down, Eqs. (5)-(7), (19)",
    "deposition_wave": "pressure wave in the flow carries the interface up, Eqs. (8)-(10), (20)-(21)",
    "sidewall_friction": "frictional sidewalls resist the flow, the mu_w/W terms of Eqs. (12), (14), (A4)",
    "slow_manifold": "the bed sits on mu_b = alpha and only the flux evolves, Eq. (33)",
    "bed_dynamics": "the bed position evolves by the switching system Eq. (23) with (19)/(20)",
}


@dataclass(frozen=True)
class Scene:
    """A step change of slope at t = 0 (angles in degrees at this boundary).

    Build one with :meth:`~granular.Scene.step`, :meth:`~granular.Scene.from_rest` or :meth:`~granular.Scene.arrest`. A step is an erosion scene
    when the slope steepens (phi1 > phi0) and a deposition scene when it eases. Whether the flow
    arrests (tan phi1 <= alpha, ``granular.input_rules.no_flow_after``) depends on alpha, a parameter:
    :func:`granular.timescales` and :func:`granular.simulate` refuse a step whose flow arrests in any
    sample and point to :meth:`arrest`, as the study config refuses it and points to ``kind: arrest``.

    An angle is a number or an array of numbers (an ensemble of slopes): arrays broadcast with the
    fields of ``Parameters`` (and with each other), so one call evaluates every slope. A scene keeps
    one regime: a step whose angles would let some samples erode and others deposit is refused.

    Parameters
    ----------
    kind : {"step", "from_rest", "arrest"}
        What happens at t = 0.
    phi1 : float, array or DataArray
        The slope after t = 0 [degree].
    phi0 : float, array, DataArray or None
        The slope before t = 0 [degree]; None for a start from rest (tan φ0 = α).

    Raises
    ------
    ValueError
        For an unknown kind, an angle outside (0°, 90°) or a step that would mix regimes.
    """

    kind: str
    phi1: float | np.ndarray
    phi0: float | np.ndarray | None = None

    def __post_init__(self):
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise ValueError(f"Scene: kind = {self.kind!r} is not one of {KINDS}")
        # the constructor takes what step/from_rest/arrest take: numbers, arrays of numbers, or DataArrays
        # (broadcast by dim name: granular.xarray_inputs; the checks see their values)
        given, _ = xarray_inputs.broadcast({"phi1": self.phi1, "phi0": self.phi0}, "Scene")
        for name in ("phi1", "phi0"):
            if name == "phi1" or given[name] is not None:
                angle = _degrees(name, given[name])
                _check_angle(name, xarray_inputs.values_of(angle))
                object.__setattr__(self, name, angle)
        if self.kind == "from_rest":
            if self.phi0 is not None:
                raise ValueError("Scene: from_rest takes no phi0 (tan phi0 = alpha by definition)")
        else:
            if self.phi0 is None:
                raise ValueError(f"Scene: a {self.kind} scene needs phi0")
            try:
                up = np.greater(self.phi1, self.phi0)
            except ValueError as err:
                raise ValueError(f"Scene: phi0 and phi1 do not broadcast ({err})") from None
            if np.any(np.equal(self.phi1, self.phi0)):
                raise ValueError(f"Scene: phi1 = phi0 = {_span(self.phi0)} deg is no step; choose phi1 != phi0")
            if self.kind == "arrest" and np.any(up):
                raise ValueError(
                    "Scene: an arrest scene needs the slope to ease,"
                    f" got phi0 = {_span(self.phi0)} deg, phi1 = {_span(self.phi1)} deg"
                )
            if np.any(up) and not np.all(up):
                raise ValueError(
                    "Scene: a step keeps one regime, but phi1 is above phi0 in some samples (erosion) and"
                    f" below it in others (deposition): phi0 = {_span(self.phi0)} deg, phi1 = {_span(self.phi1)} deg"
                )

    @property
    def shape(self) -> tuple:
        """The broadcast shape of the angles (``()`` for fixed angles)."""
        shapes = [np.shape(a) for a in (self.phi0, self.phi1) if a is not None]
        return np.broadcast_shapes(*shapes)

    def take(self, rows) -> Scene:
        """The scene of some samples: 1-D angle arrays indexed by ``rows``, fixed angles kept."""

        def pick(a):
            return a[rows] if isinstance(a, np.ndarray) and a.ndim else a

        return Scene(self.kind, pick(self.phi1), pick(self.phi0))

    @classmethod
    def step(cls, phi0: float = 28.0, phi1: float = 29.0) -> Scene:
        """Tilt a steady flow at slope phi0 to phi1 at t = 0: erosion when phi1 > phi0, else deposition.

        Parameters
        ----------
        phi0 : float, array or DataArray
            The slope of the steady flow before the step [degree].
        phi1 : float, array or DataArray
            The slope after the step [degree].

        Returns
        -------
        Scene
            A scene of kind ``"step"``.
        """
        return cls("step", _degrees("phi1", phi1), _degrees("phi0", phi0))

    @classmethod
    def from_rest(cls, phi1: float = 28.85) -> Scene:
        """Start a flow from rest (Fig. 4): tan phi0 = alpha, so q0 = H0 = 0, then slope phi1.

        Parameters
        ----------
        phi1 : float, array or DataArray
            The slope after t = 0 [degree].

        Returns
        -------
        Scene
            A scene of kind ``"from_rest"``.
        """
        return cls("from_rest", _degrees("phi1", phi1))

    @classmethod
    def arrest(cls, phi0: float = 28.0, phi1: float = 21.0) -> Scene:
        """Tilt a steady flow at phi0 to phi1 with tan phi1 <= alpha, so that the flow stops.

        Parameters
        ----------
        phi0 : float, array or DataArray
            The slope of the steady flow before t = 0 [degree].
        phi1 : float, array or DataArray
            The slope after t = 0 [degree], with tan φ1 ≤ α.

        Returns
        -------
        Scene
            A scene of kind ``"arrest"``.
        """
        return cls("arrest", _degrees("phi1", phi1), _degrees("phi0", phi0))

    @property
    def regime(self) -> str:
        """'erosion' (the slope steepens or the flow starts from rest) or 'deposition'."""
        if self.kind == "from_rest" or np.all(np.greater(self.phi1, self.phi0)):
            return "erosion"
        return "deposition"

    @property
    def wave_time(self) -> str:
        """The name of this scene's wave time: ``t_e`` (Eq. 28) for erosion, ``t_d`` (Eq. 32) for deposition."""
        return "t_e" if self.regime == "erosion" else "t_d"

    def angles(self, alpha) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(tan phi0, cos phi0, tan phi1, cos phi1) for yield stress ratio alpha (per sample).

        ``alpha`` must already have the broadcast shape of the ensemble (angles included): the
        angles are broadcast to it.
        """
        shape = np.shape(alpha)
        p1 = np.deg2rad(self.phi1)
        if self.kind == "from_rest":
            tan0 = np.asarray(alpha, dtype=float)
            cos0 = 1.0 / np.sqrt(1.0 + tan0**2)
        else:
            p0 = np.deg2rad(self.phi0)
            tan0 = _full(shape, np.tan(p0))
            cos0 = _full(shape, np.cos(p0))
        return tan0, cos0, _full(shape, np.tan(p1)), _full(shape, np.cos(p1))

    def effects(self, fidelity: str = "reduced", wave_speed: str = "isothermal") -> tuple[str, ...]:
        """The physical effects this scene switches on at a fidelity (names from ``EFFECTS``).

        The deposition wave appears, with its speed model, only in deposition scenes; the
        erosion wave only in erosion scenes.
        """
        check_fidelity(fidelity)
        check_wave_speed(wave_speed)
        wave = "erosion_wave" if self.regime == "erosion" else f"deposition_wave[{wave_speed}]"
        bed = "bed_dynamics" if fidelity == "full" else "slow_manifold"
        return (wave, "sidewall_friction", bed)

    def label(self) -> str:
        """``step 28 -> 29 deg (erosion)``; an array angle shows its range, ``22..27.5``."""
        if self.kind == "from_rest":
            return f"from rest to {_span(self.phi1)} deg"
        return f"{self.kind} {_span(self.phi0)} -> {_span(self.phi1)} deg ({self.regime})"


def _span(a) -> str:
    """A fixed angle as ``28``, an array of angles as its range ``22..27.5``."""
    if np.ndim(a) == 0:
        return f"{float(a):g}"
    lo, hi = float(np.min(a)), float(np.max(a))
    return f"{lo:g}" if lo == hi else f"{lo:g}..{hi:g}"


def _full(shape, value) -> np.ndarray:
    """``value`` (a number or an array that broadcasts to ``shape``) as a new float array of ``shape``."""
    if np.ndim(value) == 0:
        return np.full(shape, value)
    return np.array(np.broadcast_to(value, shape), dtype=float)


def _degrees(name: str, value) -> float | np.ndarray:
    """``value`` as a float angle or a float array of angles (a float DataArray for a DataArray), or
    TypeError naming the field."""
    if xarray_inputs.is_labelled(value):
        _degrees(name, value.values)
        return value.astype(float)
    if isinstance(value, list | tuple | np.ndarray):
        arr = np.asarray(value)
        if arr.dtype.kind not in "iuf" or arr.size == 0:
            raise TypeError(
                f"Scene: {name} = {value!r} must be an angle in degrees (a number or a non-empty array of numbers),"
                f" allowed range 0 < {name} < 90 deg"
            )
        return np.array(arr, dtype=float) if arr.ndim else float(arr)
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(
            f"Scene: {name} = {value!r} must be an angle in degrees (a number), allowed range 0 < {name} < 90 deg"
        )
    return float(value)


def _check_angle(name, value):
    if isinstance(value, np.ndarray) and value.ndim:
        bad = ~(np.isfinite(value) & (value > 0.0) & (value < 90.0))
        if np.any(bad):
            flat = np.flatnonzero(bad.ravel())
            raise ValueError(
                f"Scene: {name} = {float(value.ravel()[flat[0]])!r} deg (in an array of angles, first at flat index"
                f" {flat[0]}, {flat.size} of {value.size} bad) is outside the allowed range 0 < {name} < 90 deg"
            )
        return
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(
            f"Scene: {name} = {value!r} must be an angle in degrees (a number), allowed range 0 < {name} < 90 deg"
        )
    if value is None or not np.isfinite(value) or not 0.0 < value < 90.0:
        raise ValueError(f"Scene: {name} = {value!r} deg is outside the allowed range 0 < {name} < 90 deg")


def check_fidelity(fidelity: str) -> None:
    if not isinstance(fidelity, str) or fidelity not in FIDELITIES:
        raise ValueError(f"fidelity = {fidelity!r} is not one of {FIDELITIES}")


def check_wave_speed(wave_speed: str) -> None:
    if not isinstance(wave_speed, str) or wave_speed not in WAVE_SPEEDS:
        raise ValueError(f"wave_speed = {wave_speed!r} is not one of {WAVE_SPEEDS}")
