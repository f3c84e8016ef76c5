"""Accuracy on demand (``sobol.target``): double N until the requested Sobol' indices are known to the
half-width asked for, or the budget is spent.

Each look k has N_k = N_0 2^k base rows in R replicates. Replicate r's rows at N_k are the first
N_k / R points of its scrambled Sobol' sequence, so the design at N_{k-1} is a subset of the design at
N_k (:func:`old_blocks`) and a look runs the model on the new blocks only (:func:`new_blocks`): the
design at the N reached is exactly the fixed-N design at that N, and so are its indices.

Stopping. A look *meets* the target when every judged index (:func:`judged_halfwidths`) has a
half-width at or below it. Stopping at the first such look biases coverage (optional stopping): with
R = 4 the half-width has 3 degrees of freedom, and a look whose replicates happen to agree closely
both stops and reports an interval too narrow for its error. The correction (``correction: true``):
the previous look, halved (the RQMC rate N^-1 of a doubling), must meet the target too, so one
look's luck does not decide alone. Its price and effect are measured in docs/howto/accuracy_on_demand.md.

:func:`sequential_indices` runs the loop on any function of the unit cube (tested on Ishigami and
Sobol' G); :func:`sequential_scene` runs a study's scene, with adaptive fidelity's audit decided at
every look as a fixed-N run at that N decides it.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .attrs import DUMMY, transformed
from .blocks import block_rows, rows_per_block
from .design import sample, samples_from_unit, unit_design
from .evaluation import evaluate as evaluate_samples
from .outputs import scene_outputs, target_outputs
from .records import Target
from .sobol import indices_dataset, sobol_indices, sobol_variables
from .spec import Study
from .targets import STOP_REASONS, check_target


@dataclass(frozen=True)
class Look:
    """One look of a sequential run: the design at ``N`` base rows and what it showed."""

    N: int
    #: model runs so far (rows evaluated, wave speeds counted once)
    runs: int
    #: wall time so far
    seconds: float
    #: the largest half-width of a judged index (0 when none is judged)
    halfwidth: float
    #: every judged index at or below the target at this look
    reached: bool
    #: ... and the stopping rule agrees (with the correction: the previous look, halved, as well)
    met: bool


@dataclass(frozen=True)
class Sequential:
    """A sequential run's result: the indices at the N reached (as :func:`indices_dataset`) and its looks."""

    indices: xr.Dataset
    looks: tuple[Look, ...]
    stop_reason: str

    @property
    def N(self) -> int:
        """The N of the last look."""
        return self.looks[-1].N

    @property
    def runs(self) -> int:
        """The model runs of every look so far."""
        return self.looks[-1].runs

    @property
    def seconds(self) -> float:
        """The wall time of every look so far [s]."""
        return self.looks[-1].seconds


def new_blocks(N_prev: int, N: int, R: int) -> np.ndarray:
    """Base rows of the design at ``N`` that the design at ``N_prev`` lacks (all of them for N_prev = 0).

    Replicate r holds base rows r N/R .. (r + 1) N/R - 1; its first N_prev / R rows are the
    replicate's rows at N_prev (the same points of its scrambled sequence).
    """
    n, n_prev = N // R, N_prev // R
    return (np.arange(R)[:, None] * n + np.arange(n_prev, n)[None, :]).ravel()


