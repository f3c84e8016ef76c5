"""Rule paper_figure: one of the paper's figures from its netCDF curves -> PNG (granular.paper.steps.figure)."""

from granular import io
from granular.paper import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        steps.figure(sm.wildcards.figure, sm.input[0], sm.output[0], log=log)
