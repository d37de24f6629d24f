"""Numba closed-loop integrators: a FIS controller driving an ODE plant, one simulation per individual.

Methods (``M_*``): ``dop853`` and ``rk45`` are scipy's adaptive embedded Runge-Kutta pairs, ported step for
step (same tableau, error norm, step control and initial step as ``solve_ivp``), with the controller evaluated
inside every stage (continuous-time control); ``rk4`` is the classic fixed-step method, controller in every
stage; ``zoh`` samples the controller every ``dt`` and holds it while DOP853 integrates the plant between
samples (a sampled-data controller with an essentially exact plant).

Monitors run on every accepted step (t0, y0, f0) -> (t1, y1, f1), using the step's dense output (DOP853's
7th-order interpolant, a cubic Hermite otherwise) only where it can matter:
- band settling: the last time ``|target - y[track]| > band`` (crossings refined by bisection);
- running maximum of every state (interior maxima refined where they could exceed the maximum so far);
- stop limit: a state of ``stop_idx`` above ``stop_limit`` ends the run (status ``ST_BREACH``);
- exact rest: an autonomous plant whose derivative is exactly zero at a step point stays there forever,
  so the run ends (status ``ST_REST``) with the rest of the trajectory known;
- effort: integral of |u| per plant input, by the method's own quadrature weights.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from gfstool.fis.fast import CLIP, fis_eval, private_copy
from gfstool.fis.membership import TRAP, TRI
from gfstool.sim.rk import (DOP853_ERR_ORDER, DOP853_STAGES, MAX_FACTOR, MIN_FACTOR, RK45_ERR_ORDER,
                            RK45_STAGES, SAFETY)

M_DOP853, M_RK45, M_RK4, M_ZOH = 0, 1, 2, 3
METHODS = {"dop853": M_DOP853, "rk45": M_RK45, "rk4": M_RK4, "zoh": M_ZOH}
# result vector layout
R_STATUS, R_T, R_TOUT, R_NFEV, R_NSTEP, R_NREJ, R_TSTOP, R_EVENTS = range(8)
R_N = 8
ST_OK, ST_BREACH, ST_REST, ST_SMALL_STEP, ST_NONFINITE, ST_MAX_STEPS, ST_TAIL = range(7)
STATUS_NAMES = {ST_OK: "ok", ST_BREACH: "breach", ST_REST: "rest", ST_SMALL_STEP: "step too small",
                ST_NONFINITE: "non-finite state", ST_MAX_STEPS: "too many steps", ST_TAIL: "ok (linear tail)"}
# float config layout
C_RTOL, C_ATOL, C_DT, C_TEND, C_MAXSTEP, C_TARGET, C_BAND, C_STOP, C_TAILQ = range(9)
C_N = 9
# int config layout
I_METHOD, I_TRACK, I_AUTONOMOUS, I_MAXSTEPS, I_TAIL, I_EXACT = range(6)
I_N = 6
#: exact hold: largest sample interval (s) and samples per 1/||A||
HOLD_MAX_DT, HOLD_DT_NORM = 0.05, 8.0
#: tail: try the linearised tail every this many accepted steps once the state is quiet
TAIL_EVERY = 32
#: the tail's linear model is propagated in samples until its derivative has decayed below this fraction of
#: the derivative at the switch, then jumps to t_end exactly; the model's derivative is checked against the
#: true one there (relative error allowed, of |f0|)
TAIL_DECAY, TAIL_CHECK, TAIL_MAX_SAMPLES = 1e-6, 1e-3, 20000

_jit = nb.njit(error_model="numpy")  # specialised per plant right-hand side, hence not cached


# ---- BEGIN INTEGRATOR (copied into the generated per-plant module, with ``rhs`` a module global)
@nb.njit(error_model="numpy", inline="always")
def _control(ctl, y, u):
    """u = saturate(FIS(y[in_idx])) scattered to the plant inputs out_idx (others take u_def)."""
    s, ip, op, cons, in_idx, out_idx, u_lo, u_hi, u_def, xin, yout, work = ctl
    for i in range(in_idx.shape[0]):
        xin[i] = y[in_idx[i]]
    fis_eval(s, ip, op, cons, xin, yout, work)
    for j in range(u.shape[0]):
        u[j] = u_def[j]
    for o in range(out_idx.shape[0]):
        if out_idx[o] >= 0:
            u[out_idx[o]] = yout[o]
    for j in range(u.shape[0]):
        u[j] = min(max(u[j], u_lo[j]), u_hi[j])


@nb.njit(error_model="numpy", inline="always")
def _f(rhs, ctl, pp, t, y, dy, u, hold, uh):
    """Closed-loop derivative dy at (t, y); u receives the input used (held uh when ``hold``)."""
    if hold:
        for j in range(u.shape[0]):
            u[j] = uh[j]
    else:
        _control(ctl, y, u)
    rhs(t, y, u, pp, dy)


@_jit
def _rms(v, n):
    acc = 0.0
    for i in range(n):
        acc += v[i] * v[i]
    return math.sqrt(acc / n)


@_jit
def _initial_step(rhs, ctl, pp, t0, y0, f0, t_bound, max_step, order, rtol, atol, hold, uh, y1, f1, u1):
    """scipy's select_initial_step (Hairer, Norsett, Wanner II.4). One extra evaluation."""
    n = y0.shape[0]
    length = abs(t_bound - t0)
    if length == 0.0:
        return 0.0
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
    _f(rhs, ctl, pp, t0 + h0, y1, f1, u1, hold, uh)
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


