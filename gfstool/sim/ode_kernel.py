"""The compiled closed loop of a ``case: ode`` spec: one simulation per call, on the engine's integrators.

The integrated state is ``w = [x (n) | z (n_z) | q (n_q)]``: the plant's states, the continuous controller's
states (per stateful error channel its integral ``ie`` and derivative-filter state ``x_f``; none when the
controller is sampled, whose channel states are discrete) and the quadratures of the metrics,
``q = [int |e|, int e^2, int t |e|, int |u_j| (n_u), int u_j^2 (n_u)]`` with ``e = r - y``. The controller
block is ``u = sat(outputs(FIS(observe(y))))``: ``measure``, ``observe`` and ``outputs`` are cfuncs generated
from the spec's expressions (``gfstool.sim.ode_wiring``), the FIS is ``gfstool.fis.fast.fis_eval``.

Integrators (``OdeSettings.method``): ``dop853`` / ``rk45`` with the engine's tableaus (``gfstool.sim.rk``),
error norm (``gfstool.sim.stepping.error_norm``) and scipy's step control, on ``loop_rhs`` (``adaptive``,
``first_step``: the engine's ``adaptive_step`` / ``initial_step`` loops, which call the engine's own FIS block;
a jitted derivative passed through them made numba miss its disk cache in every process); ``rk4`` / ``euler``
fixed steps of ``dt``. A sampled controller (``ctl_dt`` > 0) is evaluated at ``t = k ctl_dt`` and held; the
steps end on every sample. Monitors run at every step end (adaptive steps: also at 7 points of the step's
cubic Hermite interpolant, the last band crossing refined by bisection on it): peak and trough of y, last time
outside the band, max |e|, max |x_i|; a state bound exceeded or a non-finite state ends a run (``BOUND``,
``NONFINITE``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
from numba.core import types
from numba.extending import overload

from gfstool.fis.fast import FastFis, fis_eval, fis_eval_table
from gfstool.sim.dense import dense_eval, hermite
from gfstool.sim import stepping
from gfstool.sim.rebind import rebind
from gfstool.sim.rk import DOP853_ERR_ORDER, DOP853_STAGES, RK45_ERR_ORDER, RK45_STAGES
from gfstool.sim.settings import M_RK45, ST_NONFINITE, ST_SMALL_STEP

jit = nb.njit(error_model="numpy", cache=True)
#: inlined where called (the closed-loop derivative runs in every stage); every array of a tuple that crosses a
#: function level, inlined or not, costs reference counts (~20 ns each, measured), hence the small ``Hot``
jit_inline = nb.njit(error_model="numpy", inline="always")

M_EULER = 4  # beside gfstool.sim.settings.M_DOP853, M_RK45, M_RK4 (M_ZOH is dop853 with a sampled controller)
T_FIS, T_PID, T_FUZZY_PID = 0, 1, 2
AW_NONE, AW_CLAMP, AW_BACKCALC = 0, 1, 2
OK, NONFINITE, BOUND, SMALL_STEP, MAX_STEPS = 0, 1, 2, 3, 4
# result row (res[q])
O_STATUS, O_TFAIL, O_TOUT, O_NFEV, O_NSTEP, O_NREJ, O_YMAX, O_YMIN, O_EMAX, O_EFIN, O_N = range(11)
# channel config columns: ints (derivative 1 = error, anti_windup, actuator, stateful), floats
CI_DERIV, CI_AW, CI_ACT, CI_STATE = range(4)
CF_NF, CF_TT, CF_LO, CF_HI = range(4)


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


@jit  # not inlined: numba 0.68 fails ("op-code null()") inlining the inlined table kernel chain into the stages
def _fis(C):
    """C.yout = FIS(C.xin): through the output table when the engine made one (a classic grid Mamdani FIS;
    the same numbers, gfstool.fis.fast.fis_eval_table), else fis_eval."""
    if C.tab.shape[0] > 0:
        fis_eval_table(C.fis, C.ip, C.cons, C.tab, C.xin, C.yout, C.work)
    else:
        fis_eval(C.fis, C.ip, C.op, C.cons, C.xin, C.yout, C.work)


@jit_inline
def fis_outputs(H, C, t, x):
    """FIS of the current C.E -> C.uraw (the plant inputs before saturation); C.xin holds the FIS inputs.
    (Arrays bound once: each read of a tuple's array field costs a reference count.)"""
    E, YE, yout = C.E, C.YE, C.yout
    C.observe(t, x, H.pc, E, C.xin)
    _fis(C)
    no = yout.shape[0]
    for o in range(no):
        YE[o] = yout[o]
    for k in range(E.shape[0]):
        YE[no + k] = E[k]
    C.outputs(t, x, H.pc, YE, C.uraw)


@jit_inline
def signals(H, C, t, x, e, mm):
    """measure at (t, x): H.m, C.E[0] = r, e[k] (errors) and mm[k] (what de differentiates) per channel."""
    H.measure(t, x, H.pc, H.m, H.m)
    C.E[0] = H.m[0]
    for k in range(e.shape[0]):
        yk = H.m[2 + 2 * k]
        e[k] = H.m[3 + 2 * k] - yk
        mm[k] = e[k] if C.ch_i[k, CI_DERIV] == 1 else -yk
        C.E[1 + 3 * k] = e[k]


@jit_inline
def _quadratures(t, u, H, dw):
    q = H.n + H.n_z
    nu = u.shape[0]
    ae = abs(H.m[0] - H.m[1])
    dw[q] = ae
    dw[q + 1] = ae * ae
    dw[q + 2] = t * ae
    for j in range(nu):
        dw[q + 3 + j] = abs(u[j])
        dw[q + 3 + nu + j] = u[j] * u[j]


@jit_inline
def held_rhs(t, w, u, H, dw):
    """Derivative of w at t with the input u held (a sampled controller): plant and quadratures."""
    H.measure(t, w, H.pc, H.m, H.m)
    H.plant(t, w, u, H.pc, dw)
    _quadratures(t, u, H, dw)
    return 0


@jit_inline
def cont_rhs(t, w, u, H, C, dw):
    """Derivative of w at t with the continuous controller running on w; u receives the saturated input
    (controller states' derivatives with conditional integration)."""
    n = H.n
    nu = u.shape[0]
    nch = C.ch_i.shape[0]
    e = np.empty(nch)
    mm = np.empty(nch)
    signals(H, C, t, w, e, mm)
    for k in range(nch):
        j = C.zidx[k]
        if j >= 0:
            ie = min(max(w[n + 2 * j], C.ch_f[k, CF_LO]), C.ch_f[k, CF_HI])
            nf = C.ch_f[k, CF_NF]
            C.E[2 + 3 * k] = 0.0 if math.isnan(nf) else nf * (mm[k] - w[n + 2 * j + 1])
            C.E[3 + 3 * k] = ie
    fis_outputs(H, C, t, w)
    for j in range(nu):
        u[j] = min(max(C.uraw[j], C.u_lo[j]), C.u_hi[j])
    for k in range(nch):
        j = C.zidx[k]
        if j >= 0:
            ie = w[n + 2 * j]
            d = e[k]
            a = C.ch_i[k, CI_ACT]
            if C.ch_i[k, CI_AW] == AW_CLAMP and a >= 0 and C.uraw[a] != u[a] and ie * e[k] >= 0:
                d = 0.0
            if (ie >= C.ch_f[k, CF_HI] and e[k] > 0) or (ie <= C.ch_f[k, CF_LO] and e[k] < 0):
                d = 0.0
            dw[n + 2 * j] = d
            nf = C.ch_f[k, CF_NF]
            dw[n + 2 * j + 1] = 0.0 if math.isnan(nf) else nf * (mm[k] - w[n + 2 * j + 1])
    H.plant(t, w, u, H.pc, dw)  # writes dw[:n] only
    _quadratures(t, u, H, dw)
    return 0


def loop_rhs(t, w, u, D, dw):
    """The closed-loop derivative: ``D`` is a ``Hot`` (the input u held) or a pair (Hot, Cold) (the continuous
    controller in the derivative); chosen when numba types the call."""


@overload(loop_rhs, inline="always")
def _loop_rhs(t, w, u, D, dw):
    if isinstance(D, types.BaseNamedTuple):
        return lambda t, w, u, D, dw: held_rhs(t, w, u, D, dw)
    return lambda t, w, u, D, dw: cont_rhs(t, w, u, D[0], D[1], dw)


# ------------------------------------------------------------------------------------ sampled controller

@jit
def tracking_time(tt, kp, ki, kd, dt):
    """gfstool.controllers.pid._tracking_time for one simulation."""
    if not math.isnan(tt):
        return tt
    ti = kp / ki if ki > 0 else np.inf
    td = kd / kp if kp > 0 else 0.0
    v = math.sqrt(ti * td) if td > 0 else ti
    return v if (math.isfinite(v) and v > 0) else dt


@jit
def pid_signals(zs, e, m, dt, nf, corr):
    """Candidate (e_int, e_der) of gfstool.controllers.pid.pid_signals; zs = (e_int, e_prev, e_der, u_unsat,
    excess)."""
    e_int = zs[0] + dt * (e + corr)
    de = m - zs[1]
    if math.isnan(nf):
        e_der = de / dt
    else:
        e_der = (zs[2] + nf * de) / (1.0 + nf * dt)
    return e_int, e_der


def _sample(H, C, st, t, x, zd, gains, U):
    """The sampled controller at (t, x): held input U (n_u,), discrete channel states zd (n_ch, 5) updated.
    gains (19,): [0:3] kp, ki, kd (pid) or the out_scale of Kp, Ki, Kd (fuzzy_pid); per FIS input i of a
    fuzzy_pid: offset [6 + i], scale [9 + i], signal [12 + i] (0 e, 1 ie, 2 de); per FIS output o its gain
    [15 + o]; [18] the controller's channel."""
    nch = C.ch_i.shape[0]
    nu = U.shape[0]
    dt = st.ctl_dt
    e = np.empty(nch)
    mm = np.empty(nch)
    signals(H, C, t, x, e, mm)
    if st.ctype == T_FIS:
        for k in range(nch):
            C.E[2 + 3 * k] = 0.0
            C.E[3 + 3 * k] = 0.0
            if C.ch_i[k, CI_STATE]:
                ie, de = pid_signals(zd[k], e[k], mm[k], dt, C.ch_f[k, CF_NF], 0.0)
                C.E[2 + 3 * k] = de
                C.E[3 + 3 * k] = min(max(ie, C.ch_f[k, CF_LO]), C.ch_f[k, CF_HI])
        fis_outputs(H, C, t, x)
        held = False
        for k in range(nch):
            a = C.ch_i[k, CI_ACT]
            if C.ch_i[k, CI_STATE] and C.ch_i[k, CI_AW] == AW_CLAMP and a >= 0:
                sat = min(max(C.uraw[a], C.u_lo[a]), C.u_hi[a])
                if sat != C.uraw[a] and abs(C.E[3 + 3 * k]) > abs(zd[k, 0]):
                    C.E[3 + 3 * k] = zd[k, 0]
                    held = True
        if held:
            fis_outputs(H, C, t, x)
        for j in range(nu):
            U[j] = min(max(C.uraw[j], C.u_lo[j]), C.u_hi[j])
        for k in range(nch):
            if C.ch_i[k, CI_STATE]:
                zd[k, 0] = C.E[3 + 3 * k]
                zd[k, 1] = mm[k]
                zd[k, 2] = C.E[2 + 3 * k]
        return
    # pid / fuzzy_pid on the controller's channel gains[18]
    k = int(gains[18])
    a = C.ch_i[k, CI_ACT]
    nf = C.ch_f[k, CF_NF]
    aw = C.ch_i[k, CI_AW]
    lo, hi = C.u_lo[a], C.u_hi[a]
    ek, mk = e[k], mm[k]
    if st.ctype == T_PID:
        kp, ki, kd = gains[0], gains[1], gains[2]
        corr = 0.0
        if aw == AW_BACKCALC:
            tt = tracking_time(C.ch_f[k, CF_TT], kp, ki, kd, dt)
            corr = zd[k, 4] / (ki * tt) if ki * tt > 0 else 0.0
        e_int, e_der = pid_signals(zd[k], ek, mk, dt, nf, corr)
    else:
        e_int, e_der = pid_signals(zd[k], ek, mk, dt, nf, 0.0)
        sig = (ek, e_int, e_der)
        for i in range(C.xin.shape[0]):  # FIS input i reads signal gains[12 + i] (0 e, 1 ie, 2 de)
            C.xin[i] = (sig[int(gains[12 + i])] + gains[6 + i]) / gains[9 + i]
        _fis(C)
        g = np.zeros(3)
        for o in range(C.yout.shape[0]):
            gi = int(gains[15 + o])
            g[gi] = gains[gi] * C.yout[o]
        kp, ki, kd = g[0], g[1], g[2]
        if aw == AW_BACKCALC:
            tt = tracking_time(C.ch_f[k, CF_TT], kp, ki, kd, dt)
            corr = zd[k, 4] / (ki * tt) if ki * tt > 0 else 0.0
            e_int, e_der = pid_signals(zd[k], ek, mk, dt, nf, corr)
    u = kp * ek + ki * e_int + kd * e_der
    if aw == AW_CLAMP:
        push = ki * ek
        if (u > hi and push > 0) or (u < lo and push < 0):
            e_int = zd[k, 0]
            u = kp * ek + ki * e_int + kd * e_der
    u_sat = min(max(u, lo), hi)
    C.E[2 + 3 * k] = e_der
    C.E[3 + 3 * k] = e_int
    for i in range(C.YE.shape[0] - C.E.shape[0]):
        C.YE[i] = 0.0
    for i in range(C.E.shape[0]):
        C.YE[C.YE.shape[0] - C.E.shape[0] + i] = C.E[i]
    C.outputs(t, x, H.pc, C.YE, C.uraw)
    C.uraw[a] = u_sat
    for j in range(nu):
        U[j] = min(max(C.uraw[j], C.u_lo[j]), C.u_hi[j])
    zd[k, 0] = e_int
    zd[k, 1] = mk
    zd[k, 2] = e_der
    zd[k, 3] = u
    zd[k, 4] = U[a] - u


#: the sampled controller, called from simulate_ode; inlined into gfstool.sim.ode_exact's kernel, which calls
#: nothing else per sample (the controller tuple crosses no function level there)
sample = jit(_sample)
sample_inline = jit_inline(_sample)


# ------------------------------------------------------------------------------------------- monitors

@jit_inline
def reset_outputs(out, xabs, n):
    """The per-run metric record before the first step: zeros, no peak seen yet, no band crossing yet."""
    for k in range(O_N):
        out[k] = 0.0
    out[O_YMAX] = -np.inf
    out[O_YMIN] = -np.inf
    out[O_TOUT] = -1.0
    for i in range(n):
        xabs[i] = 0.0


@jit_inline
def watch(H, t, w, band, r_final, bound, xabs, out):
    """Monitors at one point (t, w): y peak/trough, last time outside the band, |e| max, |x_i| max; returns
    the failure code (0 ok, NONFINITE, BOUND) of the plant state."""
    n = H.n
    H.measure(t, w, H.pc, H.m, H.m)
    r, y = H.m[0], H.m[1]
    ae = abs(r - y)
    out[O_YMAX] = max(out[O_YMAX], y - r_final)
    out[O_YMIN] = max(out[O_YMIN], r_final - y)
    out[O_EMAX] = max(out[O_EMAX], ae)
    out[O_EFIN] = ae
    if ae > band:
        out[O_TOUT] = t
    code = OK
    for i in range(n):
        if not math.isfinite(w[i]):
            return NONFINITE
        a = abs(w[i])
        xabs[i] = max(xabs[i], a)
        if a > bound[i]:
            code = BOUND
    return code


@jit_inline
def record(rec, nrec, t, w, u, C, ncols_x):
    """Row nrec of rec = (t, x, u, FIS inputs, E) when there is room."""
    if nrec < rec.shape[0]:
        c = 0
        rec[nrec, c] = t
        c += 1
        for i in range(ncols_x):
            rec[nrec, c] = w[i]
            c += 1
        for j in range(u.shape[0]):
            rec[nrec, c] = u[j]
            c += 1
        for i in range(C.xin.shape[0]):
            rec[nrec, c] = C.xin[i]
            c += 1
        for i in range(C.E.shape[0]):
            rec[nrec, c] = C.E[i]
            c += 1
        nrec += 1
    return nrec


@jit_inline
def _stage_rhs(D, t, y, dy, u):
    """loop_rhs in the argument order of gfstool.sim.stepping's steps."""
    loop_rhs(t, y, u, D, dy)


#: gfstool.sim.stepping's steps on loop_rhs (compile-time globals, not arguments: see the module)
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


@jit
def _crossing(H, t, h, w, F, band, lo, hi):
    """Last s in [lo, hi] (fractions of the step) where |r - y| > band on the step's interpolant (outside at
    lo, inside at hi): bisection; returns that time."""
    wx = np.empty(H.n)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        for i in range(H.n):
            wx[i] = dense_eval(F, w, i, mid)
        H.measure(t + mid * h, wx, H.pc, H.m, H.m)
        if abs(H.m[0] - H.m[1]) > band:
            lo = mid
        else:
            hi = mid
    return t + lo * h


@nb.njit(nogil=True, error_model="numpy", cache=True)
def simulate_ode(D, H, C, st, tab, w0, zd, gains, band, r_final, bound, out, xabs, wfin, rec):
    """One closed loop from w0 over [0, st.t_end] (see the module); fills out (O_N,), xabs (n,), wfin (m,) and
    up to rec.shape[0] rows of rec; returns the number of rows."""
    m = w0.shape[0]
    n = H.n
    nu = C.u_lo.shape[0]
    method = st.method
    adapt = method != 2 and method != M_EULER  # M_RK4 = 2
    sampled = st.ctl_dt > 0.0
    if method == M_RK45:
        Am, Bm, Cm, ns, order = tab.A45, tab.B45, tab.C45, RK45_STAGES, RK45_ERR_ORDER
    else:
        Am, Bm, Cm, ns, order = tab.A, tab.B, tab.C, DOP853_STAGES, DOP853_ERR_ORDER
    if not adapt:
        ns = 4
    expo = -1.0 / (order + 1)
    w = w0.copy()
    wn = np.empty(m)
    tmp = np.empty(m)
    f1 = np.empty(m)
    u1 = np.empty(nu)
    K = np.zeros((16, m))
    Us = np.zeros((16, nu))
    F = np.zeros((7, m))
    uh = np.zeros(nu)
    reset_outputs(out, xabs, n)
    status = OK
    t = 0.0
    nfev = nstep = nrej = 0
    nch = C.ch_i.shape[0]
    e0 = np.empty(nch)
    m0 = np.empty(nch)
    signals(H, C, t, w[:n].copy(), e0, m0)
    for k in range(nch):  # no derivative kick: the filter and the previous sample start at the signal
        zd[k, 1] = m0[k]
        if C.zidx[k] >= 0:
            w[n + 2 * C.zidx[k] + 1] = m0[k]
    if sampled:
        sample(H, C, st, t, w[:n].copy(), zd, gains, uh)
    loop_rhs(t, w, uh, D, K[0])
    nfev += 1
    status = watch(H, t, w, band, r_final, bound, xabs, out)
    if status != OK:
        out[O_TFAIL] = 0.0
    nrec = record(rec, np.int64(0), t, w, uh, C, n)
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
                    out[O_TOUT] = _crossing(H, t, h, w, F, band, (j - 1) / 8.0, j / 8.0)
                prev_out = now_out
                if status != OK:
                    out[O_TFAIL] = t + j / 8.0 * h
                    break
            if status != OK:
                break
            was = out[O_TOUT]
            status = watch(H, t_new, wn, band, r_final, bound, xabs, out)
            if prev_out and out[O_TOUT] == was:
                out[O_TOUT] = _crossing(H, t, h, w, F, band, 7.0 / 8.0, 1.0)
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
    out[O_STATUS] = status
    out[O_NFEV] = nfev
    out[O_NSTEP] = nstep
    out[O_NREJ] = nrej
    if status == OK:
        out[O_TFAIL] = np.nan
    for i in range(m):
        wfin[i] = w[i]
    return nrec
