"""The table path of the FIS kernel: a classic Mamdani FIS on its grid with its output MFs evaluated once per
individual (``output_table``) and read from that table at every call (``fis_eval_table``)."""

from __future__ import annotations

from gfstool.fis import compiled as C
from gfstool.fis._jit import jit as _jit
from gfstool.fis._jit import jit_inline as _jit_in
from gfstool.fis.compiled import CompiledFis
from gfstool.fis.fast_defuzz import _grid_defuzz
from gfstool.fis.fast_firing import _firing
from gfstool.fis.fast_layout import AGG_OP, DEFUZZ, IMP_OP, KMAX, N_OUT, N_RULES, RES, _offsets
from gfstool.fis.fast_mf import mf_mu
from gfstool.fis.fast_outputs import _activations, _grid_point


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
