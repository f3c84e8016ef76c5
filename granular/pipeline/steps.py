"""The study's rules as functions of files: read the inputs (:mod:`granular.io`), compute
(:mod:`granular.study`), write the outputs (:mod:`granular.io`). Each workflow script is one call of
one of these; the tests call them the same way.

A scene is one job, :func:`scene`, unless the study shards its model runs (``shards`` > 1): then
:func:`sample`, one :func:`evaluate_shard` per shard, :func:`gather` and :func:`analyse`. Both ways write the same
files with the same numbers. One job per scene because every job pays ~1 s of imports (xarray, numba,
SciPy's QMC, matplotlib) against a fraction of a second of work at the default N.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import xarray as xr

from .. import io
from .. import study as st
from ..study import Study
from ..study.targets import STOP_REASONS

Log = Callable[[str], None]


@dataclass(frozen=True)
class SceneFiles:
    """Where one scene's files go: the netCDF files and the figures (name -> path)."""

    samples: str
    ensemble: str
    sobol: str
    separation: str
    figures: Mapping[str, str] = field(default_factory=dict)
    #: the shards' partial results: the Sobol' sums (partials/NNN.nc) and the separation summaries
    #: (separation_partials/NNN.nc), in shard order; analyse computes from them where they reduce
    partials: tuple[str, ...] = ()
    separation_partials: tuple[str, ...] = ()


def sample(study: Study, scene: str, out_path: str, log: Log = print) -> xr.Dataset:
    """The Sobol' design of one scene (config -> samples.nc); returns it."""
    ds = st.sample(study, scene)
    write_samples(study, scene, ds, out_path)
    log(f"{scene}: {ds.sizes['sample']} samples ({study.N} blocks of {ds.attrs['block_size']}) -> {out_path}")
    return ds


def write_samples(study: Study, scene: str, ds: xr.Dataset, path: str) -> None:
    """A design (samples.nc, or rows of it) named for its scene, with the study's provenance."""
    ds.attrs["scene_name"] = scene
    io.write_netcdf(ds, path, provenance=st.provenance(study, scene))


def evaluate_shard(study: Study, scene: str, shard: int, design_path: str, out_path: str, log: Log = print) -> None:
    """One shard of a scene: its rows of the design, built here from the config (-> design/NNN.nc), and
    the model over them (-> shards/NNN.nc). The shard builds its own rows, so no job writes the whole
    design before the model runs: :func:`gather` joins the shards' rows into samples.nc, chunk by chunk."""
    samples = st.sample(study, scene, blocks=st.shard_blocks(study, shard))
    write_samples(study, scene, samples, design_path)
    audit = st.audit_sample(study, scene) if study.fidelity == "adaptive" else None
    ds = _evaluate(study, scene, shard, samples, log, rows=st.shard_slice(study, shard, scene), audit_samples=audit)
    io.write_netcdf(ds, out_path, provenance=st.provenance(study, scene))
    log(f"{scene} shard {shard + 1}/{study.shards} -> {design_path}, {out_path}")


def summarise_shard(
    study: Study,
    scene: str,
    shard: int,
    design_path: str,
    shard_path: str,
    partials_path: str,
    separation_path: str,
    log: Log = print,
) -> None:
    """A shard's partial results from its rows of the design and its model runs: the Sobol' sums
    (-> partials/NNN.nc) and the separation summary (-> separation_partials/NNN.nc), from which
    :func:`analyse` computes without the whole ensemble. A job of its own, so a change of the
    ``sobol:`` or ``separation:`` options reruns it and not the model."""
    samples = io.read_netcdf(design_path, variables=list(study.inputs(scene)))
    with io.open_netcdf(shard_path) as lazy:
        wanted = [*st.sobol_variables(study, scene), *st.separation_variables(study, scene, lazy.data_vars)]
        ens = lazy[list(dict.fromkeys(wanted))].load()
    provenance = st.provenance(study, scene)
    io.write_netcdf(st.shard_partials(study, scene, ens, shard), partials_path, provenance=provenance)
    io.write_netcdf(st.shard_separation(study, scene, samples, ens, shard), separation_path, provenance=provenance)
    log(f"{scene} shard {shard + 1}/{study.shards}: partial results -> {partials_path}, {separation_path}")


