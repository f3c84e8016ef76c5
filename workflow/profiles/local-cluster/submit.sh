#!/usr/bin/env bash
# A local stand-in for a batch scheduler's submit command (sbatch, qsub): run the Snakemake
# jobscript given as the last argument as its own background process, print its process id as
# the job id. Used by the cluster-generic executor in workflow/profiles/local-cluster and by
# tests/test_workflow.py to exercise the sharded path exactly as a cluster would run it.
set -euo pipefail
jobscript="${!#}"
nohup bash "$jobscript" >"${jobscript}.out" 2>&1 &
echo $!
