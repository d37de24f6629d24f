"""The whole F-4-style closed loop as one numba kernel: linear ZOH plant + PID + (optional) FIS gains.

This is the fast path of ``gfstool.cases.f4.simulate``; the numpy lockstep loop there is the independent
reference (``tests/test_f4_fast.py`` compares the two) and runs what this kernel does not cover. One compiled
function runs every trace ``(p, s)`` of the population x scenario grid in parallel (``prange`` over
``P * S``), each trace a plain scalar loop over time, so there is no per-step Python or numpy overhead.

Semantics, step ``k`` (identical to the numpy loop with ``ScheduledPidController``/``PidController``):
``y = C x``; a non-finite ``y`` or ``|y| > bound`` marks the trace diverged (state frozen at 0 from then on);
``e = r - y``; ``e_i = e_i + dt e``; ``e_d = (e - e_prev) / dt`` or the filtered form; gains fixed or from the
FIS on ``(signal + in_offset) / in_scale`` scaled by ``out_scale``; ``u = Kp e + Ki e_i + Kd e_d`` with
conditional-integration clamp; then the actuator (rate limit, saturation) and ``x = A x + B u``.

The FIS is evaluated by ``gfstool.fis.fast.fis_eval_classic`` (the one FIS kernel's classic path, inlined into
the time loop: no call level per step). The class of FIS this loop takes
(``fis_unsupported`` names what it does not) is the one it was validated on against the numpy loop: one FIS
whose inputs are tri/trap MFs, rules with AND (min/prod) or OR (max/probor), NOT and weights, and either a
Mamdani FIS defuzzified by ``wtaver`` (aggregation max or sum) or a Sugeno FIS with constant consequents
(``wtaver``/``wtsum``). Anything else (centroid, linear consequents, several FISs, back-calculation
anti-windup) runs on the numpy path.

What travels into the kernel: ``LoopSettings`` (scalars), ``LoopPlant`` (the S discrete plants),
``FastFis`` (the FIS structure), ``GainFis`` (the P individuals' parameters, the wiring), ``LoopOutputs`` (the
preallocated results), all named tuples (numba passes them as records, fields by name).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numba as nb
import numpy as np

from gfstool.controllers.pid import PidConfig
from gfstool.fis import compiled as C
from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.fis.fast import WORK, FastFis, classic_ok, fast_params, fast_structure, fis_eval_classic, private_copy
from gfstool.fis.membership import CONSTANT, TRAP, TRI


class LoopSettings(NamedTuple):
    """Scalars of one run: ``T`` samples of ``dt`` s, step reference ``ref``, divergence ``bound`` (|y|)."""

    T: int
    dt: float
    ref: float
    bound: float
    filt: bool  # filtered derivative ``(e_d + N de) / (1 + N dt)``
    n_filter: float  # N (rad/s), read when ``filt``
    clamp: bool  # conditional-integration anti-windup
    use_fis: bool  # gains from ``GainFis``, else the fixed ``gains``
    record: bool  # fill ``LoopOutputs.gains``


class LoopPlant(NamedTuple):
    """The S discrete plants ``x+ = Ad x + Bd u``, ``y = Cd x`` and their actuators."""

    Ad: np.ndarray  # (S, n, n)
    Bd: np.ndarray  # (S, n)
    Cd: np.ndarray  # (S, n)
    u_lo: np.ndarray  # (S,) saturation (plant and PID limits combined)
    u_hi: np.ndarray  # (S,)
    rate: np.ndarray  # (S,) rate limit (units per s; inf: none)


class GainFis(NamedTuple):
    """The gain-scheduling FIS (its ``FastFis`` structure travels beside it: numba's parallel loop takes no
    tuple inside a tuple): P individuals' parameter rows and the wiring signal -> FIS input (``in_sig``
    indices into (e, e_int, e_der)) and FIS output -> gain (``out_gain`` into (Kp, Ki, Kd))."""

    ip: np.ndarray  # (P, Mi, 4)
    op: np.ndarray  # (P, Mo, K)
    cons: np.ndarray  # (P, R, n_out) int64
    in_sig: np.ndarray  # (n_in,) int64
    out_gain: np.ndarray  # (n_out,) int64
    in_offset: float
    in_scale: float
    out_scale: np.ndarray  # (3,) gain = out_scale[g] * FIS output


class LoopOutputs(NamedTuple):
    """What the kernel fills: ``y``, applied ``u`` (P, S, T); ``diverged``, ``sat_frac`` (P, S); the gains
    (P, S, T, 3) when recording (else a (1, 1, 1, 3) placeholder)."""

    y: np.ndarray
    u: np.ndarray
    diverged: np.ndarray
    sat_frac: np.ndarray
    gains: np.ndarray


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
    if not classic_ok(c):  # what fis_eval_classic evaluates; implied by the checks above
        return "a FIS beyond fis_eval_classic"
    return None


@nb.njit(cache=True, inline="always")
def _pid_signals(e, e_int, e_prev, e_der, st):
    """This step's integral and (filtered) derivative of the error."""
    ei = e_int + st.dt * e
    de = e - e_prev
    if st.filt:
        ed = (e_der + st.n_filter * de) / (1.0 + st.n_filter * st.dt)
    else:
        ed = de / st.dt
    return ei, ed


