"""Sobol' indices of a scene's outputs: SALib's estimators with Student-t intervals over independent
scramblings (randomized QMC, the default) or SALib's bootstrap, the convergence record on nested
prefixes of the design, and the dummy parameter's noise floor.

:func:`indices_dataset` is generic (any outputs of a Saltelli design, tested on Ishigami);
:func:`sobol_indices` applies it to a scene's ensemble.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .. import cf
from ..flag_codes import STATUS
from .attrs import DROPPED_BIAS_THRESHOLD, DUMMY, ESTIMATOR, SOBOL_VARIABLES, design_attrs, transformed
from .blocks import rows_per_block
from .estimators import ROUNDOFF_RTOL, replicate_indices, salib_indices
from .outputs import Output, per_wave_speed, scene_outputs
from .spec import Study

NOISE_FLOOR_RULE = (
    "index above noise iff index - conf > dummy index + dummy conf (same kind) and index - conf >"
    " roundoff_floor, the largest index that an input the output does not depend on can show when each"
    " output is off by output_rtol (relative): ST 2 rtol^2 q, S1 2 rtol sqrt(q), S2 4 rtol sqrt(q),"
    " q = mean(Y^2) / var(Y)"
)


def sobol_variables(study: Study, scene_name: str) -> list[str]:
    """The ensemble variables :func:`sobol_indices` reads for a scene (its outputs' parts, status, valid)."""
    scene = study.scene(scene_name).scene
    parts = [
        p for o in scene_outputs(scene, study.fidelity, study.sobol.transform, study.sobol.outputs) for p in o.parts
    ]
    return list(dict.fromkeys([*parts, "status", "valid"]))


def kept_blocks(
    ensemble_1d: xr.Dataset, outputs: list[Output], N: int, step: int, values: Mapping[str, np.ndarray] | None = None
) -> np.ndarray:
    """Boolean (N,): blocks whose every row is a valid sample with finite outputs (``values``: the
    outputs' values by name, if computed already)."""
    ok = ensemble_1d["valid"].values.astype(bool)  # a copy: astype copies
    for o in outputs:
        ok &= np.isfinite(o.values(ensemble_1d).values if values is None else values[o.name])
    return ok.reshape(N, step).all(axis=1)


def sobol_indices(study: Study, scene_name: str, ensemble: xr.Dataset, progress=None) -> xr.Dataset:
    """Sobol' indices of the scene's outputs, with CIs (``sobol.interval``), a convergence record and the dummy's noise floor.

    Dims ``output``, ``parameter`` (uncertain parameters then ``dummy``), ``parameter_2`` for S2,
    ``n_base`` (N/4, N/2, N: nested prefixes of the same design) and, for deposition scenes,
    ``wave_speed``. An index is *above the noise* when its lower confidence bound exceeds the
    dummy's upper confidence bound of the same kind (S1, ST or S2).
    """
    scene = study.scene(scene_name).scene
    return scene_indices(study, scene_name, ensemble, lambda ens, _: _sobol_1d(study, scene, scene_name, ens, progress))


def scene_indices(study: Study, scene_name: str, source: xr.Dataset, one) -> xr.Dataset:
    """sobol.nc's dataset: ``one(source_1d, wave_speed)`` (the indices at one wave speed, from an ensemble
    or from the shards' partial sums) at each of the scene's wave speeds, with the study's attributes."""
    scene = study.scene(scene_name).scene
    ds = per_wave_speed(source, one, joined={"n_blocks_dropped": list, "n_blocks_used": list})
    ensemble = source
    dropped = ds.attrs["n_blocks_dropped"]
    dims = "wave_speed" if "wave_speed" in ensemble.dims else ()
    n_dropped = np.asarray(dropped)
    fraction = n_dropped / study.N
    for name, values in (
        ("n_blocks_dropped", n_dropped),
        ("n_blocks_used", study.N - n_dropped),
        ("dropped_fraction", fraction),
        ("indices_biased", fraction > DROPPED_BIAS_THRESHOLD),
    ):
        ds[name] = _var(name, dims, values)
    ds.attrs.update(
        **design_attrs(study, scene, scene_name, ensemble.attrs.get("effects", "")),
        estimator=ESTIMATOR,
        confidence_level=study.sobol.confidence_level,
        interval=study.sobol.interval,
        replicates=study.sobol.R,
        bootstrap_resamples=study.sobol.bootstrap,
        transform=study.sobol.transform,
        second_order=study.second_order,
        invalid_samples=study.invalid_samples,
        dropped_bias_threshold=DROPPED_BIAS_THRESHOLD,
        noise_floor_rule=NOISE_FLOOR_RULE,
    )
    if study.sobol.transform != "none":
        ds["output"].attrs = cf.attrs("output_transformed", SOBOL_VARIABLES, fill={"transform": study.sobol.transform})
    return ds


def _var(name: str, dims, values, **fill) -> tuple:
    """``(dims, values, attrs)`` of a sobol.nc variable, its attributes from :data:`SOBOL_VARIABLES`
    (``name`` a key of the table such as ``{k}_conf``, ``fill`` its fields)."""
    return cf.var(name, dims, values, SOBOL_VARIABLES, fill=fill or None)


def _sobol_1d(study, scene, scene_name, ens, progress=None) -> xr.Dataset:
    names = list(study.design_names(scene_name))  # its uncertain angles are inputs of the design too
    N, step = study.N, study.block_size(scene_name)
    outputs = scene_outputs(scene, study.fidelity, study.sobol.transform, study.sobol.outputs)
    raw = {o.name: o.values(ens).values for o in outputs}  # a ratio computed once, not again for its values
    keep = kept_blocks(ens, outputs, N, step, raw)
    dropped = int(N - keep.sum())
    if dropped and study.invalid_samples == "refuse":
        bad = ~ens["valid"].values.astype(bool)
        codes, counts = np.unique(ens["status"].values[bad], return_counts=True)
        why = (
            ", ".join(f"{c} x {STATUS.get(int(k), str(k))}" for k, c in zip(codes, counts, strict=True))
            or "non-finite outputs"
        )
        raise RuntimeError(
            f"{scene.label()}: {dropped} of {N} Sobol' blocks hold invalid samples ({why});"
            " set invalid_samples: drop to drop those blocks, or narrow the parameter box"
        )
    values = {}
    for o in outputs:
        y = raw.pop(o.name)
        if study.sobol.transform == "log10":
            with np.errstate(divide="ignore", invalid="ignore"):
                y = np.log10(y)
            bad = ~np.isfinite(y.reshape(N, step)[keep])
            if bad.any():
                raise RuntimeError(f"{scene.label()}: log10 of {o.name} is not finite in {int(bad.sum())} samples")
        values[transformed(o.name, study.sobol.transform)] = y
    try:
        return study_indices(study, values, names, keep, progress)
    except ValueError as err:
        raise RuntimeError(f"{scene.label()}: {err}") from err


def study_indices(
    study: Study, values: Mapping[str, np.ndarray], names, keep, progress=None, second_order: bool | None = None
) -> xr.Dataset:
    """:func:`indices_dataset` of ``values`` (outputs of the study's design, in its row order) with the
    study's estimator, interval, confidence level, seed and round-off floor; ``second_order`` False takes
    ``values`` as the first-order rows alone (A, AB_j, B) of a design with S2."""
    return indices_dataset(
        values,
        list(names),
        study.N,
        second_order=study.second_order if second_order is None else second_order,
        bootstrap=study.sobol.bootstrap,
        confidence_level=study.sobol.confidence_level,
        seed=study.seed,
        keep=keep,
        interval=study.sobol.interval,
        replicates=study.sobol.R,
        progress=progress,
        output_rtol=study_rtol(study),
    )


def study_rtol(study: Study) -> float | None:
    """The relative accuracy of the study's outputs: the integrator's ``rtol`` where the full model runs."""
    return study.rtol if study.fidelity in ("full", "adaptive") else None


def indices_dataset(
    values: Mapping[str, np.ndarray],
    names: list[str],
    N: int,
    *,
    second_order: bool = False,
    bootstrap: int = 200,
    confidence_level: float = 0.95,
    seed: int = 0,
    keep: np.ndarray | None = None,
    interval: str = "bootstrap",
    replicates: int = 1,
    progress=None,
    output_rtol: float | None = None,
) -> xr.Dataset:
    """Sobol' indices of several outputs of one Saltelli design, as a Dataset (the core of sobol.nc).

    Parameters
    ----------
    values : mapping output name -> array (N * block size,)
        Model outputs in SALib's row order (blocks of D + 2, or 2 D + 2 with ``second_order``).
    names : list of str
        The D parameter names of the design, the dummy (if any) included as ``"dummy"``.
    N : int
        Base sample size of the design.
    keep : bool array (N,), optional
        Blocks to use (default all); dropped blocks leave N' = keep.sum() base rows.
    interval : "bootstrap" or "replicates"
        ``bootstrap``: SALib's estimators and bootstrap on one design (:func:`salib_indices`).
        ``replicates``: the design is ``replicates`` independent scramblings of N / R base rows
        (``unit_design(..., replicates=R)``) and the interval is Student-t over them
        (:func:`replicate_indices`); the per-replicate indices are kept on dim ``replicate``, and
        each prefix of the convergence record takes the first rows of every replicate.
    progress : callable, optional
        Receives a line per output analysed.
    output_rtol : float, optional
        Relative accuracy of the outputs (e.g. an integrator's ``rtol``); default and lower limit
        ``ROUNDOFF_RTOL``. Sets the round-off floor of the indices (``_noise``).

    Returns
    -------
    xarray.Dataset
        S1, S1_conf, ST, ST_conf (output, parameter), S2, S2_conf (output, parameter, parameter_2)
        when ``second_order``, the convergence record on prefixes N/4, N/2, N (dim ``n_base``), the
        dummy's noise floors, the round-off floors and the ``*_above_noise`` flags.
    """
    keep, R = checked_design(N, keep, interval, replicates)
    prefixes = prefix_sizes(N)
    # a prefix of n base rows: the first n / R rows of every replicate (nested nets of each scrambling)
    prefix_rows = {n: np.arange(N).reshape(R, N // R)[:, : n // R].ravel() for n in prefixes}
    outputs = list(values)
    design = IndexDesign(
        tuple(names), N, second_order, keep, prefix_rows, interval, R, confidence_level, bootstrap, seed
    )
    results = []
    for i_out, name in enumerate(outputs):
        results.append(_analyse_output(name, values[name], design))
        if progress is not None:
            progress(f"Sobol' indices of {name} ({i_out + 1}/{len(outputs)} outputs)")
    used = [int(keep[prefix_rows[n]].sum()) for n in prefixes]
    return results_dataset(results, design, used, output_rtol)


def prefix_sizes(N: int) -> list[int]:
    """The base sizes of the convergence record's nested prefixes: N/4, N/2, N."""
    return [N // 4, N // 2, N]


def results_dataset(results: list[OutputIndices], design: IndexDesign, used: list[int], output_rtol=None) -> xr.Dataset:
    """The Dataset of :func:`indices_dataset` from its per-output results (``used``: the blocks kept in
    each prefix), however they were computed: in one pass over the rows or from the shards' partial sums."""
    outputs, names, N, n_used = [r.name for r in results], list(design.names), design.N, used[-1]
    prefixes, second_order, interval, R = prefix_sizes(N), design.second_order, design.interval, design.R
    # variables in file order, built as arrays and made a Dataset once: a search over many designs
    # (sequential_indices, the coverage checks) builds thousands of these, and xarray's alignment on each
    # assignment cost more than the estimators
    variables = {
        name: _var(name, name, values)
        for name, values in (("output", outputs), ("parameter", names), ("n_base", prefixes))
    }
    variables.update(_index_variables(results, design))
    if interval == "replicates":
        variables.update(_replicate_variables(results, design))
    variables["n_base_used"] = _var("n_base_used", "n_base", used)
    variables["constant_output"] = _var("constant_output", "output", np.array([r.full["constant"] for r in results]))
    variables.update(_output_moments(results))
    rtol = max(ROUNDOFF_RTOL, ROUNDOFF_RTOL if output_rtol is None else float(output_rtol))
    variables.update(_noise(variables, names, second_order, rtol))
    attrs = {
        "noise_floor_rule": NOISE_FLOOR_RULE,
        "output_rtol": rtol,
        "interval": interval,
        "replicates": R,
        "n_blocks_dropped": int(N - n_used),
        "n_blocks_used": int(n_used),
    }
    return xr.Dataset(variables, attrs=attrs)  # the variables named after their dim are its coordinates


def checked_design(N: int, keep, interval: str, replicates: int) -> tuple[np.ndarray, int]:
    """``keep`` as booleans (N,) and the number of replicates R, refusing a design no estimate comes from."""
    keep = np.ones(N, dtype=bool) if keep is None else np.asarray(keep, dtype=bool)
    if keep.shape != (N,):
        raise ValueError(f"keep has shape {keep.shape}, expected ({N},)")
    if keep.sum() < 4:
        raise ValueError(f"only {int(keep.sum())} of {N} Sobol' blocks are valid; no indices")
    if interval not in ("bootstrap", "replicates"):
        raise ValueError(f"interval = {interval!r} is not one of ('bootstrap', 'replicates')")
    R = replicates if interval == "replicates" else 1
    if interval == "replicates" and (R < 2 or N % R):
        raise ValueError(f"replicates = {R} must be >= 2 and divide N = {N}")
    return keep, R


@dataclass(frozen=True)
class IndexDesign:
    """What every output of one :func:`indices_dataset` call shares: the design and how it is analysed."""

    names: tuple[str, ...]
    N: int
    second_order: bool
    keep: np.ndarray | None  # (N,) blocks used (None: indices from the shards' partial sums)
    prefix_rows: Mapping[int, np.ndarray]  # base rows of each nested prefix, by its size
    interval: str
    R: int
    confidence_level: float
    bootstrap: int
    seed: int

    @property
    def D(self) -> int:
        return len(self.names)

    @property
    def step(self) -> int:
        return rows_per_block(self.D, self.second_order)

    def indices(self, y: np.ndarray, keep: np.ndarray, second_order: bool, moments=None) -> dict:
        """The indices of the rows ``y`` (rows, block) with blocks ``keep``, by the design's interval
        (``moments``: the mean and variance of ``y[keep]``, if known)."""
        if self.interval == "replicates":
            return replicate_indices(y.ravel(), self.D, second_order, self.R, self.confidence_level, keep, moments)
        return salib_indices(
            y[keep].ravel(), list(self.names), second_order, self.bootstrap, self.confidence_level, self.seed
        )


@dataclass(frozen=True)
class OutputIndices:
    """The indices of one output: on the whole design, on the nested prefixes, and its moments."""

    name: str
    full: Mapping[str, np.ndarray]  # as salib_indices or replicate_indices return them
    convergence: tuple[Mapping[str, np.ndarray], ...]  # S1 and ST on each prefix, in prefix order
    mean: float
    variance: float


def _analyse_output(name: str, values, design: IndexDesign) -> OutputIndices:
    """The indices of one output on the whole design and on the nested prefixes."""
    N, D, step, keep = design.N, design.D, design.step, design.keep
    y = np.ascontiguousarray(values, dtype=float)  # the reductions below sum in memory order
    if y.shape != (N * step,):
        raise ValueError(f"output {name} has shape {y.shape}, expected ({N * step},) = N x block size")
    y = y.reshape(N, step)
    kept = y if keep.all() else y[keep]  # y itself when no block is dropped (the same numbers, no copy)
    if not np.all(np.isfinite(kept)):
        raise ValueError(f"output {name} is not finite in a kept block")
    moments = (float(kept.mean()), float(kept.var()))  # also the full design's normalisation
    del kept
    # S1 and ST use only the rows A, AB_j and B of each block: the convergence record drops BA_j
    first = np.take(y, [*range(D + 1), step - 1], axis=1) if design.second_order else y
    conv = []
    for n, rows in design.prefix_rows.items():
        if keep[rows].sum() < 4:
            raise ValueError(f"only {int(keep[rows].sum())} valid blocks in the prefix of {n}; raise N")
        conv.append(design.indices(first if n == N else first[rows], keep[rows], False))  # prefix N: every row
    full = design.indices(y, keep, design.second_order, moments)
    return OutputIndices(name, full, tuple(conv), *moments)


def _index_variables(results: list[OutputIndices], design: IndexDesign) -> dict:
    """S1, ST (and S2) with their half-widths and the convergence record, from the per-output results."""
    lvl = f"{100 * design.confidence_level:g} %"
    how = "bootstrap" if design.interval == "bootstrap" else f"Student-t over {design.R} replicates"
    names = list(design.names)
    out = {}
    for k in ("S1", "ST", "S2") if design.second_order else ("S1", "ST"):
        if k == "S2":
            out["parameter_2"] = _var("parameter_2", "parameter_2", names)
        dims = ("output", "parameter", "parameter_2") if k == "S2" else ("output", "parameter")
        out[k] = _var(k, dims, np.array([r.full[k] for r in results]))
        out[f"{k}_conf"] = _var(
            "{k}_conf", dims, np.array([r.full[f"{k}_conf"] for r in results]), k=k, level=lvl, how=how
        )
    for k in ("S1", "ST"):
        for suffix in ("", "_conf"):
            arr = np.array([[c[f"{k}{suffix}"] for c in r.convergence] for r in results])  # (output, n_base, D)
            out[f"{k}{suffix}_convergence"] = _var(
                "{k}_convergence", ("n_base", "output", "parameter"), arr.transpose(1, 0, 2), k=f"{k}{suffix}"
            )
    return out


def _replicate_variables(results: list[OutputIndices], design: IndexDesign) -> dict:
    """The per-replicate indices and variances (dim ``replicate``), so a reader can check the interval."""
    R, second_order = design.R, design.second_order
    out = {"replicate": _var("replicate", "replicate", np.arange(R))}
    for k in ("S1", "ST") + (("S2",) if second_order else ()):
        dims = ("output", "replicate", "parameter") + (("parameter_2",) if k == "S2" else ())
        out[f"{k}_replicate"] = _var("{k}_replicate", dims, np.array([r.full[f"{k}_replicate"] for r in results]), k=k)
    out["output_variance_replicate"] = _var(
        "output_variance_replicate", ("output", "replicate"), np.array([r.full["variance_replicate"] for r in results])
    )
    return out


def _output_moments(results: list[OutputIndices]) -> dict:
    """Mean and variance of each analysed output."""
    return {
        "output_mean": _var("output_mean", "output", np.array([r.mean for r in results])),
        "output_variance": _var("output_variance", "output", np.array([r.variance for r in results])),
    }


def _noise(variables: Mapping[str, tuple], names: list[str], second_order: bool, rtol: float) -> dict:
    """Noise floors and the above-noise flags, from the ``(dims, values, attrs)`` of the indices.

    An index is above the noise when its lower confidence bound exceeds both floors of its kind:

    * the dummy's, |dummy index| + its half-width (S2: the largest over pairs with the dummy). The
      model never sees the dummy, so f(A_B^dummy) = f(A) bit for bit and this floor is exactly 0 for
      S1 and ST: it adds nothing to "the interval excludes zero".
    * the round-off floor: the largest index an input the output does not depend on can show when
      every output is off by at most ``rtol`` relative. Then |f(A_B^j) - f(A)| <= 2 rtol |f(A)| row by
      row, and with q = mean(Y^2) / var(Y) = 1 + mean(Y)^2 / var(Y): Jansen's ST_j = mean((A - A_B^j)^2)
      / (2 var) <= 2 rtol^2 q; S1_j = mean(B_c (A_B^j - A)) / var <= 2 rtol sqrt(q) by Cauchy-Schwarz
      (B_c the centred B rows); S2 with such an input, mean((B_A^j - B) A_B^k) / var - S1_j, at most twice
      that. Round-off scales with |Y|, not with its spread: hence q, large for an output whose mean
      dwarfs its standard deviation. Without it a structurally zero ST of 1e-32 with a half-width of
      1e-33 reads as a sensitivity. A constant output has q = inf: nothing is above the noise.
    """
    kinds = ["S1", "ST"] + (["S2"] if second_order else [])
    mean, var = variables["output_mean"][1], variables["output_variance"][1]
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(var > 0, 1.0 + mean**2 / var, np.inf)
    roundoff = {"S1": 2 * rtol * np.sqrt(q), "ST": 2 * rtol**2 * q, "S2": 4 * rtol * np.sqrt(q)}
    dummy = names.index(DUMMY) if DUMMY in names else None
    out = {}
    for k in kinds:
        dims, idx = variables[k][:2]
        conf = variables[f"{k}_conf"][1]
        if dummy is None:
            floor = np.zeros_like(mean)
        elif k == "S2":
            # S2 pairs with the dummy: (j, dummy) in the upper triangle, or (dummy, j) below it.
            pair = np.abs(idx[:, :, dummy]) + conf[:, :, dummy]  # (output, parameter)
            pair[:, dummy] = np.nan
            floor = np.fmax.reduce(pair, axis=1)  # the largest, NaN skipped
            floor[np.isnan(floor)] = 0.0
        else:
            floor = np.abs(idx[:, dummy]) + conf[:, dummy]
        out[f"noise_floor_{k}"] = _var("noise_floor_{k}", "output", floor, k=k)
        out[f"roundoff_floor_{k}"] = _var("roundoff_floor_{k}", "output", roundoff[k], k=k)
        lower = idx - conf
        wide = (slice(None),) + (None,) * (idx.ndim - 1)  # the per-output floors against every index
        above = (lower > floor[wide]) & (lower > roundoff[k][wide])
        if k == "S2":
            above = above & ~np.isnan(idx)
        out[f"{k}_above_noise"] = _var("{k}_above_noise", dims, above, k=k)
    return out
