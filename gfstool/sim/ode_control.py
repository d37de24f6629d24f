"""The controller block of the ``case: ode`` closed loop (``gfstool.sim.ode_kernel``): its derivative in every
Runge-Kutta stage and its sampled form.

``u = sat(outputs(FIS(observe(y))))``: ``measure``, ``observe`` and ``outputs`` are cfuncs generated from the
spec's expressions (``gfstool.sim.ode_wiring``), the FIS is ``gfstool.fis.fast.fis_eval``. ``loop_rhs`` is the
closed-loop derivative of ``w = [x | z | q]`` (see ``ode_kernel``): with the input held (a sampled controller,
``held_rhs``) or with the continuous controller evaluated on w (``cont_rhs``: the channel states' derivatives
with conditional integration). ``sample`` is the sampled FIS, PID or FIS-scheduled PID at one instant, the
discrete channel states updated (the rules of ``gfstool.controllers.pid``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba.core import types
from numba.extending import overload

from gfstool.fis.fast import fis_eval, fis_eval_table
from gfstool.sim.rebind import rebind

jit = nb.njit(error_model="numpy", cache=True)
#: inlined where called (the closed-loop derivative runs in every stage); every array of a tuple that crosses a
#: function level, inlined or not, costs reference counts (~20 ns each, measured), hence the small ``Hot``
jit_inline = nb.njit(error_model="numpy", inline="always")

T_FIS, T_PID, T_FUZZY_PID = 0, 1, 2
AW_NONE, AW_CLAMP, AW_BACKCALC = 0, 1, 2
# channel config columns: ints (derivative 1 = error, anti_windup, actuator, stateful), floats
CI_DERIV, CI_AW, CI_ACT, CI_STATE = range(4)
CF_NF, CF_TT, CF_LO, CF_HI = range(4)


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


def _sample(H, C, st, t, x, zd, gains, U, e, mm, g):
    """The sampled controller at (t, x): held input U (n_u,), discrete channel states zd (n_ch, 5) updated.
    gains (19,): [0:3] kp, ki, kd (pid) or the out_scale of Kp, Ki, Kd (fuzzy_pid); per FIS input i of a
    fuzzy_pid: offset [6 + i], scale [9 + i], signal [12 + i] (0 e, 1 ie, 2 de); per FIS output o its gain
    [15 + o]; [18] the controller's channel. Scratch (allocates nothing): e, mm (n_ch,), g (3,)."""
    nch = C.ch_i.shape[0]
    nu = U.shape[0]
    dt = st.ctl_dt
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
        g[0] = g[1] = g[2] = 0.0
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


sample_inline = jit_inline(_sample)
#: ``sample_inline`` for gfstool.sim.ode_exact's kernel, which numba compiles without reference counts (NRT
#: off: it allocates nothing); its FIS call too, explicitly (a callee inherits the caller's NRT flag only when
#: the caller compiles it, not when it was loaded from the cache for another caller first)
sample_free = rebind(sample_inline, {_fis: nb.njit(error_model="numpy", _nrt=False)(_fis.py_func)})


@jit
def sample(H, C, st, t, x, zd, gains, U):
    """``_sample`` with its scratch allocated (one array): the sampled controller called from simulate_ode."""
    nch = C.ch_i.shape[0]
    w = np.empty(2 * nch + 3)
    sample_inline(H, C, st, t, x, zd, gains, U, w[:nch], w[nch:2 * nch], w[2 * nch:])
