"""Compiled-speed FIS evaluation: a numba ``@njit`` scalar kernel over the ``CompiledFis`` arrays.

``fis_eval(s, ip, op, cons, x, y, work)`` evaluates one individual at one point: ``s`` the structure
(``fast_structure(compiled)``), ``ip (Mi, 4)``, ``op (Mo, K)``, ``cons (R, n_out)`` that individual's
``FisParams`` rows, ``x (n_in,)`` in, ``y (n_out,)`` out, ``work`` a scratch buffer of ``s.ints[WORK]``
floats. It has the semantics of ``gfstool.fis.evaluate`` for every operator and defuzzifier (grid paths and the
exact piecewise-linear centroid) and is what closed-loop simulations call inside their right-hand side.

``evaluate_fast(compiled, params, x (P, B, n_in)) -> (P, B, n_out)`` is the drop-in batched form (``prange``
over the P*B points).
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

# layout of FastFis.ints (UNIFORM: every output has the FIS's engine, defuzzifier and aggregation)
N_IN, N_OUT, SUGENO, AND_OP, OR_OP, IMP_OP, AGG_OP, DEFUZZ, RES, EXACT, CLIP, KMAX, WORK, N_RULES, UNIFORM, \
    GROUP, LEVELS, EXTRA, HEDGED = range(19)
_NINTS = 19
(GAUSS2, DSIGMOID, PSIGMOID, PISHAPE, SSHAPE, ZSHAPE, RAMP, CONCAVE, COSINE, DISCRETE, RECTANGLE, SPIKE, BINARY,
 SIGDIFF) = (CODES[k] for k in ("gauss2", "dsigmoid", "psigmoid", "pishape", "sshape", "zshape", "ramp", "concave",
                                "cosine", "discrete", "rectangle", "spike", "binary", "sigdiff"))
KIND_SUGENO, KIND_TSUKAMOTO = C.KIND_SUGENO, C.KIND_TSUKAMOTO

#: the small levels of the classic path, inlined into their callers at numba IR level: a call of a compiled
#: function that takes arrays costs their reference counting and an argument struct each, more than the
#: arithmetic of a small FIS (issue 11). The order of floating-point operations
#: is that of the code as written, so the numbers are the same.
_jit_in = nb.njit(cache=True, error_model="numpy", inline="always")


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


# ------------------------------------------------------------------------------------------ kernels

@_jit_in
def mf_mu(kind, prm, j, x):
    """Membership of MF ``j`` (parameter row ``prm[j]``) at ``x``. Rows are indexed, not sliced: array views
    in a hot loop cost reference counting."""
    if kind == TRI:
        return trap_mu(x, prm[j, 0], prm[j, 1], prm[j, 1], prm[j, 2])
    if kind == TRAP:
        return trap_mu(x, prm[j, 0], prm[j, 1], prm[j, 2], prm[j, 3])
    if kind == GAUSS:
        z = (x - prm[j, 1]) / prm[j, 0]
        return math.exp(-0.5 * z * z)
    if kind == GBELL:
        return 1.0 / (1.0 + abs((x - prm[j, 2]) / prm[j, 0]) ** (2.0 * prm[j, 1]))
    if kind == SIGMOID:
        return 1.0 / (1.0 + math.exp(-prm[j, 0] * (x - prm[j, 1])))
    return math.nan


@_jit
def mf_any(kind, prm, j, x):
    """Membership of MF ``j`` of any registry type. ``mf_mu`` stays the five classic types: kept small,
    numba/LLVM inline it into the grid loops (with every type in one function the grid kernel ran 2.5x
    slower, bench/bench_fis.py)."""
    if kind <= SIGMOID:
        return mf_mu(kind, prm, j, x)
    return _mf_more(kind, prm, j, x)


@_jit
def _mf_more(kind, prm, j, x):
    """The registry's further MF types (kept out of ``mf_mu`` so that the five types every case study uses
    stay a short branch chain). One line per type: its code and its ``nb_`` function."""
    if kind == RAMP:
        return L.nb_ramp(prm, j, x)
    if kind == SSHAPE:
        return S.nb_sshape(prm, j, x)
    if kind == ZSHAPE:
        return S.nb_zshape(prm, j, x)
    if kind == PISHAPE:
        return S.nb_pishape(prm, j, x)
    if kind == GAUSS2:
        return S.nb_gauss2(prm, j, x)
    if kind == DSIGMOID:
        return S.nb_dsigmoid(prm, j, x)
    if kind == PSIGMOID:
        return S.nb_psigmoid(prm, j, x)
    if kind == SIGDIFF:
        return S.nb_sigdiff(prm, j, x)
    if kind == CONCAVE:
        return S.nb_concave(prm, j, x)
    if kind == COSINE:
        return S.nb_cosine(prm, j, x)
    if kind == SPIKE:
        return S.nb_spike(prm, j, x)
    if kind == RECTANGLE:
        return L.nb_rectangle(prm, j, x)
    if kind == BINARY:
        return L.nb_binary(prm, j, x)
    if kind == DISCRETE:
        return L.nb_discrete(prm, j, x)
    return math.nan


@_jit
def _tsukamoto(kind, prm, j, y):
    """x at which monotonic MF ``j`` reaches y (registry ``tsukamoto``)."""
    if kind == RAMP:
        return S.nbts_ramp(prm, j, y)
    if kind == SIGMOID:
        return S.nbts_sigmoid(prm, j, y)
    if kind == SSHAPE:
        return S.nbts_sshape(prm, j, y)
    if kind == ZSHAPE:
        return S.nbts_zshape(prm, j, y)
    if kind == CONCAVE:
        return S.nbts_concave(prm, j, y)
    return math.nan


@_jit_in
def _centre(kind, prm, j):
    if kind == TRI:
        return prm[j, 1]
    if kind == TRAP:
        return 0.5 * (prm[j, 1] + prm[j, 2])
    if kind == GAUSS:
        return prm[j, 1]
    if kind == GBELL:
        return prm[j, 2]
    if kind == SIGMOID:
        return prm[j, 1]
    if kind == GAUSS2 or kind == DSIGMOID or kind == PSIGMOID:
        return 0.5 * (prm[j, 1] + prm[j, 3])
    if kind == PISHAPE:
        return 0.5 * (prm[j, 1] + prm[j, 2])
    if kind == SSHAPE or kind == ZSHAPE or kind == RAMP or kind == RECTANGLE:
        return 0.5 * (prm[j, 0] + prm[j, 1])
    if kind == CONCAVE:
        return prm[j, 1]
    if kind == SIGDIFF:
        return 0.5 * (prm[j, 0] + prm[j, 3])
    return prm[j, 0]  # cosine, spike, binary


@_jit_in
def _probor_step(acc, m):
    """Accumulate log(1 - m) for the probabilistic OR ``-expm1(sum log1p(-m))``."""
    return acc + math.log1p(-min(m, 1.0))


#: the rule tables of a FIS without hedges and chained outputs, for ``_firing``'s classic callers (which take
#: the structure's arrays one by one and have neither): never read, as no clause carries a hedge and every
#: rule is of level 0
_NO_LEVEL = np.zeros(0, dtype=np.int64)
_NO_HEDGE = np.zeros((0, 0, 0), dtype=np.int64)


@_jit_in
def _clipped(clip, xv, lo, hi):
    """An input value, clipped to its variable's range [lo, hi] when the FIS clips (scalars: an inlined helper
    that takes arrays costs their reference counts at every call in a loop)."""
    if clip:
        return min(max(xv, lo), hi)
    return xv


@_jit_in
def _firing(ints, in_type, in_var, in_start, ante, neg, conn, weight, in_range, ip, x, work, o_mu, o_w):
    """A classic FIS (``mf_mu``'s five types): mu of every input MF into work[o_mu:], rule strengths (weight
    included) into work[o_w:] (``_strengths``)."""
    for j in range(in_type.shape[0]):
        v = in_var[j]
        work[o_mu + j] = mf_mu(in_type[j], ip, j, _clipped(ints[CLIP], x[v], in_range[v, 0], in_range[v, 1]))
    _strengths(ints, in_start, ante, neg, conn, weight, work, o_mu, o_w, _NO_LEVEL, _NO_HEDGE, False)


@_jit
def _firing_any(s, ip, x, work, o_mu, o_w):
    """``_firing`` for any registry MF type, operator, hedge and chained outputs."""
    for j in range(s.in_type.shape[0]):
        v = s.in_var[j]
        work[o_mu + j] = mf_any(s.in_type[j], ip, j, _clipped(s.ints[CLIP], x[v], s.in_range[v, 0], s.in_range[v, 1]))
    _strengths(s.ints, s.in_start, s.ante, s.neg, s.conn, s.weight, work, o_mu, o_w, s.rule_level, s.hedge,
               True)


@_jit_in
def _strengths(ints, in_start, ante, neg, conn, weight, work, o_mu, o_w, level, hedge, general):
    """Rule strengths into work[o_w:] from the input MFs' degrees in work[o_mu:]: each clause's degree
    (complemented when negated, then its hedge chain ``hedge (R, n_in, H)``) folded by the AND t-norm or
    the OR s-norm (probor in log space, ``_probor_step``), times the rule's weight; rules of ``level`` > 0
    (chained outputs) are left unweighted for ``_chain``. The one rule-firing fold of every evaluator path.
    ``general`` (a constant at each call site) False: a classic FIS (min/prod, max/probor, no hedges or
    chains); the further norms and the hedges are then compiled out of the inlined loop."""
    n_in = ints[N_IN]
    and_op = ints[AND_OP]
    or_op = ints[OR_OP]
    chained = general and ints[LEVELS] > 1
    hedged = general and hedge.shape[2] > 0
    and_prod = and_op == C.AND_PROD
    or_prob = or_op == C.OR_PROBOR
    and_other = general and and_op > C.AND_PROD
    or_other = general and or_op > C.OR_PROBOR
    for r in range(ante.shape[0]):
        is_or = conn[r] == 1
        acc = 0.0 if is_or else 1.0
        for i in range(n_in):
            a = ante[r, i]
            if a < 0:
                continue
            m = work[o_mu + in_start[i] + a]
            if neg[r, i]:
                m = 1.0 - m
            if hedged:
                m = nb_chain(hedge, r, i, m)
            if is_or:
                if or_prob:
                    acc = _probor_step(acc, m)
                elif or_other:  # the registry's further s-norms, folded pairwise
                    acc = nb_snorm(or_op, acc, m)
                else:
                    acc = max(acc, m)
            elif and_prod:
                acc = acc * m
            elif and_other:
                acc = nb_tnorm(and_op, acc, m)
            else:
                acc = min(acc, m)
        if is_or and or_prob:
            acc = -math.expm1(acc)
        work[o_w + r] = acc if chained and level[r] != 0 else acc * weight[r]


@_jit
def _chain(s, cons, work, o_w):
    """Rules that read outputs, level by level (see ``evaluate._chain``): ``_strengths`` left their input part
    unweighted; the clause ``o is k`` is term k's activation, the lower-level rules' (weighted) strengths
    folded with o's aggregation s-norm."""
    ints = s.ints
    R = ints[N_RULES]
    and_op = ints[AND_OP]
    or_op = ints[OR_OP]
    for lev in range(1, ints[LEVELS]):
        for r in range(R):
            if s.rule_level[r] != lev:
                continue
            acc = work[o_w + r]  # the input part (unweighted for rules of level > 0)
            for o in range(ints[N_OUT]):
                k = s.ante_out[r, o]
                if k < 0:
                    continue
                sn = AGG_SNORM[s.out_agg[o]]
                act = 0.0
                for q in range(R):
                    if s.rule_level[q] < lev and cons[q, o] == k:
                        wq = work[o_w + q]
                        if s.cons_hedge.shape[2]:
                            wq = nb_chain(s.cons_hedge, q, o, wq)
                        act = nb_snorm(sn, act, wq)
                m = 1.0 - act if s.neg_out[r, o] else act
                if s.hedge_out.shape[2]:
                    m = nb_chain(s.hedge_out, r, o, m)
                if s.conn[r] == 1:
                    acc = nb_snorm(or_op, acc, m)
                else:
                    acc = nb_tnorm(and_op, acc, m)
            work[o_w + r] = acc * s.weight[r]


