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

from ._jitable import closures as cl  # the relations, registered with numba before the kernels
from .flag_codes import Status

MODE_D, MODE_S, MODE_E = -1, 0, 1

# Status codes the full model emits, named after their granular.model.STATUS entries (one place:
# granular.full and the tests take them from here; tests/core/test_full.py checks the meanings).
# (plain ints: the compiled code reads them as constants)
OK = int(Status.FLOWING)  # the run ended without a failure (an arrest is read off t_arrest, not the status)
STEP_LIMIT_REACHED = int(Status.FULL_MODEL_STEP_LIMIT_REACHED)
LEFT_ITS_DOMAIN = int(Status.FULL_MODEL_LEFT_ITS_DOMAIN)
NEEDED_AN_EFFECT_THE_SCENE_LACKS = int(Status.FULL_MODEL_NEEDED_AN_EFFECT_THE_SCENE_LACKS)
DID_NOT_RELAX_BEFORE_T_END = int(Status.FULL_MODEL_DID_NOT_RELAX_BEFORE_T_END)  # set by granular.full.evaluate
#: The names above, for the test that maps each to its STATUS entry.
STATUS_NAMES = (
    "OK",
    "STEP_LIMIT_REACHED",
    "LEFT_ITS_DOMAIN",
    "NEEDED_AN_EFFECT_THE_SCENE_LACKS",
    "DID_NOT_RELAX_BEFORE_T_END",
)

# parameter vector layout
P_TAN1, P_COS1, P_ALPHA, P_MUW, P_W, P_NU, P_E, P_CHAT, P_Z, P_S, P_PSI, P_XI, P_ISEN, P_C, P_HREF, P_DHV = range(16)
# P_C: manifold_flux_coefficient at phi1, hoisted out of the right-hand side; P_HREF: the final depth
# H_inf the state is measured from; P_DHV = H_inf - H_v with H_v = W (tan phi1 - alpha) / mu_w
# (zero unless the flow arrests, where H_inf = 0 > H_v).
N_PAR = 16

# The full model calls the flow arrested when its depth or its flux falls below this fraction of
# the initial value: on the way down mu_b -> 0 makes G_b ~ mu_b^-9 blow up, and a layer a small
# fraction of a grain deep is beyond any continuum model anyway.
ARREST_FLOOR = 1e-6

# step limit of each sample of the ensemble kernel (a single trajectory sets its own)
ENSEMBLE_MAX_STEPS = 200_000

# A run's context, one float64 vector like P (granular.full fills it, a row per sample for the ensemble):
# the start (start_state writes it), what the events compare against (final flux, flux target of t_flow,
# the waves allowed as 1/0, arrest floors), the step control (stop_early 1: end on the sliding surface
# once t_flow and t_bed are known; max_steps exact up to 2**53). An array, not a record: numba passes it
# by pointer, a namedtuple field by field.
CTX_FIELDS = ("t0", "q0", "H0", "mode0", "q_inf", "dq_target", "allow_e", "allow_d", "H_floor", "q_floor",
              "rtol", "t_end", "max_steps", "stop_early")  # fmt: skip
(CTX_T0, CTX_Q0, CTX_H0, CTX_MODE0, CTX_Q_INF, CTX_DQ_TARGET, CTX_ALLOW_E, CTX_ALLOW_D, CTX_H_FLOOR, CTX_Q_FLOOR,
 CTX_RTOL, CTX_T_END, CTX_MAX_STEPS, CTX_STOP_EARLY) = range(len(CTX_FIELDS))  # fmt: skip
N_CTX = len(CTX_FIELDS)
# What a run measured, one float64 vector (integrate fills it; a row of full_kernel's output). While
# the run goes it is where the run stands: RES_T_FINAL its time, RES_N_STEPS the steps so far,
# RES_T_FLOW NaN until found. t_bed is the first time the state reaches the surface mu_b = alpha.
KERNEL_OUTPUTS = ("status", "t_flow", "t_bed", "t_final", "q_final", "H_final", "n_steps", "n_switch", "t_arrest")
(RES_STATUS, RES_T_FLOW, RES_T_BED, RES_T_FINAL, RES_Q_FINAL, RES_H_FINAL, RES_N_STEPS, RES_N_SWITCH,
 RES_T_ARREST) = range(len(KERNEL_OUTPUTS))  # fmt: skip
