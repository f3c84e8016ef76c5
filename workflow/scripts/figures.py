"""Rule figures: PNG figures of one scene (sobol.nc, separation.nc, samples.nc -> figures/*.png)."""

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from granular import io, plotting  # noqa: E402


def _save(fig, path):
    # atomic like the netCDF files: a killed job leaves no complete-looking PNG
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, dpi=130, format="png")
    os.replace(tmp, path)


def main(samples_path: str, sobol_path: str, separation_path: str, out: dict, log=print) -> None:
    samples, sobol, sep = (io.read_netcdf(p) for p in (samples_path, sobol_path, separation_path))
    figs = {
        "indices": plotting.sobol_indices(sobol),
        "convergence": plotting.convergence(sobol),
        "ratio_distribution": plotting.ratio_distribution(sep),
        "worst_ratio": plotting.worst_ratio(sep, samples),
    }
    for name, fig in figs.items():
        _save(fig, out[name])
        log(f"{name} -> {out[name]}")


if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with open(sm.log[0], "w") as f:
        main(
            sm.input.samples,
            sm.input.sobol,
            sm.input.separation,
            dict(sm.output.items()),
            log=lambda s: print(s, file=f),
        )
