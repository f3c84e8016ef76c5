"""Rule look_sample (a sharded study with sobol.target): look k's design and the rows it runs
(looks/k-1/samples.nc -> looks/k/samples.nc, looks/k/todo.nc)."""

from granular import io, study
from granular.pipeline import sequential_steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        cfg = study.resolve_config(sm.config)
        before = sequential_steps.optional_path(sm.input.before)
        sequential_steps.sample(
            cfg, sm.wildcards.scene, int(sm.wildcards.look), before, sm.output.samples, sm.output.todo, log=log
        )
