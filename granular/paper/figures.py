"""Figs. 1-4 of Jenkins & Berzi (2016) drawn from the Datasets of :mod:`granular.paper.curves`.

Each ``plot_*`` function takes those Datasets and returns a matplotlib Figure (no files: the
workflow script writes it through :mod:`granular.io`).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # figures are written to files, never shown; keeps tests headless

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .._version import __version__  # noqa: E402
from ..parameters import Parameters  # noqa: E402
from .curves import FIDELITIES, GLASS_BEAD_TIME_UNIT  # noqa: E402

_STYLE = {"full": "-", "reduced": "--"}
_COLOR = {"erosion": "C3", "deposition": "C0"}


def caption(params: Parameters, wave_speed: str = "isothermal") -> str:
    """The two-line parameter caption printed on every figure."""
    p = params
    return (
        f"e = {p.e:g}, α = {p.alpha:g}, ν = {p.nu:g}, μ_w = {p.mu_w:g}, W = {p.W:g} d, Z = {p.Z:g}, "
        f"S = {p.S:.3g} ρ_s g d, ψ = {p.psi:g}, ĉ = {p.c_hat:g}, ξ = {p.xi:g}; deposition wave speed: {wave_speed}\n"
        f"full bed-flow model solid, reduced slow-manifold model (Eq. 33) dashed; "
        f"time in (d/g)^½, lengths in d, flux in d (g d)^½; granular {__version__}"
    )


def _style_handles():
    """Legend proxies for the two fidelities (solid full, dashed reduced)."""
    from matplotlib.lines import Line2D

    return [Line2D([], [], color="0.3", ls=_STYLE[f], label=f"{f} model") for f in FIDELITIES]


def _params_from_attrs(ds) -> Parameters:
    return Parameters(**{k: ds.attrs[f"param_{k}"] for k in Parameters.names()})


def _caption(fig, ds, wave_speed):
    fig.text(0.5, 0.008, caption(_params_from_attrs(ds), wave_speed), ha="center", va="bottom", fontsize=7)


def plot_bed(ds: xr.Dataset) -> Figure:
    """Fig. 1: bed b(t) and free surface h for erosion and deposition, plus mu_b(t) and b(t) at early times."""
    fig = plt.figure(figsize=(11, 5.2), dpi=100)
    gs = fig.add_gridspec(2, 2, width_ratios=(1.35, 1), left=0.06, right=0.98, top=0.93, bottom=0.16, hspace=0.38)
    ax = fig.add_subplot(gs[:, 0])
    ax_mu = fig.add_subplot(gs[0, 1])
    ax_b = fig.add_subplot(gs[1, 1], sharex=ax_mu)
    t = ds.t.values
    for case in ds.case.values:
        c = _COLOR[str(case)]
        sel = ds.sel(case=case)
        phi1 = float(sel.phi1)
        for fid in FIDELITIES:
            lab = f"b(t), {case} {float(ds.phi0):g}° → {phi1:g}°" if fid == "full" else None
            ax.plot(t, sel.b.sel(fidelity=fid), _STYLE[fid], color=c, label=lab)
            te = ds.t_early.values
            ax_mu.semilogx(te, sel.mu_b_early.sel(fidelity=fid), _STYLE[fid], color=c)
            ax_b.semilogx(te, np.abs(sel.b_early.sel(fidelity=fid)), _STYLE[fid], color=c)
        for a in (ax_mu, ax_b):
            a.axvline(float(sel.t_bed), color=c, ls=":", lw=1)
            a.axvline(float(sel.t_wave), color=c, ls="-.", lw=1)
    h = float(ds.h_surface.isel(case=0))
    ax.axhline(h, color="k", lw=1.5, label=f"free surface h = {h:.2f} (fixed)")
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(-3.0, h + 1.5)
    ax.set_xlabel("time t  [(d/g)$^{1/2}$]")
    ax.set_ylabel("position normal to the bed  [d]")
    ax.set_title("(a) bed and free surface (Fig. 1)", fontsize=10)
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + _style_handles(), loc="center right", fontsize=8)
    late = ds.t >= 1.0
    gap = float(np.nanmax(np.abs(ds.b.sel(fidelity="full") - ds.b.sel(fidelity="reduced")).where(late)))
    jump = float(np.nanmax(np.abs(ds.b.sel(fidelity="reduced").isel(t=0))))
    ax.text(
        0.22,
        0.205,
        f"full and reduced coincide: |b_full - b_reduced| < {gap:.1e} d for t ≥ 1\n"
        f"(at t = 0+ the reduced bed jumps by up to {jump:.3f} d, panel c)",
        transform=ax.transAxes,
        fontsize=8,
        color="0.3",
        va="center",
    )
    alpha = ds.attrs["param_alpha"]
    ax_mu.axhline(alpha, color="k", lw=0.8)
    ax_mu.set_ylabel(r"$\mu_b$")
    ax_mu.set_title(r"(b) $\mu_b \to \alpha$ at $t_{bed}$ (dotted); $t_e$, $t_d$ (dash-dot)", fontsize=9)
    ax_b.set_ylabel("|b|  [d]")
    ax_b.set_yscale("log")
    ax_b.set_xlabel("time t  [(d/g)$^{1/2}$], log scale")
    ax_b.set_title(r"(c) early bed motion; the reduced model jumps to $\mu_b = \alpha$ at t = 0+", fontsize=9)
    _caption(fig, ds, ds.attrs["wave_speed"])
    return fig


def plot_flux(ds: xr.Dataset) -> Figure:
    """Fig. 2: flux q(t) for erosion and deposition, with q_inf, t_flow and the 1 % time marked."""
    fig, ax = plt.subplots(figsize=(8, 5), dpi=100)
    fig.subplots_adjust(left=0.09, right=0.97, top=0.93, bottom=0.17)
    t = ds.t.values
    for case in ds.case.values:
        c = _COLOR[str(case)]
        sel = ds.sel(case=case)
        for fid in FIDELITIES:
            lab = f"{case} {float(ds.phi0):g}° → {float(sel.phi1):g}°, {fid}"
            ax.plot(t, sel.q.sel(fidelity=fid), _STYLE[fid], color=c, label=lab)
        q_inf = float(sel.q_inf)
        ax.axhline(q_inf, color=c, lw=0.7, ls=":")
        qf = sel.q.sel(fidelity="full")
        tf = float(sel.t_flow.sel(fidelity="full"))
        t1 = float(sel.t_within_1pct.sel(fidelity="full"))
        ax.plot([tf], [np.interp(tf, t, qf)], "o", color=c, ms=5)
        if t1 <= t[-1]:
            ax.plot([t1], [np.interp(t1, t, qf)], "v", color=c, ms=6)
        ax.annotate(
            f"t_flow = {tf:.1f}, 1 % of q∞ at t = {t1:.0f}",
            (t[-1], q_inf),
            xytext=(-5, 6 if case == "erosion" else -12),
            textcoords="offset points",
            ha="right",
            fontsize=8,
            color=c,
        )
    ax.set_xlim(t[0], t[-1])
    span = float(ds.q_inf.max() - ds.q_inf.min())
    ax.set_ylim(float(ds.q_inf.min()) - 0.08 * span, float(ds.q_inf.max()) + 0.08 * span)
    ax.set_xlabel("time t  [(d/g)$^{1/2}$]")
    ax.set_ylabel("particle flux q  [d (g d)$^{1/2}$]")
    ax.set_title("Fig. 2: flux after a step of slope (o: t_flow, ▽: within 1 % of q∞)", fontsize=10)
    ax.legend(fontsize=8, loc="center right")
    _caption(fig, ds, ds.attrs["wave_speed"])
    return fig


def plot_timescales(ds: xr.Dataset) -> Figure:
    """Fig. 3: t_e and t_d against tan(phi1), with the full model's t_bed and the flux relaxation time."""
    fig, ax = plt.subplots(figsize=(8, 5.4), dpi=100)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.93, bottom=0.17)
    xe, xd = ds.tan_phi1_e.values, ds.tan_phi1_d.values
    ax.semilogy(xe, ds.t_e, "-", color=_COLOR["erosion"], label="t_e, Eq. (28)")
    ax.semilogy(xd, ds.t_d, "-", color=_COLOR["deposition"], label="t_d, Eq. (32), isothermal")
    if "t_d_isentropic" in ds:
        ax.semilogy(xd, ds.t_d_isentropic, "-.", color=_COLOR["deposition"], label="t_d, isentropic")
    if "t_bed_e" in ds:
        ax.semilogy(xe, ds.t_bed_e, "o", color=_COLOR["erosion"], ms=3, mfc="none", label="t_bed, full model")
        ax.semilogy(xd, ds.t_bed_d, "o", color=_COLOR["deposition"], ms=3, mfc="none", label="t_bed, full, isothermal")
        ax.semilogy(xd, ds.t_bed_d_isentropic, "x", color=_COLOR["deposition"], ms=3, label="t_bed, full, isentropic")
        for side in ("e", "d"):
            x = ds[f"tan_phi1_{side}"].values
            lab = (
                {"full": "t_flow, full", "reduced": "t_flow, reduced"}
                if side == "e"
                else {"full": None, "reduced": None}
            )
            ax.semilogy(x, ds[f"t_flow_{side}_full"], "-", color="0.3", label=lab["full"])
            ax.semilogy(x, ds[f"t_flow_{side}_reduced"], "--", color="k", label=lab["reduced"])
    tan0, alpha, k = ds.attrs["tan_phi0"], ds.attrs["alpha"], ds.attrs["dense_limit_slope_k"]
    for x, name in ((alpha, "α"), (tan0, f"tan {ds.attrs['phi0']:g}°"), (k, "k")):
        ax.axvline(x, color="0.5", lw=0.8, ls=":")
        ax.text(x, 0.97, " " + name, transform=ax.get_xaxis_transform(), ha="left", va="top", fontsize=8)
    ax.set_xlim(alpha - 0.005, k + 0.005)
    ax.set_xlabel("tan φ1")
    ax.set_ylabel("time  [(d/g)$^{1/2}$]")
    ax.set_title(f"Fig. 3: time scales against the final slope, φ0 = {ds.attrs['phi0']:g}°", fontsize=10)
    ax.legend(fontsize=7, loc="lower left", ncol=2)
    _caption(fig, ds, "isothermal/isentropic")
    return fig