@_jit
def _conclusion_strengths(s, o, work, o_w, o_h):
    """The rule strengths as output ``o`` sees them (``evaluate.conclusion_strengths``): work[o_h:o_h+R] with
    each rule's hedges on its conclusion about o applied; returns o_h, or o_w when none is hedged."""
    if s.cons_hedge.shape[2] == 0:
        return o_w
    R = s.ints[N_RULES]
    any_h = False
    for r in range(R):
        if s.cons_hedge[r, o, 0] != 0:
            any_h = True
    if not any_h:
        return o_w
    for r in range(R):
        work[o_h + r] = nb_chain(s.cons_hedge, r, o, work[o_w + r])
    return o_h


@_jit
def _isort(a, o, n):
    """Insertion sort of a[o:o+n] in place."""
    for i in range(o + 1, o + n):
        v = a[i]
        j = i - 1
        while j >= o and a[j] > v:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = v


@_jit
def _corners(kind, prm, j):
    if kind == TRI:
        return prm[j, 0], prm[j, 1], prm[j, 1], prm[j, 2]
    return prm[j, 0], prm[j, 1], prm[j, 2], prm[j, 3]


@_jit
def _g_exact(x, s0, K, out_type, op, work, o_act, imp_prod):
    g = 0.0
    for k in range(K):
        h = work[o_act + k]
        if h <= 0.0:
            continue
        a, b, c, d = _corners(out_type[s0 + k], op, s0 + k)
        mu = trap_mu(x, a, b, c, d)
        v = h * mu if imp_prod else min(h, mu)
        if v > g:
            g = v
    return g


