"""A sharded study with ``sobol.target``: its rules as functions of files, look by look.

Look k of a scene lives in ``results/<study>/<scene>/looks/<k>/``: :func:`sample` writes the design at
N 2^k (``samples.nc``) and the rows the look runs (``todo.nc``: new blocks, and old ones whose audit
flag changed); one :func:`evaluate_shard` per shard runs the model on its part of ``todo.nc``;
:func:`judge` joins them to the previous look's ensemble, computes the indices and decides
(``record.json``: the looks so far, and a stop reason or none). The workflow's checkpoint reads that
decision and asks for look k + 1 or for :func:`finish`, which writes the scene's files at the N
reached (the numbers of the one-job run, :func:`granular.pipeline.steps.sequential_scene`).
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .. import io
from .. import study as st
from ..study import Study
from ..study.attrs import COUNTERS
from ..study.sequential import look_design, look_result, progress_line
from . import steps

Log = Callable[[str], None]


@dataclass(frozen=True)
class LookFiles:
    """One look's files (see the module docstring)."""

    samples: str
    todo: str
    shards: tuple[str, ...]
    ensemble: str
    sobol: str
    record: str


def optional_path(entry) -> str | None:
    """A rule's input that is one path or none (Snakemake gives a string, or an empty list)."""
    if isinstance(entry, str):
        return entry
    return entry[0] if len(entry) else None


def read_record(path: str) -> dict:
    """A look's ``record.json``: ``started`` (unix time of look 0), the looks so far, ``stop_reason`` (None: go on)."""
    with open(path) as f:
        return json.load(f)


def stopped(path: str) -> bool:
    """True when the look whose record is at ``path`` is the last."""
    return read_record(path)["stop_reason"] is not None


def sample(
    study: Study, scene: str, look: int, before: str | None, samples_path: str, todo_path: str, log: Log = print
):
    """The design at look ``look`` and the rows it runs (``before``: the previous look's samples.nc)."""
    previous = None if before is None else io.read_netcdf(before, variables=["audit"])
    at, samples, rows = look_design(study, scene, look, previous)
    if look == 0:
        rows.attrs["sequential_started"] = time.time()  # the wall-time budget counts from here
    steps.write_samples(at, scene, samples, samples_path)
    steps.write_samples(at, scene, rows, todo_path)
    n_todo = rows.sizes["sample"] // at.block_size(scene)
    log(f"{scene} look {look}: N = {at.N}, {n_todo} of {at.N} blocks to run -> {todo_path}")


def evaluate_shard(
    study: Study, scene: str, look: int, shard: int, todo_path: str, out_path: str, log: Log = print
) -> None:
    """The model on shard ``shard`` of a look's rows to run (whole blocks, in order); adaptive fidelity's
    audit rows built from the config (the look's design is ``design.sample`` at its N), not read back."""
    at = st.look_study(study, look)
    step = at.block_size(scene)
    with io.open_netcdf(todo_path) as lazy:
        n_blocks = lazy.sizes["sample"] // step
    edges = np.linspace(0, n_blocks, study.shards + 1).round().astype(int) * step
    rows = slice(int(edges[shard]), int(edges[shard + 1]))
    part = io.read_netcdf(todo_path, rows={"sample": rows})
    audit = st.audit_sample(at, scene) if at.fidelity == "adaptive" else None
    label = f"{scene} look {look} shard {shard + 1}/{study.shards}: "
    ds = st.evaluate(at, scene, part, audit_samples=audit, progress=log, label=label)
    io.write_netcdf(ds, out_path, provenance=st.provenance(at, scene))
    log(f"{label}{part.sizes['sample']} samples evaluated -> {out_path}")


def judge(study: Study, scene: str, look: int, files: LookFiles, before: LookFiles | None, log: Log = print) -> None:
    """A look's ensemble (the previous one's and its shards'), its indices and the decision."""
    at = st.look_study(study, look)
    samples = io.read_netcdf(files.samples)
    part = _joined_shards([io.read_netcdf(p) for p in files.shards])
    if before is None:
        with io.open_netcdf(files.todo) as todo:
            started = float(todo.attrs["sequential_started"])
        earlier, previous, old = (), None, None
    else:
        kept = read_record(before.record)
        started, earlier = kept["started"], st.Record.from_dict(kept).looks
        previous = io.read_netcdf(before.samples, variables=["audit"])
        old = io.read_netcdf(before.ensemble)
    prev_sobol = io.read_netcdf(before.sobol) if before is not None and "S2" in at.sobol.target.indices else None
    runs = earlier[-1].runs if earlier else 0
    ens, ds, lk, reason = look_result(
        at, scene, samples, part, (previous, old, prev_sobol, runs), lambda: time.time() - started, log
    )
    record = st.Record((*earlier, lk), reason, study.N)
    steps.write_ensemble(at, scene, st.gather([ens], samples.sizes["sample"]), files.ensemble, log)
    io.write_netcdf(ds, files.sobol, provenance=st.provenance(at, scene))
    io.write_json(io.plain_data({"started": started, **record.to_dict()}), files.record)
    log(f"{scene}: {progress_line(lk, at.sobol.target, reason)}")


def finish(study: Study, scene: str, files: LookFiles, out: steps.SceneFiles, log: Log = print) -> None:
    """The scene's files at the N reached: the last look's design, ensemble and indices, then the analysis
    with the record."""
    record = read_record(files.record)
    at = st.look_study(study, len(record["looks"]) - 1)
    shutil.copyfile(files.samples, out.samples)
    shutil.copyfile(files.ensemble, out.ensemble)
    steps.analyse(at, scene, out, log, record=st.Record.from_dict(record), indices=io.read_netcdf(files.sobol))


def _joined_shards(shards: list[xr.Dataset]) -> xr.Dataset:
    """A look's shards along ``sample`` (rows of the design at its N, not 0..n - 1), work counts added."""
    ds = xr.concat(shards, dim="sample", data_vars="all", coords="minimal", compat="override", join="override")
    ds.attrs = dict(shards[0].attrs)
    for k in COUNTERS:
        if k in ds.attrs:
            ds.attrs[k] = int(sum(int(sh.attrs[k]) for sh in shards))
    return ds
