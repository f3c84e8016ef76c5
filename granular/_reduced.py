"""Reduced model, Eq. (33) on the slow manifold mu_b = alpha, compiled over the ensemble.

On the manifold q = Q(H) (Eq. 14 at mu_b = alpha) and dq/dt = F(H) = nu cos(phi1) m H (H_inf - H)
with m = mu_w / W, so the time to go from depth H_a to H_b is the quadrature

    t = int_{H_a}^{H_b} Q'(H) / F(H) dH = int g(H) / (H_inf - H) dH,  g = Q' / (nu cos phi1 m H).

For a flowing final state the log singularity at H_inf is integrated exactly,
t = g(H_inf) log[(H_inf - H_a)/(H_inf - H_b)] + int (g(H) - g(H_inf))/(H_inf - H) dH, and
g(H_inf) is the linearised relaxation time tau_lin. The remaining integral is smooth in
s = sqrt(H) (Q ~ H^(5/2) near H = 0), so Gauss-Legendre in s converges fast even from rest.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._jitable import closures as cl  # the relations, registered with numba before the kernels

EULER = math.e
NEWTON_MAXITER = 200


@njit(cache=True)
def manifold_depth(H_ref, q_ref, r, C, alpha, m):
    """x such that Q(H_ref + x) - q_ref = r on the manifold (q_ref = Q(H_ref)); Q of closures.manifold_flux.

    Solving for the offset from a reference depth keeps small steps free of cancellation.
    Safeguarded Newton; returns (x, converged).
    """
    if r == 0.0:
        return 0.0, True
    lo = -H_ref
    # Grow an upper bracket; Q is increasing in H.
    hi = max(H_ref, 1.0)
    while cl.manifold_flux(H_ref + hi, C, alpha, m) - q_ref < r:
        hi *= 2.0
        if hi > 1e300:
            return math.nan, False
    slope = cl.manifold_flux_slope(H_ref, C, alpha, m)
    x = r / slope if slope > 0.0 else 0.5 * (lo + hi)
    if not (lo < x < hi):
        x = 0.5 * (lo + hi)
    for _ in range(NEWTON_MAXITER):
        H = H_ref + x
        f = cl.manifold_flux(H, C, alpha, m) - q_ref - r
        if f > 0.0:
            hi = x
        else:
            lo = x
        d = cl.manifold_flux_slope(H, C, alpha, m)
        x_new = x - f / d if d > 0.0 else 0.5 * (lo + hi)
        if not (lo < x_new < hi):
            x_new = 0.5 * (lo + hi)
        # quadratic convergence: once a correction is below 1e-9 of the depth, the next one would be
        # below round-off, so stop here rather than pay for it
        size = max(abs(H_ref), abs(H_ref + x_new))
        if abs(x_new - x) <= 1e-9 * size or hi - lo <= 4e-16 * size:
            return x_new, True
        x = x_new
    return x, False


@njit(cache=True)
def manifold_time(H_a, dHa, H_b, dHb, Hv, tau, nodes, weights, C, alpha, m, rate):
    """Time along the manifold from depth H_a to H_b, with Hv the (virtual) steady depth at phi1.

    dt = g(H) dH / (Hv - H) with g = Q'(H) / (rate H), rate = nu cos(phi1) mu_w / W.
    dHa = Hv - H_a and dHb = Hv - H_b are passed separately so that small steps keep their
    digits. For Hv > 0 the log singularity is split off with tau = g(Hv); for Hv <= 0 (arrest)
    the integrand is regular and tau is ignored. Gauss-Legendre in s = sqrt(H).
    """
    s_a = math.sqrt(H_a)
    s_b = math.sqrt(H_b)
    half = 0.5 * (s_b - s_a)
    total = 0.0
    split = Hv > 0.0
    for k in range(nodes.size):
        s = s_a + half * (1.0 + nodes[k])
        H = s * s
        # Hv - H = (Hv - H_a) - (s - s_a)(s + s_a) keeps its digits near Hv.
        dist = dHa - (s - s_a) * (s + s_a)
        g = cl.manifold_flux_slope(H, C, alpha, m) / (rate * H)
        if split:
            g -= tau
        total += weights[k] * g / dist * 2.0 * s
    total *= half
    if split:
        total += tau * math.log(dHa / dHb)
    return total


@njit(cache=True)
def arrest_time(H_s, Hv, nodes, weights, C, alpha, m, rate):
    """Time along the manifold from depth H_s down to zero when the flow arrests (Hv <= 0).

    In s = sqrt(H) the integrand turns over at s ~ sqrt(-Hv), which sits close to the end point
    s = 0 when tan phi1 is just below alpha; panels halving towards 0 resolve it.
    """
    s_hi = math.sqrt(H_s)
    s_min = 0.05 * math.sqrt(-Hv)
    total = 0.0
    for _ in range(80):
        if s_hi <= s_min:
            break
        s_lo = 0.5 * s_hi
        H_hi, H_lo = s_hi * s_hi, s_lo * s_lo
        total += manifold_time(H_hi, Hv - H_hi, H_lo, Hv - H_lo, Hv, 0.0, nodes, weights, C, alpha, m, rate)
        s_hi = s_lo
    H_hi = s_hi * s_hi
    return total + manifold_time(H_hi, Hv - H_hi, 0.0, Hv, Hv, 0.0, nodes, weights, C, alpha, m, rate)


@njit(cache=True)
def reduced_kernel(tan0, cos0, tan1, cos1, alpha, mu_w, W, nu, e, c_hat, nodes, weights, out):
    """Evaluate the reduced model for every sample.

    out columns: 0 q0, 1 H0, 2 q_inf, 3 H_inf, 4 H_start (manifold depth at q0, phi1),
    5 tau_lin, 6 t_flow, 7 t_arrest, 8 converged (1.0/0.0).
    """
    for i in range(tan0.size):
        a = alpha[i]
        m = mu_w[i] / W[i]
        rate = nu[i] * cos1[i] * m
        H0 = cl.steady_depth(tan0[i], a, mu_w[i], W[i])
        q0 = 0.0
        if H0 > 0.0:
            q0 = cl.initial_flux(tan0[i], cos0[i], a, mu_w[i], W[i], nu[i], e[i], c_hat[i])
        else:
            H0 = 0.0
        C = cl.manifold_flux_coefficient(cos1[i], nu[i], e[i], c_hat[i])
        Hv = cl.steady_depth(tan1[i], a, mu_w[i], W[i])
        if Hv > 0.0:
            H_ref = Hv
            q_ref = cl.manifold_flux(Hv, C, a, m)
            tau = cl.manifold_flux_slope(Hv, C, a, m) / (rate * Hv)
        else:
            H_ref = 0.0
            q_ref = 0.0
            tau = math.nan
        dq = q0 - q_ref
        if q0 > 0.0:
            xs, c1 = manifold_depth(H_ref, q_ref, dq, C, a, m)
        else:
            xs, c1 = -H_ref, True  # from rest: exactly H = 0
        xt, c2 = manifold_depth(H_ref, q_ref, dq / EULER, C, a, m)
        H_s = H_ref + xs
        H_t = H_ref + xt
        if Hv > 0.0:
            dHs, dHt = -xs, -xt
        else:
            dHs, dHt = Hv - H_s, Hv - H_t
        t_flow = manifold_time(H_s, dHs, H_t, dHt, Hv, tau, nodes, weights, C, a, m, rate)
        t_arrest = math.nan
        if Hv <= 0.0:
            t_arrest = arrest_time(H_s, Hv, nodes, weights, C, a, m, rate)
        out[i, 0] = q0
        out[i, 1] = H0
        out[i, 2] = q_ref
        out[i, 3] = H_ref
        out[i, 4] = H_s
        out[i, 5] = tau
        out[i, 6] = t_flow
        out[i, 7] = t_arrest
        out[i, 8] = 1.0 if (c1 and c2) else 0.0


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1]."""
    return np.polynomial.legendre.leggauss(int(n))
