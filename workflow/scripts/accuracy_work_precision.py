"""Rule accuracy_work_precision: one scene's work-precision study -> netCDF and PNG (granular.accuracy.steps.precision)."""

from granular import io
from granular.accuracy import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        steps.precision(sm.wildcards.wp_scene, sm.output.nc, sm.output.png, sm.params.cap, log=log)