N_RES = len(KERNEL_OUTPUTS)
# rows of a trajectory's output array (the mode as -1.0, 0.0, 1.0), its columns the output times
TRAJ_Q, TRAJ_H, TRAJ_MODE = range(3)

# Step-size control of the Dormand-Prince pair, with the constants of SciPy's RK45 (same values):
SAFETY = 0.9  # aim a little below the step the error estimate allows, so the next one is rarely rejected
MIN_FACTOR = 0.2  # shrink a rejected step at most this much (and by this much when it left the domain)
MAX_FACTOR = 10.0  # grow an accepted step at most this much, so one lucky error estimate cannot run away
ERROR_EXPONENT = -1 / 5  # -1 / (q + 1) with q = 4 the error estimator's order: err ~ h^5
MIN_STEP = 1e-15  # relative to max(1, |t|): a step this small carries no digits of t, the run has failed
ATOL_FRACTION = 1e-6  # atol of a component = rtol * ATOL_FRACTION * its distance to the final state at the start
EVENT_XTOL = 8e-16  # an event is located to this fraction of its step (a few ulps of theta in (0, 1])
EVENT_MAX_ITER = 200  # false-position iterations per event, far more than EVENT_XTOL needs

# Dormand-Prince 5(4): nodes, stages, 5th-order weights, error weights, dense output; equal to the bit
# to scipy's RK45.C, A, B, E, P (tests/core/test_tableau.py).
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
def _flux_source_dev(y1, oH, friction, P):
    """dq/dt of Eq. (23) at depth H = oH + y1 with s_b = friction * nu H cos phi1.

    Written with tan phi1 - alpha = (mu_w / W) H_v (Eq. A4), so the bracket is
    -(mu_w/W)(H - H_v) - (friction - alpha); with oH = H_inf, H - H_v keeps its digits near the
    final state.
    """
    H = oH + y1
    dH_v = y1 + (oH - P[P_HREF]) + P[P_DHV]
    return cl.momentum_source_about_steady(H, dH_v, P[P_COS1], friction - P[P_ALPHA], P[P_MUW], P[P_W], P[P_NU])


@njit(cache=True)
def _sliding_speed_dev(y1, oH, P):
    """dH/dt that keeps mu_b = alpha, F(H) / Q'(H) (Eq. 33 in H), at depth H = oH + y1."""
    H = oH + y1
    return _flux_source_dev(y1, oH, P[P_ALPHA], P) / cl.manifold_flux_slope(H, P[P_C], P[P_ALPHA], P[P_MUW] / P[P_W])


@njit(cache=True)
def sliding_speed(H, P):
    """dH/dt that keeps mu_b = alpha at depth H (the sliding-mode speed, Eq. 33 in H)."""
    return _sliding_speed_dev(H, 0.0, P)


@njit(cache=True)
def rhs(mode, y, P, org, counts):
    """d/dt of y = (q - org[0], H - org[1]) in a mode; counts[mode + 1] tallies calls."""
    counts[mode + 1] += 1
    H = org[1] + y[1]
    if mode == MODE_E:
        return _flux_source_dev(y[1], org[1], P[P_ALPHA], P), erosion_speed(H, P)
    if mode == MODE_D:
        m = mu_b(org[0] + y[0], H, P)
        return _flux_source_dev(y[1], org[1], m, P), -deposition_speed(H, m, P)
    # sliding: q is slaved to H (q = Q(H)), only H is integrated
    return 0.0, _sliding_speed_dev(y[1], org[1], P)