@_jit
def _exact_centroid(out_type, op, s0, K, lo, hi, imp_prod, work, o_act, o_lm, o_lk, o_c):
    """Exact centroid of max_k imp(act_k, mu_k) on [lo, hi]; see ``evaluate.exact_centroid``: g is piecewise
    linear with kinks among the MF corners, edge x activation-level crossings and edge x edge crossings, so
    two interior evaluations per piece integrate it exactly. Only MFs with act_k > 0 contribute (a zero
    activation gives a zero set). Returns (value, empty)."""
    work[o_c] = lo
    work[o_c + 1] = hi
    n = 2
    ne = 0
    for k in range(K):
        h = work[o_act + k]
        if h <= 0.0:
            continue
        a, b, c, d = _corners(out_type[s0 + k], op, s0 + k)
        for z in (a, b, c, d):
            if lo < z < hi:
                work[o_c + n] = z
                n += 1
        sc = h if imp_prod else 1.0
        if b > a:
            m = sc / (b - a)
            work[o_lm + ne] = m
            work[o_lk + ne] = -m * a
            ne += 1
        if d > c:
            m = -sc / (d - c)
            work[o_lm + ne] = m
            work[o_lk + ne] = -m * d
            ne += 1
    for e in range(ne):
        me = work[o_lm + e]
        ke = work[o_lk + e]
        for k in range(K):
            h = work[o_act + k]
            if h <= 0.0:
                continue
            z = (h - ke) / me
            if lo < z < hi:
                work[o_c + n] = z
                n += 1
        for e2 in range(e + 1, ne):
            dm = me - work[o_lm + e2]
            if dm != 0.0:
                z = (work[o_lk + e2] - ke) / dm
                if lo < z < hi:
                    work[o_c + n] = z
                    n += 1
    _isort(work, o_c, n)
    area = 0.0
    moment = 0.0
    for i in range(n - 1):
        x0 = work[o_c + i]
        L = work[o_c + i + 1] - x0
        if not (L > 0.0):
            continue
        g1 = _g_exact(x0 + 0.25 * L, s0, K, out_type, op, work, o_act, imp_prod)
        g3 = _g_exact(x0 + 0.75 * L, s0, K, out_type, op, work, o_act, imp_prod)
        mid = 0.5 * (g1 + g3)
        slope = (g3 - g1) / (0.5 * L)
        xm = x0 + 0.5 * L
        area += mid * L
        moment += L * (xm * mid + slope * L * L / 12.0)
    if not (area > 0.0):
        return 0.0, True
    return moment / area, False


