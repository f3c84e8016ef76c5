"""PRIM, the patient rule induction method (Friedman & Fisher 1999), for scenario discovery (Bryant &
Lempert 2010): boxes in input space where a binary outcome (here, the claim failing) is concentrated.

The box is found by *peeling* (repeatedly removing the ``alpha`` share of the box's samples at one end of
one input, the end whose removal leaves the highest share of failures); of the peeling trajectory the box
that best balances coverage and density (the largest F score) is taken, then *pasted and trimmed*: each
bound moved to the sample value where that balance is best, the others fixed. A restriction is kept only where it is significant: its
quasi-p-value, the one-sided binomial probability of the box's failures if the box had the failure share
it has without that restriction, is at most ``SIGNIFICANCE`` (the EMA Workbench's ``prim``). Further boxes
are found on the samples outside the earlier ones (the covering approach). Peeling by sample quantiles
does not depend on the inputs' scale: a box on log S is the box on S.

Pure numpy, on arrays: ``x`` (samples, inputs), ``y`` (samples,) boolean.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Share of the box's samples removed by one peel (Friedman & Fisher recommend 0.05-0.1).
PEEL_ALPHA = 0.05
#: Peeling stops when the box would hold fewer samples than this.
MIN_BOX_SAMPLES = 20
#: Length of the peeling trajectory kept (0.95^200 of the samples is below any box that is kept).
MAX_PEELS = 200
#: A restriction whose quasi-p-value exceeds this is dropped from the box.
SIGNIFICANCE = 0.05
#: A box is a useful region when at least this share of its samples fail.
MIN_DENSITY = 0.8
#: A further box must hold at least this share of all the failures.
MIN_COVERAGE = 0.05
#: At most this many boxes.
MAX_BOXES = 3


@dataclass(frozen=True)
class Trajectory:
    """The peeling trajectory of one box: coverage, density and mass after each peel (index 0: no peel)."""

    coverage: np.ndarray
    density: np.ndarray
    mass: np.ndarray


@dataclass(frozen=True)
class Box:
    """A box ``lower <= x <= upper`` (``-inf`` / ``inf`` where that side is not restricted).

    ``n_samples``, ``n_failing`` count the samples given to :func:`find_boxes` inside the box and outside
    every earlier box; ``coverage`` is ``n_failing`` over all the failures, ``density`` over ``n_samples``;
    ``quasi_p`` (per input; NaN where the box does not restrict it) the significance of each restriction.
    """

    lower: np.ndarray
    upper: np.ndarray
    quasi_p: np.ndarray
    n_samples: int
    n_failing: int
    coverage: float
    density: float
    trajectory: Trajectory

    @property
    def restricted(self) -> np.ndarray:
        return np.isfinite(self.lower) | np.isfinite(self.upper)


def inside(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Boolean (samples,): the rows of ``x`` inside the box."""
    return np.all((x >= lower) & (x <= upper), axis=1)


def _one_peel(x: np.ndarray, y: np.ndarray, inb: np.ndarray, dims, alpha: float):
    """The best peel of the box ``inb``: ``(n_left, failing_left, dim, side, new bound)``, None if no peel
    leaves ``MIN_BOX_SAMPLES``. ``side`` 0 raises the lower bound, 1 lowers the upper one. The best peel
    leaves the highest density; ties go to the one that removes fewer samples, then to the first input and
    the lower side, so the trajectory is the same on every machine."""
    n_box = int(np.count_nonzero(inb))
    k = max(1, int(alpha * n_box))
    yb = y[inb]
    fails = int(np.count_nonzero(yb))
    best, best_key = None, None
    for j in dims:
        xj = x[inb, j]
        cuts = ((np.partition(xj, k)[k], np.less), (np.partition(xj, -k - 1)[-k - 1], np.greater))
        for side, (cut, beyond) in enumerate(cuts):
            out = beyond(xj, cut)
            if not out.any():  # ties at the cut: remove the tied values too
                out = (xj <= cut) if side == 0 else (xj >= cut)
            n_left = n_box - int(np.count_nonzero(out))
            if n_left < MIN_BOX_SAMPLES:
                continue
            f_left = fails - int(np.count_nonzero(yb[out]))
            key = (f_left / n_left, n_left)
            if best_key is None or key > best_key:
                bound = xj[~out].min() if side == 0 else xj[~out].max()
                best, best_key = (n_left, f_left, j, side, bound), key
    return best


