"""Benchmark: accuracy on demand, granular's sequential Sobol' study beside OpenTURNS' SobolSimulationAlgorithm.

Run ``python -m benchmarks.adaptive`` (needs the ``bench`` extra, ``pip install -e ".[bench]"``).
On the default study's box and scene ``erosion`` at fidelity ``reduced`` (the slow-manifold model:
2.7 us a run here, as cheap as the closed form, so no reason to take the coarser one), outputs
t_e / t_flow and t_flow, both tools are asked for the same 95 % half-width on S1 and ST of every
parameter, 0.05, 0.01 and 0.002, from many seeds each (``--scene deposition``: t_d / t_flow and t_flow):

* granular: :func:`granular.study.sequential.sequential_indices` on the scene's model as a function
  of the unit cube (:func:`granular.study.sequential.scene_function`), one design for both outputs.
* OpenTURNS: ``SobolSimulationAlgorithm`` on the same function, its inputs drawn from the same box
  (``ot.Uniform`` and ``ot.LogUniform`` marginals, mapped back to the unit cube by their CDFs), with
  the Martinez estimator and its asymptotic (normal) distribution, batches of
  :func:`experiment_size` base rows, index quantile level 0.05 (its interval is the alpha / 2 ..
  1 - alpha / 2 quantiles, so 0.05 is the 95 % interval) and epsilon = 2 x half-width (it stops on the
  interval's length). It stops on the aggregated indices of a multivariate function, so it runs once
  per output and its model runs add up. Martinez because it needs the fewest runs of OpenTURNS'
  estimators with an asymptotic distribution here: at 0.01 on t_e / t_flow (one seed) 0.95 M runs,
  against 2.66 M for Saltelli and 4.34 M for Jansen; being a correlation, it is also free of the
  output's mean.

Each result is scored against a reference (:func:`reference`): two independent designs of
:data:`REFERENCE_N` base rows (one scrambling each, seeds no run below uses), averaged, their
difference its error. The real error of a run is max |estimate - reference| over S1 and ST of the
real parameters and both outputs; its coverage the fraction of those intervals holding the reference.
Wall times are this machine's under its load; the runs and N do not depend on it.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

TARGETS = (0.05, 0.01, 0.002)
#: Seeds of the reference designs: scipy's scrambling seeds directly, which no benchmark run draws (they
#: take 0, 1, ... through the study's replicate streams, and OpenTURNS its own generator).
REFERENCE_SEEDS = (2**31 - 1, 2**31 - 2)
REFERENCE_N = 2**20
#: OpenTURNS' smallest batch (base rows per outer iteration): the per-batch estimator's O(1/n) bias,
#: which averaging the batches does not remove, is a correlation's, at most 0.385 / 2n = 1.9e-4 at 1024,
#: below the smallest target.
EXPERIMENT_SIZE = 1024
N0 = 256  # granular's first N (R = 4 replicates of 64 base rows)
N_MAX = 2**23
INDICES = ("S1", "ST")
METHODS = ("granular", "openturns", "granular_uncorrected")


@dataclass(frozen=True)
class Box:
    """A scene's model as a function of the unit cube, restricted to the benchmarked outputs."""

    names: tuple[str, ...]  # design columns, the dummy last
    specs: tuple[dict, ...]  # the real parameters' distributions
    outputs: tuple[str, ...]
    evaluate: Callable[[np.ndarray], dict]

    @property
    def real(self) -> tuple[str, ...]:
        return self.names[: len(self.specs)]


@dataclass
class Run:
    """One tool's answer at one target and seed: indices and half-widths (output, real parameter)."""

    method: str
    target: float
    seed: int
    N: int  # base rows reached (OpenTURNS: the largest over its per-output runs)
    runs: int  # model runs
    seconds: float
    stop: str
    S1: np.ndarray
    ST: np.ndarray
    S1_conf: np.ndarray
    ST_conf: np.ndarray


