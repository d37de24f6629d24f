"""Exact zero-order hold of a ``case: ode`` loop (``sim.method: exact``): a sampled controller on a plant
affine in its states and inputs (proven from the expression trees, ``gfstool.sim.ode_affine``).

Between two samples the input u is held, so the plant is x' = A x + v with v = B u + c constant. Each control
period T is cut into M sub-steps of h = T / M (h ||A||_inf <= 1); a sub-step propagates the state exactly,
x(t + h) = Phi x + Gam v with [[Phi, Gam], [0, I]] = exp(h [[A, I], [0, 0]]) (``gfstool.sim.expm.expm``, once
per scenario), and inside it the solution is the Taylor polynomial x(t + s) = sum_k s^k (A^k x + A^(k-1) v) / k!
of degree K = 20 (h ||A||_inf <= 1: remainder <= e / 21! < 1.4e-19 of the state's scale: exact in double
precision). The metrics come from that polynomial, not from samples of it: y(s) = cy . x(s) + dy is a
polynomial; its critical points in the sub-step (none when |y'(0)| exceeds the bound sum_k k |Y_k| h^(k-1) of
the change of y' over the sub-step; else sign changes of y' at Q + 1 points, then bisection) cut the
sub-step into monotone pieces, on which the zero of e = r - y (for int |e|, int t |e|, integrated exactly
from the antiderivative), the crossing of the band (settling time) and the peak (overshoot, max |e|) are
found by bisection to the last bit; int e^2 is the exact integral of the squared polynomial (terms of degree
<= K). A state's extreme (max |x_i|, ``cost.bounds``) is found where its derivative changes sign between the
sub-step's ends. The controller is ``gfstool.sim.ode_control.sample_free`` (the same sampled FIS / PID as rk4
and dop853 with ``control_dt``), the monitors at sub-step ends ``ode_kernel.watch``.

``simulate_exact`` is compiled without numba's reference counting (``_nrt=False``; its callees inherit it, the
FIS call is an explicitly NRT-free copy): it allocates nothing, its work arrays come from ``_scratch`` in the
batch, which owns every array for the call. With reference counts, every array read from a tuple field or
handed to an inlined helper cost an atomic increment and decrement (64 % of the kernel's samples under perf).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from gfstool.sim.expm import affine as _affine  # out = v + A x
from gfstool.sim.expm import expm
from gfstool.sim.ode_control import sample_free
from gfstool.sim.ode_kernel import BOUND, O_EMAX, O_NFEV, O_NREJ, O_NSTEP, O_STATUS, O_TFAIL, \
    O_TOUT, O_YMAX, O_YMIN, OK, Cold, Hot, record, reset_outputs, signals, watch

#: Taylor degree inside a sub-step, the bound on h ||A||_inf, the points where y' is checked for a sign change
DEGREE, H_NORM, CHECKS = 20, 1.0, 8
#: bisection steps (an interval of h 2^-60: below the spacing of doubles)
BISECT = 60
#: what a run computes beyond the cost's basics (``need`` bits): int e^2, int t |e|, the values of max |x_i|
#: (without it an interior extreme is located only where it could exceed the state's bound)
NEED_ISE, NEED_ITAE, NEED_XABS = 1, 2, 4
NEED_ALL = NEED_ISE | NEED_ITAE | NEED_XABS

jit = nb.njit(error_model="numpy", cache=True)
jit_inline = nb.njit(error_model="numpy", inline="always")


class ExactTables(NamedTuple):
    """One scenario's exact hold: dx/dt = A x + B u + c, y = cy . x + dy; phi, gam (n, n) of the sub-step h;
    ky (K+1, n) = cy A^k / k!, ly (K+1, n) = cy A^(k-1) / k! (ly[0] = 0), kx, lx (K+1, n, n) the same without
    cy; hp (2K+2,) = h^(m+1) / (m+1), inv (K+2,) = 1 / (m+1); M sub-steps per control period."""

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    phi: np.ndarray
    gam: np.ndarray
    ky: np.ndarray
    ly: np.ndarray
    kx: np.ndarray
    lx: np.ndarray
    hp: np.ndarray
    inv: np.ndarray
    h: float
    M: int


def substeps(As: list[np.ndarray], period: float) -> int:
    """Sub-steps per control period: the smallest M with (period / M) ||A||_inf <= H_NORM for every A."""
    rho = max(float(np.abs(A).sum(axis=1).max()) if A.size else 0.0 for A in As)
    return max(1, math.ceil(period * rho / H_NORM - 1e-12))


def tables(A: np.ndarray, B: np.ndarray, c: np.ndarray, cy: np.ndarray, period: float, M: int) -> ExactTables:
    """The exact hold's tables of one scenario (see ``ExactTables``)."""
    n = A.shape[0]
    h = period / M
    Mu = np.zeros((2 * n, 2 * n))
    Mu[:n, :n] = A
    Mu[:n, n:] = np.eye(n)
    E = expm(Mu, h)
    K = DEGREE
    kx = np.zeros((K + 1, n, n))
    lx = np.zeros((K + 1, n, n))
    P = np.eye(n)  # A^k / k!
    Q = np.zeros((n, n))  # A^(k-1) / k!
    for k in range(K + 1):
        kx[k], lx[k] = P, Q
        Q = P / (k + 1)
        P = A @ P / (k + 1)
    ky = np.einsum("i,kij->kj", cy, kx)
    ly = np.einsum("i,kij->kj", cy, lx)
    m = np.arange(2 * K + 2)
    hp = h ** (m + 1) / (m + 1)
    c_ = np.ascontiguousarray
    return ExactTables(c_(A), c_(B), c_(c), c_(E[:n, :n]), c_(E[:n, n:]), c_(ky), c_(ly), c_(kx), c_(lx), hp,
                       1.0 / np.arange(1.0, K + 3.0), float(h), int(M))


