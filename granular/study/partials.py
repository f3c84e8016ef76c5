"""The Sobol' estimators as partial sums over some blocks of the design, and their exact combination.

A shard of the design holds whole blocks (base rows). Per replicate r and quarter q of it (the nested
prefixes N/4, N/2, N of the convergence record are the first one, two and four quarters of every
replicate), :func:`shard_sums` keeps what :func:`granular.study.estimators.replicate_indices` needs of
those blocks: the kept blocks' count, the moments (count, mean, sum of squared deviations, extremes) of
the first-order columns (A, AB_j, B), of the BA_j columns and of the A and B rows, and, about a centre c
of the cell's own (its mean), the column sums of y - c and the numerator sums

    sum (B - c)(AB_j - A),   sum (A - AB_j)^2,   sum (BA_j - c)(AB_k - c),   sum (A - c)(B - c).

The estimators centre on the mean mu of the rows analysed, which no shard knows; a sum about c moves to mu
exactly, ``sum (B - mu)(AB_j - A) = sum (B - c)(AB_j - A) - (mu - c) sum (AB_j - A)`` (and likewise for the
products), so every cell is moved to mu and summed (:func:`prefix_numerators`). The moments combine by the
parallel update of Chan, Golub & LeVeque (1979), in its many-part form
``M2 = sum M2_i + sum n_i (mean_i - mean)^2`` (:func:`merge_moments`). The sums are those of the one-pass
estimator in another order: the indices agree with it to round-off (tests/study/test_partials.py).

Arrays in, dicts of arrays out: a shard's sums are a dict of arrays with leading dims (R, 4);
:func:`stack` puts several shards' on a leading dim, and :func:`output_indices` gives the indices.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .blocks import rows_per_block
from .estimators import is_constant, pairs, replicate_summary

#: The quarters of every replicate a shard's sums are kept apart for: prefix N/4 is quarter 0, N/2 the
#: first two, N all four (:func:`granular.study.sobol.prefix_sizes`).
QUARTERS = 4

#: The names of a cell's sums and their trailing dims beyond (replicate, quarter): ``column`` the block's
#: rows (step), ``parameter`` D, ``pair`` the S2 pairs j < k.
FIELDS = {
    "n_kept": (),
    "centre": (),
    "first_mean": (),
    "first_m2": (),
    "first_min": (),
    "first_max": (),
    "ba_mean": (),
    "ba_m2": (),
    "ba_min": (),
    "ba_max": (),
    "ab_mean": (),
    "ab_m2": (),
    "ab_product": (),
    "column_sum": ("column",),
    "first_order_sum": ("parameter",),
    "total_order_sum": ("parameter",),
    "second_order_sum": ("pair",),
}


def first_columns(D: int, second_order: bool) -> list[int]:
    """The columns of a block the first-order estimators use: A, AB_1..AB_D, B."""
    return [*range(D + 1), rows_per_block(D, second_order) - 1]


def _moments(x: np.ndarray) -> tuple[float, float, float, float]:
    """Mean, sum of squared deviations, min and max of ``x`` (not empty)."""
    mean = x.mean()
    return mean, float(np.square(x - mean).sum()), x.min(), x.max()


def _cell_sums(y: np.ndarray, D: int, second_order: bool, out: dict, r: int, q: int) -> None:
    """The sums of one cell's kept blocks ``y`` (blocks, step) into ``out[...][r, q]``."""
    out["n_kept"][r, q] = len(y)
    if not len(y):
        return
    first = y[:, first_columns(D, second_order)]
    c = first.mean()
    out["centre"][r, q] = c
    out["first_mean"][r, q], out["first_m2"][r, q], out["first_min"][r, q], out["first_max"][r, q] = _moments(first)
    ab = np.concatenate((y[:, 0], y[:, -1]))
    out["ab_mean"][r, q], out["ab_m2"][r, q] = _moments(ab)[:2]
    # the cell's rows as contiguous columns: each sum below is numpy's pairwise sum of a 1-D run, and a
    # product the one-pass estimator forms twice (f(B_A^j) f(A_B^k) = f(A) f(B) where the output ignores
    # j and k) is summed in the same order both times, so a structural zero stays 0
    x = np.ascontiguousarray((y - c).T)
    A, B, AB = x[0], x[-1], x[1 : D + 1]
    out["column_sum"][r, q] = x.sum(axis=-1)
    out["first_order_sum"][r, q] = (B * (AB - A)).sum(axis=-1)
    out["total_order_sum"][r, q] = np.square(A - AB).sum(axis=-1)
    out["ab_product"][r, q] = (A * B).sum()
    if second_order:
        ba = y[:, D + 1 : 2 * D + 1]
        out["ba_mean"][r, q], out["ba_m2"][r, q], out["ba_min"][r, q], out["ba_max"][r, q] = _moments(ba)
        js, ks = pairs(D, True)
        out["second_order_sum"][r, q] = [(x[D + 1 + j] * x[1 + k]).sum() for j, k in zip(js, ks, strict=True)]


