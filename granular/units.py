"""Units of the model's quantities as CF-1.10 metadata.

Every quantity of the model is nondimensional: lengths in grain diameters d, times in (d/g)^½,
fluxes in d (g d)^½, stresses in ρ_s g d. UDUNITS, and so every CF tool, reads ``d`` as *day* and
cannot parse ``(d/g)^(1/2)``, so a variable's ``units`` is ``"1"`` and the scale it is measured in is
a separate ``scale`` attribute (text for a reader, not for a units parser). Use
``{"long_name": ..., **units.TIME}``.
"""

from __future__ import annotations

from collections.abc import Mapping

TIME_SCALE = "(d/g)^(1/2)"
LENGTH_SCALE = "d"
FLUX_SCALE = "d (g d)^(1/2)"
STRESS_SCALE = "rho_s g d"
#: What the scales mean, for the files' global attributes.
SCALES_TEXT = (
    "nondimensional (units '1'); the scale attribute names the unit of measure: lengths in grain diameters d,"
    " times in (d/g)^(1/2), fluxes in d (g d)^(1/2), stresses in rho_s g d (g gravity, rho_s grain density)"
)


def scaled(scale: str) -> dict[str, str]:
    """CF attributes of a quantity measured in ``scale``: ``units: "1"`` and the scale as text."""
    return {"units": "1", "scale": scale}


TIME = scaled(TIME_SCALE)
LENGTH = scaled(LENGTH_SCALE)
FLUX = scaled(FLUX_SCALE)
STRESS = scaled(STRESS_SCALE)
#: The scales of the parameters that carry one (the others are pure numbers), and their units attributes.
PARAMETER_SCALE = {"S": STRESS_SCALE, "W": LENGTH_SCALE}
PARAMETER = {name: scaled(scale) for name, scale in PARAMETER_SCALE.items()}

#: Units UDUNITS parses as they are (CPU seconds, angles in degrees, pure numbers).
UDUNITS = ("1", "s", "degree")


def is_unit_expression(scale: str) -> bool:
    """True for a scale written as units (``(d/g)^(1/2)``, ``rho_s g d``); False for a description
    (``that of each output (see ensemble.nc)``)."""
    return set(scale.replace("rho_s", "")) <= set("dg()^/0123456789+-. ")


def named_scale(attrs: Mapping) -> dict:
    """``attrs`` with a ``long_name`` that names the ``scale`` (if it has both and the scale is a unit
    expression), where a plot's axis label and ``ncdump -h`` show it: ``flux relaxation time, in units of
    (d/g)^(1/2)`` (xarray labels an axis with it and ``[1]``, the CF units). A scale described in words
    (``that of each output (see ensemble.nc)``) stays in the ``scale`` attribute alone. Idempotent.
    (Not ``t_flow / (d/g)^(1/2)``: many long_names end in a formula, ``H_inf - H0 / d`` would misread.)"""
    scale, name = attrs.get("scale"), attrs.get("long_name")
    if not isinstance(scale, str) or not isinstance(name, str) or not is_unit_expression(scale):
        return dict(attrs)
    suffix = f", in units of {scale}"
    said = name.endswith(suffix) or f" in {scale}" in name  # "grain shear modulus in rho_s g d" says it already
    return {**attrs, "long_name": name if said else name + suffix}


def name_scales(ds):
    """``named_scale`` on every variable and coordinate of an xarray Dataset, in place; returns it."""
    for var in ds.variables.values():
        var.attrs = named_scale(var.attrs)
    return ds


def cf(unit_or_scale: str) -> dict[str, str]:
    """CF attributes for a unit of this package: UDUNITS units as they are, a model scale as ``scaled``."""
    return {"units": unit_or_scale} if unit_or_scale in UDUNITS else scaled(unit_or_scale)
