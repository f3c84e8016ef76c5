"""Rule accuracy_sobol: the Sobol' estimation cost, real error and reported half-width against N and CPU
time for the bootstrap and R replicates (granular.accuracy.cost_ladder) -> netCDF and PNG."""

from granular import accuracy, io, study
from granular.accuracy import plots


def main(
    config: dict,
    scene: str,
    out_nc: str,
    out_png: str,
    exponents=tuple(range(8, 15)),
    n_seeds: int = 20,
    reference_exponent: int = 18,
    log=print,
) -> None:
    """The study's box, bootstrap resamples and confidence level (``config`` is resolved); the estimates'
    seeds are ``n_seeds`` consecutive seeds from the config's (the first is the study's own design)."""
    import time

    seed, t0 = int(config["seed"]), time.process_time()
    ds = accuracy.cost_ladder(
        study.parameter_box(config),
        scene,
        exponents=tuple(int(k) for k in exponents),
        seeds=range(seed, seed + int(n_seeds)),
        reference_N=2 ** int(reference_exponent),
        bootstrap=int(config["sobol"]["bootstrap"]),
        confidence_level=float(config["sobol"]["confidence_level"]),
    )
    io.write_netcdf(ds, out_nc, provenance=io.provenance(study="accuracy", scene=scene))
    io.write_figure(plots.sobol_figure(ds), out_png, dpi=120)
    shown = [m for m in ds.interval.values if int(ds.replicates.sel(interval=m)) in (1, config["sobol"]["replicates"])]
    needed = "; ".join(
        f"{o} {m} {float(ds.N_needed.sel(interval=m, output=o)):.3g}" for o in ds.output.values for m in shown
    )
    log(
        f"{scene}: Sobol' cost, N = 2^{min(exponents)}..2^{max(exponents)}, {n_seeds} seeds, reference"
        f" 2^{reference_exponent}, {time.process_time() - t0:.0f} s CPU; N for half-width"
        f" {ds.attrs['target_half_width']}: {needed} -> {out_nc}"
    )


if "snakemake" in globals():
    with io.rule_log(snakemake) as log:  # noqa: F821
        p = snakemake.params  # noqa: F821
        main(
            snakemake.config,  # noqa: F821
            snakemake.wildcards.wp_scene,  # noqa: F821
            snakemake.output.nc,  # noqa: F821
            snakemake.output.png,  # noqa: F821
            exponents=p.exponents,
            n_seeds=p.n_seeds,
            reference_exponent=p.reference_exponent,
            log=log,
        )
