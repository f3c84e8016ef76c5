"""The paper's notation for the study's code names, as matplotlib mathtext, and the plain-text powers the
figures' tick labels use.

One mapping, :data:`SYMBOLS`, from the names in the files (``c_hat``, ``phi1``, ``t_e_over_t_flow``) to
what the paper prints (ĉ, φ₁, t_e/t_flow); :func:`label` builds ratios, differences and transformed
outputs from it, so that every figure names the inputs and outputs in the same way.
"""

from __future__ import annotations

import re

import numpy as np

#: Code names -> the paper's symbols (matplotlib mathtext). Outputs named ``a_over_b``, ``a_minus_b``
#: and ``log10_a`` are built from these by :func:`label`.
SYMBOLS = {
    "c_hat": r"$\hat c$",
    "xi": r"$\xi$",
    "S": r"$S$",
    "Z": r"$Z$",
    "e": r"$e$",
    "alpha": r"$\alpha$",
    "nu": r"$\nu$",
    "mu_w": r"$\mu_w$",
    "W": r"$W$",
    "psi": r"$\psi$",
    "phi0": r"$\phi_0$",
    "phi1": r"$\phi_1$",
    "dummy": "dummy",
    "t_e": r"$t_e$",
    "t_d": r"$t_d$",
    "t_flow": r"$t_\mathrm{flow}$",
    "t_flow_reduced": r"$t_\mathrm{flow}^\mathrm{reduced}$",
    "tau_lin": r"$\tau_\mathrm{lin}$",
    "t_arrest": r"$t_\mathrm{arrest}$",
    "t_bed": r"$t_\mathrm{bed}$",
    # the outputs sobol.outputs can add
    "q0": r"$q_0$",
    "H0": r"$H_0$",
    "q_inf": r"$q_\infty$",
    "H_inf": r"$H_\infty$",
    "eroded_depth": r"$H_\infty - H_0$",
    "deposit": r"$H_0 - H_\infty$",
}
#: Units and scales as the files write them -> as the axes print them.
UNITS = {"degree": "°", "rho_s g d": r"$\rho_s\,g\,d$", "(d/g)^(1/2)": r"$(d/g)^{1/2}$", "d": r"$d$"}


def _math(name: str) -> str:
    """The symbol of ``name`` without its ``$`` delimiters (a plain name as roman text)."""
    sym = label(name)
    return sym[1:-1] if sym.startswith("$") else r"\mathrm{" + sym.replace("_", r"\_") + "}"


def label(name: str) -> str:
    """The paper's symbol for a code name: ``t_e_over_t_flow`` -> ``$t_e/t_\\mathrm{flow}$``."""
    if name in SYMBOLS:
        return SYMBOLS[name]
    if name.startswith("log10_"):
        return rf"$\log_{{10}}\,({_math(name[6:])})$"
    for sep, op in (("_over_", "/"), ("_minus_", " - ")):
        if sep in name:
            a, b = name.split(sep, 1)
            return f"${_math(a)}{op}{_math(b)}$"
    return name


def axis_label(name: str, attrs=None) -> str:
    """``label(name)`` with the unit from a variable's attributes (its ``scale``, else ``units``)."""
    attrs = attrs or {}
    unit = attrs.get("scale") or attrs.get("units", "1")
    return label(name) if unit == "1" else f"{label(name)} [{UNITS.get(unit, unit)}]"


def scene_text(scene: str) -> str:
    """``step 28 -> 22..27.5 deg (deposition)`` -> ``step 28° → 22–27.5° (deposition)``."""
    s = re.sub(r"(\d)\.\.(\d)", "\\1–\\2", scene)
    s = re.sub(r"(\d)(?= ->)", "\\1°", s)
    return s.replace(" deg", "°").replace("->", "→").replace("_", " ")


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def power(base: int, exponent: int) -> str:
    """``10⁻⁴`` in Unicode: tick labels as plain text, since each distinct mathtext label costs a parse
    (~10 ms) in every job's fresh process."""
    return f"{base}{str(exponent).translate(_SUPERSCRIPT)}"


def sci(value: float, _pos=None) -> str:
    """A log axis's tick label: ``10⁻⁴`` on a decade, ``2×10⁻⁴`` between."""
    if value <= 0:
        return ""
    exp = int(np.floor(np.log10(value) + 1e-9))
    mant = value / 10.0**exp
    return power(10, exp) if abs(mant - 1) < 1e-6 else f"{mant:.0f}×{power(10, exp)}"
