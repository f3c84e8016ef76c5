"""``python -m granular.accuracy``: the benchmark from the command line (the measurements themselves are
:mod:`granular.accuracy.benchmark`).

It prints a table and writes ``results/accuracy/benchmark.json``, the file rule ``accuracy_benchmark``
writes. ``--with-study`` also times the default study end to end (``default_study_s``: the wall time of
``snakemake -c2 --forceall`` in a temporary copy of the workflow). Only this command does: the rule
runs inside the workflow, and a rule does not run the workflow it is part of.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from . import benchmark as bench


def time_default_study(root: Path) -> dict:
    """The ``default_study_s`` entry: the wall time of ``snakemake -c2 --forceall`` in a fresh temporary
    copy of ``root``'s Snakefile, config/ and workflow/ (or why it was not measured)."""
    if not (root / "Snakefile").exists():
        return bench.not_measured(f"no Snakefile at {root}")
    snakemake = shutil.which("snakemake")
    if snakemake is None:
        return bench.not_measured("snakemake is not installed")
    with tempfile.TemporaryDirectory(prefix="granular-study-") as tmp:
        for item in ("Snakefile", "config", "workflow"):
            src = root / item
            if src.is_dir():
                shutil.copytree(src, Path(tmp) / item)
            elif src.exists():
                shutil.copy2(src, Path(tmp) / item)
        t0 = time.perf_counter()
        proc = subprocess.run([snakemake, "-c2", "--forceall"], cwd=tmp, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return bench.not_measured(f"snakemake -c2 --forceall failed (exit {proc.returncode}): {proc.stderr[-400:]}")
    return {
        "value": wall,
        "rel_error_t_flow": None,
        "note": (
            "wall time of `snakemake -c2 --forceall` (the default study, config/config.yaml, its own fidelity and"
            " tolerances) in a fresh temporary copy of Snakefile, config/ and workflow/; includes Snakemake's start-up"
            " and the numba cache loads of each job"
        ),
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="python -m granular.accuracy", description=__doc__.splitlines()[0])
    ap.add_argument("--with-study", action="store_true", help="also time `snakemake -c2 --forceall` in a temp copy")
    ap.add_argument("--cap", type=float, default=3.0, help="CPU-time cap per scipy run, seconds (default 3)")
    ap.add_argument("--out", default="results/accuracy/benchmark.json", help="where to write the JSON")
    ap.add_argument("--quick", action="store_true", help="smaller ensembles (for tests; not the benchmark)")
    args = ap.parse_args(argv)
    res = bench.run(cap=args.cap, quick=args.quick)
    if args.with_study:
        res["default_study_s"] = time_default_study(Path.cwd())
    print(bench.table(res))
    path = bench.write_json(res, Path(args.out))
    print(f"\nwrote {path}")
    return res


if __name__ == "__main__":
    main()