@_jit
def _stages(rhs, ctl, pp, t, y, h, A, C, K, U, s_from, s_to, ytmp, hold, uh):
    """Stages s_from..s_to-1 of an explicit RK step (K[0] and U[0] hold f and u at (t, y))."""
    n = y.shape[0]
    for s in range(s_from, s_to):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += K[j, i] * A[s, j]
            ytmp[i] = y[i] + acc * h
        _f(rhs, ctl, pp, t + C[s] * h, ytmp, K[s], U[s], hold, uh)


@_jit
def _dense_eval(F, y0, i, x):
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


@_jit
def _max_on_step(F, y0, i):
    """Maximum of component i of the interpolant on [0, 1]: coarse scan then golden-section refinement."""
    best = -np.inf
    kb = 0
    for k in range(17):
        v = _dense_eval(F, y0, i, k / 16.0)
        if v > best:
            best = v
            kb = k
    a = max(0.0, (kb - 1) / 16.0)
    b = min(1.0, (kb + 1) / 16.0)
    g = 0.6180339887498949
    c = b - g * (b - a)
    d = a + g * (b - a)
    fc = _dense_eval(F, y0, i, c)
    fd = _dense_eval(F, y0, i, d)
    for _ in range(50):
        if fc > fd:
            b = d
            d = c
            fd = fc
            c = b - g * (b - a)
            fc = _dense_eval(F, y0, i, c)
        else:
            a = c
            c = d
            fc = fd
            d = a + g * (b - a)
            fd = _dense_eval(F, y0, i, d)
    return max(best, fc, fd)


@_jit
def _crossing(F, y0, i, target, band):
    """x in [0, 1] where |target - y_i(x)| comes within band (outside at 0, inside at 1): bisection."""
    a = 0.0
    b = 1.0
    for _ in range(60):
        m = 0.5 * (a + b)
        if abs(target - _dense_eval(F, y0, i, m)) > band:
            a = m
        else:
            b = m
    return b


@_jit
def _hermite(F, y0, y1, f0, f1, h):
    n = y0.shape[0]
    for i in range(n):
        dy = y1[i] - y0[i]
        F[0, i] = dy
        F[1, i] = h * f0[i] - dy
        F[2, i] = 2 * dy - h * (f1[i] + f0[i])
        for k in range(3, F.shape[0]):
            F[k, i] = 0.0


@_jit
def _expm(M):
    """exp(M) of a small square matrix: scaling and squaring with a degree-18 Taylor polynomial
    (||M / 2^s||_inf <= 0.5: truncation below 1e-22 relative)."""
    m = M.shape[0]
    nrm = 0.0
    for i in range(m):
        r = 0.0
        for j in range(m):
            r += abs(M[i, j])
        nrm = max(nrm, r)
    sq = 0
    while nrm > 0.5:
        nrm *= 0.5
        sq += 1
    A = M * (0.5 ** sq)
    X = np.eye(m)
    T = np.empty((m, m))
    for k in range(18, 0, -1):
        for i in range(m):
            for j in range(m):
                acc = 0.0
                for q in range(m):
                    acc += A[i, q] * X[q, j]
                T[i, j] = acc / k
        for i in range(m):
            for j in range(m):
                X[i, j] = T[i, j] + (1.0 if i == j else 0.0)
    for _ in range(sq):
        for i in range(m):
            for j in range(m):
                acc = 0.0
                for q in range(m):
                    acc += X[i, q] * X[q, j]
                T[i, j] = acc
        X[:, :] = T
    return X


@_jit
def _flat(ctl, y, lo, hi):
    """True when every FIS input at state y lies strictly inside a piece where every one of its memberships is
    constant (outside a tri/trap's support, on a trap's plateau, or clipped beyond the universe); lo, hi get
    that piece per input. Then the FIS output is constant while the inputs stay in their pieces."""
    s, ip = ctl[0], ctl[1]
    in_idx = ctl[4]
    clip = s.ints[CLIP] != 0
    for i in range(in_idx.shape[0]):
        v = y[in_idx[i]]
        rlo = s.in_range[i, 0]
        rhi = s.in_range[i, 1]
        if clip and v > rhi:
            lo[i] = rhi
            hi[i] = np.inf
            continue
        if clip and v < rlo:
            lo[i] = -np.inf
            hi[i] = rlo
            continue
        lo[i] = -np.inf
        hi[i] = np.inf
        for j in range(s.in_start[i], s.in_start[i + 1]):
            kind = s.in_type[j]
            if kind == TRI:
                a, b, c, d = ip[j, 0], ip[j, 1], ip[j, 1], ip[j, 2]
            elif kind == TRAP:
                a, b, c, d = ip[j, 0], ip[j, 1], ip[j, 2], ip[j, 3]
            else:
                return False
            if v < a:
                pl, ph = -np.inf, a
            elif b < v < c:
                pl, ph = b, c
            elif v > d:
                pl, ph = d, np.inf
            else:
                return False
            lo[i] = max(lo[i], pl)
            hi[i] = min(hi[i], ph)
        if clip:
            if lo[i] <= rlo:
                lo[i] = -np.inf
            if hi[i] >= rhi:
                hi[i] = np.inf
    return True


