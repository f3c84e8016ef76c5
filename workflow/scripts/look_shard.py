"""Rule look_shard (a sharded study with sobol.target): the model on one shard of a look's rows
(looks/k/todo.nc -> looks/k/shards/NNN.nc)."""

from granular import io, study
from granular.pipeline import sequential_steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        cfg = study.resolve_config(sm.config)
        w = sm.wildcards
        sequential_steps.evaluate_shard(cfg, w.scene, int(w.look), int(w.shard), sm.input.todo, sm.output[0], log=log)
