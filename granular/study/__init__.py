"""The uncertainty-quantification study: config, Sobol' design, ensemble evaluation, Sobol' indices, separation.

Pure functions over a frozen :class:`Study` and ``xarray.Dataset`` objects; no Snakemake and no files here (files go
through :mod:`granular.io`; the workflow's thin scripts glue the two). The data flow, one module a stage::

    spec.py        config --resolve_config--> Study  (config.py: every key's default and rule, OPTIONS, and the
                   checks that build the records; records.py: the records; distributions.py: the inputs'
                   distributions and their checks; errors.py: ConfigError)
    design.py      Study --problem, sample--> samples;  shard_slice
    evaluation.py  samples --evaluate (per shard, adaptive fidelity)--> shards --gather--> ensemble
    sobol.py       ensemble --sobol_indices--> sobol  (indices_dataset; estimators.py: the estimators)
    sequential.py  sobol.target: the design doubled until the indices are known to the half-width asked
    separation_check.py  ensemble --separation--> separation (+ audit, verdict)

beside ``outputs.py`` (what a scene produces) and ``attrs.py`` (names, codes and shared attributes).
"""

import importlib

__all__ = [
    "DEFAULTS",
    "DISTRIBUTIONS",
    "Distribution",
    "DUMMY",
    "ESTIMATOR",
    "FIDELITY_CODES",
    "FULL_REASONS",
    "OPTIONS",
    "Output",
    "PARAMETER_ORDER",
    "SAMPLER",
    "STUDY_FIDELITIES",
    "Record",
    "Sequential",
    "SequentialScene",
    "Target",
    "Study",
    "StudyScene",
    "ConfigError",
    "accuracy_text",
    "audit_escalates",
    "blocks_to_run",
    "bed_lags",
    "block_size",
    "bootstrap_seed",
    "check_memory",
    "job_memory",
    "claim_holds",
    "default_study",
    "evaluate",
    "expected_switches",
    "figure_names",
    "gather",
    "gathered_attrs",
    "indices_dataset",
    "join_ensemble",
    "judge_look",
    "kept_blocks",
    "look_ensemble",
    "look_study",
    "looks_dataset",
    "make_scene",
    "memory_estimate",
    "model_parameters",
    "partial_indices",
    "partials_reduce",
    "parameter_box",
    "problem",
    "provenance",
    "replicate_indices",
    "replicate_seeds",
    "replicates",
    "resolve_config",
    "salib_indices",
    "sample",
    "scene_function",
    "scene_outputs",
    "scene_variables",
    "scene_wave_speeds",
    "separation",
    "separation_from_partials",
    "separation_variables",
    "sequential_indices",
    "sequential_scene",
    "shard_blocks",
    "shard_partials",
    "shard_separation",
    "shard_slice",
    "audit_sample",
    "check_cover",
    "sobol_indices",
    "sobol_variables",
    "transform",
    "unit_design",
    "unnamed_study_name",
    "validity_problems",
    "verdict",
]

# Each public name's module (and its name there, where it differs), imported on first use: the
# workflow's parse reads the config and the memory model without the datasets' and kernels'
# libraries (xarray, numba), which the rules' scripts import when they call them.
_HOME = {
    "DEFAULTS": ("config",),
    "DISTRIBUTIONS": ("distributions",),
    "Distribution": ("records",),
    "DUMMY": ("attrs",),
    "ESTIMATOR": ("attrs",),
    "FIDELITY_CODES": ("attrs",),
    "FULL_REASONS": ("attrs",),
    "OPTIONS": ("config",),
    "Output": ("outputs",),
    "PARAMETER_ORDER": ("records",),
    "SAMPLER": ("attrs",),
    "STUDY_FIDELITIES": ("config",),
    "Record": ("sequential",),
    "Sequential": ("sequential",),
    "SequentialScene": ("sequential",),
    "Target": ("records",),
    "Study": ("spec",),
    "StudyScene": ("records",),
    "ConfigError": ("errors",),
    "accuracy_text": ("sequential",),
    "audit_escalates": ("evaluation",),
    "blocks_to_run": ("sequential",),
    "bed_lags": ("evaluation",),
    "block_size": ("design",),
    "bootstrap_seed": ("estimators",),
    "check_memory": ("design",),
    "job_memory": ("design",),
    "claim_holds": ("separation_check",),
    "default_study": ("spec",),
    "evaluate": ("evaluation",),
    "expected_switches": ("evaluation",),
    "figure_names": ("outputs",),
    "gather": ("evaluation",),
    "gathered_attrs": ("evaluation",),
    "indices_dataset": ("sobol",),
    "join_ensemble": ("sequential",),
    "judge_look": ("sequential",),
    "kept_blocks": ("sobol",),
    "look_ensemble": ("sequential",),
    "look_study": ("sequential",),
    "looks_dataset": ("sequential",),
    "make_scene": ("config",),
    "memory_estimate": ("design",),
    "model_parameters": ("design",),
    "partial_indices": ("sobol_partials",),
    "partials_reduce": ("design",),
    "parameter_box": ("spec",),
    "problem": ("design",),
    "provenance": ("attrs",),
    "replicate_indices": ("estimators",),
    "replicate_seeds": ("design",),
    "replicates": ("design",),
    "resolve_config": ("spec",),
    "salib_indices": ("estimators",),
    "sample": ("design",),
    "scene_function": ("sequential",),
    "scene_outputs": ("outputs",),
    "scene_variables": ("outputs",),
    "scene_wave_speeds": ("outputs",),
    "separation": ("separation_check",),
    "separation_from_partials": ("separation_check",),
    "separation_variables": ("separation_check",),
    "sequential_indices": ("sequential",),
    "sequential_scene": ("sequential",),
    "shard_blocks": ("design",),
    "shard_partials": ("sobol_partials",),
    "shard_separation": ("separation_partials",),
    "shard_slice": ("design",),
    "audit_sample": ("design",),
    "check_cover": ("evaluation",),
    "sobol_indices": ("sobol",),
    "sobol_variables": ("sobol",),
    "transform": ("distributions",),
    "unit_design": ("design",),
    "unnamed_study_name": ("config",),
    "validity_problems": ("validity",),
    "verdict": ("separation_check",),
}


def __getattr__(name):
    if name in _HOME:
        module, *attr = _HOME[name]
        value = getattr(importlib.import_module(f".{module}", __name__), attr[0] if attr else name)
        globals()[name] = value
        return value
    try:  # a submodule: granular.study.design
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as err:
        if err.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted({*globals(), *__all__})
