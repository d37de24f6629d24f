"""Runge-Kutta steps of the closed loop, one implementation for both engines: scipy's initial step, explicit
stages, the classic RK4 step and one accepted step of an adaptive embedded pair (DOP853 or RK45: same tableau,
error norm and step control as ``scipy.integrate.solve_ivp``), the controller evaluated inside every stage.

The steps take the closed loop's derivative as ``D``, evaluated by ``stage_rhs(D, t, y, dy, u)``. Here ``D`` is
the two-cart engine's ``(ctl, rhs, pp, hold, uh)`` (``gfstool.sim.control.derivative``); the ``case: ode``
engine calls the same functions rebound onto its own ``stage_rhs`` (``gfstool.sim.ode_kernel``, through
``gfstool.sim.rebind``: the derivative is a compile-time global, never an argument, so that numba types it
once and keeps its disk cache). The wrappers ``initial_step`` / ``adaptive_step`` / ``rk4_step`` keep the
two-cart driver's signatures (``gfstool.sim.phases`` stubs them by name).

Arrays: y, ynew, ytmp (n,); K (16, n) stage derivatives, U (16, n_u) the inputs used in them; K[0], U[0] hold
f and u at (t, y) on entry; a step leaves f and u at its end in K[ns], U[ns].
"""

from __future__ import annotations

import math

import numpy as np

from gfstool.sim.control import derivative, jit, jit_inline
from gfstool.sim.rk import DOP853_ERR_ORDER, DOP853_STAGES, MAX_FACTOR, MIN_FACTOR, RK45_ERR_ORDER, RK45_STAGES, \
    SAFETY
from gfstool.sim.settings import M_RK45, ST_NONFINITE, ST_OK, ST_SMALL_STEP


@jit_inline
def stage_rhs(D, t, y, dy, u):
    """The two-cart engine's closed-loop derivative dy (n,) at (t, y); u (n_u,) receives the input used.
    D = (ctl, rhs, pp, hold, uh) (not led by the function rhs: numba would type the tuple as one of functions)."""
    ctl, rhs, pp, hold, uh = D
    derivative(rhs, ctl, pp, t, y, dy, u, hold, uh)


# ------------------------------------------------------------------------------------ pure pieces

@jit_inline
def combine(y, h, K, b, nb, out):
    """out (n,) = y + h sum_{j < nb} b[j] K[j]: a stage's point (b a row of A) or the step's end (b = B)."""
    for i in range(y.shape[0]):
        acc = 0.0
        for j in range(nb):
            acc += K[j, i] * b[j]
        out[i] = y[i] + h * acc


@jit_inline
def all_finite(y):
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return False
    return True


@jit_inline
def step_factor(en, expo, rejected):
    """scipy's factor on |h| after a trial step of error norm en (expo = -1 / (error order + 1)): the next
    step's after an accepted one (en < 1; not above 1 after a rejection in the same step), else the retry's."""
    if en < 1.0:
        factor = MAX_FACTOR if en == 0.0 else min(MAX_FACTOR, SAFETY * en ** expo)
        return min(1.0, factor) if rejected else factor
    return max(MIN_FACTOR, SAFETY * en ** expo)


@jit
def pair(tab, method):
    """(A, B, C, stages, error order) of the method's Runge-Kutta pair (DOP853 for every method but RK45)."""
    if method == M_RK45:
        return tab.A45, tab.B45, tab.C45, RK45_STAGES, RK45_ERR_ORDER
    return tab.A, tab.B, tab.C, DOP853_STAGES, DOP853_ERR_ORDER


@jit
def initial_guess(y0, f0, length, rtol, atol, y1):
    """The first half of scipy's select_initial_step: (h0, d1), and y1 = y0 + h0 f0 where the trial derivative
    is to be evaluated (y0, f0, y1 (n,); length = |t_bound - t0| > 0)."""
    n = y0.shape[0]
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol + abs(y0[i]) * rtol
        d0 += (y0[i] / sc) ** 2
        d1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, length)
    for i in range(n):
        y1[i] = y0[i] + h0 * f0[i]
    return h0, d1


@jit
def initial_finish(y0, f0, f1, h0, d1, length, max_step, order, rtol, atol):
    """The second half: the step from the derivative f1 at y0 + h0 f0 (initial_guess)."""
    n = y0.shape[0]
    d2 = 0.0
    for i in range(n):
        sc = atol + abs(y0[i]) * rtol
        d2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    return min(100 * h0, h1, length, max_step)


@jit
def error_norm(method, tab, K, ns, y, ynew, h, rtol, atol):
    """scipy's error norm of the step y -> ynew: RK45's RMS of h E K, DOP853's blend of its 5th and 3rd order
    estimates."""
    n = y.shape[0]
    if method == M_RK45:
        en = 0.0
        for i in range(n):
            sc = atol + max(abs(y[i]), abs(ynew[i])) * rtol
            e = 0.0
            for j in range(ns + 1):
                e += K[j, i] * tab.E45[j]
            en += (e * h / sc) ** 2
        return math.sqrt(en / n)
    e5 = 0.0
    e3 = 0.0
    for i in range(n):
        sc = atol + max(abs(y[i]), abs(ynew[i])) * rtol
        a5 = 0.0
        a3 = 0.0
        for j in range(ns + 1):
            a5 += K[j, i] * tab.E5[j]
            a3 += K[j, i] * tab.E3[j]
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * n)


