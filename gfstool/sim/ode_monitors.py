"""Monitors of the ``case: ode`` closed loop (``gfstool.sim.ode_kernel``): the per-run metric record ``out``
(``O_*`` columns), the run's failure codes, the recorded rows, and the band crossing inside an accepted step.

At every step end, and for adaptive steps at 7 points of the step's cubic Hermite interpolant (the last band
crossing refined by bisection on it): peak and trough of y, last time outside the band, max |e|, max |x_i|; a
state bound exceeded or a non-finite state ends a run (``BOUND``, ``NONFINITE``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from gfstool.sim.dense import dense_eval

jit = nb.njit(error_model="numpy", cache=True)
jit_inline = nb.njit(error_model="numpy", inline="always")

OK, NONFINITE, BOUND, SMALL_STEP, MAX_STEPS = 0, 1, 2, 3, 4
# result row (res[q])
O_STATUS, O_TFAIL, O_TOUT, O_NFEV, O_NSTEP, O_NREJ, O_YMAX, O_YMIN, O_EMAX, O_EFIN, O_N = range(11)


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


@jit
def band_crossing(H, t, h, w, F, band, lo, hi):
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

