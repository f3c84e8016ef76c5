"""The full bed-flow model (Eq. 23 with Eq. 19 or 20): one run or a whole ensemble, set up in one place.

The compiled integrator lives in :mod:`granular._full` (the switching system, its sliding mode and
the exact erosion branch from rest); this module is its public face:

* :func:`parameter_matrix` packs flat inputs (:func:`granular.flat_ensemble.flatten`) into the
  integrator's parameter vectors;
* :func:`step_problem` sets up the run after a step of slope exactly as every caller needs it (start
  on the exact erosion branch from rest, the flux target of t_flow, the waves the scene allows, the
  arrest floors), and :class:`Problem` holds any run, :meth:`Problem.integrate` returns a
  :class:`Result` with named fields;
* :func:`evaluate` runs the ensemble kernel (timescales only) over flat inputs.

Used by :func:`granular.timescales` (fidelity ``full``), :func:`granular.simulate` and
:mod:`granular.accuracy` alike.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import _full, kernels
from . import closures as cl
from .scenes import Scene

FROM_REST_HANDOVER = 1e-6  # fraction of t_e spent on the exact erosion branch before integrating
ARREST_FLOOR = _full.ARREST_FLOOR
DEFAULT_MAX_STEPS = 2_000_000  # of a single run (each sample of the ensemble: _full.ENSEMBLE_MAX_STEPS)

MODE_DEPOSITION, MODE_SLIDING, MODE_EROSION = _full.MODE_D, _full.MODE_S, _full.MODE_E
MODE_NAMES = {MODE_DEPOSITION: "deposition", MODE_SLIDING: "sliding", MODE_EROSION: "erosion"}
OK = _full.OK


def parameter_matrix(a: dict[str, np.ndarray], wave_speed: str) -> np.ndarray:
    """The integrator's parameter vector of every sample of flat inputs ``a``, shape (n, N_PAR)."""
    n = a["e"].size
    P = np.empty((n, _full.N_PAR))
    P[:, _full.P_TAN1] = a["tan1"]
    P[:, _full.P_COS1] = a["cos1"]
    P[:, _full.P_ALPHA] = a["alpha"]
    P[:, _full.P_MUW] = a["mu_w"]
    P[:, _full.P_W] = a["W"]
    P[:, _full.P_NU] = a["nu"]
    P[:, _full.P_E] = a["e"]
    P[:, _full.P_CHAT] = a["c_hat"]
    P[:, _full.P_Z] = a["Z"]
    P[:, _full.P_S] = a["S"]
    P[:, _full.P_PSI] = a["psi"]
    P[:, _full.P_XI] = a["xi"]
    P[:, _full.P_ISEN] = 1.0 if wave_speed == "isentropic" else 0.0
    P[:, _full.P_C] = cl.manifold_flux_coefficient(a["cos1"], a["nu"], a["e"], a["c_hat"])
    H_v = cl.steady_depth(a["tan1"], a["alpha"], a["mu_w"], a["W"])
    P[:, _full.P_HREF] = np.maximum(H_v, 0.0)
    P[:, _full.P_DHV] = P[:, _full.P_HREF] - H_v
    return P


def flux_target(q0, q_inf):
    """|q0 - q_inf| / exp(1): t_flow is the first time |q - q_inf| falls to it (Euler's number)."""
    return abs(q0 - q_inf) / math.e


def arrest_floors(q0: float, H0: float, H_inf: float) -> tuple[float, float]:
    """(H_floor, q_floor): where the full model calls an arresting flow (H_inf = 0) stopped; 0 otherwise."""
    if H_inf > 0.0:
        return 0.0, 0.0
    return ARREST_FLOOR * H0, ARREST_FLOOR * q0


@dataclass(frozen=True)
class Start:
    """Where a run starts: time, flux, depth and mode (and the status of finding it, OK or a failure)."""

    t: float
    q: float
    H: float
    mode: int
    from_rest: bool = False  # times before ``t`` lie on the exact erosion branch from q = H = 0
    status: int = OK


