"""The structure arrays the FIS kernel reads: ``FastFis`` (a ``CompiledFis`` as contiguous arrays), the layout of
its ``ints`` row, the per-thread copy, and where each part of the ``work`` scratch buffer starts."""

from __future__ import annotations

import weakref
from typing import NamedTuple

import numpy as np

from gfstool.fis._jit import jit as _jit
from gfstool.fis._jit import jit_inline as _jit_in
from gfstool.fis.compiled import CompiledFis, FisParams


# layout of FastFis.ints (UNIFORM: every output has the FIS's engine, defuzzifier and aggregation)
N_IN, N_OUT, SUGENO, AND_OP, OR_OP, IMP_OP, AGG_OP, DEFUZZ, RES, EXACT, CLIP, KMAX, WORK, N_RULES, UNIFORM, \
    GROUP, LEVELS, EXTRA, HEDGED = range(19)


_NINTS = 19


class FastFis(NamedTuple):
    """Structure arrays of one FIS for the numba kernels (all contiguous, read-only by convention)."""

    ints: np.ndarray  # (14,) int64, see the N_IN ... N_RULES indices
    in_type: np.ndarray  # (Mi,)
    in_var: np.ndarray  # (Mi,)
    in_start: np.ndarray  # (n_in + 1,)
    out_type: np.ndarray  # (Mo,)
    out_start: np.ndarray  # (n_out + 1,)
    ante: np.ndarray  # (R, n_in)
    neg: np.ndarray  # (R, n_in) int64 0/1
    conn: np.ndarray  # (R,)
    weight: np.ndarray  # (R,)
    in_range: np.ndarray  # (n_in, 2)
    out_range: np.ndarray  # (n_out, 2)
    default: np.ndarray  # (n_out,)
    grid: np.ndarray  # (n_out, N) output universes, exactly np.linspace(lo, hi, N)
    out_kind: np.ndarray  # (n_out,) C.KIND_*
    out_defuzz: np.ndarray  # (n_out,) defuzzifier codes
    out_agg: np.ndarray  # (n_out,) aggregation codes
    ante_out: np.ndarray  # (R, n_out) chained-output clauses (term index, -1 none)
    neg_out: np.ndarray  # (R, n_out) int64 0/1
    rule_level: np.ndarray  # (R,) evaluation level of each rule
    hedge: np.ndarray  # (R, n_in, H) hedge codes per clause, innermost first (gfstool.fis.hedges); H may be 0
    hedge_out: np.ndarray  # (R, n_out, H) the same for clauses on outputs
    cons_hedge: np.ndarray  # (R, n_out, Hc) hedges on each conclusion's strength


_CACHE: "weakref.WeakKeyDictionary[CompiledFis, FastFis]" = weakref.WeakKeyDictionary()