@_jit_in
def _activations(R, K, cons, o, work, o_w, o_act, agg):
    """Per-term activation of output o into work[o_act:]: the rules' strengths combined by aggregation
    ``agg`` (max; sum for the codes sum and probor, as this evaluator always did; the further s-norms
    pairwise)."""
    for k in range(K):
        work[o_act + k] = 0.0
    use_sum = agg == C.AGG_SUM or agg == C.AGG_PROBOR
    sn = AGG_SNORM[agg]
    for r in range(R):
        k = cons[r, o]
        if k < 0:
            continue
        if agg == C.AGG_MAX:
            if work[o_w + r] > work[o_act + k]:
                work[o_act + k] = work[o_w + r]
        elif use_sum:
            work[o_act + k] += work[o_w + r]
        else:
            work[o_act + k] = nb_snorm(sn, work[o_act + k], work[o_w + r])


@_jit
def _grid_any(ints, out_type, grid, op, cons, o, work, o_w, o_act, o_g, o_muk, s0, K, R, agg, imp):
    """The aggregated set of output o on its grid into work[o_g:], for any registry MF type, t-norm
    implication and s-norm aggregation (the classic grid loop stays in ``_mamdani_out``, see ``mf_any``)."""
    general = not (agg == C.AGG_MAX or (agg == C.AGG_SUM and imp == C.IMP_PROD))
    for n in range(ints[RES]):
        yn = grid[o, n]
        for k in range(K):
            work[o_muk + k] = mf_any(out_type[s0 + k], op, s0 + k, yn)
        work[o_g + n] = _grid_value(cons, o, work, o_w, o_act, o_muk, K, R, agg, imp, general, True)


