"""Rule verdict: the one-line verdict of every scene; fails if asked to and the claim fails somewhere."""

from granular import io
from granular.pipeline import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        steps.verdict(list(sm.input), sm.output[0], sm.params.fail, log=log)