def plot_from_rest(ds: xr.Dataset) -> Figure:
    """Fig. 4: flux from rest at each phi1, with q_inf and the 90 % rise time marked."""
    fig, ax = plt.subplots(figsize=(8, 5.2), dpi=100)
    fig.subplots_adjust(left=0.09, right=0.97, top=0.86, bottom=0.17)
    t = ds.t.values
    for i, ang in enumerate(ds.phi1.values):
        c = f"C{i}"
        sel = ds.sel(phi1=ang)
        for fid in FIDELITIES:
            lab = f"φ1 = {ang:g}°" if fid == "full" else None
            ax.plot(t, sel.q.sel(fidelity=fid), _STYLE[fid], color=c, label=lab)
        ax.axhline(float(sel.q_inf), color=c, lw=0.7, ls=":")
        t90 = float(sel.t_rise_90.sel(fidelity="full"))
        ax.plot([t90], [0.9 * float(sel.q_inf)], "v", color=c, ms=6)
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time t  [(d/g)$^{1/2}$]")
    ax.set_ylabel("particle flux q  [d (g d)$^{1/2}$]")
    secax = ax.secondary_xaxis(
        "top", functions=(lambda x: x * GLASS_BEAD_TIME_UNIT, lambda s: s / GLASS_BEAD_TIME_UNIT)
    )
    secax.set_xlabel("time [s] for 0.53 mm glass beads", fontsize=8)
    ax.set_title("Fig. 4: flux from rest (tan φ0 = α); dotted: q∞, ▽: 90 % of q∞", fontsize=10)
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + _style_handles(), fontsize=8, loc="upper left")
    _caption(fig, ds, "isothermal")
    return fig


