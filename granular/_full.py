"""Full bed-flow model: Eq. (23) with Eq. (19) or (20), a switching system integrated exactly.

State (q, H) with H = h - b (the free surface is fixed, Eq. 22). The right-hand side switches on
sigma = q - Q(H), where Q is Eq. (14) solved for q at mu_b = alpha:

* mode E (sigma > 0, mu_b > alpha): dH/dt = A_e H^(1/6) (bed wave, Eq. 19), s_b = alpha p_b^B,
  dq/dt = nu H cos phi1 (tan phi1 - alpha - mu_w H / W);
* mode D (sigma < 0, mu_b < alpha): dH/dt = -c_d(H, mu_b) (flow wave, Eq. 20), s_b = mu_b p_b^F,
  dq/dt = nu H cos phi1 (tan phi1 - mu_b - mu_w H / W);
* mode S (sigma = 0): the Filippov sliding mode. Both branches give the same dq/dt on the
  surface, and the bed moves exactly as fast as keeps mu_b = alpha: dH/dt = F(H) / Q'(H), which is
  Eq. (33). It is admissible while -c_d(H, alpha) <= dH/dt <= A_e H^(1/6); when the required
  speed leaves that interval the bed can no longer keep up and the state leaves the surface.

Each mode is integrated with the Dormand-Prince 5(4) pair and its quartic dense output (the
tableau of scipy's RK45); mode changes are located as events on the dense output, so no step
ever straddles the switching surface and nothing chatters. Start from rest uses the exact
erosion branch (Eq. 27 with zero initial depth, q by quadrature in closed form) up to a
hand-over time, since q = H = 0 is itself a (spurious) equilibrium of the system.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import closures as cl

MODE_D, MODE_S, MODE_E = -1, 0, 1

# status codes returned per sample (see granular.model.STATUS)
OK = 0
FAIL_STEPS = 5
FAIL_DOMAIN = 6
FAIL_EFFECT = 7

# parameter vector layout
P_TAN1, P_COS1, P_ALPHA, P_MUW, P_W, P_NU, P_E, P_CHAT, P_Z, P_S, P_PSI, P_XI, P_ISEN, P_C = range(14)
N_PAR = 14  # P_C: manifold_flux_coefficient at phi1, hoisted out of the right-hand side

# The full model calls the flow arrested when its depth or its flux falls below this fraction of
# the initial value: on the way down mu_b -> 0 makes G_b ~ mu_b^-9 blow up, and a layer a small
# fraction of a grain deep is beyond any continuum model anyway.
ARREST_FLOOR = 1e-6

# Dormand-Prince 5(4): nodes, stages, 5th-order weights, error weights, dense output.
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)


@njit(cache=True)
def manifold_flux(H, P):
    """Q(H): Eq. (14) solved for q at mu_b = alpha, slope phi1."""
    return cl.manifold_flux(H, P[P_C], P[P_ALPHA], P[P_MUW] / P[P_W])


@njit(cache=True)
def mu_b(q, H, P):
    return cl.basal_stress_ratio(q, H, P[P_COS1], P[P_ALPHA], P[P_MUW], P[P_W], P[P_NU], P[P_E], P[P_CHAT])


@njit(cache=True)
def deposition_speed(H, mub, P):
    if P[P_ISEN] > 0.5:
        return cl.deposition_speed_isentropic(H, mub, P[P_COS1], P[P_E], P[P_CHAT])
    return cl.deposition_speed_isothermal(H, mub, P[P_COS1], P[P_E], P[P_CHAT])


@njit(cache=True)
def erosion_speed(H, P):
    return cl.erosion_speed(H, P[P_COS1], P[P_Z], P[P_S], P[P_PSI], P[P_XI])


@njit(cache=True)
def flux_source(H, friction, P):
    return cl.momentum_source(H, P[P_TAN1], P[P_COS1], friction, P[P_MUW], P[P_W], P[P_NU])


@njit(cache=True)
def sliding_speed(H, P):
    """dH/dt that keeps mu_b = alpha: F(H) / Q'(H) (Eq. 33 in H)."""
    slope = cl.manifold_flux_slope(H, P[P_C], P[P_ALPHA], P[P_MUW] / P[P_W])
    return flux_source(H, P[P_ALPHA], P) / slope