# ------------------------------------------------------------------------------------------- polynomials

@jit_inline
def _poly(Y, s):
    acc = 0.0
    for k in range(Y.shape[0] - 1, -1, -1):
        acc = acc * s + Y[k]
    return acc


@jit_inline
def _dpoly(Y, s):
    acc = 0.0
    for k in range(Y.shape[0] - 1, 0, -1):
        acc = acc * s + k * Y[k]
    return acc


@jit_inline
def _anti(Y, s, r, inv, with_g):
    """(int_0^s e, int_0^s sigma e) d sigma for e = r - y(sigma), y = sum Y_k sigma^k; inv[m] = 1 / (m + 1);
    the second only ``with_g`` (else 0)."""
    f = 0.0
    g = 0.0
    for k in range(Y.shape[0] - 1, -1, -1):
        f = f * s - Y[k] * inv[k]
        if with_g:
            g = g * s - Y[k] * inv[k + 1]
    return (f + r) * s, (g + 0.5 * r) * s * s


@jit_inline
def _root(Y, a, b, level, deriv):
    """s in [a, b] where y(s) = level (deriv 0) or y'(s) = level (deriv 1), the two ends on either side:
    bisection."""
    fa = (_dpoly(Y, a) if deriv else _poly(Y, a)) - level
    for _ in range(BISECT):
        mid = 0.5 * (a + b)
        if mid <= a or mid >= b:
            break
        fm = (_dpoly(Y, mid) if deriv else _poly(Y, mid)) - level
        if (fm < 0.0) == (fa < 0.0):
            a, fa = mid, fm
        else:
            b = mid
    return 0.5 * (a + b)


@jit_inline
def _no_critical(Y, h):
    """True when y' = sum k Y_k s^(k-1) provably keeps one sign on [0, h], by a margin far above the rounding
    of its evaluation: then the sign scan of ``interval`` finds nothing (its points' values all have that
    sign) and is skipped. Bound: y'(s) = Y_1 + 2 Y_2 s + rest, |rest| <= sum_(k>=3) k |Y_k| h^(k-1)."""
    K = Y.shape[0] - 1
    rest = 0.0
    hk = h
    for k in range(3, K + 1):
        hk *= h
        rest += k * abs(Y[k]) * hk
    a = Y[1]
    b = Y[1] + 2.0 * Y[2] * h
    margin = rest + 1e-12 * (abs(Y[1]) + 2.0 * abs(Y[2]) * h + rest)
    return (a > margin and b > margin) or (a < -margin and b < -margin)


@jit_inline
def _scan(Y, h, dsc):
    """dsc[i - 1] = y'(s_i) and dsc[CHECKS + i - 1] = s_i = h i / CHECKS for i = 1..CHECKS: ``_dpoly`` at the
    scan points with the CHECKS Horner chains interleaved (each the same operations as ``_dpoly``'s: the same
    values, without waiting CHECKS times on one chain of dependent multiply-adds)."""
    K = Y.shape[0] - 1
    for i in range(CHECKS):
        dsc[i] = 0.0
        dsc[CHECKS + i] = h * (i + 1) / CHECKS
    for k in range(K, 0, -1):
        c = k * Y[k]
        for i in range(CHECKS):
            dsc[i] = dsc[i] * dsc[CHECKS + i] + c


