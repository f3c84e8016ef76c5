"""Rule accuracy_sobol: Sobol' indices and CI widths against N (nested prefixes) and time -> netCDF and PNG."""

from granular import accuracy, accuracy_plots, io


def main(config: dict, scene: str, out_nc: str, out_png: str, max_exponent: int = 16) -> None:
    box = accuracy._box_from_config(config) or accuracy.DEFAULT_BOX
    sob = config.get("sobol", {}) if isinstance(config, dict) else {}
    ds = accuracy.sobol_cost(
        box,
        scene,
        exponents=tuple(range(8, max_exponent + 1)),
        num_resamples=int(sob.get("bootstrap", 200)),
        conf_level=float(sob.get("confidence_level", 0.95)),
        seed=int(config.get("seed", 20160524)) if isinstance(config, dict) else 20160524,
    )
    io.write_netcdf(ds, out_nc, provenance=io.provenance(study="accuracy", scene=scene))
    accuracy_plots.sobol_figure(ds).savefig(out_png, dpi=120)


if "snakemake" in globals():
    import contextlib

    sm = snakemake  # noqa: F821
    with open(sm.log[0], "w") as f, contextlib.redirect_stdout(f), contextlib.redirect_stderr(f):
        main(sm.config, sm.wildcards.wp_scene, sm.output.nc, sm.output.png, int(sm.params.max_exponent))
