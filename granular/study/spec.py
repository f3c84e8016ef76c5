"""The study as one typed, frozen object: what :func:`resolve_config` returns.

A :class:`Study` holds every option of a resolved config as a typed field, the uncertain inputs in
one canonical order that does not depend on how the study file was written (:data:`~granular.study.PARAMETER_ORDER`,
then a scene's angles, then the dummy), as :class:`~granular.study.Distribution` records,
the scenes as :class:`StudyScene` records built once, and each scene's effective options
(:meth:`Study.effective`): what a change of the config can change in that scene's files. The config
dict lives only at the Snakemake boundary (:meth:`Study.config`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from ..plain_data import plain_data
from .attrs import DUMMY
from .blocks import rows_per_block
from .config import SECTIONS, default_study_text, merge_onto, study_fields
from .outputs import check_outputs
from .records import (
    ANGLE_ORDER,
    AdaptiveOptions,
    Distribution,
    FigureOptions,
    SeparationOptions,
    SobolOptions,
    StudyScene,
)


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
    #: ``all`` or ``partials``: whether samples.nc, ensemble.nc and the shards' files stay (workflow).
    keep: str
    dummy_parameter: bool
    progress_seconds: float
    sobol: SobolOptions
    separation: SeparationOptions
    figures: FigureOptions
    adaptive: AdaptiveOptions
    #: The distribution of every parameter the study sets (constants included), in
    #: :data:`~granular.study.PARAMETER_ORDER`.
    distributions: Mapping[str, Distribution]
    #: The scenes, by name in sorted order.
    scenes: Mapping[str, StudyScene]
    #: The resolved config in canonical order (plain data; :meth:`config` returns a copy).
    resolved: Mapping

    def __eq__(self, other) -> bool:
        return isinstance(other, Study) and self.config() == other.config()

    def replace(self, **changes) -> Study:
        """A study with some options changed, checked again like any config. Sections such as
        ``sobol={"replicates": 2}`` are updated key by key at every depth, as a study file is merged."""
        sections = {k: v for k, v in changes.items() if k in SECTIONS and isinstance(v, Mapping)}
        others = {k: plain_data(v) for k, v in changes.items() if k not in sections}
        return resolve_config({**merge_onto(self.config(), plain_data(sections)), **others})

    def config(self) -> dict:
        """The resolved config as plain data in canonical order (Snakemake's ``config``, provenance)."""
        return plain_data(self.resolved)

    def scene(self, name: str) -> StudyScene:
        """The scene called ``name``; a KeyError names the study's scenes."""
        try:
            return self.scenes[name]
        except KeyError:
            raise KeyError(f"scene {name!r} is not in the study; its scenes: {', '.join(self.scenes)}") from None

    @property
    def parameters(self) -> Mapping[str, Mapping]:
        """Every parameter the study sets as its config entry (read-only), in :data:`PARAMETER_ORDER`."""
        return MappingProxyType({n: MappingProxyType(d.entry()) for n, d in self.distributions.items()})

    @property
    def uncertain_parameters(self) -> tuple[str, ...]:
        """The uncertain (non-constant) parameters in canonical order (the dummy excluded)."""
        return tuple(n for n, d in self.distributions.items() if not d.constant)

    @property
    def constants(self) -> dict[str, float]:
        """The parameters the study fixes at a value of its own."""
        return {n: d.value for n, d in self.distributions.items() if d.constant}

    def inputs(self, scene_name: str | None = None) -> tuple[str, ...]:
        """The uncertain inputs of a scene: the uncertain parameters, then its uncertain angles."""
        return self.uncertain_parameters + (() if scene_name is None else self.scene(scene_name).angles)

    def design_names(self, scene_name: str | None = None) -> tuple[str, ...]:
        """The design's columns: :meth:`inputs`, then the dummy when enabled."""
        return self.inputs(scene_name) + ((DUMMY,) if self.dummy_parameter else ())

    def input_distribution(self, scene_name: str | None, name: str) -> Distribution:
        """The distribution of uncertain input ``name`` (a parameter, or an angle of scene ``scene_name``)."""
        if name in ANGLE_ORDER:
            return self.scene(scene_name).distributions[name]
        return self.distributions[name]

    def input_spec(self, scene_name: str | None, name: str) -> dict:
        """:meth:`input_distribution` as a config entry."""
        return self.input_distribution(scene_name, name).entry()

    def parameter_box(self) -> dict[str, dict]:
        """The uncertain parameters' distributions ``{name: spec}`` (canonical order): the box the study samples."""
        return {name: self.distributions[name].entry() for name in self.uncertain_parameters}

    def block_size(self, scene_name: str | None = None) -> int:
        """Rows per Sobol' block (``granular.study.blocks.rows_per_block``)."""
        return rows_per_block(len(self.design_names(scene_name)), self.second_order)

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
                scene=plain_data(sc.entry),
                parameters=plain_data(self.parameters),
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
                sobol=plain_data({**vars(self.sobol), "target": self.sobol.target and vars(self.sobol.target)}),
                separation={k: plain_data(v) for k, v in vars(self.separation).items() if k != "fail"},
                invalid_samples=self.invalid_samples,
            )
        return out


def resolve_config(config: Mapping | Study) -> Study:
    """Fill defaults into ``config``, check it and return the :class:`Study` it describes.

    Raises ConfigError naming the key for: unknown keys, a value outside its option's rule
    (:data:`~granular.study.OPTIONS`), N not a power of two, more shards than blocks, an unknown
    parameter or distribution, lower >= upper, bad scene angles, a scene without an uncertain input,
    and a parameter box that crosses the model's validity limits (unless ``invalid_samples: drop``).
    Parameters or scenes set to ``null`` (e.g. by a user's config merged onto the default) are
    removed, and so are keys set to ``null`` inside them. The result does not depend on the order in
    which the file lists its keys: parameters in :data:`PARAMETER_ORDER`, scenes by name, every
    entry's keys in one order. A Study passes through unchanged.
    """
    if isinstance(config, Study):
        return config
    study = Study(**study_fields(config))
    check_outputs(study)
    return study


def parameter_box(study: Study | Mapping) -> dict[str, dict]:
    """The uncertain parameters' distributions ``{name: spec}`` of a study (or of a config it resolves
    to), in canonical order: the box the study samples. The accuracy study and the benchmark use the
    same box; map unit-cube points with :func:`granular.study.transform`."""
    return resolve_config(study).parameter_box()


def default_study(path: str | Path | None = None) -> Study:
    """The default study (the package's copy of config/config.yaml), or the study file at ``path``."""
    import yaml

    if path is None:
        return resolve_config(yaml.safe_load(default_study_text()) or {})
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"study file {path} not found")
    return resolve_config(yaml.safe_load(path.read_text()) or {})
