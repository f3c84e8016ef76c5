"""Benchmark: the sharded pipeline's own cost beside the model's, stage by stage, as N grows.

Run ``python -m benchmarks.pipeline --exponents 17 18 19``. For each N = 2^k and each scene it
runs the rules' functions of :mod:`granular.pipeline.steps` in order, each in a fresh process as Snakemake
runs a job: one :func:`~granular.pipeline.steps.evaluate_shard` per shard (its rows of the design, then the
model on them), :func:`~granular.pipeline.steps.gather` and :func:`~granular.pipeline.steps.analyse`, on the default study with
``second_order: true``, ``shards: 4`` and fidelity ``reduced`` (``--fidelity`` to change it).

Each stage reports its CPU time (``time.process_time`` around the call, imports and kernel loading
excluded) and the peak resident memory of its process (``ru_maxrss``, imports included, as a job
holds them). A shard's CPU splits into the model (``granular.study.evaluate``) and the rest
(building and writing its rows of the design, writing the shard), and the model's into its compiled kernels
(``granular.reduced.evaluate``, ``granular.full.evaluate``) and the datasets around them: the
pipeline's own CPU is everything but the model, and the ratio pipeline / model is the number to
compare across machines; ``serial_over_shards`` is (gather + analyse) / the shards' CPU and
``serial_over_model`` the same over the model's CPU alone (the issue's target reads one or the other: at
most 0.5). Both fall when the serial stages get cheaper and rise when the model does.
Every number comes from this one run on this machine; absolute seconds move with the machine and
its load, the ratios and their growth with N much less.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing as mp
import resource
import sys
import tempfile
import time
from pathlib import Path

#: The jobs of a sharded scene, in order. There is no sample job: each shard builds its own rows of the
#: design, and gather joins them into samples.nc (before: a sample job wrote the whole design, 5.8-6.8 s
#: of serial CPU at N = 2^19 with S2, 2/3 of it compressing it).
STAGES = ("shards", "summarise", "gather", "analyse")
SERIAL = ("gather", "analyse")


def study_for(N: int, *, shards: int = 4, fidelity: str = "reduced", second_order: bool = True, scenes=None):
    """The default study at ``N`` with the paper's two steps (or ``scenes``), S2 and ``shards`` shards."""
    from granular import study as st

    default = st.default_study().config()
    scenes = scenes or ("erosion", "deposition")
    return st.resolve_config(
        {
            **default,
            "N": N,
            "second_order": second_order,
            "shards": shards,
            "fidelity": fidelity,
            "scenes": {name: default["scenes"][name] for name in scenes},
        }
    )


def files_of(out: Path, study) -> dict:
    """The files of one scene's stages under ``out``."""
    return {
        "samples": str(out / "samples.nc"),
        "design": [str(out / "design" / f"{i:03d}.nc") for i in range(study.shards)],
        "shards": [str(out / "shards" / f"{i:03d}.nc") for i in range(study.shards)],
        "partials": [str(out / "partials" / f"{i:03d}.nc") for i in range(study.shards)],
        "separation_partials": [str(out / "separation_partials" / f"{i:03d}.nc") for i in range(study.shards)],
        "ensemble": str(out / "ensemble.nc"),
        "sobol": str(out / "sobol.nc"),
        "separation": str(out / "separation.nc"),
    }


def _stage(study, scene: str, stage: str, out: str, shard: int | None) -> dict:
    """One stage in this process: CPU of the call, of the model and of its compiled kernels within it,
    and the process's peak memory."""
    from granular import full, reduced
    from granular import study as st

    files = files_of(Path(out), study)
    timers = {"model_cpu": [0.0], "kernel_cpu": [0.0]}
    # granular.pipeline.steps calls st.evaluate (the model's share of the shard); the model calls the kernels'
    # entries reduced.evaluate and full.evaluate (the numerical work alone, without building datasets)
    wrapped = [(st, "evaluate", "model_cpu"), (reduced, "evaluate", "kernel_cpu"), (full, "evaluate", "kernel_cpu")]
    originals = [getattr(mod, name) for mod, name, _ in wrapped]
    if stage == "shard":
        _warm_model(study, scene)
        for (mod, name, key), fn in zip(wrapped, originals, strict=True):
            setattr(mod, name, _timed(fn, timers[key]))
    try:
        t0 = time.process_time()
        _call(study, scene, stage, files, shard)
        cpu = time.process_time() - t0
    finally:
        for (mod, name, _), fn in zip(wrapped, originals, strict=True):
            setattr(mod, name, fn)
    return {"cpu": cpu, **{k: v[0] for k, v in timers.items()}, "maxrss_MB": maxrss_mb()}