@jit_inline
def interval(Y, h, t0, r, band, r_final, hp, inv, crit, dsc, out, q, need):
    """The metrics over one sub-step [t0, t0 + h] where y(t0 + s) = sum Y_k s^k and r is constant: q[0..2]
    += int |e|, int e^2 (``need`` & NEED_ISE), int t |e| (& NEED_ITAE); out's peak, trough, max |e| and last
    time outside the band at the interior critical points and crossings (the ends are ``watch``'s)."""
    K = Y.shape[0] - 1
    itae = (need & NEED_ITAE) != 0
    npt = 1
    crit[0] = 0.0
    slack = 0.0  # |y'(s) - y'(0)| <= slack on [0, h]: no critical point when |y'(0)| > slack
    hk = 1.0
    for k in range(2, K + 1):
        hk *= h
        slack += k * abs(Y[k]) * hk
    if not abs(Y[1]) > slack and not _no_critical(Y, h):
        _scan(Y, h, dsc)
        d0 = Y[1]
        s0 = 0.0
        for i in range(1, CHECKS + 1):
            s1 = dsc[CHECKS + i - 1]
            d1 = dsc[i - 1]
            if (d0 < 0.0 < d1) or (d1 < 0.0 < d0):
                crit[npt] = _root(Y, s0, s1, 0.0, 1)
                npt += 1
            s0, d0 = s1, d1
    crit[npt] = h
    npt += 1
    ya = _poly(Y, 0.0)
    Fa = Ga = 0.0
    for j in range(npt - 1):
        a, b = crit[j], crit[j + 1]
        yb = _poly(Y, b)
        if j < npt - 2:  # an interior extreme
            out[O_YMAX] = max(out[O_YMAX], yb - r_final)
            out[O_YMIN] = max(out[O_YMIN], r_final - yb)
            out[O_EMAX] = max(out[O_EMAX], abs(r - yb))
        ea, eb = r - ya, r - yb
        if (ea < 0.0 < eb) or (eb < 0.0 < ea):
            z = _root(Y, a, b, r, 0)
            Fz, Gz = _anti(Y, z, r, inv, itae)
            q[0] += abs(Fz - Fa)
            if itae:
                q[2] += abs(t0 * (Fz - Fa) + Gz - Ga)
            Fa, Ga = Fz, Gz
        Fb, Gb = _anti(Y, b, r, inv, itae)
        q[0] += abs(Fb - Fa)
        if itae:
            q[2] += abs(t0 * (Fb - Fa) + Gb - Ga)
        if abs(eb) > band:
            out[O_TOUT] = t0 + b
        elif abs(ea) > band:  # leaves the band inside this monotone piece
            out[O_TOUT] = t0 + _root(Y, a, b, r - band if ea > 0.0 else r + band, 0)
        ya = yb
        Fa, Ga = Fb, Gb
    if not need & NEED_ISE:
        return
    acc = 0.0  # int_0^h e^2, e = r - y: the squared polynomial's terms of degree <= K
    for i in range(K + 1):
        ei = (r - Y[0]) if i == 0 else -Y[i]
        if 2 * i <= K:
            acc += ei * ei * hp[2 * i]
        part = 0.0
        for k in range(i + 1, K + 1 - i):  # e_k = -Y_k for k >= 1
            part += Y[k] * hp[i + k]
        acc -= 2.0 * ei * part
    q[1] += acc


