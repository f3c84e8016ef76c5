"""The separation check: the paper's claim t_wave / t_flow < threshold per sample, where the worst cases
lie in parameter space, the audit of the full model's runs, and the one-line verdict.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import xarray as xr

from .. import cf
from . import separation_partials as sp
from .attrs import FULL_REASONS, SEPARATION_VARIABLES, VARIABLES, design_attrs, dropped_text, effect_order
from .failure_region import (
    decided_text,
    failure_indices,
    failure_region,
    input_units,
    region_dataset,
    region_text,
)
from .outputs import join_wave_speeds, per_wave_speed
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


def separation(study: Study, scene_name: str, samples: xr.Dataset, ensemble: xr.Dataset) -> xr.Dataset:
    """The paper's claim per sample: the wave time t_e or t_d over the flux relaxation time t_flow.

    Holds the ratio of the kept samples (``granular.study.separation_partials``: all of them up to
    its ``KEPT_SAMPLES`` rows; NaN where not valid, with ``valid`` and ``status`` saying why), and over
    every sample its maximum, the fraction above ``separation.threshold``, the ``n_worst`` largest
    ratios with their parameter values and, per parameter, the largest ratio in each of ``bins``
    equal-probability bins (where in parameter space the worst cases lie); its quantiles and the failure
    region's boxes over the kept samples. ``claim_holds`` is 1 when the maximum ratio is below the
    threshold; the one-line ``verdict`` attribute says so.
    """
    scene = study.scene(scene_name).scene

    def one(ens, wave_speed):
        s = sp.summarise(study, scene_name, samples, ens, indicator=False)
        ratio, valid = sp.ratio_and_valid(scene, ens)
        indices = failure_indices(study, scene_name, valid & (ratio > study.separation.threshold), valid)
        return separation_dataset(study, scene_name, s, indices, wave_speed)

    ds = per_wave_speed(ensemble, one, joined=_JOINED)
    return _with_attrs(ds, study, scene_name, ensemble.attrs.get("effects", ""))


def separation_from_partials(study: Study, scene_name: str, parts: Iterable[xr.Dataset]) -> xr.Dataset:
    """:func:`separation` from the shards' summaries (separation_partials/NNN.nc), read one at a time in
    row order: the memory of two summaries, whatever N. Needs ``sobol.interval: replicates`` (the failure
    indicator's indices come from the shards' sums)."""
    merged, ran, speeds = {}, [], None
    for part in parts:
        ran += [e.strip() for e in part.attrs.get("effects", "").split(",") if e.strip()]
        speeds = part["wave_speed"] if "wave_speed" in part.dims else None
        for w in [None] if speeds is None else speeds.values.tolist():
            s = sp.summary_of(part if w is None else part.sel(wave_speed=w, drop=True))
            merged[w] = s if w not in merged else sp.combine(merged[w], s, study.separation.n_worst)
    rows = study.N * study.block_size(scene_name)
    for s in merged.values():
        if s.n_valid + s.n_invalid != rows:
            raise ValueError(f"the summaries hold {s.n_valid + s.n_invalid} samples, not the design's {rows}")
    parts_1d = [
        separation_dataset(study, scene_name, s, sp.partial_failure_indices(study, scene_name, s), w)
        for w, s in merged.items()
    ]
    ds = join_wave_speeds(parts_1d, speeds, _JOINED)
    return _with_attrs(ds, study, scene_name, ", ".join(effect_order(ran)))


_JOINED = {"verdict": " | ".join, "audit": " | ".join}


def _with_attrs(ds: xr.Dataset, study: Study, scene_name: str, effects: str) -> xr.Dataset:
    ds.attrs.update(
        **design_attrs(study, study.scene(scene_name).scene, scene_name, effects),
        threshold=study.separation.threshold,
        kept_samples=sp.KEPT_SAMPLES,
    )
    return ds


def separation_dataset(
    study: Study, scene_name: str, s: sp.SeparationSummary, indices: xr.Dataset, wave_speed: str | None
) -> xr.Dataset:
    """separation.nc at one wave speed from the summary ``s`` of the whole design and the failure
    indicator's ``indices``."""
    scene = study.scene(scene_name).scene
    sep = study.separation
    thr = sep.threshold
    names = list(study.inputs(scene_name))
    if s.n_valid == 0:
        raise RuntimeError(f"{scene.label()}: no valid sample; nothing to check")
    label = f"{scene.wave_time} / t_flow"
    var = _var_of({"ratio": label, "level": f"{100 * study.sobol.confidence_level:g} %"})
    kept = s.kept.drop_vars("kept_key")
    ok = kept["valid"].values.astype(bool)
    qs = np.asarray(sep.quantiles, dtype=float)
    ds = kept.assign_coords(
        quantile_level=var("quantile_level", "quantile_level", qs), parameter=var("parameter", "parameter", names)
    )
    ds["threshold"] = var("threshold", (), float(thr))
    ds["max_ratio"] = var("max_ratio", (), float(s.worst_ratio[0]))
    ds["ratio_quantile"] = var("ratio_quantile", "quantile_level", np.quantile(kept["ratio"].values[ok], qs))
    frac, half = sp.fraction_above(s.above_per_replicate, s.valid_per_replicate, study.sobol.confidence_level)
    ds["fraction_above_threshold"] = var("fraction_above_threshold", (), frac)
    ds["fraction_above_threshold_conf"] = var("fraction_above_threshold_conf", (), half)
    ds["n_blocks_dropped"] = var("n_blocks_dropped", (), s.n_blocks_dropped)
    ds["dropped_fraction"] = var("dropped_fraction", (), s.n_blocks_dropped / study.N)
    ds["n_valid"] = var("n_valid", (), s.n_valid)
    ds["n_invalid"] = var("n_invalid", (), s.n_invalid)
    ds["claim_holds"] = var("claim_holds", (), bool(s.worst_ratio[0] < thr))
    k = min(sep.n_worst, s.n_valid)
    ds = ds.assign_coords(worst=var("worst", "worst", np.arange(k)))
    ds["worst_ratio"] = var("worst_ratio", "worst", s.worst_ratio[:k])
    ds["worst_sample"] = var("worst_sample", "worst", s.worst_sample[:k])
    ds["worst_parameters"] = var("worst_parameters", ("worst", "parameter"), s.worst_parameters[:k])
    edges = sp.study_bin_edges(study, scene_name)
    ds = ds.assign_coords(bin=var("bin", "bin", np.arange(sep.bins)))
    ds["bin_lower"] = var("bin_lower", ("parameter", "bin"), edges[:, :-1])
    ds["bin_upper"] = var("bin_upper", ("parameter", "bin"), edges[:, 1:])
    ds["max_ratio_in_bin"] = var("max_ratio_in_bin", ("parameter", "bin"), s.bin_max)
    ds["exceed_min"] = var("exceed_min", "parameter", np.where(np.isfinite(s.exceed_min), s.exceed_min, np.nan))
    ds["exceed_max"] = var("exceed_max", "parameter", np.where(np.isfinite(s.exceed_max), s.exceed_max, np.nan))
    x = np.stack([kept[n].values[ok] for n in names], axis=1)
    region = failure_region(study, scene_name, indices, x, kept["ratio"].values[ok] > thr)
    ds = ds.merge(region_dataset(region))
    tag = f"{scene.label()}" + (f" [{wave_speed}]" if wave_speed else "")
    ds.attrs["verdict"] = verdict_line(ds, tag, label, names, input_units(study, scene_name), study.N)
    if s.audit is not None:
        ds = _audit(scene, s.audit, ds)
    return ds


