"""The metadata every study file shares: names and codes, the long_name/units tables, design and provenance attributes.

One place for what the files say about themselves, so that samples.nc, ensemble.nc, sobol.nc and
separation.nc describe the design, the fidelity and the codes in the same words.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import units
from ..cf import DEFINITIONS, Variable
from ..flag_codes import Fidelity, Reason, meanings
from ..parameters import Parameters
from ..scenes import Scene

if TYPE_CHECKING:
    from .spec import Study

#: The parameter the model never sees; its indices are the noise floor.
DUMMY = "dummy"
SAMPLER = (
    "granular.study.design.unit_columns: SALib's Saltelli (2010) cross-sampling on scipy.stats.qmc.Sobol"
    " (scrambled), bit for bit equal to SALib.sample.sobol.sample"
)
ESTIMATOR = (
    "the estimators of SALib.analyze.sobol.analyze (S1 Saltelli et al. 2010, ST Jansen 1999, S2 Saltelli 2002);"
    " interval replicates: ratio of replicate means over R independent scramblings with a Student-t interval"
    " on R - 1 dof (granular.study.replicate_indices); interval bootstrap: SALib's bootstrap, vectorised in"
    " granular.study.salib_indices"
)
#: ``fidelity_used`` codes (CF flag_values).
FIDELITY_CODES = meanings(Fidelity)
#: Why the full model ran on a sample: bits of ``full_reason`` (CF flag_masks).
FULL_REASONS = meanings(Reason)
#: Canonical order of the effects in the ``effects`` attribute.
EFFECT_ORDER = ("erosion_wave", "deposition_wave", "sidewall_friction", "slow_manifold", "bed_dynamics")
#: Right-hand-side evaluations of the full model per mode, summed into ensemble attributes: the
#: proof of which effects ran (an erosion scene never evaluates the deposition closure).
COUNTERS = ("n_eval_erosion", "n_eval_deposition", "n_eval_sliding")
#: Above this fraction of dropped Sobol' blocks the indices are flagged as biased (``indices_biased``):
#: dropping blocks conditions the inputs on the model's validity region, which couples them (a box
#: cut by tan phi1 < k(e) is no longer a product of independent ranges), and the Sobol' decomposition
#: assumes independent inputs; below 5 % the indices of the cut box stay within a few of their
#: half-widths of the whole box's in the cases tried (docs/reference/files.md, sobol.nc), above it S1 > ST and sums
#: above 1 appear.
DROPPED_BIAS_THRESHOLD = 0.05

#: The scale of a variable along ``parameter``: each value is in its parameter's own scale (a model
#: scale to :func:`granular.units.cf`: written as units "1" and this text as the scale).
PER_PARAMETER = "that of each parameter (see samples.nc)"
PER_OUTPUT = "that of each output (see ensemble.nc)"
PER_OUTPUT_SQUARED = "the square of that of each output (see ensemble.nc)"
#: What the study files write beside the model's variables (:data:`granular.cf.VARIABLES`): the design
#: (samples.nc), the full model's evidence (ensemble.nc) and the audit of the separation check. Labels
#: (strings: wave_speed, reason, ...) have no units (units None).
VARIABLES = {
    "sample": Variable("sample index"),
    "dummy": Variable("dummy parameter the model ignores", comment="its indices are the noise floor"),
    "phi0": Variable("slope before the step, phi0", "degree"),
    "phi1": Variable("slope after the step, phi1", "degree"),
    "block": Variable("Sobol' block index", comment="the base row of the design the sample belongs to"),
    "replicate": Variable("independent scrambling the sample belongs to"),
    "column": Variable(
        "row of the sample within its Sobol' block", comment="0 = A, 1..D = AB_j, D+1..2D = BA_j, last = B"
    ),
    "audit": Variable(
        "sample of the audit subsample of whole Sobol' blocks",
        comment="seeded; adaptive fidelity runs the full model on it",
    ),
    "wave_speed": Variable("flow wave speed model", None),
    "fidelity_used": Variable("fidelity that produced the sample"),
    "t_flow_reduced": Variable("flux relaxation time of the reduced model"),
    "t_bed": Variable(
        "time for the bed to first reach mu_b = alpha",
        units.TIME_SCALE,
        DEFINITIONS["t_bed"],
        "NaN where the full model did not run",
    ),
    "n_switch": Variable("mode changes of the full model", comment="-1 where the full model did not run"),
    "bed_lags": Variable(
        "bed not keeping up with the slow manifold, full model",
        comment="the full model failed, left mu_b = alpha after reaching it, or gave t_bed > adaptive.threshold t_flow",
    ),
    "full_reason": Variable("why the full model ran", comment="0: it did not run"),
    # the audit of the separation check (fidelity adaptive or full)
    "reason": Variable("why the full model ran", None),
    "extreme": Variable("which extreme of the audit", None),
    "t_flow_difference": Variable(
        "t_flow of the full model minus t_flow_reduced",
        units.TIME_SCALE,
        comment="NaN where the full model did not run",
    ),
    "t_bed_over_t_wave": Variable(
        "t_bed / {wave}, the bed's time over the paper's estimate",
        definition="the full model's time for the bed to reach mu_b = alpha over {wave}",
    ),
    "n_full": Variable("samples the full model ran on"),
    "share_full": Variable("share of the samples the full model ran on"),
    "n_full_by_reason": Variable("samples the full model ran on, by reason", comment="a sample may have several"),
    "n_bed_lags": Variable("full-model runs with the bed lagging the slow manifold"),
    "escalated": Variable(
        "audit escalated to the full model everywhere",
        comment="the audit found the bed lagging where the ratio said it keeps up",
    ),
    "audit_extreme_value": Variable(
        "value of the extreme of the audit",
        f"{units.TIME_SCALE} for the absolute t_flow difference, 1 (a ratio) for the others",
        comment="by extreme: the largest |t_flow(full) - t_flow(reduced)|, absolute and relative, and the"
        " smallest and largest t_bed / t_wave",
    ),
    "audit_extreme_sample": Variable(
        "sample index of the extreme of the audit", comment="-1: the full model ran nowhere"
    ),
    "audit_extreme_parameters": Variable("parameter values of the extreme of the audit", PER_PARAMETER),
    "t_bed_over_t_wave_median": Variable("median of t_bed / {wave} over the full-model runs"),
}

#: The model's parameters as the design writes them: what each is, and its scale. The range the model
#: accepts goes beside it (:func:`input_attrs`).
PARAMETERS = {
    "e": Variable("coefficient of normal restitution"),
    "alpha": Variable("yield stress ratio at the top of the bed"),
    "nu": Variable("solid volume fraction"),
    "mu_w": Variable("sidewall friction coefficient"),
    "W": Variable("sidewall spacing", units.PARAMETER_SCALE["W"]),
    "Z": Variable("coordination number"),
    "S": Variable("grain shear modulus", units.PARAMETER_SCALE["S"]),
    "psi": Variable("Poisson's ratio of the grains"),
    "c_hat": Variable("material coefficient c-hat of Eq. (15)"),
    "xi": Variable("transverse contact stiffness", comment="0 perfect slip, 1 perfect stick"),
}

#: The variables of sobol.nc (:func:`granular.study.sobol_indices`). ``{k}`` is the index (S1, ST, S2,
#: S1_conf, ...), ``{level}`` the confidence level, ``{how}`` the interval's method.
SOBOL_VARIABLES = {
    "output": Variable("model output", None),
    "output_transformed": Variable(
        "model output, {transform} of it analysed", None, comment="sobol.transform: {transform}"
    ),
    "parameter": Variable("uncertain parameter", None),
    "parameter_2": Variable("second parameter of S2", None),
    "n_base": Variable("base sample size of the nested prefix"),
    "replicate": Variable("independent scrambling of the design"),
    "S1": Variable("first-order Sobol' index"),
    "ST": Variable("total-order Sobol' index"),
    "S2": Variable("second-order Sobol' index", comment="upper triangle: NaN on and below the diagonal"),
    "{k}_conf": Variable(
        "{level} half-width of {k}",
        definition="half-width of the {level} confidence interval of {k}",
        comment="interval: {how}",
    ),
    "{k}_convergence": Variable(
        "{k} on the nested prefix of n_base base rows", comment="blocks dropped as in the whole design"
    ),
    "{k}_replicate": Variable(
        "{k} of each replicate alone",
        comment="N / R base rows; the numerator over the replicate's own variance",
    ),
    "output_variance_replicate": Variable(
        "variance of the A and B rows of each replicate", PER_OUTPUT_SQUARED, comment="the denominator of its indices"
    ),
    "n_base_used": Variable("base rows used in the prefix after dropping blocks"),
    "constant_output": Variable("output constant over the design to round-off", comment="all its indices are set to 0"),
    "output_mean": Variable("mean of the analysed output", PER_OUTPUT),
    "output_variance": Variable("variance of the analysed output", PER_OUTPUT_SQUARED),
    "noise_floor_{k}": Variable("noise floor of {k}", definition="|dummy index| + its confidence half-width"),
    "roundoff_floor_{k}": Variable(
        "round-off floor of {k}",
        definition="the largest index of its kind that an input the output does not depend on can show, each"
        " output being off by output_rtol (relative)",
    ),
    "{k}_above_noise": Variable(
        "{k} distinguishable from zero",
        definition="the lower confidence bound is above the dummy's noise floor and above the round-off floor",
    ),
    "n_blocks_dropped": Variable(
        "Sobol' blocks dropped", comment="a block is dropped when a sample of it is outside the model or failed"
    ),
    "n_blocks_used": Variable("Sobol' blocks used in the indices", comment="each block is a base row of the design"),
    "dropped_fraction": Variable("fraction of the Sobol' blocks dropped", definition="n_blocks_dropped / N"),
    "indices_biased": Variable(
        "indices biased by dropped blocks",
        comment=f"more than {100 * DROPPED_BIAS_THRESHOLD:g} % of the Sobol' blocks dropped: the indices describe"
        " the valid part of the box with its inputs coupled, not the box (S1 > ST can occur)",
    ),
}

#: The variables of a shard's partial results (partials/NNN.nc, :mod:`granular.study.sobol_partials`):
#: per output, replicate and quarter of it, the sums :mod:`granular.study.partials` combines.
_CELL = "the shard's kept blocks in the replicate's quarter"
PARTIAL_VARIABLES = {
    "output": SOBOL_VARIABLES["output"],
    "replicate": SOBOL_VARIABLES["replicate"],
    "quarter": Variable("quarter of the replicate's base rows", comment="prefix N/4: quarter 0, N/2: 0 and 1"),
    "column": Variable("row of a Saltelli block", comment="A, AB_1..AB_D, (BA_1..BA_D with S2), B"),
    "parameter": SOBOL_VARIABLES["parameter"],
    "pair": Variable("pair j < k of parameters", comment="the upper triangle of (parameter, parameter_2), by rows"),
    "status": Variable("status code of a sample", comment="granular.codes.Status"),
    "n_kept": Variable("Sobol' blocks kept", comment=_CELL),
    "centre": Variable("centre c of the cell's sums", PER_OUTPUT, definition="mean of its A, AB_j and B rows"),
    "first_mean": Variable("mean of the A, AB_j and B rows", PER_OUTPUT, comment=_CELL),
    "first_m2": Variable("sum of squared deviations of the A, AB_j, B rows", PER_OUTPUT_SQUARED, comment=_CELL),
    "first_min": Variable("smallest of the A, AB_j and B rows", PER_OUTPUT, comment=_CELL),
    "first_max": Variable("largest of the A, AB_j and B rows", PER_OUTPUT, comment=_CELL),
    "ba_mean": Variable("mean of the BA_j rows", PER_OUTPUT, comment=_CELL),
    "ba_m2": Variable("sum of squared deviations of the BA_j rows", PER_OUTPUT_SQUARED, comment=_CELL),
    "ba_min": Variable("smallest of the BA_j rows", PER_OUTPUT, comment=_CELL),
    "ba_max": Variable("largest of the BA_j rows", PER_OUTPUT, comment=_CELL),
    "ab_mean": Variable("mean of the A and B rows", PER_OUTPUT, comment=_CELL),
    "ab_m2": Variable("sum of squared deviations of the A and B rows", PER_OUTPUT_SQUARED, comment=_CELL),
    "ab_product": Variable("sum of (A - c)(B - c)", PER_OUTPUT_SQUARED, comment=_CELL),
    "column_sum": Variable("sum of y - c in each row of the block", PER_OUTPUT, comment=_CELL),
    "first_order_sum": Variable("sum of (B - c)(AB_j - A)", PER_OUTPUT_SQUARED, comment=_CELL),
    "total_order_sum": Variable("sum of (A - AB_j)^2", PER_OUTPUT_SQUARED, comment=_CELL),
    "second_order_sum": Variable("sum of (BA_j - c)(AB_k - c)", PER_OUTPUT_SQUARED, comment=_CELL),
    "n_nonfinite": Variable("transformed outputs not finite in kept blocks"),
    "invalid_status_count": Variable("invalid samples with the status", comment="rows of the shard"),
}

#: The variables of separation.nc (:func:`granular.study.separation`) beside the audit's (:data:`VARIABLES`)
#: and the failure region's. ``{ratio}`` is the scene's ``t_e / t_flow`` or ``t_d / t_flow``.
SEPARATION_VARIABLES = {
    "quantile_level": Variable("quantile level"),
    "parameter": Variable("uncertain input", None, comment="a parameter of the model or an uncertain slope"),
    "ratio": Variable("{ratio}", comment="NaN where valid is 0"),
    "valid": Variable("sample inside the model with a ratio", comment="1: the sample is valid and its ratio finite"),
    "phi0": VARIABLES["phi0"],
    "phi1": VARIABLES["phi1"],
    "threshold": Variable("threshold of the separation claim on the ratio"),
    "max_ratio": Variable("largest {ratio}"),
    "ratio_quantile": Variable("quantiles of {ratio}"),
    "fraction_above_threshold": Variable("fraction of valid samples with {ratio} above the threshold"),
    "fraction_above_threshold_conf": Variable(
        "{level} half-width of fraction_above_threshold",
        definition="half-width of the {level} Student-t interval over the independent scramblings",
        comment="NaN with one scrambling",
    ),
    "n_valid": Variable("valid samples"),
    "n_invalid": Variable("samples outside the model or failed"),
    "claim_holds": Variable("the claim holds", comment="1: {ratio} is below the threshold in every valid sample"),
    "worst": Variable("rank of the worst case", comment="0 = the largest ratio"),
    "worst_ratio": Variable("worst {ratio}", comment="the largest ratios, largest first"),
    "worst_sample": Variable("sample index of the worst case"),
    "worst_parameters": Variable("parameter values of the worst cases", PER_PARAMETER),
    "bin": Variable(
        "equal-probability bin", comment="bins between the quantiles 0, 1/bins, ..., 1 of the input's distribution"
    ),
    "bin_lower": Variable("lower edge of the bin", PER_PARAMETER),
    "bin_upper": Variable("upper edge of the bin", PER_PARAMETER),
    "max_ratio_in_bin": Variable("largest {ratio} in the bin"),
    "exceed_min": Variable(
        "smallest value of the input above the threshold",
        PER_PARAMETER,
        definition="the smallest value of the input among the samples with {ratio} above the threshold",
        comment="NaN where no sample is above it",
    ),
    "exceed_max": Variable(
        "largest value of the input above the threshold",
        PER_PARAMETER,
        definition="the largest value of the input among the samples with {ratio} above the threshold",
        comment="NaN where no sample is above it",
    ),
    "n_blocks_dropped": SOBOL_VARIABLES["n_blocks_dropped"],
    "dropped_fraction": SOBOL_VARIABLES["dropped_fraction"],
}


#: The variables of a shard's separation summary (separation_partials/NNN.nc,
#: :func:`granular.study.separation_partials.summary_dataset`): separation.nc's, the audit's, the Sobol'
#: sums of the failure indicator (``indicator_*``, as partials/NNN.nc's) and these.
SEPARATION_PARTIAL_VARIABLES = {
    **SEPARATION_VARIABLES,
    **VARIABLES,
    **{f"indicator_{k}": PARTIAL_VARIABLES[k] for k in PARTIAL_VARIABLES},
    "above_per_replicate": Variable("valid samples above the threshold in the replicate"),
    "valid_per_replicate": Variable("valid samples in the replicate"),
    "audit_n_rows": Variable("samples of the audit"),
    "audit_extreme_key": Variable(
        "key of the extreme of the audit", comment="the value, negated for the smallest t_bed / t_wave; -inf: none"
    ),
    "kept_key": Variable("key of a kept sample", comment="separation.nc keeps the samples of smallest key"),
}


def distribution_text(spec) -> str:
    """A sampled input's ``distribution`` attribute: ``loguniform, lower = 10000000.0, upper = 10000000000.0``."""
    rest = [f"{k} = {v}" for k, v in spec.items() if k != "distribution"]
    return ", ".join([str(spec["distribution"]), *rest])