@njit(cache=True)
def rhs(mode, q, H, P, counts):
    """(dq/dt, dH/dt) in a mode; counts[mode + 1] tallies evaluations per mode."""
    counts[mode + 1] += 1
    if mode == MODE_E:
        return flux_source(H, P[P_ALPHA], P), erosion_speed(H, P)
    if mode == MODE_D:
        m = mu_b(q, H, P)
        return flux_source(H, m, P), -deposition_speed(H, m, P)
    # sliding: q is slaved to H (q = Q(H)), only H is integrated
    return 0.0, sliding_speed(H, P)


@njit(cache=True)
def event_values(mode, q, H, P, q_inf, dq_target, allow_e, allow_d, H_floor, q_floor, out):
    """Event functions at a state; each fires when it falls to <= 0.

    out[0]: sliding, the bed cannot erode as fast as the manifold requires (exit to E);
            E and D, the state reaches the surface mu_b = alpha.
    out[1]: sliding, the bed cannot deposit as fast as the manifold requires (exit to D).
    out[2]: the flux-relaxation test |q - q_inf| - dq_target (not terminal).
    out[3]: arrest, depth or flux down to its floor (floors are 0 unless the flow arrests).
    """
    out[1] = 1.0
    if mode == MODE_S:
        v = sliding_speed(H, P)
        out[0] = (erosion_speed(H, P) - v) if allow_e else 1.0
        if allow_d:
            out[1] = v + deposition_speed(H, P[P_ALPHA], P)
    elif mode == MODE_E:
        out[0] = q - manifold_flux(H, P)
    else:
        out[0] = manifold_flux(H, P) - q
    out[2] = abs(q - q_inf) - dq_target
    out[3] = min(H - H_floor, q - q_floor) if mode != MODE_E else 1.0


@njit(cache=True)
def _dense(y_old, h, K, theta, ncomp, out):
    for j in range(ncomp):
        acc = 0.0
        for k in range(7):
            pk = _P[k, 0] * theta + _P[k, 1] * theta**2 + _P[k, 2] * theta**3 + _P[k, 3] * theta**4
            acc += K[k, j] * pk
        out[j] = y_old[j] + h * acc


@njit(cache=True)
def _state_q(mode, y, P):
    return manifold_flux(y[1], P) if mode == MODE_S else y[0]


@njit(cache=True)
def _norm(v, scale, ncomp, first):
    s = 0.0
    for j in range(first, ncomp):
        s += (v[j] / scale[j]) ** 2
    return math.sqrt(s / (ncomp - first))


