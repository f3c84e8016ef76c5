"""Benchmark: analyse from the whole ensemble (the old path) and from the shards' partial sums, side by side.

Run ``python -m benchmarks.partials --exponents 17 18 19``. For each N = 2^k it runs one scene of the
default study with ``second_order: true``, ``shards: 4`` and fidelity ``reduced`` through the shards
and gather (:mod:`benchmarks.pipeline`), then measures, each in a fresh process as a workflow job runs:

* ``imports``: the process with granular, xarray and matplotlib imported and nothing done (the floor
  every job pays),
* ``sobol_old``: sobol.nc's dataset from the ensemble (its outputs read, :func:`granular.study.sobol_indices`),
* ``sobol_partials``: the same from the shards' partial files (:func:`granular.study.partial_indices`),
* ``separation``: the separation check (samples and the ensemble's wave time, t_flow, valid, status read,
  :func:`granular.study.separation`), which both paths run the same way,
* ``analyse_old`` and ``analyse_partials``: the whole :func:`granular.pipeline.steps.analyse` (no figures) from
  the ensemble and from the shards' partial results (Sobol' sums and separation summaries).

Each reports its CPU time (``time.process_time`` around the work, imports excluded) and the peak
resident memory of its process (``ru_maxrss``, imports included). The two Sobol' stages' datasets are
compared: the largest difference relative to each variable's largest magnitude is printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

from benchmarks import pipeline

STAGES = ("imports", "sobol_old", "sobol_partials", "separation", "analyse_old", "analyse_partials")


def _work(study, scene: str, stage: str, files: dict):
    import matplotlib

    matplotlib.use("Agg")
    from granular import io
    from granular import study as st
    from granular.pipeline import steps

    if stage == "imports":
        return None
    if stage == "sobol_old":
        with io.open_netcdf(files["ensemble"], drop=["sample"]) as lazy:
            ens = lazy[st.sobol_variables(study, scene)].load()
        return st.sobol_indices(study, scene, ens)
    if stage == "sobol_partials":
        return st.partial_indices(study, scene, [io.read_netcdf(p) for p in files["partials"]])
    if stage == "separation":
        with io.open_netcdf(files["ensemble"], drop=["sample"]) as lazy:
            ens = lazy[st.separation_variables(study, scene, lazy.data_vars)].load()
        inputs = io.read_netcdf(files["samples"], variables=list(study.inputs(scene)), index=False)
        return st.separation(study, scene, inputs, ens)
    sf = steps.SceneFiles(*(files[k] for k in ("samples", "ensemble", "sobol", "separation")))
    if stage == "analyse_partials":
        sf = dataclasses.replace(
            sf, partials=tuple(files["partials"]), separation_partials=tuple(files["separation_partials"])
        )
    steps.analyse(study, scene, sf, log=lambda line: None)
    return None


def _child(conn, config, scene, stage, out):
    import matplotlib

    matplotlib.use("Agg")
    from granular import io  # the imports every job pays, before the clock
    from granular import study as st
    from granular.pipeline import steps  # noqa: F401

    try:
        study = st.resolve_config(config)
        files = _files(out, study)
        t0 = time.process_time()
        ds = _work(study, scene, stage, files)
        cpu = time.process_time() - t0
        if ds is not None and stage.startswith("sobol"):
            io.write_netcdf(ds, str(Path(out) / f"{stage}.nc"), provenance=st.provenance(study, scene))
        conn.send({"cpu": cpu, "maxrss_MB": pipeline.maxrss_mb()})
    except BaseException as err:  # noqa: BLE001 - reported to the parent
        conn.send({"error": f"{type(err).__name__}: {err}"})
    finally:
        conn.close()


def _files(out, study) -> dict:
    out = Path(out)
    files = pipeline.files_of(out, study)
    files["sobol"], files["separation"] = str(out / "bench-sobol.nc"), str(out / "bench-separation.nc")
    return files


def run_stage(study, scene: str, stage: str, out: str) -> dict:
    """One stage in a fresh process: its CPU (s) and the process's peak memory (MB)."""
    return pipeline.in_fresh_process(_child, study.config(), scene, stage, str(out), what=f"{scene} {stage}")


