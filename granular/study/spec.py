"""The study as one typed, frozen object: what :func:`granular.study.resolve_config` returns.

A :class:`Study` holds every option of a resolved config as a typed field, the uncertain inputs in
one canonical order that does not depend on how the study file was written (:data:`PARAMETER_ORDER`,
then a scene's angles, then the dummy), the scenes as :class:`Scene` objects built once, and each
scene's effective options (:meth:`StudyScene.effective`): what a change of the config can change in
that scene's files. The config dict lives only at the Snakemake boundary (:meth:`Study.config`).
"""

from __future__ import annotations

import copy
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
#: Canonical key order of a distribution entry and of a scene entry.
DISTRIBUTION_KEY_ORDER = ("distribution", "lower", "upper", "mean", "sd", "median", "sigma", "value")
SCENE_KEY_ORDER = ("kind", "phi0", "phi1")


class ConfigError(ValueError):
    """A study config that cannot run; the message names the offending key."""


def canonical_entry(entry, order=DISTRIBUTION_KEY_ORDER):
    """A distribution or scene entry with its keys in canonical order (nested distributions too)."""
    if not isinstance(entry, Mapping):
        return entry
    keys = sorted(entry, key=lambda k: (order.index(k) if k in order else len(order), k))
    return {k: canonical_entry(entry[k]) for k in keys}