@_jit_in
def _wtaver_out(out_type, out_start, op, cons, o, work, o_w, o_act, R, agg):
    """A Mamdani output defuzzified by wtaver: the terms' activations (``_activations``) weighting their
    centres. Returns (value, no rule fired)."""
    s0 = out_start[o]
    K = out_start[o + 1] - s0
    _activations(R, K, cons, o, work, o_w, o_act, agg)
    tot = 0.0
    num = 0.0
    for k in range(K):
        a = work[o_act + k]
        tot += a
        num += a * _centre(out_type[s0 + k], op, s0 + k)
    if not (tot > 0.0):
        return 0.0, True
    return num / tot, False


@_jit
def _mamdani_out(ints, out_type, out_start, out_range, grid, op, cons, o, work, o_w, o_act, o_g, o_muk,
                 o_lm, o_lk, o_c, agg, defz):
    s0 = out_start[o]
    K = out_start[o + 1] - s0
    R = ints[N_RULES]
    imp = ints[IMP_OP]
    imp_prod = imp == C.IMP_PROD
    if defz == C.WTAVER:
        return _wtaver_out(out_type, out_start, op, cons, o, work, o_w, o_act, R, agg)
    # per-term activation: max (or sum) over the rules whose consequent is that term
    _activations(R, K, cons, o, work, o_w, o_act, agg)
    if ints[EXACT]:
        return _exact_centroid(out_type, op, s0, K, out_range[o, 0], out_range[o, 1], imp_prod, work,
                               o_act, o_lm, o_lk, o_c)
    N = ints[RES]
    if ints[EXTRA]:
        _grid_any(ints, out_type, grid, op, cons, o, work, o_w, o_act, o_g, o_muk, s0, K, R, agg, imp)
    else:
        general = not (agg == C.AGG_MAX or (agg == C.AGG_SUM and imp_prod))
        if agg == C.AGG_MAX:
            _grid_set_max(out_type, grid, op, o, work, o_act, o_g, s0, K, N, imp_prod)
        else:
            for n in range(N):
                yn = grid[o, n]
                for k in range(K):
                    work[o_muk + k] = mf_mu(out_type[s0 + k], op, s0 + k, yn)
                work[o_g + n] = _grid_point(cons, o, work, o_w, o_act, o_muk, K, R, agg, imp_prod, general)
    return _grid_defuzz(grid, o, N, work, o_g, defz)


@_jit_in
def _grid_set_max(out_type, grid, op, o, work, o_act, o_g, s0, K, N, imp_prod):
    """``_grid_point``'s set of a max-aggregated output on the whole grid into work[o_g:], term by term (the
    same max updates at each point in the same k order): a term with activation 0 is skipped, as it cannot
    raise a max that starts at 0 (min(0, mu) <= 0, and 0 mu is 0 or NaN), so its MF is not evaluated."""
    for n in range(N):
        work[o_g + n] = 0.0
    for k in range(K):
        a = work[o_act + k]
        if a == 0.0:
            continue
        j = s0 + k
        kind = out_type[j]
        for n in range(N):
            mk = mf_mu(kind, op, j, grid[o, n])
            cl = a * mk if imp_prod else min(a, mk)
            g = work[o_g + n]
            work[o_g + n] = cl if cl > g else g  # an unconditional store (a select): vectorisable


@_jit_in
def _implication(imp, a, mk, any_op):
    """imp(a, mk): the implication t-norm of activation a and membership mk; ``any_op`` False (a constant):
    min or prod only."""
    if imp == C.IMP_PROD:
        return a * mk
    if any_op and imp != C.IMP_MIN:
        return nb_tnorm(imp, a, mk)
    return min(a, mk)


@_jit_in
def _grid_value(cons, o, work, o_w, o_act, o_muk, K, R, agg, imp, general, any_op):
    """The aggregated set of output o at one grid point, the K terms' memberships there in work[o_muk:]:
    max or sum of imp(a_k, mu_k) over the terms (``general`` False: max aggregation, or sum with the prod
    implication), else the s-norm of imp(w_r, mu_k) over the rules (probor in log space). ``any_op`` False
    (a constant): the classic operators only (implication min/prod, aggregation max/sum/probor), the
    registry's further norms compiled out."""
    v = 0.0
    if not general:
        for k in range(K):
            cl = _implication(imp, work[o_act + k], work[o_muk + k], any_op)
            if agg == C.AGG_MAX:
                if cl > v:
                    v = cl
            else:
                v += cl
    else:
        sn = AGG_SNORM[agg]
        for r in range(R):
            k = cons[r, o]
            if k < 0:
                continue
            im = _implication(imp, work[o_w + r], work[o_muk + k], any_op)
            if agg == C.AGG_SUM:
                v += im
            elif not any_op or agg == C.AGG_PROBOR:
                v = _probor_step(v, im)
            else:
                v = nb_snorm(sn, v, im)
        if agg == C.AGG_PROBOR:
            v = -math.expm1(v)
    return v


