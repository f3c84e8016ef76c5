"""Rule accuracy_work_precision: one scene's work-precision study -> netCDF and PNG."""

import time

from granular import accuracy, accuracy_plots, io


def main(scene: str, out_nc: str, out_png: str, cap: float = 2.0, log=print) -> None:
    t0 = time.perf_counter()
    ds = accuracy.work_precision(scene, cap=cap)
    io.write_netcdf(ds, out_nc, provenance=io.provenance(study="accuracy", scene=scene, time_cap_s=cap))
    accuracy_plots.work_precision_figure(ds).savefig(out_png, dpi=120)
    log(f"{scene}: work precision in {time.perf_counter() - t0:.1f} s; t_flow_ref = {ds.attrs['t_flow_ref']:.13g}")


if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with open(sm.log[0], "w") as f:
        main(sm.wildcards.wp_scene, sm.output.nc, sm.output.png, float(sm.params.cap), log=lambda s: print(s, file=f))
