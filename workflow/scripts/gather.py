"""Rule gather (sharded studies): the shards of one scene into one ensemble (shards/*.nc -> ensemble.nc)."""

from granular import io, steps, study

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        cfg = study.resolve_config(sm.config)
        steps.gather(cfg, sm.wildcards.scene, sm.input.samples, list(sm.input.shards), sm.output[0], log=log)