def experiment_size(target: float) -> int:
    """OpenTURNS' batch at a target: a power of two of about 0.04 / target^2 base rows, at least
    :data:`EXPERIMENT_SIZE`. It needs ~14 / target^2 base rows here (measured: 1.4e5 at 0.01), so a batch
    is ~1/350 of them (the stop overshoots by less than that) and the ~15 ms each call of the model
    costs beside its rows stays below a tenth of the run."""
    return max(EXPERIMENT_SIZE, 2 ** int(math.log2(0.04 / target**2)))


def box(study=None, scene_name: str = "erosion", outputs=None) -> Box:
    """The default study's (or ``study``'s) scene as a :class:`Box` at fidelity ``reduced``; ``outputs``
    by default its wave time over t_flow, and t_flow."""
    from granular import study as st
    from granular.study.sequential import scene_function

    study = (study or st.default_study()).replace(fidelity="reduced")
    names, evaluate = scene_function(study, scene_name)
    outputs = outputs or (f"{study.scene(scene_name).scene.wave_time}_over_t_flow", "t_flow")
    real = [n for n in names if n != st.DUMMY]
    if list(names[: len(real)]) != real:
        raise ValueError(f"the dummy must be the last design column, got {names}")
    specs = tuple(study.input_spec(scene_name, n) for n in real)

    def selected(U):
        values = evaluate(U)
        missing = [o for o in outputs if o not in values]
        if missing:
            raise KeyError(f"scene {scene_name} has no output {missing[0]!r}; it has {', '.join(values)}")
        return {o: np.asarray(values[o], dtype=float) for o in outputs}

    return Box(tuple(names), specs, tuple(outputs), selected)


def evaluate_design(bx: Box, U: np.ndarray, chunk_rows: int = 2**18) -> dict[str, np.ndarray]:
    """The box's outputs on the rows of ``U``, ``chunk_rows`` at a time (bounded memory at high N)."""
    parts = [bx.evaluate(U[i : i + chunk_rows]) for i in range(0, len(U), chunk_rows)]
    return {o: np.concatenate([p[o] for p in parts]) for o in bx.outputs}


def reference(bx: Box, N: int = REFERENCE_N, seeds=REFERENCE_SEEDS) -> dict:
    """High-N indices from independent designs (one scrambling each): their mean and its error.

    Returns ``S1``, ``ST`` (output, real parameter) averaged over the ``seeds``, ``error``: the largest
    |a - b| between two of them (the error of one design, about; the mean's is ~half of it), and
    ``seconds``."""
    from granular.study import replicate_indices, unit_design

    t0 = time.perf_counter()
    D, P = len(bx.names), len(bx.specs)
    per_seed = []
    for seed in seeds:
        Y = evaluate_design(bx, unit_design(list(bx.names), N, seed=seed))
        est = {o: replicate_indices(Y[o], D, False, 1, 0.95) for o in bx.outputs}
        per_seed.append({k: np.array([est[o][k][:P] for o in bx.outputs]) for k in INDICES})
    out = {k: np.mean([s[k] for s in per_seed], axis=0) for k in INDICES}
    spread = [np.abs(a[k] - b[k]).max() for k in INDICES for a in per_seed for b in per_seed]
    return {**out, "error": float(max(spread)), "N": N, "seeds": list(seeds), "seconds": time.perf_counter() - t0}


def granular_run(
    bx: Box, target: float, seed: int, *, N0: int = N0, N_max: int = N_MAX, level=0.95, correction: bool = True
) -> Run:
    """granular's sequential study asked for ``target`` on S1 and ST of every output (``correction``: its
    two-look rule against optional stopping; without it, the method is named ``granular_uncorrected``)."""
    from granular.study import Target
    from granular.study.sequential import sequential_indices

    t0 = time.perf_counter()
    res = sequential_indices(
        bx.evaluate,
        list(bx.names),
        N0,
        Target(halfwidth=target, N_max=N_max, correction=correction),
        seed=seed,
        confidence_level=level,
    )
    seconds = time.perf_counter() - t0
    ds = res.indices.sel(output=list(bx.outputs), parameter=list(bx.real))
    arrays = {k: ds[k].transpose("output", "parameter").values for k in ("S1", "ST", "S1_conf", "ST_conf")}
    method = "granular" if correction else "granular_uncorrected"
    return Run(method, target, seed, int(res.N), int(res.runs), seconds, str(res.stop_reason), **arrays)