def gather(
    study: Study,
    scene: str,
    design_paths: list[str],
    shard_paths: list[str],
    samples_path: str,
    ensemble_path: str,
    log: Log = print,
) -> None:
    """The shards of one scene into its design and its ensemble (design/*.nc -> samples.nc,
    shards/*.nc -> ensemble.nc).

    The shards' compressed chunks are copied as they are (:func:`granular.io.concat_netcdf`): the job
    neither decompresses nor compresses nor holds either file. Shards whose chunks cannot tile the
    whole (unequal shards) are concatenated in memory instead, one variable read at a time.
    """
    provenance = st.provenance(study, scene)
    n_samples = study.N * study.block_size(scene)
    # one join after the other, each with only its own files open: the peak is the larger join's
    _join_design(study, scene, design_paths, samples_path, n_samples, provenance)
    if not _join_ensemble(study, scene, shard_paths, ensemble_path, n_samples, provenance, log):
        return
    n_bad = int((~io.read_netcdf(ensemble_path, variables=["valid"])["valid"].values).sum())
    log(
        f"{scene}: gathered {len(shard_paths)} shards, {n_samples} samples, {n_bad} invalid -> {samples_path}, {ensemble_path}"
    )


def _join_design(study: Study, scene: str, paths: list[str], out_path: str, n_samples: int, provenance) -> None:
    """The shards' rows of the design into samples.nc: chunks copied, else concatenated in memory."""
    with contextlib.ExitStack() as stack:
        designs = [stack.enter_context(io.open_netcdf(p)) for p in paths]
        st.check_cover(designs, n_samples)
        if io.concat_netcdf(paths, out_path, dict(designs[0].attrs), provenance) is None:
            design = xr.concat(designs, "sample", data_vars="all", coords="minimal", compat="override", join="override")
            design.attrs = io.whole_attrs(designs[0].attrs)
            write_samples(study, scene, design.load(), out_path)


def _join_ensemble(study, scene, paths, out_path, n_samples: int, provenance, log: Log) -> bool:
    """The shards' model runs into ensemble.nc; True when their chunks were copied (else the in-memory
    concatenation was written, and logged)."""
    with contextlib.ExitStack() as stack:
        shards = [stack.enter_context(io.open_netcdf(p)) for p in paths]
        attrs = st.gathered_attrs(shards, n_samples)
        attrs.pop("shard", None)
        if io.concat_netcdf(paths, out_path, attrs, provenance) is not None:
            return True
        # opened lazily: the concatenation reads each variable once, so the job holds the ensemble
        # once rather than the shards and their concatenation
        ensemble = st.gather(shards, n_samples).load()
        ensemble.attrs = io.whole_attrs(ensemble.attrs)
        write_ensemble(study, scene, ensemble, out_path, log)
        return False


def analyse(
    study: Study,
    scene: str,
    files: SceneFiles,
    log: Log = print,
    record: st.Record | None = None,
    indices: xr.Dataset | None = None,
) -> None:
    """Everything after the ensemble: Sobol' indices (sobol.nc), the separation check (separation.nc)
    and the figures, from the files: each stage reads only what it needs, so the job holds one stage's
    data at a time (at N = 2^19 with S2 about 1.4 GB, the largest job of a sharded scene). With ``record``
    (of a sequential run, ``sobol.target``), sobol.nc also records its looks and the verdict its accuracy;
    ``indices``: that run's last look's Sobol' indices, computed on this ensemble already."""
    t0 = time.perf_counter()

    def progress(line):
        log(f"{scene}: {line}, {time.perf_counter() - t0:.1f} s")

    if bool(files.separation_partials) and indices is None and st.partials_reduce(study):
        ds = st.partial_indices(study, scene, [io.read_netcdf(p) for p in files.partials], progress=progress)
        sep = st.separation_from_partials(study, scene, (io.read_netcdf(p) for p in files.separation_partials))
        _write_analysed(study, scene, files, ds, sep, record, log, t0)
    else:
        _analyse_ensemble(study, scene, files, log, record, indices, t0, progress)
    if files.figures:
        _figures(files, log)


