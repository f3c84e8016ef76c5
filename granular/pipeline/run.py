"""A study run in this process, the way ``snakemake -c2`` runs it: ``granular.run_study("my_study.yaml")``.

The same steps as the workflow's rules (:mod:`granular.pipeline.steps`), in the same order and with the same
study: a study file is merged onto the default study key by key, as ``--configfile`` merges it, and a
file that sets no name is named after itself. The files are written (into ``out``, or a temporary
directory that is removed afterwards) and read back, so the datasets returned hold the numbers of a
Snakemake run of the same study, bit for bit.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import xarray as xr
import yaml

from .. import io
from .. import study as st
from ..study import ConfigError, Study
from ..study.config import merge_onto
from ..study.outputs import figure_names
from . import steps

#: The netCDF files of a scene, as the workflow names them.
SCENE_FILES = ("samples", "ensemble", "sobol", "separation")
#: What ``keep: partials`` removes once analysed (or, where the partial results reduce, never writes).
NOT_KEPT = ("samples", "ensemble")


def kept_files(study: Study) -> tuple[str, ...]:
    """The netCDF files (of :data:`SCENE_FILES`) a scene of ``study`` leaves behind: all, or under
    ``keep: partials`` its results alone."""
    return tuple(f for f in SCENE_FILES if study.keep != "partials" or f not in NOT_KEPT)


def load_study(source: str | os.PathLike | Mapping | Study | None = None) -> Study:
    """The study of a study file (YAML), of a dict written like one, or a :class:`Study` as it is.

    A file or dict holds what differs from the default study (``config/config.yaml``, packaged as
    :func:`granular.study.default_study`). A file that sets no ``study`` name is named after the file,
    as the workflow names it; a dict that sets none is refused, there being no file to name it after.
    None: the default study.
    """
    if source is None:
        return st.default_study()
    if isinstance(source, Study):
        return source
    if isinstance(source, Mapping):
        given, files = dict(source), []
    else:
        path = Path(source)
        try:
            given = yaml.safe_load(path.read_text()) or {}
        except OSError as err:
            raise ConfigError(f"study file {path}: {err.strerror}") from None
        if not isinstance(given, Mapping):
            raise ConfigError(f"study file {path}: holds a {type(given).__name__}, not a mapping of study keys")
        files = [str(path)]
    if given and "study" not in given and not files:
        raise ConfigError("study: a study given as a dict must set its name (study: NAME)")
    name = st.unnamed_study_name(given, files)
    cfg = merge_onto(st.default_study().config(), given)
    if name is not None:
        cfg["study"] = name
    return st.resolve_config(cfg)


@dataclass(frozen=True)
class SceneResult:
    """One scene's datasets, as the workflow writes them, and its figures (name -> path) when drawn;
    samples and ensemble are None under ``keep: partials``, which keeps neither file."""

    samples: xr.Dataset | None
    ensemble: xr.Dataset | None
    sobol: xr.Dataset
    separation: xr.Dataset
    figures: Mapping[str, Path] = field(default_factory=dict)

    def __repr__(self) -> str:
        return f"SceneResult({', '.join(SCENE_FILES)}: {self.summary()})"

    def summary(self) -> str:
        """One line: the samples, the outputs with Sobol' indices, the claim's verdict, the figures."""
        n_out, n_par = self.sobol.sizes.get("output", 0), self.sobol.sizes.get("parameter", 0)
        verdict = "claim HOLDS" if st.claim_holds(self.separation) else "claim FAILS"
        drawn = f", {len(self.figures)} figures" if self.figures else ""
        samples = "samples not kept" if self.samples is None else f"{self.samples.sizes.get('sample', 0)} samples"
        return f"{samples}, Sobol' indices of {n_out} outputs x {n_par} inputs, {verdict}{drawn}"


class UnknownScene(KeyError):
    """A scene name the study does not have; its message lists the study's scenes and the nearest one."""

    def __str__(self) -> str:
        # KeyError's own str() quotes its argument as a repr: the sentence is the message here
        return str(self.args[0])


