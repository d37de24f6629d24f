"""One closed-loop simulation: the integration loop that composes stepping, monitors, exact hold and linear tail.

Methods (``Settings.method``): ``dop853`` and ``rk45`` are scipy's adaptive embedded pairs with the controller
evaluated inside every stage (continuous-time control); ``rk4`` the classic fixed-step method, controller in
every stage; ``zoh`` samples the controller every ``dt`` and holds it while DOP853 integrates the plant between
samples (a sampled-data controller with an essentially exact plant).

Per accepted step: monitors (``gfstool.sim.monitors``), the stop limit (a state of ``stop_idx`` above
``stop_limit`` ends the run, ST_BREACH), exact rest (an autonomous plant whose derivative is exactly zero stays
there forever: ST_REST, the rest known in closed form), the exact hold (``gfstool.sim.hold``) and the linear
tail (``gfstool.sim.tail``, ST_TAIL); effort is the integral of |u| per plant input by each method's own
quadrature.
"""

from __future__ import annotations

import numpy as np

from gfstool.fis.fast import WORK
from gfstool.sim.control import closed_loop, control, derivative, jit, jit_inline
from gfstool.sim.hold import exact_hold
from gfstool.sim.monitors import at_rest, record_row, step_monitors
from gfstool.sim.settings import (M_RK4, M_ZOH, R_EVENTS, R_N, R_NFEV, R_NREJ, R_NSTEP, R_STATUS, R_T,
                                  R_TOUT, R_TSTOP, ST_BREACH, ST_MAX_STEPS, ST_OK, ST_REST, ST_TAIL, TAIL_EVERY,
                                  Controller)
from gfstool.sim.stepping import adaptive_step, add_effort, initial_step, pair, rk4_step
from gfstool.sim.tail import tail


@jit
def _breached(ymax, stop_idx, stop_limit):
    for k in range(stop_idx.shape[0]):
        if ymax[stop_idx[k]] > stop_limit:
            return True
    return False


@jit
def _quiet(f, tail_quiet):
    for i in range(f.shape[0]):
        if not abs(f[i]) <= tail_quiet:
            return False
    return True


@jit
def _finish(st, status, t, t_out, y, U, nfev, nstep, nrej, nev, res, yfin, effort):
    """The closed-form end of a run at rest (band and effort), and the result row res (R_N,)."""
    track = st.track
    if status == ST_REST:
        if track >= 0 and abs(st.target - y[track]) > st.band:
            t_out = st.t_end
        for j in range(effort.shape[0]):
            effort[j] += abs(U[0, j]) * (st.t_end - t)
    elif status == ST_OK and track >= 0 and abs(st.target - y[track]) > st.band:
        t_out = st.t_end
    res[R_STATUS] = status
    res[R_T] = t
    res[R_TOUT] = t_out
    res[R_NFEV] = nfev
    res[R_NSTEP] = nstep
    res[R_NREJ] = nrej
    res[R_TSTOP] = t
    res[R_EVENTS] = nev
    for i in range(y.shape[0]):
        yfin[i] = y[i]


@jit_inline
def _controller(job, p):
    """The controller of simulation p: individual p's FIS parameters and this thread's own scratch."""
    s = job.fis
    return Controller(s, job.ip[p], job.op[p], job.cons[p], job.in_idx, job.out_idx, job.u_lo, job.u_hi,
                      job.u_def, np.empty(job.in_idx.shape[0]), np.empty(job.out_idx.shape[0]),
                      np.empty(s.ints[WORK]))


@jit_inline
def _reset(res, effort, ymax, y):
    for r in range(R_N):
        res[r] = 0.0
    for j in range(effort.shape[0]):
        effort[j] = 0.0
    for i in range(y.shape[0]):
        ymax[i] = y[i]


@jit_inline
def _step(rhs, ctl, pp, st, tab, Am, Bm, Cm, ns, expo, t, y, h_abs, t_bound, K, U, ytmp, ynew, hold, uh, effort):
    """One accepted step (t, y, K[0]) -> (t_new, ynew, K[ns]) of st.method with its effort quadrature.
    Returns (status, h, t_new, next h_abs, nfev, nrej)."""
    if st.method != M_RK4:
        status, h, t_new, h_abs, nf, nr = adaptive_step(
            rhs, ctl, pp, st.method, tab, Am, Bm, Cm, ns, expo, t, y, h_abs, t_bound, st.max_step, st.rtol,
            st.atol, K, U, ytmp, ynew, hold, uh)
        if status == ST_OK:
            add_effort(effort, Bm, U, ns, h)
        return status, h, t_new, h_abs, nf, nr
    h = min(st.dt, st.t_end - t)
    if t + h >= st.t_end - 1e-12 * st.t_end:
        h = st.t_end - t
    rk4_step(rhs, ctl, pp, t, y, h, K, U, ns, ytmp, ynew, effort)
    return ST_OK, h, t + h, h_abs, 4, 0


@jit_inline
def _advance(y, ynew, K, U, ns):
    """(y, K[0], U[0]) = the accepted step's end (ynew, K[ns], U[ns])."""
    for i in range(y.shape[0]):
        y[i] = ynew[i]
        K[0, i] = K[ns, i]
    for j in range(U.shape[1]):
        U[0, j] = U[ns, j]


