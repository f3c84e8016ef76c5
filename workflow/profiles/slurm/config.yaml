# SLURM profile (snakemake-executor-plugin-slurm, installed with `pip install -e ".[workflow]"`):
#   snakemake --workflow-profile workflow/profiles/slurm
# or, for your account and partition (the command line's default-resources replace these below as a
# whole, so repeat runtime and mem_mb; a target such as `paper` goes before the option),
#   snakemake --workflow-profile workflow/profiles/slurm \
#       --default-resources slurm_account=<account> slurm_partition=<partition> runtime=30 mem_mb=2000
# The unit of distribution is the evaluation shard: raise `shards` in your study config (e.g. 64
# for N = 2^16 at full fidelity) and each shard becomes one SLURM job (with `shards: 1` a scene is
# one job, `scene`). Every rule declares
# mem_mb and runtime (minutes) in workflow/rules/study.smk; override per rule below.
executor: slurm
jobs: 100                  # at most this many jobs queued or running at once
latency-wait: 60           # shared file systems can be slow to show a finished file
retries: 1                 # one more try for a job that fails (node failure, preemption)
keep-going: true           # a failed job does not stop the independent ones (other scenes, other shards)
rerun-incomplete: true
# first status poll after a submission (the plugin's default is 40 s; it resets after a finished job, then
# grows by 10 s a poll up to 180 s): a job sacct does not list yet counts as still running, so a short
# first poll is safe with accounting (slurmdbd), and with --slurm-status-command squeue if MinJobAge >= 30 s
slurm-init-seconds-before-status-checks: 10
printshellcmds: true
default-resources:
  slurm_partition: ""      # your partition, or leave empty for the cluster's default
  runtime: 30
  mem_mb: 2000
set-resources:
  evaluate_shard:          # full fidelity costs up to ~4 ms per sample; adjust to N / shards
    runtime: 120
    mem_mb: 4000
  gather:                  # holds the whole ensemble (2^20 x 14 rows: ~2 GB)
    runtime: 30
    mem_mb: 4000
  analyse:                 # Sobol' indices, separation check, figures: one output or stage at a time
    runtime: 60
    mem_mb: 4000
set-threads:
  evaluate_shard: 1
