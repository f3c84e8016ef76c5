"""The Sobol' estimators on one output's values over a Saltelli design: SALib's bootstrap
(:func:`salib_indices`, vectorised) and Student-t intervals over independent scramblings
(:func:`replicate_indices`), sharing one estimator core (the S1, ST and S2 numerators). Arrays in,
arrays out; :mod:`granular.study.sobol` builds the datasets from them.
"""

from __future__ import annotations

import warnings
from functools import partial

import numpy as np

from .blocks import rows_per_block

#: Relative accuracy assumed of an output computed in closed form: a few hundred roundings of eps / 2,
#: accumulated in the worst case. The round-off floor of an index scales with it (see
#: :func:`granular.study.sobol.indices_dataset`), and an output that spreads less is constant.
ROUNDOFF_RTOL = 256 * np.finfo(float).eps


def is_constant(values: np.ndarray) -> bool:
    """True when ``values`` (finite) spread over no more than :data:`ROUNDOFF_RTOL` of their largest
    magnitude: round-off of a quantity the inputs do not reach (e.g. a steady depth, the same in every
    sample up to a few ulps), with nothing to decompose."""
    v = np.asarray(values, dtype=float)
    return _spread_is_roundoff(v.min(), v.max())


def _spread_is_roundoff(lo: float, hi: float) -> bool:
    # from the extremes alone: np.ptp is hi - lo and the largest magnitude max(|lo|, |hi|), the same
    # numbers in two passes over the values rather than four and a copy
    return bool(hi - lo <= ROUNDOFF_RTOL * max(abs(hi), abs(lo)))


def bootstrap_seed(seed: int) -> np.random.Generator:
    """The generator for SALib's bootstrap. SALib's ``analyze`` skips seeding when ``seed`` is falsy,
    so a config seed of 0 would give unreproducible confidence intervals; a Generator derived
    from the config seed (0 included) is always truthy and always seeds."""
    return np.random.default_rng(np.random.SeedSequence([seed, 0xB007]))


def t_quantile(p: float, df: int) -> float:
    """The ``p`` quantile of Student's t with ``df`` degrees of freedom: ``scipy.stats.t.ppf(p, df)``
    bit for bit (it is ``scipy.special.stdtrit`` behind argument checks), without importing
    scipy.stats (~0.6 s of CPU in a job that needs one number from it)."""
    from scipy.special import stdtrit

    return float(stdtrit(df, p))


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

    step = rows_per_block(D, second_order)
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
    Y: np.ndarray,
    D: int,
    second_order: bool,
    replicates: int,
    conf: float,
    keep: np.ndarray | None = None,
    moments: tuple[float, float] | None = None,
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
    ``variance_replicate`` (R,) and ``constant``. ``moments``: the mean and variance of the kept
    rows, ``Y.reshape(N, step)[keep]`` as ``.mean()`` and ``.var()`` give them, when the caller has them.
    """
    step = rows_per_block(D, second_order)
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
    # np.std is the square root of np.var: the same number whether computed here or by the caller
    mu, sd = (sel.mean(), sel.std()) if moments is None else (moments[0], np.sqrt(np.float64(moments[1])))
    constant = is_constant(sel)
    del sel
    js, ks = pairs(D, second_order)
    num = {"S1": np.zeros((R, D)), "ST": np.zeros((R, D)), "S2": np.zeros((R, len(js)))}
    den = np.zeros(R)
    if not constant:
        for r in range(R):
            y = np.subtract(Yb[r] if kept[r].all() else Yb[r][kept[r]], mu)
            y /= sd  # in place: the same quotients as (Y - mu) / sd, one temporary fewer
            den[r], num["S1"][r], num["ST"][r], num["S2"][r] = _numerators(y, D, js, ks, second_order)
    return replicate_summary(num, den, sd, constant, D, second_order, conf)


def pairs(D: int, second_order: bool) -> tuple[np.ndarray, np.ndarray]:
    """The (j, k) pairs j < k of the S2 numerators, in their order (none without S2)."""
    return np.triu_indices(D, 1) if second_order else (np.zeros(0, int), np.zeros(0, int))


def replicate_summary(num: dict, den: np.ndarray, sd, constant: bool, D: int, second_order: bool, conf: float) -> dict:
    """:func:`replicate_indices`' result from each replicate's numerators ``num`` (``S1``, ``ST`` (R, D),
    ``S2`` (R, pairs)) and denominators ``den`` (R,) of the output normalised by its standard deviation
    ``sd``: the estimate, its Student-t half-width and the per-replicate indices. The one place these
    follow from the sums, for the one-pass estimator and the shards' partial sums alike."""
    R = len(den)
    js, ks = pairs(D, second_order)
    t = t_quantile(0.5 + conf / 2, R - 1) if R > 1 else np.nan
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


def _numerators(y: np.ndarray, D: int, js, ks, second_order: bool):
    """The denominator and the S1, ST and S2 numerators of one replicate's normalised rows ``y`` (rows, step)."""
    A, B, AB = y[:, 0], y[:, -1], y[:, 1 : D + 1]
    den = np.var(np.concatenate((A, B)))
    s1 = first_order_numerator(A[:, None], AB, B[:, None])
    st = total_order_numerator(A[:, None], AB)
    if not second_order:
        return den, s1, st, np.zeros(0)
    # each pair's closed effect from contiguous columns, a 1-D mean each (the numbers numpy gives for a row
    # of a (pairs, rows) array): the rows transposed once instead of gathered twice per pair
    cols = np.ascontiguousarray(y.T)
    closed = [
        closed_second_order_numerator(cols[0], cols[1 + k], cols[D + 1 + j], cols[-1], np.mean)
        for j, k in zip(js, ks, strict=True)
    ]
    return den, s1, st, interaction_effect(np.array(closed), s1[js], s1[ks])
