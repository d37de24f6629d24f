"""What the closed loop watches on every accepted step (t0, y0, f0) -> (t1, y1, f1), using the step's dense
output only where it can matter: the running maximum of every state (interior maxima refined where they could
exceed the maximum so far), band settling (the last time ``|target - y[track]| > band``, crossings refined by
bisection), and the recorded rows (t, x, u) for plots.
"""

from __future__ import annotations

from gfstool.sim.control import jit
from gfstool.sim.dense import crossing, dense_output, max_on_step
from gfstool.sim.settings import M_DOP853, M_ZOH


@jit
def record_row(rec, nrec, t, x, u):
    """Row nrec of rec = (t, x, u) when there is room; returns the new row count."""
    if nrec < rec.shape[0]:
        n = x.shape[0]
        rec[nrec, 0] = t
        for i in range(n):
            rec[nrec, 1 + i] = x[i]
        for j in range(u.shape[0]):
            rec[nrec, 1 + n + j] = u[j]
        nrec += 1
    return nrec


@jit
def at_rest(f):
    """True when the derivative f (n,) is exactly zero."""
    for i in range(f.shape[0]):
        if f[i] != 0.0:
            return False
    return True


@jit
def step_monitors(rhs, ctl, pp, st, tab, ns, t, t_new, h, y, ynew, K, U, F, ytmp, hold, uh, ymax, t_out):
    """Maxima (ymax updated) and band settling on the accepted step; builds the dense output F only when
    needed. Returns (t_out, evaluations spent on dense output, dense outputs built)."""
    n = y.shape[0]
    have_dense = False
    nfev = 0
    dop = st.method == M_DOP853 or st.method == M_ZOH
    for i in range(n):
        f0i = K[0, i]
        f1i = K[ns, i]
        top = max(y[i], ynew[i])
        if f0i > 0.0 and f1i < 0.0 and top + 0.25 * h * (f0i - f1i) > ymax[i]:
            if not have_dense:
                nfev += dense_output(rhs, ctl, pp, tab, dop, t, y, ynew, h, K, U, ns, ytmp, hold, uh, F)
                have_dense = True
            top = max(top, max_on_step(F, y, i))
        if top > ymax[i]:
            ymax[i] = top
    track = st.track
    if track >= 0:
        out0 = abs(st.target - y[track]) > st.band
        out1 = abs(st.target - ynew[track]) > st.band
        if out1:
            t_out = t_new
        elif out0:
            if not have_dense:
                nfev += dense_output(rhs, ctl, pp, tab, dop, t, y, ynew, h, K, U, ns, ytmp, hold, uh, F)
                have_dense = True
            t_out = t + h * crossing(F, y, track, st.target, st.band)
    return t_out, nfev, have_dense