def plot_frontier(ds: xr.Dataset) -> Figure:
    """The frontier of the separation claim: phi1* against phi0, with the region where the claim fails."""
    fig, ax = plt.subplots(figsize=(8, 5.4), dpi=100)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.93, bottom=0.17)
    x = ds.phi0.values
    repose, limit, thr = ds.attrs["angle_of_repose"], ds.attrs["dense_limit_angle"], ds.attrs["threshold"]
    iso, isen = ds.phi1_deposition_isothermal.values, ds.phi1_deposition_isentropic.values
    ax.fill_between(x, repose, iso, color=_COLOR["deposition"], alpha=0.15, label="claim fails (isothermal)")
    ax.plot(x, iso, "-", color=_COLOR["deposition"], label=f"t_d / t_flow = {thr:g}, isothermal")
    ax.plot(x, isen, "--", color=_COLOR["deposition"], label=f"t_d / t_flow = {thr:g}, isentropic")
    if np.any(np.isfinite(ds.phi1_erosion.values)):
        ax.plot(x, ds.phi1_erosion.values, "-", color=_COLOR["erosion"], label=f"t_e / t_flow = {thr:g}")
    else:
        worst = float(ds.max_erosion_ratio.max())
        ax.text(
            0.03, 0.75, f"erosion (φ0 < φ1 < atan k): t_e / t_flow ≤ {worst:.2g}, never {thr:g}",
            transform=ax.transAxes, va="top", fontsize=8, color=_COLOR["erosion"],
        )  # fmt: skip
    ax.plot(x, x, ":", color="0.4", lw=0.8, label="φ1 = φ0 (no step)")
    for y, name in ((repose, "angle of repose, tan φ1 = α"), (limit, "dense limit, tan φ1 = k")):
        ax.axhline(y, color="0.5", lw=0.8, ls=":")
        ax.text(x[-1], y, name + " ", va="bottom", ha="right", fontsize=7, color="0.3")
    ax.set_xlabel("φ0  [deg]")
    ax.set_ylabel("φ1  [deg]")
    ax.set_ylim(repose - 0.5, limit + 0.5)
    ax.set_title("Where the separation claim stops holding (reduced model, paper's values)", fontsize=10)
    ax.legend(fontsize=7, loc="center right")
    _caption(fig, ds, "isothermal/isentropic")
    return fig
