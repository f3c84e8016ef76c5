"""``sobol.target``: its options, and the rules a single option cannot state, for the config and the
Python API alike (:func:`check_target_section` for a config, :func:`check_target` for a
:class:`~granular.study.records.Target` given to :func:`granular.study.sequential_indices`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from .errors import ConfigError
from .options import Option
from .outputs import OUTPUT_CHOICES
from .records import Target

#: Why a sequential run stopped (the ``stop_reason`` attribute of sobol.nc).
STOP_REASONS = {
    "target": "every judged index has a half-width at or below the target",
    "N_max": "budget: the next doubling would exceed sobol.target.N_max",
    "wall": "budget: the next doubling would end after sobol.target.wall_seconds",
}

#: The index kinds ``sobol.target.indices`` may judge.
TARGET_INDICES = ("S1", "ST", "S2")

TARGET_OPTIONS = (
    Option(
        "sobol.target.halfwidth",
        None,
        "number",
        "accuracy on demand: N doubles (no model run repeated) until every index of sobol.target.indices"
        " above the noise, of sobol.target.outputs, has a confidence half-width at or below this, or the"
        " budget is spent; null: the fixed N (docs/study.md)",
        minimum=0.0,
        maximum=1.0,
        open_min=True,
        open_max=True,
        nullable=True,
    ),
    Option(
        "sobol.target.indices",
        ["S1", "ST"],
        "choices",
        "the index kinds the target judges (S2 needs second_order)",
        choices=TARGET_INDICES,
    ),
    Option(
        "sobol.target.outputs",
        "all",
        "choices",
        "the outputs the target judges: all analysed outputs, or names as in sobol.outputs",
        choices=("all", *OUTPUT_CHOICES),
    ),
    Option(
        "sobol.target.N_max",
        65536,
        "integer",
        "budget: the largest N the target may reach (a power of two, at least N)",
        minimum=8,
    ),
    Option(
        "sobol.target.wall_seconds",
        None,
        "number",
        "budget: no further doubling once the scene has run this long (null: no wall-time budget)",
        minimum=0.0,
        open_min=True,
        nullable=True,
    ),
    Option(
        "sobol.target.correction",
        True,
        "boolean",
        "against optional stopping: stop only when the previous look's half-widths, halved, also meet the"
        " target (measured coverage in docs/study.md); false: stop at the first look that meets it",
    ),
)


def check_target_section(cfg: Mapping) -> None:
    """The rules of a config's ``sobol.target`` beyond its options' own (when a half-width is set)."""
    target = cfg["sobol"]["target"]
    if target["halfwidth"] is not None:
        _section_rules(target, cfg["N"], cfg["sobol"]["interval"], cfg["second_order"])


def check_target(target: Target, N: int, *, second_order: bool = False, outputs=None) -> None:
    """ConfigError, as a config with this ``sobol.target`` would get, for a Target given in Python.
    ``outputs``: the names a function of the unit cube returns, which ``target.outputs`` must then be
    taken from (default: the study's vocabulary, as in a config)."""
    if outputs is not None:
        unknown = [o for o in target.outputs if o != "all" and o not in outputs]
        if unknown:
            raise ConfigError(f"sobol.target.outputs: {unknown} not among the function's outputs {list(outputs)}")
        target = dataclasses.replace(target, outputs=("all",))
    section = {
        "halfwidth": target.halfwidth,
        "indices": list(target.indices),
        "outputs": list(target.outputs),
        "N_max": target.N_max,
        "wall_seconds": target.wall_seconds,
        "correction": target.correction,
    }
    for o in TARGET_OPTIONS:
        o.check(section[o.key.rsplit(".", 1)[-1]])
    if target.halfwidth is None:
        raise ConfigError("sobol.target.halfwidth = None: a Target needs a half-width")
    _section_rules(section, N, "replicates", second_order)


def _section_rules(target: Mapping, N: int, interval: str, second_order: bool) -> None:
    N_max = target["N_max"]
    if N_max & (N_max - 1) or N_max < N:
        raise ConfigError(f"sobol.target.N_max = {N_max} must be a power of two >= N = {N}")
    if interval != "replicates":
        raise ConfigError(
            "sobol.target needs sobol.interval: replicates (the bootstrap interval is not calibrated on a"
            " scrambled Sobol' design, so a half-width target on it means nothing)"
        )
    if "S2" in target["indices"] and not second_order:
        raise ConfigError("sobol.target.indices = [..., S2] needs second_order: true")


def target_from(section: Mapping) -> Target | None:
    """The Target of a checked config section (None when no half-width is set)."""
    if section["halfwidth"] is None:
        return None
    return Target(**{**section, "indices": tuple(section["indices"]), "outputs": tuple(section["outputs"])})