def peel(x: np.ndarray, y: np.ndarray, dims, alpha: float = PEEL_ALPHA):
    """The greedy peeling trajectory from the whole of ``x`` on inputs ``dims``: the boxes (lower, upper),
    the first unrestricted, and their (samples, failing) counts; it stops when the density reaches 1 or
    no peel leaves ``MIN_BOX_SAMPLES``."""
    D = x.shape[1]
    lo, hi = np.full(D, -np.inf), np.full(D, np.inf)
    inb = np.ones(x.shape[0], dtype=bool)
    boxes, counts = [(lo.copy(), hi.copy())], [(x.shape[0], int(np.count_nonzero(y)))]
    while len(boxes) < MAX_PEELS and counts[-1][1] < counts[-1][0]:
        step = _one_peel(x, y, inb, dims, alpha)
        if step is None:
            break
        n_left, f_left, j, side, bound = step
        if side == 0:
            lo[j] = bound
            inb &= x[:, j] >= bound
        else:
            hi[j] = bound
            inb &= x[:, j] <= bound
        boxes.append((lo.copy(), hi.copy()))
        counts.append((n_left, f_left))
    return boxes, np.array(counts)


def one_sided_peels(x: np.ndarray, y: np.ndarray, dims, alpha: float = PEEL_ALPHA):
    """The trajectories that peel one end of one input only, as :func:`peel` returns them: greedy peeling
    cannot reach a failing set at both ends of an input (each first peel there lowers the density), a
    one-sided peel can."""
    out = []
    D = x.shape[1]
    for j in dims:
        order = np.argsort(x[:, j], kind="stable")
        for side in (0, 1):
            rows = order if side == 0 else order[::-1]
            v, fails_after = x[rows, j], np.cumsum(y[rows][::-1])[::-1]  # failing samples from each row on
            n, start, boxes, counts = v.size, 0, [], []
            while n - start >= MIN_BOX_SAMPLES and len(boxes) < MAX_PEELS:
                lo, hi = np.full(D, -np.inf), np.full(D, np.inf)
                if start:
                    (lo if side == 0 else hi)[j] = v[start]
                boxes.append((lo, hi))
                counts.append((n - start, int(fails_after[start])))
                start = _next_distinct(v, start + max(1, int(alpha * (n - start))))
                if start >= n:
                    break
            out.append((boxes, np.array(counts)))
    return out


def _next_distinct(v: np.ndarray, i: int) -> int:
    """The first index at or after ``i`` whose value differs from ``v[i - 1]`` (a bound between values)."""
    while 0 < i < v.size and v[i] == v[i - 1]:
        i += 1
    return i


def stats(x: np.ndarray, y: np.ndarray, lower, upper) -> tuple[int, int]:
    """(samples, failing samples) inside the box."""
    inb = inside(x, lower, upper)
    return int(np.count_nonzero(inb)), int(np.count_nonzero(y[inb]))


def f_score(coverage: float, density: float) -> float:
    """The harmonic mean of coverage and density (the F1 score of the box as a classifier of failure):
    the box on a trajectory that balances the two; 1 only for a box holding every failure and nothing else."""
    return 0.0 if coverage + density == 0 else 2 * coverage * density / (coverage + density)


def _best_bound(v: np.ndarray, f: np.ndarray, side: int, n_failures: int):
    """The bound on one input (``side`` 0 lower, 1 upper) that maximizes the F score ``2 f / (n + T)`` of
    the box over the values ``v`` (failing ``f``) inside it on every other bound: (score, bound), the
    bound infinite where cutting nothing is best."""
    order = np.argsort(-v if side == 0 else v, kind="stable")  # from the far end of the box inwards
    vs, kept = v[order], np.cumsum(f[order])  # the box bounded at vs[i] holds rows 0..i
    last = np.flatnonzero(np.append(vs[1:] != vs[:-1], True))  # a bound keeps every row of its value
    score = 2 * kept[last] / (last + 1 + n_failures)
    i = int(np.argmax(score))  # ties to the smaller box's first occurrence: a deterministic choice
    bound = vs[last[i]]
    if last[i] == v.size - 1:  # keeps every row: the side is not restricted
        bound = -np.inf if side == 0 else np.inf
    return float(score[i]), bound


def refine(x: np.ndarray, y: np.ndarray, lower, upper, n_failures: int, sweeps: int = 4):
    """Pasting and trimming: each restricted bound in turn moved to the sample value that maximizes the
    box's F score with the other bounds fixed, until no bound moves (or ``sweeps`` passes). Peeling steps
    by ``alpha`` of the box; this puts each bound at the sample value where the trade-off is best."""
    lower, upper = lower.copy(), upper.copy()
    for _ in range(sweeps):
        moved = False
        for j in np.flatnonzero(np.isfinite(lower) | np.isfinite(upper)):
            for side, bounds in ((0, lower), (1, upper)):
                if not np.isfinite(bounds[j]):
                    continue
                lo, hi = lower.copy(), upper.copy()
                (lo if side == 0 else hi)[j] = -np.inf if side == 0 else np.inf
                rows = inside(x, lo, hi)
                _, bound = _best_bound(x[rows, j], y[rows], side, n_failures)
                if bound != bounds[j]:
                    bounds[j], moved = bound, True
        if not moved:
            break
    return lower, upper