@nb.njit(cache=True, inline="always")
def _fis_gains(s, ip, op, cons, in_sig, out_gain, off, scale, osc, e, ei, ed, sig, xin, yf, work, gain):
    """gain[out_gain[o]] = osc * FIS output o on the scaled signals ((e, e_int, e_der) + off) / scale."""
    sig[0] = (e + off) / scale
    sig[1] = (ei + off) / scale
    sig[2] = (ed + off) / scale
    for i in range(xin.shape[0]):
        xin[i] = sig[in_sig[i]]
    fis_eval_classic(s, ip, op, cons, xin, yf, work)
    for o in range(yf.shape[0]):
        gain[out_gain[o]] = osc[out_gain[o]] * yf[o]


@nb.njit(cache=True, parallel=True)
def _loop(st, pl, G, fis, g, out):
    """Every trace (p, s) of ``out.y``'s (P, S) grid; ``G (P, S, 3)`` fixed gains when not ``st.use_fis``, else
    the FIS ``fis`` (``FastFis``) with ``g``."""
    # arrays out of the tuples before the parallel loop: numba's parfor writes through a tuple field did not
    # reach the caller's arrays
    ys, us, div, lim, grec = out.y, out.u, out.diverged, out.sat_frac, out.gains
    Ad, Bd, Cd = pl.Ad, pl.Bd, pl.Cd
    P = ys.shape[0]
    S = ys.shape[1]
    n = Ad.shape[1]
    T = st.T
    for idx in nb.prange(P * S):
        p = idx // S
        s = idx % S
        x = np.zeros(n)
        xn = np.zeros(n)
        # this thread's own copies of every array read in the time loop: shared arrays would share their
        # reference counts between threads (see fis.fast.private_copy; the wiring arrays read through ``g``
        # every step made two threads slower than one)
        fs = private_copy(fis)
        ip = g.ip[p].copy()
        op = g.op[p].copy()
        cons = g.cons[p].copy()
        in_sig = g.in_sig.copy()
        out_gain = g.out_gain.copy()
        osc = g.out_scale.copy()
        off = g.in_offset
        scale = g.in_scale
        work = np.empty(fs.ints[WORK])
        xin = np.zeros(g.in_sig.shape[0])
        yf = np.zeros(g.out_gain.shape[0])
        sig = np.zeros(3)
        gain = np.zeros(3)
        e_int = 0.0
        e_prev = st.ref  # pid_init(r - y0), y0 = C 0 = 0
        e_der = 0.0
        u_prev = 0.0
        dv = False
        nlim = 0.0
        lo = pl.u_lo[s]
        hi = pl.u_hi[s]
        du = pl.rate[s] * st.dt
        if not st.use_fis:
            gain[0] = G[p, s, 0]
            gain[1] = G[p, s, 1]
            gain[2] = G[p, s, 2]
        for k in range(T):
            y = 0.0
            for j in range(n):
                y += Cd[s, j] * x[j]
            if not (math.isfinite(y) and abs(y) <= st.bound):
                dv = True
            if dv:
                for j in range(n):
                    x[j] = 0.0
            ys[p, s, k] = y
            e = st.ref - (0.0 if dv else y)
            ei, ed = _pid_signals(e, e_int, e_prev, e_der, st)
            if st.use_fis:
                _fis_gains(fs, ip, op, cons, in_sig, out_gain, off, scale, osc, e, ei, ed, sig, xin, yf, work, gain)
            kp = gain[0]
            ki = gain[1]
            kd = gain[2]
            u = kp * e + ki * ei + kd * ed
            if st.clamp:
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
            if st.record:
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