def shard_sums(
    y: np.ndarray, keep: np.ndarray, first_block: int, N: int, R: int, D: int, second_order: bool
) -> dict[str, np.ndarray]:
    """The partial sums of one output over some consecutive blocks of the design.

    ``y`` (blocks x step,) the output on blocks ``first_block`` .. ``first_block + len(keep) - 1`` in
    SALib's block order, ``keep`` (blocks,) the blocks the estimators use, ``N`` the design's base rows in
    ``R`` replicates of ``D`` inputs. Returns :data:`FIELDS` as arrays (R, 4, ...): zero counts (and an
    empty cell's extremes +-inf) in the cells the blocks do not reach.
    """
    step = rows_per_block(D, second_order)
    y = np.asarray(y, dtype=float).reshape(-1, step)
    keep = np.asarray(keep, dtype=bool)
    if len(keep) != len(y):
        raise ValueError(f"keep has {len(keep)} blocks, the output {len(y)}")
    n = N // R
    if n % QUARTERS:
        raise ValueError(f"N / R = {n} base rows per replicate are not {QUARTERS} quarters")
    sizes = {"column": step, "parameter": D, "pair": len(pairs(D, second_order)[0])}
    out = {k: np.zeros((R, QUARTERS, *(sizes[d] for d in dims))) for k, dims in FIELDS.items()}
    out["n_kept"] = out["n_kept"].astype(np.int64)
    for k in ("first_min", "ba_min"):
        out[k][:] = np.inf
    for k in ("first_max", "ba_max"):
        out[k][:] = -np.inf
    blocks = first_block + np.arange(len(y))
    cell = blocks // n * QUARTERS + blocks % n // (n // QUARTERS)  # r * 4 + q, ascending
    for c in np.unique(cell):
        mine = cell == c
        _cell_sums(y[mine & keep], D, second_order, out, int(c) // QUARTERS, int(c) % QUARTERS)
    return out


def stack(parts: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Several shards' :func:`shard_sums` on a leading dim (shard, R, 4, ...)."""
    return {k: np.stack([np.asarray(p[k]) for p in parts]) for k in FIELDS}


def merge_moments(n, mean, m2, axis=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Count, mean and sum of squared deviations of the union of parts (Chan, Golub & LeVeque 1979,
    the parallel update for many parts), reduced over ``axis``; empty parts (n = 0) add nothing."""
    n, mean, m2 = (np.asarray(a, dtype=float) for a in (n, mean, m2))
    total = n.sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        mu = np.where(n > 0, n * mean, 0.0).sum(axis=axis) / total
    mu_b = mu if axis is None else np.expand_dims(mu, axis)
    spread = np.where(n > 0, m2 + n * np.square(mean - mu_b), 0.0).sum(axis=axis)
    return total, mu, spread


def selection_moments(s: Mapping[str, np.ndarray], D: int, with_ba: bool) -> tuple[float, float, float, float]:
    """Mean, variance, min and max of the kept rows of the cells ``s`` (stacked sums): the first-order
    columns, and the BA_j columns too when ``with_ba``."""
    k = s["n_kept"]
    n, mean, m2 = [k * (D + 2)], [s["first_mean"]], [s["first_m2"]]
    lo, hi = s["first_min"].min(), s["first_max"].max()
    if with_ba:
        n, mean, m2 = [*n, k * D], [*mean, s["ba_mean"]], [*m2, s["ba_m2"]]
        lo, hi = min(lo, s["ba_min"].min()), max(hi, s["ba_max"].max())
    total, mu, spread = merge_moments(np.stack(n), np.stack(mean), np.stack(m2))
    return float(mu), float(spread / total), float(lo), float(hi)


def prefix_numerators(s: Mapping[str, np.ndarray], D: int, second_order: bool, mu: float, sd: float):
    """Each replicate's denominator (R,) and S1, ST, S2 numerators of the cells ``s`` (shard, R, quarter, ...),
    the output normalised as (y - mu) / sd: those :func:`granular.study.estimators.replicate_indices` forms."""
    k = s["n_kept"].sum(axis=(0, 2))  # (R,)
    norm = k * sd**2
    d = mu - s["centre"]  # each cell's centre moved to mu
    col = s["column_sum"]
    A, B, AB = col[..., 0], col[..., -1], col[..., 1 : D + 1]
    s1 = (s["first_order_sum"] - d[..., None] * (AB - A[..., None])).sum(axis=(0, 2)) / norm[:, None]
    st = 0.5 * s["total_order_sum"].sum(axis=(0, 2)) / norm[:, None]
    two_k = 2 * s["n_kept"]
    _, _, m2 = merge_moments(
        two_k.transpose(1, 0, 2), s["ab_mean"].transpose(1, 0, 2), s["ab_m2"].transpose(1, 0, 2), (1, 2)
    )
    den = m2 / (2 * k) / sd**2
    s2 = np.zeros((len(k), 0))
    if second_order:
        js, ks = pairs(D, True)
        BA = col[..., D + 1 : 2 * D + 1]
        # sum (BA_j - mu)(AB_k - mu) - sum (A - mu)(B - mu): the n (mu - c)^2 of the two cancel
        shift = BA[..., js] + AB[..., ks] - (A + B)[..., None]
        closed = (s["second_order_sum"] - s["ab_product"][..., None] - d[..., None] * shift).sum(axis=(0, 2))
        s2 = closed / norm[:, None] - s1[:, js] - s1[:, ks]
    return den, {"S1": s1, "ST": st, "S2": s2}


def check_counts(s: Mapping[str, np.ndarray], N: int) -> None:
    """The design's refusals of :func:`granular.study.sobol.indices_dataset`, from the counts alone."""
    kept = int(s["n_kept"].sum())
    if kept < 4:
        raise ValueError(f"only {kept} of {N} Sobol' blocks are valid; no indices")


def output_indices(s: Mapping[str, np.ndarray], N: int, D: int, second_order: bool, conf: float):
    """One output's indices from its stacked sums ``s``: ``(full, convergence, mean, variance)`` as
    :func:`granular.study.sobol` keeps them (``full`` as ``replicate_indices`` returns it; ``convergence``
    its first-order result on each nested prefix N/4, N/2, N; the mean and variance of the kept rows)."""
    R = s["n_kept"].shape[1]
    n = N // R
    conv = []
    for prefix, quarters in ((N // 4, 1), (N // 2, 2), (N, QUARTERS)):
        cells = {k: v[:, :, :quarters] for k, v in s.items()}
        used = int(cells["n_kept"].sum())
        if used < 4:
            raise ValueError(f"only {used} valid blocks in the prefix of {prefix}; raise N")
        conv.append(_indices(cells, D, False, False, conf, n * quarters // QUARTERS))
    full = _indices(s, D, second_order, second_order, conf, n)
    mean, variance, _, _ = selection_moments(s, D, second_order)
    return full, conv, mean, variance


def _indices(cells, D: int, second_order: bool, with_ba: bool, conf: float, n: int) -> dict:
    """``replicate_indices``' result on the cells (the prefix's rows of every replicate, ``n`` each)."""
    k = cells["n_kept"].sum(axis=(0, 2))
    if k.min() < 2:
        raise ValueError(f"a replicate keeps {int(k.min())} of {n} blocks; at least 2 needed")
    mu, var, lo, hi = selection_moments(cells, D, with_ba)
    sd = np.sqrt(np.float64(var))
    constant = is_constant(np.array([lo, hi]))
    P = len(pairs(D, second_order)[0])
    if constant:
        den, num = np.zeros(len(k)), {"S1": np.zeros((len(k), D)), "ST": np.zeros((len(k), D))}
        num["S2"] = np.zeros((len(k), P))
    else:
        den, num = prefix_numerators(cells, D, second_order, mu, sd)
    return replicate_summary(num, den, sd, constant, D, second_order, conf)
