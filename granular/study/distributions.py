"""The distributions a study input may take: their keys, their checks, and their inverse CDFs.

Every distribution is bounded (``constant`` by its value): the study checks the model's validity
limits over the whole box before it samples (:mod:`granular.study.validity`).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping

import numpy as np

from .spec import ConfigError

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


def check_angle_distribution(spec: Mapping, where: str) -> str:
    """Check a scene angle given as a distribution (degrees, inside 0..90); returns its name."""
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
    return dist


def check_distribution(spec, where: str) -> dict[str, float]:
    """Check a parameter's distribution at ``where``: a known name with its keys, ordered bounds, positive
    scales. Returns the values the parameter takes at the box's ends (``lower``/``upper`` or ``value``)."""
    if not isinstance(spec, Mapping) or "distribution" not in spec:
        raise ConfigError(f"{where} must be a mapping with a 'distribution' ({', '.join(DISTRIBUTIONS)})")
    dist = spec["distribution"]
    if dist not in DISTRIBUTIONS:
        raise ConfigError(
            f"{where}.distribution = {dist!r} is not one of {DISTRIBUTIONS}" + did_you_mean(dist, DISTRIBUTIONS)
        )
    check_keys(spec, dist, where)
    if dist == "constant":
        return {"value": spec["value"]}
    if not spec["lower"] < spec["upper"]:
        raise ConfigError(f"{where}: lower = {spec['lower']!r} must be below upper = {spec['upper']!r}")
    if dist in ("loguniform", "lognormal") and spec["lower"] <= 0:
        raise ConfigError(f"{where}.lower = {spec['lower']!r} must be > 0 for a {dist} distribution")
    for key in ("sd", "sigma", "median"):
        if key in spec and spec[key] <= 0:
            raise ConfigError(f"{where}.{key} = {spec[key]!r} must be > 0")
    return {"lower": spec["lower"], "upper": spec["upper"]}


def transform(spec: Mapping, u: np.ndarray) -> np.ndarray:
    """Map unit-interval values ``u`` to a parameter's distribution by its inverse CDF."""
    dist = spec["distribution"]
    if dist == "uniform":
        return spec["lower"] + u * (spec["upper"] - spec["lower"])
    if dist == "loguniform":
        lo, hi = math.log10(spec["lower"]), math.log10(spec["upper"])
        return 10.0 ** (lo + u * (hi - lo))
    if dist == "truncnormal":
        from scipy import stats  # imported here: scipy.stats alone costs ~0.6 s of every job's start

        a = (spec["lower"] - spec["mean"]) / spec["sd"]
        b = (spec["upper"] - spec["mean"]) / spec["sd"]
        x = stats.truncnorm.ppf(u, a, b, loc=spec["mean"], scale=spec["sd"])
        return np.clip(x, spec["lower"], spec["upper"])
    if dist == "lognormal":
        from scipy import stats

        # ln x is a normal of mean ln(median) and sd sigma, truncated to [ln lower, ln upper]
        mu, sigma = math.log(spec["median"]), spec["sigma"]
        a = (math.log(spec["lower"]) - mu) / sigma
        b = (math.log(spec["upper"]) - mu) / sigma
        x = np.exp(stats.truncnorm.ppf(u, a, b, loc=mu, scale=sigma))
        return np.clip(x, spec["lower"], spec["upper"])
    raise ConfigError(f"distribution {dist!r} cannot be sampled")
