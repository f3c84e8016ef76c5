"""Where the claim fails: which inputs decide it and a region made of those inputs only.

*Which inputs*: Sobol' indices of the failure indicator 1{ratio > threshold} (target sensitivity analysis:
its variance is p (1 - p)), from the same Saltelli design, estimator, interval and noise flags as the
indices of sobol.nc. *Where*: PRIM boxes (:mod:`granular.study.prim`) on the valid samples, peeled only
on the inputs whose indicator ST is above the noise, each restriction kept only where its quasi-p-value
is significant. The ST gate keeps an input the failure does not depend on out of the box however its
samples happen to fall (a thin-tailed prior puts few samples in its tails, and a bounding box of the
failing samples then looks narrow by chance); the quasi-p-value drops a restriction on an input that
matters elsewhere but not at this box's edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from .. import cf
from . import prim
from .attrs import PER_PARAMETER
from .sobol import study_indices
from .spec import Study

LOG_DISTRIBUTIONS = ("loguniform", "lognormal")

_FAILING = "1{ratio > threshold}"
VARIABLES = {
    "failure_S1": cf.Variable("first-order Sobol' index of the failure indicator", definition=f"indicator {_FAILING}"),
    "failure_ST": cf.Variable("total-order Sobol' index of the failure indicator", definition=f"indicator {_FAILING}"),
    "failure_S1_conf": cf.Variable("half-width of the confidence interval of failure_S1"),
    "failure_ST_conf": cf.Variable("half-width of the confidence interval of failure_ST"),
    "failure_S1_above_noise": cf.Variable("failure_S1 distinguishable from zero"),
    "failure_ST_above_noise": cf.Variable("failure_ST distinguishable from zero"),
    "box": cf.Variable("PRIM box of the failing samples"),
    "peel": cf.Variable("peeling step", comment="0: the whole box"),
    "box_found": cf.Variable("the box exists"),
    "box_lower": cf.Variable("lower bound of the box on the input", PER_PARAMETER),
    "box_upper": cf.Variable("upper bound of the box on the input", PER_PARAMETER),
    "box_quasi_p": cf.Variable("quasi-p-value of the box's restriction on the input"),
    "box_n_samples": cf.Variable("valid samples in the box"),
    "box_n_failing": cf.Variable("failing samples in the box"),
    "box_coverage": cf.Variable("share of the failing samples in the box"),
    "box_density": cf.Variable("share of the box's samples that fail"),
    "box_useful": cf.Variable("the box is a useful region of failure"),
    "trajectory_coverage": cf.Variable("coverage of the box after each peel"),
    "trajectory_density": cf.Variable("density of the box after each peel"),
    "trajectory_mass": cf.Variable("share of the PRIM samples in the box after each peel"),
    "prim_rows": cf.Variable("valid samples PRIM ran on"),
}
RULE = (
    f"indicator indices: the study's Sobol' estimator on {_FAILING} over the same design; boxes: PRIM"
    f" (Friedman & Fisher 1999) peeling {prim.PEEL_ALPHA:g} of the box per step on the inputs whose failure_ST"
    " is above the noise, the box of largest F score (harmonic mean of coverage and density) on the greedy"
    " and one-sided trajectories, bounds moved to the best F score one input at a time, restrictions"
    f" dropped while a quasi-p-value exceeds {prim.SIGNIFICANCE:g}; further boxes on the samples outside"
    f" the earlier ones (covering); a box is useful where its density >= {prim.MIN_DENSITY:g}"
)


@dataclass(frozen=True)
class FailureRegion:
    """What decides the failure (``indices``: failure_S1/ST with intervals and noise flags) and where it
    lies (``boxes``, in the order found, with coverage and density over every valid sample)."""

    indices: xr.Dataset
    boxes: list[prim.Box]
    prim_rows: int


def failure_indices(study: Study, scene_name: str, failing: np.ndarray, valid: np.ndarray) -> xr.Dataset:
    """The Sobol' indices of the failure indicator over the scene's design (blocks with an invalid sample
    dropped), on dim ``parameter`` (the scene's inputs; the dummy sets the noise floor, not stored)."""
    names = list(study.design_names(scene_name))
    keep = valid.reshape(study.N, -1).all(axis=1)
    y = np.where(valid, failing, False).astype(float).reshape(study.N, -1)
    D = len(names)
    # S1 and ST read the rows A, AB_j, B of each block: with S2 the rows BA_j are left out (no S2 is stored)
    y = y[:, [*range(D + 1), y.shape[1] - 1]] if study.second_order else y
    return indicator_indices(
        study, scene_name, study_indices(study, {"failure": y.ravel()}, names, keep, second_order=False)
    )


def indicator_indices(study: Study, scene_name: str, ds: xr.Dataset) -> xr.Dataset:
    """The failure_* variables of the indicator's sobol.nc-shaped indices ``ds`` (output ``failure``)."""
    ds = ds.sel(output="failure", parameter=list(study.inputs(scene_name)), drop=True)
    return xr.Dataset(
        {
            f"failure_{k}": ("parameter", ds[k].values, cf.attrs(f"failure_{k}", VARIABLES))
            for k in ("S1", "S1_conf", "ST", "ST_conf", "S1_above_noise", "ST_above_noise")
        }
    )


def failure_region(study: Study, scene_name: str, indices: xr.Dataset, x: np.ndarray, failing) -> FailureRegion:
    """The PRIM boxes of the failing samples among the valid samples ``x`` (rows, the scene's inputs), peeled
    on the inputs the failure indicator's ``indices`` find above the noise (none when no sample fails or
    every one does), with their coverage and density over those samples."""
    failing = np.asarray(failing, dtype=bool)
    n_fail, n = int(np.count_nonzero(failing)), failing.size
    if n_fail in (0, n):
        return FailureRegion(indices, [], 0)
    dims = np.flatnonzero(indices["failure_ST_above_noise"].values)
    boxes = prim.find_boxes(x, failing, dims)
    return FailureRegion(indices, _counted(boxes, x, failing), n)


def _counted(boxes: list[prim.Box], x: np.ndarray, failing: np.ndarray) -> list[prim.Box]:
    """The boxes with their samples, failures, coverage and density (each box's own: inside it and
    outside every earlier box)."""
    left, total, out = np.ones(failing.size, dtype=bool), int(np.count_nonzero(failing)), []
    for box in boxes:
        inb = left.copy()
        for j in np.flatnonzero(box.restricted):
            inb &= (x[:, j] >= box.lower[j]) & (x[:, j] <= box.upper[j])
        n_box, n_fail = int(np.count_nonzero(inb)), int(np.count_nonzero(failing & inb))
        density = n_fail / n_box if n_box else 0.0
        out.append(prim.Box(box.lower, box.upper, box.quasi_p, n_box, n_fail, n_fail / total, density, box.trajectory))
        left &= ~inb
    return out


def region_dataset(region: FailureRegion) -> xr.Dataset:
    """The region as separation.nc stores it: the indicator's indices, ``prim.MAX_BOXES`` box slots (dim
    ``box``, ``box_found`` saying which hold a box) and each box's peeling trajectory (dim ``peel``)."""
    D, nb, npeel = region.indices.sizes["parameter"], prim.MAX_BOXES, prim.MAX_PEELS
    lower, upper, qp = (np.full((nb, D), np.nan) for _ in range(3))
    counts = np.zeros((2, nb), dtype=np.int64)
    share = np.full((2, nb), np.nan)
    traj = np.full((3, nb, npeel), np.nan)
    for i, b in enumerate(region.boxes):
        lower[i] = np.where(np.isfinite(b.lower), b.lower, np.nan)
        upper[i] = np.where(np.isfinite(b.upper), b.upper, np.nan)
        qp[i] = b.quasi_p
        counts[:, i] = b.n_samples, b.n_failing
        share[:, i] = b.coverage, b.density
        t = b.trajectory
        traj[:, i, : t.coverage.size] = t.coverage, t.density, t.mass
    found = np.arange(nb) < len(region.boxes)
    values = {
        "box_found": ("box", found),
        "box_lower": (("box", "parameter"), lower),
        "box_upper": (("box", "parameter"), upper),
        "box_quasi_p": (("box", "parameter"), qp),
        "box_n_samples": ("box", counts[0]),
        "box_n_failing": ("box", counts[1]),
        "box_coverage": ("box", share[0]),
        "box_density": ("box", share[1]),
        "box_useful": ("box", found & (np.nan_to_num(share[1]) >= prim.MIN_DENSITY)),
        "trajectory_coverage": (("box", "peel"), traj[0]),
        "trajectory_density": (("box", "peel"), traj[1]),
        "trajectory_mass": (("box", "peel"), traj[2]),
        "prim_rows": ((), region.prim_rows),
    }
    ds = region.indices.assign_coords(
        box=cf.var("box", "box", np.arange(nb), VARIABLES), peel=cf.var("peel", "peel", np.arange(npeel), VARIABLES)
    )
    for name, (dims, v) in values.items():
        ds[name] = cf.var(name, dims, v, VARIABLES)
    return ds


def _number(v: float) -> str:
    return f"{v:.4g}"


def condition_text(name: str, lower: float, upper: float, unit: str = "") -> str:
    """``phi1 < 23.69 deg``, ``c_hat > 0.61``, ``e in [0.56, 0.6]``: one input's restriction (NaN: no bound)."""
    has_lo, has_hi = np.isfinite(lower), np.isfinite(upper)
    if has_lo and has_hi:
        return f"{name} in [{_number(lower)}, {_number(upper)}]{unit}"
    return f"{name} {'>' if has_lo else '<'} {_number(lower if has_lo else upper)}{unit}"


def decided_text(ds: xr.Dataset, names) -> str:
    """``failure decided by phi1 (ST 0.93 ± 0.02), c_hat (0.08 ± 0.02)``: the inputs whose indicator ST is
    above the noise, largest first."""
    st, conf, above = (ds[f"failure_ST{k}"].values for k in ("", "_conf", "_above_noise"))
    order = sorted(np.flatnonzero(above), key=lambda i: (-st[i], i))
    if not order:
        return "failure decided by no input above the noise"

    def ci(i):
        return f"{st[i]:.2f}" + (f" ± {conf[i]:.2f}" if np.isfinite(conf[i]) else "")

    parts = [f"{names[i]} ({'ST ' if k == 0 else ''}{ci(i)})" for k, i in enumerate(order)]
    return "failure decided by " + ", ".join(parts)


def region_text(ds: xr.Dataset, names, units) -> str:
    """``fails where phi1 < 23.69 deg (the box holds 98 % of the failures; 97 % of its samples fail)``, the
    boxes joined by "or"; that the failure has no simple region when the first box is not useful."""
    found = ds["box_found"].values
    if not found.any():
        return "the failure has no simple region (no input decides it above the noise)"
    parts = []
    for i in np.flatnonzero(found):
        cov, dens = float(ds["box_coverage"][i]), float(ds["box_density"][i])
        if not bool(ds["box_useful"][i]):
            if not parts:
                return (
                    "the failure has no simple region (the best box of the deciding inputs holds"
                    f" {100 * cov:.0f} % of the failures, but only {100 * dens:.0f} % of its samples fail)"
                )
            break
        lo, hi = ds["box_lower"].values[i], ds["box_upper"].values[i]
        where = [
            condition_text(n, lo[j], hi[j], units[j]) for j, n in enumerate(names) if np.isfinite([lo[j], hi[j]]).any()
        ]
        stats = f"the box holds {100 * cov:.0f} % of the failures; {100 * dens:.0f} % of its samples fail"
        parts.append(f"where {' and '.join(where)} ({stats})" if where else f"across the whole box ({stats})")
    return "fails " + " or ".join(parts)


def input_units(study: Study, scene_name: str) -> list[str]:
    """The unit each input's bounds are written in (`` deg`` for an angle, none otherwise)."""
    return [" deg" if n in ("phi0", "phi1") else "" for n in study.inputs(scene_name)]


def log_scaled(study: Study, scene_name: str) -> list[bool]:
    """Per input, whether its distribution is log-scaled (its natural axis is logarithmic)."""
    return [study.input_spec(scene_name, n)["distribution"] in LOG_DISTRIBUTIONS for n in study.inputs(scene_name)]