@nb.njit(cache=True, error_model="numpy", inline="always")  # inlined into the grid loops (a call per point was 8x)
def _grid_point(cons, o, work, o_w, o_act, o_muk, K, R, agg, imp_prod, general):
    """``_grid_value`` of a classic FIS (implication prod when ``imp_prod``, else min)."""
    return _grid_value(cons, o, work, o_w, o_act, o_muk, K, R, agg, C.IMP_PROD if imp_prod else C.IMP_MIN, general,
                       False)


@_jit_in
def _grid_defuzz(grid, o, N, work, o_g, defz):
    """Defuzzify the aggregated set work[o_g:o_g+N] of output o on its grid: (value, no rule fired)."""
    if defz == C.CENTROID:  # area and moment in one pass (two sums, each in grid order)
        area = 0.0
        num = 0.0
        for n in range(N):
            g = work[o_g + n]
            area += g
            num += g * grid[o, n]
        if not (area > 0.0):
            return 0.0, True
        return num / area, False
    area = 0.0
    for n in range(N):
        area += work[o_g + n]
    if not (area > 0.0):
        return 0.0, True
    if defz == C.BISECTOR:
        cum = 0.0
        for n in range(N):
            cum += work[o_g + n]
            work[o_g + n] = cum
        half = 0.5 * work[o_g + N - 1]
        for n in range(N):
            if work[o_g + n] >= half:
                return grid[o, n], False
        return grid[o, 0], False
    gmax = work[o_g]
    for n in range(1, N):
        if work[o_g + n] > gmax:
            gmax = work[o_g + n]
    thr = gmax * (1 - 1e-12)
    if defz == C.MOM:
        cnt = 0
        acc = 0.0
        for n in range(N):
            if work[o_g + n] >= thr:
                cnt += 1
                acc += grid[o, n]
        return acc / max(cnt, 1), False
    if defz == C.SOM:
        for n in range(N):
            if work[o_g + n] >= thr:
                return grid[o, n], False
        return grid[o, 0], False
    for n in range(N - 1, -1, -1):  # LOM
        if work[o_g + n] >= thr:
            return grid[o, n], False
    return grid[o, N - 1], False


@_jit_in
def _sugeno_z(ints, out_type, in_range, op, j, x):
    """The crisp consequent of Sugeno term j: its constant, or its linear function of the (clipped) inputs."""
    kw = op.shape[1]
    if out_type[j] == CONSTANT:
        return op[j, kw - 1]
    z = 0.0
    for i in range(ints[N_IN]):
        xv = x[i]
        if ints[CLIP]:
            xv = min(max(xv, in_range[i, 0]), in_range[i, 1])
        z += xv * op[j, i]
    return z + op[j, kw - 1]


@_jit_in
def _sugeno_out(ints, out_type, out_start, in_range, op, cons, o, work, o_w, x):
    s0 = out_start[o]
    tot = 0.0
    num = 0.0
    for r in range(ints[N_RULES]):
        k = cons[r, o]
        if k < 0:
            continue
        z = _sugeno_z(ints, out_type, in_range, op, s0 + k, x)
        wr = work[o_w + r]
        tot += wr
        num += wr * z
    if not (tot > 0.0):
        return 0.0, True
    if ints[DEFUZZ] == C.WTSUM:
        return num, False
    return num / tot, False