def input_attrs(name: str, spec) -> dict:
    """The attributes of a design input: its table entry (the uncertain slopes of :data:`VARIABLES`,
    else :data:`PARAMETERS`) and its ``distribution``; a model parameter also carries the range the model
    accepts, exactly as ``allowed_range`` and as CF's ``valid_min`` / ``valid_max`` (the finite bounds;
    CF's bounds are inclusive, so an open bound is written as its limit)."""
    if name in ("phi0", "phi1"):
        return VARIABLES[name].attrs(distribution=distribution_text(spec))
    lo, _, hi, _ = Parameters.bounds(name)
    valid = {"valid_min": float(lo)} | ({"valid_max": float(hi)} if np.isfinite(hi) else {})
    return PARAMETERS[name].attrs(
        **valid, allowed_range=Parameters.range_text(name), distribution=distribution_text(spec)
    )


def dropped_text(n_dropped: int, N: int) -> str:
    """``423 of 1024 Sobol' blocks dropped (41.3 %: indices biased)``, or empty when none was."""
    if not n_dropped:
        return ""
    frac = n_dropped / N
    biased = ": indices biased" if frac > DROPPED_BIAS_THRESHOLD else ""
    return f"{n_dropped} of {N} Sobol' blocks dropped ({100 * frac:.1f} %{biased})"


