"""Rule accuracy_reduced: reduced-model quadrature nodes vs error and time per sample -> netCDF and PNG."""

from granular import accuracy, accuracy_plots, io


def main(config: dict, out_nc: str, out_png: str, n: int = 4096) -> None:
    box = accuracy._box_from_config(config) or accuracy.DEFAULT_BOX
    ds = accuracy.reduced_resolution(box, n=n)
    io.write_netcdf(ds, out_nc, provenance=io.provenance(study="accuracy"))
    accuracy_plots.reduced_resolution_figure(ds).savefig(out_png, dpi=120)


if "snakemake" in globals():
    import contextlib

    sm = snakemake  # noqa: F821
    with open(sm.log[0], "w") as f, contextlib.redirect_stdout(f), contextlib.redirect_stderr(f):
        main(sm.config, sm.output.nc, sm.output.png, int(sm.params.n))