def _analyse_ensemble(study, scene, files: SceneFiles, log: Log, record, indices, t0, progress) -> None:
    """:func:`analyse` from samples.nc and ensemble.nc: each stage reads only what it needs."""
    for_sobol = [] if indices is not None else st.sobol_variables(study, scene)
    # the ensemble's sample coordinate is not used: the design's (read with the inputs) labels the rows
    with io.open_netcdf(files.ensemble, drop=["sample"]) as lazy:
        wanted = st.separation_variables(study, scene, lazy.data_vars)
        # one read of what both stages use (t_wave, t_flow, valid, status): each variable decompressed once
        ens = lazy[list(dict.fromkeys([*for_sobol, *wanted]))].load()
    ds = st.sobol_indices(study, scene, ens[for_sobol], progress=progress) if indices is None else indices
    ens = ens[wanted]  # the Sobol'-only outputs go before the design's inputs come in
    inputs = io.read_netcdf(files.samples, variables=list(study.inputs(scene)), index=False)
    sep = st.separation(study, scene, inputs, ens)
    del inputs, ens
    _write_analysed(study, scene, files, ds, sep, record, log, t0)


def _write_analysed(study, scene, files: SceneFiles, ds, sep, record, log: Log, t0) -> None:
    """sobol.nc and separation.nc, with a sequential run's ``record`` of its looks."""
    if record is not None:
        ds = ds.merge(st.looks_dataset(record, study.sobol.target), combine_attrs="no_conflicts")
        sep.attrs["verdict"] += "; " + st.accuracy_text(record, study.sobol.target)
        sep.attrs.update(target_reached=int(record.stop_reason == "target"), target_shortfall="")
        if record.stop_reason != "target":
            sep.attrs["target_shortfall"] = _shortfall(scene, record, study.sobol.target)
    io.write_netcdf(ds, files.sobol, provenance=st.provenance(study, scene))
    log(f"{scene}: Sobol' indices in {time.perf_counter() - t0:.2f} s, dropped blocks {ds.attrs['n_blocks_dropped']}")
    io.write_netcdf(sep, files.separation, provenance=st.provenance(study, scene))
    log(st.verdict(sep))


def scene(study: Study, scene: str, files: SceneFiles, log: Log = print) -> None:
    """One scene in one job: the design, the model over all of it, the ensemble, then :func:`analyse`.
    With ``sobol.target``, the design and the model runs grow until the target (:func:`sequential_scene`)."""
    if study.sobol.target is not None:
        sequential_scene(study, scene, files, log)
        return
    samples = sample(study, scene, files.samples, log)
    ds = st.gather([_evaluate(study, scene, 0, samples, log)], samples.sizes["sample"])
    write_ensemble(study, scene, ds, files.ensemble, log)
    del samples, ds
    analyse(study, scene, files, log)


def sequential_scene(study: Study, scene: str, files: SceneFiles, log: Log = print) -> None:
    """One scene to ``sobol.target`` in one job: the looks in memory, then the files at the N reached
    (the numbers of a fixed-N run at that N) and :func:`analyse` with the run's record."""
    run = st.sequential_scene(study, scene, log)
    at_N = run.study  # the study at the N reached: its files say so
    write_samples(at_N, scene, run.samples, files.samples)
    write_ensemble(at_N, scene, st.gather([run.ensemble], run.samples.sizes["sample"]), files.ensemble, log)
    analyse(at_N, scene, files, log, record=run.record, indices=run.sobol)


def _shortfall(scene: str, record: st.Record, target: st.Target) -> str:
    """What the run's last line says of a scene whose budget ended it short of ``sobol.target``."""
    last = record.looks[-1]
    return (
        f"{scene} stopped at N = {last.N} with half-width {last.halfwidth:.3g} > {target.halfwidth:g}"
        f" ({STOP_REASONS[record.stop_reason]})"
    )