def transformed(output: str, transform: str) -> str:
    """The name of an analysed output: ``log10_t_flow`` under ``sobol.transform: log10``."""
    return output if transform == "none" else f"{transform}_{output}"


def effect_order(effects) -> list[str]:
    """The distinct ``effects`` in canonical order (:data:`EFFECT_ORDER`, variants such as ``[isentropic]`` kept)."""
    return sorted(set(effects), key=lambda e: (EFFECT_ORDER.index(e.split("[")[0]), e))


def design_attrs(study: Study, scene: Scene, scene_name: str, effects: str) -> dict:
    """The attributes sobol.nc and separation.nc share: scene, fidelity, effects and the design."""
    return dict(
        scene=scene.label(),
        scene_name=scene_name,
        regime=scene.regime,
        fidelity=study.fidelity,
        effects=effects,
        N=study.N,
        seed=study.seed,
        sampler=SAMPLER,
    )


def provenance(study: Study, scene_name: str | None = None) -> dict:
    """Provenance global attributes of every study file (see :func:`granular.io.provenance`)."""
    from .. import io

    extra = {
        "study": study.name,
        "seed": study.seed,
        "sampler": SAMPLER,
        "N": study.N,
        "second_order": study.second_order,
        "estimator": ESTIMATOR,
        "confidence_level": study.sobol.confidence_level,
        "interval": study.sobol.interval,
        "replicates": study.sobol.R,
        "bootstrap_resamples": study.sobol.bootstrap,
        "fidelity": study.fidelity,
        "wave_speed": ", ".join(study.wave_speed),
    }
    if scene_name is not None:
        sc = study.scene(scene_name)
        extra.update(scene_name=scene_name, scene=sc.scene.label(), regime=sc.regime)
        if sc.wave_speeds is None:
            del extra["wave_speed"]  # the option does not apply: it appears only where deposition happens
    if study.fidelity in ("adaptive", "full"):
        extra["rtol"] = study.rtol
    return io.provenance(study.config(), **extra)
