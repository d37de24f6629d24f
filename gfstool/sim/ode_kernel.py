"""The compiled closed loop of a ``case: ode`` spec: one simulation per call, on the engine's integrators.

The integrated state is ``w = [x (n) | z (n_z) | q (n_q)]``: the plant's states, the continuous controller's
states (per stateful error channel its integral ``ie`` and derivative-filter state ``x_f``; none when the
controller is sampled, whose channel states are discrete) and the quadratures of the metrics,
``q = [int |e|, int e^2, int t |e|, int |u_j| (n_u), int u_j^2 (n_u)]`` with ``e = r - y``. The controller
block and the closed-loop derivative ``loop_rhs`` are ``gfstool.sim.ode_control``, the monitors and recorded
rows ``gfstool.sim.ode_monitors`` (their names are re-exported here).

Integrators (``OdeSettings.method``): ``dop853`` / ``rk45`` / ``rk4`` are ``gfstool.sim.stepping``'s steps
(the engine's tableaus, error norm and scipy's step control) rebound onto ``loop_rhs`` (``gfstool.sim.rebind``:
the derivative is a compile-time global of the copies; passed as an argument, a jitted derivative made numba
miss its disk cache in every process); ``euler`` a fixed step of ``dt``, as ``rk4``. A sampled controller
(``ctl_dt`` > 0) is evaluated at ``t = k ctl_dt`` and held; the steps end on every sample. Monitors run at
every step end (adaptive steps: also at 7 points of the step's cubic Hermite interpolant).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from gfstool.fis.fast import FastFis
from gfstool.sim import stepping
from gfstool.sim.dense import dense_eval, hermite
from gfstool.sim.ode_control import (AW_BACKCALC, AW_CLAMP, AW_NONE, CF_HI, CF_LO, CF_NF, CF_TT,  # noqa: F401
                                     CI_ACT, CI_AW, CI_DERIV, CI_STATE, T_FIS, T_FUZZY_PID, T_PID, cont_rhs,
                                     fis_outputs, held_rhs, jit, jit_inline, loop_rhs, pid_signals, sample,
                                     sample_inline, signals, tracking_time)
from gfstool.sim.ode_monitors import (BOUND, MAX_STEPS, NONFINITE, O_EFIN, O_EMAX, O_N, O_NFEV,  # noqa: F401
                                      O_NREJ, O_NSTEP, O_STATUS, O_TFAIL, O_TOUT, O_YMAX, O_YMIN, OK, SMALL_STEP,
                                      band_crossing, record, reset_outputs, watch)
from gfstool.sim.rebind import rebind
from gfstool.sim.settings import M_RK4, ST_NONFINITE, ST_SMALL_STEP

M_EULER = 4  # beside gfstool.sim.settings.M_DOP853, M_RK45, M_RK4 (M_ZOH is dop853 with a sampled controller)


class OdeSettings(NamedTuple):
    method: int
    rtol: float
    atol: float
    dt: float  # fixed step (rk4, euler)
    t_end: float
    max_step: float
    max_steps: int
    ctl_dt: float  # controller sample period; 0 = continuous
    ctype: int  # T_FIS, T_PID, T_FUZZY_PID
    rec_dt: float  # recorded rows at t = k rec_dt (and t_end); 0 = none
    band_t: float  # the settling band is watched from here on (0)


class Hot(NamedTuple):
    """What the held-input derivative needs (small: every array of a tuple crossing a function level costs
    reference counts, ~20 ns each per call, measured; see docs/benchmarks.md)."""

    measure: object
    plant: object
    pc: np.ndarray  # (n_c,) params, gains, scales, reference selector
    m: np.ndarray  # scratch: measure (2 + 2 n_ch)
    n: int
    n_z: int


class Cold(NamedTuple):
    """The controller of one simulation: wiring cfuncs, FIS, channels and scratch."""

    observe: object
    outputs: object
    fis: FastFis
    ip: np.ndarray
    op: np.ndarray
    cons: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray
    ch_i: np.ndarray  # (n_ch, 4) int64
    ch_f: np.ndarray  # (n_ch, 4)
    zidx: np.ndarray  # (n_ch,) int64 index of the channel's (ie, x_f) pair in z, -1 none
    E: np.ndarray  # (1 + 3 n_ch) r, then (e, de, ie) per channel
    xin: np.ndarray
    yout: np.ndarray
    YE: np.ndarray  # (n_out + 1 + 3 n_ch)
    uraw: np.ndarray
    work: np.ndarray
    tab: np.ndarray  # (Mo, N) the output MFs on the grid (gfstool.fis.fast.output_table), (0, 0) when unused


# ------------------------------------------------------------------ gfstool.sim.stepping on loop_rhs

@jit_inline
def _stage_rhs(D, t, y, dy, u):
    """loop_rhs in the argument order of gfstool.sim.stepping's steps."""
    loop_rhs(t, y, u, D, dy)


