"""Compiled-speed FIS evaluation: a numba ``@njit`` scalar kernel over the ``CompiledFis`` arrays.

``fis_eval(s, ip, op, cons, x, y, work)`` evaluates one individual at one point: ``s`` the structure
(``fast_structure(compiled)``), ``ip (Mi, 4)``, ``op (Mo, K)``, ``cons (R, n_out)`` that individual's
``FisParams`` rows, ``x (n_in,)`` in, ``y (n_out,)`` out, ``work`` a scratch buffer of ``s.ints[WORK]``
floats. It has the semantics of ``gfstool.fis.evaluate`` for every operator and defuzzifier (grid paths and the
exact piecewise-linear centroid) and is what closed-loop simulations call inside their right-hand side.

``evaluate_fast(compiled, params, x (P, B, n_in)) -> (P, B, n_out)`` is the drop-in batched form (``prange``
over the P*B points).

This module holds the entry points and the evaluation paths; the kernel's levels live beside it, by concern:
``fast_layout`` (the ``FastFis`` structure, its ``ints`` layout, the work buffer's offsets), ``fast_mf``
(membership dispatch, centres, Tsukamoto inverses), ``fast_firing`` (rule strengths), ``fast_outputs``
(aggregation and the per-output kernels), ``fast_defuzz`` (defuzzification), ``fast_table`` (the table path).
Every name of theirs that callers use is imported here, so callers import from ``gfstool.fis.fast`` only.
"""

from __future__ import annotations

import math
import weakref
from typing import NamedTuple

import numba as nb
import numpy as np

from gfstool.fis import compiled as C
from gfstool.fis import mf_linear as L
from gfstool.fis import mf_smooth as S
from gfstool.fis._jit import jit as _jit
from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.fis.evaluate import as_points
from gfstool.fis.hedges import nb_chain
from gfstool.fis.membership import CONSTANT, GAUSS, GBELL, SIGMOID, TRAP, TRI
from gfstool.fis.mf_linear import trap_mu
from gfstool.fis.norms import S_PROBOR, S_SUM, nb_snorm, nb_tnorm
from gfstool.fis.registry import AGG_SNORM, CODES

# the kernel's other modules (issue 11: split by concern); every name this module had before the split stays
# importable from it (the imports above too)
from gfstool.fis._jit import jit_inline as _jit_in
from gfstool.fis.fast_defuzz import _corners, _exact_centroid, _g_exact, _grid_defuzz, _isort
from gfstool.fis.fast_firing import (_NO_HEDGE, _NO_LEVEL, _chain, _clipped, _conclusion_strengths, _firing,
                                     _firing_any, _probor_step, _strengths)
from gfstool.fis.fast_layout import (_CACHE, _NINTS, AGG_OP, AND_OP, CLIP, DEFUZZ, EXACT, EXTRA, GROUP, HEDGED,
                                     IMP_OP, KMAX, LEVELS, N_IN, N_OUT, N_RULES, OR_OP, RES, SUGENO, UNIFORM, WORK,
                                     FastFis, _offsets, fast_params, fast_structure, private_copy)
from gfstool.fis.fast_mf import (BINARY, CONCAVE, COSINE, DISCRETE, DSIGMOID, GAUSS2, PISHAPE, PSIGMOID, RAMP,
                                 RECTANGLE, SIGDIFF, SPIKE, SSHAPE, ZSHAPE, _centre, _mf_more, _tsukamoto, mf_any,
                                 mf_mu)
from gfstool.fis.fast_outputs import (KIND_SUGENO, KIND_TSUKAMOTO, _activations, _any_out, _grid_any, _grid_point,
                                      _grid_set_max, _grid_value, _implication, _mamdani_out, _sugeno_out, _sugeno_z,
                                      _weighted_out, _wtaver_out)
from gfstool.fis.fast_table import (_table_centroid_k, _table_centroid_max, _table_set, fis_eval_table, output_table,
                                    table_ok)


