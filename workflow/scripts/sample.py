"""Rule sample (sharded studies): the Sobol' design of one scene (config -> samples.nc)."""

from granular import io, steps, study

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        steps.sample(study.resolve_config(sm.config), sm.wildcards.scene, sm.output[0], log=log)
