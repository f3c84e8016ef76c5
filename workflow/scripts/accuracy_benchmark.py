"""Rule accuracy_benchmark: the benchmark's in-process measurements -> JSON (granular.accuracy.steps.benchmark).
The default study's wall time is measured by `python -m granular.accuracy --with-study`, not here."""

from granular import io
from granular.accuracy import steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        steps.benchmark(sm.output[0], cap=sm.params.cap, log=log)
