"""The reduced model over an ensemble: Eq. (33) on the slow manifold mu_b = alpha, by quadrature.

:func:`evaluate` runs the compiled kernel of :mod:`granular._reduced` on flat inputs
(:func:`granular.flat_ensemble.flatten`) and names its columns.
"""

from __future__ import annotations

import numpy as np

from . import _reduced, kernels

DEFAULT_QUADRATURE_NODES = 16  # round-off in t_flow and t_arrest already at 12 (tests)

#: What :func:`evaluate` returns, in the kernel's column order.
OUTPUTS = ("q0", "H0", "q_inf", "H_inf", "H_start", "tau_lin", "t_flow", "t_arrest", "converged")


def evaluate(a: dict[str, np.ndarray], nodes: int = DEFAULT_QUADRATURE_NODES) -> dict[str, np.ndarray]:
    """The reduced model on every sample of flat inputs ``a``, with ``nodes`` Gauss-Legendre nodes.

    Returns q0 (Eq. 24), H0, q_inf, H_inf (Eq. A4), ``H_start`` (the manifold depth at q0, where the
    bed jumps at t = 0+), tau_lin, t_flow, t_arrest (NaN unless the flow arrests) and ``converged``
    (bool: the manifold depths' Newton iterations converged).
    """
    kernels.announce("reduced")
    x, w = _reduced.gauss_legendre(nodes)
    out = np.empty((a["e"].size, len(OUTPUTS)))
    _reduced.reduced_kernel(
        a["tan0"],
        a["cos0"],
        a["tan1"],
        a["cos1"],
        a["alpha"],
        a["mu_w"],
        a["W"],
        a["nu"],
        a["e"],
        a["c_hat"],
        x,
        w,
        out,
    )
    res = {name: out[:, k] for k, name in enumerate(OUTPUTS)}
    res["converged"] = res["converged"] > 0.5
    return res