def quasi_p(x: np.ndarray, y: np.ndarray, lower, upper) -> np.ndarray:
    """Per input, the quasi-p-value of the box's restriction on it (NaN where unrestricted):
    P(X >= failures in the box) for X ~ Binomial(samples in the box, density of the box without that
    restriction), as the EMA Workbench's ``prim`` computes it (``binomtest(..., alternative="greater")``)."""
    from scipy.special import betainc  # here: its import slows every job's start, and only a box needs it

    n_box, n_fail = stats(x, y, lower, upper)
    out = np.full(x.shape[1], np.nan)
    for j in np.flatnonzero(np.isfinite(lower) | np.isfinite(upper)):
        lo, hi = lower.copy(), upper.copy()
        lo[j], hi[j] = -np.inf, np.inf
        n_j, f_j = stats(x, y, lo, hi)
        p = f_j / n_j
        # P(X >= k) = I_p(k, n - k + 1), the regularized incomplete beta function
        out[j] = 1.0 if n_fail == 0 else float(betainc(n_fail, n_box - n_fail + 1, p)) if p < 1 else 1.0
    return out


def significant(x: np.ndarray, y: np.ndarray, lower, upper):
    """The box without its insignificant restrictions: the one of largest quasi-p-value above
    ``SIGNIFICANCE`` dropped, one at a time. Returns (lower, upper, quasi-p-values)."""
    lower, upper = lower.copy(), upper.copy()
    while True:
        p = quasi_p(x, y, lower, upper)
        if not np.any(p > SIGNIFICANCE):
            return lower, upper, p
        j = int(np.nanargmax(p))
        lower[j], upper[j] = -np.inf, np.inf


def best_box(x: np.ndarray, y: np.ndarray, dims, n_failures: int):
    """The box of the largest F score on the greedy trajectory and the one-sided ones, pasted and
    stripped of its insignificant restrictions: (lower, upper, quasi-p, its trajectory)."""
    best = None
    for boxes, counts in [peel(x, y, dims), *one_sided_peels(x, y, dims)]:
        cov, dens = counts[:, 1] / n_failures, counts[:, 1] / counts[:, 0]
        scores = [f_score(c, d) for c, d in zip(cov, dens, strict=True)]
        i = int(np.argmax(scores))
        if best is None or scores[i] > best[0]:
            best = (scores[i], boxes[i], Trajectory(cov, dens, counts[:, 0] / x.shape[0]))
    _, (lo, hi), trajectory = best
    for _ in range(x.shape[1]):  # each round drops a restriction or ends
        lo, hi = refine(x, y, lo, hi, int(np.count_nonzero(y)))
        kept = np.isfinite(lo) | np.isfinite(hi)
        lo, hi, p = significant(x, y, lo, hi)
        if np.array_equal(kept, np.isfinite(lo) | np.isfinite(hi)):
            break
    return lo, hi, p, trajectory


def find_boxes(x: np.ndarray, y: np.ndarray, dims=None) -> list[Box]:
    """The boxes of the failing samples ``y`` among ``x`` (samples, inputs), peeled on inputs ``dims``
    (default all): the first always (check its density against ``MIN_DENSITY`` for a useful region),
    then, while the last was useful, further boxes on the samples outside the earlier ones that hold at
    least ``MIN_COVERAGE`` of the failures with a useful density, at most ``MAX_BOXES``."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=bool)
    dims = list(range(x.shape[1])) if dims is None else list(dims)
    total = int(np.count_nonzero(y))
    if total == 0 or x.shape[0] < MIN_BOX_SAMPLES:
        return []
    boxes: list[Box] = []
    left = np.ones(x.shape[0], dtype=bool)
    while len(boxes) < MAX_BOXES and np.count_nonzero(y[left]):
        xl, yl = x[left], y[left]
        if xl.shape[0] < MIN_BOX_SAMPLES:
            break
        lo, hi, p, trajectory = best_box(xl, yl, dims, total)
        n, f = stats(xl, yl, lo, hi)
        box = Box(lo, hi, p, n, f, f / total, f / n if n else 0.0, trajectory)
        if boxes and (box.density < MIN_DENSITY or box.coverage < MIN_COVERAGE or not box.restricted.any()):
            break
        boxes.append(box)
        if box.density < MIN_DENSITY or not box.restricted.any():
            break
        left &= ~inside(x, lo, hi)
    return boxes