_ON_LOOP = {stepping.stage_rhs: _stage_rhs}
_memo: dict = {}
_embedded_step = rebind(stepping.embedded_step, _ON_LOOP, _memo)
first_step = rebind(stepping.first_step, _ON_LOOP, _memo)
_rk4 = rebind(stepping.rk4, _ON_LOOP, _memo)


@jit
def fixed_step(D, method, t, w, h, K, U, tmp, wn):
    """One rk4 or euler step of loop_rhs from (t, w) (K[0] = f at (t, w) on entry, U[1..3] the held input)
    into wn; returns the evaluations spent."""
    if method == M_EULER:
        for i in range(w.shape[0]):
            wn[i] = w[i] + h * K[0, i]
        return 1
    _rk4(D, t, w, h, K, U, tmp, wn)
    return 4  # counted with K[0], as the engine always has (O_NFEV unchanged)


@jit
def adaptive(D, method, tab, Am, Bm, Cm, ns, expo, t, w, h_abs, t_bound, max_step, rtol, atol, K, U, tmp, wn):
    """One accepted step of the embedded pair from (t, w) (gfstool.sim.stepping.embedded_step on loop_rhs).
    Returns (code OK / SMALL_STEP / NONFINITE, h, t_new, next h_abs, nfev, nrej)."""
    code, h, t_new, h_abs, nfev, nrej = _embedded_step(D, method, tab, Am, Bm, Cm, ns, expo, t, w, h_abs, t_bound,
                                                       max_step, rtol, atol, K, U, tmp, wn)
    if code == ST_NONFINITE:
        code = NONFINITE
    elif code == ST_SMALL_STEP:
        code = SMALL_STEP
    return code, h, t_new, h_abs, nfev, nrej


# ------------------------------------------------------------------------------ the integration loop

@jit_inline
def _start(D, H, C, st, w, zd, gains, uh, K, band, r_final, bound, xabs, out, rec):
    """t = 0: the record reset, no derivative kick (each channel's filter state and previous sample start at
    its signal), the first sample, K[0] = f(0, w), the first monitors and row. Returns (status, rows)."""
    n = H.n
    t = 0.0
    reset_outputs(out, xabs, n)
    nch = C.ch_i.shape[0]
    e0 = np.empty(nch)
    m0 = np.empty(nch)
    signals(H, C, t, w[:n].copy(), e0, m0)
    for k in range(nch):
        zd[k, 1] = m0[k]
        if C.zidx[k] >= 0:
            w[n + 2 * C.zidx[k] + 1] = m0[k]
    if st.ctl_dt > 0.0:
        sample(H, C, st, t, w[:n].copy(), zd, gains, uh)
    loop_rhs(t, w, uh, D, K[0])
    status = watch(H, t, w, band, r_final, bound, xabs, out)
    if status != OK:
        out[O_TFAIL] = 0.0
    return status, record(rec, np.int64(0), t, w, uh, C, n)


@jit_inline
def _finish(out, status, nfev, nstep, nrej, w, wfin):
    out[O_STATUS] = status
    out[O_NFEV] = nfev
    out[O_NSTEP] = nstep
    out[O_NREJ] = nrej
    if status == OK:
        out[O_TFAIL] = np.nan
    for i in range(w.shape[0]):
        wfin[i] = w[i]