@njit(cache=True)
def event_values(mode, y, P, org, ctx, out):
    """Event functions at a state y (relative to org) of a run with context ctx; each fires when it falls to <= 0.

    out[0]: sliding, the bed cannot erode as fast as the manifold requires (exit to E);
            E and D, the state reaches the surface mu_b = alpha.
    out[1]: sliding, the bed cannot deposit as fast as the manifold requires (exit to D).
    out[2]: the flux-relaxation test |q - q_inf| - dq_target (not terminal).
    out[3]: arrest, depth or flux down to its floor (floors are 0 unless the flow arrests).
    """
    H = org[1] + y[1]
    q = manifold_flux(H, P) if mode == MODE_S else org[0] + y[0]
    dq = (q - ctx[CTX_Q_INF]) if mode == MODE_S else (org[0] - ctx[CTX_Q_INF]) + y[0]  # the digits of q - q_inf
    out[1] = 1.0
    if mode == MODE_S:
        v = _sliding_speed_dev(y[1], org[1], P)
        out[0] = (erosion_speed(H, P) - v) if ctx[CTX_ALLOW_E] > 0.5 else 1.0
        if ctx[CTX_ALLOW_D] > 0.5:
            out[1] = v + deposition_speed(H, P[P_ALPHA], P)
    elif mode == MODE_E:
        out[0] = q - manifold_flux(H, P)
    else:
        out[0] = manifold_flux(H, P) - q
    out[2] = abs(dq) - ctx[CTX_DQ_TARGET]
    out[3] = min(H - ctx[CTX_H_FLOOR], q - ctx[CTX_Q_FLOOR]) if mode != MODE_E else 1.0


@njit(cache=True)
def _dense(y_old, h, K, theta, out):
    for j in range(2):
        acc = 0.0
        for k in range(7):
            acc += K[k, j] * theta * (_P[k, 0] + theta * (_P[k, 1] + theta * (_P[k, 2] + theta * _P[k, 3])))
        out[j] = y_old[j] + h * acc


@njit(cache=True)
def _norm(v, scale, first):
    s = 0.0
    for j in range(first, 2):
        s += (v[j] / scale[j]) ** 2
    return math.sqrt(s / (2 - first))


@njit(cache=True)
def _flux(mode, y, P, org):
    return manifold_flux(org[1] + y[1], P) if mode == MODE_S else org[0] + y[0]


@njit(cache=True)
def _write(mode, y, P, org, traj, j):
    traj[TRAJ_Q, j] = _flux(mode, y, P, org)
    traj[TRAJ_H, j] = org[1] + y[1]
    traj[TRAJ_MODE, j] = mode


@njit(cache=True)
def _choose_origin(q, H, q_inf, H_inf, org, y):
    """Measure each component from 0 or from its final value, whichever it is closer to.

    Near the final state (small steps) the deviation keeps the digits; near zero (start from rest)
    the value itself does. Relative error control then refers to the representation.
    """
    X0 = (q, H)
    Xinf = (q_inf, H_inf)
    for j in range(2):
        o = Xinf[j] if abs(X0[j] - Xinf[j]) < abs(X0[j]) else 0.0
        if o != org[j]:
            y[j] = (org[j] + y[j]) - o
            org[j] = o


# rows of integrate's scratch arrays (one array each, so a call passes them as one argument)
_Y, _Y_NEW, _Y_STAGE, _Y_TMP, _SCALE, _ERR, _ATOL, _ORG = range(8)
_EV_OLD, _EV_NEW, _EV_TMP = range(3)
_ARRESTED = -1  # outcome of _switch: the arrest floor was reached


@njit(cache=True)
def _initial_step(mode, t_span, Y, K, P, ctx, counts):
    """Starting step size (Hairer, Norsett & Wanner, Sec. II.4) at y = Y[_Y], K[0] holding f(y)."""
    y, atol, org = Y[_Y], Y[_ATOL], Y[_ORG]
    rtol = ctx[CTX_RTOL]
    first = 1 if mode == MODE_S else 0
    scale = np.empty(2)
    f = np.empty(2)
    y1 = np.empty(2)
    for j in range(2):
        scale[j] = atol[j] + rtol * abs(y[j])
        f[j] = K[0, j]
    d0 = _norm(y, scale, first)
    d1 = _norm(f, scale, first)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_span)
    for j in range(2):
        y1[j] = y[j] + h0 * K[0, j]
    f1a, f1b = rhs(mode, y1, P, org, counts)
    f[0] = (f1a - K[0, 0]) / h0
    f[1] = (f1b - K[0, 1]) / h0
    d2 = _norm(f, scale, first) * h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.2
    h = min(100.0 * h0, h1)
    if not (h > 0.0) or not math.isfinite(h):
        h = 1e-8
    return h


