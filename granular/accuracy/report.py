"""The Markdown tables of results/accuracy/accuracy.md, from the study datasets (and benchmark.json)."""

from __future__ import annotations

import math

import xarray as xr

from .calibration import power_of_two_at_least

BENCHMARK_KEYS = (
    "reduced_samples_per_s",
    "full_samples_per_s",
    "single_simulation_s",
    "naive_full_samples_per_s",
    "speedup_full_vs_naive",
    "default_study_s",
)


def _g(x, digits=3):
    if x is None:
        return "—"
    if isinstance(x, str):
        return x
    x = float(x)
    return "—" if not math.isfinite(x) else f"{x:.{digits}g}"


def markdown_summary(
    work: dict, reduced: xr.Dataset, ladder: xr.Dataset, sobol: dict, bench: dict | None = None
) -> str:
    """The Markdown tables of results/accuracy/accuracy.md: one section per study, in this order."""
    out = ["# What accuracy costs: tables", ""]
    out += reference_table(work)
    for name, ds in work.items():
        out += work_precision_table(name, ds)
    out += reduced_table(reduced)
    out += ladder_table(ladder)
    for name, ds in sobol.items():
        out += sobol_table(name, ds)
    if bench:
        out += benchmark_table(bench)
    return "\n".join(out)