@_jit
def _exact_hold(ctl, A, t, y, f0, u0, t_end, track, target, band, stop_idx, stop_limit, ymax, effort, rec, nrec,
                out):
    """Exact steps while the FIS output is constant: the plant is affine in x (x' = A x + b(u)), so with u held
    x(t + s) = y + [exp(s [[A, f0], [0, 0]])]_{:n, n}. Sampled every dt (<= HOLD_MAX_DT, HOLD_DT_NORM/||A||);
    it stops at the last sample before an FIS input could leave its constant piece (the samples must stay
    inside it by the chord bound dt^2/8 * 2 max|input''|), before the band status of ``track`` changes, or
    before a stop-limit state stops increasing (where a maximum could be). Updates y, ymax, effort and the
    recorded rows; out = [t_new, samples, nrec]. Returns the number of samples taken (0: nothing changed)."""
    n = y.shape[0]
    nu = u0.shape[0]
    in_idx = ctl[4]
    n_in = in_idx.shape[0]
    lo = np.empty(n_in)
    hi = np.empty(n_in)
    out[0] = t
    out[1] = 0.0
    out[2] = nrec
    if not _flat(ctl, y, lo, hi):
        return 0
    nrm = 0.0
    for i in range(n):
        r = 0.0
        for j in range(n):
            r += abs(A[i, j])
        nrm = max(nrm, r)
    dt = min(HOLD_MAX_DT, HOLD_DT_NORM / max(nrm, 1e-300))
    if t + dt > t_end:
        return 0
    m = n + 1
    Mu = np.zeros((m, m))
    for i in range(n):
        for j in range(n):
            Mu[i, j] = A[i, j]
        Mu[i, n] = f0[i]
    E = _expm(Mu * dt)
    z = np.zeros(m)
    z[n] = 1.0
    zn = np.zeros(m)
    dx = np.empty(n)
    ddx = np.empty(n)
    x = np.empty(n)
    out0 = abs(target - y[track]) > band if track >= 0 else False
    # |input''| at the start
    acc_prev = np.zeros(n_in)
    for i in range(n):
        dx[i] = f0[i]
    for i in range(n):
        a = 0.0
        for j in range(n):
            a += A[i, j] * dx[j]
        ddx[i] = a
    for q in range(n_in):
        acc_prev[q] = abs(ddx[in_idx[q]])
    k = 0
    while t + (k + 1) * dt <= t_end:
        for i in range(m):
            a = 0.0
            for j in range(m):
                a += E[i, j] * z[j]
            zn[i] = a
        for i in range(n):
            a = f0[i]
            for j in range(n):
                a += A[i, j] * zn[j]
            dx[i] = a
            x[i] = y[i] + zn[i]
        for i in range(n):
            a = 0.0
            for j in range(n):
                a += A[i, j] * dx[j]
            ddx[i] = a
        ok = True
        crossed = False
        for q in range(n_in):
            accq = abs(ddx[in_idx[q]])
            margin = dt * dt * 0.25 * max(acc_prev[q], accq) + 1e-12 * (1.0 + abs(x[in_idx[q]]))
            v = x[in_idx[q]]
            if not (lo[q] + margin < v < hi[q] - margin):
                ok = False
                if not (lo[q] < v < hi[q]):
                    crossed = True
            acc_prev[q] = accq
        other = False
        if track >= 0 and (abs(target - x[track]) > band) != out0:
            other = True
        for q in range(stop_idx.shape[0]):
            if not dx[stop_idx[q]] > 0.0 or x[stop_idx[q]] > stop_limit:
                other = True
        if not ok and crossed and not other:
            # an input leaves its constant piece within this sample: end the hold on the breakpoint itself
            # (bisection on the exact solution), so the Runge-Kutta steps start at the kink, not across it
            a = 0.0
            b = dt
            za = z.copy()
            zb = np.empty(m)
            for _ in range(60):
                c = 0.5 * (a + b)
                Ec = _expm(Mu * c)
                for i in range(m):
                    acc = 0.0
                    for j in range(m):
                        acc += Ec[i, j] * z[j]
                    zb[i] = acc
                inside = True
                for q in range(n_in):
                    v = y[in_idx[q]] + zb[in_idx[q]]
                    if not (lo[q] < v < hi[q]):
                        inside = False
                if inside:
                    a = c
                    for i in range(m):
                        za[i] = zb[i]
                else:
                    b = c
            if a > 0.0:
                band_ok = True
                if track >= 0:
                    band_ok = (abs(target - (y[track] + za[track])) > band) == out0
                if band_ok:
                    for i in range(m):
                        z[i] = za[i]
                    for i in range(n):
                        if y[i] + z[i] > ymax[i]:
                            ymax[i] = y[i] + z[i]
                    for j in range(nu):
                        effort[j] += a * abs(u0[j])
                    for i in range(n):
                        y[i] = y[i] + z[i]
                    out[0] = t + k * dt + a
                    out[1] = k + 1
                    out[2] = nrec
                    return k + 1
            break
        if not ok or other:
            break
        k += 1
        for i in range(m):
            z[i] = zn[i]
        for i in range(n):
            if x[i] > ymax[i]:
                ymax[i] = x[i]
        for j in range(nu):
            effort[j] += dt * abs(u0[j])
        if nrec < rec.shape[0]:
            rec[nrec, 0] = t + k * dt
            for i in range(n):
                rec[nrec, 1 + i] = x[i]
            for j in range(nu):
                rec[nrec, 1 + n + j] = u0[j]
            nrec += 1
    if k > 0:
        for i in range(n):
            y[i] = y[i] + z[i]
    out[0] = t + k * dt
    out[1] = k
    out[2] = nrec
    return k