@njit(cache=True)
def _record_leg_end(res, status, t, t_flow, n_steps):
    """Record where a leg left the run (status, time, t_flow, steps so far) in res."""
    res[RES_STATUS], res[RES_T_FINAL], res[RES_T_FLOW], res[RES_N_STEPS] = status, t, t_flow, n_steps


@njit(cache=True)
def _advance(mode, h, j_out, Y, K, EV, P, ctx, res, counts, t_out, traj):
    """Integrate in one mode, step by step from res's time, until a terminal event, t_end, a failure or t_flow
    (once t_bed is known on the sliding surface, if ctx asks to stop early).

    Y and EV hold the state and event values at the step start (rows _Y, _EV_OLD; y relative to
    Y[_ORG]), K[0] = f(y), h the step to try, j_out the next output time. Every step is one accepted
    Dormand-Prince step; its events are located on the dense output and the outputs inside it
    written. Leaves status, time, t_flow and steps in res. Returns (which, j_out): which >= 0 if
    terminal event ``which`` fired; then res's time is the event's and Y[_Y_TMP] its state.
    """
    y, y_new, y_stage, y_tmp = Y[_Y], Y[_Y_NEW], Y[_Y_STAGE], Y[_Y_TMP]
    scale, err, atol, org = Y[_SCALE], Y[_ERR], Y[_ATOL], Y[_ORG]
    ev_old, ev_new = EV[_EV_OLD], EV[_EV_NEW]
    rtol, t_end, max_steps = ctx[CTX_RTOL], ctx[CTX_T_END], ctx[CTX_MAX_STEPS]
    may_stop = _stops_early(mode, ctx, res)
    t, t_flow, n_steps = res[RES_T_FINAL], res[RES_T_FLOW], int(res[RES_N_STEPS])
    flow_found = not math.isnan(t_flow)
    first = 1 if mode == MODE_S else 0
    armed0 = ev_old[0] > 0.0
    armed1 = ev_old[1] > 0.0
    while t < t_end:
        # one accepted Dormand-Prince step (kept inline: a call per step costs a fifth of the run)
        accepted = False
        while not accepted:
            if n_steps >= max_steps:
                _record_leg_end(res, STEP_LIMIT_REACHED, t, t_flow, n_steps)
                return -1, j_out
            h = min(h, t_end - t)
            for s in range(1, 6):
                for j in range(2):
                    acc = y[j]
                    for k in range(s):
                        acc += h * _A[s, k] * K[k, j]
                    y_stage[j] = acc
                K[s, 0], K[s, 1] = rhs(mode, y_stage, P, org, counts)
            for j in range(2):
                acc = y[j]
                for k in range(6):
                    acc += h * _B[k] * K[k, j]
                y_new[j] = acc
            K[6, 0], K[6, 1] = rhs(mode, y_new, P, org, counts)
            n_steps += 1
            for j in range(2):
                acc = 0.0
                for k in range(7):
                    acc += _E[k] * K[k, j]
                err[j] = h * acc
                scale[j] = atol[j] + rtol * max(abs(y[j]), abs(y_new[j]))
            en = _norm(err, scale, first)
            finite = math.isfinite(en) and math.isfinite(y_new[0]) and math.isfinite(y_new[1])
            inside = org[1] + y_new[1] > 0.0
            if finite and inside and en <= 1.0:
                accepted = True
                h_next = h * (MAX_FACTOR if en == 0.0 else min(MAX_FACTOR, SAFETY * en**ERROR_EXPONENT))
            else:
                h *= MIN_FACTOR if not (finite and inside) else max(MIN_FACTOR, SAFETY * en**ERROR_EXPONENT)
                if h < MIN_STEP * max(1.0, abs(t)):
                    _record_leg_end(res, LEFT_ITS_DOMAIN, t, t_flow, n_steps)
                    return -1, j_out
        # events on the accepted step: the earliest terminal one ends it
        event_values(mode, y_new, P, org, ctx, ev_new)
        theta_hit = 2.0
        which = -1
        for k in (0, 1, 3):
            armed = armed0 if k == 0 else (armed1 if k == 1 else True)
            if armed and ev_new[k] <= 0.0:
                th = _locate(k, mode, h, Y, K, EV, P, ctx)
                if th < theta_hit:
                    theta_hit = th
                    which = k
        if not flow_found and ev_new[2] <= 0.0 and ev_old[2] > 0.0:
            th = _locate(2, mode, h, Y, K, EV, P, ctx)
            if th <= theta_hit:
                t_flow = t + th * h
                flow_found = True
        t_stop = t + h if which < 0 else t + theta_hit * h
        while j_out < t_out.size and t_out[j_out] <= t_stop:
            _dense(y, h, K, (t_out[j_out] - t) / h, y_tmp)
            _write(mode, y_tmp, P, org, traj, j_out)
            j_out += 1
        if which >= 0:
            _dense(y, h, K, theta_hit, y_tmp)
            _record_leg_end(res, OK, t_stop, t_flow, n_steps)
            return which, j_out
        t = t + h
        for j in range(2):
            y[j] = y_new[j]
            K[0, j] = K[6, j]
        for k in range(4):
            ev_old[k] = ev_new[k]
        armed0 = armed0 or ev_old[0] > 0.0
        armed1 = armed1 or ev_old[1] > 0.0
        h = h_next
        if may_stop and flow_found:
            break
    _record_leg_end(res, OK, t, t_flow, n_steps)
    return -1, j_out


