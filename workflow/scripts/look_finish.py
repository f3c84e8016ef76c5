"""Rule look_finish (a sharded study with sobol.target): the scene's files at the N reached, its
indices with the record of its looks, the separation check and the figures."""

import matplotlib

matplotlib.use("Agg")

from granular import io, study
from granular.pipeline import sequential_steps, steps  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        cfg = study.resolve_config(sm.config)
        i, o = sm.input, sm.output
        last = sequential_steps.LookFiles(i.samples, "", (), i.ensemble, i.sobol, i.record)
        figures = {name: o[name] for name in sm.params.figures}
        out = steps.SceneFiles(o.samples, o.ensemble, o.sobol, o.separation, figures)
        sequential_steps.finish(cfg, sm.wildcards.scene, last, out, log=log)