def old_blocks(N_prev: int, N: int, R: int) -> np.ndarray:
    """Where the base rows of the design at ``N_prev`` sit in the design at ``N``, in their order."""
    return (np.arange(R)[:, None] * (N // R) + np.arange(N_prev // R)[None, :]).ravel()


def judged_halfwidths(ds: xr.Dataset, kinds, outputs) -> tuple[np.ndarray, np.ndarray]:
    """The half-widths of the indices a target judges, flattened, and which of them are judged.

    Judged: the requested ``kinds`` (S1, ST, S2) of the ``outputs``, every real parameter (not the
    dummy), whose upper confidence bound lies above the noise (the dummy's floor and the round-off
    floor, :func:`granular.study.sobol.indices_dataset`): an index known to sit within the noise
    is known as well as the design can know it. A wide interval at a small N reaches above the noise,
    so it is judged.
    """
    hw, judged = [], []
    for k in kinds:
        # numpy on the arrays, not xarray arithmetic: a search over many designs judges thousands of looks
        conf = ds[f"{k}_conf"]
        dims = conf.dims
        idx = ds[k].transpose(*dims).values
        upper = np.where(_not_dummy(ds, dims), idx + conf.values, np.nan)
        floor = np.maximum(_on(ds[f"noise_floor_{k}"], dims), _on(ds[f"roundoff_floor_{k}"], dims))
        at = _positions(ds, outputs)
        axis = dims.index("output")
        good = (upper > floor) & ~np.isnan(conf.values)
        hw.append(np.take(conf.values, at, axis=axis).ravel())
        judged.append(np.take(good, at, axis=axis).ravel())
    return np.concatenate(hw), np.concatenate(judged)


def _positions(ds: xr.Dataset, outputs) -> np.ndarray:
    """Where ``outputs`` sit on ``ds``'s output dim (KeyError for one it lacks)."""
    at = ds.indexes["output"].get_indexer(list(outputs))
    if (at < 0).any():
        missing = [o for o, i in zip(outputs, at, strict=True) if i < 0]
        raise KeyError(f"{missing} not among the outputs {list(ds['output'].values)}")
    return at


def _not_dummy(ds: xr.Dataset, dims) -> np.ndarray:
    """True on the real parameters (``parameter`` and ``parameter_2`` not the dummy), shaped to broadcast on ``dims``."""
    real = np.ones((1,) * len(dims), dtype=bool)
    for i, d in enumerate(dims):
        if d in ("parameter", "parameter_2"):
            shape = [1] * len(dims)
            shape[i] = -1
            real = real & (ds[d].values != DUMMY).reshape(shape)
    return real


def _on(da: xr.DataArray, dims) -> np.ndarray:
    """``da``'s values with its dims in the order of ``dims`` and a length-1 axis for each dim it lacks."""
    present = [d for d in dims if d in da.dims]
    return np.expand_dims(da.transpose(*present).values, [i for i, d in enumerate(dims) if d not in da.dims])


def _largest(hw: np.ndarray, judged: np.ndarray) -> float:
    return float(hw[judged].max()) if judged.any() else 0.0


def prefix_halfwidths(ds: xr.Dataset, prev: xr.Dataset | None, kinds, outputs) -> np.ndarray | None:
    """The half-widths of :func:`judged_halfwidths` on the design at N / 2 (the previous look), aligned
    element by element: S1 and ST from ``ds``'s own convergence record (its N / 2 prefix is that
    design), S2 from the previous look's dataset (None at the first look when S2 is judged)."""
    N = int(ds["n_base"].values[-1])
    half = ds.sel(n_base=N // 2)
    out = []
    for k in kinds:
        if k == "S2":
            if prev is None:
                return None
            out.append(prev["S2_conf"].sel(output=list(outputs)).transpose(*ds["S2_conf"].dims).values.ravel())
        else:
            conf = half[f"{k}_conf_convergence"].sel(output=list(outputs))
            out.append(conf.transpose(*ds[f"{k}_conf"].dims).values.ravel())
    return np.concatenate(out)


def judge(ds: xr.Dataset, prev: xr.Dataset | None, target: Target, outputs) -> tuple[float, bool, bool]:
    """(largest judged half-width, the target reached at this look, the stopping rule met)."""
    hw, judged = judged_halfwidths(ds, target.indices, outputs)
    largest = _largest(hw, judged)
    reached = largest <= target.halfwidth
    if not (reached and target.correction):
        return largest, reached, reached
    before = prefix_halfwidths(ds, prev, target.indices, outputs)
    # the previous look's half-widths, halved, on this look's judged indices
    met = before is not None and _largest(before / 2, judged & np.isfinite(before)) <= target.halfwidth
    return largest, reached, bool(met)


def stop_reason(look: Look, target: Target, elapsed: float) -> str | None:
    """Why to stop after ``look`` (a key of :data:`STOP_REASONS`), or None to double N.

    The next doubling runs as many rows as every look so far, so it takes about ``elapsed`` again.
    """
    if look.met:
        return "target"
    if 2 * look.N > target.N_max:
        return "N_max"
    if target.wall_seconds is not None and 2 * elapsed > target.wall_seconds:
        return "wall"
    return None


def extend(old: np.ndarray | None, new: np.ndarray, N_prev: int, N: int, R: int) -> np.ndarray:
    """Per-block values (N_prev, ...) and those of the new blocks into the design at N, (N, ...)."""
    new = np.asarray(new)
    out = np.empty((N, *new.shape[1:]), dtype=new.dtype)
    if old is not None:
        out[old_blocks(N_prev, N, R)] = old
    out[new_blocks(N_prev, N, R)] = new
    return out


def until_stopped(looks: Iterator[tuple[object, Look, str | None]], target: Target, log=None):
    """The one loop of a sequential run: take looks (N doubling from one to the next) until one gives a
    reason to stop. ``looks`` yields ``(result, look, stop reason or None)``; returns the last look's
    result, every look and the reason. ``log`` gets a :func:`progress_line` per look."""
    seen: list[Look] = []
    for result, look, reason in looks:
        seen.append(look)
        if log is not None:
            log(progress_line(look, target, reason))
        if reason is not None:
            return result, tuple(seen), reason
    raise ValueError("the looks ended before a stop reason")


def sequential_indices(
    evaluate: Callable[[np.ndarray], Mapping[str, np.ndarray]],
    names: list[str],
    N0: int,
    target: Target,
    *,
    replicates: int = 4,
    seed: int = 0,
    confidence_level: float = 0.95,
    second_order: bool = False,
    output_rtol: float | None = None,
    log: Callable[[str], None] | None = None,
) -> Sequential:
    """Sobol' indices of ``evaluate`` to the half-width ``target.halfwidth``, doubling N from ``N0``.

    ``evaluate(U)`` takes unit-cube rows (n, D) of whole Saltelli blocks (SALib's block order, the
    columns ``names``, a ``"dummy"`` the model ignores) and returns ``{output: (n,) values}``. Every
    output is analysed; ``target.outputs`` other than ``("all",)`` names those judged.
    """
    check_target(dataclasses.replace(target, outputs=("all",)), N0, second_order=second_order)  # before any run
    design = dict(second_order=second_order, seed=seed, replicates=replicates)
    indices = dict(confidence_level=confidence_level, output_rtol=output_rtol)
    looks = _function_looks(evaluate, names, N0, target, design, indices)
    return Sequential(*until_stopped(looks, target, log))


def _function_looks(evaluate, names, N0, target, design, indices) -> Iterator[tuple[xr.Dataset, Look, str | None]]:
    """The looks of :func:`sequential_indices`: each the indices at N = N0 2^k, the model run on the new blocks."""
    D, R, second_order = len(names), design["replicates"], design["second_order"]
    step = rows_per_block(D, second_order)
    t0 = time.perf_counter()
    Y: dict[str, np.ndarray] = {}
    N_prev, prev, runs = 0, None, 0
    for look_number in itertools.count():
        N = N0 * 2**look_number
        U = unit_design(names, N, **design).reshape(N, step, D)
        out = evaluate(U[new_blocks(N_prev, N, R)].reshape(-1, D))
        if N_prev == 0:
            check_target(target, N0, second_order=second_order, outputs=tuple(out))
        runs += (N - N_prev) * step
        Y = {k: extend(Y.get(k), np.asarray(v, dtype=float).reshape(-1, step), N_prev, N, R) for k, v in out.items()}
        flat = {k: y.ravel() for k, y in Y.items()}
        ds = indices_dataset(flat, names, N, second_order=second_order, interval="replicates", replicates=R, **indices)
        judged = list(Y) if "all" in target.outputs else list(target.outputs)
        look = _look(ds, prev, target, judged, N, runs, time.perf_counter() - t0)
        yield ds, look, stop_reason(look, target, look.seconds)
        N_prev, prev = N, ds


def _look(ds, prev, target, outputs, N, runs, seconds) -> Look:
    largest, reached, met = judge(ds, prev, target, outputs)
    return Look(N, runs, seconds, largest, reached, met)


def progress_line(look: Look, target: Target, reason: str | None) -> str:
    """A log line per look: N, runs, the largest half-width against the target, and what comes next."""
    state = "reached" if look.reached else "not reached"
    if look.reached and not look.met:
        state += ", the previous look (halved) not yet"
    then = f"stop: {STOP_REASONS[reason]}" if reason else f"doubling to N = {2 * look.N}"
    return (
        f"N = {look.N}: largest half-width {look.halfwidth:.3g} (target {target.halfwidth:g}, {state}),"
        f" {look.runs} model runs, {look.seconds:.1f} s; {then}"
    )


def scene_function(study: Study, scene_name: str) -> tuple[list[str], Callable[[np.ndarray], dict]]:
    """A scene's analysed outputs as a function of the unit cube: ``(names, evaluate)`` for
    :func:`sequential_indices` (inputs mapped as the study maps them; one wave speed; no audit)."""
    names = list(study.design_names(scene_name))
    sc = study.scene(scene_name)
    if sc.wave_speeds is not None and len(sc.wave_speeds) > 1:
        raise ValueError(f"scene {scene_name}: scene_function needs one wave speed, the study has {sc.wave_speeds}")
    outputs = scene_outputs(sc.scene, study.fidelity, study.sobol.transform, study.sobol.outputs)

    def evaluate(U: np.ndarray) -> dict:
        ens = evaluate_samples(study, scene_name, samples_from_unit(study, scene_name, U))
        if "wave_speed" in ens.dims:
            ens = ens.isel(wave_speed=0)
        values = {}
        for o in outputs:
            y = o.values(ens).values
            if study.sobol.transform == "log10":
                y = np.log10(y)
            values[transformed(o.name, study.sobol.transform)] = y
        return values

    return names, evaluate


@dataclass(frozen=True)
class Record:
    """What a sequential scene's files keep of its run: its looks, why it stopped, the N it started from."""

    looks: tuple[Look, ...]
    #: A key of STOP_REASONS; None in a sharded look's record when another look follows.
    stop_reason: str | None
    N_start: int

    def to_dict(self) -> dict:
        """The record as plain data (``looks/k/record.json``)."""
        return {"looks": [vars(lk) for lk in self.looks], "stop_reason": self.stop_reason, "N_start": self.N_start}

    @classmethod
    def from_dict(cls, d: Mapping) -> Record:
        """The record that :meth:`to_dict` wrote."""
        return cls(tuple(Look(**lk) for lk in d["looks"]), d["stop_reason"], int(d["N_start"]))


@dataclass(frozen=True)
class SequentialScene:
    """A study scene run to its target: the study at the N reached, its design, ensemble, indices and record."""

    study: Study
    samples: xr.Dataset
    ensemble: xr.Dataset
    sobol: xr.Dataset
    record: Record


def look_study(study: Study, look: int) -> Study:
    """The study at look ``look``: N = study.N 2^look (the rest unchanged)."""
    return study.replace(N=study.N * 2**look)


def blocks_to_run(study: Study, scene_name: str, samples: xr.Dataset, before: xr.Dataset | None) -> np.ndarray:
    """The base rows of ``samples`` (the design at study.N) a look runs the model on: all at the first
    look (``before`` None), else the new ones and any old one whose audit flag the larger design changes
    (adaptive fidelity's audit is drawn per N; ``before`` is the previous look's design)."""
    N, R, step = study.N, study.sobol.R, study.block_size(scene_name)
    if before is None:
        return np.arange(N)
    if study.fidelity != "adaptive":  # only adaptive fidelity reads the audit flags
        return new_blocks(before.sizes["sample"] // step, N, R)
    N_prev = before.sizes["sample"] // step
    at = old_blocks(N_prev, N, R)
    changed = samples["audit"].values.reshape(N, step)[at, 0] != before["audit"].values.reshape(N_prev, step)[:, 0]
    return np.sort(np.concatenate([new_blocks(N_prev, N, R), at[changed]]))


def join_ensemble(
    study: Study, scene_name: str, samples: xr.Dataset, before: xr.Dataset, old: xr.Dataset, part: xr.Dataset
) -> xr.Dataset | None:
    """The ensemble of ``samples`` (the design at study.N): the previous look's (``old``, on the design
    ``before``) where it still holds, and ``part``, the model on :func:`blocks_to_run` (its ``sample``
    coordinate the rows of ``samples``). None when the audit's verdict (escalation to the full model
    everywhere) differs between the two: then every block must run again."""
    # one flag per wave speed; a list in memory, an array once read back from a file
    if not np.array_equal(
        np.atleast_1d(part.attrs.get("escalated", -1)), np.atleast_1d(old.attrs.get("escalated", -1))
    ):
        return None
    step = study.block_size(scene_name)
    N, N_prev, R = study.N, before.sizes["sample"] // step, study.sobol.R
    at = old_blocks(N_prev, N, R)
    ran = np.unique(part["sample"].values // step)
    keep = ~np.isin(at, ran)
    kept = old.isel(sample=block_rows(np.flatnonzero(keep), step))
    joined = xr.concat(
        [kept, part], dim="sample", data_vars="all", coords="minimal", compat="override", join="override"
    )
    # rows in the order of the design at N: kept old blocks at their new places, then the evaluated ones
    where = np.concatenate([block_rows(at[keep], step), part["sample"].values])
    ens = joined.isel(sample=np.argsort(where, kind="stable"))
    ens = ens.assign_coords(sample=samples["sample"].values)
    ens["sample"].attrs.update(samples["sample"].attrs)
    ens.attrs = dict(part.attrs)
    for k in set(part.attrs) & set(old.attrs):
        if k.startswith("n_eval_"):  # the full model's work: what this look ran plus what it kept
            ens.attrs[k] = int(part.attrs[k]) + int(old.attrs[k])
    return ens


def look_ensemble(
    study: Study,
    scene_name: str,
    samples: xr.Dataset,
    before: xr.Dataset | None,
    old: xr.Dataset | None,
    part: xr.Dataset,
    log: Callable[[str], None],
) -> tuple[xr.Dataset, int]:
    """A look's ensemble and the rows run again for it: ``part`` (the model on :func:`blocks_to_run`)
    joined to the previous look's ensemble ``old`` on its design ``before`` (None at the first look),
    or, when the audit's verdict changed (:func:`join_ensemble` gives None), the model on every block."""
    ens = part if old is None else join_ensemble(study, scene_name, samples, before, old, part)
    if ens is not None:
        return ens, 0
    log(f"{scene_name}: the audit's verdict changed at N = {study.N}; the model runs again on every block")
    return evaluate_samples(study, scene_name, samples, progress=log, label=f"{scene_name}: "), samples.sizes["sample"]


def judge_look(
    study: Study, scene_name: str, ensemble: xr.Dataset, prev: xr.Dataset | None, runs: int, seconds: float
) -> tuple[xr.Dataset, Look, str | None]:
    """The indices of a look's ensemble, the look, and why to stop (None: double N). ``prev``: the
    previous look's indices (read only when the target judges S2)."""
    target = study.sobol.target
    scene = study.scene(scene_name).scene
    outputs = [transformed(o.name, study.sobol.transform) for o in target_outputs(study, scene)]
    ds = sobol_indices(study, scene_name, ensemble[sobol_variables(study, scene_name)])
    look = _look(ds, prev, target, outputs, study.N, runs, seconds)
    return ds, look, stop_reason(look, target, seconds)


def look_design(study: Study, scene_name: str, look: int, before: xr.Dataset | None):
    """Look ``look`` of a scene: the study at its N (:func:`look_study`), its design, and the design's
    rows the look runs the model on (:func:`blocks_to_run`; ``before``: the previous look's design)."""
    at_N = look_study(study, look)
    samples = sample(at_N, scene_name)
    todo = blocks_to_run(at_N, scene_name, samples, before)
    return at_N, samples, samples.isel(sample=block_rows(todo, at_N.block_size(scene_name)))


def look_result(
    at_N: Study,
    scene_name: str,
    samples: xr.Dataset,
    part: xr.Dataset,
    earlier: tuple[xr.Dataset | None, xr.Dataset | None, xr.Dataset | None, int],
    elapsed: Callable[[], float],
    log: Callable[[str], None],
) -> tuple[xr.Dataset, xr.Dataset, Look, str | None]:
    """A look's ensemble (:func:`look_ensemble`), its indices, the look and why to stop (:func:`judge_look`).
    ``part``: the model on the look's rows; ``earlier``: the previous look's design, ensemble and indices
    (None at the first look) and the model runs so far; ``elapsed()``: the run's wall time so far."""
    before, old, prev, runs = earlier
    ens, again = look_ensemble(at_N, scene_name, samples, before, old, part, log)
    ds, look, reason = judge_look(at_N, scene_name, ens, prev, runs + part.sizes["sample"] + again, elapsed())
    return ens, ds, look, reason


def sequential_scene(study: Study, scene_name: str, log: Callable[[str], None] = print) -> SequentialScene:
    """One scene of a study with ``sobol.target`` in one process: the design, the model and the indices
    at N = study.N, 2 N, ... until ``stop_reason``, each look running the model on
    :func:`blocks_to_run` only (on every block if the audit's verdict changes). So the files at the N
    reached hold the numbers of a fixed-N run at that N."""
    looks = _scene_looks(study, scene_name, log)
    (at_N, samples, ens, ds), seen, reason = until_stopped(looks, study.sobol.target, _prefixed(log, scene_name))
    return SequentialScene(at_N, samples, ens, ds, Record(seen, reason, study.N))


def _scene_looks(study: Study, scene_name: str, log: Callable[[str], None]) -> Iterator:
    """The looks of :func:`sequential_scene`, each yielding its (study, design, ensemble, indices)."""
    t0 = time.perf_counter()
    earlier = (None, None, None, 0)
    for look_number in itertools.count():
        at_N, samples, rows = look_design(study, scene_name, look_number, earlier[0])
        part = evaluate_samples(at_N, scene_name, rows, audit_samples=samples, progress=log, label=f"{scene_name}: ")
        ens, ds, look, reason = look_result(
            at_N, scene_name, samples, part, earlier, lambda: time.perf_counter() - t0, log
        )
        yield (at_N, samples, ens, ds), look, reason
        earlier = (samples, ens, ds, look.runs)


def _prefixed(log: Callable[[str], None], scene_name: str) -> Callable[[str], None]:
    return lambda line: log(f"{scene_name}: {line}")


def looks_dataset(record: Record, target: Target) -> xr.Dataset:
    """The record of a sequential run for sobol.nc: each look on dim ``look``, the target and why it stopped."""
    looks, stop_reason, N_start = record.looks, record.stop_reason, record.N_start
    values = {
        "look_N": ([lk.N for lk in looks], "base sample size N of the look"),
        "look_runs": ([lk.runs for lk in looks], "model runs so far (rows evaluated; each wave speed counted once)"),
        "look_seconds": ([lk.seconds for lk in looks], "wall time so far, in units of s"),
        "look_halfwidth": ([lk.halfwidth for lk in looks], "largest confidence half-width of a judged index"),
        "look_reached": ([lk.reached for lk in looks], "every judged index at or below the target half-width"),
        "look_met": ([lk.met for lk in looks], "the stopping rule met (with the correction: the previous look too)"),
    }
    ds = xr.Dataset(
        {
            name: ("look", np.asarray(v), {"long_name": text, "units": "s" if name == "look_seconds" else "1"})
            for name, (v, text) in values.items()
        },
        coords={"look": ("look", np.arange(len(looks)), {"long_name": "look of the sequential run", "units": "1"})},
    )
    ds["look_seconds"].attrs["long_name"] = "wall time so far"
    ds.attrs.update(
        target_halfwidth=target.halfwidth,
        target_indices=", ".join(target.indices),
        target_outputs=", ".join(target.outputs),
        target_N_max=target.N_max,
        target_wall_seconds=target.wall_seconds if target.wall_seconds is not None else "none",
        target_correction=int(target.correction),
        N_start=N_start,
        N_reached=looks[-1].N,
        stop_reason=stop_reason,
        stop_reason_text=STOP_REASONS[stop_reason],
    )
    return ds


def accuracy_text(record: Record, target: Target) -> str:
    """What the verdict line says of a sequential run: the N reached and the largest half-width left."""
    last, stop_reason = record.looks[-1], record.stop_reason
    how = "target reached" if stop_reason == "target" else f"target NOT reached: {STOP_REASONS[stop_reason]}"
    return (
        f"accuracy: N = {last.N} reached ({how}), largest judged half-width {last.halfwidth:.3g}"
        f" (target {target.halfwidth:g}), {last.runs} model runs"
    )