def fast_structure(compiled: CompiledFis) -> FastFis:
    """The ``FastFis`` of a compiled FIS (cached per CompiledFis object)."""
    got = _CACHE.get(compiled)
    if got is not None:
        return got
    c = compiled
    if c.in_funcs or c.out_funcs:
        from gfstool.errors import SpecError

        raise SpecError("function terms (formulas) are evaluated by the numpy evaluator only "
                        "(gfstool.fis.evaluate); the compiled kernel and the closed-loop simulations cannot")
    if np.any(c.out_res != c.resolution):
        from gfstool.errors import SpecError

        raise SpecError("outputs with their own resolution are evaluated by the numpy evaluator only "
                        "(gfstool.fis.evaluate): the compiled kernel has one output grid size")
    n_in, n_out, R = c.n_in, c.n_out, c.n_rules
    kmax = int(np.max(c.out_sizes)) if n_out else 1
    N = int(c.resolution)
    exact = bool(c.exact_centroid and c.exact_ok)
    # work: mu (Mi) | w (R) | act (kmax) | g (N) | muk (kmax) | lines m, k (2 * 2kmax) | cand (ncand)
    ncand = 2 + 4 * kmax + 2 * kmax * kmax + 2 * kmax * (2 * kmax - 1)
    # | hedged strengths (R) when a conclusion carries a hedge
    work = c.n_in_mfs + R + kmax + N + kmax + 4 * kmax + ncand + 8 + (R if c.hedged else 0)
    ints = np.zeros(_NINTS, dtype=np.int64)
    ints[[N_IN, N_OUT, SUGENO, AND_OP, OR_OP, IMP_OP, AGG_OP, DEFUZZ, RES, EXACT, CLIP, KMAX, WORK, N_RULES,
          UNIFORM, GROUP, LEVELS, EXTRA, HEDGED]] = [
        n_in, n_out, int(c.is_sugeno), c.and_op, c.or_op, c.imp_op, c.agg_op, c.defuzz_op, N, int(exact),
        int(c.clip_inputs), kmax, work, R, int(c.uniform), int(c.group_terms), c.n_levels,
        int(c.beyond_classic() is not None), int(c.hedged)]
    grid = np.stack([np.linspace(lo, hi, N) for lo, hi in c.out_range]) if n_out else np.zeros((0, N))
    s = FastFis(
        ints, np.ascontiguousarray(c.in_type, dtype=np.int64), np.ascontiguousarray(c.in_var, dtype=np.int64),
        np.ascontiguousarray(c.in_start, dtype=np.int64), np.ascontiguousarray(c.out_type, dtype=np.int64),
        np.ascontiguousarray(c.out_start, dtype=np.int64), np.ascontiguousarray(c.ante, dtype=np.int64),
        np.ascontiguousarray(c.neg, dtype=np.int64), np.ascontiguousarray(c.conn, dtype=np.int64),
        np.ascontiguousarray(c.weight, dtype=np.float64), np.ascontiguousarray(c.in_range, dtype=np.float64),
        np.ascontiguousarray(c.out_range, dtype=np.float64), np.ascontiguousarray(c.default, dtype=np.float64),
        np.ascontiguousarray(grid, dtype=np.float64), np.ascontiguousarray(c.out_kind, dtype=np.int64),
        np.ascontiguousarray(c.out_defuzz, dtype=np.int64), np.ascontiguousarray(c.out_agg, dtype=np.int64),
        np.ascontiguousarray(c.ante_out, dtype=np.int64).reshape(R, n_out),
        np.ascontiguousarray(c.neg_out, dtype=np.int64).reshape(R, n_out),
        np.ascontiguousarray(c.rule_level, dtype=np.int64),
        np.ascontiguousarray(c.hedge, dtype=np.int64).reshape(R, n_in, c.hedge.shape[-1]),
        np.ascontiguousarray(c.hedge_out, dtype=np.int64).reshape(R, n_out, c.hedge_out.shape[-1]),
        np.ascontiguousarray(c.cons_hedge, dtype=np.int64).reshape(R, n_out, c.cons_hedge.shape[-1]),
    )
    _CACHE[compiled] = s
    return s


def fast_params(params: FisParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contiguous float64/int64 copies of ``FisParams`` (in_params, out_params, cons) for the kernels."""
    return (np.ascontiguousarray(params.in_params, dtype=np.float64),
            np.ascontiguousarray(params.out_params, dtype=np.float64),
            np.ascontiguousarray(params.cons, dtype=np.int64))


@_jit
def private_copy(s):
    """A copy of the structure arrays for one thread. Threads that share arrays also share their reference
    counts: every view or attribute access is an atomic increment on one cache line, and two threads
    contending for it ran a closed-loop simulation 70x slower than one thread alone."""
    return FastFis(s.ints.copy(), s.in_type.copy(), s.in_var.copy(), s.in_start.copy(), s.out_type.copy(),
                   s.out_start.copy(), s.ante.copy(), s.neg.copy(), s.conn.copy(), s.weight.copy(),
                   s.in_range.copy(), s.out_range.copy(), s.default.copy(), s.grid.copy(), s.out_kind.copy(),
                   s.out_defuzz.copy(), s.out_agg.copy(), s.ante_out.copy(), s.neg_out.copy(), s.rule_level.copy(),
                   s.hedge.copy(), s.hedge_out.copy(), s.cons_hedge.copy())


@_jit_in
def _offsets(Mi, R, kmax, N):
    """Where each part of ``work`` starts: (o_w rule strengths (R), o_act activations (kmax), o_g the set on
    the grid (N), o_muk memberships at a point (kmax), o_lm, o_lk the exact centroid's lines (2 kmax each),
    o_c its candidate points); the Mi input degrees come first. Scalars in: an inlined helper that takes an
    array costs its reference count."""
    o_act = Mi + R
    o_g = o_act + kmax
    o_muk = o_g + N
    o_lm = o_muk + kmax
    o_lk = o_lm + 2 * kmax
    return Mi, o_act, o_g, o_muk, o_lm, o_lk, o_lk + 2 * kmax