@nb.njit(nogil=True, error_model="numpy", cache=True)
def simulate_ode(D, H, C, st, tab, w0, zd, gains, band, r_final, bound, out, xabs, wfin, rec):
    """One closed loop from w0 over [0, st.t_end] (see the module); fills out (O_N,), xabs (n,), wfin (m,) and
    up to rec.shape[0] rows of rec; returns the number of rows."""
    m = w0.shape[0]
    n = H.n
    nu = C.u_lo.shape[0]
    method = st.method
    adapt = method != M_RK4 and method != M_EULER
    sampled = st.ctl_dt > 0.0
    Am, Bm, Cm, ns, order = stepping.pair(tab, method)
    if not adapt:
        ns = 4
    expo = -1.0 / (order + 1)
    w = w0.copy()
    wn, tmp, f1, u1 = np.empty(m), np.empty(m), np.empty(m), np.empty(nu)
    K, Us, F, uh = np.zeros((16, m)), np.zeros((16, nu)), np.zeros((7, m)), np.zeros(nu)
    status, nrec = _start(D, H, C, st, w, zd, gains, uh, K, band, r_final, bound, xabs, out, rec)
    t = 0.0
    nfev = 1
    nstep = nrej = 0
    hold_steps = int(round(st.ctl_dt / st.dt)) if (sampled and not adapt) else 0
    K_steps = int(round(st.t_end / st.dt)) if not adapt else 0
    rec_every = int(round(st.rec_dt / st.dt)) if (not adapt and st.rec_dt > 0) else 0
    g_next = 1  # next recorded grid row (adapt)
    h_abs = 0.0
    if adapt:
        t_first = min(st.t_end, st.ctl_dt) if sampled else st.t_end
        u1[:] = uh
        h_abs = first_step(D, t, w, K[0], t_first, st.max_step, order, st.rtol, st.atol, u1, tmp, f1)
        nfev += 1
    k_s = 1
    kstep = 0
    while status == OK and t < st.t_end:
        if adapt:
            t_bound = min(k_s * st.ctl_dt, st.t_end) if sampled else st.t_end
            for r in range(16):  # the held input in every stage (a continuous controller overwrites it)
                for j in range(nu):
                    Us[r, j] = uh[j]
            code, h, t_new, h_abs, nf, nr = adaptive(D, method, tab, Am, Bm, Cm, ns, expo, t, w, h_abs, t_bound,
                                                     st.max_step, st.rtol, st.atol, K, Us, tmp, wn)
            nfev += nf
            nrej += nr
            if code != OK:
                status = code
                break
        else:
            h = st.dt
            for r in range(1, 4):  # the held input in every stage (a continuous controller overwrites it)
                for j in range(nu):
                    Us[r, j] = uh[j]
            nfev += fixed_step(D, method, t, w, h, K, Us, tmp, wn)
            kstep += 1
            t_new = kstep * st.dt
            loop_rhs(t_new, wn, uh, D, K[ns])
            nfev += 1
        nstep += 1
        if nstep > st.max_steps:
            status = MAX_STEPS
            break
        if adapt:  # monitors inside the step, on its cubic Hermite interpolant
            hermite(F, w, wn, K[0], K[ns], h)
            prev_out = out[O_TOUT] == t
            for j in range(1, 8):
                for i in range(m):
                    tmp[i] = dense_eval(F, w, i, j / 8.0)
                was = out[O_TOUT]
                status = watch(H, t + j / 8.0 * h, tmp, band, r_final, bound, xabs, out)
                now_out = out[O_TOUT] != was
                if prev_out and not now_out:
                    out[O_TOUT] = band_crossing(H, t, h, w, F, band, (j - 1) / 8.0, j / 8.0)
                prev_out = now_out
                if status != OK:
                    out[O_TFAIL] = t + j / 8.0 * h
                    break
            if status != OK:
                break
            was = out[O_TOUT]
            status = watch(H, t_new, wn, band, r_final, bound, xabs, out)
            if prev_out and out[O_TOUT] == was:
                out[O_TOUT] = band_crossing(H, t, h, w, F, band, 7.0 / 8.0, 1.0)
            while st.rec_dt > 0 and g_next * st.rec_dt < t_new and nrec < rec.shape[0]:
                s = (g_next * st.rec_dt - t) / h
                for i in range(m):
                    tmp[i] = dense_eval(F, w, i, s)
                if not sampled:
                    loop_rhs(g_next * st.rec_dt, tmp, u1, D, f1)
                    nrec = record(rec, nrec, g_next * st.rec_dt, tmp, u1, C, n)
                else:
                    nrec = record(rec, nrec, g_next * st.rec_dt, tmp, uh, C, n)
                g_next += 1
        else:
            status = watch(H, t_new, wn, band, r_final, bound, xabs, out)
        t = t_new
        for i in range(m):
            w[i] = wn[i]
            K[0, i] = K[ns, i]
        if status != OK:
            out[O_TFAIL] = t
            break
        if sampled and ((adapt and t == t_bound and t < st.t_end) or (hold_steps and kstep % hold_steps == 0)):
            sample(H, C, st, t, w[:n].copy(), zd, gains, uh)
            loop_rhs(t, w, uh, D, K[0])
            nfev += 1
            k_s += 1
        if adapt:
            if st.rec_dt > 0 and (abs(t - g_next * st.rec_dt) <= 1e-9 * st.rec_dt or t >= st.t_end):
                if sampled:
                    nrec = record(rec, nrec, t, w, uh, C, n)
                else:
                    loop_rhs(t, w, u1, D, f1)
                    nrec = record(rec, nrec, t, w, u1, C, n)
                g_next += 1
        elif rec_every and (kstep % rec_every == 0 or kstep == K_steps):
            nrec = record(rec, nrec, t, w, uh, C, n)
        if not adapt and kstep >= K_steps:
            break
    _finish(out, status, nfev, nstep, nrej, w, wfin)
    return nrec
