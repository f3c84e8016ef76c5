"""CF metadata written once: tables of variable name -> long_name, units (with the scale) and definition.

As pvlib's iotools keep a module-level ``VARIABLE_MAP`` instead of attribute dicts written inline
in every function, each module that writes variables keeps one table of :class:`Variable`, and its
dataset builders ask :func:`attrs` (or :func:`var`) for a variable's attributes by name. This module
holds the model's own table (:data:`VARIABLES`, what :func:`granular.timescales` returns) and the
definitions of the time scales (:data:`DEFINITIONS`); :mod:`granular.paper.curves` and
:mod:`granular.study.attrs` hold the tables of the files they write.

A variable's ``units`` is a UDUNITS unit (``"1"``, ``"s"``, ``"degree"``) or one of the model's scales
(:mod:`granular.units`: written as ``units: "1"`` with the scale in its own ``scale`` attribute),
or None for a variable with no units (a label coordinate, a flag variable of the model). The
attributes come in the order long_name, units, scale, definition, comment, then any others the caller adds.

A ``long_name`` names the quantity (and :func:`attrs` adds its scale), nothing else, in at most 70
characters with the scale: what its values mean beyond that (a mask, the meaning of a code, a rule)
goes into ``comment``, what it is computed from into ``definition``, a parameter's allowed range into
``valid_min``/``valid_max`` and ``allowed_range`` (tests/conftest.py ``long_name_problems`` says what a
long_name must not hold).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from . import units

#: What the model's time scales mean (also written into each variable's ``definition`` attribute).
DEFINITIONS = {
    "t_e": "Eq. (28): time for the bed pressure wave alone to carry H from its phi0 to its phi1 steady value",
    "t_d": "Eq. (32): time for the flow pressure wave alone to carry H from its phi0 to its phi1 steady value"
    " (A_d of Eq. 30 with G_b at mu_b = alpha)",
    "tau_lin": "linearised relaxation time of Eq. (33) at the final state: Q'(H_inf) W / (nu cos phi1 mu_w H_inf)",
    "t_flow": "flux relaxation time: first t with |q(t) - q_inf| <= |q0 - q_inf| / exp(1) (Euler's number)",
    "t_bed": "first time at which the bed reaches mu_b = alpha (full model)",
    "t_arrest": "time at which the flow depth reaches zero when tan phi1 <= alpha",
}


@dataclass(frozen=True)
class Variable:
    """The CF metadata of one variable.

    ``long_name`` may hold ``{fields}`` that :func:`attrs` fills (``fill``), and so may ``definition``
    and ``comment``;
    ``units`` is a UDUNITS unit, a model scale (:func:`granular.units.cf`) or None; ``definition``
    (how the quantity is computed) and ``comment`` (what its values mean: masks, codes, rules) are
    optional text.
    """

    long_name: str
    units: str | None = "1"
    definition: str | None = None
    comment: str | None = None

    def attrs(self, fill: Mapping | None = None, **extra) -> dict:
        """The attributes: long_name (naming the scale: :func:`granular.units.named_scale`), units (and
        scale), definition, comment, then ``extra`` (which may override them)."""
        out = {"long_name": self.long_name.format(**fill) if fill else self.long_name}
        if self.units is not None:
            out.update(units.cf(self.units))
        if self.definition is not None:
            out["definition"] = self.definition.format(**fill) if fill else self.definition
        if self.comment is not None:
            out["comment"] = self.comment.format(**fill) if fill else self.comment
        out.update(extra)
        return units.named_scale(out)


def defined(name: str, long_name: str, unit: str | None = "1") -> Variable:
    """A :class:`Variable` with the definition of the time scale ``name`` (:data:`DEFINITIONS`), if it has one."""
    return Variable(long_name, unit, DEFINITIONS.get(name))


_T, _L, _Q = units.TIME_SCALE, units.LENGTH_SCALE, units.FLUX_SCALE

#: The variables of :func:`granular.timescales` (an ensemble of one scene at one fidelity).
VARIABLES = {
    "q0": Variable("flux before the step", _Q, "Eq. (24) at phi0"),
    "H0": Variable("flow depth before the step", _L, "h - b at t = 0"),
    "q_inf": Variable("final steady flux at phi1", _Q),
    "H_inf": Variable("final steady flow depth at phi1", _L, "Eq. (A4)"),
    "eroded_depth": Variable("depth of bed eroded by the end", _L, "H_inf - H0"),
    "deposit": Variable("thickness deposited on the bed by the end", _L, "H0 - H_inf", "all of H0 on arrest"),
    "t_e": defined("t_e", "erosion time scale", _T),
    "t_d": defined("t_d", "deposition time scale", _T),
    "A_e": Variable("erosion coefficient A_e", "(g d)^(1/2) d^(-1/6)", "Eq. (26), derived from Eq. (19)"),
    "A_d": Variable("deposition coefficient A_d", "(g d)^(1/2) d^(-1/2)", "Eq. (30) at mu_b = alpha"),
    "tau_lin": defined("tau_lin", "linearised relaxation time", _T),
    "t_flow": defined("t_flow", "flux relaxation time", _T),
    "t_bed": defined("t_bed", "time for the bed to first reach mu_b = alpha", _T),
    "t_arrest": defined("t_arrest", "arrest time", _T),
    "n_steps": Variable("integrator steps of the full model"),
    "n_switch": Variable("mode changes of the full model", comment="a change: the sliding surface reached or left"),
    "n_eval_erosion": Variable("right-hand-side evaluations in the erosion mode"),
    "n_eval_deposition": Variable("right-hand-side evaluations in the deposition mode"),
    "n_eval_sliding": Variable("right-hand-side evaluations on the sliding surface"),
    "status": Variable("validity status of the sample", None),
    "valid": Variable("sample lies inside the model", None),
}


def attrs(name: str, table: Mapping[str, Variable] = VARIABLES, *, fill: Mapping | None = None, **extra) -> dict:
    """The CF attributes of variable ``name`` of ``table`` (:meth:`Variable.attrs`); KeyError names the table's keys."""
    try:
        entry = table[name]
    except KeyError:
        raise KeyError(f"no CF metadata for variable {name!r}; the table has {', '.join(table)}") from None
    return entry.attrs(fill, **extra)


def var(name: str, dims, values, table: Mapping[str, Variable] = VARIABLES, *, fill=None, **extra) -> tuple:
    """``(dims, values, attrs)`` of variable ``name``, for an ``xarray.Dataset``'s data_vars or coords."""
    return (dims, values, attrs(name, table, fill=fill, **extra))
