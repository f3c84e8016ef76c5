"""The accuracy rules as functions of files: each computes one study (:mod:`granular.accuracy`),
writes its netCDF and figure through :mod:`granular.io`, and logs one line. Each workflow script
(``workflow/scripts/accuracy_*.py``) is one call of one of these; the tests call them the same way.

Imports matplotlib (through :mod:`.plots`): not imported by ``granular.accuracy`` itself.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from .. import io
from .. import study as st
from . import benchmark as bench
from . import plots
from .calibration import cost_ladder
from .ladder import fidelity_ladder
from .precision import work_precision
from .quadrature import reduced_resolution
from .report import markdown_summary

Log = Callable[[str], None]


def precision(scene: str, out_nc: str, out_png: str, cap: float = 2.0, log: Log = print) -> None:
    """Rule accuracy_work_precision: one scene's work-precision study (CPU cap ``cap`` s per scipy run)."""
    t0 = time.perf_counter()
    cap = float(cap)
    ds = work_precision(scene, cap=cap)
    io.write_netcdf(ds, out_nc, provenance=io.provenance(study="accuracy", scene=scene, time_cap_s=cap))
    io.write_figure(plots.work_precision_figure(ds), out_png, dpi=120)
    log(f"{scene}: work precision in {time.perf_counter() - t0:.1f} s; t_flow_ref = {ds.attrs['t_flow_ref']:.13g}")


def reduced(config: dict, out_nc: str, out_png: str, n: int = 4096, log: Log = print) -> None:
    """Rule accuracy_reduced: the reduced model's quadrature nodes against error and time per sample, over
    ``n`` samples of the study's box (``config`` resolved)."""
    ds = reduced_resolution(st.parameter_box(config), n=int(n))
    io.write_netcdf(ds, out_nc, provenance=io.provenance(study="accuracy"))
    io.write_figure(plots.reduced_resolution_figure(ds), out_png, dpi=120)
    log(f"reduced model, {n} samples: max error at 16 nodes {float(ds.err_max.sel(nodes=16).max()):.1e} -> {out_nc}")


def ladder(config: dict, out_nc: str, out_png: str, n: int = 1024, log: Log = print) -> None:
    """Rule accuracy_ladder: closed form, reduced and full t_flow over ``n`` samples of the study's box."""
    ds = fidelity_ladder(st.parameter_box(config), n=int(n))
    io.write_netcdf(ds, out_nc, provenance=io.provenance(study="accuracy"))
    io.write_figure(plots.ladder_figure(ds), out_png, dpi=120)
    log(f"fidelity ladder, {n} samples: reference checked to {ds.attrs['reference_check_max_rel']:.1e} -> {out_nc}")


def sobol_cost(
    config: dict,
    scene: str,
    out_nc: str,
    out_png: str,
    exponents: Sequence[int] = tuple(range(8, 15)),
    n_seeds: int = 20,
    reference_exponent: int = 18,
    log: Log = print,
) -> None:
    """Rule accuracy_sobol: the Sobol' estimation cost (:func:`cost_ladder`) of one scene. The study's box,
    bootstrap resamples and confidence level (``config`` resolved); the estimates' seeds are ``n_seeds``
    consecutive seeds from the config's (the first is the study's own design)."""
    seed, t0 = int(config["seed"]), time.process_time()
    ds = cost_ladder(
        st.parameter_box(config),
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


def benchmark(out_json: str, cap: float = 3.0, quick: bool = False, log: Log = print) -> dict:
    """Rule accuracy_benchmark: the in-process measurements of :mod:`.benchmark` -> JSON; returns them.
    The default study's wall time is not measured here (``default_study_s`` is null): a rule does not run
    the workflow it is part of. ``python -m granular.accuracy --with-study`` measures it."""
    res = bench.run(cap=cap, quick=quick)
    res["default_study_s"] = bench.not_measured("not measured by the rule: python -m granular.accuracy --with-study")
    for line in bench.table(res).splitlines():
        log(line)
    log(f"benchmark -> {bench.write_json(res, Path(out_json))}")
    return res


def table(
    work: Sequence[str],
    reduced: str,
    ladder: str,
    sobol: Sequence[str],
    benchmark: str | None,
    out_md: str,
    log: Log = print,
) -> None:
    """Rule accuracy_table: the Markdown tables of accuracy.md from the study files, by the rule's input
    names; ``work`` and ``sobol`` list the per-scene files (``<study>_<scene>.nc``)."""
    text = markdown_summary(
        {Path(p).stem.removeprefix("work_precision_"): io.read_netcdf(p) for p in work},
        io.read_netcdf(reduced),
        io.read_netcdf(ladder),
        {Path(p).stem.removeprefix("sobol_cost_"): io.read_netcdf(p) for p in sobol},
        json.loads(Path(benchmark).read_text()) if benchmark else None,
    )
    io.write_text(text, out_md)
    log(f"accuracy tables -> {out_md}")
