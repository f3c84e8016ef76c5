"""The separation check as a summary of some rows of the design, and the exact merge of two summaries.

:func:`summarise` reduces consecutive rows (a shard's, or the whole design) at one wave speed to a
:class:`SeparationSummary`; :func:`combine` merges two in row order; :mod:`~granular.study.separation_check`
turns a summary into separation.nc. A sharded scene's shard jobs write theirs (:func:`summary_dataset`) and
analyse folds them one file at a time, so it holds two summaries, whatever N.

Exact whatever the sharding: the valid and invalid samples, the samples above the threshold per
replicate (so the fraction above and its interval), the Sobol' blocks with an invalid sample, the
``n_worst`` largest ratios with their rows and inputs (ties in row order), the smallest and largest value
of each input above the threshold, the largest ratio per bin of each input, and the audit's counts and
extremes with their rows (ties in row order). The bins are fixed in advance: each input's distribution
quantiles at 0, 1/bins, ..., 1 (equal-probability bins of the box, which every shard places alike).

What needs whole columns comes from the *kept samples*: every row of a design of at most
:data:`KEPT_SAMPLES` rows, and beyond, the :data:`KEPT_SAMPLES` rows of smallest :func:`row_keys` (a hash of
the study's seed and the row number: a seeded uniform subsample, the same rows however the design is
sharded). They carry the per-sample variables of separation.nc, and give the ratio's quantiles, the
audit's median and the PRIM boxes with their coverage and density.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import xarray as xr

from .. import cf
from ..flag_codes import Fidelity, Reason
from . import partials as pt
from .attrs import FULL_REASONS, SEPARATION_PARTIAL_VARIABLES, SEPARATION_VARIABLES, VARIABLES
from .design import KEPT_SAMPLES, partials_reduce, shard_blocks
from .estimators import t_quantile
from .failure_region import indicator_indices
from .outputs import Output, per_wave_speed
from .sobol import IndexDesign, OutputIndices, results_dataset, study_rtol

if TYPE_CHECKING:
    from .spec import Study

#: The audit's extremes, in the order of ``audit_extreme_*``: each is the row of the largest key.
EXTREMES = ("max_abs_difference_t_flow", "max_rel_difference_t_flow", "min_t_bed_over_t_wave", "max_t_bed_over_t_wave")

_GOLDEN = 0x9E3779B97F4A7C15
_MASK = (1 << 64) - 1


def row_keys(seed: int, rows: np.ndarray) -> np.ndarray:
    """A uniform 64-bit key per row number, fixed by ``seed``: SplitMix64 of the seed's stream at
    ``rows`` (a bijection of the row, so no two rows tie)."""
    z = (np.asarray(rows, dtype=np.uint64) + np.uint64(1)) * np.uint64(_GOLDEN) + np.uint64(
        (int(seed) * 0xD1B54A32D192ED03 + 0x8BB84B93962EACC9) & _MASK
    )
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@dataclass(frozen=True)
class Audit:
    """The mergeable audit of fidelity adaptive or full over some rows."""

    n_rows: int
    n_full: int
    n_full_by_reason: np.ndarray  # (reasons,)
    n_bed_lags: int
    escalated: bool
    extreme_key: np.ndarray  # (4,) the largest |diff|, relative diff, -t_bed/t_wave, t_bed/t_wave
    extreme_sample: np.ndarray  # (4,) the row of each; -1 (key -inf) where none
    extreme_parameters: np.ndarray  # (4, inputs)

    def values(self) -> np.ndarray:
        """The extremes' values as separation.nc stores them (NaN where none)."""
        v = np.where(self.extreme_sample >= 0, self.extreme_key, np.nan)
        v[2] = -v[2]
        return v


@dataclass(frozen=True)
class SeparationSummary:
    """The separation check's summary of some consecutive rows (whole blocks) of the design."""

    n_valid: int
    n_invalid: int
    n_blocks_dropped: int
    above_per_replicate: np.ndarray  # (R,) valid samples above the threshold
    valid_per_replicate: np.ndarray  # (R,) valid samples
    worst_ratio: np.ndarray  # (<= n_worst,) largest first
    worst_sample: np.ndarray  # their rows
    worst_parameters: np.ndarray  # (<= n_worst, inputs)
    exceed_min: np.ndarray  # (inputs,) +inf where no sample is above
    exceed_max: np.ndarray  # (inputs,) -inf where none is
    bin_max: np.ndarray  # (inputs, bins) -inf where a bin is empty
    indicator: dict  # the failure indicator's Sobol' sums (granular.study.partials.shard_sums), or {}
    audit: Audit | None
    kept: xr.Dataset  # the kept rows' per-sample variables on dim sample, with their key ``kept_key``