def start(P: np.ndarray, q0: float, H0: float, t_wave: float, allow_erosion: bool, allow_deposition: bool) -> Start:
    """The start of the full model after a step: from rest (H0 = 0) on the exact erosion branch at
    ``FROM_REST_HANDOVER * t_wave``, else at t = 0 in the mode the sign of q - Q(H) gives."""
    kernels.announce("full")
    ctx = np.zeros(_full.N_CTX)
    ctx[_full.CTX_ALLOW_E], ctx[_full.CTX_ALLOW_D] = bool(allow_erosion), bool(allow_deposition)
    status = _full.start_state(float(q0), float(H0), FROM_REST_HANDOVER * float(t_wave), P, ctx)
    t0, q, H, mode = (ctx[k] for k in (_full.CTX_T0, _full.CTX_Q0, _full.CTX_H0, _full.CTX_MODE0))
    return Start(float(t0), float(q), float(H), int(mode), from_rest=bool(H0 <= 0.0), status=int(status))


def manifold_flux(H: float, P: np.ndarray) -> float:
    """Q(H): the flux on the sliding surface mu_b = alpha (Eq. 14 solved for q) at depth H, parameter vector P."""
    return float(_full.manifold_flux(float(H), P))


def manifold_coefficients(P: np.ndarray) -> tuple[float, float, float, float]:
    """(C, alpha, m, rate) of the slow manifold of parameter vector P: Q(H) = Q(H; C, alpha, m) of
    :func:`granular.closures.manifold_flux`, m = mu_w / W, rate = nu cos(phi1) m."""
    m = P[_full.P_MUW] / P[_full.P_W]
    return P[_full.P_C], P[_full.P_ALPHA], m, P[_full.P_NU] * P[_full.P_COS1] * m


@dataclass(frozen=True)
class Result:
    """One run of the full model: what it measured and the trajectory on the requested times.

    ``status`` is 0 (OK) or a failure code of :data:`granular.model.STATUS`; t_bed is the first time
    the state reached mu_b = alpha, t_arrest the time the flow stopped (NaN unless it arrests);
    ``n_eval_*`` count right-hand-side evaluations per mode. ``q``, ``H``, ``mode`` are on ``time``;
    before the start they are NaN (mode 0) unless the run started from rest.
    """

    status: int
    t_flow: float
    t_bed: float
    t_final: float
    q_final: float
    H_final: float
    n_steps: int
    n_switch: int
    n_eval_deposition: int
    n_eval_sliding: int
    n_eval_erosion: int
    t_arrest: float
    time: np.ndarray
    q: np.ndarray
    H: np.ndarray
    mode: np.ndarray

    @property
    def ok(self) -> bool:
        return self.status == OK


