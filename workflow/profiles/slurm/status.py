#!/usr/bin/env python3
"""The SLURM profile's status command (``cluster-generic-status-cmd``): ``status.py <jobid>`` prints
``running``, ``success`` or ``failed``, the one line Snakemake's cluster-generic executor reads.

The job's state comes from ``sacct`` (the accounting database), else from ``squeue`` (the controller,
which knows a job from its submission until ``MinJobAge`` after its end). sacct may append the one who
cancelled (``CANCELLED by 1234``): only the state's first word counts. A job that ended in any state
other than COMPLETED failed, so Snakemake retries it (the profile's ``retries``) or fails the run naming
it; a job neither command knows is lost (purged, or the controller lost its state) and failed too. When
neither command answers (controller and database unreachable) the job counts as running, with a
warning on stderr, as does a state this table does not know. Why a job failed goes to stderr.

Only the standard library: the script runs once per active job and poll."""

import subprocess
import sys
import time

RUNNING, SUCCESS, FAILED = "running", "success", "failed"

# Every state of sacct's and squeue's JOB STATE CODES (man pages of SLURM 22.05): what it means for Snakemake
STATES = {
    "BOOT_FAIL": FAILED,  # launch failure: the node did not boot
    "CANCELLED": FAILED,  # scancel by the user or an administrator (sacct: "CANCELLED by <uid>")
    "COMPLETED": SUCCESS,  # exit code zero on every node
    "CONFIGURING": RUNNING,  # allocated, nodes booting
    "COMPLETING": RUNNING,  # ending: COMPLETED or FAILED follows
    "DEADLINE": FAILED,  # terminated on its --deadline
    "FAILED": FAILED,  # non-zero exit code
    "NODE_FAIL": FAILED,  # a node of the job failed
    "OUT_OF_MEMORY": FAILED,  # over its --mem
    "PENDING": RUNNING,  # waiting for resources (also after SLURM requeued it)
    "PREEMPTED": FAILED,  # ended by preemption (a requeued job is PENDING again instead)
    "RUNNING": RUNNING,
    "REQUEUED": RUNNING,  # SLURM runs it again under the same id
    "REQUEUE_FED": RUNNING,  # requeued by a federation
    "REQUEUE_HOLD": RUNNING,  # requeued and held: runs once released
    "RESIZING": RUNNING,
    "RESV_DEL_HOLD": RUNNING,  # held after its reservation was deleted: runs once released
    "REVOKED": FAILED,  # federation: this sibling was removed, another cluster runs the job
    "SIGNALING": RUNNING,
    "SPECIAL_EXIT": FAILED,  # requeued in a special state and held (an epilog's verdict on its exit)
    "STAGE_OUT": RUNNING,  # burst buffer stage-out
    "STOPPED": RUNNING,  # SIGSTOP: keeps its allocation
    "SUSPENDED": RUNNING,  # suspended by an administrator or gang scheduling: resumes
    "TIMEOUT": FAILED,  # reached its --time (the rule's runtime)
}

ATTEMPTS = 3  # of each command, a second apart, before it counts as unanswered
TIMEOUT_SECONDS = 30


def verdict(state: str) -> str | None:
    """``running``, ``success`` or ``failed`` for a state as sacct or squeue prints it
    (``CANCELLED by 0``, ``RUNNING``, ``CANCELLED+`` when truncated); None for an unknown state."""
    words = state.split()
    return STATES.get(words[0].rstrip("+").upper()) if words else None


def _run(command: list[str]) -> subprocess.CompletedProcess | None:
    """The command's result once it exits 0, or its last failing result (None if it never ran)."""
    result = None
    for attempt in range(ATTEMPTS):
        if attempt:
            time.sleep(1)
        try:
            result = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_SECONDS)
        except (OSError, subprocess.TimeoutExpired) as error:
            print(f"status.py: {command[0]}: {error}", file=sys.stderr)
            continue
        if result.returncode == 0 or "accounting storage is disabled" in result.stderr:
            break  # an answer, or one that will not change
    return result


def sacct_row(jobid: str) -> list[str] | None:
    """[state, exit code, job name, work dir] of the job's latest run (a requeued job's last),
    [] when sacct does not list it, None when sacct does not answer."""
    result = _run(["sacct", "-X", "-n", "-P", "-j", jobid, "-o", "State,ExitCode,JobName,WorkDir"])
    if result is None or result.returncode != 0:
        return None
    rows = [line.split("|") for line in result.stdout.splitlines() if line.strip()]
    return rows[-1] if rows else []


def recorded(jobid: str, row: list[str]) -> list[str]:
    """``row`` once accounting holds the job's submission, asked again a second apart: a job that ends
    within seconds can reach slurmdbd before its start record does, and sacct then lists it as
    ``allocation`` with no work dir (its output's path is not known yet)."""
    for _ in range(ATTEMPTS - 1):
        if row[3]:
            break
        time.sleep(1)
        row = sacct_row(jobid) or row
    return row


def squeue_state(jobid: str) -> str | None:
    """The job's state as the controller knows it, "" when it does not know the job, None when it does not answer."""
    result = _run(["squeue", "-h", "-j", jobid, "-o", "%T"])
    if result is None:
        return None
    if result.returncode != 0:
        return "" if "Invalid job id" in result.stderr else None
    return result.stdout.strip()


def status(jobid: str) -> str:
    row = sacct_row(jobid)
    if row:
        state = row[0]
    else:
        state = squeue_state(jobid)
        if state is None:
            print(
                f"status.py: neither sacct nor squeue answered for SLURM job {jobid}: counted as running",
                file=sys.stderr,
            )
            return RUNNING
        if not state:
            if row is None:  # sacct down and the controller does not know the job: it may be in accounting
                print(
                    f"status.py: sacct did not answer, squeue does not know SLURM job {jobid}: counted as running",
                    file=sys.stderr,
                )
                return RUNNING
            print(f"status.py: SLURM job {jobid} is lost: neither sacct nor squeue knows it", file=sys.stderr)
            return FAILED
    answer = verdict(state)
    if answer is None:
        print(
            f"status.py: SLURM job {jobid} is in state {state!r}, unknown to this script: counted as running",
            file=sys.stderr,
        )
        return RUNNING
    if answer == FAILED:
        detail = ""
        if row and len(row) >= 4:
            row = recorded(jobid, row)
            where = f"{row[3]}/.snakemake/slurm_logs/{row[2]}/{jobid}.log" if row[3] else "not yet in accounting"
            detail = f", exit code {row[1]}; its output: {where}"
        print(f"status.py: SLURM job {jobid} ended {state}{detail}", file=sys.stderr)
    return answer


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: status.py <SLURM job id>")
    print(status(sys.argv[1]))
