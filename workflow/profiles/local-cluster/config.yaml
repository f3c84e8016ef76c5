# Every job as its own submitted process on this machine, through the cluster-generic executor:
#   snakemake --workflow-profile workflow/profiles/local-cluster
# The submit command stands in for sbatch; completion is detected by the executor's marker files.
executor: cluster-generic
cluster-generic-submit-cmd: workflow/profiles/local-cluster/submit.sh
jobs: 2
latency-wait: 10
printshellcmds: true