@dataclass(frozen=True)
class Problem:
    """A run of the full model set up once: parameter vector, start, flux target, allowed waves, floors.

    ``allow_erosion`` / ``allow_deposition`` select the bed waves (both False: the state stays on the
    sliding surface, the reduced model's trajectory); ``H_floor``/``q_floor`` > 0 stop an arresting
    flow (see :func:`arrest_floors`).
    """

    P: np.ndarray
    start: Start
    q_inf: float
    dq_target: float
    allow_erosion: bool
    allow_deposition: bool
    H_floor: float = 0.0
    q_floor: float = 0.0
    arrests: bool = False  # the final state is H = 0: the output is zero from t_arrest on
    rtol: float = 1e-8
    max_steps: int = DEFAULT_MAX_STEPS

    def integrate(self, times) -> Result:
        """Integrate from the start to the last of ``times`` (non-decreasing) with output there."""
        times = np.ascontiguousarray(times, dtype=float)
        call, buffers = self._compiled(times)
        ran = self.start.status == OK
        if ran:
            call()
        return self._result(ran, times, buffers)

    def timed_call(self, times) -> Callable[[], object]:
        """A function of no arguments that runs only the compiled integration (what CPU-time studies time);
        it returns the run's result vector, entries as in granular._full.KERNEL_OUTPUTS."""
        return self._compiled(np.ascontiguousarray(times, dtype=float))[0]

    def _compiled(self, times):
        kernels.announce("full")
        s = self.start
        later = times >= s.t
        sub_t = np.ascontiguousarray(times[later])
        traj = np.full((3, sub_t.size), np.nan)
        traj[_full.TRAJ_MODE] = 0.0
        res = np.empty(_full.N_RES)
        counts = np.zeros(3, dtype=np.int64)
        ctx = self._context(max(float(times[-1]), s.t))

        def call():
            _full.integrate(self.P, ctx, sub_t, traj, res, counts)
            return res

        return call, (later, traj, res, counts)

    def _context(self, t_end: float) -> np.ndarray:
        """The run's context vector (see granular._full.CTX_FIELDS): never stops early."""
        s = self.start
        ctx = np.zeros(_full.N_CTX)
        values = {
            _full.CTX_T0: s.t,
            _full.CTX_Q0: s.q,
            _full.CTX_H0: s.H,
            _full.CTX_MODE0: s.mode,
            _full.CTX_Q_INF: self.q_inf,
            _full.CTX_DQ_TARGET: self.dq_target,
            _full.CTX_ALLOW_E: bool(self.allow_erosion),
            _full.CTX_ALLOW_D: bool(self.allow_deposition),
            _full.CTX_H_FLOOR: self.H_floor,
            _full.CTX_Q_FLOOR: self.q_floor,
            _full.CTX_RTOL: self.rtol,
            _full.CTX_T_END: t_end,
            _full.CTX_MAX_STEPS: self.max_steps,
        }
        for k, v in values.items():
            ctx[k] = v
        return ctx

    def _result(self, ran: bool, times, buffers) -> Result:
        later, traj, res, counts = buffers
        q = np.full(times.size, np.nan)
        H = np.full(times.size, np.nan)
        mode = np.zeros(times.size, dtype=np.int64)
        if not ran:  # the start already failed
            s = self.start
            res[:] = (s.status, math.nan, math.nan, s.t, s.q, s.H, 0, 0, math.nan)
        got = dict(zip(_full.KERNEL_OUTPUTS, res.tolist(), strict=True))
        q[later], H[later] = traj[_full.TRAJ_Q], traj[_full.TRAJ_H]
        mode[later] = traj[_full.TRAJ_MODE]
        if self.start.from_rest:
            for j in np.flatnonzero(~later):
                q[j], H[j] = _full.erosion_branch(times[j], 0.0, 0.0, self.P)
            mode[~later] = MODE_EROSION
        t_arrest = got["t_arrest"]
        if self.arrests and t_arrest == t_arrest:  # arrested: depth zero from t_arrest on
            after = times > t_arrest
            q[after], H[after] = 0.0, 0.0
        int_fields = ("status", "n_steps", "n_switch")
        return Result(
            **{k: int(v) if k in int_fields else v for k, v in got.items()},
            n_eval_deposition=int(counts[0]), n_eval_sliding=int(counts[1]), n_eval_erosion=int(counts[2]),
            time=times, q=q, H=H, mode=mode,
        )  # fmt: skip