@jit_inline
def state_extremes(kx, lx, vh, h, Qx, ready, x, f, fn, t0, bound, xabs, Xp, need):
    """Interior extremes of the states over a sub-step from x (derivative f at its start, fn at its end):
    where f_i and fn_i differ in sign, the extreme of x_i's polynomial; returns (code, time). Skipped where
    the bound sum_k |X_k| h^k of |x_i| on the sub-step (with a margin far above its rounding) cannot raise
    xabs[i], or, without ``need`` & NEED_XABS (the values of max |x_i| are not reported), cannot exceed
    bound[i]: the same max, the same failures. Qx[k] = lx[k] vh (the held input's part of the polynomials) is
    computed here the first time a control period needs it (ready[0] = 0 before)."""
    n = x.shape[0]
    K = kx.shape[0] - 1
    for i in range(n):
        if (f[i] < 0.0 < fn[i]) or (fn[i] < 0.0 < f[i]):
            if not need & NEED_XABS and not bound[i] < np.inf:
                continue
            if ready[0] == 0:
                for k in range(K + 1):
                    for j in range(n):
                        acc = 0.0
                        for l in range(n):
                            acc += lx[k, j, l] * vh[l]
                        Qx[k, j] = acc
                ready[0] = 1
            Xp[0] = x[i]
            ub = abs(x[i])
            hk = 1.0
            for k in range(1, K + 1):
                acc = Qx[k, i]
                for l in range(n):
                    acc += kx[k, i, l] * x[l]
                Xp[k] = acc
                hk *= h
                ub += abs(acc) * hk
            ub *= 1.0 + 1e-12
            if ub <= xabs[i] or (not need & NEED_XABS and ub <= bound[i]):
                continue
            s = _root(Xp, 0.0, h, 0.0, 1)
            v = abs(_poly(Xp, s))
            xabs[i] = max(xabs[i], v)
            if v > bound[i]:
                return BOUND, t0 + s
    return OK, 0.0


@jit
def _scratch(n, nch, nu):
    """``simulate_exact``'s work arrays (``W``, unpacked at its top in this order): x, xn, f, fn, v, g (n,);
    Y, Xp, qy (K+1,); zero (max(K+1, n),); Qx (K+1, n); crit, dsc; ready (1,) int; q (3,); uh (n_u,); e0, m0
    and the controller's e, mm (n_ch,); its g (3,)."""
    K = DEGREE
    return (np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(K + 1),
            np.empty(K + 1), np.zeros(K + 1), np.zeros(max(K + 1, n)), np.zeros((K + 1, n)), np.empty(CHECKS + 2),
            np.empty(2 * CHECKS), np.zeros(1, dtype=np.int64), np.zeros(3), np.zeros(nu), np.empty(nch),
            np.empty(nch), np.empty(nch), np.empty(nch), np.empty(3))


#: compiled without NRT (no reference counts: every array comes from the caller, ``_scratch``): numba's
#: atomic reference counts of the tuples' and inlined callees' arrays were 64 % of the kernel's samples
@nb.njit(nogil=True, error_model="numpy", cache=True, _nrt=False)
def simulate_exact(H, C, st, T, w0, zd, gains, band, r_final, bound, out, xabs, wfin, rec, need, W):
    """One sampled closed loop from w0 over [0, st.t_end] (a whole number of st.ctl_dt) with the exact hold
    ``T``: the arguments and outputs of ``ode_kernel.simulate_ode``; returns the number of recorded rows.
    ``need``: NEED_* bits (NEED_ALL: every metric; the others' columns are left 0); ``W`` = ``_scratch``."""
    m = w0.shape[0]
    n = H.n
    nu = C.u_lo.shape[0]
    qo = n + H.n_z
    x, xn, f, fn, v, g, Y, Xp, qy, zero, Qx, crit, dsc, ready, q, uh, e0, m0, se, smm, sg = W
    for i in range(n):
        x[i] = w0[i]
    for i in range(qy.shape[0]):
        qy[i] = 0.0
    for i in range(zero.shape[0]):
        zero[i] = 0.0
    for i in range(3):
        q[i] = 0.0
    for j in range(nu):
        uh[j] = 0.0
    ready[0] = 0
    reset_outputs(out, xabs, n)
    for i in range(m):
        wfin[i] = w0[i]
    for i in range(n):
        xn[i] = x[i]
    from_signals(H, C, xn, e0, m0, zd)
    sample_free(H, C, st, 0.0, x, zd, gains, uh, se, smm, sg)
    status = watch(H, 0.0, x, band, r_final, bound, xabs, out)
    t_fail = 0.0
    nrec = record(rec, np.int64(0), 0.0, x, uh, C, n)
    Ks = int(round(st.t_end / st.ctl_dt))
    g_next = 1
    nsub = 0
    nfis = 1
    h = T.h
    t = 0.0
    for ks in range(Ks):
        if status != OK:
            break
        t_s = ks * st.ctl_dt
        _affine(T.B, uh, T.c, v)  # v = B u + c, g = Gam v, the input's part of the polynomials
        _affine(T.gam, v, zero, g)
        _affine(T.ly, v, zero, qy)
        ready[0] = 0  # Qx of this period not computed yet (state_extremes)
        _affine(T.A, x, v, f)
        for j in range(T.M):
            t0 = t_s + j * h
            H.measure(t0 + 0.5 * h, x, H.pc, H.m, H.m)  # r inside the sub-step, y at its start
            r = H.m[0]
            _affine(T.ky, x, qy, Y)
            Y[0] = H.m[1]
            interval(Y, h, t0, r, band, r_final, T.hp, T.inv, crit, dsc, out, q, need)
            _affine(T.phi, x, g, xn)
            _affine(T.A, xn, v, fn)
            code, tb = state_extremes(T.kx, T.lx, v, h, Qx, ready, x, f, fn, t0, bound, xabs, Xp, need)
            t = t_s + (j + 1) * h if j + 1 < T.M else (ks + 1) * st.ctl_dt
            for i in range(n):
                x[i] = xn[i]
                f[i] = fn[i]
            nsub += 1
            if code != OK:
                status, t_fail = code, tb
                break
            status = watch(H, t, x, band, r_final, bound, xabs, out)
            if status != OK:
                t_fail = t
                break
        for j in range(nu):
            wfin[qo + 3 + j] += abs(uh[j]) * st.ctl_dt
            wfin[qo + 3 + nu + j] += uh[j] * uh[j] * st.ctl_dt
        if status != OK:
            break
        if ks + 1 < Ks:
            sample_free(H, C, st, t, x, zd, gains, uh, se, smm, sg)
            nfis += 1
        if st.rec_dt > 0 and (abs(t - g_next * st.rec_dt) <= 1e-9 * st.rec_dt or ks + 1 == Ks):
            nrec = record(rec, nrec, t, x, uh, C, n)
            g_next += 1
    out[O_STATUS] = status
    out[O_NFEV] = nfis
    out[O_NSTEP] = nsub
    out[O_NREJ] = 0
    out[O_TFAIL] = np.nan if status == OK else t_fail
    for i in range(n):
        wfin[i] = x[i]
    for i in range(3):
        wfin[qo + i] = q[i]
    return nrec