def ot_distribution(bx: Box):
    """The box as an OpenTURNS joint distribution of independent marginals (uniform and loguniform only)."""
    import openturns as ot

    marginals = []
    for name, spec in zip(bx.real, bx.specs, strict=True):
        if spec["distribution"] == "uniform":
            marginals.append(ot.Uniform(spec["lower"], spec["upper"]))
        elif spec["distribution"] == "loguniform":
            marginals.append(ot.LogUniform(math.log(spec["lower"]), math.log(spec["upper"])))
        else:
            raise ValueError(
                f"parameter {name}: distribution {spec['distribution']!r} is not one the benchmark maps to"
                " OpenTURNS (uniform, loguniform)"
            )
    return ot.JointDistribution(marginals)


def unit_rows(bx: Box, X) -> np.ndarray:
    """Points of the box (OpenTURNS' sample) as rows of the unit cube, the dummy column at 0.5
    (the model ignores it): each coordinate through its marginal's CDF."""
    X = np.asarray(X, dtype=float)
    U = np.full((len(X), len(bx.names)), 0.5)
    for j, spec in enumerate(bx.specs):
        lo, hi = spec["lower"], spec["upper"]
        if spec["distribution"] == "loguniform":
            U[:, j] = np.log(X[:, j] / lo) / math.log(hi / lo)
        else:
            U[:, j] = (X[:, j] - lo) / (hi - lo)
    return U


