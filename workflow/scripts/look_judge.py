"""Checkpoint look_judge (a sharded study with sobol.target): a look's ensemble, indices and decision
(looks/k/shards/*.nc, looks/k-1/* -> looks/k/ensemble.nc, sobol.nc, record.json)."""

from granular import io, study
from granular.pipeline import sequential_steps

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        cfg = study.resolve_config(sm.config)
        i, o = sm.input, sm.output
        files = sequential_steps.LookFiles(i.samples, i.todo, tuple(i.shards), o.ensemble, o.sobol, o.record)
        before = None
        if sequential_steps.optional_path(i.before_record) is not None:
            names = ("before_samples", "before_ensemble", "before_sobol", "before_record")
            samples, ensemble, sobol, record = (sequential_steps.optional_path(i[n]) for n in names)
            before = sequential_steps.LookFiles(samples, "", (), ensemble, sobol, record)
        sequential_steps.judge(cfg, sm.wildcards.scene, int(sm.wildcards.look), files, before, log=log)