@_jit
def _weighted_out(ints, kind, out_type, out_start, in_range, out_range, op, cons, o, work, o_w, o_act, x, agg,
                  defz):
    """A Tsukamoto output, or a Sugeno output with grouped terms (or per-output settings): every term
    with activation a_k > 0 (its rules' strengths combined by ``agg``) gives z_k (Tsukamoto: the x where
    the term reaches a_k; Sugeno: its consequent); wtaver sum(a z) / sum(a), wtsum sum(a z)."""
    s0 = out_start[o]
    K = out_start[o + 1] - s0
    R = ints[N_RULES]
    if kind == KIND_SUGENO and not ints[GROUP]:
        tot = 0.0
        num = 0.0
        for r in range(R):
            k = cons[r, o]
            if k < 0:
                continue
            wr = work[o_w + r]
            tot += wr
            num += wr * _sugeno_z(ints, out_type, in_range, op, s0 + k, x)
    else:
        for k in range(K):
            work[o_act + k] = 0.0
        sn = AGG_SNORM[agg]
        for r in range(R):
            k = cons[r, o]
            if k >= 0:
                work[o_act + k] = nb_snorm(sn, work[o_act + k], work[o_w + r])
        tot = 0.0
        num = 0.0
        for k in range(K):
            a = work[o_act + k]
            if not (a > 0.0):
                continue
            if kind == KIND_TSUKAMOTO:
                # at min(a, 1) (a sum may exceed 1), clipped to the range (a sigmoid reaches 1 only at infinity)
                z = min(max(_tsukamoto(out_type[s0 + k], op, s0 + k, min(a, 1.0)), out_range[o, 0]), out_range[o, 1])
            else:
                z = _sugeno_z(ints, out_type, in_range, op, s0 + k, x)
            tot += a
            num += a * z
    if not (tot > 0.0):
        return 0.0, True
    if defz == C.WTSUM:
        return num, False
    return num / tot, False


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


def table_ok(compiled: CompiledFis) -> bool:
    """``fis_eval_table`` applies: a classic Mamdani FIS (``beyond_classic`` None) defuzzified on its grid
    (centroid without the exact form, bisector, mom, som, lom)."""
    c = compiled
    return (c.beyond_classic() is None and not c.is_sugeno and c.defuzz_op != C.WTAVER
            and not (c.exact_centroid and c.exact_ok))


@_jit
def output_table(s, op, tab):
    """``tab (Mo, N)``: every output MF of one individual (rows ``op``) on its output's grid, for
    ``fis_eval_table``. The same ``mf_mu`` values ``fis_eval`` computes on the grid at every call."""
    for o in range(s.ints[N_OUT]):
        for j in range(s.out_start[o], s.out_start[o + 1]):
            for n in range(s.ints[RES]):
                tab[j, n] = mf_mu(s.out_type[j], op, j, s.grid[o, n])


@_jit_in
def _table_set(tab, s0, K, N, work, o_act, o_g, agg_max, imp_prod):
    """``_grid_point``'s max (or sum) of imp(a_k, mu_k) over the terms at every grid point, term by term over
    contiguous table rows, skipping terms that no rule activates. The same numbers: max does not depend on the
    order, the sum keeps the k order, and a term with a_k = 0 contributes exactly 0."""
    for n in range(N):
        work[o_g + n] = 0.0
    for k in range(K):
        a = work[o_act + k]
        if not (a > 0.0):
            continue
        j = s0 + k
        if agg_max and not imp_prod:
            for n in range(N):  # an unconditional store (a select): LLVM vectorises the row
                cl = min(a, tab[j, n])
                g = work[o_g + n]
                work[o_g + n] = cl if cl > g else g
        else:
            for n in range(N):
                cl = a * tab[j, n] if imp_prod else min(a, tab[j, n])
                if agg_max:
                    if cl > work[o_g + n]:
                        work[o_g + n] = cl
                else:
                    work[o_g + n] += cl


@_jit_in
def _table_centroid_k(tab, grid, o, s0, K, N, work, o_act, imp_prod):
    """``_table_set`` (max aggregation) then ``_grid_defuzz``'s centroid in one pass over the grid, the set at
    each point kept in a register: every term in k order, branch-free (a term with activation 0 cannot raise
    a max that starts at 0, so taking it is the same as skipping it), then the area and the moment summed in
    grid order. The two sums are a chain of dependent additions (their order is the result); the set's
    min/max work runs under their latency when the k loop is unrolled, hence ``_table_centroid_max``."""
    area = 0.0
    num = 0.0
    for n in range(N):
        v = 0.0
        for k in range(K):
            a = work[o_act + k]
            t = tab[s0 + k, n]
            cl = a * t if imp_prod else min(a, t)
            if cl > v:
                v = cl
        area += v
        num += v * grid[o, n]
    if not (area > 0.0):
        return 0.0, True
    return num / area, False


@_jit_in
def _table_centroid_max(tab, grid, o, s0, K, N, work, o_act, imp_prod):
    """``_table_centroid_k`` with the implication and the usual term counts as constants, so that LLVM
    unrolls the k loop into straight min/max code (a loop over a run-time K of 5 costs ~13 cycles a grid
    point, more than the two sums' latency under which the unrolled form runs)."""
    if imp_prod:
        return _table_centroid_k(tab, grid, o, s0, K, N, work, o_act, True)
    if K == 5:
        return _table_centroid_k(tab, grid, o, s0, 5, N, work, o_act, False)
    if K == 3:
        return _table_centroid_k(tab, grid, o, s0, 3, N, work, o_act, False)
    if K == 7:
        return _table_centroid_k(tab, grid, o, s0, 7, N, work, o_act, False)
    return _table_centroid_k(tab, grid, o, s0, K, N, work, o_act, False)


