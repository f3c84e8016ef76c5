"""Rule accuracy_table: the Markdown tables of results/accuracy/accuracy.md from the study files
(granular.accuracy.steps.table)."""

from granular import io
from granular.accuracy import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        steps.table(**sm.input, out_md=sm.output[0], log=log)
