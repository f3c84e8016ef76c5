"""Benchmark: how often the sequential study's final intervals cover the truth, with and without the
correction for optional stopping (docs/howto/accuracy_on_demand.md's table).

Run ``python -m benchmarks.coverage`` (``--problems ishigami`` for one). Each problem is run to a target
half-width of 0.02 from N = 64 (``N_max`` 2^15) with :func:`granular.study.sequential_indices`, once per
seed of :data:`SEEDS`, with ``correction`` false and true; at the stopping look it reports the fraction
of judged S1 and ST intervals holding the truth, the median over indices of the mean half-width over
1.96 times the RMS error, and the mean N reached. The truths: Ishigami's and Sobol' G's analytic
indices, and for the default box's erosion scene (closed form) an independent design at N = 2^17.
``tests/study/test_sequential.py`` requires the corrected coverage and width of each problem.
"""

from __future__ import annotations

import argparse

import numpy as np

from granular import study as st
from granular.study.sequential import judged_halfwidths

#: The seeds of a coverage run, one sequential study each.
SEEDS = range(1, 41)
ISHIGAMI_A, ISHIGAMI_B = 7.0, 0.1
G_A = np.array([0.0, 1.0, 4.5, 9.0, 99.0, 99.0])
PROBLEMS = ("ishigami", "sobol_g", "default_box")


def ishigami(U):
    x = -np.pi + 2 * np.pi * U[:, :3]
    return {"y": np.sin(x[:, 0]) + ISHIGAMI_A * np.sin(x[:, 1]) ** 2 + ISHIGAMI_B * x[:, 2] ** 4 * np.sin(x[:, 0])}


def ishigami_truth():
    """Analytic S1 and ST of Ishigami (Saltelli et al. 2008, the Primer), the dummy's 0 last."""
    a, b = ISHIGAMI_A, ISHIGAMI_B
    V1, V2, V13 = 0.5 * (1 + b * np.pi**4 / 5) ** 2, a**2 / 8, 8 * b**2 * np.pi**8 / 225
    V = V1 + V2 + V13
    return {"S1": np.array([V1, V2, 0, 0]) / V, "ST": np.array([V1 + V13, V2, V13, 0]) / V}


def sobol_g(U):
    return {"y": np.prod((np.abs(4 * U[:, :6] - 2) + G_A) / (1 + G_A), axis=1)}


def sobol_g_truth():
    """Analytic S1 and ST of Sobol' G: V_i = 1 / (3 (1 + a_i)^2), V = prod(1 + V_i) - 1."""
    Vi = 1 / (3 * (1 + G_A) ** 2)
    V = np.prod(1 + Vi) - 1
    return {"S1": np.r_[Vi / V, 0], "ST": np.r_[Vi * np.prod(1 + Vi) / (1 + Vi) / V, 0]}


def names_of(D):
    return [f"x{i}" for i in range(D)] + ["dummy"]


def box_reference():
    """The default box's erosion scene (closed form): indices of an independent design at N = 2^17 (seeds
    not used by :func:`coverage`, R = 1) and, from a second one, the reference's own error."""
    study = st.default_study().replace(fidelity="closed_form")
    names, f = st.scene_function(study, "erosion")
    refs = []
    for seed in (9001, 9002):
        U = st.unit_design(names, 2**17, seed=seed)
        y = f(U)
        refs.append(
            {k: np.array([st.replicate_indices(y[o], len(names), False, 1, 0.95)[k] for o in y]) for k in ("S1", "ST")}
        )
    return names, f, refs


def problem(name):
    """``(names, f, truth, references)`` of a problem; ``references`` are the default box's two (else None)."""
    if name == "ishigami":
        return names_of(3), ishigami, ishigami_truth(), None
    if name == "sobol_g":
        return names_of(6), sobol_g, sobol_g_truth(), None
    names, f, refs = box_reference()
    return names, f, refs[0], refs


def coverage(f, names, truth, target, N0=64):
    """Over :data:`SEEDS`, at the stopping look: the fraction of judged S1 and ST intervals (real
    parameters) holding the truth; the median over indices of mean half-width / (1.96 RMS error);
    the mean N reached."""
    truth = {k: np.atleast_2d(v) for k, v in truth.items()}  # (output, parameter), the dummy included
    hits, widths, errors, Ns = [], [], [], []
    for seed in SEEDS:
        run = st.sequential_indices(f, names, N0, target, seed=seed)
        hw, judged = judged_halfwidths(run.indices, ("S1", "ST"), list(run.indices["output"].values))
        est = np.concatenate([run.indices[k].values.ravel() for k in ("S1", "ST")])
        err = est - np.concatenate([truth[k].ravel() for k in ("S1", "ST")])
        hits.append(np.abs(err[judged]) <= hw[judged])
        widths.append(np.where(judged, hw, np.nan))
        errors.append(np.where(judged, err, np.nan))
        Ns.append(run.N)
    widths, errors = np.array(widths), np.array(errors)
    ever = np.isfinite(widths).any(axis=0)  # indices judged in some seed (never the dummy's)
    widths, errors = widths[:, ever], errors[:, ever]
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.nanmean(widths, axis=0) / (1.96 * np.sqrt(np.nanmean(errors**2, axis=0)))
    return np.concatenate(hits).mean(), np.nanmedian(ratio), np.mean(Ns)


def target(correction: bool) -> st.Target:
    """The target of the docs' table: half-width 0.02, N_max 2^15."""
    return st.Target(halfwidth=0.02, N_max=2**15, correction=correction)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--problems", nargs="+", choices=PROBLEMS, default=list(PROBLEMS))
    args = ap.parse_args(argv)
    print(f"target 0.02, N_max 2^15, first look N = 64, {len(SEEDS)} seeds")
    print(f"{'problem':<12} {'correction':<10} {'coverage':>8} {'hw / (1.96 RMS)':>15} {'mean N':>7}")
    for name in args.problems:
        names, f, truth, _ = problem(name)
        for correction in (False, True):
            cov, ratio, N = coverage(f, names, truth, target(correction))
            print(f"{name:<12} {str(correction):<10} {cov:8.3f} {ratio:15.2f} {N:7.0f}", flush=True)


if __name__ == "__main__":
    main()
