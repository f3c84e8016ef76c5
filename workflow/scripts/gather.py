"""Rule gather (sharded studies): the shards of one scene into its design and its ensemble
(design/*.nc -> samples.nc, shards/*.nc -> ensemble.nc)."""

from granular import io, study
from granular.pipeline import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        cfg = study.resolve_config(sm.config)
        out = sm.output
        steps.gather(
            cfg, sm.wildcards.scene, list(sm.input.design), list(sm.input.shards), out.samples, out.ensemble, log=log
        )
