"""Are the Sobol' intervals honest? Coverage and width of the reported intervals against the real error.

For a function with known indices (Ishigami, Sobol' G) or the physics against a high-N reference,
repeat the whole estimate over independent scrambling seeds and compare, index by index:

* the real error: RMS over seeds of (estimate - true index);
* the reported 95 % half-width: its mean over seeds, divided by 1.96 x the real RMS error (1 for
  an interval of the right width; a Student-t interval on R - 1 dof averages t_{R-1} c_4(R) / 1.96,
  1.16 at R = 8, because its width itself is estimated);
* coverage: how often |estimate - true| <= half-width.

The seeds are those of :func:`granular.study.unit_design`, so the design is the study's own.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .. import study
from ..cf import Variable, var
from ..model import timescales
from .box import box_unit_to_params
from .case import SCENES

#: Ishigami a, b (Ishigami & Homma 1990) and the Sobol' G coefficients of the issue (Saltelli et al. 2008).
ISHIGAMI_AB = (7.0, 0.1)
G_COEFFICIENTS = (0.0, 1.0, 4.5, 9.0, 99.0, 99.0)


#: The variables of the calibration and cost-ladder datasets. ``{truth}`` is what an estimate is judged
#: against (the true index, or the reference design's), ``{ci}`` the interval's half-width and ``{target}``
#: the half-width aimed at.
VARIABLES = {
    "rms_error": Variable("RMS error of the estimate over seeds", definition="RMS over seeds of (estimate - {truth})"),
    "bias": Variable("mean error of the estimate over seeds", definition="mean over seeds of (estimate - {truth})"),
    "mean_half_width": Variable("mean reported {ci}"),
    "width_ratio": Variable(
        "mean half-width over z times the RMS error", definition="mean half-width / (z x RMS error)"
    ),
    "coverage": Variable("fraction of seeds whose interval holds the {truth}"),
    "cpu_per_estimate": Variable("CPU time of one estimate", "s", comment="model runs and analysis"),
    "reference_index": Variable("Sobol' index of the reference design"),
    "N_needed": Variable("N for a mean {ci} of {target} on the largest ST"),
    "N_needed_error": Variable("N for z x RMS error = {target} on the largest ST"),
    "{v}_how": Variable("how {v} was found"),
    "largest_index": Variable("parameter with the largest total index"),
    "interval": Variable("interval method", None),
    "replicates": Variable("independent scramblings R"),
    "N": Variable("base sample size N", comment="model runs: N (D + 2)"),
    "output": Variable("model output", None),
    "output_reduced": Variable("model output of the reduced model", None),
    "kind": Variable("kind of Sobol' index", None),
    "parameter": Variable("uncertain parameter", None),
}


def ishigami(U: np.ndarray) -> np.ndarray:
    """The Ishigami function of the first three columns of U in [0, 1)^D (mapped to [-pi, pi))."""
    a, b = ISHIGAMI_AB
    x = -np.pi + 2.0 * np.pi * U[:, :3]
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(D: int = 3) -> dict:
    """Analytic S1 and ST of Ishigami (Saltelli et al. 2008, Sec. 4.6), zeros for columns beyond 3."""
    a, b = ISHIGAMI_AB
    V1, V2, V13 = 0.5 * (1 + b * np.pi**4 / 5) ** 2, a**2 / 8, 8 * b**2 * np.pi**8 / 225
    V = V1 + V2 + V13
    pad = np.zeros(D - 3)
    return {"S1": np.r_[V1 / V, V2 / V, 0.0, pad], "ST": np.r_[(V1 + V13) / V, V2 / V, V13 / V, pad]}


def sobol_g(U: np.ndarray) -> np.ndarray:
    """The Sobol' G function prod_i (|4 u_i - 2| + a_i) / (1 + a_i) of the first len(a) columns."""
    a = np.asarray(G_COEFFICIENTS)
    return np.prod((np.abs(4.0 * U[:, : a.size] - 2.0) + a) / (1.0 + a), axis=1)


def sobol_g_indices(D: int = len(G_COEFFICIENTS)) -> dict:
    """Analytic S1 and ST of the G function: V_i = 1 / (3 (1 + a_i)^2), V = prod(1 + V_i) - 1."""
    Vi = 1.0 / (3.0 * (1.0 + np.asarray(G_COEFFICIENTS)) ** 2)
    V = np.prod(1.0 + Vi) - 1.0
    ST = np.array([Vi[i] * np.prod(np.delete(1.0 + Vi, i)) for i in range(Vi.size)]) / V
    pad = np.zeros(D - Vi.size)
    return {"S1": np.r_[Vi / V, pad], "ST": np.r_[ST, pad]}


