"""The records a resolved study is made of, in a module that imports nothing of the study package.

Frozen dataclasses for the config's sections (:class:`SobolOptions`, :class:`Target`, ...), an input's
:class:`Distribution` with its inverse CDF and bounds, a :class:`StudyScene`, and the canonical orders
the study keeps its inputs and entries in. :mod:`granular.study.config` checks a config and builds
them; :class:`granular.study.Study` holds them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..parameters import Parameters
from ..scenes import Scene

#: The design's column order of the uncertain parameters: the default study's c_hat, xi, S, Z, e,
#: then every other ``Parameters`` field in its field order. The same study written with its keys in
#: any order gets the same design (and the default study's documented numbers stay as they are).
PARAMETER_ORDER = ("c_hat", "xi", "S", "Z", "e") + tuple(
    n for n in Parameters.names() if n not in ("c_hat", "xi", "S", "Z", "e")
)
#: The scene angles that may be uncertain, in design order (after the parameters).
ANGLE_ORDER = ("phi0", "phi1")
#: Canonical key order of a distribution entry and of a scene entry (a scene takes no other keys).
DISTRIBUTION_KEY_ORDER = ("distribution", "lower", "upper", "mean", "sd", "median", "sigma", "value")
SCENE_KEY_ORDER = ("kind", *ANGLE_ORDER)


def canonical_entry(entry, order=DISTRIBUTION_KEY_ORDER):
    """A distribution or scene entry with its keys in canonical order (nested distributions too)."""
    if not isinstance(entry, Mapping):
        return entry
    keys = sorted(entry, key=lambda k: (order.index(k) if k in order else len(order), k))
    return {k: canonical_entry(entry[k]) for k in keys}


def frozen_mapping(value):
    """A read-only view of (nested) data: mappings as read-only mappings, lists as tuples."""
    if isinstance(value, Mapping):
        return MappingProxyType({k: frozen_mapping(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(frozen_mapping(v) for v in value)
    return value


@dataclass(frozen=True)
class Distribution:
    """An input's distribution: its name and the keys it takes, the numbers as the study file gives
    them (checked by ``granular.study.distributions.check_distribution``, which builds it).

    Every distribution is bounded: ``truncnormal`` and ``lognormal`` are truncated to [lower, upper],
    ``constant`` is its value.
    """

    name: str
    lower: float | None = None
    upper: float | None = None
    mean: float | None = None
    sd: float | None = None
    median: float | None = None
    sigma: float | None = None
    value: float | None = None

    @classmethod
    def from_entry(cls, entry: Mapping) -> Distribution:
        """The record of a config entry ``{"distribution": name, key: number, ...}``."""
        return cls(entry["distribution"], **{k: v for k, v in entry.items() if k != "distribution"})

    @property
    def constant(self) -> bool:
        """Whether the input is fixed at its value."""
        return self.name == "constant"

    @property
    def bounds(self) -> tuple[float, float]:
        """(lowest, highest) value the input takes: the box's ends, a constant's value twice."""
        return (self.value, self.value) if self.constant else (self.lower, self.upper)

    def entry(self) -> dict:
        """The config entry, keys in canonical order."""
        keys = [k for k in DISTRIBUTION_KEY_ORDER[1:] if getattr(self, k) is not None]
        return {"distribution": self.name, **{k: getattr(self, k) for k in keys}}

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The inverse CDF at unit-interval values ``u``; ValueError for a constant, which is not sampled."""
        if self.name == "uniform":
            return self.lower + u * (self.upper - self.lower)
        if self.name == "loguniform":
            lo, hi = math.log10(self.lower), math.log10(self.upper)
            return 10.0 ** (lo + u * (hi - lo))
        if self.name == "truncnormal":
            return np.clip(_truncnormal_ppf(u, self.lower, self.upper, self.mean, self.sd), self.lower, self.upper)
        if self.name == "lognormal":
            # ln x is a normal of mean ln(median) and sd sigma, truncated to [ln lower, ln upper]
            ln = _truncnormal_ppf(u, math.log(self.lower), math.log(self.upper), math.log(self.median), self.sigma)
            return np.clip(np.exp(ln), self.lower, self.upper)
        raise ValueError(f"distribution {self.name!r} cannot be sampled")