@njit(cache=True)
def _stops_early(mode, ctx, res):
    """Whether the run may end once t_flow is known: sliding, t_bed known, no arrest floor (ctx stop_early)."""
    return ctx[CTX_STOP_EARLY] > 0.5 and mode == MODE_S and not math.isnan(res[RES_T_BED]) and ctx[CTX_H_FLOOR] <= 0.0


@njit(cache=True)
def _next_mode(mode, which, y, P, org, ctx):
    """The mode after terminal event ``which`` fired at state y (relative to org).

    Off the surface, reaching it means sliding if the bed can hold the state there, else crossing.
    """
    if mode == MODE_S:
        return MODE_E if which == 0 else MODE_D
    H_ev = org[1] + y[1]
    v = _sliding_speed_dev(y[1], org[1], P)
    if mode == MODE_E and ctx[CTX_ALLOW_D] > 0.5 and v < -deposition_speed(H_ev, P[P_ALPHA], P):
        return MODE_D
    if mode == MODE_D and ctx[CTX_ALLOW_E] > 0.5 and v > erosion_speed(H_ev, P):
        return MODE_E
    return MODE_S


@njit(cache=True)
def _switch(mode, which, Y, P, ctx):
    """At terminal event ``which`` (its state in Y[_Y_TMP]): move y = Y[_Y] there and into the next mode.

    Returns (new_mode, outcome): outcome _ARRESTED (y moved, mode kept), NEEDED_AN_EFFECT_THE_SCENE_LACKS
    (the next mode needs a wave the scene lacks) or OK, with y represented as the new mode wants it
    (on the surface q = Q(H)) about freshly chosen origins.
    """
    y, y_ev, org = Y[_Y], Y[_Y_TMP], Y[_ORG]
    y[0] = _flux(mode, y_ev, P, org) - org[0]
    y[1] = y_ev[1]
    if which == 3:
        return mode, _ARRESTED
    new_mode = _next_mode(mode, which, y, P, org, ctx)
    if (new_mode == MODE_E and not ctx[CTX_ALLOW_E] > 0.5) or (new_mode == MODE_D and not ctx[CTX_ALLOW_D] > 0.5):
        return new_mode, NEEDED_AN_EFFECT_THE_SCENE_LACKS
    if new_mode == MODE_S:
        y[0] = _flux(new_mode, y, P, org) - org[0]
    _choose_origin(org[0] + y[0], org[1] + y[1], ctx[CTX_Q_INF], P[P_HREF], org, y)
    return new_mode, OK