@njit(cache=True)
def integrate(
    q0,
    H0,
    t0,
    mode0,
    P,
    t_end,
    rtol,
    q_inf,
    dq_target,
    allow_e,
    allow_d,
    H_floor,
    q_floor,
    stop_early,
    t_out,
    q_out,
    H_out,
    mode_out,
    max_steps,
):
    """Integrate the switching system from (t0, q0, H0) in mode0 to t_end.

    Returns (status, t_flow, t_bed, t_final, q_final, H_final, n_steps, n_switch, counts[3],
    t_arrest). t_bed is the first time the state reaches the surface mu_b = alpha.
    """
    counts = np.zeros(3, dtype=np.int64)
    y = np.empty(2)
    y_new = np.empty(2)
    y_stage = np.empty(2)
    K = np.zeros((7, 2))
    scale = np.empty(2)
    err = np.empty(2)
    ev_old = np.empty(4)
    ev_new = np.empty(4)
    ev_tmp = np.empty(4)
    y_tmp = np.empty(2)
    mode = mode0
    t = t0
    y[0] = q0
    y[1] = H0
    H_scale = max(H0, 1e-300)
    q_scale = max(abs(q0), abs(q_inf), 1e-300)
    atol_H = rtol * 1e-6 * max(H_scale, 1e-3)
    atol_q = rtol * 1e-6 * q_scale
    t_flow = math.nan
    t_bed = t0 if mode0 == MODE_S else math.nan
    t_arrest = math.nan
    n_steps = 0
    n_switch = 0
    j_out = 0
    while j_out < t_out.size and t_out[j_out] <= t0:
        q_out[j_out] = _state_q(mode, y, P)
        H_out[j_out] = y[1]
        mode_out[j_out] = mode
        j_out += 1
    status = OK
    flow_found = False
    h = 0.0
    h_next = 0.0
    need_init = True
    armed0 = False
    armed1 = False
    q_now = _state_q(mode, y, P)
    event_values(mode, q_now, y[1], P, q_inf, dq_target, allow_e, allow_d, H_floor, q_floor, ev_old)
    if ev_old[2] <= 0.0:
        flow_found = True
        t_flow = t0
    while t < t_end:
        first = 1 if mode == MODE_S else 0
        if need_init:
            K[0, 0], K[0, 1] = rhs(mode, y[0], y[1], P, counts)
            scale[0] = atol_q + rtol * abs(y[0])
            scale[1] = atol_H + rtol * abs(y[1])
            d0 = _norm(y, scale, 2, first)
            f0 = np.empty(2)
            f0[0] = K[0, 0]
            f0[1] = K[0, 1]
            d1 = _norm(f0, scale, 2, first)
            h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
            h0 = min(h0, t_end - t)
            y_stage[0] = y[0] + h0 * K[0, 0]
            y_stage[1] = y[1] + h0 * K[0, 1]
            f1a, f1b = rhs(mode, y_stage[0], y_stage[1], P, counts)
            f0[0] = (f1a - K[0, 0]) / h0
            f0[1] = (f1b - K[0, 1]) / h0
            d2 = _norm(f0, scale, 2, first) * h0
            if d1 <= 1e-15 and d2 <= 1e-15:
                h1 = max(1e-6, h0 * 1e-3)
            else:
                h1 = (0.01 / max(d1, d2)) ** 0.2
            h = min(100.0 * h0, h1)
            if not (h > 0.0) or not math.isfinite(h):
                h = 1e-8
            need_init = False
            if ev_old[3] <= 0.0:
                # entered a mode already at the arrest floor
                t_arrest = t
                return (OK, t_flow, t_bed, t, y[0], y[1], n_steps, n_switch, counts, t_arrest)
            armed0 = ev_old[0] > 0.0
            armed1 = ev_old[1] > 0.0
        # one accepted step
        accepted = False
        while not accepted:
            if n_steps >= max_steps:
                return (FAIL_STEPS, t_flow, t_bed, t, _state_q(mode, y, P), y[1], n_steps, n_switch, counts, t_arrest)
            h = min(h, t_end - t)
            for s in range(1, 6):
                y_stage[0] = y[0]
                y_stage[1] = y[1]
                for k in range(s):
                    y_stage[0] += h * _A[s, k] * K[k, 0]
                    y_stage[1] += h * _A[s, k] * K[k, 1]
                K[s, 0], K[s, 1] = rhs(mode, y_stage[0], y_stage[1], P, counts)
            y_new[0] = y[0]
            y_new[1] = y[1]
            for k in range(6):
                y_new[0] += h * _B[k] * K[k, 0]
                y_new[1] += h * _B[k] * K[k, 1]
            K[6, 0], K[6, 1] = rhs(mode, y_new[0], y_new[1], P, counts)
            n_steps += 1
            for j in range(2):
                acc = 0.0
                for k in range(7):
                    acc += _E[k] * K[k, j]
                err[j] = h * acc
            scale[0] = atol_q + rtol * max(abs(y[0]), abs(y_new[0]))
            scale[1] = atol_H + rtol * max(abs(y[1]), abs(y_new[1]))
            en = _norm(err, scale, 2, first)
            finite = math.isfinite(en) and math.isfinite(y_new[0]) and math.isfinite(y_new[1])
            if finite and y_new[1] > 0.0 and en <= 1.0:
                accepted = True
                fac = 10.0 if en == 0.0 else min(10.0, 0.9 * en**-0.2)
                h_next = h * fac
            else:
                fac = 0.2 if not finite or y_new[1] <= 0.0 else max(0.2, 0.9 * en**-0.2)
                h *= fac
                if h < 1e-15 * max(1.0, abs(t)):
                    return (
                        FAIL_DOMAIN,
                        t_flow,
                        t_bed,
                        t,
                        _state_q(mode, y, P),
                        y[1],
                        n_steps,
                        n_switch,
                        counts,
                        t_arrest,
                    )
        # events on the accepted step
        q_new = _state_q(mode, y_new, P)
        event_values(mode, q_new, y_new[1], P, q_inf, dq_target, allow_e, allow_d, H_floor, q_floor, ev_new)
        theta_hit = 2.0
        which = -1
        for k in (0, 1, 3):
            armed = armed0 if k == 0 else (armed1 if k == 1 else True)
            if armed and ev_new[k] <= 0.0:
                th = _locate(
                    y,
                    h,
                    K,
                    mode,
                    P,
                    q_inf,
                    dq_target,
                    allow_e,
                    allow_d,
                    H_floor,
                    q_floor,
                    k,
                    ev_old[k],
                    ev_new[k],
                    y_tmp,
                    ev_tmp,
                )
                if th < theta_hit:
                    theta_hit = th
                    which = k
        if not flow_found and ev_new[2] <= 0.0 and ev_old[2] > 0.0:
            th = _locate(
                y,
                h,
                K,
                mode,
                P,
                q_inf,
                dq_target,
                allow_e,
                allow_d,
                H_floor,
                q_floor,
                2,
                ev_old[2],
                ev_new[2],
                y_tmp,
                ev_tmp,
            )
            if th <= theta_hit:
                t_flow = t + th * h
                flow_found = True
        t_stop = t + h if which < 0 else t + theta_hit * h
        # dense output to the requested times
        while j_out < t_out.size and t_out[j_out] <= t_stop:
            _dense(y, h, K, (t_out[j_out] - t) / h, 2, y_tmp)
            q_out[j_out] = _state_q(mode, y_tmp, P)
            H_out[j_out] = y_tmp[1]
            mode_out[j_out] = mode
            j_out += 1
        if which < 0:
            t = t + h
            y[0] = y_new[0]
            y[1] = y_new[1]
            for j in range(2):
                K[0, j] = K[6, j]
            for k in range(4):
                ev_old[k] = ev_new[k]
            armed0 = armed0 or ev_old[0] > 0.0
            armed1 = armed1 or ev_old[1] > 0.0
            h = h_next
        else:
            _dense(y, h, K, theta_hit, 2, y_tmp)
            t = t + theta_hit * h
            q_ev = _state_q(mode, y_tmp, P)
            H_ev = y_tmp[1]
            n_switch += 1
            if which == 3:
                t_arrest = t
                return (OK, t_flow, t_bed, t, q_ev, H_ev, n_steps, n_switch, counts, t_arrest)
            if mode == MODE_S:
                new_mode = MODE_E if which == 0 else MODE_D
                y[0] = q_ev
            else:
                # reached the surface: slide if the bed can hold it there, else cross
                v = sliding_speed(H_ev, P)
                if mode == MODE_E:
                    if allow_d and v < -deposition_speed(H_ev, P[P_ALPHA], P):
                        new_mode = MODE_D
                    else:
                        new_mode = MODE_S
                else:
                    if allow_e and v > erosion_speed(H_ev, P):
                        new_mode = MODE_E
                    else:
                        new_mode = MODE_S
                if new_mode == MODE_S and math.isnan(t_bed):
                    t_bed = t
                y[0] = manifold_flux(H_ev, P) if new_mode == MODE_S else q_ev
            if (new_mode == MODE_E and not allow_e) or (new_mode == MODE_D and not allow_d):
                return (FAIL_EFFECT, t_flow, t_bed, t, q_ev, H_ev, n_steps, n_switch, counts, t_arrest)
            y[1] = H_ev
            mode = new_mode
            need_init = True
            event_values(
                mode, _state_q(mode, y, P), y[1], P, q_inf, dq_target, allow_e, allow_d, H_floor, q_floor, ev_old
            )
        if stop_early and flow_found and mode == MODE_S and not math.isnan(t_bed) and H_floor <= 0.0:
            break
    while j_out < t_out.size and t_out[j_out] <= t + 1e-12 * max(1.0, abs(t)):
        q_out[j_out] = _state_q(mode, y, P)
        H_out[j_out] = y[1]
        mode_out[j_out] = mode
        j_out += 1
    return (status, t_flow, t_bed, t, _state_q(mode, y, P), y[1], n_steps, n_switch, counts, t_arrest)