@_jit
def fis_eval(s, ip, op, cons, x, y, work):
    """One individual at one point: ``x (n_in,)`` -> ``y (n_out,)`` (written). Returns the number of outputs
    that no rule fired (they take their default). ``work``: at least ``s.ints[WORK]`` floats.

    A classic FIS (``beyond_classic`` None) with Sugeno or Mamdani-wtaver outputs is evaluated here, its
    small levels inlined; a classic grid/exact Mamdani FIS by ``_eval_grid`` (also inlined here);
    every other FIS by ``_eval_general`` (the same kernels and order of operations). Issue 11: each compiled
    call level that takes the structure tuple cost about 0.35 us (the reference counts of its 23 arrays),
    more than the arithmetic of a small FIS, so the classic paths add none. A loop whose FIS is known to be
    classic Sugeno/wtaver calls ``fis_eval_classic`` instead, which is inlined into the loop itself."""
    ints = s.ints
    if ints[EXTRA] == 0 and (ints[SUGENO] != 0 or ints[DEFUZZ] == C.WTAVER):
        return _eval_classic(ints, s.in_type, s.in_var, s.in_start, s.ante, s.neg, s.conn, s.weight, s.in_range,
                             s.out_type, s.out_start, s.default, ip, op, cons, x, y, work)
    if ints[EXTRA] == 0:
        return _eval_grid(ints, s.in_type, s.in_var, s.in_start, s.ante, s.neg, s.conn, s.weight, s.in_range,
                          s.out_type, s.out_start, s.out_range, s.grid, s.default, ip, op, cons, x, y, work)
    return _eval_general(s, ip, op, cons, x, y, work)


@_jit_in
def fis_eval_classic(s, ip, op, cons, x, y, work):
    """``fis_eval`` for a FIS of ``classic_ok`` (the caller checked it once, outside its loop), inlined into
    the caller: no call level at all, so a closed loop that evaluates it at every step pays only the
    arithmetic (``fis_eval``'s classic branch, the same kernel)."""
    return _eval_classic(s.ints, s.in_type, s.in_var, s.in_start, s.ante, s.neg, s.conn, s.weight, s.in_range,
                         s.out_type, s.out_start, s.default, ip, op, cons, x, y, work)


def classic_ok(compiled: CompiledFis) -> bool:
    """``fis_eval_classic`` applies: a classic FIS (``beyond_classic`` None), Sugeno or Mamdani-``wtaver``."""
    c = compiled
    return c.beyond_classic() is None and (bool(c.is_sugeno) or c.defuzz_op == C.WTAVER)


@_jit_in
def _eval_grid(ints, in_type, in_var, in_start, ante, neg, conn, weight, in_range, out_type, out_start, out_range,
               grid, default, ip, op, cons, x, y, work):
    """``fis_eval`` of a classic Mamdani FIS defuzzified on its grid or by the exact centroid (the structure's
    arrays it reads passed one by one: cheaper than the tuple)."""
    o_w, o_act, o_g, o_muk, o_lm, o_lk, o_c = _offsets(in_type.shape[0], ints[N_RULES], ints[KMAX], ints[RES])
    _firing(ints, in_type, in_var, in_start, ante, neg, conn, weight, in_range, ip, x, work, 0, o_w)
    n_empty = 0
    for o in range(ints[N_OUT]):
        v, empty = _mamdani_out(ints, out_type, out_start, out_range, grid, op, cons, o, work, o_w, o_act, o_g,
                                o_muk, o_lm, o_lk, o_c, ints[AGG_OP], ints[DEFUZZ])
        y[o] = default[o] if empty else v
        n_empty += empty
    return n_empty


@_jit_in
def _eval_classic(ints, in_type, in_var, in_start, ante, neg, conn, weight, in_range, out_type, out_start, default,
                  ip, op, cons, x, y, work):
    """``fis_eval`` of a classic FIS with Sugeno or Mamdani-wtaver outputs (the structure's arrays it reads)."""
    o_w = in_type.shape[0]
    R = ints[N_RULES]
    o_act = o_w + R
    agg = ints[AGG_OP]
    sugeno = ints[SUGENO] != 0
    _firing(ints, in_type, in_var, in_start, ante, neg, conn, weight, in_range, ip, x, work, 0, o_w)
    n_empty = 0
    for o in range(ints[N_OUT]):
        if sugeno:
            v, empty = _sugeno_out(ints, out_type, out_start, in_range, op, cons, o, work, o_w, x)
        else:
            v, empty = _wtaver_out(out_type, out_start, op, cons, o, work, o_w, o_act, R, agg)
        y[o] = default[o] if empty else v
        n_empty += empty
    return n_empty


