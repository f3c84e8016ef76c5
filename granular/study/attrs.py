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
BLOCK_TEXT = {
    "n_blocks_dropped": "Sobol' blocks dropped (a sample outside the model's validity or failed)",
    "n_blocks_used": "Sobol' blocks (base rows) used in the indices",
}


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