def bin_edges(ppfs, bins: int) -> np.ndarray:
    """(inputs, bins + 1): each input's distribution quantiles at 0, 1/bins, ..., 1 (``ppfs`` its inverse CDFs)."""
    levels = np.linspace(0.0, 1.0, bins + 1)
    return np.stack([np.asarray(ppf(levels), dtype=float) for ppf in ppfs])


def bin_of(edges: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The bin of each value of ``x`` between ``edges`` (the last bin takes the upper edge)."""
    which = np.searchsorted(edges, x, side="right") - 1
    return np.clip(which, 0, edges.size - 2)


def study_bin_edges(study: Study, scene_name: str) -> np.ndarray:
    """The bins fixed in advance: each uncertain input's distribution quantiles (``separation.bins`` bins)."""
    names = study.inputs(scene_name)
    return bin_edges([study.input_distribution(scene_name, n).ppf for n in names], study.separation.bins)


def worst_rows(key: np.ndarray, k: int) -> np.ndarray:
    """The rows of the ``k`` largest values of ``key``, largest first, ties in row order: the same rows on
    every machine (an unstable sort orders exact ties, which the ratios have, by the CPU's sort kernel),
    in O(n) (a partition, then a sort of the candidates alone)."""
    n = key.size
    cand = np.arange(n) if k >= n else np.flatnonzero(key >= np.partition(key, n - k)[n - k])
    return cand[np.lexsort((cand, -key[cand]))][:k]


def ratio_and_valid(scene, ens: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the ratio t_wave / t_flow (NaN where not valid) and whether the sample is valid with a
    finite ratio."""
    ratio = Output.ratio(scene.wave_time, "t_flow").values(ens).values.astype(float, copy=False)
    valid = ens["valid"].values.astype(bool) & np.isfinite(ratio)
    return np.where(valid, ratio, np.nan), valid


def summarise(
    study: Study, scene_name: str, samples: xr.Dataset, ens: xr.Dataset, indicator: bool
) -> SeparationSummary:
    """The summary of the rows of ``samples`` (the design's rows, consecutive whole blocks, its ``sample``
    the row numbers) and their model runs ``ens`` at one wave speed; with ``indicator``, the failure
    indicator's Sobol' sums too (``sobol.interval: replicates``)."""
    scene = study.scene(scene_name).scene
    sep = study.separation
    names = list(study.inputs(scene_name))
    step = study.block_size(scene_name)
    rows = samples["sample"].values
    ratio, valid = ratio_and_valid(scene, ens)
    above = valid & (ratio > sep.threshold)
    inputs = np.stack([samples[n].values for n in names], axis=1)
    R = study.sobol.R
    rep = rows // (study.N // R * step)
    key = np.where(valid, ratio, -np.inf)
    order = worst_rows(key, min(sep.n_worst, key.size))  # padded with invalid rows' -inf: trimmed at the end
    P = len(names)
    ex_lo, ex_hi = np.full(P, np.inf), np.full(P, -np.inf)
    if above.any():
        ex_lo, ex_hi = inputs[above].min(axis=0), inputs[above].max(axis=0)
    edges = study_bin_edges(study, scene_name)
    mx = np.full((P, sep.bins), -np.inf)
    for i in range(P):
        np.maximum.at(mx[i], bin_of(edges[i], inputs[valid, i]), ratio[valid])
    sums = {}
    if indicator:
        D = len(study.design_names(scene_name))
        y = above.astype(float).reshape(-1, step)[:, pt.first_columns(D, study.second_order)]
        keep = valid.reshape(-1, step).all(axis=1)
        sums = {k: v[None] for k, v in pt.shard_sums(y, keep, int(rows[0]) // step, study.N, R, D, False).items()}
    # the audit's per-row columns, once: its extremes and the kept samples read them
    columns = audit_columns(scene, ens) if "full_reason" in ens else None
    audit = None if columns is None else _audit(ens, columns, rows, inputs)
    return SeparationSummary(
        int(valid.sum()),
        int((~valid).sum()),
        int(np.count_nonzero(~valid.reshape(-1, step).all(axis=1))),
        np.bincount(rep, weights=above, minlength=R).astype(np.int64),
        np.bincount(rep, weights=valid, minlength=R).astype(np.int64),
        key[order],
        rows[order],
        inputs[order],
        ex_lo,
        ex_hi,
        mx,
        sums,
        audit,
        _kept(study, scene, scene_name, samples, ens, ratio, valid, columns),
    )


def _audit(ens: xr.Dataset, columns, rows: np.ndarray, inputs: np.ndarray) -> Audit:
    """The audit's counts and extremes over these rows (where the full model ran and both t_flow are
    finite), ``columns`` their :func:`audit_columns`."""
    full = ens["fidelity_used"].values == Fidelity.FULL
    reason = ens["full_reason"].values.astype(np.int64)
    diff, rel, bed = columns
    keys, where = [], []
    for v in (np.abs(diff), rel, -bed, bed):
        i = -1 if np.isnan(v).all() else int(np.nanargmax(v))
        keys.append(float(v[i]) if i >= 0 else -np.inf)
        where.append(i)
    P = inputs.shape[1]
    return Audit(
        full.size,
        int(full.sum()),
        np.array([int(np.sum(full & (reason & bit > 0))) for bit in FULL_REASONS]),
        int(np.sum(full & ens["bed_lags"].values.astype(bool))),
        bool(np.any(reason & Reason.BED_LAG_ESCALATION)),
        np.array(keys),
        np.array([int(rows[i]) if i >= 0 else -1 for i in where]),
        np.array([inputs[i] if i >= 0 else np.full(P, np.nan) for i in where]),
    )


def audit_columns(scene, ens: xr.Dataset) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row where the full model ran: t_flow(full) - t_flow(reduced), its size relative to the reduced
    value, and the bed's time to mu_b = alpha over the paper's t_e or t_d (NaN elsewhere)."""
    full = ens["fidelity_used"].values == Fidelity.FULL
    t_flow, reduced = ens["t_flow"].values, ens["t_flow_reduced"].values
    ran = full & np.isfinite(t_flow) & np.isfinite(reduced)
    diff = np.where(ran, t_flow - reduced, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.abs(diff) / reduced
        bed = np.where(ran, ens["t_bed"].values / ens[scene.wave_time].values, np.nan)
    return diff, rel, bed


def _kept(study, scene, scene_name, samples, ens, ratio, valid, audit=None) -> xr.Dataset:
    """The per-sample variables of the kept rows among these (all of them when there are few enough);
    with ``audit`` (:func:`audit_columns` of these rows), the audit's too."""
    rows = samples["sample"].values
    key = row_keys(study.seed, rows)
    pick = _smallest(key, KEPT_SAMPLES)

    def var(name, values):
        return cf.var(name, "sample", values[pick], SEPARATION_VARIABLES, fill={"ratio": f"{scene.wave_time} / t_flow"})

    ds = xr.Dataset(coords={"sample": samples["sample"][pick]})
    ds["ratio"] = var("ratio", ratio)
    ds["ratio"].attrs["ancillary_variables"] = "valid"
    ds["valid"] = var("valid", valid)
    ds["status"] = ("sample", ens["status"].values[pick], {**ens["status"].attrs, "units": "1"})
    angles = study.scene(scene_name).sampled(samples)
    for name in ("phi0", "phi1") if scene.kind != "from_rest" else ("phi1",):
        ds[name] = var(name, np.broadcast_to(np.asarray(getattr(angles, name), dtype=float), rows.shape))
    for name in study.inputs(scene_name):
        if name not in ds:
            ds[name] = samples[name][pick].variable
    if audit is not None:
        diff, _, bed = audit
        ds["fidelity_used"] = ("sample", ens["fidelity_used"].values[pick], dict(ens["fidelity_used"].attrs))
        for name, v in (("t_flow_difference", diff), ("t_bed_over_t_wave", bed)):
            ds[name] = cf.var(name, "sample", v[pick], VARIABLES, fill={"wave": scene.wave_time})
    ds["kept_key"] = cf.var("kept_key", "sample", key[pick], SEPARATION_PARTIAL_VARIABLES)
    return ds


def _smallest(key: np.ndarray, k: int) -> np.ndarray:
    """The positions of the ``k`` smallest keys, in row order (all when there are no more than ``k``)."""
    if key.size <= k:
        return np.arange(key.size)
    return np.sort(np.argpartition(key, k - 1)[:k])


def combine(a: SeparationSummary, b: SeparationSummary, n_worst: int) -> SeparationSummary:
    """The summary of ``a``'s rows then ``b``'s: the numbers :func:`summarise` gives of them at once."""
    ratio = np.concatenate([a.worst_ratio, b.worst_ratio])
    sample = np.concatenate([a.worst_sample, b.worst_sample])
    order = np.lexsort((sample, -ratio))[:n_worst]
    kept = xr.concat([a.kept, b.kept], "sample", data_vars="all", coords="minimal", compat="override", join="override")
    if kept.sizes["sample"] > KEPT_SAMPLES:
        kept = kept.isel(sample=_smallest(kept["kept_key"].values, KEPT_SAMPLES))
    return SeparationSummary(
        a.n_valid + b.n_valid,
        a.n_invalid + b.n_invalid,
        a.n_blocks_dropped + b.n_blocks_dropped,
        a.above_per_replicate + b.above_per_replicate,
        a.valid_per_replicate + b.valid_per_replicate,
        ratio[order],
        sample[order],
        np.concatenate([a.worst_parameters, b.worst_parameters])[order],
        np.minimum(a.exceed_min, b.exceed_min),
        np.maximum(a.exceed_max, b.exceed_max),
        np.maximum(a.bin_max, b.bin_max),
        {k: np.concatenate([a.indicator[k], b.indicator[k]]) for k in a.indicator} if a.indicator else {},
        _combine_audit(a.audit, b.audit),
        kept,
    )


def _combine_audit(a: Audit | None, b: Audit | None) -> Audit | None:
    if a is None or b is None:
        return a or b
    later = b.extreme_key > a.extreme_key  # a's rows come first: a tie keeps a's
    return Audit(
        a.n_rows + b.n_rows,
        a.n_full + b.n_full,
        a.n_full_by_reason + b.n_full_by_reason,
        a.n_bed_lags + b.n_bed_lags,
        a.escalated or b.escalated,
        np.where(later, b.extreme_key, a.extreme_key),
        np.where(later, b.extreme_sample, a.extreme_sample),
        np.where(later[:, None], b.extreme_parameters, a.extreme_parameters),
    )


def fraction_above(above: np.ndarray, valid: np.ndarray, confidence_level: float) -> tuple[float, float]:
    """The fraction of valid samples above the threshold (an estimate of the probability that a point of
    the box breaks the claim) and the half-width of its Student-t interval over the design's R independent
    scramblings (NaN with one), from the counts of each replicate's samples ``above`` the threshold and
    ``valid``. Each row of a scrambled Sobol' design is uniform on the box, so each
    replicate's fraction is unbiased and the R fractions are i.i.d.; the estimate pools them (above / valid
    over all rows), its interval is the replicate spread of the linearised ratio, as for the indices."""
    est = float(int(np.sum(above)) / int(np.sum(valid)))
    a, v = np.asarray(above, dtype=float), np.asarray(valid, dtype=float)
    R = a.size
    if R < 2:
        return est, float("nan")
    resid = (a - est * v) / v.mean()
    t = t_quantile(0.5 + confidence_level / 2, R - 1)
    return est, float(t * resid.std(ddof=1) / np.sqrt(R))


def partial_failure_indices(study: Study, scene_name: str, s: SeparationSummary) -> xr.Dataset:
    """The failure indicator's Sobol' indices (failure_S1, failure_ST, ...) from a summary's indicator sums."""
    names = tuple(study.design_names(scene_name))
    conf = study.sobol.confidence_level
    pt.check_counts(s.indicator, study.N)
    full, conv, mean, variance = pt.output_indices(s.indicator, study.N, len(names), False, conf)
    n_kept = s.indicator["n_kept"]
    used = [int(n_kept[:, :, :q].sum()) for q in (1, 2, pt.QUARTERS)]
    design = IndexDesign(
        names, study.N, False, None, {}, "replicates", study.sobol.R, conf, study.sobol.bootstrap, study.seed
    )
    ds = results_dataset([OutputIndices("failure", full, tuple(conv), mean, variance)], design, used, study_rtol(study))
    return indicator_indices(study, scene_name, ds)


def _file_var(name: str, dims, values) -> tuple:
    return cf.var(name, dims, values, SEPARATION_PARTIAL_VARIABLES)


def summary_dataset(s: SeparationSummary) -> xr.Dataset:
    """A summary as a shard's separation_partials/NNN.nc holds it (:func:`summary_of` reads it back)."""
    data = {name: ((), getattr(s, name)) for name in ("n_valid", "n_invalid", "n_blocks_dropped")}
    data |= {
        "above_per_replicate": ("replicate", s.above_per_replicate),
        "valid_per_replicate": ("replicate", s.valid_per_replicate),
        "worst_ratio": ("worst", s.worst_ratio),
        "worst_sample": ("worst", s.worst_sample),
        "worst_parameters": (("worst", "parameter"), s.worst_parameters),
        "exceed_min": ("parameter", s.exceed_min),
        "exceed_max": ("parameter", s.exceed_max),
        "max_ratio_in_bin": (("parameter", "bin"), s.bin_max),
    }
    for k, v in s.indicator.items():
        data[f"indicator_{k}"] = (("indicator_shard", "replicate", "quarter", *_indicator_dims(k)), v)
    if (a := s.audit) is not None:
        data |= {
            "audit_n_rows": ((), a.n_rows),
            "n_full": ((), a.n_full),
            "n_full_by_reason": ("reason", a.n_full_by_reason),
            "n_bed_lags": ((), a.n_bed_lags),
            "escalated": ((), a.escalated),
            "audit_extreme_key": ("extreme", a.extreme_key),
            "audit_extreme_sample": ("extreme", a.extreme_sample),
            "audit_extreme_parameters": (("extreme", "parameter"), a.extreme_parameters),
        }
    return xr.Dataset({k: _file_var(k, *v) for k, v in data.items()}).merge(s.kept)


def _indicator_dims(field: str) -> tuple[str, ...]:
    return tuple(f"indicator_{d}" for d in pt.FIELDS[field])


def summary_of(ds: xr.Dataset) -> SeparationSummary:
    """The summary a :func:`summary_dataset` holds (at one wave speed)."""
    audit = None
    if "audit_n_rows" in ds:
        audit = Audit(
            int(ds["audit_n_rows"]),
            int(ds["n_full"]),
            ds["n_full_by_reason"].values,
            int(ds["n_bed_lags"]),
            bool(ds["escalated"]),
            ds["audit_extreme_key"].values,
            ds["audit_extreme_sample"].values,
            ds["audit_extreme_parameters"].values,
        )
    kept = ds[[v for v in ds.data_vars if ds[v].dims == ("sample",)]].drop_encoding()  # a file's chunks
    return SeparationSummary(
        int(ds["n_valid"]),
        int(ds["n_invalid"]),
        int(ds["n_blocks_dropped"]),
        ds["above_per_replicate"].values,
        ds["valid_per_replicate"].values,
        ds["worst_ratio"].values,
        ds["worst_sample"].values,
        ds["worst_parameters"].values,
        ds["exceed_min"].values,
        ds["exceed_max"].values,
        ds["max_ratio_in_bin"].values,
        {k: ds[f"indicator_{k}"].values for k in pt.FIELDS if f"indicator_{k}" in ds},
        audit,
        kept,
    )


def shard_separation(
    study: Study, scene_name: str, samples: xr.Dataset, ensemble: xr.Dataset, shard: int
) -> xr.Dataset:
    """Shard ``shard``'s separation summary as separation_partials/NNN.nc holds it: ``summary_dataset``
    of its rows of the design ``samples`` and its model runs ``ensemble``, at each wave speed."""
    blocks = shard_blocks(study, shard)
    indicator = partials_reduce(study)
    ds = per_wave_speed(ensemble, lambda ens, _: summary_dataset(summarise(study, scene_name, samples, ens, indicator)))
    ds.attrs.update(
        effects=ensemble.attrs.get("effects", ""),
        shard=shard,
        first_block=blocks.start,
        n_blocks=blocks.stop - blocks.start,
    )
    return ds
