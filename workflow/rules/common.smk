# Config validation and helpers shared by the rules. Runs when the workflow is parsed, so a wrong
# config fails before any job starts, with a message that names the key.
import os
import re
import sys

from snakemake.logging import logger
from snakemake.utils import validate

from granular.study import (
    ConfigError,
    check_memory,
    figure_names,
    job_memory,
    partials_reduce,
    resolve_config,
    shard_slice,
    unnamed_study_name,
)

# granular's own checks first: their messages name the key in plain words; the schema then
# guards the structure (and documents it) for tools that read schemas. STUDY is the typed, frozen
# study (granular.study.Study); the rules read it, and the scripts get its canonical config.
try:
    _name = unnamed_study_name(workflow.config_settings.overwrite_config, list(workflow.overwrite_configfiles))
    if _name is not None:
        logger.warning(f"study: the study file sets no study name; it is named {_name!r}, after the file")
        config["study"] = _name
    STUDY = resolve_config(config)
    if workflow.local_exec:  # a cluster's nodes have their own memory
        check_memory(STUDY, os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
except ConfigError as err:
    # the refusal's sentence alone: an exception raised here would come after Snakemake's
    # "WorkflowError in file .../common.smk, line N:" and a Python frame
    sys.exit(f"config: {err}")
validate(config, "../schemas/config.schema.json", set_default=False)
config.clear()
config.update(STUDY.config())

RESULTS = f"results/{STUDY.name}"
SCENES = list(STUDY.scenes)
SHARDS = [f"{i:03d}" for i in range(STUDY.shards)]


wildcard_constraints:
    # names are checked to be literal (granular.study.config.NAME_PATTERN); escaped all the same
    scene="|".join(re.escape(s) for s in SCENES),
    shard=r"\d{3}",
    look=r"\d+",


def depends_on(stage):
    """What of the config a stage's job depends on, per scene (``Study.effective``), as a params
    function: Snakemake reruns a job when it changes, and only then (an erosion scene does not
    depend on wave_speed)."""
    return lambda w: STUDY.effective(w.scene, stage)


def job_mem_mb(job):
    """A rule's mem_mb, per scene: the study's estimate of the job's peak memory
    (granular.study.job_memory, from the rows it holds), in MB, at least 1000."""
    return lambda w: max(1000, -(-job_memory(STUDY, w.scene, job) // 1_000_000))


def kept(path):
    """An intermediate file of a sharded scene: kept, or (``keep: partials``) removed once its jobs have read it."""
    return temp(path) if STUDY.keep == "partials" else path


def analyse_ensemble():
    """The inputs analyse reads besides the shards' partial results: none where those reduce, else
    samples.nc and ensemble.nc (the bootstrap resamples rows of the whole design)."""
    if partials_reduce(STUDY):
        return {}
    return {"samples": f"{RESULTS}/{{scene}}/samples.nc", "ensemble": f"{RESULTS}/{{scene}}/ensemble.nc"}


def study_targets():
    """Everything the default target builds: per scene the netCDF files and figures, and the verdict
    (``keep: partials``: not samples.nc and ensemble.nc, removed once analysed)."""
    per_scene = ([] if STUDY.keep == "partials" else ["samples.nc", "ensemble.nc"]) + ["sobol.nc", "separation.nc"]
    per_scene += [f"figures/{f}.{FIGURE_FORMAT}" for f in FIGURES]
    files = [f"{RESULTS}/{scene}/{name}" for scene in SCENES for name in per_scene]
    return files + [f"{RESULTS}/verdict.txt"]


# figure -> report category; which figures a scene gets (second_order only with S2): granular.study.figure_names
_FIGURE_CATEGORY = {
    "indices": "Sobol' indices",
    "convergence": "Sobol' indices",
    "second_order": "Sobol' indices",
    "ratio_distribution": "Separation of time scales",
    "worst_ratio": "Separation of time scales",
    "ratio_angle": "Separation of time scales",
    "failure_region": "Separation of time scales",
}
FIGURES = {name: _FIGURE_CATEGORY[name] for name in figure_names(STUDY)}
FIGURE_FORMAT = STUDY.figures.format


def figure_outputs():
    """The figures' named outputs of the rule that draws them (scene or analyse), each a report item with its caption."""
    return {
        name: report(
            f"{RESULTS}/{{scene}}/figures/{name}.{FIGURE_FORMAT}",
            caption=f"../report/{name}.rst",
            category=category,
            subcategory="{scene}",
        )
        for name, category in FIGURES.items()
    }


def previous_look(name):
    """Look k - 1's file ``name`` (none at look 0), for look k's jobs (a sharded study with sobol.target)."""
    return lambda w: [] if int(w.look) == 0 else f"{RESULTS}/{w.scene}/looks/{int(w.look) - 1}/{name}"


def last_look(w):
    """The last look's files: each look_judge checkpoint's record says whether another look follows."""
    from granular.pipeline import sequential_steps  # at DAG time, not at every parse

    k = 0
    while not sequential_steps.stopped(checkpoints.look_judge.get(scene=w.scene, look=k).output.record):
        k += 1
    where = f"{RESULTS}/{w.scene}/looks/{k}"
    files = (("samples", "nc"), ("ensemble", "nc"), ("sobol", "nc"), ("record", "json"))
    return {name: f"{where}/{name}.{ext}" for name, ext in files}
