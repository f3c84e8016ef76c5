"""Rule summarise_shard (sharded studies): one shard's partial results from its rows of the design and
its model runs (design/NNN.nc, shards/NNN.nc -> partials/NNN.nc, separation_partials/NNN.nc)."""

from granular import io, study
from granular.pipeline import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        i, o = sm.input, sm.output
        steps.summarise_shard(
            study.resolve_config(sm.config),
            sm.wildcards.scene,
            int(sm.wildcards.shard),
            i.design,
            i.ensemble,
            o.partials,
            o.separation_partials,
            log=log,
        )
