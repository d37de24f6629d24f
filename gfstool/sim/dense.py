"""Dense output of an accepted step and the searches on it (monitors of ``gfstool.sim.driver``).

F (7, n) holds the interpolant of the step y0 -> y1 over x in [0, 1] in scipy's Dop853DenseOutput nesting:
DOP853's 7th-order one (three extra stages), or a cubic Hermite in its first three rows (RK45, RK4).
"""

from __future__ import annotations

import numpy as np

from gfstool.sim.control import jit
from gfstool.sim.stepping import stages


@jit
def dense_eval(F, y0, i, x):
    """Component i of the dense output at x in [0, 1] (scipy's Dop853DenseOutput nesting)."""
    m = F.shape[0]
    v = 0.0
    for k in range(m):
        v += F[m - 1 - k, i]
        if k % 2 == 0:
            v *= x
        else:
            v *= 1.0 - x
    return v + y0[i]


@jit
def max_on_step(F, y0, i):
    """Maximum of component i of the interpolant on [0, 1]: coarse scan then golden-section refinement."""
    best = -np.inf
    kb = 0
    for k in range(17):
        v = dense_eval(F, y0, i, k / 16.0)
        if v > best:
            best = v
            kb = k
    a = max(0.0, (kb - 1) / 16.0)
    b = min(1.0, (kb + 1) / 16.0)
    g = 0.6180339887498949
    c = b - g * (b - a)
    d = a + g * (b - a)
    fc = dense_eval(F, y0, i, c)
    fd = dense_eval(F, y0, i, d)
    for _ in range(50):
        if fc > fd:
            b = d
            d = c
            fd = fc
            c = b - g * (b - a)
            fc = dense_eval(F, y0, i, c)
        else:
            a = c
            c = d
            fc = fd
            d = a + g * (b - a)
            fd = dense_eval(F, y0, i, d)
    return max(best, fc, fd)


@jit
def crossing(F, y0, i, target, band):
    """x in [0, 1] where |target - y_i(x)| comes within band (outside at 0, inside at 1): bisection."""
    a = 0.0
    b = 1.0
    for _ in range(60):
        m = 0.5 * (a + b)
        if abs(target - dense_eval(F, y0, i, m)) > band:
            a = m
        else:
            b = m
    return b


@jit
def hermite(F, y0, y1, f0, f1, h):
    """The cubic Hermite interpolant of (y0, f0) -> (y1, f1) over a step h (rows 3.. zero)."""
    n = y0.shape[0]
    for i in range(n):
        dy = y1[i] - y0[i]
        F[0, i] = dy
        F[1, i] = h * f0[i] - dy
        F[2, i] = 2 * dy - h * (f1[i] + f0[i])
        for k in range(3, F.shape[0]):
            F[k, i] = 0.0


@jit
def dense_output(rhs, ctl, pp, tab, dop, t, y, ynew, h, K, U, ns, ytmp, hold, uh, F):
    """F (7, n) of the accepted step (t, y) -> (t + h, ynew): the cubic Hermite rows, and with ``dop`` DOP853's
    three extra stages (K[ns + 1..15], K (16, n)) and its 7th-order rows 3..6. Returns the evaluations spent
    (3 with ``dop``, else 0)."""
    hermite(F, y, ynew, K[0], K[ns], h)
    if not dop:
        return 0
    stages((ctl, rhs, pp, hold, uh), t, y, h, tab.A, tab.C, K, U, ns + 1, K.shape[0], ytmp)
    D = tab.D
    for k in range(y.shape[0]):
        for r in range(4):
            acc = 0.0
            for j in range(16):
                acc += D[r, j] * K[j, k]
            F[3 + r, k] = h * acc
    return 3