def _timed(fn, total: list):
    def timed(*args, **kwargs):
        t = time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            total[0] += time.process_time() - t

    return timed


def _call(study, scene: str, stage: str, files: dict, shard: int | None) -> None:
    from granular.pipeline import steps

    quiet = lambda line: None  # noqa: E731
    if stage == "shard":
        steps.evaluate_shard(study, scene, shard, files["design"][shard], files["shards"][shard], log=quiet)
    elif stage == "summarise":
        paths = (files[k][shard] for k in ("design", "shards", "partials", "separation_partials"))
        steps.summarise_shard(study, scene, shard, *paths, log=quiet)
    elif stage == "gather":
        steps.gather(study, scene, files["design"], files["shards"], files["samples"], files["ensemble"], log=quiet)
    elif stage == "analyse":
        sf = steps.SceneFiles(*(files[k] for k in ("samples", "ensemble", "sobol", "separation")))
        # as the workflow's analyse
        sf = dataclasses.replace(
            sf, partials=tuple(files["partials"]), separation_partials=tuple(files["separation_partials"])
        )
        steps.analyse(study, scene, sf, log=quiet)
    else:
        raise ValueError(f"stage {stage!r} is not one of shard, summarise, gather, analyse")


def _warm_model(study, scene: str) -> None:
    """Load the model's compiled kernels (a few samples of the scene), so the shard's CPU is the work."""
    from granular import study as st

    small = study.replace(N=32, shards=1)
    st.evaluate(small, scene, st.sample(small, scene))


