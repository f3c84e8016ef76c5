# The granular workflow. `snakemake -c2` runs the default study (config/config.yaml);
# `snakemake -c2 --configfile my_study.yaml` runs yours. Further targets live in their own
# workflow/rules/*.smk files, each added here with a one-line include.
import os
import subprocess
import sys
import uuid

from snakemake.utils import min_version

min_version("9.0")


# Where the package is, for the conda environment (workflow/envs/granular.yaml): pip expands it.
os.environ.update(GRANULAR_ROOT=workflow.basedir)
# Names this run for the SLURM profile: its submit.py lists the run's jobs in SLURM_JOBS.
RUN = uuid.uuid4().hex
os.environ.update(GRANULAR_RUN=RUN)
SLURM_JOBS = os.path.join(".snakemake", "slurm_jobs", RUN)


# The default study, found next to this Snakefile whatever the working directory (-d).
configfile: os.path.join(workflow.basedir, "config/config.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/study.smk"
include: "workflow/rules/paper.smk"
include: "workflow/rules/accuracy.smk"


rule all:
    default_target: True
    input:
        study_targets(),


onstart:
    # compile the model kernels once, before the jobs, instead of in every parallel job; the model's
    # import (precompile's) only when a cache is missing
    from granular import kernels

    if kernels.missing():
        from granular.precompile import build_missing

        build_missing(log=print)


onsuccess:
    if os.path.exists(SLURM_JOBS):
        os.remove(SLURM_JOBS)


onerror:
    # a Ctrl-C during a status poll leaves the polled jobs running (upstream, docs/howto/slurm.md)
    if os.path.exists(SLURM_JOBS):
        cancel = os.path.join(workflow.basedir, "workflow", "profiles", "slurm", "cancel.py")
        subprocess.run([sys.executable, cancel, SLURM_JOBS], check=False)
