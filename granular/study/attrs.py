"""The metadata every study file shares: names and codes, the long_name/units tables, design and provenance attributes.

One place for what the files say about themselves, so that samples.nc, ensemble.nc, sobol.nc and
separation.nc describe the design, the fidelity and the codes in the same words.
"""

from __future__ import annotations

from .. import units
from ..cf import DEFINITIONS, Variable
from ..codes import Fidelity, Reason, meanings
from ..scenes import Scene
from .spec import Study

#: The parameter the model never sees; its indices are the noise floor.
DUMMY = "dummy"
SAMPLER = "SALib.sample.sobol.sample (scrambled Sobol' sequence, Saltelli 2010 cross-sampling)"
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
INDEX_TEXT = {
    "S1": "first-order Sobol' index",
    "ST": "total-order Sobol' index",
    "S2": "second-order Sobol' index",
}
#: Above this fraction of dropped Sobol' blocks the indices are flagged as biased (``indices_biased``):
#: dropping blocks conditions the inputs on the model's validity region, which couples them (a box
#: cut by tan phi1 < k(e) is no longer a product of independent ranges), and the Sobol' decomposition
#: assumes independent inputs; below 5 % the indices of the cut box stay within a few of their
#: half-widths of the whole box's in the cases tried (docs/reference/files.md, sobol.nc), above it S1 > ST and sums
#: above 1 appear.
DROPPED_BIAS_THRESHOLD = 0.05
BLOCK_TEXT = {
    "n_blocks_dropped": "Sobol' blocks dropped (a sample outside the model's validity or failed)",
    "n_blocks_used": "Sobol' blocks (base rows) used in the indices",
    "dropped_fraction": "fraction of the Sobol' blocks dropped (n_blocks_dropped / N)",
    "indices_biased": f"more than {100 * DROPPED_BIAS_THRESHOLD:g} % of the Sobol' blocks dropped: the indices"
    " describe the valid part of the box with its inputs coupled, not the box (S1 > ST can occur)",
}


#: The scale of a variable along ``parameter``: each value is in its parameter's own scale (a model
#: scale to :func:`granular.units.cf`: written as units "1" and this text as the scale).
PER_PARAMETER = "that of each parameter (see samples.nc)"
#: What the study files write beside the model's variables (:data:`granular.cf.VARIABLES`): the design
#: (samples.nc), the full model's evidence (ensemble.nc) and the audit of the separation check.
VARIABLES = {
    "sample": Variable("sample index"),
    "dummy": Variable("dummy parameter the model ignores (noise floor)"),
    "phi0": Variable("slope before the step, phi0", "degree"),
    "phi1": Variable("slope after the step, phi1", "degree"),
    "block": Variable("Sobol' base row (block) index"),
    "replicate": Variable("independent scrambling (replicate) the sample belongs to"),
    "column": Variable("row within its block: 0 = A, 1..D = AB_j, D+1..2D = BA_j, last = B"),
    "audit": Variable("member of the seeded audit subsample of whole Sobol' blocks (adaptive fidelity)"),
    "wave_speed": Variable("flow wave speed model"),
    "fidelity_used": Variable("fidelity that produced the sample"),
    "t_flow_reduced": Variable("flux relaxation time of the reduced model"),
    "t_bed": Variable(
        "time for the bed to first reach mu_b = alpha (full model; NaN where it did not run)",
        units.TIME_SCALE,
        DEFINITIONS["t_bed"],
    ),
    "n_switch": Variable("mode changes of the full model (-1 where it did not run)"),
    "bed_lags": Variable(
        "the full model shows the bed not keeping up with the slow manifold"
        " (failed, left mu_b = alpha after reaching it, or t_bed > adaptive.threshold t_flow)"
    ),
    "full_reason": Variable("why the full model ran (0: it did not)"),
    # the audit of the separation check (fidelity adaptive or full)
    "reason": Variable("why the full model ran"),
    "extreme": Variable("which extreme of the audit"),
    "t_flow_difference": Variable(
        "t_flow(full) - t_flow(reduced) (NaN where the full model did not run)", units.TIME_SCALE
    ),
    "t_bed_over_t_wave": Variable("t_bed / {wave}: the bed's time to mu_b = alpha over the paper's estimate"),
    "n_full": Variable("samples the full model ran on"),
    "share_full": Variable("share of the samples the full model ran on"),
    "n_full_by_reason": Variable("samples the full model ran on, by reason (a sample may have several)"),
    "n_bed_lags": Variable("full-model runs showing the bed not keeping up with the slow manifold"),
    "escalated": Variable("the audit found the bed lagging where the ratio said it keeps up: full model everywhere"),
    "audit_extreme_value": Variable(
        "largest |t_flow(full) - t_flow(reduced)| (absolute, relative) and min/max t_bed / t_wave",
        f"{units.TIME_SCALE} for the absolute t_flow difference, 1 (a ratio) for the others",
    ),
    "audit_extreme_sample": Variable("sample index of the extreme (-1: the full model ran nowhere)"),
    "audit_extreme_parameters": Variable("parameter values of the extreme", PER_PARAMETER),
    "t_bed_over_t_wave_median": Variable("median of t_bed / {wave} over the full-model runs"),
}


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


def t_quantile(p: float, df: int) -> float:
    """The ``p`` quantile of Student's t with ``df`` degrees of freedom: ``scipy.stats.t.ppf(p, df)``
    bit for bit (it is ``scipy.special.stdtrit`` behind argument checks), without importing
    scipy.stats (~0.6 s of CPU in a job that needs one number from it)."""
    from scipy.special import stdtrit

    return float(stdtrit(df, p))
