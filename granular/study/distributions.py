"""The distributions a study input may take: their keys and their checks, which build the
:class:`~granular.study.records.Distribution` records (and their inverse CDFs).

Every distribution is bounded (``constant`` by its value): the study checks the model's validity
limits over the whole box before it samples (:mod:`granular.study.validity`).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping

import numpy as np

from .errors import ConfigError
from .records import Distribution

DISTRIBUTIONS = ("uniform", "loguniform", "truncnormal", "lognormal", "constant")
#: The keys each distribution takes (besides ``distribution``).
DISTRIBUTION_KEYS = {
    "uniform": ("lower", "upper"),
    "loguniform": ("lower", "upper"),
    "truncnormal": ("lower", "upper", "mean", "sd"),
    # truncated to [lower, upper] like truncnormal: the validity check needs a finite box
    "lognormal": ("lower", "upper", "median", "sigma"),
    "constant": ("value",),
}
#: Names users write for a distribution the study has under another name, and what to write instead.
DISTRIBUTION_HINTS = {
    "normal": "truncnormal (a normal truncated to [lower, upper]: the study checks the model's limits over a"
    " finite box)",
    "gaussian": "truncnormal (a normal truncated to [lower, upper])",
    "lognorm": "lognormal (median, sigma = sd of ln x, truncated to [lower, upper])",
    "log-normal": "lognormal (median, sigma = sd of ln x, truncated to [lower, upper])",
    "log-uniform": "loguniform",
    "fixed": "constant (value)",
}
ANGLE_DISTRIBUTIONS = ("uniform", "truncnormal", "constant")


def check_keys(spec: Mapping, dist: str, where: str, unit: str = "") -> None:
    """The keys of a ``dist`` distribution at ``where``: exactly those it takes, each a finite number."""
    keys = set(spec) - {"distribution"}
    if keys != set(DISTRIBUTION_KEYS[dist]):
        extra, missing = sorted(keys - set(DISTRIBUTION_KEYS[dist])), sorted(set(DISTRIBUTION_KEYS[dist]) - keys)
        what = f"unknown key {where}.{extra[0]!r}" if extra else f"missing key {where}.{missing[0]!r}"
        hint = did_you_mean(extra[0], DISTRIBUTION_KEYS[dist]) if extra else ""
        what += f" ({hint.removeprefix('; ')})" if hint else ""
        hint = f" (if merged from the default study, which a study file extends key by key, set {', '.join(extra)} to null)"
        raise ConfigError(
            f"{what}: a {dist} distribution takes {', '.join(sorted(DISTRIBUTION_KEYS[dist]))}"
            + (hint if extra else "")
        )
    for key in sorted(keys):
        v = spec[key]
        if not isinstance(v, int | float) or isinstance(v, bool) or not math.isfinite(v):
            raise ConfigError(f"{where}.{key} = {v!r} must be a finite number{unit}")


def did_you_mean(dist, allowed, cutoff: float = 0.75) -> str:
    """A hint for a distribution name (or a key) the study does not know: ``"; did you mean truncnormal ...?"``."""
    if not isinstance(dist, str):
        return ""
    key = dist.strip().lower()
    hint = DISTRIBUTION_HINTS.get(key)
    if hint is not None and hint.split()[0] in allowed:
        return f"; did you mean {hint}?"
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=cutoff)
    return f"; did you mean {close[0]}?" if close else ""


def check_angle_distribution(spec: Mapping, where: str) -> Distribution:
    """The distribution of a scene angle (degrees, inside 0..90), checked."""
    dist = spec.get("distribution")
    if dist not in ANGLE_DISTRIBUTIONS:
        raise ConfigError(
            f"{where}.distribution = {dist!r} is not one of {ANGLE_DISTRIBUTIONS} (angles in degrees)"
            + did_you_mean(dist, ANGLE_DISTRIBUTIONS)
        )
    check_keys(spec, dist, where, " (degrees)")
    for key in ("value", "lower", "upper"):
        if key in spec and not 0.0 < spec[key] < 90.0:
            raise ConfigError(f"{where}.{key} = {spec[key]!r} deg is outside the allowed range 0 < angle < 90 deg")
    if dist != "constant" and not spec["lower"] < spec["upper"]:
        raise ConfigError(f"{where}: lower = {spec['lower']!r} must be below upper = {spec['upper']!r}")
    if dist == "truncnormal" and spec["sd"] <= 0:
        raise ConfigError(f"{where}.sd = {spec['sd']!r} must be > 0")
    return Distribution.from_entry(spec)


def check_distribution(spec, where: str) -> Distribution:
    """The distribution of a parameter at ``where``, checked: a known name with its keys, ordered bounds,
    positive scales."""
    if not isinstance(spec, Mapping) or "distribution" not in spec:
        raise ConfigError(f"{where} must be a mapping with a 'distribution' ({', '.join(DISTRIBUTIONS)})")
    dist = spec["distribution"]
    if dist not in DISTRIBUTIONS:
        raise ConfigError(
            f"{where}.distribution = {dist!r} is not one of {DISTRIBUTIONS}" + did_you_mean(dist, DISTRIBUTIONS)
        )
    check_keys(spec, dist, where)
    if dist == "constant":
        return Distribution.from_entry(spec)
    if not spec["lower"] < spec["upper"]:
        raise ConfigError(f"{where}: lower = {spec['lower']!r} must be below upper = {spec['upper']!r}")
    if dist in ("loguniform", "lognormal") and spec["lower"] <= 0:
        raise ConfigError(f"{where}.lower = {spec['lower']!r} must be > 0 for a {dist} distribution")
    for key in ("sd", "sigma", "median"):
        if key in spec and spec[key] <= 0:
            raise ConfigError(f"{where}.{key} = {spec[key]!r} must be > 0")
    return Distribution.from_entry(spec)


def transform(spec: Mapping | Distribution, u: np.ndarray) -> np.ndarray:
    """Map unit-interval values ``u`` to an input's distribution (a record or a config entry) by its inverse CDF."""
    dist = spec if isinstance(spec, Distribution) else Distribution.from_entry(spec)
    if dist.constant or dist.name not in DISTRIBUTIONS:
        raise ConfigError(f"distribution {dist.name!r} cannot be sampled")
    return dist.ppf(u)