def _truncnormal_ppf(u, lower, upper, mean, sd):
    from scipy import stats  # here: scipy.stats is a second of a job's start, and only sampling needs it

    return stats.truncnorm.ppf(u, (lower - mean) / sd, (upper - mean) / sd, loc=mean, scale=sd)


@dataclass(frozen=True)
class Target:
    """``sobol.target``: accuracy on demand. N doubles (each replicate's scrambled Sobol' sequence
    extended, no model run repeated) until every requested index above the noise has a half-width at
    or below ``halfwidth``, or the budget (``N_max`` base rows, ``wall_seconds``) is spent
    (``granular.study.sequential``)."""

    halfwidth: float
    #: The index kinds judged: S1, ST (and S2 with second_order).
    indices: tuple[str, ...] = ("S1", "ST")
    #: The outputs judged, in the vocabulary of ``sobol.outputs``; ("all",) judges every analysed output.
    outputs: tuple[str, ...] = ("all",)
    N_max: int = 65536
    wall_seconds: float | None = None
    #: The two-look rule against optional stopping (docs/howto/accuracy_on_demand.md): the previous look,
    #: halved, must agree.
    correction: bool = True


@dataclass(frozen=True)
class SobolOptions:
    """``sobol.*``: the interval and its level, the replicates or bootstrap resamples, the transform."""

    confidence_level: float
    interval: str
    replicates: int
    bootstrap: int
    transform: str
    #: what gets indices (granular.study.outputs.OUTPUT_CHOICES; ("standard",) by default)
    outputs: tuple[str, ...] = ("standard",)
    #: accuracy on demand; None: the fixed N of the study (the default)
    target: Target | None = None

    @property
    def R(self) -> int:
        """Independent scramblings of the design: ``replicates`` with replicate intervals, else 1."""
        return self.replicates if self.interval == "replicates" else 1


@dataclass(frozen=True)
class SeparationOptions:
    """``separation.*``: the claim's threshold and what separation.nc records."""

    threshold: float
    quantiles: tuple[float, ...]
    n_worst: int
    bins: int
    fail: bool


@dataclass(frozen=True)
class AdaptiveOptions:
    """``adaptive.*``: where adaptive fidelity runs the full model."""

    threshold: float
    audit_fraction: float


@dataclass(frozen=True)
class FigureOptions:
    """``figures.*``."""

    format: str


@dataclass(frozen=True, eq=False)
class StudyScene:
    """One scene of a study: its name, its config entry (canonical key order), the ``Scene`` over the
    whole angle box (built once), the distributions of its uncertain angles (design order) and the
    wave speeds it is evaluated at (None for erosion scenes, which have no flow wave)."""

    name: str
    entry: Mapping
    scene: Scene
    distributions: Mapping[str, Distribution]
    wave_speeds: tuple[str, ...] | None

    @property
    def regime(self) -> str:
        """The scene's regime, ``erosion`` or ``deposition``."""
        return self.scene.regime

    @property
    def angles(self) -> tuple[str, ...]:
        """The uncertain angles, in design order."""
        return tuple(self.distributions)

    def sampled(self, samples) -> Scene:
        """The scene of some samples: its uncertain angles taken from ``samples`` (a Dataset or mapping
        with ``phi0``/``phi1`` per sample), its fixed angles kept."""

        def angle(key):
            if key in self.distributions:
                return np.asarray(samples[key], dtype=float)
            v = self.entry[key]
            return float(v["value"]) if isinstance(v, Mapping) else float(v)

        if self.scene.kind == "from_rest":
            return Scene.from_rest(phi1=angle("phi1"))
        return getattr(Scene, self.scene.kind)(phi0=angle("phi0"), phi1=angle("phi1"))

    def angle_spec(self, name: str) -> dict:
        """The distribution of uncertain angle ``name`` (degrees) as a config entry."""
        return self.distributions[name].entry()