@njit(cache=True)
def _locate(y, h, K, mode, P, q_inf, dq_target, allow_e, allow_d, H_floor, q_floor, k, g_lo, g_hi, y_tmp, ev_tmp):
    """theta in (0, 1] where event k crosses zero on the dense output (Illinois false position)."""
    a, b = 0.0, 1.0
    fa, fb = g_lo, g_hi
    side = 0
    for _ in range(200):
        th = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not (a < th < b):
            th = 0.5 * (a + b)
        _dense(y, h, K, th, 2, y_tmp)
        q = _state_q(mode, y_tmp, P)
        event_values(mode, q, y_tmp[1], P, q_inf, dq_target, allow_e, allow_d, H_floor, q_floor, ev_tmp)
        f = ev_tmp[k]
        if f > 0.0:
            a, fa = th, f
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = th, f
            if side == 1:
                fa *= 0.5
            side = 1
        if (b - a) * abs(h) <= 2e-16 * max(1.0, abs(h)) * 4.0:
            break
    return b


@njit(cache=True)
def erosion_branch(t, q_s, H_s, P):
    """Exact mode-E solution from (q_s, H_s) at t = 0: H by Eq. (27), q by quadrature of Eq. (23).

    H^(5/6) = H_s^(5/6) + (5/6) A_e t and q = q_s + nu cos phi1 / A_e *
    [(tan phi1 - alpha)(6/11)(H^(11/6) - H_s^(11/6)) - (mu_w/W)(6/17)(H^(17/6) - H_s^(17/6))].
    """
    A = cl.erosion_coefficient(P[P_COS1], P[P_Z], P[P_S], P[P_PSI], P[P_XI])
    H = (H_s ** (5.0 / 6.0) + 5.0 / 6.0 * A * t) ** 1.2
    m = P[P_MUW] / P[P_W]
    q = q_s + P[P_NU] * P[P_COS1] / A * (
        (P[P_TAN1] - P[P_ALPHA]) * 6.0 / 11.0 * (H ** (11.0 / 6.0) - H_s ** (11.0 / 6.0))
        - m * 6.0 / 17.0 * (H ** (17.0 / 6.0) - H_s ** (17.0 / 6.0))
    )
    return q, H