def step_problem(
    P: np.ndarray,
    q0: float,
    H0: float,
    q_inf: float,
    H_inf: float,
    t_wave: float,
    erosion: bool,
    *,
    rtol: float = 1e-8,
    max_steps: int = DEFAULT_MAX_STEPS,
) -> Problem:
    """The full model after a step of slope, from the steady state (q0, H0) to (q_inf, H_inf).

    ``erosion`` (the scene's regime) allows the bed wave of Eq. (19), else the flow wave of
    Eq. (20); ``t_wave`` (t_e or t_d) sets the hand-over time from rest.
    """
    allow_e, allow_d = bool(erosion), not erosion
    H_floor, q_floor = arrest_floors(q0, H0, H_inf)
    return Problem(
        P,
        start(P, q0, H0, t_wave, allow_e, allow_d),
        float(q_inf),
        flux_target(float(q0), float(q_inf)),
        allow_e,
        allow_d,
        H_floor,
        q_floor,
        arrests=bool(H_inf <= 0.0),
        rtol=float(rtol),
        max_steps=int(max_steps),
    )


def evaluate(a: dict[str, np.ndarray], scene: Scene, wave_speed: str, rtol: float, red: dict, t_wave: np.ndarray):
    """The full model's timescales on every sample of flat inputs ``a``, one compiled call.

    ``red`` is the reduced model on the same samples (:func:`granular.reduced.evaluate`: states and
    the run length it suggests), ``t_wave`` the scene's t_e or t_d. Each run stops once t_flow and
    t_bed are known on the sliding surface. Returns status, t_flow, t_bed, t_arrest, n_steps,
    n_switch and n_eval_{deposition,sliding,erosion}; status DID_NOT_RELAX_BEFORE_T_END (9) where t_flow
    was not reached.
    """
    kernels.announce("full")
    n = a["e"].size
    P = parameter_matrix(a, wave_speed)
    arrest = red["H_inf"] <= 0.0
    t_red = np.where(arrest, red["t_arrest"], red["t_flow"])
    erosion = scene.regime == "erosion"
    # contiguous copies: the reduced columns are strided views, and one array layout means one compiled
    # signature, so the cache built by granular.precompile serves every caller
    q0, H0, q_inf = (np.ascontiguousarray(red[k], dtype=float) for k in ("q0", "H0", "q_inf"))
    ctx = np.zeros((n, _full.N_CTX))  # the start columns are the kernel's to fill
    ctx[:, _full.CTX_Q_INF] = q_inf
    ctx[:, _full.CTX_DQ_TARGET] = flux_target(red["q0"], red["q_inf"])
    ctx[:, _full.CTX_ALLOW_E] = erosion
    ctx[:, _full.CTX_ALLOW_D] = not erosion
    ctx[:, _full.CTX_H_FLOOR] = np.where(arrest, ARREST_FLOOR * H0, 0.0)
    ctx[:, _full.CTX_Q_FLOOR] = np.where(arrest, ARREST_FLOOR * q0, 0.0)
    ctx[:, _full.CTX_RTOL] = rtol
    ctx[:, _full.CTX_T_END] = 50.0 * t_red + 100.0 * t_wave
    ctx[:, _full.CTX_MAX_STEPS] = _full.ENSEMBLE_MAX_STEPS
    ctx[:, _full.CTX_STOP_EARLY] = 1.0
    handover = np.ascontiguousarray(FROM_REST_HANDOVER * t_wave, dtype=float)
    out = np.zeros((n, _full.N_RES))
    counts = np.zeros((n, 3), dtype=np.int64)
    _full.full_kernel(q0, H0, handover, P, ctx, out, counts)
    col = {name: out[:, k] for k, name in enumerate(_full.KERNEL_OUTPUTS)}
    status = col["status"].astype(np.int8)
    status[(status == OK) & np.isnan(col["t_flow"])] = _full.DID_NOT_RELAX_BEFORE_T_END
    return {
        "status": status,
        "t_flow": col["t_flow"],
        "t_bed": col["t_bed"],
        "t_arrest": col["t_arrest"],
        "n_steps": col["n_steps"].astype(np.int64),
        "n_switch": col["n_switch"].astype(np.int64),
        "n_eval_deposition": counts[:, 0],
        "n_eval_sliding": counts[:, 1],
        "n_eval_erosion": counts[:, 2],
    }