@jit
def add_effort(effort, Bm, U, ns, h):
    """effort (n_u,) += h * sum_k Bm[k] |U[k]|: the step's own quadrature of |u|."""
    for j in range(effort.shape[0]):
        acc = 0.0
        for k in range(ns):
            acc += Bm[k] * abs(U[k, j])
        effort[j] += h * acc


# ------------------------------------------------------------------------- steps on stage_rhs(D, ...)

@jit
def first_step(D, t0, y0, f0, t_bound, max_step, order, rtol, atol, u, y1, f1):
    """scipy's select_initial_step (Hairer, Norsett, Wanner II.4): one extra evaluation (input into u)."""
    length = abs(t_bound - t0)
    if length == 0.0:
        return 0.0
    h0, d1 = initial_guess(y0, f0, length, rtol, atol, y1)
    stage_rhs(D, t0 + h0, y1, f1, u)
    return initial_finish(y0, f0, f1, h0, d1, length, max_step, order, rtol, atol)


@jit
def stages(D, t, y, h, A, C, K, U, s_from, s_to, ytmp):
    """Stages s_from..s_to-1 of an explicit RK step (K[0] and U[0] hold f and u at (t, y))."""
    for s in range(s_from, s_to):
        combine(y, h, K, A[s], s, ytmp)
        stage_rhs(D, t + C[s] * h, ytmp, K[s], U[s])


@jit_inline
def rk4(D, t, y, h, K, U, ytmp, ynew):
    """The classic RK4 step of size h from (t, y) (K[0] = f there): stages K[1..3], U[1..3], the end in ynew."""
    n = y.shape[0]
    for i in range(n):
        ytmp[i] = y[i] + 0.5 * h * K[0, i]
    stage_rhs(D, t + 0.5 * h, ytmp, K[1], U[1])
    for i in range(n):
        ytmp[i] = y[i] + 0.5 * h * K[1, i]
    stage_rhs(D, t + 0.5 * h, ytmp, K[2], U[2])
    for i in range(n):
        ytmp[i] = y[i] + h * K[2, i]
    stage_rhs(D, t + h, ytmp, K[3], U[3])
    for i in range(n):
        ynew[i] = y[i] + h / 6.0 * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])


@jit_inline
def embedded_step(D, method, tab, Am, Bm, Cm, ns, expo, t, y, h_abs, t_bound, max_step, rtol, atol, K, U, ytmp,
                  ynew):
    """One accepted step of the embedded pair (Am, Bm, Cm) from (t, y), rejecting and shrinking as scipy does.
    Returns (status, h, t_new, h_abs for the next step, nfev, nrej); status ST_OK, ST_SMALL_STEP or
    ST_NONFINITE. (t_new is t + h_abs or t_bound exactly, and h = t_new - t.)"""
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    if h_abs > max_step:
        h_abs = max_step
    elif h_abs < min_step:
        h_abs = min_step
    rejected = False
    first = np.int64(1)  # stage 0 is f at (t, y); np.int64: a literal 1 would be its own specialisation
    nfev = 0
    nrej = 0
    while True:
        if h_abs < min_step:
            return ST_SMALL_STEP, 0.0, t, h_abs, nfev, nrej
        t_new = min(t + h_abs, t_bound)
        h = t_new - t
        h_abs = abs(h)
        stages(D, t, y, h, Am, Cm, K, U, first, ns, ytmp)
        combine(y, h, K, Bm, ns, ynew)
        stage_rhs(D, t + h, ynew, K[ns], U[ns])
        nfev += ns
        if not all_finite(ynew):
            return ST_NONFINITE, h, t_new, h_abs, nfev, nrej
        en = error_norm(method, tab, K, ns, y, ynew, h, rtol, atol)
        if en < 1.0:
            return ST_OK, h, t_new, h_abs * step_factor(en, expo, rejected), nfev, nrej
        h_abs *= step_factor(en, expo, rejected)
        rejected = True
        nrej += 1


# ------------------------------------------------------------ the two-cart driver's entries (phases)

@jit
def initial_step(rhs, ctl, pp, t0, y0, f0, t_bound, max_step, order, rtol, atol, hold, uh, y1, f1, u1):
    """first_step on the two-cart engine's closed loop."""
    return first_step((ctl, rhs, pp, hold, uh), t0, y0, f0, t_bound, max_step, order, rtol, atol, u1, y1, f1)


@jit
def rk4_step(rhs, ctl, pp, t, y, h, K, U, ns, ytmp, ynew, effort):
    """One classic RK4 step of size h (stages in K[0..3], the end in K[ns]); adds its effort quadrature."""
    D = (ctl, rhs, pp, False, U[0])
    rk4(D, t, y, h, K, U, ytmp, ynew)
    stage_rhs(D, t + h, ynew, K[ns], U[ns])
    for j in range(effort.shape[0]):
        effort[j] += h / 6.0 * (abs(U[0, j]) + 2.0 * abs(U[1, j]) + 2.0 * abs(U[2, j]) + abs(U[3, j]))


@jit
def adaptive_step(rhs, ctl, pp, method, tab, Am, Bm, Cm, ns, expo, t, y, h_abs, t_bound, max_step, rtol, atol,
                  K, U, ytmp, ynew, hold, uh):
    """embedded_step on the two-cart engine's closed loop (the held input uh when ``hold``)."""
    return embedded_step((ctl, rhs, pp, hold, uh), method, tab, Am, Bm, Cm, ns, expo, t, y, h_abs, t_bound,
                         max_step, rtol, atol, K, U, ytmp, ynew)
