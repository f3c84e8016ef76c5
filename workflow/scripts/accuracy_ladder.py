"""Rule accuracy_ladder: closed form, reduced and full t_flow over the study's box -> netCDF and PNG."""

from granular import accuracy, accuracy_plots, io


def main(config: dict, out_nc: str, out_png: str, n: int = 1024) -> None:
    box = accuracy._box_from_config(config) or accuracy.DEFAULT_BOX
    ds = accuracy.fidelity_ladder(box, n=n)
    io.write_netcdf(ds, out_nc, provenance=io.provenance(study="accuracy"))
    accuracy_plots.ladder_figure(ds).savefig(out_png, dpi=120)


if "snakemake" in globals():
    import contextlib

    sm = snakemake  # noqa: F821
    with open(sm.log[0], "w") as f, contextlib.redirect_stdout(f), contextlib.redirect_stderr(f):
        main(sm.config, sm.output.nc, sm.output.png, int(sm.params.n))