@lru_cache(maxsize=1)
def _placeholder_fis() -> CompiledFis:
    """A one-rule Sugeno FIS whose ``FastFis`` stands in for the gains FIS of a fixed-gain loop (never evaluated;
    a real structure, so it has every field ``fast_structure`` gives)."""
    from gfstool.fis import compile_fis
    from gfstool.spec.fis import FisSpec

    return compile_fis(FisSpec.model_validate({
        "name": "fixed_gains", "type": "sugeno", "defuzzification": "wtaver",
        "inputs": [{"name": "e", "range": [0.0, 1.0], "terms": [{"name": "all", "tri": [0.0, 0.5, 1.0]}]}],
        "outputs": [{"name": "k", "range": [0.0, 1.0], "terms": [{"name": "c", "constant": [0.0]}]}],
        "rules": [{"if": {"e": "all"}, "then": {"k": "c"}}]}))


def _no_fis(P: int) -> tuple[FastFis, GainFis]:
    """A placeholder FIS and ``GainFis`` for fixed gains (the numba types of a real one; never evaluated)."""
    c = _placeholder_fis()
    ip, op, cons = fast_params(c.params(P))
    i0 = np.zeros(0, np.int64)
    return fast_structure(c), GainFis(ip, op, cons, i0, i0, 0.0, 1.0, np.ones(3))


def _gain_fis(fis: CompiledFis, params: FisParams | None, P: int | None, in_sig, out_gain, in_offset, in_scale,
              out_scale) -> tuple[FastFis, GainFis, int]:
    why = fis_unsupported(fis)
    if why:
        raise ValueError(f"the fused loop does not support {why}")
    params = fis.params(1) if params is None else params
    Pp = params.size
    P = Pp if P is None else P
    if Pp not in (1, P):
        raise ValueError(f"FIS params hold {Pp} individuals but the loop runs {P}")
    ip, op, cons = fast_params(params)
    if Pp == 1 and P > 1:
        ip, op, cons = (np.ascontiguousarray(np.broadcast_to(a, (P,) + a.shape[1:])) for a in (ip, op, cons))
    return fast_structure(fis), GainFis(ip, op, cons, _f(in_sig, np.int64), _f(out_gain, np.int64),
                   float(in_offset), float(in_scale), _f(out_scale)), P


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
    pl = LoopPlant(_f(plant.Ad), _f(plant.Bd), _f(plant.Cd),
                   _f(np.broadcast_to(np.maximum(plant.u_lo, cfg.u_lo), (S,))),
                   _f(np.broadcast_to(np.minimum(plant.u_hi, cfg.u_hi), (S,))), _f(plant.rate))
    if fis is None:
        if gains is None:
            raise ValueError("give gains or a fis")
        G = _f(gains)
        P = G.shape[0]
        fs, g = _no_fis(P)
    else:
        fs, g, P = _gain_fis(fis, params, P, in_sig, out_gain, in_offset, in_scale, out_scale)
        G = np.zeros((1, 1, 3))
    st = LoopSettings(int(T), float(cfg.dt), float(ref), float(bound), cfg.n_filter is not None,
                      float(cfg.n_filter or 0.0), cfg.anti_windup == "clamp", fis is not None, bool(record_gains))
    out = LoopOutputs(np.empty((P, S, T)), np.empty((P, S, T)), np.zeros((P, S), dtype=np.bool_), np.zeros((P, S)),
                      np.zeros((P, S, T, 3)) if record_gains else np.zeros((1, 1, 1, 3)))
    _loop(st, pl, G, fs, g, out)
    return out.y, out.u, out.diverged, out.sat_frac, (out.gains if record_gains else None)


__all__ = ["GainFis", "LoopOutputs", "LoopPlant", "LoopSettings", "fis_unsupported", "run_loop"]
