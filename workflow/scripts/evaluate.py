"""Rule evaluate_shard (sharded studies): one shard's rows of the design and the model over them
(config -> design/NNN.nc, shards/NNN.nc)."""

from granular import io, study
from granular.pipeline import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        cfg = study.resolve_config(sm.config)
        shard = int(sm.wildcards.shard)
        out = sm.output
        steps.evaluate_shard(cfg, sm.wildcards.scene, shard, out.design, out.ensemble, log=log)