@njit(cache=True)
def from_rest_start(t_h, P):
    """(t, q, H) on the exact erosion branch from rest, at t_h or earlier while still mu_b > alpha.

    Any such hand-over point lies on the exact solution, so the result does not depend on it.
    """
    for _ in range(200):
        q, H = erosion_branch(t_h, 0.0, 0.0, P)
        if q > manifold_flux(H, P):
            return t_h, q, H
        t_h *= 0.5
    return t_h, q, H


@njit(cache=True)
def full_kernel(q0, H0, Pmat, t_end, rtol, q_inf, dq_target, allow_e, allow_d, arrest, handover, out, counts_out):
    """Full model for every sample (rows of Pmat); timescale outputs only.

    out columns: 0 status, 1 t_flow, 2 t_bed, 3 t_final, 4 q_final, 5 H_final, 6 n_steps,
    7 n_switch, 8 t_arrest. counts_out: evaluations in modes D, S, E.
    """
    t_dummy = np.empty(0)
    qd = np.empty(0)
    Hd = np.empty(0)
    md = np.empty(0, dtype=np.int64)
    for i in range(q0.size):
        P = Pmat[i]
        H_floor = ARREST_FLOOR * H0[i] if arrest[i] else 0.0
        q_floor = ARREST_FLOOR * q0[i] if arrest[i] else 0.0
        if H0[i] <= 0.0:
            t0, qh, Hh = from_rest_start(handover[i], P)
            mode0 = MODE_E
            if not (qh > manifold_flux(Hh, P)):
                out[i, 0] = FAIL_DOMAIN
                continue
        else:
            qh, Hh, t0 = q0[i], H0[i], 0.0
            sig = qh - manifold_flux(Hh, P)
            mode0 = MODE_E if sig > 0.0 else (MODE_D if sig < 0.0 else MODE_S)
        if (mode0 == MODE_E and not allow_e[i]) or (mode0 == MODE_D and not allow_d[i]):
            out[i, 0] = FAIL_EFFECT
            continue
        res = integrate(
            qh,
            Hh,
            t0,
            mode0,
            P,
            t_end[i],
            rtol,
            q_inf[i],
            dq_target[i],
            allow_e[i],
            allow_d[i],
            H_floor,
            q_floor,
            True,
            t_dummy,
            qd,
            Hd,
            md,
            200_000,
        )
        out[i, 0] = res[0]
        out[i, 1] = res[1]
        out[i, 2] = res[2]
        out[i, 3] = res[3]
        out[i, 4] = res[4]
        out[i, 5] = res[5]
        out[i, 6] = res[6]
        out[i, 7] = res[7]
        out[i, 8] = res[9]
        c = res[8]
        for k in range(3):
            counts_out[i, k] = c[k]
