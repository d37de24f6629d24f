"""Exact hold: while the FIS output is constant, an affine plant is stepped exactly with matrix exponentials.

For a plant affine in its states (x' = A x + b(u)) with u held, x(t + s) = y + [exp(s [[A, f0], [0, 0]])]_{:n, n}.
The hold samples every dt (<= HOLD_MAX_DT, HOLD_DT_NORM/||A||) and stops at the last sample before an FIS input
could leave the piece where its memberships are constant (the samples must stay inside it by the chord bound
dt^2/8 * 2 max|input''|), before the band status of ``track`` changes, or before a stop-limit state stops
increasing (where a maximum could be). An input that leaves its piece inside a sample ends the hold on the
breakpoint itself (bisection on the exact solution), so that the Runge-Kutta steps start at the kink.
"""

from __future__ import annotations

import numpy as np

from gfstool.fis.fast import CLIP
from gfstool.fis.membership import TRAP, TRI
from gfstool.sim.control import jit
from gfstool.sim.expm import affine, affine_start, expm_step, inf_norm, propagate
from gfstool.sim.monitors import record_row
from gfstool.sim.settings import HOLD_DT_NORM, HOLD_MAX_DT


@jit
def flat(ctl, y, lo, hi):
    """True when every FIS input at state y lies strictly inside a piece where every one of its memberships is
    constant (outside a tri/trap's support, on a trap's plateau, or clipped beyond the universe); lo, hi get
    that piece per input. Then the FIS output is constant while the inputs stay in their pieces."""
    s, ip, in_idx = ctl.fis, ctl.ip, ctl.in_idx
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


@jit
def _derivatives(A, f0, zn, y, dx, ddx, x):
    """At the sample y + zn: x, dx = f0 + A zn and ddx = A dx."""
    affine(A, zn, f0, dx)
    for i in range(y.shape[0]):
        x[i] = y[i] + zn[i]
    propagate(A, dx, ddx)


@jit
def _to_breakpoint(Mu, dt, z, y, in_idx, lo, hi):
    """Bisection (60 halvings) for the last time a in [0, dt) after z where every FIS input is still inside its
    piece; returns (a, z at a)."""
    m = z.shape[0]
    a = 0.0
    b = dt
    za = z.copy()
    zb = np.empty(m)
    for _ in range(60):
        c = 0.5 * (a + b)
        expm_step(Mu, c, z, zb)
        inside = True
        for q in range(in_idx.shape[0]):
            v = y[in_idx[q]] + zb[in_idx[q]]
            if not (lo[q] < v < hi[q]):
                inside = False
        if inside:
            a = c
            for i in range(m):
                za[i] = zb[i]
        else:
            b = c
    return a, za


@jit
def exact_hold(ctl, A, t, y, f0, u0, t_end, track, target, band, stop_idx, stop_limit, ymax, effort, rec, nrec):
    """Exact samples from (t, y) with u0 held while the FIS output stays constant (see the module). Updates y,
    ymax, effort and the recorded rows. Returns (samples taken (0: nothing changed), t reached, rows)."""
    n = y.shape[0]
    nu = u0.shape[0]
    in_idx = ctl.in_idx
    n_in = in_idx.shape[0]
    lo = np.empty(n_in)
    hi = np.empty(n_in)
    if not flat(ctl, y, lo, hi):
        return 0, t, nrec
    dt = min(HOLD_MAX_DT, HOLD_DT_NORM / max(inf_norm(A), 1e-300))
    if t + dt > t_end:
        return 0, t, nrec
    m = n + 1
    Mu, E, z, zn = affine_start(A, f0, dt)
    dx = np.empty(n)
    ddx = np.empty(n)
    x = np.empty(n)
    out0 = abs(target - y[track]) > band if track >= 0 else False
    acc_prev = np.zeros(n_in)  # |input''| at the previous sample
    _derivatives(A, f0, zn, y, dx, ddx, x)
    for q in range(n_in):
        acc_prev[q] = abs(ddx[in_idx[q]])
    k = 0
    while t + (k + 1) * dt <= t_end:
        propagate(E, z, zn)
        _derivatives(A, f0, zn, y, dx, ddx, x)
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
            a, za = _to_breakpoint(Mu, dt, z, y, in_idx, lo, hi)
            if a > 0.0 and (track < 0 or (abs(target - (y[track] + za[track])) > band) == out0):
                for i in range(n):
                    if y[i] + za[i] > ymax[i]:
                        ymax[i] = y[i] + za[i]
                for j in range(nu):
                    effort[j] += a * abs(u0[j])
                for i in range(n):
                    y[i] = y[i] + za[i]
                return k + 1, t + k * dt + a, nrec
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
        nrec = record_row(rec, nrec, t + k * dt, x, u0)
    if k > 0:
        for i in range(n):
            y[i] = y[i] + z[i]
    return k, t + k * dt, nrec
