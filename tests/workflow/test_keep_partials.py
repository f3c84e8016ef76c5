"""``keep: partials`` through Snakemake: a sharded tiny study keeps its results and the shards' partial
sums, and removes samples.nc, ensemble.nc and the shards' rows and runs once analyse has read them; its
results are those of the same study keeping everything."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
TINY = yaml.safe_load((ROOT / ".test" / "config" / "config.yaml").read_text())
TWO_SCENES = {**TINY, "scenes": {"deposition": None, "steepen": None}}

pytestmark = [pytest.mark.slow, pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")]


def run(workdir: Path, config: dict) -> None:
    (workdir / "study.yaml").write_text(yaml.safe_dump(config))
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "-c2"]
    cmd += ["--configfile", str(workdir / "study.yaml")]
    proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "PYTHONWARNINGS": ""}, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-5000:]


def test_keep_partials_keeps_the_results_and_the_partial_sums(tmp_path, same_variables):
    lean, full = tmp_path / "lean", tmp_path / "full"
    lean.mkdir(), full.mkdir()
    run(lean, {**TWO_SCENES, "keep": "partials"})
    run(full, TWO_SCENES)
    assert (lean / "results/tiny/verdict.txt").read_text() == (full / "results/tiny/verdict.txt").read_text()
    for scene in ("erosion", "ease"):
        here, there = lean / "results/tiny" / scene, full / "results/tiny" / scene
        assert not (here / "samples.nc").exists() and not (here / "ensemble.nc").exists()
        assert not list(here.glob("shards/*.nc")) and not list(here.glob("design/*.nc"))
        assert len(list(here.glob("partials/*.nc"))) == TINY["shards"]
        assert (here / "figures/worst_ratio.png").stat().st_size > 10_000
        for name in ("sobol.nc", "separation.nc"):
            same_variables(here / name, there / name)