@_jit_in
def fis_eval_table(s, ip, cons, tab, x, y, work):
    """``fis_eval`` for a FIS of ``table_ok``, its output MFs read from ``tab`` (``output_table``) instead of
    evaluated on the grid at every call: the same numbers, for a controller that evaluates one individual
    many times (the grid is most of a Mamdani evaluation's cost). Returns the number of outputs no rule fired.
    Inlined into its caller (no call level that takes the structure tuple, issue 11)."""
    ints = s.ints
    o_w, o_act, o_g, o_muk = _offsets(s.in_type.shape[0], ints[N_RULES], ints[KMAX], ints[RES])[:4]
    _firing(ints, s.in_type, s.in_var, s.in_start, s.ante, s.neg, s.conn, s.weight, s.in_range, ip, x, work, 0, o_w)
    R = ints[N_RULES]
    N = ints[RES]
    agg = ints[AGG_OP]
    imp_prod = ints[IMP_OP] == C.IMP_PROD
    general = not (agg == C.AGG_MAX or (agg == C.AGG_SUM and imp_prod))
    n_empty = 0
    for o in range(ints[N_OUT]):
        s0 = s.out_start[o]
        K = s.out_start[o + 1] - s0
        _activations(R, K, cons, o, work, o_w, o_act, agg)
        if general:
            for n in range(N):
                for k in range(K):
                    work[o_muk + k] = tab[s0 + k, n]
                work[o_g + n] = _grid_point(cons, o, work, o_w, o_act, o_muk, K, R, agg, imp_prod, general)
        elif agg == C.AGG_MAX and ints[DEFUZZ] == C.CENTROID:
            v, empty = _table_centroid_max(tab, s.grid, o, s0, K, N, work, o_act, imp_prod)
        else:
            _table_set(tab, s0, K, N, work, o_act, o_g, agg == C.AGG_MAX, imp_prod)
        if general or not (agg == C.AGG_MAX and ints[DEFUZZ] == C.CENTROID):
            v, empty = _grid_defuzz(s.grid, o, N, work, o_g, ints[DEFUZZ])
        y[o] = s.default[o] if empty else v
        n_empty += empty
    return n_empty


@_jit_in
def _any_out(s, op, cons, x, work, o, ow, o_act, o_g, o_muk, o_lm, o_lk, o_c):
    """Output o of any FIS the kernel takes, from the rule strengths in work[ow:]: the output kernel of its
    engine (the FIS's own when every output has it, else the output's). Returns (value, no rule fired)."""
    ints = s.ints
    if ints[UNIFORM] and ints[SUGENO]:
        return _sugeno_out(ints, s.out_type, s.out_start, s.in_range, op, cons, o, work, ow, x)
    if ints[UNIFORM]:
        return _mamdani_out(ints, s.out_type, s.out_start, s.out_range, s.grid, op, cons, o, work, ow,
                            o_act, o_g, o_muk, o_lm, o_lk, o_c, ints[AGG_OP], ints[DEFUZZ])
    if s.out_kind[o] == C.KIND_MAMDANI:
        return _mamdani_out(ints, s.out_type, s.out_start, s.out_range, s.grid, op, cons, o, work, ow,
                            o_act, o_g, o_muk, o_lm, o_lk, o_c, s.out_agg[o], s.out_defuzz[o])
    return _weighted_out(ints, s.out_kind[o], s.out_type, s.out_start, s.in_range, s.out_range, op, cons,
                         o, work, ow, o_act, x, s.out_agg[o], s.out_defuzz[o])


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
        _eval_batch(fast_structure(c), *fast_params(params), x, y, min(P * B, 16 * nb.get_num_threads()))
    elif P * B:
        _eval_serial(fast_structure(c), *fast_params(params), x, y)
    y[np.isnan(x).any(axis=-1)] = np.nan  # as gfstool.fis.evaluate: a NaN input gives NaN, not the default
    if squeeze and P == 1:
        return y[0]
    return y


__all__ = ["FastFis", "classic_ok", "evaluate_fast", "fast_params", "fast_structure", "fis_eval", "fis_eval_classic",
           "fis_eval_table", "mf_any", "mf_mu", "output_table", "table_ok", "trap_mu"]