@jit  # the kernel entry's body (gfstool.sim.phases.entry_for), not called from compiled code
def simulate_one(rhs, p, job, tab, st, out):
    """Closed-loop simulation p of the ``Batch`` job from job.x0[p] over [0, st.t_end] (``Settings`` st,
    ``Tableau`` tab, plant params job.pp[p], state matrix job.amat[p] (n, n) for the exact hold) into row p of
    the ``Outputs`` out: res (R_N,), ymax, yfin (n,), effort (n_u,) and up to rec.shape[1] rows (t, y, u) of
    rec, their count in nrec. The views and the controller's scratch taken here are private to the calling
    thread (no reference-count traffic between threads on shared arrays)."""
    ctl = _controller(job, p)
    pp, x0, amat, stop_idx = job.pp[p], job.x0[p], job.amat[p], job.stop_idx
    res, ymax, yfin, effort, rec = out.res[p], out.ymax[p], out.yfin[p], out.effort[p], out.rec[p]
    n = x0.shape[0]
    nu = effort.shape[0]
    adaptive = st.method != M_RK4
    hold = st.method == M_ZOH
    quiet_ok = adaptive and not hold and st.autonomous  # exact hold and linear tail need all three
    Am, Bm, Cm, ns, order = pair(tab, st.method)
    expo = -1.0 / (order + 1)
    K, U, F = np.zeros((16, n)), np.zeros((16, nu)), np.zeros((7, n))
    y = x0.copy()
    ynew, ytmp, f1, u1 = np.empty(n), np.empty(n), np.empty(n), np.empty(nu)
    uh = np.zeros(nu)  # the held input (zoh)
    _reset(res, effort, ymax, y)
    nfev = nstep = nrej = nev = last_try = 0
    status = ST_OK
    t = 0.0
    t_out = 0.0  # last time outside the band
    if hold:
        control(ctl, y, uh)
    derivative(rhs, ctl, pp, t, y, K[0], U[0], hold, uh)
    nfev += 1
    nrec = record_row(rec, np.int64(0), t, y, U[0])  # np.int64: a literal 0 would be its own specialisation
    h_abs = 0.0
    if adaptive:
        t_first = min(st.t_end, st.dt) if hold else st.t_end
        h_abs = initial_step(rhs, ctl, pp, t, y, K[0], t_first, st.max_step, order, st.rtol, st.atol, hold, uh,
                             ytmp, f1, u1)
        nfev += 1
    n_sample = 1
    t_sample = st.dt if hold else st.t_end  # end of the current zoh hold interval
    t_bound = st.t_end
    while t < st.t_end:
        if st.autonomous and not hold and at_rest(K[0]):
            status = ST_REST
            break
        if st.exact_hold and quiet_ok:
            kk, t, nrec = exact_hold(ctl, amat, t, y, K[0], U[0], st.t_end, st.track, st.target, st.band,
                                     stop_idx, st.stop_limit, ymax, effort, rec, nrec)
            if kk > 0:
                nstep += kk
                nev += 1
                closed_loop(rhs, ctl, pp, t, y, K[0], U[0])
                nfev += 1
                if t >= st.t_end:
                    break
        if hold:
            t_bound = min(t_sample, st.t_end)
        status, h, t_new, h_abs, nf, nr = _step(rhs, ctl, pp, st, tab, Am, Bm, Cm, ns, expo, t, y, h_abs, t_bound,
                                                K, U, ytmp, ynew, hold, uh, effort)
        nfev += nf
        nrej += nr
        if status != ST_OK:
            break
        nstep += 1
        if nstep > st.max_steps:
            status = ST_MAX_STEPS
            break
        t_out, nf, dense = step_monitors(rhs, ctl, pp, st, tab, ns, t, t_new, h, y, ynew, K, U, F, ytmp, hold, uh,
                                         ymax, t_out)
        nfev += nf
        nev += dense
        t = t_new
        _advance(y, ynew, K, U, ns)
        nrec = record_row(rec, nrec, t, y, U[0])
        if _breached(ymax, stop_idx, st.stop_limit):
            status = ST_BREACH
            break
        if st.tail and quiet_ok and t < st.t_end and nstep - last_try >= TAIL_EVERY and _quiet(K[0], st.tail_quiet):
            last_try = nstep
            code, t_stop, t_o, nf = tail(rhs, ctl, pp, t, y, K[0], U[0], st.t_end, st.track, st.target, st.band,
                                         stop_idx, st.stop_limit, ymax, effort)
            nfev += nf
            if code > 0:
                nev += 1
                if t_o >= 0.0:
                    t_out = t_o
                t = t_stop
                status = ST_BREACH if code == 2 else ST_TAIL
                break
        if hold and t >= t_bound and t < st.t_end:
            # new sample: the controller sees the state, the input is held until the next sample
            control(ctl, y, uh)
            derivative(rhs, ctl, pp, t, y, K[0], U[0], hold, uh)
            nfev += 1
            n_sample += 1
            t_sample = n_sample * st.dt
            if st.autonomous and at_rest(K[0]):
                status = ST_REST
                break
    _finish(st, status, t, t_out, y, U, nfev, nstep, nrej, nev, res, yfin, effort)
    out.nrec[p] = nrec