def _var_of(fill: dict):
    """``var(name, dims, values, **extra)``: a separation.nc variable, its attributes from
    :data:`~.attrs.SEPARATION_VARIABLES` with ``fill`` (the ratio's label, the confidence level)."""
    return lambda name, dims, values, **extra: cf.var(name, dims, values, SEPARATION_VARIABLES, fill=fill, **extra)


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


def _audit(scene, a: sp.Audit, ds: xr.Dataset) -> xr.Dataset:
    """The audit of fidelity adaptive or full, added to a separation dataset (in place and returned).

    Over every sample the full model ran on: the share of samples, the count per reason, the
    largest |t_flow(full) - t_flow(reduced)| (absolute and relative to the reduced value), and the
    time the bed took to reach mu_b = alpha against the paper's estimate t_e or t_d
    (t_bed / t_wave: min, max, and the median over the kept samples), with the samples and parameter
    values of the extremes.
    """
    wave = scene.wave_time
    value = a.values()
    bed = ds["t_bed_over_t_wave"].values
    ran = bool(a.extreme_sample[0] >= 0)
    median = float(np.nanmedian(bed)) if ran and not np.isnan(bed).all() else np.nan
    values = {
        "n_full": ((), a.n_full),
        "share_full": ((), a.n_full / a.n_rows),
        "n_full_by_reason": ("reason", a.n_full_by_reason),
        "n_bed_lags": ((), a.n_bed_lags),
        "escalated": ((), a.escalated),
        "audit_extreme_value": ("extreme", value),
        "audit_extreme_sample": ("extreme", a.extreme_sample),
        "audit_extreme_parameters": (("extreme", "parameter"), a.extreme_parameters),
        "t_bed_over_t_wave_median": ((), median),
    }
    ds = ds.assign_coords(
        reason=cf.var("reason", "reason", list(FULL_REASONS.values()), VARIABLES),
        extreme=cf.var("extreme", "extreme", list(sp.EXTREMES), VARIABLES),
    )
    for name, (dims, v) in values.items():
        ds[name] = cf.var(name, dims, v, VARIABLES, fill={"wave": wave})
    by = ", ".join(f"{c} {r}" for r, c in zip(FULL_REASONS.values(), a.n_full_by_reason, strict=True) if c)
    text = f"full model on {a.n_full}/{a.n_rows} samples ({100 * a.n_full / a.n_rows:.2f} %: {by or 'none'})"
    if ran:
        text += (
            f", max |t_flow full - reduced| = {value[0]:.3g} (relative {value[1]:.3g}),"
            f" t_bed/{wave} = {value[2]:.5g} .. {median:.5g} .. {value[3]:.5g} (min, median, max)"
        )
        if a.n_bed_lags:
            text += f", bed lags in {a.n_bed_lags}"
    ds.attrs["verdict"] += f"; {text}"
    ds.attrs["audit"] = text
    return ds


def verdict(ds: xr.Dataset) -> str:
    """The one-line verdict of a separation dataset."""
    return ds.attrs["verdict"]


def claim_holds(ds: xr.Dataset) -> bool:
    """Whether the claim holds in every entry of a separation dataset's ``claim_holds``."""
    return bool(np.all(ds["claim_holds"].values))
