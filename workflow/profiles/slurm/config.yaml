# SLURM profile: Snakemake's cluster-generic executor (snakemake-executor-plugin-cluster-generic,
# installed with `pip install -e ".[workflow]"`) with this folder's sbatch submit and sacct status scripts:
#   snakemake --workflow-profile workflow/profiles/slurm
# or, for your account and partition (the command line's default-resources replace these below as a
# whole, so repeat runtime and mem_mb; a target such as `paper` goes before the option),
#   snakemake --workflow-profile workflow/profiles/slurm \
#       --default-resources slurm_account=<account> slurm_partition=<partition> runtime=30 mem_mb=2000
# The unit of distribution is the evaluation shard: raise `shards` in your study config (e.g. 64
# for N = 2^16 at full fidelity) and each shard becomes one SLURM job (with `shards: 1` a scene is
# one job, `scene`). Every rule declares runtime (minutes) in workflow/rules/study.smk (override per
# rule below) and mem_mb; a study's rules ask for granular.study.job_memory of their job (the rows it
# holds), which becomes sbatch's --mem.
# status.py maps every SLURM state: a cancelled, preempted, timed-out, out-of-memory, node-failed or
# lost job fails and is retried (docs/howto/slurm.md, "When a job is cancelled, preempted or lost").
executor: cluster-generic
cluster-generic-submit-cmd: submit.py    # sbatch with the rule's resources; prints the job id
cluster-generic-status-cmd: status.py    # running | success | failed, from sacct (else squeue)
cluster-generic-cancel-cmd: scancel      # on Ctrl-C (SIGINT) Snakemake cancels its running jobs
cluster-generic-cancel-nargs: 50
jobs: 100                  # at most this many jobs queued or running at once
latency-wait: 60           # shared file systems can be slow to show a finished file
retries: 1                 # one more try for a job that fails (cancelled, preempted, node failure, timeout)
keep-going: true           # a failed job does not stop the independent ones (other scenes, other shards)
rerun-incomplete: true
seconds-between-status-checks: 10
printshellcmds: true
default-resources:
  slurm_partition: ""      # your partition, or leave empty for the cluster's default
  runtime: 30
  mem_mb: 2000
set-resources:
  evaluate_shard:          # full fidelity costs up to ~4 ms per sample; adjust to N / shards
    runtime: 120
  gather:
    runtime: 30
  analyse:                 # Sobol' indices, separation check, figures: one output or stage at a time
    runtime: 60
set-threads:
  evaluate_shard: 1
