#!/usr/bin/env python3
"""The SLURM profile's submit command (``cluster-generic-submit-cmd``): ``submit.py <jobscript>``
submits Snakemake's jobscript with sbatch and prints the SLURM job id.

The job's rule, wildcards, threads and resources come from the jobscript's ``# properties = {json}``
line (the format ``snakemake.utils.read_job_properties`` reads) and become sbatch options:
``mem_mb`` -> ``--mem``, ``runtime`` (minutes) -> ``--time``, threads -> ``--cpus-per-task``,
``slurm_account`` -> ``--account``, ``slurm_partition`` -> ``--partition`` (each left out when empty),
``slurm_extra`` -> further sbatch options as written. The job is named after its rule and wildcards
(``evaluate_shard.erosion.001``, what squeue shows) and its output goes to
``.snakemake/slurm_logs/<job name>/<job id>.log`` in the working directory, where status.py points to it
when the job fails.

Under the workflow (which sets ``GRANULAR_RUN`` for each run) the job id is also appended to
``.snakemake/slurm_jobs/<run>``: the workflow's ``onerror`` hook cancels the listed jobs SLURM still
holds, which Snakemake's own cancel on Ctrl-C can miss (docs/howto/slurm.md)."""

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

PROPERTIES = re.compile(r"# properties = (.*)")
LOGS = Path(".snakemake") / "slurm_logs"
SUBMITTED = Path(".snakemake") / "slurm_jobs"


def job_properties(jobscript: str) -> dict:
    with open(jobscript) as lines:
        for line in lines:
            match = PROPERTIES.match(line)
            if match:
                return json.loads(match.group(1))
    raise SystemExit(f"submit.py: no '# properties = ' line in {jobscript}")


def job_name(properties: dict) -> str:
    """rule.wildcard.wildcard..., or group.<id> for a group job; only characters safe in a file name."""
    if properties.get("type") == "group":
        parts = ["group", str(properties.get("groupid", "job"))]
    else:
        parts = [properties["rule"], *map(str, properties.get("wildcards", {}).values())]
    return re.sub(r"[^A-Za-z0-9_.-]", "_", ".".join(parts))


def sbatch_command(properties: dict, jobscript: str) -> list[str]:
    resources = properties.get("resources", {})
    name = job_name(properties)
    command = ["sbatch", "--parsable", f"--job-name={name}", f"--output={LOGS / name / '%j.log'}"]
    command += ["--ntasks=1", f"--cpus-per-task={properties.get('threads', 1)}"]
    for resource, option in (
        ("mem_mb", "--mem"),
        ("runtime", "--time"),
        ("slurm_account", "--account"),
        ("slurm_partition", "--partition"),
    ):
        value = resources.get(resource)
        if value not in (None, ""):
            command.append(f"{option}={value}")
    command += shlex.split(str(resources.get("slurm_extra") or ""))
    return [*command, jobscript]


def main(jobscript: str) -> str:
    properties = job_properties(jobscript)
    command = sbatch_command(properties, jobscript)
    (LOGS / job_name(properties)).mkdir(parents=True, exist_ok=True)  # sbatch does not create it
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"submit.py: {shlex.join(command)} failed ({result.returncode}): {result.stderr.strip()}")
    job = result.stdout.strip().split(";")[0]  # "<jobid>;<cluster>" on a multi-cluster setup
    if os.environ.get("GRANULAR_RUN"):
        record_submitted(job, SUBMITTED / os.environ["GRANULAR_RUN"])
    return job


def record_submitted(job: str, listing: Path) -> None:
    listing.parent.mkdir(parents=True, exist_ok=True)
    with listing.open("a") as out:  # one short line per write: appends from parallel submits do not mix
        out.write(f"{job}\n")


if __name__ == "__main__":
    print(main(sys.argv[-1]))