@_jit
def _tail(rhs, ctl, pp, t, y, f0, u0, t_end, track, target, band, stop_idx, stop_limit, ymax, effort, out):
    """The rest of the run on the closed loop linearised at (t, y): d' = J d + f0, d = x - y, J by central
    differences (u likewise: u = u0 + G d), solved exactly with matrix exponentials. The model is propagated in
    samples of ``dt`` (monitors: maxima, band, stop limit, effort) until its derivative has decayed below
    TAIL_DECAY |f0|, checked against the true closed-loop derivative there (TAIL_CHECK |f0|), then jumped to
    t_end. Returns 0 (rejected: nothing changed), 1 (accepted: y = x(t_end), monitors updated) or 2 (accepted,
    the stop limit was crossed at out[0]). out: [t_stop, t_out (-1: never outside the band), nfev]."""
    n = y.shape[0]
    nu = u0.shape[0]
    uh = np.zeros(nu)
    J = np.zeros((n, n))
    G = np.zeros((nu, n))
    yp = y.copy()
    fp = np.empty(n)
    fm = np.empty(n)
    up = np.empty(nu)
    um = np.empty(nu)
    for k in range(n):
        d = 1e-7 * max(1.0, abs(y[k]))
        yp[k] = y[k] + d
        _f(rhs, ctl, pp, t, yp, fp, up, False, uh)
        yp[k] = y[k] - d
        _f(rhs, ctl, pp, t, yp, fm, um, False, uh)
        yp[k] = y[k]
        for i in range(n):
            J[i, k] = (fp[i] - fm[i]) / (2.0 * d)
        for j in range(nu):
            G[j, k] = (up[j] - um[j]) / (2.0 * d)
    nfev = 2 * n
    out[2] = nfev
    fmax0 = 0.0
    nrm = 0.0
    for i in range(n):
        fmax0 = max(fmax0, abs(f0[i]))
        r = 0.0
        for j in range(n):
            r += abs(J[i, j])
        nrm = max(nrm, r)
    tau = t_end - t
    if tau <= 0.0 or not (nrm < np.inf):
        return 0
    dt = min(0.05, 8.0 / max(nrm, 1e-300), tau)
    m = n + 1
    Mu = np.zeros((m, m))  # the augmented generator [[J, f0], [0, 0]] per unit time
    for i in range(n):
        for j in range(n):
            Mu[i, j] = J[i, j]
        Mu[i, n] = f0[i]
    E = _expm(Mu * dt)
    z = np.zeros(m)
    z[n] = 1.0
    zn = np.zeros(m)
    ym = ymax.copy()
    eff = np.zeros(nu)
    ua = np.empty(nu)
    for j in range(nu):
        ua[j] = abs(u0[j])
    t_out = -1.0
    s = 0.0
    x = np.empty(n)
    decayed = False
    for _ in range(TAIL_MAX_SAMPLES):
        h = min(dt, tau - s)
        if h < dt:
            E = _expm(Mu * h)
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += E[i, j] * z[j]
            zn[i] = acc
        s += h
        dmax = 0.0
        for i in range(n):
            acc = f0[i]
            for j in range(n):
                acc += J[i, j] * zn[j]
            dmax = max(dmax, abs(acc))
            x[i] = y[i] + zn[i]
            if x[i] > ym[i]:
                ym[i] = x[i]
        for j in range(nu):
            acc = u0[j]
            for k in range(n):
                acc += G[j, k] * zn[k]
            v = abs(acc)
            eff[j] += 0.5 * h * (ua[j] + v)
            ua[j] = v
        if track >= 0 and abs(target - x[track]) > band:
            t_out = t + s
        for k in range(stop_idx.shape[0]):
            if ym[stop_idx[k]] > stop_limit:
                for i in range(n):
                    y[i] = x[i]
                    ymax[i] = ym[i]
                for j in range(nu):
                    effort[j] += eff[j]
                out[0] = t + s
                out[1] = t_out
                return 2
        for i in range(m):
            z[i] = zn[i]
        if s >= tau:
            decayed = dmax <= TAIL_DECAY * fmax0
            break
        if dmax <= TAIL_DECAY * fmax0:
            decayed = True
            break
    if not decayed:
        return 0
    # the model against the true closed loop where it has decayed
    _f(rhs, ctl, pp, t + s, x, fp, up, False, uh)
    nfev += 1
    out[2] = nfev
    err = 0.0
    for i in range(n):
        acc = f0[i]
        for j in range(n):
            acc += J[i, j] * z[j]
        err = max(err, abs(fp[i] - acc))
    if not (err <= TAIL_CHECK * fmax0):
        return 0
    if s < tau:  # the rest in one exact jump (the motion left is below TAIL_DECAY of the switch's)
        E = _expm(Mu * (tau - s))
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += E[i, j] * z[j]
            zn[i] = acc
        for j in range(nu):
            eff[j] += ua[j] * (tau - s)
        for i in range(n):
            x[i] = y[i] + zn[i]
            if x[i] > ym[i]:
                ym[i] = x[i]
        if track >= 0 and abs(target - x[track]) > band:
            t_out = t_end
    for i in range(n):
        y[i] = x[i]
        ymax[i] = ym[i]
    for j in range(nu):
        effort[j] += eff[j]
    out[0] = t_end
    out[1] = t_out
    for k in range(stop_idx.shape[0]):
        if ymax[stop_idx[k]] > stop_limit:
            return 2
    return 1