@_jit
def _eval_general(s, ip, op, cons, x, y, work):
    """``fis_eval`` of any FIS the kernel takes (registry MF types and operators, per-output engines, chained
    outputs, hedges)."""
    ints = s.ints
    o_w, o_act, o_g, o_muk, o_lm, o_lk, o_c = _offsets(s.in_type.shape[0], ints[N_RULES], ints[KMAX], ints[RES])
    _firing_any(s, ip, x, work, 0, o_w)
    if ints[LEVELS] > 1:
        _chain(s, cons, work, o_w)
    n_empty = 0
    for o in range(ints[N_OUT]):
        # the strengths as output o sees them: with the hedges on the rules' conclusions about o
        ow = _conclusion_strengths(s, o, work, o_w, ints[WORK] - ints[N_RULES]) if ints[HEDGED] else o_w
        v, empty = _any_out(s, op, cons, x, work, o, ow, o_act, o_g, o_muk, o_lm, o_lk, o_c)
        y[o] = s.default[o] if empty else v
        n_empty += empty
    return n_empty


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _eval_batch(s, ip, op, cons, x, y, nchunk):
    P, B = x.shape[0], x.shape[1]
    n = P * B
    for ci in nb.prange(nchunk):
        sp = private_copy(s)
        work = np.empty(sp.ints[WORK])
        xb = np.empty(x.shape[2])
        yb = np.empty(y.shape[2])
        lo = ci * n // nchunk
        hi = (ci + 1) * n // nchunk
        pc = -1
        ipp = ip[0].copy()
        opp = op[0].copy()
        cp = cons[0].copy()
        for f in range(lo, hi):
            p = f // B
            b = f - p * B
            if p != pc:
                ipp = ip[p].copy()
                opp = op[p].copy()
                cp = cons[p].copy()
                pc = p
            for i in range(xb.shape[0]):
                xb[i] = x[p, b, i]
            fis_eval(sp, ipp, opp, cp, xb, yb, work)
            for o in range(yb.shape[0]):
                y[p, b, o] = yb[o]


@nb.njit(cache=True, error_model="numpy")
def _eval_serial(s, ip, op, cons, x, y):
    P, B = x.shape[0], x.shape[1]
    work = np.empty(s.ints[WORK])
    for p in range(P):
        for b in range(B):
            fis_eval(s, ip[p], op[p], cons[p], x[p, b], y[p, b], work)


#: below this many points one thread is faster than waking the thread pool (P = 20, B = 1 is the GA hot path)
SERIAL_BELOW = 2048


_WARM: set = set()  # the evaluators called once in this process (no compile notice to consider again)


def _first_call(kernel, args) -> None:
    """kernel(*args) under a compile notice when numba has to compile it (``gfstool.sim.notice``)."""
    from gfstool.sim.notice import compiling_unless_cached  # inside: fis kernels do not depend on gfstool/sim

    with compiling_unless_cached(kernel, "FIS evaluator"):
        kernel(*args)
    _WARM.add(kernel)


def evaluate_fast(compiled: CompiledFis, params: FisParams | None, x: np.ndarray) -> np.ndarray:
    """``x (P, B, n_in)`` -> ``y (P, B, n_out)``, equal to ``gfstool.fis.evaluate`` (to rounding).

    ``params`` None uses the spec's own parameters; ``x`` may be ``(B, n_in)`` when P = 1 (then ``(B, n_out)``
    is returned), or ``(1, B, n_in)`` broadcast to every individual.
    """
    c = compiled
    x, squeeze = as_points(c, x)
    if params is None:
        params = c.params(x.shape[0])
    P = params.size
    if x.shape[0] != P:
        x = np.broadcast_to(x, (P,) + x.shape[1:])
    x = np.ascontiguousarray(x)
    B = x.shape[1]
    y = np.empty((P, B, c.n_out))
    if P * B >= SERIAL_BELOW:
        kernel, extra = _eval_batch, (min(P * B, 16 * nb.get_num_threads()),)
    else:
        kernel, extra = _eval_serial, ()
    if kernel in _WARM:
        kernel(fast_structure(c), *fast_params(params), x, y, *extra)
    elif P * B:
        _first_call(kernel, (fast_structure(c), *fast_params(params), x, y, *extra))
    y[np.isnan(x).any(axis=-1)] = np.nan  # as gfstool.fis.evaluate: a NaN input gives NaN, not the default
    if squeeze and P == 1:
        return y[0]
    return y


__all__ = ["FastFis", "classic_ok", "evaluate_fast", "fast_params", "fast_structure", "fis_eval", "fis_eval_classic",
           "fis_eval_table", "mf_any", "mf_mu", "output_table", "table_ok", "trap_mu"]
