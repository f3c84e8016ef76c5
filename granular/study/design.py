"""The Sobol' design: the SALib problem, the unit-cube sample, its map to parameter values, and shards.

Saltelli 2010 with SALib's scrambled Sobol' sequence: ``N`` base rows (a power of two) give
``N (D + 2)`` model runs, or ``N (2 D + 2)`` with second-order indices, arranged in consecutive
*blocks* of ``D + 2`` (``2 D + 2``) rows: A, AB_1..AB_D, (BA_1..BA_D), B. ``D`` counts the uncertain
parameters plus a ``dummy`` parameter that the model never sees. Dropping invalid samples drops
whole blocks, so the estimator stays consistent on the remaining N' < N base rows; a shard is a
contiguous run of whole blocks.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import cf
from ..parameters import Parameters
from .attrs import DUMMY, SAMPLER, VARIABLES, input_attrs
from .blocks import rows_per_block
from .errors import ConfigError
from .spec import Study

if TYPE_CHECKING:
    import xarray as xr


@dataclass(frozen=True)
class JobMemory:
    """Peak resident memory of one kind of job, about: ``base`` bytes (imports, compiled kernels) and
    ``per_row`` bytes for each row of the design (and wave speed) the job holds."""

    base: float
    per_row: float


#: The most rows separation.nc keeps per sample (:mod:`granular.study.separation_partials`; a seeded
#: subsample of larger designs): what an analyse job holds of the rows when the shards' partial results
#: reduce, twice over while it merges two summaries.
KEPT_SAMPLES = 65536

#: Each kind of job of a scene, fitted to the peaks SLURM's accounting measured of the workflow's jobs
#: (MaxRSS, docs/performance.md): ``benchmarks/pipeline.py``'s per-row peaks, and a base of imports and the
#: Snakemake job's own process. A scene in one job holds its whole design, ensemble and analysis; a
#: shard its rows and their model runs; summarise reads a shard's rows back for its partial results;
#: gather copies chunks and counts the valid flags; analyse reads the shards' partial results, or (the
#: bootstrap) every row's wave time, t_flow, valid and status.
JOB_MEMORY = {
    "scene": JobMemory(500e6, 400),
    "shard": JobMemory(500e6, 300),
    "summarise": JobMemory(500e6, 150),
    "gather": JobMemory(500e6, 20),
    "analyse": JobMemory(500e6, 130),
}


def partials_reduce(study: Study) -> bool:
    """True when sobol.nc and separation.nc can come from the shards' partial results
    (``sobol.interval: replicates``; the bootstrap resamples rows of the whole design)."""
    return study.sobol.interval == "replicates"


def scene_jobs(study: Study) -> tuple[str, ...]:
    """The kinds of job (keys of :data:`JOB_MEMORY`) a scene of ``study`` runs: one, or the shards, gather
    (unless nothing reads its files: ``keep: partials`` where the partial results reduce) and analyse."""
    if study.shards == 1:
        return ("scene",)
    gathered = study.keep != "partials" or not partials_reduce(study)
    return ("shard", "summarise", "gather", "analyse") if gathered else ("shard", "summarise", "analyse")


def job_rows(study: Study, scene_name: str, job: str) -> int:
    """Rows of the design (times wave speeds) that a ``job`` of the scene holds at the largest N its
    design can reach: a shard's are its largest shard's, an analyse job's from partial results two
    summaries' kept samples, the other jobs' the whole design's."""
    speeds = study.scene(scene_name).wave_speeds
    N = largest_N(study)
    # the largest shard holds ceil(N / shards)
    blocks = -(-N // study.shards) if job in ("shard", "summarise") else N
    rows = blocks * study.block_size(scene_name)
    if job == "analyse" and partials_reduce(study) and study.sobol.target is None:
        rows = min(rows, 2 * KEPT_SAMPLES)
    return rows * (len(speeds) if speeds else 1)


def job_memory(study: Study, scene_name: str, job: str) -> int:
    """Bytes a ``job`` (``scene``, ``shard``, ``summarise``, ``gather`` or ``analyse``) of the scene needs, about."""
    m = JOB_MEMORY[job]
    return int(m.base + m.per_row * job_rows(study, scene_name, job))


def memory_estimate(study: Study, scene_name: str) -> int:
    """Bytes the largest job of a scene needs, about (:func:`job_memory` of each of its jobs)."""
    return max(job_memory(study, scene_name, job) for job in scene_jobs(study))


def largest_N(study: Study) -> int:
    """The largest N a study's design can reach: ``sobol.target.N_max`` with a target, else N."""
    return study.sobol.target.N_max if study.sobol.target is not None else study.N


def check_memory(study: Study, available: int) -> None:
    """ConfigError, before any job starts, when a job of a scene would need more than ``available``
    bytes; the message says which job, and the shard count or the N that fits."""
    for name in study.scenes:
        for job in scene_jobs(study):
            need = job_memory(study, name, job)
            if need > available:
                raise ConfigError(_too_large(study, name, job, need, available))


def _too_large(study: Study, name: str, job: str, need: int, available: int) -> str:
    what = "in its largest job" if job == "scene" else f"in each {job} job"
    at = " at that N" if study.sobol.target is not None else ""
    head = (
        f"sobol.target.N_max = {study.sobol.target.N_max}: scene {name} would need about"
        if study.sobol.target is not None
        else f"N = {study.N}: scene {name} needs about"
    )
    rows = f" ({job_rows(study, name, job)} design rows{' per shard' if job in ('shard', 'summarise') else ''})"
    text = f"{head} {need / 1e9:.1f} GB {what}{at}{rows}, and this machine has {available / 1e9:.1f} GB;"
    shards = _fitting_shards(study, name, available)
    shrinks = job in ("scene", "shard", "summarise")
    fixes = [f"raise shards (shards = {shards} fits)"] if shards is not None and shrinks else []
    if job == "gather" and partials_reduce(study):
        fixes.append("set keep: partials (then no gather job runs)")
    fixes.append(
        "lower sobol.target.N_max"
        if study.sobol.target is not None
        else f"lower N (N = {_fitting_N(study, name, available)} fits)"
    )
    return f"{text} {', '.join(fixes)} or run on a machine with more memory"


def _fitting_shards(study: Study, scene_name: str, available: int) -> int | None:
    """The fewest shards (a power of two, at most N) with which every job of the scene fits, or None."""
    shards = max(2, study.shards)
    while shards <= largest_N(study):
        sharded = study.replace(shards=shards)
        if all(job_memory(sharded, scene_name, j) <= available for j in scene_jobs(sharded)):
            return shards
        shards *= 2
    return None


def _fitting_N(study: Study, scene_name: str, available: int) -> int:
    N = study.N
    while N > 4 and memory_estimate(study.replace(N=N, shards=min(study.shards, N)), scene_name) > available:
        N //= 2
    return N


def problem(study: Study, scene_name: str | None = None) -> dict:
    """The SALib problem on the unit hypercube: uncertain parameters, the scene's uncertain angles
    (``phi0``, ``phi1``, when ``scene_name`` is given), then the dummy (if enabled)."""
    names = list(study.design_names(scene_name))
    return {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}


def block_size(study: Study, scene_name: str | None = None) -> int:
    """Rows per Sobol' block of a scene: :meth:`granular.study.Study.block_size`."""
    return study.block_size(scene_name)


def unit_design(
    names: list[str], N: int, *, second_order: bool = False, seed: int = 0, replicates: int = 1
) -> np.ndarray:
    """The Saltelli design on the unit hypercube, (N (D + 2), D) or (N (2 D + 2), D), in SALib's block order.

    SALib's scrambled Sobol' sequence seeded with ``seed``; N must be a power of two (ValueError otherwise).
    With ``replicates`` R > 1 the N base rows are R independent scramblings of N / R rows each, one
    after the other (replicate r holds blocks r N/R .. (r + 1) N/R - 1; seeds from
    :func:`replicate_seeds`): randomized QMC, whose R estimates are i.i.d. (``replicate_of``).
    The columns are those of ``unit_columns``.
    """
    return np.column_stack(list(unit_columns(names, N, second_order=second_order, seed=seed, replicates=replicates)))


def unit_columns(
    names: list[str], N: int, *, second_order: bool = False, seed: int = 0, replicates: int = 1, blocks=None
):
    """The columns of :func:`unit_design`, one at a time (an iterator of arrays of N x block size rows), so
    a job holds one column of the unit design rather than all of them. ``blocks`` (a slice or an index
    array of base rows) keeps only those blocks' rows: the same numbers as those rows of the whole design.

    SALib's ``SALib.sample.sobol.sample`` on [0, 1] (no groups, no skipped values), bit for bit, in
    array operations: SALib fills its matrix one element at a time in Python (~25 s at N = 2^19 with
    S2, more than a shard of the model). Its base sequence is SciPy's scrambled Sobol' sequence in
    2 D dimensions seeded with the replicate's seed (``qmc.Sobol(2 D, scramble=True, seed=s)``, as SALib
    calls it), A its first D columns and B the rest; block i is A_i, AB_1..AB_D (A_i with column k from
    B_i), [BA_1..BA_D (B_i with column k from A_i)], B_i; its scaling to the bounds [0, 1] is x * 1 + 0,
    the same numbers.
    """
    if not isinstance(N, int) or N < 1 or N & (N - 1):
        raise ValueError(f"N = {N!r} is not a power of two (the Sobol' sequence needs one)")
    if not isinstance(replicates, int) or replicates < 1 or N % replicates or (N // replicates) & (N // replicates - 1):
        raise ValueError(f"replicates = {replicates!r} must divide N = {N} into a power of two of base rows each")
    D = len(names)
    seeds = [seed] if replicates == 1 else replicate_seeds(seed, replicates)
    from scipy.stats import qmc  # here: scipy.stats is a second of a job's start, and only sampling needs it

    with warnings.catch_warnings():
        # any warning is a bug here; SciPy's one on balance properties (n not a power of two) cannot
        # come: N / R is a power of two (checked above)
        warnings.simplefilter("error")
        bases = [qmc.Sobol(d=2 * D, scramble=True, seed=s).random(N // replicates) for s in seeds]
    base = np.concatenate(bases)  # (N, 2 D): replicate r's base rows are r N/R .. (r + 1) N/R - 1
    if blocks is not None:
        base = base[blocks]
    n = len(base)
    step = rows_per_block(D, second_order)
    for j in range(D):
        a, b = base[:, j], base[:, D + j]
        col = np.empty((n, step))
        col[:, : D + 1] = a[:, None]  # A and AB_k, k != j
        col[:, 1 + j] = b  # AB_j
        if second_order:
            col[:, D + 1 : 2 * D + 1] = b[:, None]  # BA_k, k != j
            col[:, D + 1 + j] = a  # BA_j
        col[:, step - 1] = b  # B
        yield col.reshape(n * step)


def replicate_seeds(seed: int, replicates: int) -> list[int]:
    """The scrambling seeds of the R replicates: independent streams derived from the study ``seed``."""
    state = np.random.SeedSequence([seed, 0x5EED]).generate_state(replicates, dtype=np.uint32)
    return [int(s) for s in state]


def replicates(study: Study) -> int:
    """Independent scramblings R of the study's design: ``sobol.replicates`` with replicate intervals, else 1."""
    return study.sobol.R


def sample(study: Study, scene_name: str | None = None, blocks=None) -> xr.Dataset:
    """The Sobol' design of a study as a Dataset with dim ``sample`` (N x block size rows).

    Variables: one per uncertain parameter (in its units), ``dummy`` (uniform on [0, 1), never
    passed to the model), ``block`` (base-row index), ``column`` (0 = A, 1..D = AB_j, D+1..2D =
    BA_j, last = B), ``replicate`` (which of the R independent scramblings of N / R base rows,
    :func:`replicates`), ``audit`` (the seeded audit subsample of adaptive fidelity). The unit-cube
    design is SALib's scrambled Sobol' sequence with the config seed; the same config gives the
    same bits. With ``scene_name``, the scene's uncertain angles (``phi0``, ``phi1``, degrees) are
    inputs of the design too; a scene without them gets the same design as ``scene_name=None``.
    ``blocks`` (a slice or an index array of blocks, e.g. a shard's :func:`shard_blocks`) gives only
    those blocks' rows, with their ``sample`` numbers: the same bits as those rows of the whole design,
    so a shard builds its own rows without the whole design in a file.
    """
    prob = problem(study, scene_name)
    N = study.N
    R = study.sobol.R
    ids = np.arange(N) if blocks is None else np.arange(N)[blocks]
    columns = unit_columns(
        prob["names"], N, second_order=study.second_order, seed=study.seed, replicates=R, blocks=blocks
    )
    step = study.block_size(scene_name)
    rows = (ids[:, None] * step + np.arange(step)).ravel()
    ds = _inputs(study, scene_name, prob["names"], columns, rows)
    layout = {
        "block": np.repeat(ids, step),
        "replicate": np.repeat((ids // (N // R)).astype(np.int16), step),
        "column": np.tile(np.arange(step), len(ids)).astype(np.int16),
    }
    for name, values in layout.items():
        ds[name] = cf.var(name, "sample", values, VARIABLES)
    ds["audit"] = cf.var("audit", "sample", np.repeat(audit_blocks(study)[ids], step), VARIABLES)
    ds.attrs.update(design_attrs(study, scene_name))
    return ds


def audit_blocks(study: Study) -> np.ndarray:
    """Which of the N blocks adaptive fidelity's audit runs (bool, N): ceil(audit_fraction N) whole Sobol'
    blocks drawn with the seed (at least one when the fraction is positive), so no index compares a
    reduced row with a full one of the same block."""
    N = study.N
    rng = np.random.default_rng(np.random.SeedSequence([study.seed, 0xA0D17]))
    audit = np.zeros(N, dtype=bool)
    audit[rng.permutation(N)[: math.ceil(study.adaptive.audit_fraction * N - 1e-9)]] = True
    return audit


def audit_sample(study: Study, scene_name: str | None = None) -> xr.Dataset:
    """The rows of the design that adaptive fidelity's audit runs: every shard decides on them alike."""
    return sample(study, scene_name, blocks=np.flatnonzero(audit_blocks(study)))


def design_attrs(study: Study, scene_name: str | None = None) -> dict:
    """The global attributes of a scene's design (samples.nc, and every shard's rows of it)."""
    prob = problem(study, scene_name)
    return {
        "parameters": ", ".join(prob["names"]),
        "constant_parameters": ", ".join(f"{k} = {v:g}" for k, v in study.constants.items()) or "none",
        "dummy_parameter": DUMMY if study.dummy_parameter else "none",
        "N": study.N,
        "D": prob["num_vars"],
        "block_size": study.block_size(scene_name),
        "second_order": study.second_order,
        "seed": study.seed,
        "replicates": study.sobol.R,
        "sampler": SAMPLER,
    }


def _inputs(study: Study, scene_name: str | None, names, columns, rows: np.ndarray) -> xr.Dataset:
    """The design's inputs on dim ``sample`` (the row numbers ``rows``), mapped from unit columns (an
    iterable, one column at a time) to their distributions: the parameters in their scales, the angles
    in degrees, the dummy as it is."""
    import xarray as xr  # here, not at the top: the workflow's parse reads the memory model without datasets

    ds = xr.Dataset(coords={"sample": cf.var("sample", "sample", rows, VARIABLES)})
    for name, u in zip(names, columns, strict=True):
        if name == DUMMY:
            ds[name] = cf.var(name, "sample", u, VARIABLES)
            continue
        dist = study.input_distribution(scene_name, name)
        ds[name] = ("sample", dist.ppf(u), input_attrs(name, dist.entry()))
    return ds


def samples_from_unit(study: Study, scene_name: str, U: np.ndarray) -> xr.Dataset:
    """Samples of a scene from unit-cube rows ``U`` (n, D) of whole Saltelli blocks, the columns of
    :meth:`Study.design_names`: the inputs as :func:`sample` maps them, each block its own ``block``,
    no audit (a function of the unit cube, e.g. for a benchmark; the study's files come from :func:`sample`)."""
    names = list(study.design_names(scene_name))
    step = study.block_size(scene_name)
    U = np.asarray(U, dtype=float)
    if U.ndim != 2 or U.shape[1] != len(names) or U.shape[0] % step:
        raise ValueError(
            f"U has shape {U.shape}; expected whole blocks of {step} rows of the {len(names)} columns {names}"
        )
    n = U.shape[0]
    ds = _inputs(study, scene_name, names, U.T, np.arange(n))
    ds["block"] = cf.var("block", "sample", np.repeat(np.arange(n // step), step), VARIABLES)
    ds["column"] = cf.var("column", "sample", np.tile(np.arange(step), n // step).astype(np.int16), VARIABLES)
    ds["audit"] = cf.var("audit", "sample", np.zeros(n, dtype=bool), VARIABLES)
    return ds


def model_parameters(study: Study, samples: xr.Dataset) -> Parameters:
    """The ``Parameters`` of the samples: sampled fields, config constants, paper values for the rest."""
    fields = study.constants
    for name in study.uncertain_parameters:
        fields[name] = np.ascontiguousarray(samples[name].values, dtype=float)
    return Parameters(**fields)


def shard_blocks(study: Study, shard: int) -> slice:
    """Blocks of shard ``shard`` (0-based): a contiguous run of whole Sobol' blocks."""
    n_shards = study.shards
    if not 0 <= shard < n_shards:
        raise ValueError(f"shard = {shard} is outside 0 <= shard < shards = {n_shards}")
    edges = np.linspace(0, study.N, n_shards + 1).round().astype(int)
    return slice(int(edges[shard]), int(edges[shard + 1]))


def shard_slice(study: Study, shard: int, scene_name: str | None = None) -> slice:
    """Rows of shard ``shard`` (0-based): the rows of its :func:`shard_blocks`."""
    blocks = shard_blocks(study, shard)
    step = study.block_size(scene_name)
    return slice(blocks.start * step, blocks.stop * step)