@_jit
def simulate_one(rhs, ctl, pp, x0, tab, cf, ci, stop_idx, res, ymax, yfin, effort, rec, amat):
    """One closed-loop simulation from x0 over [0, cf[C_TEND]]. Fills res (R_N,), ymax, yfin (n,), effort
    (n_u,) and up to rec.shape[0] rows (t, y, u) of rec; returns the number of rows recorded."""
    A, B, C, E3, E5, D, A45, B45, C45, E45 = tab
    method = ci[I_METHOD]
    track = ci[I_TRACK]
    autonomous = ci[I_AUTONOMOUS] != 0
    max_steps = ci[I_MAXSTEPS]
    tail_on = ci[I_TAIL] != 0
    tail_quiet = cf[C_TAILQ]
    last_try = 0
    tail_out = np.zeros(3)
    exact_on = ci[I_EXACT] != 0
    hold_out = np.zeros(3)
    rtol = cf[C_RTOL]
    atol = cf[C_ATOL]
    dt = cf[C_DT]
    t_end = cf[C_TEND]
    max_step = cf[C_MAXSTEP]
    target = cf[C_TARGET]
    band = cf[C_BAND]
    stop_limit = cf[C_STOP]
    n = x0.shape[0]
    nu = effort.shape[0]
    adaptive = method != M_RK4
    if method == M_RK45:
        Am, Cm, ns, order = A45, C45, RK45_STAGES, RK45_ERR_ORDER
    else:
        Am, Cm, ns, order = A, C, DOP853_STAGES, DOP853_ERR_ORDER
    expo = -1.0 / (order + 1)
    K = np.zeros((16, n))
    U = np.zeros((16, nu))
    F = np.zeros((7, n))
    y = x0.copy()
    ynew = np.empty(n)
    ytmp = np.empty(n)
    y1 = np.empty(n)
    f1 = np.empty(n)
    u1 = np.empty(nu)
    uh = np.zeros(nu)
    for r in range(R_N):
        res[r] = 0.0
    for j in range(nu):
        effort[j] = 0.0
    for i in range(n):
        ymax[i] = y[i]
    nfev = 0
    nstep = 0
    nrej = 0
    nev = 0
    status = ST_OK
    t = 0.0
    t_out = 0.0  # last time outside the band
    hold = method == M_ZOH
    # f and u at the start
    if hold:
        _control(ctl, y, uh)
    _f(rhs, ctl, pp, t, y, K[0], U[0], hold, uh)
    nfev += 1
    if track >= 0 and abs(target - y[track]) > band:
        t_out = 0.0
    nrec = 0
    if rec.shape[0] > 0:
        rec[0, 0] = t
        for i in range(n):
            rec[0, 1 + i] = y[i]
        for j in range(nu):
            rec[0, 1 + n + j] = U[0, j]
        nrec = 1
    h_abs = 0.0
    if adaptive:
        t_first = min(t_end, dt) if hold else t_end
        h_abs = _initial_step(rhs, ctl, pp, t, y, K[0], t_first, max_step, order, rtol, atol, hold, uh,
                              y1, f1, u1)
        nfev += 1
    n_sample = 1
    t_sample = dt if hold else t_end  # end of the current zoh hold interval
    while t < t_end:
        # ---- exact rest: an autonomous plant with zero derivative never moves again
        if autonomous:
            rest = True
            for i in range(n):
                if K[0, i] != 0.0:
                    rest = False
                    break
            if rest and not hold:
                status = ST_REST
                break
        # ---- exact steps while the FIS output is constant (affine plant)
        if exact_on and adaptive and not hold and autonomous:
            kk = _exact_hold(ctl, amat, t, y, K[0], U[0], t_end, track, target, band, stop_idx, stop_limit,
                             ymax, effort, rec, nrec, hold_out)
            if kk > 0:
                t = hold_out[0]
                nrec = int(hold_out[2])
                nstep += kk
                nev += 1
                _f(rhs, ctl, pp, t, y, K[0], U[0], False, uh)
                nfev += 1
                if t >= t_end:
                    break
        t_bound = min(t_sample, t_end) if hold else t_end
        # ---- one accepted step (t, y, K[0]) -> (t_new, ynew, K[ns])
        if not adaptive:
            h = min(dt, t_end - t)
            if t + h >= t_end - 1e-12 * t_end:
                h = t_end - t
            # classic RK4, stages in K[0..3]
            for i in range(n):
                ytmp[i] = y[i] + 0.5 * h * K[0, i]
            _f(rhs, ctl, pp, t + 0.5 * h, ytmp, K[1], U[1], False, uh)
            for i in range(n):
                ytmp[i] = y[i] + 0.5 * h * K[1, i]
            _f(rhs, ctl, pp, t + 0.5 * h, ytmp, K[2], U[2], False, uh)
            for i in range(n):
                ytmp[i] = y[i] + h * K[2, i]
            _f(rhs, ctl, pp, t + h, ytmp, K[3], U[3], False, uh)
            for i in range(n):
                ynew[i] = y[i] + h / 6.0 * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])
            _f(rhs, ctl, pp, t + h, ynew, K[ns], U[ns], False, uh)
            nfev += 4
            for j in range(nu):
                effort[j] += h / 6.0 * (abs(U[0, j]) + 2.0 * abs(U[1, j]) + 2.0 * abs(U[2, j]) + abs(U[3, j]))
            t_new = t + h
        else:
            min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
            if h_abs > max_step:
                h_abs = max_step
            elif h_abs < min_step:
                h_abs = min_step
            accepted = False
            rejected = False
            h = 0.0
            t_new = t
            while not accepted:
                if h_abs < min_step:
                    status = ST_SMALL_STEP
                    break
                h = h_abs
                t_new = t + h
                if t_new > t_bound:
                    t_new = t_bound
                h = t_new - t
                h_abs = abs(h)
                _stages(rhs, ctl, pp, t, y, h, Am, Cm, K, U, 1, ns, ytmp, hold, uh)
                for i in range(n):
                    acc = 0.0
                    if method == M_RK45:
                        for j in range(ns):
                            acc += K[j, i] * B45[j]
                    else:
                        for j in range(ns):
                            acc += K[j, i] * B[j]
                    ynew[i] = y[i] + h * acc
                _f(rhs, ctl, pp, t + h, ynew, K[ns], U[ns], hold, uh)
                nfev += ns
                finite = True
                for i in range(n):
                    if not math.isfinite(ynew[i]):
                        finite = False
                if not finite:
                    status = ST_NONFINITE
                    break
                # error norm (scipy's, per method)
                if method == M_RK45:
                    en = 0.0
                    for i in range(n):
                        sc = atol + max(abs(y[i]), abs(ynew[i])) * rtol
                        e = 0.0
                        for j in range(ns + 1):
                            e += K[j, i] * E45[j]
                        en += (e * h / sc) ** 2
                    en = math.sqrt(en / n)
                else:
                    e5 = 0.0
                    e3 = 0.0
                    for i in range(n):
                        sc = atol + max(abs(y[i]), abs(ynew[i])) * rtol
                        a5 = 0.0
                        a3 = 0.0
                        for j in range(ns + 1):
                            a5 += K[j, i] * E5[j]
                            a3 += K[j, i] * E3[j]
                        e5 += (a5 / sc) ** 2
                        e3 += (a3 / sc) ** 2
                    if e5 == 0.0 and e3 == 0.0:
                        en = 0.0
                    else:
                        en = abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * n)
                if en < 1.0:
                    if en == 0.0:
                        factor = MAX_FACTOR
                    else:
                        factor = min(MAX_FACTOR, SAFETY * en ** expo)
                    if rejected:
                        factor = min(1.0, factor)
                    h_abs *= factor
                    accepted = True
                else:
                    h_abs *= max(MIN_FACTOR, SAFETY * en ** expo)
                    rejected = True
                    nrej += 1
            if status != ST_OK:
                break
            if method == M_RK45:
                for j in range(nu):
                    acc = 0.0
                    for k in range(ns):
                        acc += B45[k] * abs(U[k, j])
                    effort[j] += h * acc
            else:
                for j in range(nu):
                    acc = 0.0
                    for k in range(ns):
                        acc += B[k] * abs(U[k, j])
                    effort[j] += h * acc
        nstep += 1
        if nstep > max_steps:
            status = ST_MAX_STEPS
            break
        # ---- monitors on the accepted step
        have_dense = False
        for i in range(n):
            f0i = K[0, i]
            f1i = K[ns, i]
            top = max(y[i], ynew[i])
            if f0i > 0.0 and f1i < 0.0 and top + 0.25 * h * (f0i - f1i) > ymax[i]:
                if not have_dense:
                    if method == M_DOP853 or method == M_ZOH:
                        _stages(rhs, ctl, pp, t, y, h, A, C, K, U, ns + 1, 16, ytmp, hold, uh)
                        nfev += 3
                        for k in range(n):
                            dy = ynew[k] - y[k]
                            F[0, k] = dy
                            F[1, k] = h * K[0, k] - dy
                            F[2, k] = 2 * dy - h * (K[ns, k] + K[0, k])
                            for r in range(4):
                                acc = 0.0
                                for j in range(16):
                                    acc += D[r, j] * K[j, k]
                                F[3 + r, k] = h * acc
                    else:
                        _hermite(F, y, ynew, K[0], K[ns], h)
                    have_dense = True
                    nev += 1
                top = max(top, _max_on_step(F, y, i))
            if top > ymax[i]:
                ymax[i] = top
        if track >= 0:
            out0 = abs(target - y[track]) > band
            out1 = abs(target - ynew[track]) > band
            if out1:
                t_out = t_new
            elif out0:
                if not have_dense:
                    _hermite(F, y, ynew, K[0], K[ns], h)
                    if method == M_DOP853 or method == M_ZOH:
                        _stages(rhs, ctl, pp, t, y, h, A, C, K, U, ns + 1, 16, ytmp, hold, uh)
                        nfev += 3
                        for k in range(n):
                            for r in range(4):
                                acc = 0.0
                                for j in range(16):
                                    acc += D[r, j] * K[j, k]
                                F[3 + r, k] = h * acc
                    have_dense = True
                    nev += 1
                t_out = t + h * _crossing(F, y, track, target, band)
        # ---- advance
        t = t_new
        for i in range(n):
            y[i] = ynew[i]
            K[0, i] = K[ns, i]
        for j in range(nu):
            U[0, j] = U[ns, j]
        if nrec < rec.shape[0]:
            rec[nrec, 0] = t
            for i in range(n):
                rec[nrec, 1 + i] = y[i]
            for j in range(nu):
                rec[nrec, 1 + n + j] = U[0, j]
            nrec += 1
        breach = False
        for k in range(stop_idx.shape[0]):
            if ymax[stop_idx[k]] > stop_limit:
                breach = True
        if breach:
            status = ST_BREACH
            break
        # ---- linearised tail: once the state is quiet, the rest of the run in closed form
        if tail_on and adaptive and not hold and autonomous and t < t_end and nstep - last_try >= TAIL_EVERY:
            quiet = True
            for i in range(n):
                if not abs(K[0, i]) <= tail_quiet:
                    quiet = False
                    break
            if quiet:
                last_try = nstep
                got = _tail(rhs, ctl, pp, t, y, K[0], U[0], t_end, track, target, band, stop_idx, stop_limit,
                            ymax, effort, tail_out)
                nfev += int(tail_out[2])
                if got > 0:
                    nev += 1
                    if tail_out[1] >= 0.0:
                        t_out = tail_out[1]
                    t = tail_out[0]
                    if got == 2:
                        status = ST_BREACH
                    else:
                        status = ST_TAIL
                    break
        if hold and t >= t_bound and t < t_end:
            # new sample: the controller sees the state, the input is held until the next sample
            _control(ctl, y, uh)
            _f(rhs, ctl, pp, t, y, K[0], U[0], hold, uh)
            nfev += 1
            n_sample += 1
            t_sample = n_sample * dt
            if autonomous:
                rest = True
                for i in range(n):
                    if K[0, i] != 0.0:
                        rest = False
                        break
                if rest:
                    status = ST_REST
                    break
    if status == ST_REST:
        # the state is constant from here on: the band decision and the effort follow in closed form
        if track >= 0 and abs(target - y[track]) > band:
            t_out = t_end
        for j in range(nu):
            effort[j] += abs(U[0, j]) * (t_end - t)
    elif status == ST_OK and track >= 0 and abs(target - y[track]) > band:
        t_out = t_end
    res[R_STATUS] = status
    res[R_T] = t
    res[R_TOUT] = t_out
    res[R_NFEV] = nfev
    res[R_NSTEP] = nstep
    res[R_NREJ] = nrej
    res[R_TSTOP] = t
    res[R_EVENTS] = nev
    for i in range(n):
        yfin[i] = y[i]
    return nrec
