"""Rule evaluate_shard (sharded studies): the model over one shard of the samples (samples.nc -> shards/NNN.nc)."""

from granular import io, steps, study

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        cfg = study.resolve_config(sm.config)
        steps.evaluate_shard(cfg, sm.wildcards.scene, int(sm.wildcards.shard), sm.input[0], sm.output[0], log=log)
