#!/usr/bin/env python3
"""Cancel what is left of a run on SLURM: ``cancel.py <listing>`` scancels the jobs of the listing (the
job ids submit.py wrote for one run, ``.snakemake/slurm_jobs/<run>``) that SLURM still holds, then
removes the listing.

The workflow's ``onerror`` hook runs it after a failed or interrupted run. On Ctrl-C Snakemake cancels
the jobs it knows of, but the cluster executors' common base (snakemake-interface-executor-plugins,
``RemoteExecutor``) holds the jobs it is polling outside the list it cancels, so a Ctrl-C during a status
poll left them running (docs/howto/slurm.md). After any other failure Snakemake has waited for its
jobs, and nothing of the listing is left to cancel.

Only the standard library, like submit.py and status.py."""

import subprocess
import sys
from pathlib import Path

TIMEOUT_SECONDS = 60


def held(jobs: list[str]) -> list[str]:
    """The jobs of ``jobs`` that SLURM still holds (queued, running or ending), in their order."""
    result = subprocess.run(
        ["squeue", "--me", "-h", "-o", "%i"], capture_output=True, text=True, timeout=TIMEOUT_SECONDS
    )
    if result.returncode != 0:
        raise SystemExit(f"cancel.py: squeue failed ({result.returncode}): {result.stderr.strip()}")
    queued = set(result.stdout.split())
    return [job for job in dict.fromkeys(jobs) if job in queued]


def main(listing: Path) -> list[str]:
    """Cancel the listing's jobs SLURM still holds; the ones cancelled."""
    if not listing.exists():
        return []
    left = held(listing.read_text().split())
    if left:
        command = ["scancel", "--quiet", *left]  # --quiet: a job that ends meanwhile is no error
        result = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_SECONDS)
        if result.returncode != 0:  # listing kept: the same command can try again
            raise SystemExit(f"cancel.py: {' '.join(command)} failed ({result.returncode}): {result.stderr.strip()}")
    listing.unlink()
    return left


if __name__ == "__main__":
    cancelled = main(Path(sys.argv[1]))
    if cancelled:
        print(f"cancel.py: cancelled the run's SLURM jobs still queued or running: {' '.join(cancelled)}")
