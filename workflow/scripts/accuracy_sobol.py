"""Rule accuracy_sobol: the Sobol' estimation cost, real error and reported half-width against N and CPU
time for the bootstrap and R replicates -> netCDF and PNG (granular.accuracy.steps.sobol_cost)."""

from granular import io
from granular.accuracy import steps

if "snakemake" in globals():
    sm, p = snakemake, snakemake.params  # noqa: F821
    with io.rule_log(sm) as log:
        steps.sobol_cost(sm.config, sm.wildcards.wp_scene, sm.output.nc, sm.output.png, p.exponents, p.n_seeds, p.reference_exponent, log=log)  # fmt: skip