# ---- END INTEGRATOR


_BATCH: dict = {}

#: the parallel batch kernel, as source: generated into one module per plant together with the plant's rhs
#: (``batch_module``), so that numba caches the whole specialised kernel on disk
BATCH_SOURCE = '''
@nb.njit(parallel=True, error_model="numpy", cache=True)
def batch(s, IP, OP, CONS, in_idx, out_idx, u_lo, u_hi, u_def, PP, X0, tab, cf, ci, stop_idx,
          RES, YMAX, YFIN, EFF, REC, NREC, AMAT):
    P = IP.shape[0]
    n_in = in_idx.shape[0]
    for p in nb.prange(P):
        # private copies of everything: shared arrays share reference counts, and the atomic traffic
        # on them between threads costs far more than the copies (see fis.fast.private_copy)
        sp = private_copy(s)
        xin = np.empty(n_in)
        yout = np.empty(out_idx.shape[0])
        work = np.empty(sp.ints[12])
        ctl = (sp, IP[p].copy(), OP[p].copy(), CONS[p].copy(), in_idx.copy(), out_idx.copy(), u_lo.copy(),
               u_hi.copy(), u_def.copy(), xin, yout, work)
        tp = (tab[0].copy(), tab[1].copy(), tab[2].copy(), tab[3].copy(), tab[4].copy(), tab[5].copy(),
              tab[6].copy(), tab[7].copy(), tab[8].copy(), tab[9].copy())
        res = np.zeros(RES.shape[1])
        ymax = np.zeros(YMAX.shape[1])
        yfin = np.zeros(YFIN.shape[1])
        eff = np.zeros(EFF.shape[1])
        rec = np.zeros((REC.shape[1], REC.shape[2]))
        nr = simulate_one(rhs, ctl, PP[p].copy(), X0[p].copy(), tp, cf.copy(), ci.copy(), stop_idx.copy(),
                          res, ymax, yfin, eff, rec, AMAT[p].copy())
        NREC[p] = nr
        RES[p] = res
        YMAX[p] = ymax
        YFIN[p] = yfin
        EFF[p] = eff
        REC[p] = rec
'''


