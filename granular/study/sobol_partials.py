"""A shard's partial results (partials/NNN.nc) and sobol.nc from them, without the whole ensemble.

:func:`shard_partials` is what a shard job adds beside its model runs: per wave speed, output,
replicate and quarter, the sums of :mod:`granular.study.partials` over the shard's kept blocks, the
invalid samples by status and the non-finite transformed outputs. :func:`partial_indices` combines the
shards' files into the dataset :func:`granular.study.sobol_indices` computes from the ensemble: the same
refusals in the same words, the same indices and intervals to round-off. Its memory is that of the
partial files (O(shards R D^2)), not of N.

Only ``sobol.interval: replicates`` reduces so: the bootstrap resamples rows across the whole design
(one generator's draws of N indices), which no sum over a shard's rows reproduces; a study with the
bootstrap keeps computing sobol.nc from the ensemble.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from .. import cf
from ..flag_codes import STATUS
from . import partials as pt
from .attrs import PARTIAL_VARIABLES, effect_order, transformed
from .design import partials_reduce, shard_blocks
from .estimators import pairs
from .outputs import per_wave_speed, scene_outputs
from .sobol import IndexDesign, OutputIndices, kept_blocks, results_dataset, scene_indices, study_rtol
from .spec import Study

_DIMS = ("output", "replicate", "quarter")


def _var(name: str, dims, values) -> tuple:
    return cf.var(name, dims, values, PARTIAL_VARIABLES)


#: True when sobol.nc can come from the shards' partial sums (``sobol.interval: replicates``).
reduces = partials_reduce


def _replicates(study: Study) -> int:
    return study.sobol.R if reduces(study) else 1


def shard_partials(study: Study, scene_name: str, ensemble: xr.Dataset, shard: int) -> xr.Dataset:
    """The partial results of shard ``shard``'s model runs ``ensemble`` (its rows, in memory)."""
    blocks = shard_blocks(study, shard)
    ds = per_wave_speed(ensemble, lambda ens, _: _shard_1d(study, scene_name, ens, blocks.start))
    ds.attrs.update(
        effects=ensemble.attrs.get("effects", ""),
        shard=shard,
        first_block=blocks.start,
        n_blocks=blocks.stop - blocks.start,
        N=study.N,
        replicates=_replicates(study),
    )
    return ds


def _shard_1d(study: Study, scene_name: str, ens: xr.Dataset, first_block: int) -> xr.Dataset:
    scene = study.scene(scene_name).scene
    names = list(study.design_names(scene_name))
    D, step, R = len(names), study.block_size(scene_name), _replicates(study)
    outputs = scene_outputs(scene, study.fidelity, study.sobol.transform, study.sobol.outputs)
    raw = {o.name: o.values(ens).values for o in outputs}
    n_blocks = ens.sizes["sample"] // step
    keep = kept_blocks(ens, outputs, n_blocks, step, raw)
    sums, nonfinite, labels = [], [], []
    for o in outputs:
        y = raw.pop(o.name)
        if study.sobol.transform == "log10":
            with np.errstate(divide="ignore", invalid="ignore"):
                y = np.log10(y)
        nonfinite.append(int((~np.isfinite(y.reshape(n_blocks, step)[keep])).sum()))
        sums.append(pt.shard_sums(y, keep, first_block, study.N, R, D, study.second_order))
        labels.append(transformed(o.name, study.sobol.transform))
    stacked = pt.stack(sums)
    codes = np.array(list(STATUS), dtype=np.int8)
    bad = ens["status"].values[~ens["valid"].values.astype(bool)]
    coords = {
        "output": _var("output", "output", labels),
        "replicate": _var("replicate", "replicate", np.arange(R)),
        "quarter": _var("quarter", "quarter", np.arange(pt.QUARTERS)),
        "column": _var("column", "column", np.arange(step)),
        "parameter": _var("parameter", "parameter", names),
        "pair": _var("pair", "pair", np.arange(len(pairs(D, study.second_order)[0]))),
        "status": _var("status", "status", codes),
    }
    data = {k: _var(k, (*_DIMS, *trailing), stacked[k]) for k, trailing in pt.FIELDS.items()}
    data["n_nonfinite"] = _var("n_nonfinite", "output", np.array(nonfinite))
    data["invalid_status_count"] = _var("invalid_status_count", "status", (bad[:, None] == codes).sum(axis=0))
    return xr.Dataset(data, coords=coords)