def physics_model(box: Mapping, scene: str = "erosion") -> Callable[[np.ndarray], dict]:
    """The reduced model on the box (columns in box order, any further column a dummy): t_wave / t_flow and t_flow."""
    sc = SCENES[scene]
    wave = sc.wave_time
    D = len(box)

    def model(U):
        ds = timescales(sc, box_unit_to_params(dict(box), U[:, :D]), fidelity="reduced")
        bad = int((~np.isfinite(ds["t_flow"].values)).sum())
        if bad:
            raise ValueError(f"physics_model: {bad} of {U.shape[0]} samples lie outside the model; shrink the box")
        return {f"{wave}_over_t_flow": (ds[wave] / ds["t_flow"]).values, "t_flow": ds["t_flow"].values}

    return model


def reference_indices(model, names: list[str], N: int, seed: int) -> dict:
    """High-N single-design S1 and ST of each output of ``model``: the physics' "true" indices."""
    U = study.unit_design(names, N, seed=seed)
    Y = _outputs(model(U))
    return {k: study.replicate_indices(y, len(names), False, 1, 0.95) for k, y in Y.items()}


def _outputs(y) -> dict:
    return dict(y) if isinstance(y, Mapping) else {"y": y}


def interval_calibration(
    model: Callable[[np.ndarray], np.ndarray | Mapping],
    names: list[str],
    N: int,
    truth: Mapping,
    *,
    seeds,
    interval: str = "replicates",
    replicates: int = 8,
    bootstrap: int = 100,
    confidence_level: float = 0.95,
) -> xr.Dataset:
    """Real error, mean reported half-width and coverage of S1 and ST over independent ``seeds``.

    ``truth``: {output: {"S1": (D,), "ST": (D,)}} (one output "y" when ``model`` returns an array).
    Returns a Dataset on (output, kind, parameter) with ``rms_error``, ``mean_half_width``,
    ``coverage``, ``bias`` and ``width_ratio`` = mean half-width / (z x rms error) (z = 1.96 at
    95 %); indices estimated exactly (the dummy: zero error, zero width) are NaN in width_ratio.
    """
    from statistics import NormalDist

    D = len(names)
    R = replicates if interval == "replicates" else 1
    est, half = [], []
    for seed in seeds:
        U = study.unit_design(names, N, seed=int(seed), replicates=R)
        Y = _outputs(model(U))
        e, h = [], []
        for y in Y.values():
            if interval == "replicates":
                out = study.replicate_indices(y, D, False, R, confidence_level)
            else:
                out = study.salib_indices(y, names, False, bootstrap, confidence_level, int(seed))
            e.append([out["S1"], out["ST"]])
            h.append([out["S1_conf"], out["ST_conf"]])
        est.append(e)
        half.append(h)
    outputs = list(Y)
    est, half = np.array(est), np.array(half)  # (seed, output, kind, parameter)
    true = np.array([[truth[o]["S1"], truth[o]["ST"]] for o in outputs])
    err = est - true
    rms = np.sqrt((err**2).mean(axis=0))
    z = NormalDist().inv_cdf(0.5 + confidence_level / 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(rms > 0, half.mean(axis=0) / (z * rms), np.nan)
    dims = ("output", "kind", "parameter")
    fill = {"truth": "true index", "ci": "half-width"}
    values = {
        "rms_error": rms,
        "bias": err.mean(axis=0),
        "mean_half_width": half.mean(axis=0),
        "width_ratio": ratio,
        "coverage": (np.abs(err) <= half).mean(axis=0),
    }
    return xr.Dataset(
        {name: var(name, dims, v, VARIABLES, fill=fill) for name, v in values.items()},
        coords={
            name: var(name, name, v, VARIABLES)
            for name, v in (("output", outputs), ("kind", ["S1", "ST"]), ("parameter", names))
        },
        attrs={
            "N": N,
            "interval": interval,
            "replicates": R,
            "seeds": len(list(seeds)),
            "confidence_level": confidence_level,
        },
    )


def pooled(cal: xr.Dataset) -> dict:
    """Coverage pooled over indices and seeds, and the range of width_ratio, over the indices not estimated exactly."""
    inexact = cal["rms_error"] > 0
    return {
        "coverage": float(cal["coverage"].where(inexact).mean()),
        "width_ratio_min": float(cal["width_ratio"].min()),
        "width_ratio_max": float(cal["width_ratio"].max()),
        "width_ratio_mean": float(cal["width_ratio"].mean()),
    }


#: The cases and N of the calibration table (docs: the intervals and their calibration): (case, N).
TABLE_CASES = (("physics", 2048), ("physics", 8192), ("ishigami", 2048), ("ishigami", 16384), ("G", 16384))


def calibration_table(
    cases=TABLE_CASES, *, seeds=range(1, 41), replicates: int = 4, bootstrap: int = 100, reference_N: int = 2**17
) -> list[str]:
    """Markdown rows of the calibration table for the replicate interval and the bootstrap.

    Per case and N: the real RMS error of the largest ST, pooled coverage, and the range and mean of
    mean half-width / (1.96 x RMS error) over the indices not estimated exactly. The physics is the
    default box's erosion scene (reduced model) against a design of ``reference_N`` base rows.
    """
    from .box import default_box

    box = default_box()
    phys = physics_model(box)
    pnames = [*box, "dummy"]
    problems = {
        "ishigami": (ishigami, ["x1", "x2", "x3", "dummy"], lambda: {"y": ishigami_indices(4)}),
        "G": (sobol_g, [f"x{i}" for i in range(6)] + ["dummy"], lambda: {"y": sobol_g_indices(7)}),
        "physics": (phys, pnames, lambda: reference_indices(phys, pnames, reference_N, seed=99991)),
    }
    truths = {}
    rows = [
        "| case | N | interval | RMS error of the largest ST | coverage | half-width / (1.96 RMS): range (mean) |",
        "|---|---|---|---|---|---|",
    ]
    for case, N in cases:
        model, names, make_truth = problems[case]
        truth = truths.setdefault(case, make_truth())
        for interval in ("replicates", "bootstrap"):
            res = interval_calibration(
                model, names, N, truth, seeds=seeds, interval=interval, replicates=replicates, bootstrap=bootstrap
            )
            p = pooled(res)
            st = res["rms_error"].sel(kind="ST")
            big = [o for o in truth][0]
            true_st = np.asarray(truth[big]["ST"])
            worst = float(st.sel(output=big).values[int(np.argmax(true_st))])
            label = f"replicates, R = {replicates}" if interval == "replicates" else f"bootstrap ({bootstrap})"
            rows.append(
                f"| {case} | {N} | {label} | {worst:.1e} | {100 * p['coverage']:.0f} % |"
                f" {p['width_ratio_min']:.2f}–{p['width_ratio_max']:.2f} ({p['width_ratio_mean']:.2f}) |"
            )
    return rows


#: Methods of :func:`cost_ladder`: (interval, R); R = 1 is one scrambling with SALib's bootstrap.
LADDER_METHODS = (("bootstrap", 1), ("replicates", 2), ("replicates", 4), ("replicates", 8), ("replicates", 16))
#: Seed of the reference design of :func:`cost_ladder` (one scrambling, independent of every estimate's).
REFERENCE_SEED = 99991


def method_label(interval: str, replicates: int, bootstrap: int) -> str:
    """The name of an interval method in the cost ladder: "bootstrap (200)" or "replicates R = 4"."""
    return f"bootstrap ({bootstrap})" if interval == "bootstrap" else f"replicates R = {replicates}"


def power_of_two_at_least(n: float) -> int | None:
    """The exponent k of the smallest 2^k >= n (0 for n <= 1), None for n not finite or not positive."""
    return max(0, math.ceil(math.log2(n))) if math.isfinite(n) and n > 0 else None


def power_law_n(Ns, values, target: float) -> float:
    """N at which the power law ``c N^slope``, fitted (slope free, least squares in log-log) to
    ``values`` at ``Ns``, reaches ``target``."""
    slope, icpt = np.polyfit(np.log(np.asarray(Ns, dtype=float)), np.log(np.asarray(values, dtype=float)), 1)
    return float(np.exp((np.log(target) - icpt) / slope))


#: How :func:`n_needed` found N (CF flag values of ``N_needed_how``).
N_NEEDED_HOW = {0: "interpolated", 1: "extrapolated", 2: "at_most_smallest_N"}


def n_needed(Ns, values, target: float) -> tuple[float, int]:
    """The N beyond which ``values`` (measured at increasing ``Ns``) stay at or below ``target``, and how.

    Interpolated in log-log between the last measured N above the target and the next (code 0);
    if the largest N is still above it, the power law fitted to the three largest N
    (:func:`power_law_n`, code 1); if no N is above it, the smallest N, an upper bound (code 2).
    """
    Ns, values = np.asarray(Ns, dtype=float), np.asarray(values, dtype=float)
    above = np.flatnonzero(values > target)
    if above.size == 0:
        return float(Ns[0]), 2
    j = int(above[-1])
    if j == Ns.size - 1:
        return power_law_n(Ns[-3:], values[-3:], target), 1
    x, y = np.log(Ns[j : j + 2]), np.log(values[j : j + 2])
    return float(np.exp(x[0] + (np.log(target) - y[0]) * (x[1] - x[0]) / (y[1] - y[0]))), 0


@dataclass(frozen=True)
class Ladder:
    """What :func:`cost_ladder` measures and against what: the methods (interval, R), the N, the
    reference indices per output (``{"S1": array, "ST": array}`` over ``names``) and the target."""

    methods: tuple
    Ns: tuple
    names: tuple
    reference: Mapping
    bootstrap: int
    confidence_level: float
    target_half_width: float

    @property
    def outputs(self) -> list[str]:
        return list(self.reference)

    @property
    def largest(self) -> list[int]:
        """Per output, the parameter of its largest reference ST (the index N_needed is judged on)."""
        return [int(np.argmax(self.reference[o]["ST"])) for o in self.outputs]

    @property
    def z(self) -> float:
        from statistics import NormalDist

        return NormalDist().inv_cdf(0.5 + self.confidence_level / 2)


def cost_ladder(
    box: Mapping,
    scene: str = "erosion",
    exponents=tuple(range(10, 16)),
    *,
    seeds=range(1, 21),
    methods=LADDER_METHODS,
    reference_N: int = 2**18,
    reference_seed: int = REFERENCE_SEED,
    bootstrap: int = 200,
    confidence_level: float = 0.95,
    target_half_width: float = 0.01,
) -> xr.Dataset:
    """Real error and reported half-width of S1 and ST against N = 2^k for the bootstrap and R replicates.

    The reduced model on ``box`` (plus a dummy), outputs t_wave / t_flow and t_flow. Each estimate
    (one method, one N) is repeated over the independent ``seeds``; its real error is against an
    independent single design of ``reference_N`` base rows (seed ``reference_seed``), the reference
    indices. ``N_needed`` (interval, output): the N beyond which the mean half-width of the output's
    largest ST stays at or below ``target_half_width``, interpolated between the measured N or
    extrapolated by a power law fitted to the three largest N (:func:`n_needed`; how, in
    ``N_needed_how``); ``N_needed_error``: the same for z x the real RMS error (z =
    1.96 at 95 %), what an interval of the right width would need. ``cpu_per_estimate``: CPU time of
    one estimate (its model runs and its analysis), the mean over the seeds.
    """
    seeds = [int(s) for s in seeds]
    if reference_seed in seeds:
        raise ValueError(f"cost_ladder: the reference seed {reference_seed} is one of the estimates' seeds")
    names = [*box, study.DUMMY]
    model = physics_model(box, scene)
    reference = reference_indices(model, names, reference_N, seed=reference_seed)
    ladder = Ladder(
        tuple(methods), tuple(2**k for k in exponents), tuple(names), reference, bootstrap, confidence_level,
        target_half_width,
    )  # fmt: skip
    out = _ladder_dataset(ladder, _ladder_estimates(model, ladder, seeds))
    out.attrs.update(
        scene=scene,
        exponents=[int(k) for k in exponents],
        seeds=seeds,
        n_seeds=len(seeds),
        reference_N=int(reference_N),
        reference_seed=int(reference_seed),
        bootstrap=int(bootstrap),
        confidence_level=float(confidence_level),
        z=float(ladder.z),
        target_half_width=float(target_half_width),
        n_needed_method="the N beyond which the measured values stay at or below the target: log-log interpolation"
        " between the measured N, or, if the largest N is above it, a power law c N^slope (slope free, least"
        " squares in log-log) on the three largest N",
        design="granular.study.unit_design (SALib's scrambled Sobol' sequence); R replicates: R independent"
        " scramblings of N / R base rows; bootstrap: one scrambling of N base rows",
        fidelity="reduced",
        box=dict(box),
    )
    return out


def _ladder_estimates(model: Callable, ladder: Ladder, seeds: list[int]) -> dict:
    """Per method and N, the calibration over ``seeds``: ``rms_error``, ``mean_half_width`` and
    ``coverage`` (method, N, output, kind, parameter) and ``cpu_per_estimate`` (method, N)."""
    import time

    shape = (len(ladder.methods), len(ladder.Ns), len(ladder.outputs), 2, len(ladder.names))
    est = {k: np.full(shape, np.nan) for k in ("rms_error", "mean_half_width", "coverage")}
    est["cpu_per_estimate"] = np.full(shape[:2], np.nan)
    for m, (iv, R) in enumerate(ladder.methods):
        for n, N in enumerate(ladder.Ns):
            t0 = time.process_time()
            res = interval_calibration(
                model,
                list(ladder.names),
                N,
                ladder.reference,
                seeds=seeds,
                interval=iv,
                replicates=R,
                bootstrap=ladder.bootstrap,
                confidence_level=ladder.confidence_level,
            )
            est["cpu_per_estimate"][m, n] = (time.process_time() - t0) / len(seeds)
            for k in ("rms_error", "mean_half_width", "coverage"):
                est[k][m, n] = res[k]
    return est


def _needed(ladder: Ladder, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`n_needed` of ``values`` (method, N, output, kind, parameter) on each output's largest ST:
    the N and how it was found, each (method, output)."""
    res = np.array(
        [[n_needed(list(ladder.Ns), values[m, :, i, 1, p], ladder.target_half_width)
          for i, p in enumerate(ladder.largest)] for m in range(len(ladder.methods))]
    )  # fmt: skip
    return res[..., 0], res[..., 1].astype(np.int8)


def _how(name: str, how) -> tuple:
    """``{name}_how``: how ``name`` was found, a CF flag variable on (interval, output)."""
    flags = {
        "flag_values": np.array(list(N_NEEDED_HOW), dtype=np.int8),
        "flag_meanings": " ".join(N_NEEDED_HOW.values()),
    }
    return var("{v}_how", ("interval", "output"), how, VARIABLES, fill={"v": name}, **flags)


def _ladder_dataset(ladder: Ladder, est: dict) -> xr.Dataset:
    """The variables and coordinates of :func:`cost_ladder` (its attributes are added there)."""
    dims = ("interval", "N", "output", "kind", "parameter")
    fill = {"truth": "reference", "ci": f"{ladder.confidence_level:.0%} half-width", "target": ladder.target_half_width}
    need = _needed(ladder, est["mean_half_width"])
    need_err = _needed(ladder, ladder.z * est["rms_error"])
    ref = np.array([[ladder.reference[o]["S1"], ladder.reference[o]["ST"]] for o in ladder.outputs])
    data = {
        **{name: (dims, est[name]) for name in ("rms_error", "mean_half_width", "coverage")},
        "cpu_per_estimate": (("interval", "N"), est["cpu_per_estimate"]),
        "reference_index": (("output", "kind", "parameter"), ref),
        "N_needed": (("interval", "output"), need[0]),
        "N_needed_error": (("interval", "output"), need_err[0]),
        "largest_index": ("output", [ladder.names[p] for p in ladder.largest]),
    }
    return xr.Dataset(
        {
            **{name: var(name, d, v, VARIABLES, fill=fill) for name, (d, v) in data.items()},
            "N_needed_how": _how("N_needed", need[1]),
            "N_needed_error_how": _how("N_needed_error", need_err[1]),
        },
        coords={
            "interval": var(
                "interval", "interval", [method_label(iv, R, ladder.bootstrap) for iv, R in ladder.methods], VARIABLES
            ),
            "replicates": var("replicates", "interval", np.array([R for _, R in ladder.methods]), VARIABLES),
            "N": var("N", "N", np.array(ladder.Ns), VARIABLES),
            "output": var("output_reduced", "output", ladder.outputs, VARIABLES),
            "kind": var("kind", "kind", ["S1", "ST"], VARIABLES),
            "parameter": var("parameter", "parameter", list(ladder.names), VARIABLES),
        },
    )