def reference_table(work: dict) -> list[str]:
    """The reference of each scene and how closely its independent methods agree."""
    out = ["## The reference (rtol 1e-13), verified by agreement of independent methods", ""]
    out += [
        "| scene | t_flow reference | quadrature | project @ 1e-13 | max rel. diff. t_flow | max diff. q(t) | t_bed |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, ds in work.items():
        a = ds.attrs
        d = max(a["reference_check_quadrature_rel"], a["reference_check_project_t_flow_rel"])
        out.append(
            f"| {name} | {a['t_flow_ref']:.13g} | {a['t_flow_ref_quadrature']:.13g} | {a['t_flow_project_1e13']:.13g}"
            f" | {d:.1e} | {a['reference_check_project_q']:.1e} | {a['t_bed_ref']:.4g} |"
        )
    return out + ["", "Reference: " + next(iter(work.values())).attrs["reference_method"] + ".", ""]


def work_precision_table(name: str, ds: xr.Dataset) -> list[str]:
    """Every run of one scene's work-precision study (skipped runs counted, not listed)."""
    out = [f"## Work precision: {name} ({ds.attrs['scene_label']}), time cap {ds.attrs['time_cap_s']:g} s CPU", ""]
    out += [
        "| solver | right-hand side | eps | rtol | CPU time [s] | error t_flow | error q(t) | outcome |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k in range(ds.sizes["run"]):
        r = ds.isel(run=k)
        st = str(r.status.values)
        if st == "skipped":
            continue
        if r.capped:
            st = f"capped at t = {float(r.t_reached):.3g}"
        elif st.startswith("failed"):
            st = f"failed at t = {float(r.t_reached):.3g}"
        out.append(
            f"| {r.solver.values} | {r.variant.values} | {_g(r.eps.values, 1)} | {float(r.rtol):.0e} |"
            f" {_g(r.cpu_time.values)} | {_g(r.err_t_flow.values, 2)} | {_g(r.err_q.values, 2)} | {st} |"
        )
    n_skip = int((ds.status.values.astype(str) == "skipped").sum())
    return out + [
        "",
        f"{n_skip} runs skipped: the same method and right-hand side hit the cap at a looser tolerance.",
        "",
    ]


def reduced_table(reduced: xr.Dataset) -> list[str]:
    """Quadrature nodes of the reduced model against error and time per sample, per scene."""
    out = [
        f"## Reduced model: quadrature nodes ({reduced.attrs['n_samples']} box samples; reference 1000 nodes,"
        f" checked against adaptive quadrature to {reduced.attrs['reference_check_max_rel']:.1e})",
        "",
    ]
    out += [
        "| nodes | " + " | ".join(f"{s} max err | {s} us/sample" for s in reduced.scene.values) + " |",
        "|---|" + "---|---|" * reduced.sizes["scene"],
    ]
    for m in reduced.nodes.values:
        cells = []
        for s in reduced.scene.values:
            d = reduced.sel(scene=s, nodes=m)
            cells.append(f"{_g(d.err_max.values, 2)} | {float(d.time_per_sample) * 1e6:.3g}")
        out.append(f"| {int(m)} | " + " | ".join(cells) + " |")
    return out + [""]


def ladder_table(ladder: xr.Dataset) -> list[str]:
    """Each fidelity's error in t_flow and time per sample, per scene, and the largest t_wave / t_flow."""
    out = [
        f"## Fidelity ladder ({ladder.attrs['n_samples']} box samples; reference full model at rtol 1e-13,"
        f" checked against the independent reference to {ladder.attrs['reference_check_max_rel']:.1e})",
        "",
    ]
    out += [
        "| scene | fidelity | median err t_flow | p95 | max | t_flow / ref (min–max) | us/sample |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in ladder.scene.values:
        for f in ladder.fidelity.values:
            d = ladder.sel(scene=s, fidelity=f)
            out.append(
                f"| {s} | {f} | {_g(d.err_median.values, 2)} | {_g(d.err_p95.values, 2)} | {_g(d.err_max.values, 2)} |"
                f" {float(d.ratio_min):.6f}–{float(d.ratio_max):.6f} | {float(d.time_per_sample) * 1e6:.3g} |"
            )
    seps = ", ".join(f"{s} {float(ladder.max_wave_over_t_flow.sel(scene=s)):.2g}" for s in ladder.scene.values)
    return out + ["", f"Largest t_wave / t_flow over the box: {seps}.", ""]


def _n_needed(n: float, how: int) -> str:
    """A needed N (:func:`granular.accuracy.calibration.n_needed`) and the next power of two at or above
    it: "1.3e+03 (2^11)", "1.2e+05 (2^17, extrapolated)", or "≤ 256" when the smallest N measured suffices."""
    k = power_of_two_at_least(n)
    if k is None:
        return "—"
    if how == 2:
        return f"≤ {n:.0f}"
    return f"{n:.2g} (2^{k}{', extrapolated' if how == 1 else ''})"


def sobol_table(name: str, ds: xr.Dataset) -> list[str]:
    """One scene's Sobol' estimation cost (:func:`granular.accuracy.cost_ladder`): per output and N, the
    largest ST's real RMS error, mean reported half-width and coverage per method; CPU time per
    estimate; N needed for the target half-width, from the half-width and from the real error."""
    a = ds.attrs
    methods = [str(m) for m in ds.interval.values]
    out = [
        f"## Sobol' estimation cost: {name}, reduced fidelity, real error over {a['n_seeds']} independent seeds"
        f" against a reference design of 2^{round(math.log2(a['reference_N']))} base rows",
        "",
        f"Cells: real RMS error / mean reported {a['confidence_level']:.0%} half-width / coverage, of the"
        " largest total index (the reference's).",
        "",
        "| output (largest ST) | N | " + " | ".join(methods) + " |",
        "|---|---|" + "---|" * len(methods),
    ]
    for o in ds.output.values:
        big = str(ds.largest_index.sel(output=o).values)
        d = ds.sel(output=o, kind="ST", parameter=big)
        head = f"{o} ({big} = {float(d.reference_index):.3f})"
        for n, N in enumerate(ds.N.values):
            cells = [
                f"{float(e.rms_error):.1e} / {float(e.mean_half_width):.1e} / {100 * float(e.coverage):.0f} %"
                for e in (d.sel(N=N, interval=m) for m in methods)
            ]
            out.append(f"| {head if n == 0 else ''} | {int(N)} | " + " | ".join(cells) + " |")
    out += ["", "CPU time per estimate [s] (its model runs and its analysis, mean over the seeds):", ""]
    out += ["| N | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
    for N in ds.N.values:
        cpu = ds.cpu_per_estimate.sel(N=N)
        out.append(f"| {int(N)} | " + " | ".join(f"{float(cpu.sel(interval=m)):.3g}" for m in methods) + " |")
    out += [
        "",
        f"N needed for ±{a['target_half_width']:g} on the largest ST, the N beyond which the measured"
        " values stay at or below it (interpolated between the measured N; beyond the largest, a power law"
        " fitted to the three largest N): from the mean reported half-width, and from"
        f" {a['z']:.2f} x the real RMS error (what an interval of the right width would need):",
        "",
        "| output | method | N needed (half-width) | N needed (real error) |",
        "|---|---|---|---|",
    ]
    for o in ds.output.values:
        for m in methods:
            e = ds.sel(output=o, interval=m)
            cells = [_n_needed(float(e[v]), int(e[f"{v}_how"])) for v in ("N_needed", "N_needed_error")]
            out.append(f"| {o} | {m} | " + " | ".join(cells) + " |")
    return out + [""]


def benchmark_table(bench: dict) -> list[str]:
    """The headline numbers of ``python -m granular.accuracy``."""
    out = ["## Benchmark (python -m granular.accuracy)", ""]
    out += ["| key | value | rel. error t_flow | note |", "|---|---|---|---|"]
    for key in BENCHMARK_KEYS:
        d = bench.get(key) or {}
        out.append(f"| {key} | {_g(d.get('value'))} | {_g(d.get('rel_error_t_flow'), 2)} | {d.get('note', '')} |")
    return out + [""]