def verdict(separation_paths: list[str], out_path: str, fail: bool, log: Log = print) -> bool:
    """The one-line verdict of every scene (verdict.txt) and a summary line, which also says where a
    budget ended a scene short of ``sobol.target``; raises SystemExit if ``fail`` and the claim fails."""
    datasets = [io.read_netcdf(p, variables=["claim_holds"]) for p in separation_paths]  # and the attributes
    lines = [st.verdict(ds) for ds in datasets]
    holds = all(st.claim_holds(ds) for ds in datasets)
    summary = f"separation claim {'holds in every scene' if holds else 'FAILS in some scene'}"
    if not holds:
        failed = [ds.attrs.get("scene_name", "?") for ds in datasets if not st.claim_holds(ds)]
        summary += f" ({', '.join(failed)}; holds in {len(datasets) - len(failed)} of {len(datasets)})"
    short = [ds.attrs["target_shortfall"] for ds in datasets if ds.attrs.get("target_reached", 1) == 0]
    if short:
        summary += f"; sobol.target NOT reached in {len(short)} of {len(datasets)} scenes: {'; '.join(short)}"
    for line in [*lines, summary]:
        log(line)
    if fail and not holds:
        raise SystemExit(f"{summary} and separation.fail is true; see {', '.join(separation_paths)}")
    io.write_text("\n".join([*lines, summary]) + "\n", out_path)
    return holds


def _evaluate(study: Study, scene: str, shard: int, samples: xr.Dataset, log: Log, rows=None, audit_samples=None):
    """The model over shard ``shard``: ``samples`` the whole design, or (``rows`` given) the shard's rows
    alone with ``audit_samples`` the design's audit rows (adaptive fidelity)."""
    if rows is None:
        rows = st.shard_slice(study, shard, scene)
        part, audit_samples = samples.isel(sample=rows), samples
    else:
        part = samples
    label = f"{scene} shard {shard + 1}/{study.shards}: "
    # the audit is decided on the whole design, so every shard takes the same decision
    ds = st.evaluate(study, scene, part, audit_samples=audit_samples, progress=log, label=label)
    ds.attrs["shard"] = shard
    log(f"{label}{part.sizes['sample']} samples (rows {rows.start}..{rows.stop - 1}) evaluated")
    return ds


def write_ensemble(study: Study, scene: str, ds: xr.Dataset, path: str, log: Log) -> None:
    ds.attrs.pop("shard", None)
    io.write_netcdf(ds, path, provenance=st.provenance(study, scene))
    n_bad = int((~ds["valid"].values.astype(bool)).sum())
    log(f"{scene}: gathered {ds.attrs['shards']} shards, {ds.sizes['sample']} samples, {n_bad} invalid -> {path}")


def _figures(files: SceneFiles, log: Log) -> None:
    """The scene's figures, drawn from its files as a reader would open them."""
    from .. import plotting  # matplotlib only in the jobs that draw
    from ..plotting.style import target_attrs, young_garbage_only

    sobol, sep = (io.read_netcdf(p) for p in (files.sobol, files.separation))
    sep = sep.assign_attrs(target_attrs(sobol))  # a run to a target: its end in every footer
    draw = {
        "indices": lambda: plotting.sobol_indices(sobol),
        "convergence": lambda: plotting.convergence(sobol),
        "second_order": lambda: plotting.second_order(sobol),
        "ratio_distribution": lambda: plotting.ratio_distribution(sep),
        "worst_ratio": lambda: plotting.worst_ratio(sep),
        "ratio_angle": lambda: plotting.ratio_against_angle(sep),
        "failure_region": lambda: plotting.failure_region(sep),
    }
    with young_garbage_only():
        for name, path in files.figures.items():  # the rule names the figures it wants (second_order only with S2)
            io.write_figure(draw[name](), path)
            log(f"{name} -> {path}")
