#!/usr/bin/env python3
"""Cancel what is left of a run on SLURM: ``cancel.py <listing>`` scancels the jobs of the listing (the
job ids submit.py wrote for one run, ``.snakemake/slurm_jobs/<run>``) that SLURM still holds, then
removes the listing.

The workflow's ``onerror`` hook runs it after a failed or interrupted run. On Ctrl-C Snakemake cancels
the jobs it knows of, but the cluster executors' common base (snakemake-interface-executor-plugins,
``RemoteExecutor``) holds the jobs it is polling outside the list it cancels, so a Ctrl-C during a status
poll left them running (docs/howto/slurm.md). After a job's failure Snakemake has waited for the
running jobs, so nothing of the listing is left; after an error of the executor itself it has not, and
this cancels what is left. Job ids are those of the cluster sbatch submits to (one cluster: status.py
reads them so too).

Only the standard library, like submit.py and status.py."""

import getpass
import subprocess
import sys
from pathlib import Path

TIMEOUT_SECONDS = 60


def run(command: list[str]) -> subprocess.CompletedProcess:
    """The command's result; a command that fails, cannot start or does not answer ends this script with
    one line naming it (the listing is then kept: the same command can try again)."""
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_SECONDS)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise SystemExit(f"cancel.py: {' '.join(command)}: {error}") from None
    if result.returncode != 0:
        raise SystemExit(f"cancel.py: {' '.join(command)} failed ({result.returncode}): {result.stderr.strip()}")
    return result


def held(jobs: list[str]) -> list[str]:
    """The jobs of ``jobs`` that SLURM still holds (queued, running or ending), in their order."""
    queued = set(run(["squeue", "-h", "-o", "%i", "-u", getpass.getuser()]).stdout.split())
    return [job for job in dict.fromkeys(jobs) if job in queued]


def main(listing: Path) -> list[str]:
    """Cancel the listing's jobs SLURM still holds; the ones cancelled."""
    if not listing.exists():
        return []
    left = held(listing.read_text().split())
    if left:
        run(["scancel", "--quiet", *left])  # --quiet: a job that ends meanwhile is no error
    listing.unlink()
    return left


if __name__ == "__main__":
    cancelled = main(Path(sys.argv[1]))
    if cancelled:
        print(f"cancel.py: cancelled the run's SLURM jobs still queued or running: {' '.join(cancelled)}")
