"""Evaluation of a design: the model on every sample of a shard, adaptive fidelity, and the gather of shards.

Fidelity ``adaptive`` runs the reduced model everywhere and the full model on whole Sobol' blocks
where it matters (:func:`full_reasons`); :func:`splice_full` puts the full model's answers into
the reduced results, the one place where the two meet.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import xarray as xr

from .. import cf, units
from ..flag_codes import Fidelity, Reason
from ..model import VALID_STATUS, timescales
from ..parameters import Parameters
from ..scenes import Scene
from .attrs import COUNTERS, FIDELITY_CODES, FULL_REASONS, VARIABLES, effect_order
from .design import model_parameters
from .outputs import scene_effects, scene_variables
from .spec import Study


def evaluate(
    study: Study,
    scene_name: str,
    samples: xr.Dataset,
    *,
    audit_samples: xr.Dataset | None = None,
    chunk: int = 16384,
    progress: Callable[[str], None] | None = None,
    label: str = "",
) -> xr.Dataset:
    """Run the model over ``samples`` (all rows, or one shard of them) for scene ``scenes.<scene_name>``.

    Returns the variables of :func:`scene_variables` on dim ``sample`` (with the samples' ``sample``
    coordinate) and, for deposition scenes, a leading ``wave_speed`` dim with one entry per
    configured wave speed. ``fidelity_used`` says which fidelity produced each sample.

    Fidelity ``full`` runs the full model on every valid sample and keeps the reduced answer as
    ``t_flow_reduced``. Fidelity ``adaptive`` runs the reduced model everywhere and the full model
    (bits of ``full_reason``) on every Sobol' block with a sample whose t_wave / t_flow exceeds
    ``adaptive.threshold``, on the seeded audit subsample of whole blocks, and on every sample when the audit shows the bed not keeping up with the slow
    manifold (:func:`bed_lags`) where the ratio said it would: then the ratio is not a guard this
    scene can trust. The audit is decided on ``audit_samples`` (the whole design; default
    ``samples``), so every shard of a design takes the same decision. ``progress`` (if given)
    receives a line every ``progress_seconds``.
    """
    sc = study.scene(scene_name)
    scene = sc.sampled(samples)
    speeds = None if sc.wave_speeds is None else list(sc.wave_speeds)
    params = model_parameters(study, samples)
    audit_from = samples if audit_samples is None else audit_samples
    n = samples.sizes["sample"]  # not params.size: a study whose only uncertain input is a slope has scalar parameters
    # chunks of whole blocks: the full model runs on whole Sobol' blocks
    step = study.block_size(scene_name)
    # each chunk pays the datasets built around the kernels and holds its temporaries: larger chunks
    # save little CPU and raise the peak (docs/performance.md)
    chunk = max(1, chunk // step) * step
    t0 = last = time.perf_counter()
    total = n * (len(speeds) if speeds else 1)
    done = 0
    parts, escalated, counts = [], [], dict.fromkeys(COUNTERS, 0)
    for ws in speeds or ["isothermal"]:
        escalate = study.fidelity == "adaptive" and audit_escalates(study, sc.sampled(audit_from), audit_from, ws)
        escalated.append(int(escalate))
        chunks = []
        for start in range(0, n, chunk):
            sub = take_parameters(params, slice(start, min(start + chunk, n)))
            rows = slice(start, start + chunk)
            ds, c = _evaluate_chunk(
                study, scene.take(rows), sub, ws, samples["audit"].values[rows], samples["block"].values[rows], escalate
            )
            chunks.append(ds)
            for k in counts:
                counts[k] += c[k]
            done += len(samples["block"].values[rows])
            now = time.perf_counter()
            if progress is not None and (now - last >= study.progress_seconds or done == total) and now - t0 > 1.0:
                rate = done / (now - t0)
                progress(
                    f"{label}{done}/{total} samples ({100 * done / total:.0f} %), {now - t0:.1f} s,"
                    f" ETA {(total - done) / rate:.1f} s"
                )
                last = now
        ds = xr.concat(chunks, dim="sample", data_vars="all", coords="minimal", compat="override", join="override")
        parts.append(ds)
    if speeds is None:
        out = parts[0]
    else:
        out = xr.concat(parts, dim="wave_speed", data_vars="all", coords="minimal", compat="override", join="override")
        out = out.assign_coords(wave_speed=cf.var("wave_speed", "wave_speed", speeds, VARIABLES))
    out = out.assign_coords(sample=samples["sample"].values)
    out["sample"].attrs.update(cf.attrs("sample", VARIABLES))
    for name in sc.angles:  # the scene's uncertain slopes, beside the results
        out[name] = ("sample", samples[name].values, dict(samples[name].attrs))
    for name in out.data_vars:
        out[name].attrs.setdefault("units", "1")
        out[name].attrs.setdefault("long_name", name)
    used = {Fidelity(int(c)).meaning for c in np.unique(out["fidelity_used"].values)}
    if study.fidelity in ("adaptive", "full"):
        used.add("reduced")  # t_flow_reduced: the slow manifold ran on every sample
    out.attrs = {
        "scene": sc.scene.label(),  # the box's label, not the shard's
        "scene_name": scene_name,
        "scene_kind": scene.kind,
        "regime": scene.regime,
        "fidelity": study.fidelity,
        "effects": ", ".join(scene_effects(scene, study, used)),
        "time_units": units.TIME_SCALE,
    }
    if study.fidelity in ("adaptive", "full"):
        out.attrs["rtol"] = study.rtol
        out.attrs.update(counts)
    if study.fidelity == "adaptive":
        out.attrs["escalated"] = escalated if speeds is not None and len(speeds) > 1 else escalated[0]
    if speeds is not None:
        out.attrs["wave_speed"] = ", ".join(speeds)
    return out


def audit_escalates(study: Study, scene: Scene, samples: xr.Dataset, wave_speed: str) -> bool:
    """True when the full model, on an audit sample whose ratio is at or below ``adaptive.threshold``,
    shows the bed not keeping up with the slow manifold (:func:`bed_lags`). ``scene`` carries the
    angles of every row of ``samples`` (or fixed angles)."""
    idx = np.flatnonzero(samples["audit"].values)
    if not idx.size:
        return False
    params = model_parameters(study, samples.isel(sample=idx))
    scene = scene.take(idx)
    red = timescales(scene, params, wave_speed=wave_speed, fidelity="reduced", refuse_broken_regime=False)
    thr = study.adaptive.threshold
    wave = red[scene.wave_time]
    with np.errstate(invalid="ignore"):
        quiet = red["valid"].values & ((wave / red["t_flow"]).values <= thr)
    if not quiet.any():
        return False
    full = full_model_on(study, scene, params, np.flatnonzero(quiet), wave_speed)
    return bool(bed_lags(scene, full, thr).any())


def full_model_on(study: Study, scene: Scene, params: Parameters, rows: np.ndarray, wave_speed: str) -> xr.Dataset:
    """The full model on some rows of a design: statuses, not refusals, for rows that break the scene's
    regime (invalid samples are the study's to drop, not a mistake in the call)."""
    return timescales(
        scene.take(rows),
        take_parameters(params, rows),
        wave_speed=wave_speed,
        fidelity="full",
        rtol=study.rtol,
        refuse_broken_regime=False,
    )


def gather(shards: list[xr.Dataset], n_samples: int) -> xr.Dataset:
    """Concatenate shard datasets along ``sample``; checks that they cover 0..n_samples-1 once, in order.

    The ``effects`` of the ensemble are those of any shard; the full model's evaluation counts add up
    (:func:`gathered_attrs`).
    """
    if not shards:
        raise ValueError("gather: no shards")
    ds = xr.concat(shards, dim="sample", data_vars="all", coords="minimal", compat="override", join="override")
    ds.attrs = gathered_attrs(shards, n_samples)
    return ds


def check_cover(shards: list[xr.Dataset], n_samples: int) -> None:
    """ValueError unless the shards' ``sample`` coordinates cover 0..n_samples-1 once, in order."""
    if not shards:
        raise ValueError("gather: no shards")
    start = 0
    for sh in shards:  # one shard's coordinate at a time, not all of them at once
        got = sh["sample"].values
        if start + got.size > n_samples or not np.array_equal(got, np.arange(start, start + got.size)):
            break
        start += got.size
    if start != n_samples:
        total = sum(sh.sizes["sample"] for sh in shards)
        raise ValueError(f"gather: the shards cover {total} samples, not 0..{n_samples - 1} exactly once in order")


def gathered_attrs(shards: list[xr.Dataset], n_samples: int) -> dict:
    """The ensemble's global attributes from its shards (opened lazily or not), after checking that
    they cover the design once, in order (:func:`check_cover`)."""
    check_cover(shards, n_samples)
    attrs = dict(shards[0].attrs)
    attrs["shards"] = len(shards)
    attrs["effects"] = ", ".join(
        effect_order(e.strip() for sh in shards for e in sh.attrs.get("effects", "").split(",") if e.strip())
    )
    for k in COUNTERS:
        if k in attrs:
            attrs[k] = int(sum(int(sh.attrs[k]) for sh in shards))
    return attrs


def bed_lags(scene: Scene, full: xr.Dataset, threshold: float) -> np.ndarray:
    """Where a full-model run shows that the bed could not keep up with the slow manifold.

    The full model's own evidence, any of: it failed (status not valid); the bed left the surface
    mu_b = alpha after reaching it (``n_switch`` above :func:`expected_switches`: the manifold moved
    faster than the wave could carry the bed); the bed never reached it (t_bed NaN); or it took
    longer than ``threshold`` t_flow to reach it (the bed transient is not short against the flux
    relaxation, the same "much shorter" as the separation claim).
    """
    valid = full["valid"].values.astype(bool)
    t_bed, t_flow = full["t_bed"].values, full["t_flow"].values
    with np.errstate(invalid="ignore"):
        late = ~(t_bed <= threshold * t_flow)
    return ~valid | (full["n_switch"].values > expected_switches(scene)) | late


def expected_switches(scene: Scene) -> int:
    """Mode changes of a full-model run whose bed keeps up: reaching mu_b = alpha once (and the arrest event)."""
    return 2 if scene.kind == "arrest" else 1


def take_parameters(params: Parameters, rows: slice | np.ndarray) -> Parameters:
    """The ``Parameters`` of some samples: array fields indexed by ``rows``, scalar fields kept."""
    return Parameters(
        **{k: (v[rows] if isinstance(v, np.ndarray) and v.ndim else v) for k, v in params.as_dict().items()}
    )


def full_reasons(study: Study, scene: Scene, reduced: xr.Dataset, audit, blocks, escalate: bool) -> np.ndarray:
    """Why the full model runs on each sample (bits of :data:`FULL_REASONS`; 0: it does not).

    Fidelity full: every valid sample. Adaptive: a ratio above ``adaptive.threshold``, the audit
    subsample, everywhere when the audit escalated; a block's reasons apply to all its rows (the
    Sobol' differences within a block stay at one fidelity).
    """
    valid = reduced["valid"].values.astype(bool)
    reason = np.zeros(valid.size, dtype=np.int8)
    if study.fidelity == "full":
        reason[valid] |= Reason.FULL_FIDELITY
        return reason
    wave = reduced[scene.wave_time]
    with np.errstate(invalid="ignore"):
        reason[valid & ((wave / reduced["t_flow"]).values > study.adaptive.threshold)] |= Reason.RATIO_ABOVE_THRESHOLD
    reason[valid & audit] |= Reason.AUDIT
    if escalate:
        reason[valid] |= Reason.BED_LAG_ESCALATION
    _, inv = np.unique(blocks, return_inverse=True)
    per_block = np.zeros(inv.max() + 1, dtype=np.int8)
    np.bitwise_or.at(per_block, inv, reason)
    return np.where(valid, per_block[inv], 0).astype(np.int8)


def splice_full(ds: xr.Dataset, full: xr.Dataset, idx: np.ndarray, scene: Scene) -> None:
    """Put the full model's t_flow (and t_arrest), status and validity at rows ``idx`` of ``ds`` (in place)."""
    for name in ["t_flow", "t_arrest"] if scene.kind == "arrest" else ["t_flow"]:
        values = ds[name].values.copy()
        values[idx] = full[name].values
        ds[name] = ("sample", values, full[name].attrs)
    status = ds["status"].values.copy()
    status[idx] = full["status"].values
    ds["status"] = ("sample", status, ds["status"].attrs)
    ds["valid"] = ("sample", np.isin(status, VALID_STATUS), ds["valid"].attrs)


def _evaluate_chunk(study, scene, params, wave_speed, audit, blocks, escalate) -> tuple[xr.Dataset, dict]:
    fidelity = study.fidelity
    base = "closed_form" if fidelity == "closed_form" else "reduced"
    # invalid samples are the study's to drop (invalid_samples), not a mistake in the call
    ds = timescales(scene, params, wave_speed=wave_speed, fidelity=base, refuse_broken_regime=False)
    n = len(audit)
    counts = dict.fromkeys(COUNTERS, 0)
    used = np.full(n, Fidelity.FULL if fidelity == "full" else Fidelity[base.upper()], dtype=np.int8)
    if fidelity in ("adaptive", "full"):
        reason = full_reasons(study, scene, ds, audit, blocks, escalate)
        ds["t_flow_reduced"] = ds["t_flow"].copy()
        ds["t_flow_reduced"].attrs.update(long_name=VARIABLES["t_flow_reduced"].long_name)
        t_bed = np.full(n, np.nan)
        n_switch = np.full(n, -1, dtype=np.int32)
        lags = np.zeros(n, dtype=bool)
        idx = np.flatnonzero(reason)
        if idx.size:
            full = full_model_on(study, scene, params, idx, wave_speed)
            splice_full(ds, full, idx, scene)
            t_bed[idx] = full["t_bed"].values
            n_switch[idx] = full["n_switch"].values
            lags[idx] = bed_lags(scene, full, study.adaptive.threshold)
            used[idx] = Fidelity.FULL
            for k in COUNTERS:
                counts[k] = int(full[k].values.sum())
        _add_full_evidence(ds, t_bed, n_switch, lags, reason)
    flags = {
        "flag_values": np.array(list(FIDELITY_CODES), dtype=np.int8),
        "flag_meanings": " ".join(FIDELITY_CODES.values()),
    }
    ds["fidelity_used"] = cf.var("fidelity_used", "sample", used, VARIABLES, **flags)
    ds = ds[scene_variables(scene, fidelity)]
    ds["status"].attrs["units"] = "1"
    ds["valid"].attrs["units"] = "1"
    return ds, counts


def _add_full_evidence(ds, t_bed, n_switch, lags, reason) -> None:
    """The full model's evidence as variables of ``ds`` (in place): t_bed, n_switch, bed_lags, full_reason."""
    flags = {
        "flag_masks": np.array(list(FULL_REASONS), dtype=np.int8),
        "flag_meanings": " ".join(FULL_REASONS.values()),
    }
    for name, values in {"t_bed": t_bed, "n_switch": n_switch, "bed_lags": lags}.items():
        ds[name] = cf.var(name, "sample", values, VARIABLES)
    ds["full_reason"] = cf.var("full_reason", "sample", reason, VARIABLES, **flags)
