"""The SLURM profile's status command (workflow/profiles/slurm/status.py) maps every job state of
``man sacct`` and ``man squeue`` (JOB STATE CODES) to what Snakemake's cluster-generic executor reads,
and reports a cancelled, preempted, timed-out or lost job as failed: no cluster needed, sacct and squeue
are stand-ins on PATH."""

import importlib.util
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PROFILE = ROOT / "workflow" / "profiles" / "slurm"
spec = importlib.util.spec_from_file_location("slurm_status", PROFILE / "status.py")
status = importlib.util.module_from_spec(spec)
spec.loader.exec_module(status)

# sacct's JOB STATE CODES (man sacct, SLURM 22.05), as sacct -P prints them
SACCT = {
    "BOOT_FAIL": "failed",
    "CANCELLED": "failed",
    "COMPLETED": "success",
    "DEADLINE": "failed",
    "FAILED": "failed",
    "NODE_FAIL": "failed",
    "OUT_OF_MEMORY": "failed",
    "PENDING": "running",
    "PREEMPTED": "failed",
    "RUNNING": "running",
    "REQUEUED": "running",
    "RESIZING": "running",
    "REVOKED": "failed",
    "SUSPENDED": "running",
    "TIMEOUT": "failed",
}
# the states only squeue shows (man squeue), for a job sacct does not list yet
SQUEUE_ONLY = {
    "CONFIGURING": "running",
    "COMPLETING": "running",
    "RESV_DEL_HOLD": "running",
    "REQUEUE_FED": "running",
    "REQUEUE_HOLD": "running",
    "SIGNALING": "running",
    "SPECIAL_EXIT": "failed",
    "STAGE_OUT": "running",
    "STOPPED": "running",
}


@pytest.mark.parametrize(("state", "expected"), sorted({**SACCT, **SQUEUE_ONLY}.items()))
def test_every_state_maps(state, expected):
    assert status.verdict(state) == expected


def test_the_table_is_the_manual_pages():
    """Nothing mapped that the manual pages do not list, nothing they list left out."""
    assert set(status.STATES) == set(SACCT) | set(SQUEUE_ONLY)


@pytest.mark.parametrize(
    "state", ["CANCELLED by 0", "CANCELLED by 1234", "CANCELLED+", "cancelled by 0", " CANCELLED by 0 "]
)
def test_a_cancelled_job_failed_whoever_cancelled_it(state):
    """sacct names who cancelled ("CANCELLED by <uid>"), truncated columns end in '+'."""
    assert status.verdict(state) == "failed"


@pytest.mark.parametrize("state", ["", "CANCELLING", "RUN", "by 0"])
def test_an_unknown_state_is_none(state):
    assert status.verdict(state) is None


def fake(tmp_path, name: str, script: str) -> None:
    path = tmp_path / name
    path.write_text(f"#!/bin/sh\n{script}\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)


def run_status(tmp_path, sacct: str, squeue: str) -> subprocess.CompletedProcess:
    """status.py 42 with sacct and squeue replaced by the given shell lines."""
    fake(tmp_path, "sacct", sacct)
    fake(tmp_path, "squeue", squeue)
    env = {**os.environ, "PATH": f"{tmp_path}{os.pathsep}{os.environ['PATH']}"}
    return subprocess.run(
        [sys.executable, str(PROFILE / "status.py"), "42"], capture_output=True, text=True, env=env, timeout=60
    )


def test_the_script_prints_failed_for_a_cancelled_job_and_names_its_log(tmp_path):
    proc = run_status(tmp_path, "echo 'CANCELLED by 0|0:0|evaluate_shard.erosion.001|/work/study'", "exit 9")
    assert proc.returncode == 0 and proc.stdout == "failed\n"
    assert "SLURM job 42 ended CANCELLED by 0, exit code 0:0" in proc.stderr
    assert "/work/study/.snakemake/slurm_logs/evaluate_shard.erosion.001/42.log" in proc.stderr


def test_the_log_of_a_job_accounting_holds_only_its_end_is_asked_for_again(tmp_path):
    """A job that ends within seconds can be in slurmdbd before its start: sacct lists it as "allocation"
    with no work dir, then with both; if it never does, no path is made up."""
    first, asked = tmp_path / "first", tmp_path / "asked"
    never = tmp_path / "never"
    first.mkdir()
    never.mkdir()
    later = f"[ -e {asked} ] && echo 'FAILED|1:0|verdict|/w' || {{ touch {asked}; echo 'FAILED|1:0|allocation|'; }}"
    proc = run_status(first, later, "exit 9")
    assert proc.stdout == "failed\n", proc.stderr
    assert "ended FAILED, exit code 1:0; its output: /w/.snakemake/slurm_logs/verdict/42.log" in proc.stderr
    proc = run_status(never, "echo 'FAILED|1:0|allocation|'", "exit 9")
    assert proc.stdout == "failed\n" and "its output: not yet in accounting" in proc.stderr, proc.stderr


def test_a_requeued_job_counts_by_its_latest_run(tmp_path):
    proc = run_status(tmp_path, "printf 'PREEMPTED|0:0|a|/w\\nRUNNING|0:0|a|/w\\n'", "exit 9")
    assert proc.stdout == "running\n"


def test_a_job_sacct_does_not_list_yet_is_asked_of_squeue(tmp_path):
    assert run_status(tmp_path, "exit 0", "echo PENDING").stdout == "running\n"
    assert run_status(tmp_path, "exit 0", "echo TIMEOUT").stdout == "failed\n"


def test_a_job_neither_knows_is_lost_and_failed(tmp_path):
    proc = run_status(tmp_path, "exit 0", "echo 'slurm_load_jobs error: Invalid job id specified' >&2; exit 1")
    assert proc.stdout == "failed\n" and "SLURM job 42 is lost" in proc.stderr
    assert run_status(tmp_path, "exit 0", "exit 0").stdout == "failed\n"  # squeue lists nothing once purged


def test_without_answers_the_job_counts_as_running_and_says_so(tmp_path):
    """Controller and database unreachable: no verdict yet, and a warning."""
    proc = run_status(
        tmp_path, "echo 'sacct: error: slurmdbd unreachable' >&2; exit 1", "echo 'squeue: error: timeout' >&2; exit 1"
    )
    assert proc.stdout == "running\n" and "neither sacct nor squeue answered" in proc.stderr
    proc = run_status(tmp_path, "echo 'Slurm accounting storage is disabled' >&2; exit 1", "echo RUNNING")
    assert proc.stdout == "running\n"  # a cluster without accounting: squeue
    proc = run_status(tmp_path, "echo 'Slurm accounting storage is disabled' >&2; exit 1", "echo COMPLETED")
    assert proc.stdout == "success\n"


def test_an_unknown_state_counts_as_running_and_says_so(tmp_path):
    proc = run_status(tmp_path, "echo 'WAITING_FOR_GODOT|0:0|a|/w'", "exit 9")
    assert proc.stdout == "running\n" and "'WAITING_FOR_GODOT', unknown to this script" in proc.stderr
