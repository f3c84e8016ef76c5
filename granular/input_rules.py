"""Checks shared by the Python API and the study config: the regime rules of the scene kinds, and the
argument checks of :func:`granular.timescales` and :func:`granular.simulate`.

Regime rules, one function per rule. Each is pure and vectorised: it takes tangents of slopes and
material parameters (numbers or arrays that broadcast) and returns the boolean mask of the samples
that BREAK the rule (a 0-d array for numbers; ``bool(...)`` or ``.any()`` of it reads as a flag).

==========================  ==========================  =======================================
rule                        breaks it                   applies to
==========================  ==========================  =======================================
:func:`does_not_arrest`     tan phi1 > alpha            arrest scenes (the flow must stop)
:func:`no_flow_after`       tan phi1 <= alpha           from_rest and step scenes
:func:`no_flow_before`      tan phi0 <= alpha           step and arrest scenes
:func:`at_or_above_dense_limit`  tan phi >= k(e), Eq. 16  phi1 of every scene, phi0 of step/arrest
==========================  ==========================  =======================================

A step whose final slope has tan phi1 <= alpha arrests (:func:`no_flow_after`): the study config
refuses a box where it does and asks for ``kind: arrest``; :func:`granular.timescales` and
:func:`granular.simulate` refuse such a step where it meets its parameters (alpha is a parameter, so
``Scene.step`` alone cannot tell) and point to ``Scene.arrest``. A caller that drops invalid samples
(``refuse_broken_regime=False``, the study under ``invalid_samples: drop``) gets status 1, "arrests".
"""

from __future__ import annotations

import functools
import inspect
import numbers
from collections.abc import Callable, Iterable, Mapping

import numpy as np

from . import closures as cl


def does_not_arrest(tan_phi1, alpha) -> np.ndarray:
    """Rule of an arrest scene, tan phi1 <= alpha (the flow stops): True where tan phi1 > alpha."""
    return np.greater(tan_phi1, alpha)


def no_flow_after(tan_phi1, alpha) -> np.ndarray:
    """Rule of a flow after the step, tan phi1 > alpha (Eq. A4 gives H_inf > 0): True where tan phi1 <= alpha."""
    return np.less_equal(tan_phi1, alpha)


def no_flow_before(tan_phi0, alpha) -> np.ndarray:
    """Rule of a steady flow before the step, tan phi0 > alpha (H0 > 0): True where tan phi0 <= alpha."""
    return np.less_equal(tan_phi0, alpha)


def at_or_above_dense_limit(tan_phi, e) -> np.ndarray:
    """Rule of a dense flow, tan phi < k(e) of Eq. (16) (Eq. 14 holds): True where tan phi >= k(e).

    ``e`` is the coefficient of restitution; k falls with e, so a box of e is checked at its largest k
    only if the caller passes the whole range (e.g. a grid of e).
    """
    return np.greater_equal(tan_phi, cl.dense_limit_slope(np.asarray(e, dtype=float)))


def real_number(where: str, name: str, value, lo: float, hi: float, lo_inc: bool = True, hi_inc: bool = True) -> float:
    """``value`` as a float if it is a finite real number in the range, else TypeError or ValueError naming it.

    A bool, a string, None, a complex number or an array is a TypeError; NaN, inf or a value out of
    ``lo .. hi`` (inclusive ends as flagged; ``hi = inf`` means finite) a ValueError.
    """
    allowed = _range_text(name, lo, hi, lo_inc, hi_inc)
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise TypeError(f"{where}{name} = {value!r} must be a real number, allowed range {allowed}")
    x = float(value)
    ok = np.isfinite(x) and (x >= lo if lo_inc else x > lo) and (x <= hi if hi_inc else x < hi)
    if not ok:
        raise ValueError(f"{where}{name} = {value!r} is outside the allowed range {allowed}")
    return x


def integer(where: str, name: str, value, lo: int, hi: int) -> int:
    """``value`` as an int if it is an integer in ``lo .. hi``, else TypeError (not an integer, e.g. 16.0
    or True) or ValueError (out of range), naming it."""
    allowed = f"{lo} <= {name} <= {hi}"
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{where}{name} = {value!r} must be an integer, allowed range {allowed}")
    if not lo <= int(value) <= hi:
        raise ValueError(f"{where}{name} = {value!r} is outside the allowed range {allowed}")
    return int(value)


def output_times(where: str, times) -> np.ndarray:
    """``times`` as a float array if it is a non-empty 1-D array of finite, non-decreasing t >= 0."""
    allowed = "allowed range: a non-empty, non-decreasing 1-D array of finite t >= 0"
    arr = np.asarray(times) if not isinstance(times, str | bytes) else np.asarray(None)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{where}times = {times!r} must be numbers; {allowed}")
    arr = arr.astype(float)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{where}times = {times!r} has shape {arr.shape}; {allowed}")
    problems = (
        (~np.isfinite(arr), "is not finite"),
        (arr < 0, "is negative"),
        (np.r_[False, np.diff(arr) < 0], "is below the time before it"),
    )
    for bad, why in problems:
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{where}times[{j}] = {float(arr[j])!r} {why}; {allowed}")
    return arr


def keyword_options(**choices: Iterable[str]) -> Callable:
    """A decorator: the function's options (its keyword-only arguments) given by position are a
    TypeError that names them and the call to write instead.

    ``choices`` maps an option to its allowed values: a positional value among them is named as that
    option in the message (``fidelity='full'``).
    """

    def decorate(func: Callable) -> Callable:
        params = inspect.signature(func).parameters.values()
        positional = [p.name for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
        options = [p.name for p in params if p.kind is p.KEYWORD_ONLY]

        @functools.wraps(func)
        def checked(*args, **kwargs):
            if len(args) > len(positional):
                raise TypeError(_positional_options(func.__name__, positional, options, args, choices))
            return func(*args, **kwargs)

        return checked

    return decorate


def _positional_options(name: str, positional: list, options: list, args: tuple, choices: Mapping) -> str:
    """The message of a call that gives options by position."""
    extra = args[len(positional) :]
    named = []
    for value in extra:
        guess = [o for o, allowed in choices.items() if isinstance(value, str) and value in allowed]
        named.append(f"{guess[0]}={value!r}" if guess else f"<option>={value!r}")
    return (
        f"{name}: takes {' and '.join(positional)} by position and every option by keyword, got"
        f" {len(args)} positional arguments ({', '.join(repr(v) for v in extra)} after {positional[-1]});"
        f" write {name}({', '.join([*positional, *named])}); options: {', '.join(options)}"
    )


def _range_text(name, lo, hi, lo_inc, hi_inc) -> str:
    left = f"{lo:g} {'<=' if lo_inc else '<'} {name}"
    if np.isinf(hi):
        return f"{left} (finite)"
    return f"{left} {'<=' if hi_inc else '<'} {hi:g}"
