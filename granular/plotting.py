"""Study figures: each function takes datasets (sobol.nc, separation.nc, samples.nc) and returns a Figure.

Nothing here reads or writes files; the workflow's figures script saves the Figures as PNG. Every
figure states in its title the scene, the fidelity and, where blocks were dropped because samples
fell outside the model, how many.
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure


def _variants(ds: xr.Dataset):
    """(label, 1-D dataset) per wave speed, or one unlabelled entry."""
    if "wave_speed" in ds.dims:
        return [(f"{w} wave speed", ds.sel(wave_speed=w)) for w in ds["wave_speed"].values.tolist()]
    return [("", ds)]


def _dropped_note(ds: xr.Dataset) -> str:
    if "n_blocks_dropped" not in ds:
        return ""
    dropped = np.atleast_1d(ds["n_blocks_dropped"].values)
    if not dropped.any():
        return ""
    return f" - {int(dropped.max())} of {ds.attrs['N']} Sobol' blocks dropped (samples outside the model)"


def _title(ds: xr.Dataset, what: str) -> str:
    return f"{what}: {ds.attrs.get('scene', '')}, {ds.attrs.get('fidelity', '')} fidelity{_dropped_note(ds)}"


def sobol_indices(sobol: xr.Dataset) -> Figure:
    """S1 and ST with their bootstrap confidence bars, one panel per output (rows: wave speeds).

    Hatched bars are indices not distinguishable from zero (below the dummy's noise floor).
    """
    variants = _variants(sobol)
    outputs = sobol["output"].values.tolist()
    params = sobol["parameter"].values.tolist()
    fig = Figure(figsize=(3.2 * len(outputs), 2.9 * len(variants) + 0.6), layout="constrained")
    axes = fig.subplots(len(variants), len(outputs), squeeze=False, sharey=True)
    x = np.arange(len(params))
    w = 0.38
    level = f"{100 * float(sobol.attrs.get('confidence_level', 0.95)):g} %"
    for row, (label, ds) in enumerate(variants):
        for col, out in enumerate(outputs):
            ax = axes[row, col]
            for k, (name, shift, color) in enumerate((("S1", -w / 2, "C0"), ("ST", w / 2, "C1"))):
                val = ds[name].sel(output=out).values
                err = ds[f"{name}_conf"].sel(output=out).values
                above = ds[f"{name}_above_noise"].sel(output=out).values.astype(bool)
                bars = ax.bar(x + shift, val, w, yerr=err, color=color, capsize=2, label=name if k < 2 else None)
                for bar, ok in zip(bars, above, strict=True):
                    if not ok:
                        bar.set_hatch("///")
                        bar.set_alpha(0.45)
            ax.axhline(0.0, color="k", lw=0.6)
            ax.set_xticks(x, params, rotation=45, ha="right")
            ax.set_title(f"{out}" + (f"\n{label}" if label else ""), fontsize=9)
            ax.set_ylim(min(-0.05, ax.get_ylim()[0]), 1.1)
            if col == 0:
                ax.set_ylabel(f"Sobol' index ({level} CI)")
    axes[0, 0].legend(fontsize=8, loc="upper left")
    fig.suptitle(
        _title(sobol, "Sobol' indices") + "\nhatched: not distinguishable from zero (dummy noise floor)", fontsize=9
    )
    return fig


def convergence(sobol: xr.Dataset) -> Figure:
    """ST (solid) and S1 (dashed) against the base sample size of the nested prefixes N/4, N/2, N."""
    variants = _variants(sobol)
    outputs = sobol["output"].values.tolist()
    params = sobol["parameter"].values.tolist()
    fig = Figure(figsize=(3.2 * len(outputs), 2.6 * len(variants) + 0.6), layout="constrained")
    axes = fig.subplots(len(variants), len(outputs), squeeze=False, sharey=True)
    n = sobol["n_base"].values
    for row, (label, ds) in enumerate(variants):
        for col, out in enumerate(outputs):
            ax = axes[row, col]
            for i, p in enumerate(params):
                st = ds["ST_convergence"].sel(output=out, parameter=p).values
                ci = ds["ST_conf_convergence"].sel(output=out, parameter=p).values
                s1 = ds["S1_convergence"].sel(output=out, parameter=p).values
                ax.errorbar(n, st, yerr=ci, color=f"C{i}", marker="o", ms=3, capsize=2, label=p)
                ax.plot(n, s1, color=f"C{i}", ls="--", lw=0.8)
            ax.set_xscale("log", base=2)
            ax.set_xlabel("base sample size N")
            ax.set_title(f"{out}" + (f"\n{label}" if label else ""), fontsize=9)
            if col == 0:
                ax.set_ylabel("ST (solid), S1 (dashed)")
    axes[0, -1].legend(fontsize=7, loc="best")
    fig.suptitle(_title(sobol, "Convergence on nested prefixes"), fontsize=9)
    return fig


def ratio_distribution(separation: xr.Dataset) -> Figure:
    """Histogram of log10(t_wave / t_flow) over the valid samples, with the threshold of the claim."""
    variants = _variants(separation)
    fig = Figure(figsize=(5.5, 3.2 * len(variants) + 0.4), layout="constrained")
    axes = fig.subplots(len(variants), 1, squeeze=False)[:, 0]
    thr = float(separation["threshold"].values.ravel()[0])
    for ax, (label, ds) in zip(axes, variants, strict=True):
        r = ds["ratio"].values[ds["valid"].values.astype(bool)]
        ax.hist(np.log10(r), bins=60, color="C0", alpha=0.8)
        ax.axvline(np.log10(thr), color="C3", lw=1.5, label=f"threshold {thr:g}")
        ax.axvline(np.log10(r.max()), color="k", ls="--", lw=1, label=f"max {r.max():.3g}")
        frac = float(ds["fraction_above_threshold"])
        ax.set_xlabel(f"log10({ds['ratio'].attrs['long_name'].split(' (')[0]})")
        ax.set_ylabel("samples")
        n_inv = int(ds["n_invalid"])
        extra = f", {n_inv} invalid samples excluded" if n_inv else ""
        ax.set_title(f"{label + ': ' if label else ''}{100 * frac:.2f} % above threshold{extra}", fontsize=9)
        ax.legend(fontsize=8)
    fig.suptitle(_title(separation, "Separation of time scales"), fontsize=9)
    return fig


def worst_ratio(separation: xr.Dataset, samples: xr.Dataset) -> Figure:
    """The ratio against each parameter: samples (grey), largest ratio per equal-count bin (line), threshold."""
    variants = _variants(separation)
    params = separation["parameter"].values.tolist()
    fig = Figure(figsize=(2.8 * len(params), 2.7 * len(variants) + 0.5), layout="constrained")
    axes = fig.subplots(len(variants), len(params), squeeze=False, sharey=True)
    thr = float(separation["threshold"].values.ravel()[0])
    rng = np.random.default_rng(0)  # only thins the scatter for drawing
    for row, (label, ds) in enumerate(variants):
        ok = ds["valid"].values.astype(bool)
        idx = np.flatnonzero(ok)
        if idx.size > 4000:
            idx = np.sort(rng.choice(idx, 4000, replace=False))
        for col, p in enumerate(params):
            ax = axes[row, col]
            x = samples[p].values
            ax.scatter(x[idx], ds["ratio"].values[idx], s=2, color="0.6", rasterized=True)
            lo = ds["bin_lower"].sel(parameter=p).values
            hi = ds["bin_upper"].sel(parameter=p).values
            mx = ds["max_ratio_in_bin"].sel(parameter=p).values
            ax.step(np.r_[lo, hi[-1]], np.r_[mx, mx[-1]], where="post", color="C3", label="max in bin")
            ax.axhline(thr, color="k", ls="--", lw=1, label=f"threshold {thr:g}")
            if "loguniform" in samples[p].attrs.get("distribution", ""):
                ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(f"{p} [{samples[p].attrs.get('units', '1')}]")
            if col == 0:
                ax.set_ylabel("ratio" if not label else f"ratio ({label})")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(_title(separation, "Worst ratio against each parameter"), fontsize=9)
    return fig