@njit(cache=True)
def _begin(mode, Y, EV, P, ctx, res, t_out, traj):
    """The state at the start (ctx's t0, q0, H0) into Y, its event values into EV[_EV_OLD], res and the
    outputs at or before t0; returns the next output index."""
    y, atol, org = Y[_Y], Y[_ATOL], Y[_ORG]
    t0, q0, H0, q_inf = ctx[CTX_T0], ctx[CTX_Q0], ctx[CTX_H0], ctx[CTX_Q_INF]
    y[0], y[1] = q0, H0
    atol[0] = ctx[CTX_RTOL] * ATOL_FRACTION * max(abs(q0 - q_inf), 1e-300)
    atol[1] = ctx[CTX_RTOL] * ATOL_FRACTION * max(abs(H0 - P[P_HREF]), 1e-300)
    _choose_origin(q0, H0, q_inf, P[P_HREF], org, y)
    res[:] = 0.0  # no steps, no switches
    res[RES_STATUS], res[RES_T_FINAL], res[RES_T_BED] = OK, t0, (t0 if mode == MODE_S else math.nan)
    res[RES_T_FLOW], res[RES_T_ARREST] = math.nan, math.nan
    j_out = 0
    while j_out < t_out.size and t_out[j_out] <= t0:
        _write(mode, y, P, org, traj, j_out)
        j_out += 1
    event_values(mode, y, P, org, ctx, EV[_EV_OLD])
    if EV[_EV_OLD, 2] <= 0.0:
        res[RES_T_FLOW] = t0
    return j_out


@njit(cache=True)
def integrate(P, ctx, t_out, traj, res, counts):
    """Integrate the switching system of context ctx from its start to its t_end, one mode at a time.

    Each component is integrated as its deviation from an origin, 0 or its final value (q_inf, H_inf in
    P), chosen at every mode change (_choose_origin): a step of 1e-6 deg keeps its digits in
    q - q_inf, a start from rest in q itself. Output at t_out into the columns of traj (rows TRAJ_*);
    what the run measured into res (RES_*), its right-hand-side calls in modes D, S, E into counts.
    Call it through :class:`granular.full.Problem`, which names these.
    """
    Y = np.zeros((8, 2))
    y, org = Y[_Y], Y[_ORG]
    K = np.zeros((7, 2))
    EV = np.empty((3, 4))
    ev_old = EV[_EV_OLD]
    counts[:] = 0
    mode = int(ctx[CTX_MODE0])
    j_out = _begin(mode, Y, EV, P, ctx, res, t_out, traj)
    t_end = ctx[CTX_T_END]
    while res[RES_T_FINAL] < t_end:
        K[0, 0], K[0, 1] = rhs(mode, y, P, org, counts)
        h = _initial_step(mode, t_end - res[RES_T_FINAL], Y, K, P, ctx, counts)
        if ev_old[3] <= 0.0:  # entered a mode already at the arrest floor
            res[RES_T_ARREST] = res[RES_T_FINAL]
            break
        which, j_out = _advance(mode, h, j_out, Y, K, EV, P, ctx, res, counts, t_out, traj)
        if res[RES_STATUS] != OK or which < 0:
            break
        # a terminal event inside the last step: the run is at it; change mode (or stop)
        res[RES_N_SWITCH] += 1
        new_mode, outcome = _switch(mode, which, Y, P, ctx)
        if outcome == _ARRESTED:
            res[RES_T_ARREST] = res[RES_T_FINAL]
            break
        if mode != MODE_S and new_mode == MODE_S and math.isnan(res[RES_T_BED]):
            res[RES_T_BED] = res[RES_T_FINAL]
        if outcome == NEEDED_AN_EFFECT_THE_SCENE_LACKS:
            res[RES_STATUS] = NEEDED_AN_EFFECT_THE_SCENE_LACKS
            break
        mode = new_mode
        event_values(mode, y, P, org, ctx, ev_old)
        if not math.isnan(res[RES_T_FLOW]) and _stops_early(mode, ctx, res):
            break
    t = res[RES_T_FINAL]
    if res[RES_STATUS] == OK:
        while j_out < t_out.size and t_out[j_out] <= t + 1e-12 * max(1.0, abs(t)):
            _write(mode, y, P, org, traj, j_out)
            j_out += 1
    res[RES_Q_FINAL], res[RES_H_FINAL] = _flux(mode, y, P, org), org[1] + y[1]


