"""The separation check's mergeable part, per shard, and its exact combination.

What :func:`granular.study.separation` reports that is a count, an extreme or a top-k reduces over the
shards exactly: the valid and invalid samples, the samples above the threshold per replicate (so the
fraction above and its Student-t interval), the Sobol' blocks with an invalid sample, the ``n_worst``
largest ratios with their rows and inputs (each shard's top k, merged: ties in row order as
:func:`~granular.study.separation_check.worst_rows` breaks them, since the shards are in row order), the
smallest and largest input among the samples above the threshold, and the largest ratio per bin of each
input when the bins are fixed in advance.

The bins: today's are equal-count bins of the valid samples (quantiles of the whole column, which no
shard knows); here their edges are the quantiles of each input's distribution (the config's
:class:`~granular.study.records.Distribution`, its inverse CDF at 0, 1/bins, ..., 1): equal-probability
bins of the box, which every shard places alike. They differ from the equal-count ones by the sampling
error of the empirical quantiles (and by the valid region's cut where blocks drop).

What does not reduce exactly and stays with the whole ensemble: the ratio's quantiles (an order statistic
of all valid rows), the audit's median, the failure region's PRIM subsample (a seeded choice among all
valid rows) and the per-sample variables separation.nc carries (the ratio of every sample).

Arrays in, a :class:`SeparationPartials` out; :func:`combine` merges a list of them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import partials as pt
from .failure_region import indicator_indices
from .outputs import Output
from .separation_check import worst_rows
from .sobol import IndexDesign, OutputIndices, results_dataset, study_rtol

if TYPE_CHECKING:
    import xarray as xr

    from .spec import Study


@dataclass(frozen=True)
class SeparationPartials:
    """The mergeable separation summary of some consecutive rows of the design."""

    n_valid: int
    n_invalid: int
    n_blocks_dropped: int
    above_per_replicate: np.ndarray  # (R,) valid samples above the threshold
    valid_per_replicate: np.ndarray  # (R,) valid samples
    worst_ratio: np.ndarray  # (k,) largest first; -inf pads a shard with fewer than k valid rows
    worst_row: np.ndarray  # (k,) their rows of the design (the sample coordinate)
    worst_inputs: np.ndarray  # (k, inputs)
    exceed_min: np.ndarray  # (inputs,) +inf where no sample is above
    exceed_max: np.ndarray  # (inputs,) -inf where none is
    bin_max: np.ndarray  # (inputs, bins) -inf where a bin is empty


def bin_edges(ppfs, bins: int) -> np.ndarray:
    """(inputs, bins + 1): each input's distribution quantiles at 0, 1/bins, ..., 1 (``ppfs`` its inverse CDFs)."""
    levels = np.linspace(0.0, 1.0, bins + 1)
    return np.stack([np.asarray(ppf(levels), dtype=float) for ppf in ppfs])


