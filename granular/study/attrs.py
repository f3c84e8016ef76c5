"""The metadata every study file shares: names and codes, the long_name/units tables, design and provenance attributes.

One place for what the files say about themselves, so that samples.nc, ensemble.nc, sobol.nc and
separation.nc describe the design, the fidelity and the codes in the same words.
"""

from __future__ import annotations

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
FIDELITY_CODES = {1: "closed_form", 2: "reduced", 3: "full"}
#: Why the full model ran on a sample: bits of ``full_reason`` (CF flag_masks).
FULL_REASONS = {1: "ratio_above_threshold", 2: "audit", 4: "bed_lag_escalation", 8: "full_fidelity"}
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
#: half-widths of the whole box's in the cases tried (docs/study.md), above it S1 > ST and sums
#: above 1 appear.
DROPPED_BIAS_THRESHOLD = 0.05
BLOCK_TEXT = {
    "n_blocks_dropped": "Sobol' blocks dropped (a sample outside the model's validity or failed)",
    "n_blocks_used": "Sobol' blocks (base rows) used in the indices",
    "dropped_fraction": "fraction of the Sobol' blocks dropped (n_blocks_dropped / N)",
    "indices_biased": f"more than {100 * DROPPED_BIAS_THRESHOLD:g} % of the Sobol' blocks dropped: the indices"
    " describe the valid part of the box with its inputs coupled, not the box (S1 > ST can occur)",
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
