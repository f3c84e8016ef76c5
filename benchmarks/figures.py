"""Benchmark: the CPU of one scene's figures, this package's code against another checkout's, side by side.

Run ``python -m benchmarks.figures --old /tmp/granular-main results/default/ease results/default/erosion``
(``--old``: a directory holding another version's ``granular`` package, e.g. ``git archive main granular |
tar -x -C /tmp/granular-main``). Each scene directory holds ``samples.nc``, ``sobol.nc`` and
``separation.nc`` as the workflow writes them. For each round and scene the old and the new code run in
turn, each in a fresh process as a ``scene`` job draws: ``granular.pipeline.steps._figures`` on the scene's files,
the figures written as PNG into a temporary directory (or ``--keep``, to look at them).

Each run reports CPU seconds (``time.process_time``): ``import`` (importing ``granular.plotting``, hence
matplotlib), ``read`` (the three netCDF files), ``figures`` (the rest of ``_figures``: laying out, drawing
and saving every figure, with the fonts' and the mathtext parser's setup that the first figure pays) and
each figure's own share. Old and new alternate, so a change in the machine's load falls on both; the
ratio new / old is the number to compare across machines.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

# Run in a fresh interpreter against either checkout (the old one need not have this module), so it
# uses nothing but the steps module (granular.pipeline.steps, granular.steps before) and granular.io.
_CHILD = r"""
import json, sys, time
from pathlib import Path
from granular import io
try:
    from granular.pipeline import steps
except ImportError:  # a checkout from before the pipeline package
    from granular import steps
scene, out, names = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3:]
t = time.process_time()
from granular import plotting  # noqa: F401 (matplotlib, as the job imports it)
imp = time.process_time() - t
read = [0.0]
reader = io.read_netcdf
def timed(*a, **k):
    t = time.process_time()
    try:
        return reader(*a, **k)
    finally:
        read[0] += time.process_time() - t
io.read_netcdf = timed
marks = []
files = steps.SceneFiles(*(str(scene / f"{n}.nc") for n in ("samples", "ensemble", "sobol", "separation")),
                         figures={n: str(out / f"{n}.png") for n in names})
t0 = time.process_time()
steps._figures(files, lambda line: marks.append(time.process_time()))
each = [b - a for a, b in zip([t0 + read[0], *marks], marks)]
print(json.dumps({"import": imp, "read": read[0], "figures": marks[-1] - t0 - read[0], **dict(zip(names, each)),
                  "package": steps.__file__}))
"""

FIGURES = ("indices", "convergence", "second_order", "ratio_distribution", "worst_ratio", "ratio_angle")


def figure_names(scene: Path) -> list[str]:
    """The figures the workflow draws for the scene: second_order only where sobol.nc has S2."""
    import xarray as xr

    with xr.open_dataset(scene / "sobol.nc") as ds:
        s2 = "S2" in ds
    return [n for n in FIGURES if s2 or n != "second_order"]


def run_once(tree: Path, scene: Path, out: Path) -> dict:
    """One scene's figures drawn by the ``granular`` package in ``tree``, in a fresh process."""
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg"}
    # -P and another working directory: a checkout in the working directory would shadow PYTHONPATH
    cmd = [sys.executable, "-P", "-c", _CHILD, str(scene.resolve()), str(out.resolve()), *figure_names(scene)]
    done = subprocess.run(cmd, env=env, cwd=out, capture_output=True, text=True, check=False)
    if done.returncode:
        raise RuntimeError(f"{tree} on {scene} failed:\n{done.stderr[-2000:]}")
    res = json.loads(done.stdout.strip().splitlines()[-1])
    if not Path(res.pop("package")).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f"the run meant for {tree} imported granular from elsewhere")
    return res


def compare(old: Path, new: Path, scenes: list[Path], rounds: int = 3, keep: Path | None = None) -> dict:
    """``{scene: {"old": [run, ...], "new": [...]}}``, old and new alternating in every round."""
    res = {s.name: {"old": [], "new": []} for s in scenes}
    with tempfile.TemporaryDirectory(prefix="granular-figbench-") as tmp:
        root = keep or Path(tmp)
        for r in range(rounds):
            for s in scenes:
                for which, tree in (("old", old), ("new", new)) if r % 2 == 0 else (("new", new), ("old", old)):
                    res[s.name][which].append(run_once(tree, s, root / which / s.name))
    return res


def table(res: dict) -> str:
    """Medians over the rounds (min .. max of ``figures``) and the ratios new / old of each scene's medians
    and minima (on a loaded machine the minimum is the steadier of the two)."""
    lines = []
    for scene, runs in res.items():
        keys = [k for k in runs["old"][0] if k in runs["new"][0]]
        lines.append(f"{scene}: CPU s, median of {len(runs['old'])} fresh processes each")
        lines.append(f"  {'':4} " + " ".join(f"{k[:12]:>12}" for k in keys) + f" {'figures min..max':>17}")
        for which in ("old", "new"):
            med = [statistics.median(r[k] for r in runs[which]) for k in keys]
            span = [r["figures"] for r in runs[which]]
            lines.append(f"  {which:4} " + " ".join(f"{v:12.3f}" for v in med) + f" {min(span):8.3f}..{max(span):.3f}")
        fig = {w: [r["figures"] for r in runs[w]] for w in ("old", "new")}
        med, low = (f(fig["new"]) / f(fig["old"]) for f in (statistics.median, min))
        lines.append(f"  figures new / old: {med:.2f} (medians), {low:.2f} (minima)")
    return "\n".join(lines)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scenes", nargs="+", type=Path, help="scene directories (samples.nc, sobol.nc, separation.nc)")
    p.add_argument("--old", type=Path, required=True, help="a directory holding the other granular package")
    p.add_argument("--new", type=Path, default=Path(__file__).resolve().parents[1], help="default: this checkout")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--keep", type=Path, default=None, help="write the figures here (old/, new/) to look at them")
    p.add_argument("--json", type=Path, default=None, help="also write the runs here")
    a = p.parse_args(argv)
    for tree in (a.old, a.new):
        if not any((tree / "granular" / p).is_file() for p in ("plotting.py", "plotting/__init__.py")):
            raise SystemExit(f"--old/--new {tree}: no granular/plotting there")
    res = compare(a.old, a.new, a.scenes, a.rounds, a.keep)
    if a.json:
        a.json.write_text(json.dumps(res, indent=1))
    print(table(res))


if __name__ == "__main__":
    main()