def ot_output(bx: Box, output: str, target: float, seed: int, *, N_max: int, size: int, level: float) -> dict:
    """One SobolSimulationAlgorithm run on one output: estimates, half-widths, runs, base rows, seconds."""
    import openturns as ot

    calls = [0]

    def func_sample(X):
        calls[0] += len(X)
        return bx.evaluate(unit_rows(bx, X))[output][:, None]

    P = len(bx.specs)
    estimator = ot.MartinezSensitivityAlgorithm()
    estimator.setUseAsymptoticDistribution(True)
    ot.RandomGenerator.SetSeed(seed)
    algo = ot.SobolSimulationAlgorithm(ot_distribution(bx), ot.PythonFunction(P, 1, func_sample=func_sample), estimator)
    algo.setExperimentSize(size)
    algo.setBlockSize(size * (P + 2))  # one vectorised call per batch
    algo.setMaximumOuterSampling(max(1, N_max // size))
    algo.setIndexQuantileLevel(1.0 - level)  # alpha: the interval runs from alpha / 2 to 1 - alpha / 2
    algo.setIndexQuantileEpsilon(2.0 * target)  # the interval's length
    t0 = time.perf_counter()
    algo.run()
    seconds = time.perf_counter() - t0
    res = algo.getResult()
    z = float(ot.Normal().computeQuantile(0.5 + level / 2)[0])
    out = {"runs": calls[0], "seconds": seconds, "N": res.getOuterSampling() * size}
    for k, est, dist in (
        ("S1", res.getFirstOrderIndicesEstimate(), res.getFirstOrderIndicesDistribution()),
        ("ST", res.getTotalOrderIndicesEstimate(), res.getTotalOrderIndicesDistribution()),
    ):
        out[k], out[f"{k}_conf"] = np.array(est), z * np.array(dist.getStandardDeviation())
    out["stop"] = "target" if res.getOuterSampling() < algo.getMaximumOuterSampling() else "N_max"
    return out


def openturns_run(bx: Box, target: float, seed: int, *, N_max: int = N_MAX, size: int | None = None, level=0.95) -> Run:
    """OpenTURNS asked for ``target`` on every output, one algorithm run per output (seeds ``seed``, ``seed + 1``...)."""
    size = size or experiment_size(target)
    per = [
        ot_output(bx, o, target, seed * len(bx.outputs) + i, N_max=N_max, size=size, level=level)
        for i, o in enumerate(bx.outputs)
    ]
    arrays = {k: np.array([p[k] for p in per]) for k in ("S1", "ST", "S1_conf", "ST_conf")}
    stop = "target" if all(p["stop"] == "target" for p in per) else "N_max"
    N, runs, seconds = max(p["N"] for p in per), sum(p["runs"] for p in per), sum(p["seconds"] for p in per)
    return Run("openturns", target, seed, N, runs, seconds, stop, **arrays)


def score(run: Run, ref: dict) -> dict:
    """A run's real error (max |estimate - reference|) and its intervals holding the reference."""
    err = max(float(np.abs(getattr(run, k) - ref[k]).max()) for k in INDICES)
    covered = sum(int((np.abs(getattr(run, k) - ref[k]) <= getattr(run, f"{k}_conf")).sum()) for k in INDICES)
    n = sum(ref[k].size for k in INDICES)
    return {"error": err, "covered": covered, "intervals": n}


def record(run: Run, ref: dict) -> dict:
    """A run as a flat JSON-able record with its score."""
    d = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in asdict(run).items()}
    return {**d, **score(run, ref)}


def summary(records: list[dict]) -> list[dict]:
    """One row per (target, method): medians (and ranges) over the seeds, coverage pooled over them."""
    rows = []
    for target in sorted({r["target"] for r in records}, reverse=True):
        for method in METHODS:
            rs = [r for r in records if r["target"] == target and r["method"] == method]
            if not rs:
                continue
            col = {k: np.array([r[k] for r in rs], dtype=float) for k in ("N", "runs", "seconds", "error")}
            row = {"target": target, "method": method, "seeds": len(rs)}
            for k, v in col.items():
                row.update({f"{k}_median": float(np.median(v)), f"{k}_min": float(v.min()), f"{k}_max": float(v.max())})
            row["coverage"] = sum(r["covered"] for r in rs) / sum(r["intervals"] for r in rs)
            row["stopped_at_budget"] = sum(r["stop"] != "target" for r in rs)
            rows.append(row)
    return rows


def table(rows: list[dict], ref: dict) -> str:
    """The summary as a markdown table."""
    lines = [
        f"Reference: N = 2^{int(math.log2(ref['N']))} x {len(ref['seeds'])} designs, error {ref['error']:.1e}",
        "",
        "| half-width | tool | seeds | N reached (median, range) | model runs (median) | wall s (median, max)"
        " | real error (median, max) | coverage |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['target']:g} | {r['method']} | {r['seeds']} | {r['N_median']:.0f} ({r['N_min']:.0f}–{r['N_max']:.0f})"
            f" | {r['runs_median']:.3g} | {r['seconds_median']:.2f} ({r['seconds_max']:.2f})"
            f" | {r['error_median']:.2g} ({r['error_max']:.2g}) | {100 * r['coverage']:.1f} % |"
        )
    return "\n".join(lines)


def run(
    targets=TARGETS,
    seeds: int = 40,
    ot_seeds=None,
    *,
    reference_N=REFERENCE_N,
    N_max=N_MAX,
    earlier: dict | None = None,
    uncorrected_seeds: int = 0,
    scene: str = "erosion",
    log=print,
) -> dict:
    """The whole benchmark: the reference, then per target ``seeds`` granular runs and ``ot_seeds[target]``
    (default ``seeds``) OpenTURNS runs, alternating the two tools seed by seed (shared load hits both),
    and ``uncorrected_seeds`` granular runs without the correction for optional stopping.

    ``earlier``: the results of an earlier run at the same reference N (e.g. one tool alone, ``seeds = 0``
    or ``ot_seeds = 0``), whose reference is reused and whose records are kept."""
    bx = box(scene_name=scene)
    if earlier is not None and earlier.get("scene", "erosion") != scene:
        raise ValueError(f"the earlier results are of scene {earlier.get('scene', 'erosion')!r}, not {scene!r}")
    kept = earlier is not None and earlier["reference"]["N"] == reference_N
    if kept:
        ref = {k: np.asarray(v) if k in INDICES else v for k, v in earlier["reference"].items()}
    else:
        ref = reference(bx, reference_N)
    log(
        f"reference at N = {reference_N}: {ref['seconds']:.1f} s, error {ref['error']:.2e}"
        + (" (kept)" if kept else "")
    )
    ot_seeds = ot_seeds or {}
    records = list(earlier["records"]) if earlier is not None else []
    for target in targets:
        for seed in range(max(seeds, ot_seeds.get(target, seeds), uncorrected_seeds)):
            runs = [granular_run(bx, target, seed, N_max=N_max)] if seed < seeds else []
            if seed < ot_seeds.get(target, seeds):
                runs.append(openturns_run(bx, target, seed, N_max=N_max))
            if seed < uncorrected_seeds:
                runs.append(granular_run(bx, target, seed, N_max=N_max, correction=False))
            records += [record(r, ref) for r in runs]
            log(
                f"target {target:g} seed {seed}: "
                + ", ".join(f"{r.method} N {r.N} {r.runs} runs {r.seconds:.1f} s" for r in runs)
            )
    ref_out = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in ref.items()}
    return {
        "reference": ref_out,
        "scene": scene,
        "outputs": list(bx.outputs),
        "parameters": list(bx.real),
        "records": records,
        "summary": summary(records),
    }


