"""What a run leaves on SLURM is cancelled: the profile's submit.py lists each job it submits under the
run's name (``GRANULAR_RUN``, set by the Snakefile), and cancel.py, which the workflow's onerror hook
runs, scancels the listed jobs SLURM still holds. No cluster needed: sbatch, squeue and scancel are
stand-ins on PATH (tests/workflow/test_slurm.py sends the Ctrl-C on a real cluster)."""

import getpass
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PROFILE = ROOT / "workflow" / "profiles" / "slurm"


def fake(bin_dir: Path, name: str, script: str) -> None:
    bin_dir.mkdir(exist_ok=True)
    path = bin_dir / name
    path.write_text(f"#!/bin/sh\n{script}\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)


def run(tmp_path: Path, script: str, *args, run_name: str | None = "run1") -> subprocess.CompletedProcess:
    env = {**os.environ, "PATH": f"{tmp_path / 'bin'}{os.pathsep}{os.environ['PATH']}"}
    env.pop("GRANULAR_RUN", None)
    if run_name is not None:
        env["GRANULAR_RUN"] = run_name
    command = [sys.executable, str(PROFILE / script), *args]
    return subprocess.run(command, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=60)


def jobscript(tmp_path: Path) -> str:
    properties = {"type": "single", "rule": "evaluate_shard", "wildcards": {"scene": "erosion", "shard": "001"}}
    path = tmp_path / "jobscript.sh"
    path.write_text(f"#!/bin/sh\n# properties = {json.dumps(properties)}\necho job\n")
    return str(path)


def test_each_submitted_job_is_listed_under_its_run(tmp_path):
    fake(tmp_path / "bin", "sbatch", 'echo "$((4000 + $(ls .snakemake/slurm_logs/*/ | wc -l)));cluster"')
    script = jobscript(tmp_path)
    first, second = run(tmp_path, "submit.py", script), run(tmp_path, "submit.py", script)
    assert (first.returncode, first.stdout, second.stdout) == (0, "4000\n", "4000\n"), first.stderr
    assert (tmp_path / ".snakemake/slurm_jobs/run1").read_text() == "4000\n4000\n"
    other = run(tmp_path, "submit.py", script, run_name="run2")
    assert other.returncode == 0 and (tmp_path / ".snakemake/slurm_jobs/run2").read_text() == "4000\n"


def test_outside_the_workflow_nothing_is_listed(tmp_path):
    fake(tmp_path / "bin", "sbatch", "echo 17")
    proc = run(tmp_path, "submit.py", jobscript(tmp_path), run_name=None)
    assert proc.stdout == "17\n" and not (tmp_path / ".snakemake/slurm_jobs").exists()


def listing(tmp_path: Path, jobs: list[str]) -> Path:
    path = tmp_path / ".snakemake/slurm_jobs/run1"
    path.parent.mkdir(parents=True)
    path.write_text("".join(f"{job}\n" for job in jobs))
    return path


def test_the_listed_jobs_slurm_still_holds_are_cancelled(tmp_path):
    """Listed 11, 12, 13 (13 twice: a retry keeps its id under requeue); SLURM holds 12, 13 and 99, not ours."""
    path = listing(tmp_path, ["11", "12", "13", "13"])
    fake(tmp_path / "bin", "squeue", 'echo "$@" > squeue.args; printf "99\\n13\\n12\\n"')
    fake(tmp_path / "bin", "scancel", 'echo "$@" > scancel.args')
    proc = run(tmp_path, "cancel.py", str(path))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "scancel.args").read_text() == "--quiet 12 13\n"
    assert (tmp_path / "squeue.args").read_text() == f"-h -o %i -u {getpass.getuser()}\n"
    assert "cancelled the run's SLURM jobs still queued or running: 12 13" in proc.stdout
    assert not path.exists()


def test_nothing_held_nothing_cancelled(tmp_path):
    path = listing(tmp_path, ["11"])
    fake(tmp_path / "bin", "squeue", "printf '99\\n'")
    fake(tmp_path / "bin", "scancel", "touch scancel.ran")
    proc = run(tmp_path, "cancel.py", str(path))
    assert (proc.returncode, proc.stdout) == (0, "") and not (tmp_path / "scancel.ran").exists()
    assert not path.exists()
    assert run(tmp_path, "cancel.py", str(path)).returncode == 0  # no listing: nothing to do


def test_a_failed_cancel_says_so_and_keeps_the_listing(tmp_path):
    path = listing(tmp_path, ["12"])
    fake(tmp_path / "bin", "squeue", "echo 'squeue: error: Unable to contact slurm controller' >&2; exit 1")
    proc = run(tmp_path, "cancel.py", str(path))
    assert proc.returncode != 0 and "failed (1): squeue: error: Unable to contact" in proc.stderr
    fake(tmp_path / "bin", "squeue", "echo 12")
    fake(tmp_path / "bin", "scancel", "echo 'scancel: error: Kill job error' >&2; exit 1")
    proc = run(tmp_path, "cancel.py", str(path))
    assert proc.returncode != 0 and "scancel --quiet 12 failed (1): scancel: error: Kill job error" in proc.stderr
    assert path.exists()


def test_a_missing_squeue_is_one_line_not_a_traceback(tmp_path):
    path = listing(tmp_path, ["12"])
    env_path = f"{tmp_path / 'bin'}"  # no squeue anywhere on PATH
    (tmp_path / "bin").mkdir()
    proc = subprocess.run(
        [sys.executable, str(PROFILE / "cancel.py"), str(path)],
        capture_output=True, text=True, env={**os.environ, "PATH": env_path}, cwd=tmp_path, timeout=60,
    )  # fmt: skip
    assert (
        proc.returncode != 0
        and proc.stderr.startswith("cancel.py: squeue -h -o %i -u ")
        and "Traceback" not in proc.stderr
    )
    assert path.exists()