def partial_indices(study: Study, scene_name: str, parts: Sequence[xr.Dataset], progress=None) -> xr.Dataset:
    """sobol.nc's dataset from the shards' :func:`shard_partials` (``sobol.interval: replicates``)."""
    if not reduces(study):
        raise ValueError(f"sobol.interval = {study.sobol.interval!r}: the bootstrap does not reduce over shards")
    blocks = sorted((int(p.attrs["first_block"]), int(p.attrs["n_blocks"])) for p in parts)
    if [b for b, _ in blocks] != list(np.cumsum([0] + [n for _, n in blocks[:-1]])) or sum(
        n for _, n in blocks
    ) != study.N:
        raise ValueError(f"the partial files' blocks {blocks} do not cover the design's {study.N} once")
    stacked = xr.concat(list(parts), "shard", data_vars="all", coords="minimal", compat="override", join="override")
    # the effects that ran in any shard, as gather writes them into ensemble.nc
    ran = (e.strip() for p in parts for e in p.attrs.get("effects", "").split(",") if e.strip())
    stacked.attrs["effects"] = ", ".join(effect_order(ran))
    return scene_indices(study, scene_name, stacked, lambda p, _: _indices_1d(study, scene_name, p, progress))


def _indices_1d(study: Study, scene_name: str, p: xr.Dataset, progress) -> xr.Dataset:
    scene = study.scene(scene_name).scene
    N, D, so = study.N, p.sizes["parameter"], study.second_order
    kept = int(p["n_kept"].isel(output=0).sum())
    dropped = N - kept
    if dropped and study.invalid_samples == "refuse":
        counts = p["invalid_status_count"].sum("shard")
        why = ", ".join(
            f"{int(c)} x {STATUS.get(int(k), str(k))}"
            for k, c in zip(counts["status"].values, counts.values, strict=True)
            if c
        )
        raise RuntimeError(
            f"{scene.label()}: {dropped} of {N} Sobol' blocks hold invalid samples ({why or 'non-finite outputs'});"
            " set invalid_samples: drop to drop those blocks, or narrow the parameter box"
        )
    outputs = [str(o) for o in p["output"].values]
    for o, bad in zip(outputs, p["n_nonfinite"].sum("shard").values, strict=True):
        if bad:
            raise RuntimeError(f"{scene.label()}: log10 of {o} is not finite in {int(bad)} samples")
    cells = {k: p[k].transpose("output", "shard", "replicate", "quarter", ...).values for k in pt.FIELDS}
    try:
        pt.check_counts({"n_kept": cells["n_kept"][0]}, N)
        results = []
        for i, name in enumerate(outputs):
            one = {k: v[i] for k, v in cells.items()}
            full, conv, mean, variance = pt.output_indices(one, N, D, so, study.sobol.confidence_level)
            results.append(OutputIndices(name, full, tuple(conv), mean, variance))
            if progress is not None:
                progress(f"Sobol' indices of {name} ({i + 1}/{len(outputs)} outputs, from {p.sizes['shard']} shards)")
    except ValueError as err:
        raise RuntimeError(f"{scene.label()}: {err}") from err
    n_kept = cells["n_kept"][0]
    used = [int(n_kept[:, :, :q].sum()) for q in (1, 2, pt.QUARTERS)]
    names = tuple(str(n) for n in p["parameter"].values)
    design = IndexDesign(
        names,
        N,
        so,
        None,
        {},
        "replicates",
        study.sobol.R,
        study.sobol.confidence_level,
        study.sobol.bootstrap,
        study.seed,
    )
    return results_dataset(results, design, used, study_rtol(study))