@njit(cache=True)
def _locate(k, mode, h, Y, K, EV, P, ctx):
    """theta in (0, 1] where event k crosses zero on the dense output of the step (y = Y[_Y], h, K)
    between its values EV[_EV_OLD, k] and EV[_EV_NEW, k] (Illinois false position)."""
    y, y_tmp, org, ev_tmp = Y[_Y], Y[_Y_TMP], Y[_ORG], EV[_EV_TMP]
    a, b = 0.0, 1.0
    fa, fb = EV[_EV_OLD, k], EV[_EV_NEW, k]
    side = 0
    for _ in range(EVENT_MAX_ITER):
        th = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not (a < th < b):
            th = 0.5 * (a + b)
        _dense(y, h, K, th, y_tmp)
        event_values(mode, y_tmp, P, org, ctx, ev_tmp)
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
        if b - a <= EVENT_XTOL:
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
def start_state(q0, H0, t_handover, P, ctx):
    """Where the integration of context ctx starts, written into its t0, q0, H0, mode0; returns the status.

    From rest (H0 = 0) on the exact erosion branch at the hand-over time (or earlier, see
    from_rest_start), else at t = 0 in the mode sigma = q - Q(H) gives. The status is LEFT_ITS_DOMAIN
    if the erosion branch never rises above the manifold, NEEDED_AN_EFFECT_THE_SCENE_LACKS if the start
    needs a wave ctx does not allow, else OK.
    """
    status = OK
    if H0 <= 0.0:
        t0, q, H = from_rest_start(t_handover, P)
        mode = MODE_E
        if not (q > manifold_flux(H, P)):
            status = LEFT_ITS_DOMAIN
    else:
        q, H, t0 = q0, H0, 0.0
        sig = q - manifold_flux(H, P)
        mode = MODE_E if sig > 0.0 else (MODE_D if sig < 0.0 else MODE_S)
    lacks_e = mode == MODE_E and not ctx[CTX_ALLOW_E] > 0.5
    if status == OK and (lacks_e or (mode == MODE_D and not ctx[CTX_ALLOW_D] > 0.5)):
        status = NEEDED_AN_EFFECT_THE_SCENE_LACKS
    ctx[CTX_T0], ctx[CTX_Q0], ctx[CTX_H0], ctx[CTX_MODE0] = t0, q, H, mode
    return status


@njit(cache=True)
def full_kernel(q0, H0, handover, Pmat, Cmat, out, counts_out):
    """Full model for every sample (rows of Pmat and of the contexts Cmat); timescale outputs only.

    Each sample starts after a step from the steady state (q0, H0), from rest at its hand-over
    time (start_state writes the start into its row of Cmat). out rows: KERNEL_OUTPUTS (RES_*; a
    start that failed sets the status only); counts_out: evaluations in modes D, S, E.
    """
    t_none = np.empty(0)
    traj_none = np.empty((3, 0))
    for i in range(q0.size):
        status = start_state(q0[i], H0[i], handover[i], Pmat[i], Cmat[i])
        if status != OK:
            out[i, RES_STATUS] = status
            continue
        integrate(Pmat[i], Cmat[i], t_none, traj_none, out[i], counts_out[i])
