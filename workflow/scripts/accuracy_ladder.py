"""Rule accuracy_ladder: closed form, reduced and full t_flow over the study's box -> netCDF and PNG
(granular.accuracy.steps.ladder)."""

from granular import io
from granular.accuracy import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        steps.ladder(sm.config, sm.output.nc, sm.output.png, sm.params.n, log=log)
