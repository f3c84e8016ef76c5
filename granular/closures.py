"""The physical relations of Jenkins & Berzi (2016), one function each.

Every function here is a plain expression of its arguments: it works on floats and on numpy
arrays (broadcasting), and the same source is compiled into the integrators (``granular._reduced``,
``granular._full``): each is marked :func:`relation`, and ``granular._jitable`` registers them with
numba's ``register_jitable`` before the integrators compile (so this module imports without numba;
numba code of your own can call them once the model is loaded, e.g. after ``granular.timescales``).
One formula, one place. Keep them branch-free and free of keyword-only arguments for that reason.

Units (the paper's): lengths in grain diameters d, velocities in (g d)^1/2, times in (d/g)^1/2,
stresses in rho_s g d (so the grain density rho_s is 1). Angles are radians here; the public
scene boundary takes degrees.

Symbols: e restitution, alpha yield stress ratio, nu volume fraction, mu_w sidewall friction,
W sidewall spacing, Z coordination number, S grain shear modulus, psi Poisson's ratio,
c_hat the material coefficient of Eq. (15) (printed as delta in Eq. 21), xi contact stiffness
(0 perfect slip, 1 perfect stick), H = h - b flow depth, q particle flux.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Every relation of this module, in the order defined: what ``granular._jitable`` registers with numba.
RELATIONS: list[Callable] = []


def relation(fn: Callable) -> Callable:
    """Mark ``fn`` as a relation the integrators call (:data:`RELATIONS`); ``fn`` itself is returned."""
    RELATIONS.append(fn)
    return fn


SQRT_PI = np.sqrt(np.pi)
# Eq. (10) constants: G = 0.63 nu / (0.60 - nu).
G_COEFF = 0.63
NU_SINGULAR = 0.60


# --------------------------------------------------------------------------- kinetic theory


@relation
def collisional_coefficient(e):
    """J of Eq. (16) (dimensionless).

    J = (1 + e)/2 + (pi/4)(3e - 1)(1 + e)^2 / [24 - (1 - e)(11 - e)].
    """
    return (1.0 + e) / 2.0 + (np.pi / 4.0) * (3.0 * e - 1.0) * (1.0 + e) ** 2 / (24.0 - (1.0 - e) * (11.0 - e))


@relation
def dense_limit_slope(e):
    """k of Eq. (16): the largest tan(phi) for which Eq. (14) holds (dimensionless).

    k = [24 J (1 - e) / (5 pi (1 + e))]^(1/2); k(0.6) = 0.58 in the paper.
    """
    return np.sqrt(24.0 * collisional_coefficient(e) * (1.0 - e) / (5.0 * np.pi * (1.0 + e)))


@relation
def radial_distribution_of_volume_fraction(nu):
    """G of Eq. (10), the dense-flow radial distribution function at volume fraction nu.

    G = 0.63 nu / (0.60 - nu), dimensionless, for 0 < nu < 0.60.
    """
    return G_COEFF * nu / (NU_SINGULAR - nu)


@relation
def radial_distribution_coefficient(e, c_hat):
    """The constant K of Eq. (A7) such that G = K / (s/p)^9 (dimensionless).

    K = [192 J^2 (1 - e) / (25 c_hat pi^(3/2) (1 + e)^2)]^3.
    """
    J = collisional_coefficient(e)
    return (192.0 * J**2 * (1.0 - e) / (25.0 * c_hat * np.pi**1.5 * (1.0 + e) ** 2)) ** 3


@relation
def radial_distribution_of_stress_ratio(stress_ratio, e, c_hat):
    """G of Eq. (A7) (and G_b of Eq. (21) when stress_ratio = mu_b), dimensionless.

    G = [192 J^2 (1 - e) / (25 c_hat pi^(3/2) (1 + e)^2) / (s/p)^3]^3.
    Eq. (21) prints delta where Eq. (A7) has c_hat; they are the same coefficient.
    """
    return radial_distribution_coefficient(e, c_hat) / stress_ratio**9


@relation
def depth_averaged_radial_distribution(H, alpha, mu_w, W, e, c_hat):
    """G-tilde of Eq. (15): G of Eq. (A7) at the depth-averaged stress ratio alpha + mu_w H/(2W).

    Dimensionless; H in d. This is why Eq. (15) reads 8 / [2 alpha + mu_w H / W]^3.
    """
    return radial_distribution_of_stress_ratio(alpha + mu_w * H / (2.0 * W), e, c_hat)


# --------------------------------------------------------------------------- flow rheology


@relation
def manifold_flux_coefficient(cos_phi, nu, e, c_hat):
    """C such that Eq. (14) reads mu_b = q / (C H^(5/2) (alpha + mu_w H/(2W))^(9/2)) - 2 mu_w H/(7W).

    C = nu (pi cos(phi) (1 + e))^(1/2) / (2^(3/2) J K^(1/2)) with K of Eq. (A7); units of
    (g d)^1/2 d^-3/2 so that q is a flux per unit width (d (g d)^1/2).
    """
    J = collisional_coefficient(e)
    K = radial_distribution_coefficient(e, c_hat)
    return nu * np.sqrt(np.pi * cos_phi * (1.0 + e)) / (2.0**1.5 * J * np.sqrt(K))


@relation
def basal_stress_ratio(q, H, cos_phi, alpha, mu_w, W, nu, e, c_hat):
    """mu_b of Eq. (14), the ratio s_b / p_b^F at the base of the flow (dimensionless).

    mu_b = 2^(3/2) G~^(1/2) J q / ((pi cos phi)^(1/2) (1 + e)^(1/2) nu H^(5/2)) - (2/7) mu_w H / W,
    with G~ of Eq. (15). q in d (g d)^1/2, H in d.
    """
    Gt = depth_averaged_radial_distribution(H, alpha, mu_w, W, e, c_hat)
    J = collisional_coefficient(e)
    return (
        2.0**1.5 * np.sqrt(Gt) * J * q / (np.sqrt(np.pi * cos_phi * (1.0 + e)) * nu * H**2.5) - 2.0 / 7.0 * mu_w * H / W
    )


@relation
def flux_at_stress_ratio(H, mu_b, cos_phi, alpha, mu_w, W, nu, e, c_hat):
    """Eq. (14) solved for q at given mu_b and depth H: the flux q (d (g d)^1/2).

    q = (mu_b + (2/7) mu_w H / W) nu H^(5/2) (pi cos phi (1 + e))^(1/2) / (2^(3/2) J G~^(1/2)).
    At mu_b = alpha this is the slow manifold of Eq. (33).
    """
    Gt = depth_averaged_radial_distribution(H, alpha, mu_w, W, e, c_hat)
    J = collisional_coefficient(e)
    return (
        (mu_b + 2.0 / 7.0 * mu_w * H / W)
        * nu
        * H**2.5
        * np.sqrt(np.pi * cos_phi * (1.0 + e))
        / (2.0**1.5 * J * np.sqrt(Gt))
    )


@relation
def manifold_flux(H, C, alpha, m):
    """Q(H): Eq. (14) solved for q at mu_b = alpha, written with C = manifold_flux_coefficient (d (g d)^1/2).

    Q = C (alpha + 2 m H / 7) H^(5/2) (alpha + m H / 2)^(9/2) with m = mu_w / W: the slow manifold
    of Eq. (33). Same relation as flux_at_stress_ratio(H, alpha, ...), with the per-sample constant
    C hoisted out (powers by sqrt, as this is the integrators' innermost expression).
    """
    a2 = alpha + 0.5 * m * H
    return C * (alpha + 2.0 / 7.0 * m * H) * H * H * np.sqrt(H) * a2**4 * np.sqrt(a2)


@relation
def manifold_flux_slope(H, C, alpha, m):
    """dQ/dH along the slow manifold mu_b = alpha, in (g d)^1/2 (see manifold_flux).

    dQ/dH = C H^(3/2) (alpha + mH/2)^(7/2) [(2m/7) H a2 + (5/2) a1 a2 + (9m/4) H a1] with
    a1 = alpha + 2mH/7, a2 = alpha + mH/2; finite (zero) at H = 0.
    """
    a1 = alpha + 2.0 / 7.0 * m * H
    a2 = alpha + 0.5 * m * H
    return C * H * np.sqrt(H) * a2**3 * np.sqrt(a2) * ((2.0 / 7.0 * m * H) * a2 + 2.5 * a1 * a2 + 2.25 * m * H * a1)


@relation
def steady_depth(tan_phi, alpha, mu_w, W):
    """Steady, uniform flow depth H = W (tan phi - alpha) / mu_w (d), from Eq. (A4) with s/p = alpha at the bed."""
    return W * (tan_phi - alpha) / mu_w


@relation
def initial_flux(tan_phi0, cos_phi0, alpha, mu_w, W, nu, e, c_hat):
    """q0 of Eq. (24): the steady flux at slope phi0 before the step (d (g d)^1/2).

    q0 = (2 nu / 7) [pi cos phi0 (1 + e) / (8 J^2 G~)]^(1/2) (tan phi0 + 5 alpha / 2)
         (W (tan phi0 - alpha) / mu_w)^(5/2), with G~ of Eq. (15) at H0 = W (tan phi0 - alpha) / mu_w.
    """
    H0 = W * (tan_phi0 - alpha) / mu_w
    Gt = depth_averaged_radial_distribution(H0, alpha, mu_w, W, e, c_hat)
    J = collisional_coefficient(e)
    return (
        2.0 * nu / 7.0 * np.sqrt(np.pi * cos_phi0 * (1.0 + e) / (8.0 * J**2 * Gt)) * (tan_phi0 + 2.5 * alpha) * H0**2.5
    )


@relation
def momentum_source(H, tan_phi, cos_phi, friction, mu_w, W, nu):
    """dq/dt of Eq. (23) with s_b = friction * nu H cos phi ((g d)^1/2 per (d/g)^1/2 times d).

    dq/dt = nu H cos phi [tan phi - friction - mu_w H / W]. With friction = alpha this is the
    erosion branch (s_b = alpha p_b^B, p_b^B hydrostatic) and Eq. (33); with friction = mu_b
    it is the deposition branch (p_b^F hydrostatic).
    """
    return nu * H * cos_phi * (tan_phi - friction - mu_w * H / W)


@relation
def momentum_source_about_steady(H, dH_steady, cos_phi, friction_excess, mu_w, W, nu):
    """Eq. (23) as momentum_source, written about the steady depth H_v = W (tan phi - alpha) / mu_w.

    With tan phi - alpha = (mu_w / W) H_v (Eq. A4), dq/dt = nu H cos phi [-(mu_w/W) dH_steady
    - friction_excess], where dH_steady = H - H_v and friction_excess = friction - alpha. Same
    relation; no cancellation when H is close to H_v.
    """
    return nu * H * cos_phi * (-(mu_w / W) * dH_steady - friction_excess)


# --------------------------------------------------------------------------- bed (erosion)


@relation
def contact_stiffness_factor(psi, xi):
    """The factor (2 - psi + 3 xi (1 - psi)) / (2 - psi) on S^E in Eq. (5) (dimensionless)."""
    return (2.0 - psi + 3.0 * xi * (1.0 - psi)) / (2.0 - psi)


@relation
def bed_shear_modulus(p, Z, nu, S, psi, xi):
    """S^E of Eq. (5), the effective shear modulus of the bed at pressure p (rho_s g d).

    S^E = Z nu / (5 pi) S / (1 - psi) (3 pi (1 - psi) p / (2 Z nu S))^(1/3)
          (2 - psi + 3 xi (1 - psi)) / (2 - psi).
    """
    return (
        Z
        * nu
        / (5.0 * np.pi)
        * S
        / (1.0 - psi)
        * (1.5 * np.pi * (1.0 - psi) / (Z * nu) * p / S) ** (1.0 / 3.0)
        * contact_stiffness_factor(psi, xi)
    )


@relation
def bed_bulk_modulus(p, Z, nu, S, psi):
    """B^E of Eq. (6), the effective bulk modulus of the bed at pressure p (rho_s g d).

    B^E = Z nu / (3 pi) S / (1 - psi) (3 pi (1 - psi) p / (2 Z nu S))^(1/3).
    """
    return Z * nu / (3.0 * np.pi) * S / (1.0 - psi) * (1.5 * np.pi * (1.0 - psi) / (Z * nu) * p / S) ** (1.0 / 3.0)


@relation
def bed_wave_speed(p, Z, nu, S, psi, xi):
    """c of Eq. (7), the pressure-wave speed in the bed, c^2 = (B^E + 2 S^E) / (rho_s nu) ((g d)^1/2)."""
    return np.sqrt((bed_bulk_modulus(p, Z, nu, S, psi) + 2.0 * bed_shear_modulus(p, Z, nu, S, psi, xi)) / nu)


@relation
def erosion_coefficient(cos_phi, Z, S, psi, xi):
    """A_e of Eq. (26), derived (not copied) from Eq. (7) with p_b^B = nu H cos phi, general xi.

    -db/dt = A_e H^(1/6), A_e = (c_xi Z S / (pi (1 - psi)))^(1/2) (3 pi (1 - psi) cos phi / (2 Z S))^(1/6)
    with c_xi = 1/3 + (2/5) (2 - psi + 3 xi (1 - psi)) / (2 - psi) (= 11/15 at xi = 0, Eq. 19).
    nu cancels, and cos phi multiplies (1 - psi): the printed Eq. (26) has (1 - psi cos phi), a
    misprint (see shared/paper/NOTES.md). Units (g d)^1/2 d^-1/6.
    """
    c_xi = 1.0 / 3.0 + 0.4 * contact_stiffness_factor(psi, xi)
    return np.sqrt(c_xi * Z * S / (np.pi * (1.0 - psi))) * (1.5 * np.pi * (1.0 - psi) * cos_phi / (Z * S)) ** (
        1.0 / 6.0
    )


@relation
def erosion_speed(H, cos_phi, Z, S, psi, xi):
    """-db/dt of Eq. (19) for general xi: the bed wave speed at p_b^B = nu H cos phi ((g d)^1/2).

    Equal to A_e H^(1/6) (Eq. 25) and to bed_wave_speed(nu H cos phi, ...) (Eq. 7).
    """
    return erosion_coefficient(cos_phi, Z, S, psi, xi) * H ** (1.0 / 6.0)


@relation
def stick_slip_speed_ratio(psi):
    """Ratio of the bed wave speed at perfect stick (xi = 1) to perfect slip (xi = 0), Eqs. (5)-(7).

    ratio = [(1/3 + (2/5)(2 - psi + 3(1 - psi))/(2 - psi)) / (11/15)]^(1/2). At psi = 0.2 it is
    1.314 (c^2 grows by 1.727): the paper's "roughly doubled" holds for c^2 at best, not for c.
    """
    return np.sqrt((1.0 / 3.0 + 0.4 * contact_stiffness_factor(psi, 1.0)) / (11.0 / 15.0))


# --------------------------------------------------------------------------- flow (deposition)


@relation
def isothermal_sound_factor(G_b):
    """The factor 2 + G_b / 0.63 of Eq. (20): (1/rho_s) dp/dnu = (p/nu)(2 + G/0.63) from Eqs. (8)-(10)."""
    return 2.0 + G_b / G_COEFF


@relation
def isentropic_sound_factor(G_b, e):
    """The isentropic factor of the text after Eq. (21): 2 + (4/3)(1 + e) G_b + G_b / 0.63."""
    return 2.0 + 4.0 / 3.0 * (1.0 + e) * G_b + G_b / G_COEFF


@relation
def deposition_speed_isothermal(H, mu_b, cos_phi, e, c_hat):
    """db/dt of Eq. (20), isothermal sound speed, with p_b^F = nu H cos phi ((g d)^1/2).

    db/dt = [H cos phi (2 + G_b / 0.63)]^(1/2), G_b of Eq. (21) at the basal stress ratio mu_b.
    """
    G_b = radial_distribution_of_stress_ratio(mu_b, e, c_hat)
    return np.sqrt(H * cos_phi * isothermal_sound_factor(G_b))


@relation
def deposition_speed_isentropic(H, mu_b, cos_phi, e, c_hat):
    """db/dt of Eq. (20) with the isentropic factor of the text after Eq. (21) ((g d)^1/2).

    db/dt = [H cos phi (2 + (4/3)(1 + e) G_b + G_b / 0.63)]^(1/2).
    """
    G_b = radial_distribution_of_stress_ratio(mu_b, e, c_hat)
    return np.sqrt(H * cos_phi * isentropic_sound_factor(G_b, e))


@relation
def deposition_coefficient_isothermal(cos_phi, mu_b, e, c_hat):
    """A_d of Eq. (30), db/dt = A_d H^(1/2), isothermal; G_b evaluated at mu_b (we use mu_b = alpha).

    A_d = [(2 + G_b / 0.63) cos phi]^(1/2), units (g d)^1/2 d^-1/2.
    """
    G_b = radial_distribution_of_stress_ratio(mu_b, e, c_hat)
    return np.sqrt(isothermal_sound_factor(G_b) * cos_phi)


@relation
def deposition_coefficient_isentropic(cos_phi, mu_b, e, c_hat):
    """A_d of Eq. (30) with the isentropic factor: [(2 + (4/3)(1+e) G_b + G_b/0.63) cos phi]^(1/2)."""
    G_b = radial_distribution_of_stress_ratio(mu_b, e, c_hat)
    return np.sqrt(isentropic_sound_factor(G_b, e) * cos_phi)


# --------------------------------------------------------------------------- time scales


@relation
def _power_difference(x1, x0, p):
    """x1^p - x0^p without cancellation when x1 ~ x0 (x0 > 0)."""
    return x0**p * np.expm1(p * np.log1p((x1 - x0) / x0))


@relation
def erosion_time(tan_phi0, tan_phi1, alpha, mu_w, W, A_e):
    """t_e of Eq. (28): time for the bed wave alone to carry H from its phi0 to its phi1 steady value.

    t_e = 6 [(tan phi1 - alpha)^(5/6) - (tan phi0 - alpha)^(5/6)] W^(5/6) / (5 A_e mu_w^(5/6)),
    in (d/g)^1/2. Evaluated without cancellation for small steps; tan phi0 = alpha (start from
    rest) is allowed.
    """
    x0 = tan_phi0 - alpha
    x1 = tan_phi1 - alpha
    x0_safe = np.where(x0 > 0.0, x0, 1.0)
    diff = np.where(x0 > 0.0, _power_difference(x1, x0_safe, 5.0 / 6.0), x1 ** (5.0 / 6.0))
    return 6.0 * diff * (W / mu_w) ** (5.0 / 6.0) / (5.0 * A_e)


@relation
def deposition_time(tan_phi0, tan_phi1, alpha, mu_w, W, A_d):
    """t_d of Eq. (32): time for the flow wave alone to carry H from its phi0 to its phi1 steady value.

    t_d = 2 [(tan phi0 - alpha)^(1/2) - (tan phi1 - alpha)^(1/2)] W^(1/2) / (A_d mu_w^(1/2)),
    in (d/g)^1/2. For tan phi1 <= alpha (arrest) the final depth is zero and the bracket is
    (tan phi0 - alpha)^(1/2).
    """
    x0 = tan_phi0 - alpha
    x1 = np.maximum(tan_phi1 - alpha, 0.0)
    # sqrt(x0) - sqrt(x1) = (x0 - x1) / (sqrt(x0) + sqrt(x1)) is free of cancellation.
    diff = (x0 - x1) / (np.sqrt(x0) + np.sqrt(x1))
    return 2.0 * diff * np.sqrt(W / mu_w) / A_d


# --------------------------------------------------------------------------- Appendix profiles


@relation
def steady_stress_ratio_profile(y, h, tan_phi, mu_w, W):
    """s/p of Eq. (A4) at height y in a steady flow with free surface h: tan phi - mu_w (h - y) / W."""
    return tan_phi - mu_w * (h - y) / W


@relation
def kinetic_pressure_coefficient(nu, G, e):
    """f_1 of Eq. (A5), p = f_1 T: f_1 = 2 nu G (1 + e)."""
    return 2.0 * nu * G * (1.0 + e)


@relation
def kinetic_shear_coefficient(nu, G, e):
    """f_2 of Eq. (A6), s = f_2 T^(1/2) u': f_2 = 8 nu G J / (5 pi^(1/2))."""
    return 8.0 * nu * G * collisional_coefficient(e) / (5.0 * SQRT_PI)


@relation
def steady_velocity_profile(p, p_b, tan_phi, cos_phi, mu_w, W, nu, G, e):
    """u of Eq. (A9) at pressure p in a steady flow with basal pressure p_b ((g d)^1/2).

    u = f_1^(1/2) / (nu f_2 cos phi) [ (2/3) tan phi (p_b^(3/2) - p^(3/2))
        - (2/5) mu_w / (nu W cos phi) (p_b^(5/2) - p^(5/2)) ], G held at its depth-averaged value.
    """
    f1 = kinetic_pressure_coefficient(nu, G, e)
    f2 = kinetic_shear_coefficient(nu, G, e)
    return (
        np.sqrt(f1)
        / (nu * f2 * cos_phi)
        * (2.0 / 3.0 * tan_phi * (p_b**1.5 - p**1.5) - 0.4 * mu_w / (nu * W * cos_phi) * (p_b**2.5 - p**2.5))
    )


@relation
def steady_mean_velocity(p_b, tan_phi, cos_phi, mu_w, W, nu, G, e):
    """u-bar of Eq. (A10), the depth-averaged steady velocity ((g d)^1/2).

    u-bar = f_1^(1/2) / (nu f_2 cos phi) p_b^(3/2) [ (2/5) tan phi - (2/7) mu_w p_b / (nu W cos phi) ].
    """
    f1 = kinetic_pressure_coefficient(nu, G, e)
    f2 = kinetic_shear_coefficient(nu, G, e)
    return np.sqrt(f1) / (nu * f2 * cos_phi) * p_b**1.5 * (0.4 * tan_phi - 2.0 / 7.0 * mu_w * p_b / (nu * W * cos_phi))


@relation
def basal_shear_rate(u_mean, H, p_b, mu_w, W, nu, G, e):
    """u'_b of Eq. (A11): 5 u-bar / (2 H) - (2/7) f_1^(1/2) p_b^(1/2) mu_w H / (f_2 W) ((d/g)^-1/2)."""
    f1 = kinetic_pressure_coefficient(nu, G, e)
    f2 = kinetic_shear_coefficient(nu, G, e)
    return 2.5 * u_mean / H - 2.0 / 7.0 * np.sqrt(f1 * p_b) / f2 * mu_w * H / W
