"""The separation check: the paper's claim t_wave / t_flow < threshold per sample, where the worst cases
lie in parameter space, the audit of the full model's runs, and the one-line verdict.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .. import cf
from ..flag_codes import Fidelity, Reason
from .attrs import FULL_REASONS, SEPARATION_VARIABLES, VARIABLES, design_attrs, dropped_text
from .estimators import t_quantile
from .failure_region import decided_text, failure_region, input_units, region_dataset, region_text
from .outputs import Output, per_wave_speed
from .spec import Study

#: What the check reads of the ensemble beside the wave time: the ratio's denominator and validity;
ENSEMBLE_VARIABLES = ("t_flow", "valid", "status")
#: and the audit's evidence where the full model could run (``full_reason`` absent at fidelity reduced
#: or closed_form: then no audit, and none of these is read).
AUDIT_VARIABLES = ("fidelity_used", "t_flow_reduced", "full_reason", "t_bed", "bed_lags")


def separation_variables(study: Study, scene_name: str, available) -> list[str]:
    """The ensemble variables :func:`separation` reads, of those ``available`` in the ensemble."""
    scene = study.scene(scene_name).scene
    available = set(available)
    audit = AUDIT_VARIABLES if "full_reason" in available else ()
    return [name for name in (scene.wave_time, *ENSEMBLE_VARIABLES, *audit) if name in available]


def design_layout(samples: xr.Dataset) -> tuple[int, int] | None:
    """(block size, replicates) of a whole design in its row order, from the attributes
    :func:`granular.study.design.sample` writes (``N``, ``block_size``, ``replicates``) when it has N x
    block size rows: then row i is in block i // block size and replicate i // (N / R x block size),
    what its ``block`` and ``replicate`` variables hold, which therefore need not be read. None otherwise."""
    attrs = samples.attrs
    if not {"N", "block_size", "replicates"} <= set(attrs):
        return None
    N, step, R = int(attrs["N"]), int(attrs["block_size"]), int(attrs["replicates"])
    if R < 1 or N % R or samples.sizes.get("sample") != N * step:
        return None
    return step, R


def separation(study: Study, scene_name: str, samples: xr.Dataset, ensemble: xr.Dataset) -> xr.Dataset:
    """The paper's claim per sample: the wave time t_e or t_d over the flux relaxation time t_flow.

    Holds the ratio of every valid sample (NaN elsewhere, with ``valid`` and ``status`` saying why),
    its maximum, quantiles, the fraction above ``separation.threshold``, the ``n_worst`` largest
    ratios with their parameter values and, per parameter, the largest ratio in each of ``bins``
    equal-count bins (where in parameter space the worst cases lie). ``claim_holds`` is 1 when the
    maximum ratio is below the threshold; the one-line ``verdict`` attribute says so.
    """
    scene = study.scene(scene_name).scene
    ds = per_wave_speed(
        ensemble,
        lambda ens, w: _separation_1d(study, scene, scene_name, samples, ens, w),
        joined={"verdict": " | ".join, "audit": " | ".join},
    )
    ds.attrs.update(
        **design_attrs(study, scene, scene_name, ensemble.attrs.get("effects", "")),
        threshold=study.separation.threshold,
    )
    return ds


def _separation_1d(study, scene, scene_name, samples, ens, wave_speed) -> xr.Dataset:
    sep = study.separation
    thr = sep.threshold
    wave = scene.wave_time
    ratio = Output.ratio(wave, "t_flow").values(ens).values.astype(float, copy=False)
    valid = ens["valid"].values.astype(bool) & np.isfinite(ratio)
    every = bool(valid.all())
    ratio = ratio if every else np.where(valid, ratio, np.nan)
    r = ratio if every else ratio[valid]  # (read only below: the same array serves when every sample is valid)
    names = list(study.inputs(scene_name))
    if r.size == 0:
        raise RuntimeError(f"{scene.label()}: no valid sample; nothing to check")
    qs = np.asarray(sep.quantiles, dtype=float)
    label = f"{wave} / t_flow"
    var = _var_of({"ratio": label, "level": f"{100 * study.sobol.confidence_level:g} %"})
    ds = xr.Dataset(
        coords={
            "sample": cf.var("sample", "sample", samples["sample"].values, VARIABLES),
            "quantile_level": var("quantile_level", "quantile_level", qs),
            "parameter": var("parameter", "parameter", names),
        }
    )
    ds["ratio"] = var("ratio", "sample", ratio, ancillary_variables="valid")
    ds["valid"] = var("valid", "sample", valid)
    ds["status"] = ("sample", ens["status"].values, {**ens["status"].attrs, "units": "1"})
    # the slopes of every sample (fixed or sampled), so the ratio can be read against them
    angles = study.scene(scene_name).sampled(samples)
    n = ratio.size
    for key in ("phi0", "phi1") if scene.kind != "from_rest" else ("phi1",):
        ds[key] = var(key, "sample", np.broadcast_to(np.asarray(getattr(angles, key), dtype=float), (n,)).copy())
    ds["threshold"] = var("threshold", (), float(thr))
    ds["max_ratio"] = var("max_ratio", (), float(r.max()))
    ds["ratio_quantile"] = var("ratio_quantile", "quantile_level", np.quantile(r, qs))
    _add_shares(ds, study, ratio, valid, samples, var)
    ds["n_valid"] = var("n_valid", (), int(r.size))
    ds["n_invalid"] = var("n_invalid", (), int((~valid).sum()))
    ds["claim_holds"] = var("claim_holds", (), bool(r.max() < thr))
    k = min(sep.n_worst, r.size)
    order = worst_rows(ratio if every else np.where(valid, ratio, -np.inf), k)
    ds = ds.assign_coords(worst=var("worst", "worst", np.arange(k)))
    ds["worst_ratio"] = var("worst_ratio", "worst", ratio[order])
    ds["worst_sample"] = var("worst_sample", "worst", samples["sample"].values[order])
    ds["worst_parameters"] = var(
        "worst_parameters", ("worst", "parameter"), np.stack([samples[n].values[order] for n in names], axis=1)
    )
    nb = sep.bins
    ds = ds.assign_coords(bin=var("bin", "bin", np.arange(nb)))
    lo, hi, mx = equal_count_bins(samples, names, valid, r, nb)
    ds["bin_lower"] = var("bin_lower", ("parameter", "bin"), lo)
    ds["bin_upper"] = var("bin_upper", ("parameter", "bin"), hi)
    ds["max_ratio_in_bin"] = var("max_ratio_in_bin", ("parameter", "bin"), mx)
    above = valid & (ratio > thr)
    ex_lo, ex_hi = exceedance_region(samples, names, above)
    ds["exceed_min"] = var("exceed_min", "parameter", ex_lo)
    ds["exceed_max"] = var("exceed_max", "parameter", ex_hi)
    region = failure_region(study, scene_name, samples, above, valid)
    ds = ds.merge(region_dataset(region))
    tag = f"{scene.label()}" + (f" [{wave_speed}]" if wave_speed else "")
    ds.attrs["verdict"] = verdict_line(ds, tag, label, names, input_units(study, scene_name), study.N)
    if "full_reason" in ens:
        ds = _audit(scene, samples, ens, ds, names)
    return ds


def equal_count_bins(samples: xr.Dataset, names: list[str], valid: np.ndarray, r: np.ndarray, nb: int):
    """Per input, the edges of ``nb`` equal-count bins of its valid samples (lower, upper: (inputs, nb)) and
    the largest ratio ``r`` (the valid samples' ratios) in each bin (-inf where a bin is empty)."""
    lo = np.empty((len(names), nb))
    hi = np.empty((len(names), nb))
    mx = np.full((len(names), nb), -np.inf)  # an empty bin's maximum
    every = bool(valid.all())  # then the inputs themselves, not a copy of each
    levels = np.linspace(0, 1, nb + 1)
    for i, n in enumerate(names):
        x = samples[n].values if every else samples[n].values[valid]
        edges = np.quantile(x, levels)
        lo[i], hi[i] = edges[:-1], edges[1:]
        np.maximum.at(mx[i], _bin_of(edges, x), r)  # one pass, not one per bin
    return lo, hi, mx


def _bin_of(edges: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The bin of each value of ``x`` between ``edges``: the last bin takes the upper edge."""
    which = np.searchsorted(edges, x, side="right")
    which -= 1
    return np.clip(which, 0, edges.size - 2, out=which)


def _var_of(fill: dict):
    """``var(name, dims, values, **extra)``: a separation.nc variable, its attributes from
    :data:`~.attrs.SEPARATION_VARIABLES` with ``fill`` (the ratio's label, the confidence level)."""
    return lambda name, dims, values, **extra: cf.var(name, dims, values, SEPARATION_VARIABLES, fill=fill, **extra)


def _add_shares(ds, study, ratio, valid, samples, var) -> None:
    """The fraction above the threshold with its interval, and the Sobol' blocks with an invalid sample
    (in place; ``var`` as :func:`_var_of` makes it)."""
    thr = study.separation.threshold
    frac, half = fraction_above(ratio, valid, thr, samples, study.sobol.confidence_level)
    ds["fraction_above_threshold"] = var("fraction_above_threshold", (), frac)
    ds["fraction_above_threshold_conf"] = var("fraction_above_threshold_conf", (), half)
    n_dropped = dropped_blocks(valid, samples)
    ds["n_blocks_dropped"] = var("n_blocks_dropped", (), n_dropped)
    ds["dropped_fraction"] = var("dropped_fraction", (), n_dropped / study.N)


def worst_rows(key: np.ndarray, k: int) -> np.ndarray:
    """The rows of the ``k`` largest values of ``key``, largest first, ties in row order: the same rows on
    every machine (an unstable sort orders exact ties, which the ratios have, by the CPU's sort kernel),
    in O(n) (a partition, then a sort of the candidates alone)."""
    n = key.size
    cand = np.arange(n) if k >= n else np.flatnonzero(key >= np.partition(key, n - k)[n - k])
    return cand[np.lexsort((cand, -key[cand]))][:k]


def verdict_line(ds: xr.Dataset, tag: str, label: str, names: list[str], units: list[str], N: int) -> str:
    """The one-line verdict of a 1-D separation dataset: holds or fails, where it fails (the PRIM boxes)
    and on what share of the samples (with its interval), which inputs decide the failure, the largest
    ratio, the samples it rests on, the worst case."""
    holds, frac, half = (
        bool(ds["claim_holds"]),
        float(ds["fraction_above_threshold"]),
        float(ds["fraction_above_threshold_conf"]),
    )
    n_valid, thr = int(ds["n_valid"]), float(ds["threshold"])
    worst = ", ".join(f"{n} = {v:.4g}" for n, v in zip(names, ds["worst_parameters"].values[0], strict=True))
    share = f"{100 * frac:.2f}" + (f" ± {100 * half:.2f}" if np.isfinite(half) else "") + " %"
    region = ""
    if not holds and frac == 1.0:
        region = f" fails everywhere (in all {n_valid} valid samples);"
    elif not holds:
        where = region_text(ds, names, units)
        region = f" {where}, in {share} of the valid samples; {decided_text(ds, names)};"
    dropped = dropped_text(int(ds["n_blocks_dropped"]), N)
    return (
        f"{tag}: claim {'HOLDS' if holds else 'FAILS'}:{region} max {label} = {float(ds['max_ratio']):.3g}"
        f" {'<' if holds else '>='} threshold {thr:g} over {n_valid} valid samples{', ' + dropped if dropped else ''}"
        f" ({share} above; worst at {worst})"
    )


def fraction_above(ratio, valid, threshold: float, samples: xr.Dataset, confidence_level: float) -> tuple[float, float]:
    """The fraction of valid samples whose ratio exceeds ``threshold`` (an estimate of the probability
    that a point of the box breaks the claim) and the half-width of its Student-t interval over the
    design's independent scramblings (``samples["replicate"]``; NaN with one). Each row of a scrambled
    Sobol' design is uniform on the box, so each replicate's fraction is unbiased and the R fractions
    are i.i.d.; the estimate pools them (above / valid over all rows), its interval is the replicate
    spread of the linearised ratio, as for the indices (:func:`granular.study.replicate_indices`)."""
    above = valid & (ratio > threshold)  # NaN > threshold is False
    est = float(np.count_nonzero(above) / np.count_nonzero(valid))
    a, v = _per_replicate(samples, above), _per_replicate(samples, valid)
    R = a.size
    if R < 2:
        return est, float("nan")
    resid = (a - est * v) / v.mean()
    t = t_quantile(0.5 + confidence_level / 2, R - 1)
    return est, float(t * resid.std(ddof=1) / np.sqrt(R))


def _per_replicate(samples: xr.Dataset, flags: np.ndarray) -> np.ndarray:
    """The count of true ``flags`` in each replicate (float; one replicate without ``replicate`` or a layout)."""
    if "replicate" in samples:
        rep = samples["replicate"].values
        return np.bincount(rep, weights=flags.astype(float), minlength=int(rep.max()) + 1)
    if (layout := design_layout(samples)) is not None:  # replicates are contiguous runs of equal length
        return np.count_nonzero(flags.reshape(layout[1], -1), axis=1).astype(float)
    return np.array([float(np.count_nonzero(flags))])


def dropped_blocks(valid: np.ndarray, samples: xr.Dataset) -> int:
    """Sobol' blocks with a sample that is not valid (what ``invalid_samples: drop`` drops from the indices)."""
    if "block" in samples:
        return int(np.unique(samples["block"].values[~valid]).size)
    if (layout := design_layout(samples)) is not None:
        return int(np.count_nonzero(~valid.reshape(-1, layout[0]).all(axis=1)))
    return 0


def exceedance_region(samples: xr.Dataset, names: list[str], above: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per input, the smallest and largest value among the samples ``above`` the threshold (NaN where none is)."""
    if not above.any():
        return np.full(len(names), np.nan), np.full(len(names), np.nan)
    picked = [samples[n].values[above] for n in names]
    return np.array([float(x.min()) for x in picked]), np.array([float(x.max()) for x in picked])


_EXTREMES = ("max_abs_difference_t_flow", "max_rel_difference_t_flow", "min_t_bed_over_t_wave", "max_t_bed_over_t_wave")


def _audit(scene, samples, ens, ds, names) -> xr.Dataset:
    """The audit of fidelity adaptive or full, added to a separation dataset (in place and returned).

    Over every sample the full model ran on: the share of samples, the count per reason, the
    largest |t_flow(full) - t_flow(reduced)| (absolute and relative to the reduced value), and the
    time the bed took to reach mu_b = alpha against the paper's estimate t_e or t_d
    (t_bed / t_wave: min, median, max), with the samples and parameter values of the extremes.
    """
    wave = scene.wave_time
    full = ens["fidelity_used"].values == Fidelity.FULL
    ran = full & np.isfinite(ens["t_flow"].values) & np.isfinite(ens["t_flow_reduced"].values)
    reason = ens["full_reason"].values.astype(np.int64)
    diff = np.where(ran, ens["t_flow"].values - ens["t_flow_reduced"].values, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.abs(diff) / ens["t_flow_reduced"].values
        bed = np.where(ran, ens["t_bed"].values / ens[wave].values, np.nan)
    n = full.size
    k = int(ran.sum())
    pick = [np.abs(diff), rel, -bed, bed]
    idx = [int(np.nanargmax(v)) if k else -1 for v in pick]
    value = [float(np.abs(diff)[i]) if k else np.nan for i in idx[:1]]
    value += [
        float(rel[idx[1]]) if k else np.nan,
        float(bed[idx[2]]) if k else np.nan,
        float(bed[idx[3]]) if k else np.nan,
    ]
    values = {
        "t_flow_difference": ("sample", diff),
        "t_bed_over_t_wave": ("sample", bed),
        "n_full": ((), int(full.sum())),
        "share_full": ((), float(full.mean())),
        "n_full_by_reason": ("reason", [int(np.sum(full & (reason & bit > 0))) for bit in FULL_REASONS]),
        "n_bed_lags": ((), int(np.sum(full & ens["bed_lags"].values.astype(bool)))),
        "escalated": ((), bool(np.any(reason & Reason.BED_LAG_ESCALATION))),
        "audit_extreme_value": ("extreme", value),
        "audit_extreme_sample": ("extreme", np.array([samples["sample"].values[i] if i >= 0 else -1 for i in idx])),
        "audit_extreme_parameters": (
            ("extreme", "parameter"),
            np.array([[samples[p].values[i] if i >= 0 else np.nan for p in names] for i in idx]),
        ),
        "t_bed_over_t_wave_median": ((), float(np.nanmedian(bed)) if k else np.nan),
    }
    ds = ds.assign_coords(
        reason=cf.var("reason", "reason", list(FULL_REASONS.values()), VARIABLES),
        extreme=cf.var("extreme", "extreme", list(_EXTREMES), VARIABLES),
    )
    ds["fidelity_used"] = ("sample", ens["fidelity_used"].values, dict(ens["fidelity_used"].attrs))
    for name, (dims, v) in values.items():
        ds[name] = cf.var(name, dims, v, VARIABLES, fill={"wave": wave})
    by = ", ".join(f"{c} {r}" for r, c in zip(FULL_REASONS.values(), ds["n_full_by_reason"].values, strict=True) if c)
    text = f"full model on {int(full.sum())}/{n} samples ({100 * full.mean():.2f} %: {by or 'none'})"
    if k:
        text += (
            f", max |t_flow full - reduced| = {value[0]:.3g} (relative {value[1]:.3g}),"
            f" t_bed/{wave} = {value[2]:.5g} .. {float(np.nanmedian(bed)):.5g} .. {value[3]:.5g} (min, median, max)"
        )
        if int(ds["n_bed_lags"]):
            text += f", bed lags in {int(ds['n_bed_lags'])}"
    ds.attrs["verdict"] += f"; {text}"
    ds.attrs["audit"] = text
    return ds


def verdict(ds: xr.Dataset) -> str:
    """The one-line verdict of a separation dataset."""
    return ds.attrs["verdict"]


def claim_holds(ds: xr.Dataset) -> bool:
    """Whether the claim holds in every entry of a separation dataset's ``claim_holds``."""
    return bool(np.all(ds["claim_holds"].values))