def _kernel_sources() -> str:
    """The sources whose compiled code numba links into a generated batch kernel (part of its cache key:
    numba's own cache only watches the generated file)."""
    from pathlib import Path

    from gfstool.fis import fast
    from gfstool.plants import ode
    from gfstool.sim import rk

    return "\0".join(Path(m.__file__).read_text() for m in (fast, ode, rk)) + "\0" + Path(__file__).read_text()


def _integrator_source() -> str:
    """The integrator functions of this file with the right-hand side as the module global ``rhs`` rather than
    an argument (a function argument is a dynamic global to numba, which then refuses to cache)."""
    from pathlib import Path

    text = Path(__file__).read_text()
    body = text[text.index("# ---- BEGIN INTEGRATOR"):text.index("# ---- END INTEGRATOR")]
    return body.replace("(rhs, ", "(").replace("@_jit\n", '@nb.njit(error_model="numpy", cache=True)\n')


def batch_module(rhs_source: str):
    """The generated, disk-cached module holding ``rhs`` (from the plant's ``def rhs`` source), the integrator
    and ``batch``: importing it in a new process loads the compiled kernel from numba's cache."""
    from gfstool.plants.ode import PLANT_HEADER, RHS_DECORATOR, generated_module

    src = (PLANT_HEADER + "from gfstool.sim.kernel import *  # noqa: F403 (constants, fis_eval, private_copy)\n\n"
           + rhs_source.replace("def rhs(", RHS_DECORATOR + "def rhs(", 1) + "\n\n" + _integrator_source()
           + BATCH_SOURCE.replace("(rhs, ", "("))
    return generated_module("kernel", src, _kernel_sources())


def batch_kernel_for(plant):
    """The parallel kernel for a compiled plant: disk-cached when the plant has generated source."""
    if getattr(plant, "source", ""):
        got = _BATCH.get(plant.source)
        if got is None:
            got = batch_module(plant.source).batch
            _BATCH[plant.source] = got
        return got
    return batch_kernel(plant.rhs_numba)


def batch_kernel(rhs):
    """The parallel kernel for one plant right-hand side (compiled once per rhs, in memory only)."""
    got = _BATCH.get(rhs)
    if got is not None:
        return got
    ns: dict = {"nb": nb, "np": np, "private_copy": private_copy, "simulate_one": simulate_one, "rhs": rhs}
    exec(compile(BATCH_SOURCE.replace("cache=True", "cache=False"), "<gfstool batch kernel>", "exec"), ns)
    batch = ns["batch"]
    _BATCH[rhs] = batch
    return batch
