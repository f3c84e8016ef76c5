"""Sobol' indices of a scene's outputs: SALib's estimators with Student-t intervals over independent
scramblings (randomized QMC, the default) or SALib's bootstrap, the convergence record on nested
prefixes of the design, and the dummy parameter's noise floor.

:func:`indices_dataset` is generic (any outputs of a Saltelli design, tested on Ishigami);
:func:`sobol_indices` applies it to a scene's ensemble.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial

import numpy as np
import xarray as xr

from ..model import STATUS
from . import attrs as _attrs
from .attrs import BLOCK_TEXT, DROPPED_BIAS_THRESHOLD, DUMMY, ESTIMATOR, INDEX_TEXT, design_attrs, transformed
from .outputs import Output, per_wave_speed, scene_outputs
from .spec import Study

#: Relative accuracy assumed of an output computed in closed form: a few hundred roundings of eps / 2,
#: accumulated in the worst case. The round-off floor of an index scales with it (see :func:`_noise`).
ROUNDOFF_RTOL = 256 * np.finfo(float).eps

NOISE_FLOOR_RULE = (
    "index above noise iff index - conf > dummy index + dummy conf (same kind) and index - conf >"
    " roundoff_floor, the largest index that an input the output does not depend on can show when each"
    " output is off by output_rtol (relative): ST 2 rtol^2 q, S1 2 rtol sqrt(q), S2 4 rtol sqrt(q),"
    " q = mean(Y^2) / var(Y)"
)


def is_constant(values: np.ndarray) -> bool:
    """True when ``values`` (finite) spread over no more than :data:`ROUNDOFF_RTOL` of their largest
    magnitude: round-off of a quantity the inputs do not reach (e.g. a steady depth, the same in every
    sample up to a few ulps), with nothing to decompose."""
    v = np.asarray(values, dtype=float)
    return bool(np.ptp(v) <= ROUNDOFF_RTOL * np.max(np.abs(v)))


def bootstrap_seed(seed: int) -> np.random.Generator:
    """The generator for SALib's bootstrap. SALib's ``analyze`` skips seeding when ``seed`` is falsy,
    so a config seed of 0 would give unreproducible confidence intervals; a Generator derived
    from the config seed (0 included) is always truthy and always seeds."""
    return np.random.default_rng(np.random.SeedSequence([seed, 0xB007]))


# The estimator core (as SALib's analyze/sobol.py): each numerator is a reduction over the rows of the
# design, ``reduce`` (default: the mean over axis 0). The bootstrap streams column sums over chunks of
# rows (:func:`_row_sum`), the replicate path and the point estimates take means; every path calls
# these, so a float is computed in the same order wherever it appears.


_row_mean, _row_sum = partial(np.mean, axis=0), partial(np.sum, axis=0)
#: The mean over the last axis, for (parameter or pair, row) arrays: each summed pairwise, as a 1-D mean.
_last_mean = partial(np.mean, axis=-1)


def first_order_numerator(A, AB, B, reduce=_row_mean):
    """V_j of S1_j = V_j / Var Y (Saltelli et al. 2010, Table 2 (b)): reduce f(B) (f(A_B^j) - f(A))."""
    return reduce(B * (AB - A))


def total_order_numerator(A, AB, reduce=_row_mean):
    """E_j of ST_j = E_j / Var Y (Jansen 1999): half of reduce (f(A) - f(A_B^j))^2."""
    return 0.5 * reduce((A - AB) ** 2)


def closed_second_order_numerator(A, AB_k, BA_j, B, reduce=_row_mean):
    """V^c_jk, the closed effect of j and k (Saltelli 2002): reduce f(B_A^j) f(A_B^k) - reduce f(A) f(B)."""
    return reduce(BA_j * AB_k) - reduce(A * B)


def interaction_effect(closed, first_j, first_k):
    """S2_jk (or its numerator) from the closed effect of j and k and their first-order effects."""
    return closed - first_j - first_k


def salib_indices(
    Y: np.ndarray, names: list[str], second_order: bool, bootstrap: int, conf: float, seed: int, *, engine: str = "fast"
) -> dict:
    """Sobol' indices of the model outputs ``Y`` (in SALib's block order) with bootstrap CIs.

    The estimators, the normalisation of Y, the bootstrap resamples and the interval are exactly
    those of ``SALib.analyze.sobol.analyze`` (S1 Saltelli et al. 2010, ST Jansen 1999, S2 Saltelli
    2002). ``engine="salib"`` calls SALib itself; ``engine="fast"`` (default) evaluates the same
    formulas on the same resample indices but forms A[r], B[r] and the variance of the resampled
    output once per output instead of once per parameter (SALib recomputes them, which makes
    N = 2^16 with 200 resamples take minutes); tests check the two agree to round-off.

    Returns arrays ``S1, S1_conf, ST, ST_conf`` (D,) and ``S2, S2_conf`` (D, D; NaN on and below the
    diagonal as in SALib) plus ``constant`` (True when Y does not vary: then every index is 0, the
    variance decomposition having nothing to decompose).
    """
    D = len(names)
    Y = np.ascontiguousarray(Y, dtype=float)
    if is_constant(Y):
        z = np.zeros(D)
        out = {"S1": z, "S1_conf": z, "ST": z, "ST_conf": z, "constant": True}
        if second_order:
            s2 = np.full((D, D), np.nan)
            s2[np.triu_indices(D, 1)] = 0.0
            out.update(S2=s2, S2_conf=s2.copy())
        return out
    if engine == "salib":
        from SALib.analyze import sobol as sobol_analyze

        prob = {"num_vars": D, "names": names, "bounds": [[0.0, 1.0]] * D}
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            res = sobol_analyze.analyze(
                prob,
                Y,
                calc_second_order=second_order,
                num_resamples=bootstrap,
                conf_level=conf,
                seed=bootstrap_seed(seed),
            )
        out = {k: np.asarray(res[k], dtype=float) for k in ("S1", "S1_conf", "ST", "ST_conf")}
        if second_order:
            out["S2"] = np.asarray(res["S2"], dtype=float)
            out["S2_conf"] = np.asarray(res["S2_conf"], dtype=float)
    elif engine == "fast":
        out = _fast_indices(Y, D, second_order, bootstrap, conf, bootstrap_seed(seed))
    else:
        raise ValueError(f"engine = {engine!r} is not one of ('fast', 'salib')")
    out["constant"] = False
    return out


def _fast_indices(Y, D, second_order, R, conf, rng, chunk_elements: int = 2**21) -> dict:
    """SALib's estimators and bootstrap (see :func:`salib_indices`), streamed over chunks of rows.

    SALib draws the resample indices as one (N, R) array; drawing them a block of rows at a time from
    the same generator gives the same numbers, so every resampled statistic (all means over rows) is
    accumulated chunk by chunk: memory ~ ``chunk_elements`` per array instead of N x R. Each column
    of the design (A, AB_j, BA_j, B) is gathered once per chunk, from a contiguous copy.
    """
    from statistics import NormalDist

    step = 2 * D + 2 if second_order else D + 2
    if Y.size % step:
        raise ValueError(f"{Y.size} outputs are not whole blocks of {step}")
    N = Y.size // step
    Y = (Y - Y.mean()) / Y.std()
    cols = np.ascontiguousarray(Y.reshape(N, step).T)  # (step, N): row c is column c of SALib's blocks
    A, B, AB, BA = cols[0], cols[-1], cols[1 : D + 1], cols[D + 1 : 2 * D + 1]
    z = NormalDist().inv_cdf(0.5 + conf / 2)
    var = np.var(np.r_[A, B])
    js, ks = np.triu_indices(D, 1) if second_order else (np.zeros(0, int), np.zeros(0, int))
    # sums over rows, per resample: A, B, A^2, B^2 (the resampled variance), the S1, ST and S2 numerators
    s_a, s_b, s_aa, s_bb = (np.zeros(R) for _ in range(4))
    s_s1, s_st = np.zeros((D, R)), np.zeros((D, R))
    s_ab, s_v = np.zeros(R), np.zeros((len(js), R))
    lo, hi = np.inf, -np.inf
    rows = max(1, chunk_elements // R)
    for start in range(0, N, rows):
        r = rng.integers(N, size=(min(rows, N - start), R))  # the rows of SALib's (N, R) draw, in order
        Ar, Br = A[r], B[r]
        lo, hi = min(lo, Ar.min(), Br.min()), max(hi, Ar.max(), Br.max())
        s_a += Ar.sum(axis=0)
        s_b += Br.sum(axis=0)
        s_aa += (Ar * Ar).sum(axis=0)
        s_bb += (Br * Br).sum(axis=0)
        ABr = [AB[j][r] for j in range(D)]
        for j in range(D):
            s_s1[j] += first_order_numerator(Ar, ABr[j], Br, _row_sum)
            s_st[j] += total_order_numerator(Ar, ABr[j], _row_sum)
        if second_order:
            # the two means of closed_second_order_numerator, accumulated apart over the chunks
            s_ab += (Ar * Br).sum(axis=0)
            BAr = [BA[j][r] if j in js else None for j in range(D)]
            for p, (j, k) in enumerate(zip(js, ks, strict=True)):
                s_v[p] += (BAr[j] * ABr[k]).sum(axis=0)
    mean_r = (s_a + s_b) / (2 * N)
    var_r = (s_aa + s_bb) / (2 * N) - mean_r**2
    degenerate = hi == lo  # SALib's test before it reports a zero interval

    def ci(x):
        return np.zeros(len(x)) if degenerate else z * x.std(axis=1, ddof=1)

    S1 = first_order_numerator(A, AB, B, _last_mean) / var
    S1_r = s_s1 / N / var_r
    ST = total_order_numerator(A, AB, _last_mean) / var
    out = {"S1": S1, "S1_conf": ci(S1_r), "ST": ST, "ST_conf": ci(s_st / N / var_r)}
    if second_order:
        # SALib's point estimate takes the mean of the difference, not the difference of the means
        closed = np.mean(BA[js] * AB[ks] - A * B, axis=-1) / var
        closed_r = (s_v - s_ab) / N / var_r
        S2, S2c = np.full((D, D), np.nan), np.full((D, D), np.nan)
        S2[js, ks] = interaction_effect(closed, S1[js], S1[ks])
        S2c[js, ks] = z * interaction_effect(closed_r, S1_r[js], S1_r[ks]).std(axis=1, ddof=1)
        out.update(S2=S2, S2_conf=S2c)
    return out


def replicate_indices(
    Y: np.ndarray, D: int, second_order: bool, replicates: int, conf: float, keep: np.ndarray | None = None
) -> dict:
    """Sobol' indices from R independent scramblings (randomized QMC) with a Student-t interval.

    ``Y`` holds the outputs of the N base rows in SALib's block order, replicate r being blocks
    r N/R .. (r + 1) N/R - 1 (:func:`granular.study.unit_design` with ``replicates``); ``keep``
    (N,) masks dropped blocks. Each replicate gives the numerators of SALib's estimators (S1
    Saltelli et al. 2010, ST Jansen 1999, S2 Saltelli 2002: means over its rows) and its denominator,
    the variance of its A and B rows. The index is the ratio of the replicate means of numerator and
    denominator (pooling all N rows, so the ratio's O(1/n) bias is that of N rows, not of N/R); the
    R replicates being i.i.d., its standard error is the replicate spread of the linearised ratio,
    ``s(num_r - S den_r) / (mean(den) sqrt(R))``, and the half-width is ``t_{R-1} s`` (Owen,
    *Practical QMC*, ch. 17; L'Ecuyer & Lemieux 2002). Cost O(N D) (O(N D^2) with S2), memory one
    replicate's rows at a time.

    Returns ``S1, S1_conf, ST, ST_conf`` (D,), ``S2, S2_conf`` (D, D; NaN on and below the diagonal),
    the per-replicate indices ``S1_replicate, ST_replicate`` (R, D) and ``S2_replicate`` (R, D, D),
    ``variance_replicate`` (R,) and ``constant``.
    """
    step = 2 * D + 2 if second_order else D + 2
    R = replicates
    Y = np.asarray(Y, dtype=float)
    if Y.size % (step * R):
        raise ValueError(f"{Y.size} outputs are not {R} replicates of whole blocks of {step}")
    N = Y.size // step
    n = N // R
    keep = np.ones(N, dtype=bool) if keep is None else np.asarray(keep, dtype=bool)
    Yb = Y.reshape(R, n, step)
    kept = keep.reshape(R, n)
    if kept.sum(axis=1).min() < 2:
        raise ValueError(f"a replicate keeps {int(kept.sum(axis=1).min())} of {n} blocks; at least 2 needed")
    # the indices are invariant to the output's scale; centring on the pooled mean keeps S1's
    # numerator free of round-off (SALib normalises the same way)
    sel = Yb.reshape(-1, step) if kept.all() else Yb[kept]  # the same rows; no copy when no block is dropped
    mu, sd = sel.mean(), sel.std()
    constant = is_constant(sel)
    js, ks = np.triu_indices(D, 1) if second_order else (np.zeros(0, int), np.zeros(0, int))
    num = {"S1": np.zeros((R, D)), "ST": np.zeros((R, D)), "S2": np.zeros((R, len(js)))}
    den = np.zeros(R)
    if not constant:
        for r in range(R):
            y = ((Yb[r] if kept[r].all() else Yb[r][kept[r]]) - mu) / sd
            A, B, AB = y[:, 0], y[:, -1], y[:, 1 : D + 1]
            den[r] = np.var(np.r_[A, B])
            num["S1"][r] = first_order_numerator(A[:, None], AB, B[:, None])
            num["ST"][r] = total_order_numerator(A[:, None], AB)
            if second_order:
                BA_j, AB_k = y.T[D + 1 + js], y.T[1 + ks]  # (pairs, rows), C-contiguous: each pair a 1-D mean
                closed = closed_second_order_numerator(A, AB_k, BA_j, B, _last_mean)
                num["S2"][r] = interaction_effect(closed, num["S1"][r, js], num["S1"][r, ks])
    t = _attrs.t_quantile(0.5 + conf / 2, R - 1) if R > 1 else np.nan
    dbar = den.mean()
    out = {"constant": constant, "variance_replicate": den * sd**2}
    for k in ("S1", "ST", "S2") if second_order else ("S1", "ST"):
        if constant:
            est, half, per = np.zeros(num[k].shape[1]), np.zeros(num[k].shape[1]), np.zeros_like(num[k])
        else:
            est = num[k].mean(axis=0) / dbar
            resid = (num[k] - est * den[:, None]) / dbar
            # R = 1 (one scrambling: the point estimate alone, e.g. a high-N reference) has no interval
            half = t * resid.std(axis=0, ddof=1) / np.sqrt(R) if R > 1 else np.full(est.shape, np.nan)
            with np.errstate(invalid="ignore", divide="ignore"):
                per = num[k] / den[:, None]
        if k == "S2":
            full, fullc, fullr = np.full((D, D), np.nan), np.full((D, D), np.nan), np.full((R, D, D), np.nan)
            full[js, ks], fullc[js, ks], fullr[:, js, ks] = est, half, per
            est, half, per = full, fullc, fullr
        out[k], out[f"{k}_conf"], out[f"{k}_replicate"] = est, half, per
    return out


def sobol_variables(study: Study, scene_name: str) -> list[str]:
    """The ensemble variables :func:`sobol_indices` reads for a scene (its outputs' parts, status, valid)."""
    scene = study.scene(scene_name).scene
    parts = [
        p for o in scene_outputs(scene, study.fidelity, study.sobol.transform, study.sobol.outputs) for p in o.parts
    ]
    return list(dict.fromkeys([*parts, "status", "valid"]))


def kept_blocks(ensemble_1d: xr.Dataset, outputs: list[Output], N: int, step: int) -> np.ndarray:
    """Boolean (N,): blocks whose every row is a valid sample with finite outputs."""
    ok = ensemble_1d["valid"].values.astype(bool).copy()
    for o in outputs:
        ok &= np.isfinite(o.values(ensemble_1d).values)
    return ok.reshape(N, step).all(axis=1)


def sobol_indices(study: Study, scene_name: str, ensemble: xr.Dataset, progress=None) -> xr.Dataset:
    """Sobol' indices of the scene's outputs, with CIs (``sobol.interval``), a convergence record and the dummy's noise floor.

    Dims ``output``, ``parameter`` (uncertain parameters then ``dummy``), ``parameter_2`` for S2,
    ``n_base`` (N/4, N/2, N: nested prefixes of the same design) and, for deposition scenes,
    ``wave_speed``. An index is *above the noise* when its lower confidence bound exceeds the
    dummy's upper confidence bound of the same kind (S1, ST or S2).
    """
    scene = study.scene(scene_name).scene
    ds = per_wave_speed(
        ensemble,
        lambda ens, _: _sobol_1d(study, scene, scene_name, ens, progress),
        joined={"n_blocks_dropped": list, "n_blocks_used": list},
    )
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
        ds[name] = (dims, values, {"long_name": BLOCK_TEXT[name], "units": "1"})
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
        ds["output"].attrs["long_name"] = f"model output, {study.sobol.transform} of it analysed (sobol.transform)"
    return ds


def _sobol_1d(study, scene, scene_name, ens, progress=None) -> xr.Dataset:
    names = list(study.design_names(scene_name))  # its uncertain angles are inputs of the design too
    N, step = study.N, study.block_size(scene_name)
    outputs = scene_outputs(scene, study.fidelity, study.sobol.transform, study.sobol.outputs)
    keep = kept_blocks(ens, outputs, N, step)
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
        y = o.values(ens).values
        if study.sobol.transform == "log10":
            with np.errstate(divide="ignore", invalid="ignore"):
                y = np.log10(y)
            bad = ~np.isfinite(y.reshape(N, step)[keep])
            if bad.any():
                raise RuntimeError(f"{scene.label()}: log10 of {o.name} is not finite in {int(bad.sum())} samples")
        values[transformed(o.name, study.sobol.transform)] = y
    try:
        return indices_dataset(
            values,
            names,
            N,
            second_order=study.second_order,
            bootstrap=study.sobol.bootstrap,
            confidence_level=study.sobol.confidence_level,
            seed=study.seed,
            keep=keep,
            interval=study.sobol.interval,
            replicates=study.sobol.R,
            progress=progress,
            output_rtol=study.rtol if study.fidelity in ("full", "adaptive") else None,
        )
    except ValueError as err:
        raise RuntimeError(f"{scene.label()}: {err}") from err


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
        :data:`ROUNDOFF_RTOL`. Sets the round-off floor of the indices (:func:`_noise`).

    Returns
    -------
    Dataset with S1, S1_conf, ST, ST_conf (output, parameter), S2, S2_conf (output, parameter,
    parameter_2) when ``second_order``, the convergence record on prefixes N/4, N/2, N (dim
    ``n_base``), the dummy's noise floors, the round-off floors and the ``*_above_noise`` flags.
    """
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
    prefixes = [N // 4, N // 2, N]
    # a prefix of n base rows: the first n / R rows of every replicate (nested nets of each scrambling)
    order = np.arange(N).reshape(R, N // R)
    prefix_rows = {n: order[:, : n // R].ravel() for n in prefixes}
    outputs = list(values)
    design = IndexDesign(
        tuple(names), N, second_order, keep, prefix_rows, interval, R, confidence_level, bootstrap, seed
    )
    results = []
    for i_out, name in enumerate(outputs):
        results.append(_analyse_output(name, values[name], design))
        if progress is not None:
            progress(f"Sobol' indices of {name} ({i_out + 1}/{len(outputs)} outputs)")
    coords = {
        "output": ("output", outputs, {"long_name": "model output", "units": "1"}),
        "parameter": ("parameter", names, {"long_name": "uncertain parameter", "units": "1"}),
        "n_base": ("n_base", prefixes, {"long_name": "base sample size of the nested prefix", "units": "1"}),
    }
    ds = xr.Dataset(coords=coords)
    ds = _index_variables(ds, results, design)
    if interval == "replicates":
        ds = _replicate_variables(ds, results, design)
    used = [int(keep[prefix_rows[n]].sum()) for n in prefixes]
    ds["n_base_used"] = (
        "n_base",
        used,
        {"long_name": "base rows used in the prefix after dropping blocks", "units": "1"},
    )
    ds["constant_output"] = (
        "output",
        np.array([r.full["constant"] for r in results]),
        {"long_name": "output does not vary over the design beyond round-off (all indices set to 0)", "units": "1"},
    )
    _output_moments(ds, results)
    rtol = max(ROUNDOFF_RTOL, ROUNDOFF_RTOL if output_rtol is None else float(output_rtol))
    _noise(ds, names, second_order, rtol)
    ds.attrs["noise_floor_rule"] = NOISE_FLOOR_RULE
    ds.attrs["output_rtol"] = rtol
    ds.attrs["interval"] = interval
    ds.attrs["replicates"] = R
    ds.attrs["n_blocks_dropped"] = int(N - keep.sum())
    ds.attrs["n_blocks_used"] = int(keep.sum())
    return ds


@dataclass(frozen=True)
class IndexDesign:
    """What every output of one :func:`indices_dataset` call shares: the design and how it is analysed."""

    names: tuple[str, ...]
    N: int
    second_order: bool
    keep: np.ndarray  # (N,) blocks used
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
        return 2 * self.D + 2 if self.second_order else self.D + 2

    def indices(self, y: np.ndarray, keep: np.ndarray, second_order: bool) -> dict:
        """The indices of the rows ``y`` (rows, block) with blocks ``keep``, by the design's interval."""
        if self.interval == "replicates":
            return replicate_indices(y.ravel(), self.D, second_order, self.R, self.confidence_level, keep)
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
    y = np.asarray(values, dtype=float)
    if y.shape != (N * step,):
        raise ValueError(f"output {name} has shape {y.shape}, expected ({N * step},) = N x block size")
    y = y.reshape(N, step)
    kept = y[keep]
    if not np.all(np.isfinite(kept)):
        raise ValueError(f"output {name} is not finite in a kept block")
    # S1 and ST use only the rows A, AB_j and B of each block: the convergence record drops BA_j
    first = y[:, list(range(D + 1)) + [step - 1]] if design.second_order else y
    conv = []
    for n, rows in design.prefix_rows.items():
        if keep[rows].sum() < 4:
            raise ValueError(f"only {int(keep[rows].sum())} valid blocks in the prefix of {n}; raise N")
        conv.append(design.indices(first[rows], keep[rows], False))
    full = design.indices(y, keep, design.second_order)
    return OutputIndices(name, full, tuple(conv), float(kept.mean()), float(kept.var()))


def _index_variables(ds, results: list[OutputIndices], design: IndexDesign) -> xr.Dataset:
    """S1, ST (and S2) with their half-widths and the convergence record, from the per-output results."""
    lvl = f"{100 * design.confidence_level:g} %"
    how = "bootstrap" if design.interval == "bootstrap" else f"Student-t (over {design.R} replicates)"
    names = list(design.names)
    for k in ("S1", "ST"):
        ds[k] = (
            ("output", "parameter"),
            np.array([r.full[k] for r in results]),
            {"long_name": INDEX_TEXT[k], "units": "1"},
        )
        ds[f"{k}_conf"] = (
            ("output", "parameter"),
            np.array([r.full[f"{k}_conf"] for r in results]),
            {"long_name": f"half-width of the {lvl} {how} confidence interval of {k}", "units": "1"},
        )
    if design.second_order:
        ds = ds.assign_coords(parameter_2=("parameter_2", names, {"long_name": "second parameter of S2", "units": "1"}))
        ds["S2"] = (
            ("output", "parameter", "parameter_2"),
            np.array([r.full["S2"] for r in results]),
            {"long_name": INDEX_TEXT["S2"] + " (upper triangle; NaN on and below the diagonal)", "units": "1"},
        )
        ds["S2_conf"] = (
            ("output", "parameter", "parameter_2"),
            np.array([r.full["S2_conf"] for r in results]),
            {"long_name": f"half-width of the {lvl} {how} confidence interval of S2", "units": "1"},
        )
    for k in ("S1", "ST"):
        for suffix in ("", "_conf"):
            arr = np.array([[c[f"{k}{suffix}"] for c in r.convergence] for r in results])  # (output, n_base, D)
            ds[f"{k}{suffix}_convergence"] = (
                ("n_base", "output", "parameter"),
                arr.transpose(1, 0, 2),
                {
                    "long_name": f"{k}{suffix} on the nested prefix of n_base base rows (blocks dropped alike)",
                    "units": "1",
                },
            )
    return ds


def _replicate_variables(ds, results: list[OutputIndices], design: IndexDesign) -> xr.Dataset:
    """The per-replicate indices and variances (dim ``replicate``), so a reader can check the interval."""
    R, second_order = design.R, design.second_order
    ds = ds.assign_coords(
        replicate=("replicate", np.arange(R), {"long_name": "independent scrambling of the design", "units": "1"})
    )
    for k in ("S1", "ST") + (("S2",) if second_order else ()):
        dims = ("output", "replicate", "parameter") + (("parameter_2",) if k == "S2" else ())
        ds[f"{k}_replicate"] = (
            dims,
            np.array([r.full[f"{k}_replicate"] for r in results]),
            {
                "long_name": f"{k} of each replicate alone (N / R base rows; numerator / its own variance)",
                "units": "1",
            },
        )
    ds["output_variance_replicate"] = (
        ("output", "replicate"),
        np.array([r.full["variance_replicate"] for r in results]),
        {
            "long_name": "variance of the A and B rows of each replicate (the denominator of its indices)",
            "units": "1",
            "scale": "the square of that of each output (see ensemble.nc)",
        },
    )
    return ds


def _output_moments(ds, results: list[OutputIndices]) -> None:
    """Mean and variance of each analysed output (in place)."""
    ds["output_mean"] = (
        "output",
        [r.mean for r in results],
        {"long_name": "mean of the analysed output", "units": "1", "scale": "that of each output (see ensemble.nc)"},
    )
    ds["output_variance"] = (
        "output",
        [r.variance for r in results],
        {
            "long_name": "variance of the analysed output",
            "units": "1",
            "scale": "the square of that of each output (see ensemble.nc)",
        },
    )


def _noise(ds: xr.Dataset, names: list[str], second_order: bool, rtol: float) -> None:
    """Noise floors and the above-noise flags (in place).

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
    has_dummy = DUMMY in names
    kinds = ["S1", "ST"] + (["S2"] if second_order else [])
    var = ds["output_variance"].values
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(var > 0, 1.0 + ds["output_mean"].values ** 2 / var, np.inf)
    roundoff = {"S1": 2 * rtol * np.sqrt(q), "ST": 2 * rtol**2 * q, "S2": 4 * rtol * np.sqrt(q)}
    for k in kinds:
        idx, conf = ds[k], ds[f"{k}_conf"]
        if not has_dummy:
            floor = xr.zeros_like(ds["output_mean"])
        elif k == "S2":
            # S2 pairs with the dummy: (j, dummy) in the upper triangle, or (dummy, j) below it.
            pair = (np.abs(idx.sel(parameter_2=DUMMY)) + conf.sel(parameter_2=DUMMY)).drop_vars("parameter_2")
            pair = pair.where(pair["parameter"] != DUMMY)
            floor = pair.max("parameter", skipna=True).fillna(0.0)
        else:
            floor = np.abs(idx.sel(parameter=DUMMY)) + conf.sel(parameter=DUMMY)
            floor = floor.drop_vars("parameter")
        ds[f"noise_floor_{k}"] = (
            "output",
            floor.values,
            {"long_name": f"noise floor of {k}: |dummy index| + its confidence half-width", "units": "1"},
        )
        ds[f"roundoff_floor_{k}"] = (
            "output",
            roundoff[k],
            {
                "long_name": f"round-off floor of {k}: the largest {k} of an input the output does not depend on,"
                " each output being off by output_rtol (relative)",
                "units": "1",
            },
        )
        lower = idx - conf
        above = (lower > floor) & (lower > ds[f"roundoff_floor_{k}"])
        if k == "S2":
            above = above & idx.notnull()
        ds[f"{k}_above_noise"] = (
            idx.dims,
            above.values,
            {
                "long_name": f"{k} distinguishable from zero (lower CI bound above the dummy's noise floor"
                " and the round-off floor)",
                "units": "1",
            },
        )