def _frozen(value):
    if isinstance(value, Mapping):
        return MappingProxyType({k: _frozen(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(_frozen(v) for v in value)
    return value


def _plain(value):
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return copy.deepcopy(value)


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
    whole angle box (built once), its uncertain angles and the wave speeds it is evaluated at (None
    for erosion scenes, which have no flow wave)."""

    name: str
    entry: Mapping
    scene: Scene
    angles: tuple[str, ...]
    wave_speeds: tuple[str, ...] | None

    @property
    def regime(self) -> str:
        """The scene's regime, ``erosion`` or ``deposition``."""
        return self.scene.regime

    def sampled(self, samples) -> Scene:
        """The scene of some samples: its uncertain angles taken from ``samples`` (a Dataset or mapping
        with ``phi0``/``phi1`` per sample), its fixed angles kept."""

        def angle(key):
            if key in self.angles:
                return np.asarray(samples[key], dtype=float)
            v = self.entry[key]
            return float(v["value"]) if isinstance(v, Mapping) else float(v)

        if self.scene.kind == "from_rest":
            return Scene.from_rest(phi1=angle("phi1"))
        return getattr(Scene, self.scene.kind)(phi0=angle("phi0"), phi1=angle("phi1"))

    def angle_spec(self, name: str) -> dict:
        """The distribution of uncertain angle ``name`` (degrees)."""
        return dict(self.entry[name])


@dataclass(frozen=True, eq=False)
class Study:
    """A resolved study config, typed and frozen. Build it with :func:`granular.study.resolve_config`.

    Two studies are equal when their resolved configs are (however their files were written).
    """

    name: str
    seed: int
    N: int
    second_order: bool
    fidelity: str
    rtol: float
    wave_speed: tuple[str, ...]
    shards: int
    invalid_samples: str
    dummy_parameter: bool
    progress_seconds: float
    sobol: SobolOptions
    separation: SeparationOptions
    figures: FigureOptions
    adaptive: AdaptiveOptions
    #: Every parameter the study sets (constants included), in :data:`PARAMETER_ORDER`.
    parameters: Mapping[str, Mapping]
    #: The scenes, by name in sorted order.
    scenes: Mapping[str, StudyScene]
    #: The resolved config in canonical order (plain data; :meth:`config` returns a copy).
    resolved: Mapping

    def __eq__(self, other) -> bool:
        return isinstance(other, Study) and self.config() == other.config()

    def replace(self, **changes) -> Study:
        """A study with some options changed (sections such as ``sobol={"replicates": 2}`` updated key by
        key), checked again like any config."""
        from .config import resolve_config

        cfg = self.config()
        for key, value in changes.items():
            if key in ("sobol", "separation", "figures", "adaptive") and isinstance(value, Mapping):
                cfg[key].update(_plain(value))
            else:
                cfg[key] = _plain(value)
        return resolve_config(cfg)

    def config(self) -> dict:
        """The resolved config as plain data in canonical order (Snakemake's ``config``, provenance)."""
        return _plain(self.resolved)

    def scene(self, name: str) -> StudyScene:
        """The scene called ``name``; a KeyError names the study's scenes."""
        try:
            return self.scenes[name]
        except KeyError:
            raise KeyError(f"scene {name!r} is not in the study; its scenes: {', '.join(self.scenes)}") from None

    @property
    def uncertain_parameters(self) -> tuple[str, ...]:
        """The uncertain (non-constant) parameters in canonical order (the dummy excluded)."""
        return tuple(n for n, s in self.parameters.items() if s["distribution"] != "constant")

    @property
    def constants(self) -> dict[str, float]:
        """The parameters the study fixes at a value of its own."""
        return {n: s["value"] for n, s in self.parameters.items() if s["distribution"] == "constant"}

    def inputs(self, scene_name: str | None = None) -> tuple[str, ...]:
        """The uncertain inputs of a scene: the uncertain parameters, then its uncertain angles."""
        return self.uncertain_parameters + (() if scene_name is None else self.scene(scene_name).angles)

    def design_names(self, scene_name: str | None = None) -> tuple[str, ...]:
        """The design's columns: :meth:`inputs`, then the dummy when enabled."""
        from .attrs import DUMMY

        return self.inputs(scene_name) + ((DUMMY,) if self.dummy_parameter else ())

    def input_spec(self, scene_name: str | None, name: str) -> dict:
        """The distribution of uncertain input ``name`` (a parameter, or an angle of scene ``scene_name``)."""
        if name in ANGLE_ORDER:
            return self.scene(scene_name).angle_spec(name)
        return dict(self.parameters[name])

    def parameter_box(self) -> dict[str, dict]:
        """The uncertain parameters' distributions ``{name: spec}`` (canonical order): the box the study samples."""
        return {name: dict(self.parameters[name]) for name in self.uncertain_parameters}

    def block_size(self, scene_name: str | None = None) -> int:
        """Rows per Sobol' block: D + 2, or 2 D + 2 with second-order indices."""
        D = len(self.design_names(scene_name))
        return 2 * D + 2 if self.second_order else D + 2

    def effective(self, scene_name: str, stage: str = "scene") -> dict:
        """What of the config can change a scene's files at a stage: a change reruns its job, any other does not.

        ``stage``: ``sample`` (samples.nc), ``evaluate`` (the model runs: the sample's options and the
        fidelity's), ``analyse`` (sobol.nc, separation.nc) or ``scene`` (all three, one job). Erosion
        scenes leave out ``wave_speed`` (they have no flow wave); ``rtol`` and ``adaptive.threshold``
        appear only where the full model can run.
        """
        if stage not in ("sample", "evaluate", "analyse", "scene"):
            raise ValueError(f"stage = {stage!r} is not one of ('sample', 'evaluate', 'analyse', 'scene')")
        sc = self.scene(scene_name)
        out: dict = {}
        if stage in ("sample", "evaluate", "scene"):
            out.update(
                scene=_plain(sc.entry),
                parameters=_plain(self.parameters),
                N=self.N,
                seed=self.seed,
                second_order=self.second_order,
                dummy_parameter=self.dummy_parameter,
                interval=self.sobol.interval,
                replicates=self.sobol.R,
                audit_fraction=self.adaptive.audit_fraction,
            )
        if stage in ("evaluate", "scene"):
            out.update(fidelity=self.fidelity, shards=self.shards)
            if sc.wave_speeds is not None:
                out["wave_speed"] = list(sc.wave_speeds)
            if self.fidelity in ("full", "adaptive"):
                out.update(rtol=self.rtol, adaptive_threshold=self.adaptive.threshold)
        if stage in ("analyse", "scene"):
            out.update(
                sobol=_plain({**vars(self.sobol), "target": self.sobol.target and vars(self.sobol.target)}),
                separation={k: _plain(v) for k, v in vars(self.separation).items() if k != "fail"},
                invalid_samples=self.invalid_samples,
            )
        return out


def frozen_mapping(mapping: Mapping) -> Mapping:
    """A read-only view of a (nested) mapping, for the fields of a frozen :class:`Study`."""
    return _frozen(mapping)