def write(results: dict, out: Path) -> None:
    """results/accuracy/adaptive_benchmark.json (everything) and .csv (one row per run, the scores)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "adaptive_benchmark.json").write_text(json.dumps(results, indent=1) + "\n")
    keys = ("method", "target", "seed", "N", "runs", "seconds", "stop", "error", "covered", "intervals")
    with open(out / "adaptive_benchmark.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        w.writerows([r[k] for k in keys] for r in results["records"])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--targets", type=float, nargs="+", default=list(TARGETS), help="95 %% half-widths asked for")
    ap.add_argument("--seeds", type=int, default=40, help="seeds per target (granular; OpenTURNS unless --ot-seeds)")
    ap.add_argument("--ot-seeds", type=int, nargs="+", default=None, help="OpenTURNS seeds, one number per target")
    ap.add_argument("--scene", default="erosion", help="scene of the default study (erosion, deposition)")
    ap.add_argument("--uncorrected-seeds", type=int, default=0, help="granular runs without the correction")
    ap.add_argument("--earlier", default=None, help="JSON of an earlier run: its reference and records are kept")
    ap.add_argument("--reference-exponent", type=int, default=int(math.log2(REFERENCE_N)), help="reference N = 2^k")
    ap.add_argument("--out", default="results/accuracy", help="directory of the JSON and CSV files")
    args = ap.parse_args(argv)
    if args.ot_seeds is not None and len(args.ot_seeds) != len(args.targets):
        ap.error(f"--ot-seeds has {len(args.ot_seeds)} values; give one per target ({len(args.targets)})")
    ot_seeds = dict(zip(args.targets, args.ot_seeds, strict=True)) if args.ot_seeds else None
    results = json.loads(Path(args.earlier).read_text()) if args.earlier else None
    for target in args.targets:  # the files after each target: a long run leaves what it has done
        results = run(
            [target],
            args.seeds,
            ot_seeds,
            reference_N=2**args.reference_exponent,
            earlier=results,
            uncorrected_seeds=args.uncorrected_seeds,
            scene=args.scene,
        )
        write(results, Path(args.out))
    print(table(results["summary"], results["reference"]))


if __name__ == "__main__":
    main()
