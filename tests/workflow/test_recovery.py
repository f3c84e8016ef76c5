"""Crash recovery: a run killed with SIGKILL in the middle of a shard resumes with `--unlock` and the same
command, and gives the same numbers as an uninterrupted run (the default profile sets rerun-incomplete)."""

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from tests import snakemake_cli

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
# one scene whose shards run for seconds: full fidelity at a tight tolerance
STUDY = {
    "study": "crash",
    "N": 8192,
    "shards": 2,
    "fidelity": "full",
    "rtol": 1e-11,
    "progress_seconds": 0.2,
    "sobol": {"bootstrap": 20},
    "scenes": {"deposition": None},
}
TARGET = "results/crash/erosion/ensemble.nc"


def command(workdir: Path, *args) -> list[str]:
    (workdir / "study.yaml").write_text(yaml.safe_dump(STUDY))
    return ["-s", str(ROOT / "Snakefile"), "-d", str(workdir), *args, "--configfile", str(workdir / "study.yaml")]


def run(workdir: Path, *args, check=True):
    env = {**os.environ, "PYTHONWARNINGS": ""}
    proc = snakemake_cli.run(command(workdir, *args), env=env, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}")
    return proc


def kill_during_a_shard(workdir: Path, timeout: float = 300.0) -> None:
    """Start the run and SIGKILL its whole process group once a shard is running and not yet written."""
    env = {**os.environ, "PYTHONWARNINGS": ""}
    proc = subprocess.Popen(
        [*snakemake_cli.PROCESS, *command(workdir, "-c2", TARGET)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    log = workdir / "results/crash/erosion/logs/shard-000.log"
    shard = workdir / "results/crash/erosion/shards/000.nc"
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < timeout:
            # the shard has logged progress at least once: it is computing, not starting
            if log.exists() and "samples (" in log.read_text() and not shard.exists():
                os.killpg(proc.pid, signal.SIGKILL)
                break
            if proc.poll() is not None:
                pytest.fail("the run ended before a shard could be killed; make the shards longer")
            time.sleep(0.02)
        else:
            pytest.fail("no shard started within the timeout")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not shard.exists(), "the shard finished before the kill: the test did not interrupt it"


def uninterrupted(workdir: Path) -> Path:
    """The target as an uninterrupted run writes it: the rules' steps in this process, each shard and then
    the gather (granular.pipeline.steps; tests/workflow/test_workflow.py shows that they write what the
    workflow's jobs write)."""
    from granular.pipeline import steps
    from granular.pipeline.run import load_study

    study, quiet = load_study(STUDY), lambda line: None
    where = workdir / "results/crash/erosion"
    design, shards = ([str(where / kind / f"{i:03d}.nc") for i in range(study.shards)] for kind in ("design", "shards"))
    for i in range(study.shards):
        steps.evaluate_shard(study, "erosion", i, design[i], shards[i], log=quiet)
    steps.gather(study, "erosion", design, shards, str(where / "samples.nc"), str(workdir / TARGET), log=quiet)
    return workdir / TARGET


def test_killed_run_resumes_to_the_same_numbers(tmp_path):
    killed = tmp_path / "killed"
    killed.mkdir()
    kill_during_a_shard(killed)
    # what a killed run leaves: a lock, and no output that looks finished
    stopped = run(killed, "-c2", TARGET, check=False)
    assert stopped.returncode != 0 and "unlock" in (stopped.stdout + stopped.stderr).lower()
    run(killed, "--unlock")
    run(killed, "-c2", TARGET)
    with xr.open_dataset(killed / TARGET) as a, xr.open_dataset(uninterrupted(tmp_path / "clean")) as b:
        assert set(a.data_vars) == set(b.data_vars)
        for name in a.data_vars:
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
