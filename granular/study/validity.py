"""Where a study's parameter box crosses the model's validity limits, checked before anything runs.

:func:`validity_problems` reads a config dict (or a :class:`Study`) and names the key to change in
each problem it finds; :func:`granular.study.resolve_config` refuses a box with problems unless
``invalid_samples: drop``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from .. import closures, input_rules
from ..parameters import Parameters
from .records import Distribution

if TYPE_CHECKING:
    from .spec import Study


def parameter_range(cfg: Mapping, name: str) -> tuple[float, float]:
    """(lowest, highest) value parameter ``name`` takes in the study (paper value if not in the config)."""
    spec = cfg["parameters"].get(name)
    if spec is None:
        v = getattr(Parameters(), name)
        return v, v
    return Distribution.from_entry(spec).bounds


def _bound_key(cfg, name, side):
    spec = cfg["parameters"].get(name)
    if spec is None:
        return f"parameters.{name} (paper value {getattr(Parameters(), name):g}, not in the config)"
    if Distribution.from_entry(spec).constant:
        return f"parameters.{name}.value"
    return f"parameters.{name}.{side}"


def _angle_end(cfg, scene_name, key, side) -> tuple[float, str]:
    """(angle, text) at the ``lower`` or ``upper`` end of a scene angle's range; text names the key to
    change where the angle is uncertain (empty for a fixed angle)."""
    v = cfg["scenes"][scene_name][key]
    where = f"scenes.{scene_name}.{key}"
    if isinstance(v, Mapping):
        dist = Distribution.from_entry(v)
        if dist.constant:
            return float(dist.value), f"{where}.value"
        return float(getattr(dist, side)), f"{where}.{side}"
    return float(v), ""


def _or_angle(key_text: str, bound: str, limit_deg: float) -> str:
    return f" or {key_text} to {bound} {limit_deg:.3f} deg" if key_text else ""


def validity_problems(cfg: Mapping | Study, scene_name: str) -> list[str]:
    """Where the parameter box of a scene crosses the model's validity limits (empty list: inside).

    One rule of ``granular.input_rules`` per check, the same functions the Python API applies per
    sample (``granular.flat_ensemble.validity_status``). Checked before sampling, over the whole box (material parameters and the scene's angle ranges):
    tan phi1 and tan phi0 below the dense limit k(e) of Eq. (16) for every e in the box (k falls
    with e; checked on a fine grid, not assumed), a flow before the step (tan phi0 > alpha), a flow
    after a step (tan phi1 > alpha) or an arrest for an arrest scene (tan phi1 <= alpha). Where an
    angle is uncertain the message also names ``scenes.<name>.phi1.upper`` (or the end concerned).
    """
    if not isinstance(cfg, Mapping):  # a Study
        cfg = cfg.config()
    kind = cfg["scenes"][scene_name].get("kind", "step")
    e_lo, e_hi = parameter_range(cfg, "e")
    a_lo, a_hi = parameter_range(cfg, "alpha")
    e_grid = np.linspace(e_lo, e_hi, 401)
    k = closures.dense_limit_slope(e_grid)
    k_min, e_at_min = float(k.min()), float(e_grid[np.argmin(k)])
    out = []
    side = "upper" if e_at_min >= 0.5 * (e_lo + e_hi) else "lower"
    key_e = _bound_key(cfg, "e", side)
    deg_k, deg_a_hi, deg_a_lo = (math.degrees(math.atan(t)) for t in (k_min, a_hi, a_lo))

    def e_limit(t):
        grid = np.linspace(0.0, 1.0, 100001)[1:-1]
        ok = grid[closures.dense_limit_slope(grid) > t]
        return f"; k(e) > {t:.4f} needs e < {ok.max():.4f}" if ok.size else ""

    phi1_hi, key1_hi = _angle_end(cfg, scene_name, "phi1", "upper")
    phi1_lo, key1_lo = _angle_end(cfg, scene_name, "phi1", "lower")
    tan1_hi, tan1_lo = math.tan(math.radians(phi1_hi)), math.tan(math.radians(phi1_lo))

    def dense_limit(key, phi, tan, angle_key, what):
        if input_rules.at_or_above_dense_limit(tan, e_grid).any():
            out.append(
                f"tan({key} = {phi:g} deg) = {tan:.4f} >= k(e = {e_at_min:.4g}) = {k_min:.4f}{what}: change"
                f" {key_e}{e_limit(tan)}{_or_angle(angle_key, 'below', deg_k)}"
            )

    dense_limit("phi1", phi1_hi, tan1_hi, key1_hi, ", the dense limit of Eq. (16)")
    if kind != "from_rest":
        phi0_hi, key0_hi = _angle_end(cfg, scene_name, "phi0", "upper")
        phi0_lo, key0_lo = _angle_end(cfg, scene_name, "phi0", "lower")
        tan0_hi, tan0_lo = math.tan(math.radians(phi0_hi)), math.tan(math.radians(phi0_lo))
        dense_limit("phi0", phi0_hi, tan0_hi, key0_hi, "")
        if input_rules.no_flow_before(tan0_lo, a_hi):
            out.append(
                f"tan(phi0 = {phi0_lo:g} deg) = {tan0_lo:.4f} <= alpha = {a_hi:g}: no flow before the step;"
                f" change {_bound_key(cfg, 'alpha', 'upper')} to below {tan0_lo:.4f}"
                f"{_or_angle(key0_lo, 'above', deg_a_hi)}"
            )
    if kind == "arrest":
        if input_rules.does_not_arrest(tan1_hi, a_lo):
            out.append(
                f"tan(phi1 = {phi1_hi:g} deg) = {tan1_hi:.4f} > alpha = {a_lo:g}: the flow does not arrest;"
                f" change {_bound_key(cfg, 'alpha', 'lower')} to at least {tan1_hi:.4f}"
                f"{_or_angle(key1_hi, 'at most', deg_a_lo)}"
            )
    elif input_rules.no_flow_after(tan1_lo, a_hi):
        what = "no flow starts from rest" if kind == "from_rest" else "the flow arrests"
        out.append(
            f"tan(phi1 = {phi1_lo:g} deg) = {tan1_lo:.4f} <= alpha = {a_hi:g}: {what} in part of the box;"
            f" change {_bound_key(cfg, 'alpha', 'upper')} to below {tan1_lo:.4f}"
            f"{_or_angle(key1_lo, 'above', deg_a_hi)}" + ("" if kind == "from_rest" else " or use kind: arrest")
        )
    return out
