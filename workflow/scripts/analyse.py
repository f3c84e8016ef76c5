"""Rule analyse (sharded studies): Sobol' indices, separation check and figures of one scene
(partials/*.nc, separation_partials/*.nc, and samples.nc and ensemble.nc where those do not reduce ->
sobol.nc, separation.nc, figures/*)."""

import matplotlib

matplotlib.use("Agg")

from granular import io, study
from granular.pipeline import steps  # noqa: E402

if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with io.rule_log(sm) as log:
        figures = {name: sm.output[name] for name in sm.params.figures}
        i = sm.input
        files = steps.SceneFiles(
            i.get("samples", ""),
            i.get("ensemble", ""),
            sm.output.sobol,
            sm.output.separation,
            figures,
            tuple(i.partials),
            tuple(i.separation_partials),
        )
        steps.analyse(study.resolve_config(sm.config), sm.wildcards.scene, files, log=log)
