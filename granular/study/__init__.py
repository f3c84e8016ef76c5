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

from .attrs import DUMMY, ESTIMATOR, FIDELITY_CODES, FULL_REASONS, SAMPLER, provenance
from .config import DEFAULTS, OPTIONS, STUDY_FIDELITIES, make_scene, unnamed_study_name
from .design import (
    audit_sample,
    block_size,
    check_memory,
    job_memory,
    memory_estimate,
    model_parameters,
    problem,
    replicate_seeds,
    replicates,
    sample,
    shard_blocks,
    shard_slice,
    unit_design,
)
from .distributions import DISTRIBUTIONS, transform
from .errors import ConfigError
from .estimators import bootstrap_seed, replicate_indices, salib_indices
from .evaluation import (
    audit_escalates,
    bed_lags,
    check_cover,
    evaluate,
    expected_switches,
    gather,
    gathered_attrs,
)
from .outputs import Output, scene_outputs, scene_variables, scene_wave_speeds
from .records import PARAMETER_ORDER, Distribution, StudyScene, Target
from .separation_check import claim_holds, separation, separation_from_partials, separation_variables, verdict
from .separation_partials import shard_separation
from .sequential import (
    Record,
    Sequential,
    SequentialScene,
    accuracy_text,
    blocks_to_run,
    join_ensemble,
    judge_look,
    look_ensemble,
    look_study,
    looks_dataset,
    scene_function,
    sequential_indices,
    sequential_scene,
)
from .shard_partials import partial_indices, shard_partials
from .shard_partials import reduces as partials_reduce
from .sobol import indices_dataset, kept_blocks, sobol_indices, sobol_variables
from .spec import Study, default_study, parameter_box, resolve_config
from .validity import validity_problems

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
