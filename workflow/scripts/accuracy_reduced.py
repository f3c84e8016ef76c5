"""Rule accuracy_reduced: reduced-model quadrature nodes vs error and time per sample over the study's box
-> netCDF and PNG (granular.accuracy.steps.reduced)."""

from granular import io
from granular.accuracy import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        steps.reduced(sm.config, sm.output.nc, sm.output.png, sm.params.n, log=log)
