"""The whole F-4-style closed loop as one numba kernel: linear ZOH plant + PID + (optional) FIS gains.

This is the fast path of ``gfstool.cases.f4.simulate``; the numpy lockstep loop there stays the reference
(``tests/test_f4_fast.py`` compares the two). One compiled function runs every trace ``(p, s)`` of the
population x scenario grid in parallel (``prange`` over ``P * S``), each trace a plain scalar loop over time,
so there is no per-step Python or numpy overhead.

Semantics, step ``k`` (identical to the numpy loop with ``ScheduledPidController``/``PidController``):
``y = C x``; a non-finite ``y`` or ``|y| > bound`` marks the trace diverged (state frozen at 0 from then on);
``e = r - y``; ``e_i = e_i + dt e``; ``e_d = (e - e_prev) / dt`` or the filtered form; gains fixed or from the
FIS on ``(signal + in_offset) / in_scale`` scaled by ``out_scale``; ``u = Kp e + Ki e_i + Kd e_d`` with
conditional-integration clamp; then the actuator (rate limit, saturation) and ``x = A x + B u``.

FIS class the kernel covers (``fis_unsupported`` names what it does not): one FIS whose inputs are tri/trap
MFs, rules with AND (min/prod) or OR (max/probor), NOT and weights, and either a Mamdani FIS defuzzified by
``wtaver`` (weighted average of MF centres, aggregation max or sum) or a Sugeno FIS with constant consequents
(``wtaver``/``wtsum``). Anything else (centroid, linear consequents, several FISs, back-calculation
anti-windup) runs on the numpy path.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from gfstool.controllers.pid import PidConfig
from gfstool.fis import compiled as C
from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.fis.fast import trap_mu
from gfstool.fis.membership import CONSTANT, TRAP, TRI, mf_centre


def fis_unsupported(c: CompiledFis) -> str | None:
    """Why the fused kernel cannot evaluate ``c`` (None when it can)."""
    beyond = c.beyond_classic()  # the registry's further MFs / operators / engines: not in this kernel
    if beyond is not None:
        return beyond
    if not np.all(np.isin(c.in_type, (TRI, TRAP))):
        return "input MFs other than tri/trap"
    if c.is_sugeno:
        if not np.all(c.out_type == CONSTANT):
            return "Sugeno linear consequents"
        if c.defuzz_op not in (C.WTAVER, C.WTSUM):
            return "Sugeno defuzzification other than wtaver/wtsum"
    elif c.defuzz_op != C.WTAVER:
        return "Mamdani defuzzification other than wtaver"
    return None


def centres(c: CompiledFis, params: FisParams) -> np.ndarray:
    """Per-individual output-MF centres ``(P, Mo)``: the wtaver centre (Mamdani) or the constant (Sugeno)."""
    op = params.out_params
    if c.is_sugeno:
        return np.ascontiguousarray(op[..., -1], dtype=np.float64)
    out = np.empty(op.shape[:2])
    for j, t in enumerate(c.out_type):
        out[:, j] = mf_centre(int(t), op[:, j])
    return out


@nb.njit(cache=True)
def _fis_point(p, xin, in_type, in_var, in_start, ante, neg, conn, weight, in_range, clip, and_prod, or_probor,
               ip, cons, cen, out_start, agg_sum, sugeno, wtsum, default, mu, w, act, y):
    n_in = in_range.shape[0]
    if clip:
        for i in range(n_in):
            v = xin[i]
            if v < in_range[i, 0]:
                v = in_range[i, 0]
            if v > in_range[i, 1]:
                v = in_range[i, 1]
            xin[i] = v
    for m in range(in_type.shape[0]):
        xv = xin[in_var[m]]
        if in_type[m] == 0:  # TRI
            mu[m] = trap_mu(xv, ip[p, m, 0], ip[p, m, 1], ip[p, m, 1], ip[p, m, 2])
        else:
            mu[m] = trap_mu(xv, ip[p, m, 0], ip[p, m, 1], ip[p, m, 2], ip[p, m, 3])
    R = ante.shape[0]
    for r in range(R):
        if conn[r] == 0:
            acc = 1.0
            for i in range(n_in):
                a = ante[r, i]
                if a >= 0:
                    v = mu[in_start[i] + a]
                    if neg[r, i]:
                        v = 1.0 - v
                    if and_prod:
                        acc = acc * v
                    elif v < acc:
                        acc = v
        else:
            acc = 0.0
            lsum = 0.0
            for i in range(n_in):
                a = ante[r, i]
                if a >= 0:
                    v = mu[in_start[i] + a]
                    if neg[r, i]:
                        v = 1.0 - v
                    if or_probor:
                        lsum += math.log1p(-min(v, 1.0))
                    elif v > acc:
                        acc = v
            if or_probor:
                acc = -math.expm1(lsum)
        w[r] = acc * weight[r]
    n_out = out_start.shape[0] - 1
    for o in range(n_out):
        s0 = out_start[o]
        K = out_start[o + 1] - s0
        if sugeno:
            tot = 0.0
            num = 0.0
            for r in range(R):
                c = cons[p, r, o]
                if c >= 0:
                    tot += w[r]
                    num += w[r] * cen[p, s0 + c]
            if not tot > 0.0:
                y[o] = default[o]
            elif wtsum:
                y[o] = num
            else:
                y[o] = num / tot
        else:
            for k in range(K):
                act[k] = 0.0
            for r in range(R):
                c = cons[p, r, o]
                if c >= 0:
                    if agg_sum:
                        act[c] += w[r]
                    elif w[r] > act[c]:
                        act[c] = w[r]
            tot = 0.0
            num = 0.0
            for k in range(K):
                tot += act[k]
                num += act[k] * cen[p, s0 + k]
            y[o] = num / tot if tot > 0.0 else default[o]


@nb.njit(cache=True, parallel=True)
def _loop(Ad, Bd, Cd, ulo, uhi, rate, T, dt, ref, bound, filt, nf, clamp, use_fis, G,
          in_type, in_var, in_start, ante, neg, conn, weight, in_range, clip, and_prod, or_probor,
          ip, cons, cen, out_start, agg_sum, sugeno, wtsum, default, in_sig, out_gain, off, scale, osc,
          record, ys, us, div, lim, grec):
    P = ys.shape[0]
    S = ys.shape[1]
    n = Ad.shape[1]
    n_in = in_range.shape[0]
    n_out = out_start.shape[0] - 1
    kmax = 1
    for o in range(n_out):
        kk = out_start[o + 1] - out_start[o]
        if kk > kmax:
            kmax = kk
    for idx in nb.prange(P * S):
        p = idx // S
        s = idx % S
        x = np.zeros(n)
        xn = np.zeros(n)
        mu = np.zeros(max(in_type.shape[0], 1))
        w = np.zeros(max(ante.shape[0], 1))
        act = np.zeros(kmax)
        yf = np.zeros(max(n_out, 1))
        xin = np.zeros(max(n_in, 1))
        sig = np.zeros(3)
        gain = np.zeros(3)
        e_int = 0.0
        e_prev = ref  # pid_init(r - y0), y0 = C 0 = 0
        e_der = 0.0
        u_prev = 0.0
        dv = False
        nlim = 0.0
        lo = ulo[s]
        hi = uhi[s]
        du = rate[s] * dt
        if not use_fis:
            gain[0] = G[p, s, 0]
            gain[1] = G[p, s, 1]
            gain[2] = G[p, s, 2]
        for k in range(T):
            y = 0.0
            for j in range(n):
                y += Cd[s, j] * x[j]
            if not (math.isfinite(y) and abs(y) <= bound):
                dv = True
            if dv:
                for j in range(n):
                    x[j] = 0.0
            ys[p, s, k] = y
            e = ref - (0.0 if dv else y)
            ei = e_int + dt * e
            de = e - e_prev
            if filt:
                ed = (e_der + nf * de) / (1.0 + nf * dt)
            else:
                ed = de / dt
            if use_fis:
                sig[0] = (e + off) / scale
                sig[1] = (ei + off) / scale
                sig[2] = (ed + off) / scale
                for i in range(n_in):
                    xin[i] = sig[in_sig[i]]
                _fis_point(p, xin, in_type, in_var, in_start, ante, neg, conn, weight, in_range, clip, and_prod,
                           or_probor, ip, cons, cen, out_start, agg_sum, sugeno, wtsum, default, mu, w, act, yf)
                for o in range(n_out):
                    gain[out_gain[o]] = osc[out_gain[o]] * yf[o]
            kp = gain[0]
            ki = gain[1]
            kd = gain[2]
            u = kp * e + ki * ei + kd * ed
            if clamp:
                push = ki * e
                if (u > hi and push > 0) or (u < lo and push < 0):
                    ei = e_int
                    u = kp * e + ki * ei + kd * ed
            ucmd = min(max(u, lo), hi)
            e_int = ei
            e_prev = e
            e_der = ed
            ua = ucmd
            if math.isfinite(du):
                ua = min(max(ua, u_prev - du), u_prev + du)
            ua = min(max(ua, lo), hi)
            if dv or not math.isfinite(ua):
                ua = 0.0
            if ua != ucmd or ua <= lo or ua >= hi:
                nlim += 1.0
            us[p, s, k] = ua
            if record:
                grec[p, s, k, 0] = kp
                grec[p, s, k, 1] = ki
                grec[p, s, k, 2] = kd
            u_prev = ua
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += Ad[s, i, j] * x[j]
                xn[i] = acc + Bd[s, i] * ua
            for i in range(n):
                x[i] = xn[i]
        div[p, s] = dv
        lim[p, s] = nlim / T


def _f(a, dtype=np.float64):
    return np.ascontiguousarray(a, dtype=dtype)


_DUMMY_FIS = None


def _dummy_fis_args():
    i0 = np.zeros(0, dtype=np.int64)
    return (i0, i0, np.zeros(1, np.int64), np.zeros((0, 0), np.int64), np.zeros((0, 0), np.int64), i0,
            np.zeros(0), np.zeros((0, 2)), False, False, False, np.zeros((1, 0, 4)), np.zeros((1, 0, 0), np.int64),
            np.zeros((1, 0)), np.zeros(1, np.int64), False, False, False, np.zeros(0), i0, i0, 0.0, 1.0,
            np.ones(3))


def run_loop(plant, T: int, ref: float, bound: float, cfg: PidConfig, *, gains: np.ndarray | None = None,
             fis: CompiledFis | None = None, params: FisParams | None = None,
             in_sig: tuple[int, ...] = (0, 1, 2), out_gain: tuple[int, ...] = (0, 1, 2),
             in_offset: float = 2.5, in_scale: float = 5.0, out_scale=(20.0, 5.0, 10.0), P: int | None = None,
             record_gains: bool = False):
    """Run the fused loop. Either ``gains (P, S, 3)`` fixed ``(Kp, Ki, Kd)`` or a ``fis`` with ``params`` of
    ``P`` individuals (or 1, broadcast to ``P``). ``plant`` is a ``LinearPlant``; ``T`` samples.

    Returns ``(y (P, S, T), u (P, S, T), diverged (P, S), sat_frac (P, S), gains (P, S, T, 3) or None)``.
    """
    if cfg.anti_windup == "backcalc":
        raise ValueError("the fused loop has no back-calculation anti-windup")
    S = plant.n_conditions
    lo = _f(np.broadcast_to(np.maximum(plant.u_lo, cfg.u_lo), (S,)))
    hi = _f(np.broadcast_to(np.minimum(plant.u_hi, cfg.u_hi), (S,)))
    common = (_f(plant.Ad), _f(plant.Bd), _f(plant.Cd), lo, hi, _f(plant.rate), int(T), float(cfg.dt), float(ref),
              float(bound), cfg.n_filter is not None, float(cfg.n_filter or 0.0), cfg.anti_windup == "clamp")
    if fis is None:
        if gains is None:
            raise ValueError("give gains or a fis")
        G = _f(gains)
        P = G.shape[0]
        fis_args = _dummy_fis_args()
        use_fis = False
    else:
        why = fis_unsupported(fis)
        if why:
            raise ValueError(f"the fused loop does not support {why}")
        params = fis.params(1) if params is None else params
        Pp = params.size
        P = Pp if P is None else P
        if Pp not in (1, P):
            raise ValueError(f"FIS params hold {Pp} individuals but the loop runs {P}")
        ip, cons, cen = _f(params.in_params), _f(params.cons, np.int64), _f(centres(fis, params))
        if Pp == 1 and P > 1:
            ip, cons, cen = (np.ascontiguousarray(np.broadcast_to(a, (P,) + a.shape[1:])) for a in (ip, cons, cen))
        G = np.zeros((1, 1, 3))
        c = fis
        fis_args = (_f(c.in_type, np.int64), _f(c.in_var, np.int64), _f(c.in_start, np.int64),
                    _f(c.ante, np.int64), _f(c.neg, np.int64), _f(c.conn, np.int64), _f(c.weight),
                    _f(c.in_range), bool(c.clip_inputs), c.and_op == C.AND_PROD, c.or_op == C.OR_PROBOR,
                    ip, cons, cen, _f(c.out_start, np.int64), c.agg_op != C.AGG_MAX, bool(c.is_sugeno),
                    c.defuzz_op == C.WTSUM, _f(c.default), _f(in_sig, np.int64), _f(out_gain, np.int64),
                    float(in_offset), float(in_scale), _f(out_scale))
        use_fis = True
    ys = np.empty((P, S, T))
    us = np.empty((P, S, T))
    div = np.zeros((P, S), dtype=np.bool_)
    lim = np.zeros((P, S))
    grec = np.zeros((P, S, T, 3)) if record_gains else np.zeros((1, 1, 1, 3))
    _loop(*common, use_fis, G, *fis_args, record_gains, ys, us, div, lim, grec)
    return ys, us, div, lim, (grec if record_gains else None)


__all__ = ["centres", "fis_unsupported", "run_loop"]
