"""Rule analyse (sharded studies): gather, Sobol' indices, separation check and figures of one scene
(samples.nc, shards/*.nc -> ensemble.nc, sobol.nc, separation.nc, figures/*)."""

import matplotlib

matplotlib.use("Agg")

from granular import io, steps, study  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        out = {k: sm.output[k] for k in ("ensemble", "sobol", "separation")}
        figures = {name: sm.output[name] for name in sm.params.figures}
        files = steps.SceneFiles(samples=sm.input.samples, **out, figures=figures)
        cfg = study.resolve_config(sm.config)
        steps.analyse(cfg, sm.wildcards.scene, sm.input.samples, list(sm.input.shards), files, log=log)