@dataclass(frozen=True, eq=False, repr=False)
class StudyResult(Mapping):
    """A study run in this process: a read-only mapping of scene name -> :class:`SceneResult`
    (``result["erosion"].sobol``, ``"erosion" in result``, ``list(result)``), with the study, the
    verdict lines (verdict.txt), whether the separation claim holds in every scene, and the directory
    the files were kept in (None when they went to a temporary directory, removed on return)."""

    study: Study
    scenes: Mapping[str, SceneResult]
    verdict: tuple[str, ...]
    holds: bool
    directory: Path | None

    def __post_init__(self):
        object.__setattr__(self, "scenes", MappingProxyType(dict(self.scenes)))

    def __getitem__(self, scene: str) -> SceneResult:
        try:
            return self.scenes[scene]
        except (KeyError, TypeError):
            raise UnknownScene(_unknown_scene(scene, list(self.scenes))) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self.scenes)

    def __len__(self) -> int:
        return len(self.scenes)

    def __repr__(self) -> str:
        kept = f"files in {self.directory}" if self.directory is not None else "files not kept"
        n = len(self)
        head = (
            f"StudyResult of study {self.study.name!r} (N = {self.study.N}, {kept}): {n} scene{'s' * (n != 1)},"
            f" each a SceneResult of {', '.join(kept_files(self.study))}"
        )
        rows = [f"  {name!r}: {_scene_label(self.study, name)}, {sc.summary()}" for name, sc in self.scenes.items()]
        return "\n".join([head, *rows, *self.verdict[-1:]])


def _unknown_scene(scene, names: list[str]) -> str:
    near = difflib.get_close_matches(scene, names, n=1) if isinstance(scene, str) else []
    hint = f"; did you mean {near[0]!r}?" if near else ""
    return f"run_study result: no scene {scene!r}; the study's scenes are {', '.join(names)}{hint}"


def _scene_label(study: Study, name: str) -> str:
    scene = study.scenes.get(name)
    return scene.scene.label() if scene is not None else name