def bin_of(edges: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The bin of each value of ``x`` between ``edges`` (the last bin takes the upper edge)."""
    which = np.searchsorted(edges, x, side="right") - 1
    return np.clip(which, 0, edges.size - 2)


def shard_separation(
    ratio: np.ndarray,
    valid: np.ndarray,
    rows: np.ndarray,
    inputs: np.ndarray,
    edges: np.ndarray,
    *,
    threshold: float,
    n_worst: int,
    rows_per_replicate: int,
    replicates: int,
    step: int,
) -> SeparationPartials:
    """The summary of rows ``rows`` (consecutive, whole blocks of ``step``): ``ratio`` and ``valid`` per row,
    ``inputs`` (rows, inputs), ``edges`` from :func:`bin_edges`."""
    valid = np.asarray(valid, dtype=bool) & np.isfinite(ratio)
    above = valid & (ratio > threshold)
    rep = rows // rows_per_replicate
    per = np.arange(replicates)
    a = np.array([np.count_nonzero(above[rep == r]) for r in per])
    v = np.array([np.count_nonzero(valid[rep == r]) for r in per])
    key = np.where(valid, ratio, -np.inf)
    order = worst_rows(key, min(n_worst, key.size))
    P = inputs.shape[1]
    ex_lo, ex_hi = np.full(P, np.inf), np.full(P, -np.inf)
    if above.any():
        ex_lo, ex_hi = inputs[above].min(axis=0), inputs[above].max(axis=0)
    mx = np.full((P, edges.shape[1] - 1), -np.inf)
    for i in range(P):
        np.maximum.at(mx[i], bin_of(edges[i], inputs[valid, i]), ratio[valid])
    return SeparationPartials(
        int(valid.sum()),
        int((~valid).sum()),
        int(np.count_nonzero(~valid.reshape(-1, step).all(axis=1))),
        a,
        v,
        key[order],
        np.asarray(rows)[order],
        inputs[order],
        ex_lo,
        ex_hi,
        mx,
    )


def combine(parts: Sequence[SeparationPartials], n_worst: int) -> SeparationPartials:
    """The summary of the union of ``parts`` (in row order): the same numbers as :func:`shard_separation`
    of all their rows at once."""
    ratio = np.concatenate([p.worst_ratio for p in parts])
    row = np.concatenate([p.worst_row for p in parts])
    order = np.lexsort((row, -ratio))[: min(n_worst, sum(p.n_valid for p in parts))]
    return SeparationPartials(
        sum(p.n_valid for p in parts),
        sum(p.n_invalid for p in parts),
        sum(p.n_blocks_dropped for p in parts),
        np.sum([p.above_per_replicate for p in parts], axis=0),
        np.sum([p.valid_per_replicate for p in parts], axis=0),
        ratio[order],
        row[order],
        np.concatenate([p.worst_inputs for p in parts])[order],
        np.min([p.exceed_min for p in parts], axis=0),
        np.max([p.exceed_max for p in parts], axis=0),
        np.max([p.bin_max for p in parts], axis=0),
    )


def fraction_above(s: SeparationPartials, t: float) -> tuple[float, float]:
    """The fraction of valid samples above the threshold and its Student-t half-width over the R replicates
    (``t`` the quantile of R - 1 dof), as :func:`granular.study.separation_check.fraction_above` computes them."""
    est = float(int(s.above_per_replicate.sum()) / int(s.valid_per_replicate.sum()))
    a, v = s.above_per_replicate.astype(float), s.valid_per_replicate.astype(float)
    if a.size < 2:
        return est, float("nan")
    resid = (a - est * v) / v.mean()
    return est, float(t * resid.std(ddof=1) / np.sqrt(a.size))


def study_bin_edges(study: Study, scene_name: str) -> np.ndarray:
    """The bins fixed in advance: each uncertain input's distribution quantiles (``separation.bins`` bins)."""
    names = study.inputs(scene_name)
    return bin_edges([study.input_distribution(scene_name, n).ppf for n in names], study.separation.bins)


def scene_shard_separation(study: Study, scene_name: str, samples: xr.Dataset, ens: xr.Dataset) -> SeparationPartials:
    """:func:`shard_separation` of a shard's rows of the design ``samples`` and its model runs ``ens``
    (at one wave speed)."""
    scene = study.scene(scene_name).scene
    ratio = Output.ratio(scene.wave_time, "t_flow").values(ens).values.astype(float, copy=False)
    step = study.block_size(scene_name)
    inputs = np.stack([samples[n].values for n in study.inputs(scene_name)], axis=1)
    return shard_separation(
        ratio,
        ens["valid"].values.astype(bool),
        samples["sample"].values,
        inputs,
        study_bin_edges(study, scene_name),
        threshold=study.separation.threshold,
        n_worst=study.separation.n_worst,
        rows_per_replicate=study.N // study.sobol.R * step,
        replicates=study.sobol.R,
        step=step,
    )


def indicator_sums(study: Study, scene_name: str, ratio: np.ndarray, valid: np.ndarray, first_block: int) -> dict:
    """The partial sums (:func:`granular.study.partials.shard_sums`) of the failure indicator
    1{ratio > threshold} over a shard's rows, on the rows A, AB_j, B of its blocks, blocks with an invalid
    sample dropped: what :func:`granular.study.failure_region.failure_indices` analyses."""
    step, D = study.block_size(scene_name), len(study.design_names(scene_name))
    valid = np.asarray(valid, dtype=bool) & np.isfinite(ratio)
    y = (valid & (ratio > study.separation.threshold)).astype(float).reshape(-1, step)
    keep = valid.reshape(-1, step).all(axis=1)
    y = y[:, pt.first_columns(D, study.second_order)]
    return pt.shard_sums(y, keep, first_block, study.N, study.sobol.R, D, False)


def partial_failure_indices(study: Study, scene_name: str, parts: Sequence[dict]) -> xr.Dataset:
    """The failure indicator's Sobol' indices (failure_S1, failure_ST, ...) from the shards' :func:`indicator_sums`."""
    names = tuple(study.design_names(scene_name))
    s, conf = pt.stack(parts), study.sobol.confidence_level
    pt.check_counts(s, study.N)
    full, conv, mean, variance = pt.output_indices(s, study.N, len(names), False, conf)
    n_kept = s["n_kept"]
    used = [int(n_kept[:, :, :q].sum()) for q in (1, 2, pt.QUARTERS)]
    design = IndexDesign(
        names, study.N, False, None, {}, "replicates", study.sobol.R, conf, study.sobol.bootstrap, study.seed
    )
    ds = results_dataset([OutputIndices("failure", full, tuple(conv), mean, variance)], design, used, study_rtol(study))
    return indicator_indices(study, scene_name, ds)