def maxrss_mb() -> float:
    """This process's peak resident memory, MB."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10  # bytes on macOS, kB on Linux


def _child(conn, config, scene, stage, out, shard):
    from granular import study as st

    try:
        conn.send(_stage(st.resolve_config(config), scene, stage, out, shard))
    except BaseException as err:  # noqa: BLE001 - reported to the parent
        conn.send({"error": f"{type(err).__name__}: {err}"})
    finally:
        conn.close()


def run_stage(study, scene: str, stage: str, out: str, shard: int | None = None, *, fresh: bool = True) -> dict:
    """One stage, in a fresh process (``fresh``, as a workflow job) or in this one."""
    if not fresh:
        return _stage(study, scene, stage, out, shard)
    # the study goes as its resolved config (a Study does not pickle)
    return in_fresh_process(_child, study.config(), scene, stage, out, shard, what=f"{scene} {stage}")


def in_fresh_process(child, *args, what: str) -> dict:
    """``child(conn, *args)`` in a spawned process, as a workflow job runs: the dict it sends back
    (RuntimeError naming ``what`` when it sends an ``error``)."""
    ctx = mp.get_context("spawn")
    parent, conn = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=child, args=(conn, *args))
    proc.start()
    conn.close()
    result = parent.recv()
    proc.join()
    if "error" in result:
        raise RuntimeError(f"{what}: {result['error']}")
    return result


def run_scene(study, scene: str, out: Path, *, fresh: bool = True) -> dict:
    """Every stage of one scene into ``out``; per-stage CPU (s) and peak memory (MB). Under ``keep:
    partials`` there is no gather (nothing reads samples.nc and ensemble.nc): its figures are zero."""
    from granular import study as st

    out = str(out)
    res = {}
    shards = [run_stage(study, scene, "shard", out, i, fresh=fresh) for i in range(study.shards)]
    res["shards"] = {
        "cpu": sum(s["cpu"] for s in shards),
        "model_cpu": sum(s["model_cpu"] for s in shards),
        "kernel_cpu": sum(s["kernel_cpu"] for s in shards),
        "maxrss_MB": max(s["maxrss_MB"] for s in shards),
        "per_shard_cpu": [s["cpu"] for s in shards],
    }
    summaries = [run_stage(study, scene, "summarise", out, i, fresh=fresh) for i in range(study.shards)]
    res["summarise"] = {
        "cpu": sum(s["cpu"] for s in summaries),
        "maxrss_MB": max(s["maxrss_MB"] for s in summaries),
    }
    gathered = "gather" in st.design.scene_jobs(study)
    res["gather"] = run_stage(study, scene, "gather", out, fresh=fresh) if gathered else {"cpu": 0.0, "maxrss_MB": 0.0}
    res["analyse"] = run_stage(study, scene, "analyse", out, fresh=fresh)
    res["n_shards"] = study.shards
    model = res["shards"]["model_cpu"]
    own = sum(res[s]["cpu"] for s in STAGES) - model
    res["model_cpu"] = model
    res["kernel_cpu"] = res["shards"]["kernel_cpu"]
    res["pipeline_cpu"] = own
    res["ratio"] = own / model if model > 0 else float("nan")
    # the issue's target: the serial jobs (gather + analyse) against the shard jobs' CPU
    serial = sum(res[s]["cpu"] for s in SERIAL)
    res["serial_over_shards"] = serial / res["shards"]["cpu"]
    res["serial_over_model"] = serial / model if model > 0 else float("nan")
    return res


def run(
    exponents,
    *,
    scenes=None,
    fidelity: str = "reduced",
    shards: int = 4,
    shard_N: int | None = None,
    keep_files: str = "all",
    fresh: bool = True,
    keep=None,
) -> dict:
    """``{N: {scene: run_scene(...)}}`` for N = 2^k over ``exponents``; files in a temporary directory (or
    ``keep``). ``shard_N``: at least N / shard_N shards; ``keep_files``: the study's ``keep``."""
    results = {}
    with tempfile.TemporaryDirectory(prefix="granular-bench-") as tmp:
        root = Path(keep or tmp)
        for k in exponents:
            n_shards = max(shards, 2**k // shard_N) if shard_N else shards
            study = study_for(2**k, shards=n_shards, fidelity=fidelity, scenes=scenes).replace(keep=keep_files)
            results[2**k] = {}
            for name in study.scenes:
                results[2**k][name] = r = run_scene(study, name, root / f"N{2**k}" / name, fresh=fresh)
                print(f"N = 2^{k} {name}: pipeline / model {r['ratio']:.2f}", file=sys.stderr, flush=True)
    return results


def table(results: dict) -> str:
    """The results as a text table: one row per N and scene."""
    head = (
        f"{'N':>9} {'scene':<11} {'n':>3} {'shards':>7} {'(model)':>8} {'(kernel)':>8} {'summ.':>6} {'gather':>7}"
        f" {'analyse':>8} {'pipe/model':>10} {'serial/shards':>13} {'serial/model':>12}"
        f" {'peak MB (shard/summ./gather/analyse)':>37}"
    )
    lines = [head, "-" * len(head)]
    for N, scenes in results.items():
        for name, r in scenes.items():
            peaks = "/".join(f"{r[s]['maxrss_MB']:.0f}" for s in STAGES)
            lines.append(
                f"{'2^' + str(N.bit_length() - 1):>9} {name:<11} {r['n_shards']:3d} {r['shards']['cpu']:7.2f}"
                f" {r['model_cpu']:8.2f} {r['kernel_cpu']:8.2f} {r['summarise']['cpu']:6.2f} {r['gather']['cpu']:7.2f}"
                f" {r['analyse']['cpu']:8.2f}"
                f" {r['ratio']:10.2f} {r['serial_over_shards']:13.2f} {r['serial_over_model']:12.2f} {peaks:>37}"
            )
    lines.append("CPU seconds per scene (process_time of the step call); n: shards; shards: their sum (each builds")
    lines.append("its rows of the design and runs the model on them), (model) the model's part of it, (kernel) the")
    lines.append("compiled kernels' part of that; summ.: the shards' partial results, summed over the shards;")
    lines.append("pipe/model: (shards - model + summ. + gather + analyse) / model;")
    lines.append("serial/shards, serial/model: (gather + analyse) / shards, / model (the target: at most 0.5)")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--exponents", type=int, nargs="+", default=[17, 18], help="N = 2^k for each k")
    ap.add_argument("--scenes", nargs="+", default=None, help="scenes of the default study (erosion deposition)")
    ap.add_argument("--fidelity", default="reduced", help="study fidelity (reduced keeps the model cheap)")
    ap.add_argument("--shards", type=int, default=4)
    ap.add_argument("--shard-N", type=int, default=None, help="at least N / this many shards (e.g. 262144)")
    ap.add_argument("--keep", default="all", choices=["all", "partials"], help="the study's keep")
    ap.add_argument("--json", default=None, help="also write the results to this JSON file")
    args = ap.parse_args(argv)
    results = run(
        args.exponents,
        scenes=args.scenes,
        fidelity=args.fidelity,
        shards=args.shards,
        shard_N=args.shard_N,
        keep_files=args.keep,
    )
    print(
        f"fidelity {args.fidelity}, second_order true, shards {args.shards} (shard N {args.shard_N}), keep {args.keep}"
    )
    print(table(results))
    if args.json:
        Path(args.json).write_text(json.dumps({str(k): v for k, v in results.items()}, indent=2) + "\n")


if __name__ == "__main__":
    main()
