"""Rule scene (studies of one shard): one scene in one job
(config -> samples.nc, ensemble.nc, sobol.nc, separation.nc, figures/*)."""

import matplotlib

matplotlib.use("Agg")

from granular import io, study
from granular.pipeline import steps  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        out = {k: sm.output[k] for k in ("samples", "ensemble", "sobol", "separation")}
        figures = {name: sm.output[name] for name in sm.params.figures}
        files = steps.SceneFiles(**out, figures=figures)
        steps.scene(study.resolve_config(sm.config), sm.wildcards.scene, files, log=log)
