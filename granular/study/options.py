"""A study option: its key, default, rule and meaning (:data:`granular.study.config.OPTIONS` lists them)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .errors import ConfigError

#: Study and scene names become directories of results/ and Snakemake wildcard values: letters,
#: digits, '_', '-' and '.', not starting with '.', so no name can escape results/ ('..', '/x')
#: or act as a pattern ('a|b').
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$"
NAME_RULE = "letters, digits, '_', '-' and '.' only, not starting with '.'"

#: Numbers, booleans and null as YAML 1.2 writes them. PyYAML and Snakemake read YAML 1.1, which
#: takes ``1e-10`` (no dot) for text, and ``--config`` hands nested values over as text; where the
#: config expects one of these and gets text, :func:`from_text` reads the text as YAML 1.2 would.
INTEGER_TEXT = r"^[-+]?[0-9]+$"
NUMBER_TEXT = r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$"
BOOLEAN_TEXT = {"true": True, "True": True, "TRUE": True, "false": False, "False": False, "FALSE": False}
NULL_TEXT = ("null", "Null", "NULL", "~")


@dataclass(frozen=True)
class Option:
    """One config key (dotted for sections: ``sobol.bootstrap``), its default, rule and meaning.

    ``kind``: ``integer``, ``number``, ``boolean``, ``choice``, ``name`` (a non-empty string without
    '/'), ``choices`` (a choice or a list of distinct choices) or ``levels`` (a non-empty list of
    numbers in [minimum, maximum]). Bounds are inclusive unless ``open_min``/``open_max``; a
    ``nullable`` option also takes null.
    """

    key: str
    default: object
    kind: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    open_min: bool = False
    open_max: bool = False
    choices: tuple = ()
    #: null is allowed too (it switches the option's feature off)
    nullable: bool = False

    def check(self, value) -> object:
        """``value`` if it obeys the rule (a list for ``choices``; a number, boolean or null written as
        text read as one, :func:`from_text`); ConfigError naming the key otherwise."""
        k = self.key
        v = value = from_text(k, value, self.kind, self.nullable)
        if v is None and self.nullable:
            return None
        if self.kind == "integer":
            if not isinstance(v, int) or isinstance(v, bool) or v < self.minimum:
                raise ConfigError(f"{k} = {v!r} must be an integer >= {self.minimum}")
        elif self.kind == "number":
            if not (_is_number(v) and math.isfinite(v) and self._inside(v)):
                raise ConfigError(f"{k} = {v!r} is outside the allowed range {self.range_text()}")
        elif self.kind == "boolean":
            if not isinstance(v, bool):
                raise ConfigError(f"{k} = {v!r} must be true or false")
        elif self.kind == "choice":
            if v not in self.choices:
                raise ConfigError(f"{k} = {v!r} is not one of {self.choices}")
        elif self.kind == "name":
            if not is_safe_name(v):
                raise ConfigError(f"{k} = {v!r} is not a valid name: {NAME_RULE}")
        elif self.kind == "choices":
            vs = [v] if isinstance(v, str) else v
            if not isinstance(vs, list) or not vs or len(set(vs)) != len(vs):
                raise ConfigError(f"{k} = {v!r} must be one of {self.choices} or a list of distinct ones")
            for w in vs:
                if w not in self.choices:
                    raise ConfigError(f"{k} = {w!r} is not one of {self.choices}")
            return list(vs)
        elif self.kind == "levels":
            lo, hi = self.minimum, self.maximum
            if not isinstance(v, list) or not v:
                raise ConfigError(f"{k} must be a non-empty list of numbers in [{lo:g}, {hi:g}]")
            value = [from_text(f"{k}[{i}]", q, "number") for i, q in enumerate(v)]
            for i, q in enumerate(value):
                if not _is_number(q) or not lo <= q <= hi:
                    raise ConfigError(f"{k}[{i}] = {q!r} is outside the allowed range {lo:g} <= q <= {hi:g}")
        return value

    def _inside(self, v) -> bool:
        lo_ok = self.minimum is None or (v > self.minimum if self.open_min else v >= self.minimum)
        hi_ok = self.maximum is None or (v < self.maximum if self.open_max else v <= self.maximum)
        return lo_ok and hi_ok

    def range_text(self) -> str:
        name = self.key.rsplit(".", 1)[-1]
        lo = "" if self.minimum is None else f"{self.minimum:g} {'<' if self.open_min else '<='} "
        hi = "" if self.maximum is None else f" {'<' if self.open_max else '<='} {self.maximum:g}"
        return f"{lo}{name}{hi}"


def is_safe_name(name) -> bool:
    """True for a study or scene name that stays inside results/ and is literal in a wildcard."""
    return isinstance(name, str) and re.fullmatch(NAME_PATTERN, name) is not None


def from_text(key: str, value, kind: str, nullable: bool = False):
    """``value``, or, if it is text where the config expects a ``kind`` (``integer``, ``number``,
    ``boolean``; ``nullable``: or null), what a YAML 1.2 reader takes the text for: ``'1e-10'`` ->
    1e-10, ``'2048'`` -> 2048, ``'true'`` -> True, ``'null'`` -> None. Other text is refused as text,
    naming ``key``; a value of any other kind is returned as it is (its rule judges it)."""
    if not isinstance(value, str) or kind not in ("integer", "number", "boolean"):
        return value
    text = value.strip()
    if nullable and text in NULL_TEXT:
        return None
    if kind == "boolean":
        if text in BOOLEAN_TEXT:
            return BOOLEAN_TEXT[text]
        raise ConfigError(f"{key} = {value!r} is text, not true or false")
    if re.fullmatch(INTEGER_TEXT, text):
        return int(text)
    if re.fullmatch(NUMBER_TEXT, text):
        return float(text)
    raise ConfigError(f"{key} = {value!r} is text, not a number")


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)