@jit
def from_signals(H, C, x, e0, m0, zd):
    """No derivative kick: each channel's previous sample starts at its signal (``simulate_ode``'s start);
    x is a copy of the state (``measure`` may write it)."""
    signals(H, C, 0.0, x, e0, m0)
    for k in range(e0.shape[0]):
        zd[k, 1] = m0[k]


@nb.njit(nogil=True, error_model="numpy", cache=True)
def simulate_exact_batch(q0, q1, S, wiring, fis, IP, OP, CONS, TAB, pidx, PC, U_LO, U_HI, ch_i, ch_f, zidx, dims, st,
                         Ts, W0, ZD, G, band, r_final, bound, OUT, XABS, WFIN, REC, NREC, need):
    """``simulate_exact`` for the simulations q0 <= q < q1 of a batch in one call (no Python call, no argument
    typing per simulation): simulation q is individual pidx[q] (rows of IP, OP, CONS, TAB: its FIS parameters
    and output table) in scenario q % S (its exact hold Ts[q % S]); PC, U_LO, U_HI, W0, ZD, G, band, r_final,
    bound and the outputs OUT, XABS, WFIN, REC, NREC have one row per simulation. ``wiring`` = (measure,
    plant, observe, outputs); dims = (n, n_z, n_in, n_out, n_ye, n_u, n_work); the channel tables ch_i, ch_f,
    zidx are shared (read only); ``need`` as in ``simulate_exact``."""
    measure, plant, observe, outputs = wiring
    n, n_z, n_in, n_out, n_ye, nu, n_work = dims[0], dims[1], dims[2], dims[3], dims[4], dims[5], dims[6]
    nch = ch_i.shape[0]
    for q in range(q0, q1):
        p = pidx[q]
        H = Hot(measure, plant, PC[q], np.zeros(2 + 2 * nch), n, n_z)
        C = Cold(observe, outputs, fis, IP[p], OP[p], CONS[p], U_LO[q], U_HI[q], ch_i, ch_f, zidx,
                 np.zeros(1 + 3 * nch), np.zeros(n_in), np.zeros(n_out), np.zeros(n_ye), np.zeros(nu),
                 np.zeros(n_work), TAB[p])
        NREC[q] = simulate_exact(H, C, st, Ts[q % S], W0[q], ZD[q], G[q], band[q], r_final[q], bound[q], OUT[q],
                                 XABS[q], WFIN[q], REC[q], need, _scratch(n, nch, nu))
