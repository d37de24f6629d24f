"""Linear tail: once the closed loop is quiet, the rest of the run on the loop linearised there, in closed form.

At (t, y) the loop is d' = J d + f0 with d = x - y, J by central differences of the closed-loop derivative
(the input likewise: u = u0 + G d). The model is propagated with matrix exponentials in samples of dt (monitors:
maxima, band, stop limit, trapezoidal effort) until its derivative has decayed below TAIL_DECAY |f0|, checked
against the true closed-loop derivative there (within TAIL_CHECK |f0|), then jumped to t_end exactly.
"""

from __future__ import annotations

import numpy as np

from gfstool.sim.control import closed_loop, jit
from gfstool.sim.expm import affine_start, expm, expm_step, inf_norm, propagate
from gfstool.sim.settings import TAIL_CHECK, TAIL_DECAY, TAIL_MAX_SAMPLES


@jit
def linearise(rhs, ctl, pp, t, y, J, G, fp, fm, up, um):
    """J (n, n) and G (n_u, n): central differences of the closed-loop derivative and input at (t, y)."""
    n = y.shape[0]
    yp = y.copy()
    for k in range(n):
        d = 1e-7 * max(1.0, abs(y[k]))
        yp[k] = y[k] + d
        closed_loop(rhs, ctl, pp, t, yp, fp, up)
        yp[k] = y[k] - d
        closed_loop(rhs, ctl, pp, t, yp, fm, um)
        yp[k] = y[k]
        for i in range(n):
            J[i, k] = (fp[i] - fm[i]) / (2.0 * d)
        for j in range(G.shape[0]):
            G[j, k] = (up[j] - um[j]) / (2.0 * d)


@jit
def _model_derivative(J, f0, z, i):
    """Component i of the model's derivative f0 + J z."""
    acc = f0[i]
    for j in range(J.shape[0]):
        acc += J[i, j] * z[j]
    return acc


@jit
def tail(rhs, ctl, pp, t, y, f0, u0, t_end, track, target, band, stop_idx, stop_limit, ymax, effort):
    """The rest of the run from (t, y) on the linearised loop (see the module). Returns (code, t_stop, t_out,
    nfev): code 0 rejected (nothing changed), 1 accepted (y = x(t_end), ymax and effort updated), 2 accepted
    with the stop limit crossed at t_stop; t_out -1 when never outside the band."""
    n = y.shape[0]
    nu = u0.shape[0]
    J = np.zeros((n, n))
    G = np.zeros((nu, n))
    fp = np.empty(n)
    fm = np.empty(n)
    up = np.empty(nu)
    um = np.empty(nu)
    linearise(rhs, ctl, pp, t, y, J, G, fp, fm, up, um)
    nfev = 2 * n
    fmax0 = 0.0
    for i in range(n):
        fmax0 = max(fmax0, abs(f0[i]))
    nrm = inf_norm(J)
    tau = t_end - t
    if tau <= 0.0 or not (nrm < np.inf):
        return 0, t, -1.0, nfev
    dt = min(0.05, 8.0 / max(nrm, 1e-300), tau)
    m = n + 1
    Mu, E, z, zn = affine_start(J, f0, dt)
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
            E = expm(Mu, h)
        propagate(E, z, zn)
        s += h
        dmax = 0.0
        for i in range(n):
            dmax = max(dmax, abs(_model_derivative(J, f0, zn, i)))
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
                _commit(y, x, ymax, ym, effort, eff)
                return 2, t + s, t_out, nfev
        for i in range(m):
            z[i] = zn[i]
        if s >= tau:
            decayed = dmax <= TAIL_DECAY * fmax0
            break
        if dmax <= TAIL_DECAY * fmax0:
            decayed = True
            break
    if not decayed:
        return 0, t, -1.0, nfev
    # the model against the true closed loop where it has decayed
    closed_loop(rhs, ctl, pp, t + s, x, fp, up)
    nfev += 1
    err = 0.0
    for i in range(n):
        err = max(err, abs(fp[i] - _model_derivative(J, f0, z, i)))
    if not (err <= TAIL_CHECK * fmax0):
        return 0, t, -1.0, nfev
    if s < tau:  # the rest in one exact jump (the motion left is below TAIL_DECAY of the switch's)
        expm_step(Mu, tau - s, z, zn)
        for j in range(nu):
            eff[j] += ua[j] * (tau - s)
        for i in range(n):
            x[i] = y[i] + zn[i]
            if x[i] > ym[i]:
                ym[i] = x[i]
        if track >= 0 and abs(target - x[track]) > band:
            t_out = t_end
    _commit(y, x, ymax, ym, effort, eff)
    for k in range(stop_idx.shape[0]):
        if ymax[stop_idx[k]] > stop_limit:
            return 2, t_end, t_out, nfev
    return 1, t_end, t_out, nfev


@jit
def _commit(y, x, ymax, ym, effort, eff):
    """Accept the tail: y = x, ymax = ym, effort += eff."""
    for i in range(y.shape[0]):
        y[i] = x[i]
        ymax[i] = ym[i]
    for j in range(effort.shape[0]):
        effort[j] += eff[j]
