"""Rule paper_curves: the curves of one of the paper's figures -> netCDF (granular.paper.steps.curves)."""

from granular import io
from granular.paper import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        steps.curves(sm.params.kind, sm.output[0], sm.params.parameters, sm.params.options, log=log)
