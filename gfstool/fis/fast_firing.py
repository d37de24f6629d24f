"""Rule firing in the FIS kernel: the input MFs' degrees and the one fold of a rule's clauses into its strength
(``_strengths``), rules on outputs level by level (``_chain``) and the hedges on conclusions."""

from __future__ import annotations

import math

import numpy as np

from gfstool.fis import compiled as C
from gfstool.fis._jit import jit as _jit
from gfstool.fis._jit import jit_inline as _jit_in
from gfstool.fis.fast_layout import AND_OP, CLIP, LEVELS, N_IN, N_OUT, N_RULES, OR_OP
from gfstool.fis.fast_mf import mf_any, mf_mu
from gfstool.fis.hedges import nb_chain
from gfstool.fis.norms import nb_snorm, nb_tnorm
from gfstool.fis.registry import AGG_SNORM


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
