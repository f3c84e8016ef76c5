"""A sharded study with ``sobol.target``: Snakemake runs look after look through its checkpoint, each
look a new set of shards, and ends with the numbers of the one-job run (granular.run_study)."""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

import granular
from granular.pipeline import sequential_steps
from tests import snakemake_cli

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
STUDY = {
    "study": "looks",
    "N": 256,
    "shards": 2,
    "fidelity": "adaptive",
    "scenes": {"deposition": None, "ease": None, "steepen": None},
    "sobol": {"target": {"halfwidth": 0.2}},  # two looks: N = 256, then 512
}


def snakemake(workdir: Path, *args) -> subprocess.CompletedProcess:
    (workdir / "study.yaml").write_text(yaml.safe_dump(STUDY))
    cmd = ["-s", str(ROOT / "Snakefile"), "-d", str(workdir), "-c2", *args]
    cmd += ["--configfile", str(workdir / "study.yaml")]
    env = {**os.environ, "PYTHONWARNINGS": ""}
    proc = snakemake_cli.run(cmd, env=env, timeout=900)
    assert proc.returncode == 0, f"snakemake failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
    return proc


def test_a_sharded_target_runs_look_by_look_to_the_one_job_numbers(tmp_path):
    snakemake(tmp_path)
    out = tmp_path / "results/looks/erosion"
    record = sequential_steps.read_record(str(out / f"looks/{len(list((out / 'looks').iterdir())) - 1}/record.json"))
    n_looks = len(record["looks"])
    assert n_looks >= 2 and record["stop_reason"] == "target"
    # every look but the last asked for another; each ran its own shards on new blocks only
    for k in range(n_looks):
        assert sequential_steps.stopped(str(out / f"looks/{k}/record.json")) == (k == n_looks - 1)
        assert sorted(p.name for p in (out / f"looks/{k}/shards").iterdir()) == ["000.nc", "001.nc"]
    with xr.open_dataset(out / "looks/1/todo.nc") as todo:
        assert todo.sizes["sample"] >= 256 * 8  # the new blocks of look 1 (and any audit change)

    one_job = granular.run_study({**STUDY, "shards": 1}, out=tmp_path / "one", log=lambda line: None)
    compared = 0
    for name in ("samples", "ensemble", "sobol", "separation"):
        with xr.open_dataset(out / f"{name}.nc") as a, xr.open_dataset(tmp_path / "one/erosion" / f"{name}.nc") as b:
            assert set(a.variables) == set(b.variables)
            for v in a.variables:
                if v != "look_seconds":  # wall time: the one number the two shapes do not share
                    x, y = a[v].values, b[v].values
                    assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f"{name}.nc: {v} differs"
                    compared += 1
    assert compared > 60
    assert one_job.scenes["erosion"].sobol.attrs["N_reached"] == 256 * 2 ** (n_looks - 1)
    verdict = (tmp_path / "results/looks/verdict.txt").read_text()
    assert f"accuracy: N = {256 * 2 ** (n_looks - 1)} reached (target reached)" in verdict
    # a second run has nothing to do: the checkpoints' records stand
    dry = snakemake(tmp_path, "-n")
    assert "Nothing to be done" in dry.stdout + dry.stderr
