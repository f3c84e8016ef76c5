"""The workflow on a real SLURM cluster: the documented command (docs/workflow.md) through the shipped
profile workflow/profiles/slurm and snakemake-executor-plugin-slurm, on a tiny study; the results equal a
local run's, and a job that fails on the cluster fails the run, names the job and keeps the other jobs'
outputs. Skipped where no SLURM is reachable; .ci/slurm-up starts a one-node cluster with accounting.

The account and partition come from GRANULAR_SLURM_ACCOUNT (default ``ci``, the account .ci/slurm-up
creates) and GRANULAR_SLURM_PARTITION (default: the cluster's default partition)."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
SNAKEMAKE = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile")]
TINY = yaml.safe_load((ROOT / ".test" / "config" / "config.yaml").read_text())
# two of the default scenes (null drops the others): erosion and ease, a step and an uncertain slope
STUDY = {**TINY, "scenes": {"deposition": None, "steepen": None}}
NC_FILES = ("samples.nc", "ensemble.nc", "sobol.nc", "separation.nc")
FIRST_POLL_SECONDS = 5  # the plugin's default 40 s would be most of the run's time at this size


def _sinfo(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["sinfo", "-h", *args], capture_output=True, text=True, timeout=60)


def why_no_slurm() -> str | None:
    """Why no SLURM job can run from here, or None when a node is ready to take one."""
    if shutil.which("sinfo") is None:
        return "no SLURM here: sinfo is not on PATH (.ci/slurm-up starts a one-node cluster)"
    try:
        nodes = _sinfo("-t", "idle,mixed", "-o", "%n")
    except subprocess.TimeoutExpired:
        return "SLURM not reachable: sinfo did not answer within 60 s"
    if nodes.returncode != 0:
        return f"SLURM not reachable: sinfo failed: {nodes.stderr.strip()}"
    if not nodes.stdout.split():
        return f"SLURM reachable but no idle node: {_sinfo('-o', '%n %T').stdout.strip()}"
    return None


NO_SLURM = why_no_slurm()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(NO_SLURM is not None, reason=str(NO_SLURM))]


def partition() -> str:
    if "GRANULAR_SLURM_PARTITION" in os.environ:
        return os.environ["GRANULAR_SLURM_PARTITION"]
    default = [p for p in _sinfo("-o", "%P").stdout.split() if p.endswith("*")]
    return default[0].rstrip("*") if default else ""


def snakemake(workdir: Path, *args, config=STUDY, check=True) -> subprocess.CompletedProcess:
    """Snakemake on ``workdir`` with this checkout's code in every job (sbatch exports the environment)."""
    (workdir / "study.yaml").write_text(yaml.safe_dump(config))
    pythonpath = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    env = {**os.environ, "PYTHONWARNINGS": "", "PYTHONPATH": pythonpath}
    cmd = [*SNAKEMAKE, "-d", str(workdir), *args, "--configfile", str(workdir / "study.yaml")]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1200)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}")
    return proc


def on_slurm(workdir: Path, *targets, config=STUDY, check=True) -> subprocess.CompletedProcess:
    """The documented command, with a short first status poll."""
    account = os.environ.get("GRANULAR_SLURM_ACCOUNT", "ci")
    return snakemake(
        workdir,
        *targets,
        "--workflow-profile",
        str(ROOT / "workflow" / "profiles" / "slurm"),
        "--slurm-init-seconds-before-status-checks",
        str(FIRST_POLL_SECONDS),
        "--default-resources",
        f"slurm_account={account}",
        f"slurm_partition={partition()}",
        "runtime=30",
        "mem_mb=2000",
        config=config,
        check=check,
    )


def slurm_job_ids(proc) -> list[str]:
    return re.findall(r"has been submitted with SLURM jobid (\d+)", proc.stdout + proc.stderr)


def test_a_study_on_slurm_equals_the_local_run(tmp_path, same_variables):
    """Each scene one SLURM job (shards: 1), then the verdict job: every variable of every file as run locally."""
    config = {**STUDY, "shards": 1}
    cluster, local = tmp_path / "slurm", tmp_path / "local"
    cluster.mkdir()
    local.mkdir()
    proc = on_slurm(cluster, config=config)
    assert len(slurm_job_ids(proc)) == 3, proc.stderr[-3000:]  # two scenes and the verdict, nothing run locally
    snakemake(local, "-c2", config=config)
    compared = 0
    for scene in ("erosion", "ease"):
        for name in NC_FILES:
            compared += same_variables(cluster / "results/tiny" / scene / name, local / "results/tiny" / scene / name)
        assert (cluster / "results/tiny" / scene / "figures/indices.png").stat().st_size > 10_000
    assert compared > 40
    verdict = (cluster / "results/tiny/verdict.txt").read_text()
    assert verdict == (local / "results/tiny/verdict.txt").read_text()


def test_a_job_that_fails_on_slurm_fails_the_run_and_keeps_the_others(tmp_path, same_variables):
    """Sharded: ease's ensemble is damaged after it was gathered (as a failing shared file system
    would), so ease's analyse job fails on the cluster, twice (the profile's retries: 1); the run exits
    non-zero naming that job and its log, and erosion's jobs finish with a local run's numbers."""
    cluster, local = tmp_path / "slurm", tmp_path / "local"
    cluster.mkdir()
    local.mkdir()
    snakemake(cluster, "-c2", *(f"results/tiny/{s}/ensemble.nc" for s in ("erosion", "ease")))
    damaged = cluster / "results/tiny/ease/ensemble.nc"
    damaged.write_text("not a netCDF file\n")
    proc = on_slurm(cluster, check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out[-3000:]
    # each error: the rule, the plugin's message, then jobid, input, output, and the rule's log first
    errors = re.findall(r"Error in rule (\w+):\n\s+message: (.*)\n(?:\s+(?!log:)\w+: .*\n)*\s+log: ([^,\s]+)", out)
    assert len(errors) == 2, out[-5000:]  # one job, two tries
    for rule, message, log in errors:
        assert rule == "analyse" and re.match(r"SLURM-job '\d+' failed, SLURM status is: 'FAILED'", message)
        assert log == "results/tiny/ease/logs/analyse.log"
        assert f"NetCDF: Unknown file format: '{damaged}'" in (cluster / log).read_text()  # why, in the rule's log
    assert "At least one job did not complete successfully" in out
    assert not (cluster / "results/tiny/ease/sobol.nc").exists() and not (cluster / "results/tiny/verdict.txt").exists()
    snakemake(local, "-c2", "results/tiny/erosion/separation.nc")
    for name in (*NC_FILES, "design/000.nc", "design/001.nc", "shards/000.nc", "shards/001.nc"):
        same_variables(cluster / "results/tiny/erosion" / name, local / "results/tiny/erosion" / name)
    damaged.unlink()  # the cause removed, the same command would redo ease's gather and analyse, and the verdict
    dry = snakemake(cluster, "-n", "--quiet", "rules")
    plan = dry.stdout + dry.stderr
    counts = dict(line.split() for line in plan.splitlines() if len(line.split()) == 2 and line.split()[1].isdigit())
    assert counts == {"gather": "1", "analyse": "1", "verdict": "1", "all": "1", "total": "4"}, plan