def largest_difference(a_path: str, b_path: str) -> dict:
    """The largest |a - b| over the float variables of two sobol.nc datasets, relative to each variable's
    largest |a|: over the half-widths (``*_conf*`` and the noise floors built on them, differences of nearly equal replicate estimates, which
    amplify round-off) and over every other float variable; the other variables must be equal."""
    import numpy as np

    from granular import io

    a, b = io.read_netcdf(a_path), io.read_netcdf(b_path)
    worst = {"indices": 0.0, "half_widths": 0.0}
    for name in a.data_vars:
        x, y = a[name].values, b[name].values
        if x.dtype.kind != "f":
            assert np.array_equal(x, y), name
        elif np.isfinite(x).any() and (scale := np.nanmax(np.abs(x))) > 0:
            # a noise floor is |dummy index| + its half-width: it carries the half-width's round-off
            kind = "half_widths" if "_conf" in name or name.startswith("noise_floor") else "indices"
            worst[kind] = max(worst[kind], float(np.nanmax(np.abs(x - y)) / scale))
    return worst


def run(exponents, *, scene: str = "erosion", fidelity: str = "reduced", shards: int = 4, keep=None) -> dict:
    """``{N: {stage: {cpu, maxrss_MB}}}`` for N = 2^k over ``exponents``."""
    results = {}
    with tempfile.TemporaryDirectory(prefix="granular-bench-partials-") as tmp:
        root = Path(keep or tmp)
        for k in exponents:
            study = pipeline.study_for(2**k, shards=shards, fidelity=fidelity, scenes=[scene])
            out = root / f"N{2**k}" / scene
            for i in range(study.shards):
                pipeline.run_stage(study, scene, "shard", str(out), i)
                pipeline.run_stage(study, scene, "summarise", str(out), i)
            pipeline.run_stage(study, scene, "gather", str(out))
            results[2**k] = r = {stage: run_stage(study, scene, stage, out) for stage in STAGES}
            r["largest_difference"] = largest_difference(str(out / "sobol_old.nc"), str(out / "sobol_partials.nc"))
            print(f"N = 2^{k} {scene}: measured", file=sys.stderr, flush=True)
    return results


def table(results: dict) -> str:
    """CPU seconds and peak MB of each stage, one row per N, old and partials side by side."""
    head = f"{'N':>5} " + " ".join(f"{s:>17}" for s in STAGES) + f" {'diff S':>8} {'diff conf':>9}"
    lines = [head, f"{'':>5} " + " ".join(f"{'CPU s / peak MB':>17}" for _ in STAGES), "-" * len(head)]
    for N, r in results.items():
        cells = " ".join(f"{r[s]['cpu']:8.2f} / {r[s]['maxrss_MB']:6.0f}" for s in STAGES)
        diff = r["largest_difference"]
        lines.append(f"{'2^' + str(N.bit_length() - 1):>5} {cells} {diff['indices']:8.1e} {diff['half_widths']:9.1e}")
    lines.append("diff S, diff conf: largest |old - partials| over sobol.nc's float variables, relative to each one's")
    lines.append(
        "largest |value|: the half-widths (*_conf, noise_floor_*) apart from the rest (indices, per-replicate values, moments)"
    )
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--exponents", type=int, nargs="+", default=[17, 18, 19], help="N = 2^k for each k")
    ap.add_argument("--scene", default="erosion")
    ap.add_argument("--fidelity", default="reduced")
    ap.add_argument("--shards", type=int, default=4)
    ap.add_argument("--json", default=None, help="also write the results to this JSON file")
    args = ap.parse_args(argv)
    results = run(args.exponents, scene=args.scene, fidelity=args.fidelity, shards=args.shards)
    if args.json:
        Path(args.json).write_text(json.dumps({str(k): v for k, v in results.items()}, indent=2) + "\n")
    print(f"scene {args.scene}, fidelity {args.fidelity}, second_order true, shards {args.shards}")
    print(table(results))


if __name__ == "__main__":
    main()