def run_study(
    source: str | os.PathLike | Mapping | Study | None = None,
    out: str | os.PathLike | None = None,
    *,
    figures: bool = False,
    overwrite: bool = False,
    log: Callable[[str], None] = print,
) -> StudyResult:
    """Run a study in this process and return its datasets.

    What ``snakemake -c2 --configfile FILE`` writes into ``results/<study>/``, the same numbers bit for
    bit: the same steps as the workflow's rules, in the same order.

    Parameters
    ----------
    source : str, os.PathLike, mapping, Study or None
        A study file (YAML, merged onto the default study and named after the file if it sets no
        ``study``), a dict of the same keys (which must set ``study``), or a
        :class:`granular.study.Study`. None: the default study.
    out : str, os.PathLike or None
        The directory to write the files into, laid out as ``results/<study>/`` (``<scene>/*.nc``,
        ``verdict.txt``, with ``figures=True`` ``<scene>/figures/*``); None writes them to a temporary
        directory, removed afterwards, and keeps only the datasets, loaded into memory.
    figures : bool
        Draw each scene's figures (needs ``out``).
    overwrite : bool
        Replace files already in ``out``; without it a study whose files exist there is refused.
    log : callable
        Called with each step's progress line.

    Returns
    -------
    StudyResult
        The study, each scene's datasets (``result["erosion"].sobol``), the verdict lines and whether
        the claim holds in every scene.

    Raises
    ------
    granular.study.ConfigError
        For a study that is not valid, naming the key, before anything runs.
    FileExistsError
        When ``out`` holds the study's files and ``overwrite`` is false.
    """
    if figures and out is None:
        raise ValueError("run_study: figures=True needs out, the directory the figures are written into")
    study = load_study(source)
    st.check_memory(study, os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    if out is None:
        with tempfile.TemporaryDirectory(prefix=f"granular-{study.name}-") as tmp:
            log(
                f"{study.name}: files go to a temporary directory, removed on return (out= keeps them): names relative to it"
            )
            return _run(study, Path(tmp), figures, _relative_to(tmp, log), keep=False)
    directory = Path(out)
    existing = [p for p in _targets(study, directory) if p.exists()]
    if existing and not overwrite:
        raise FileExistsError(
            f"run_study: {existing[0]} exists ({len(existing)} of the study's files are already in {directory});"
            " pass overwrite=True to replace them, or another out"
        )
    return _run(study, directory, figures, log, keep=True)


def _relative_to(directory: str, log: Callable[[str], None]) -> Callable[[str], None]:
    """``log`` with the paths under ``directory`` written relative to it (the directory is removed on return)."""
    prefix = os.path.join(directory, "")

    def relative(line: str) -> None:
        log(line.replace(prefix, "").replace(directory, "."))

    return relative


def _targets(study: Study, directory: Path) -> list[Path]:
    names = [f"{f}.nc" for f in kept_files(study)]
    return [directory / s / n for s in study.scenes for n in names] + [directory / "verdict.txt"]


def _run(study: Study, directory: Path, figures: bool, log, keep: bool) -> StudyResult:
    fmt, kept = study.figures.format, kept_files(study)
    scenes = {}
    for name in study.scenes:
        where = directory / name
        drawn = {f: str(where / "figures" / f"{f}.{fmt}") for f in figure_names(study)} if figures else {}
        files = steps.SceneFiles(*(str(where / f"{f}.nc") for f in SCENE_FILES), figures=drawn)
        run_scene(study, name, files, where, log)
        datasets = [io.read_netcdf(getattr(files, f)) if f in kept else None for f in SCENE_FILES]
        scenes[name] = SceneResult(*datasets, figures={f: Path(p) for f, p in drawn.items()})
    verdict_path = directory / "verdict.txt"
    holds = steps.verdict([str(directory / s / "separation.nc") for s in study.scenes], str(verdict_path), False, log)
    lines = tuple(verdict_path.read_text().splitlines())
    return StudyResult(study, scenes, lines, holds, directory if keep else None)


def run_scene(
    study: Study, name: str, files: steps.SceneFiles, where: Path, log: Callable[[str], None] = print
) -> list[Path]:
    """One scene as the rules run it: one ``scene`` job, or every ``evaluate_shard`` (its rows of the
    design into ``where/design/``, the model's into ``where/shards/``) and ``summarise_shard`` (their
    partial results into ``where/partials/`` and ``where/separation_partials/``), ``gather`` and ``analyse``.
    Under ``keep: partials``, as in the workflow, no gather where the partial results reduce, and the
    design's and model's files removed once analysed. Returns the shard files left, design then model
    then partial results (none for one shard)."""
    if study.shards == 1:
        steps.scene(study, name, files, log=log)
        return []
    designs = [str(where / "design" / f"{i:03d}.nc") for i in range(study.shards)]
    shards = [str(where / "shards" / f"{i:03d}.nc") for i in range(study.shards)]
    partials = tuple(str(where / "partials" / f"{i:03d}.nc") for i in range(study.shards))
    summaries = tuple(str(where / "separation_partials" / f"{i:03d}.nc") for i in range(study.shards))
    for i, (design, shard) in enumerate(zip(designs, shards, strict=True)):
        steps.evaluate_shard(study, name, i, design, shard, log=log)
        steps.summarise_shard(study, name, i, design, shard, partials[i], summaries[i], log=log)
    if "gather" in st.design.scene_jobs(study):
        steps.gather(study, name, designs, shards, files.samples, files.ensemble, log=log)
    steps.analyse(study, name, dataclasses.replace(files, partials=partials, separation_partials=summaries), log=log)
    if study.keep == "partials":
        for path in (*designs, *shards, files.samples, files.ensemble):
            Path(path).unlink(missing_ok=True)
        return [Path(p) for p in (*partials, *summaries)]
    return [Path(p) for p in (*designs, *shards, *partials, *summaries)]
