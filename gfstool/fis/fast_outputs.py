"""Outputs in the FIS kernel: the rules' strengths aggregated per term (``_activations``), a Mamdani output's
implication and aggregation on its grid, the Sugeno, wtaver and Tsukamoto outputs, and ``_any_out``, which
picks an output's kernel."""

from __future__ import annotations

import math

import numba as nb

from gfstool.fis import compiled as C
from gfstool.fis._jit import jit as _jit
from gfstool.fis._jit import jit_inline as _jit_in
from gfstool.fis.fast_defuzz import _exact_centroid, _grid_defuzz
from gfstool.fis.fast_firing import _probor_step
from gfstool.fis.fast_layout import AGG_OP, CLIP, DEFUZZ, EXACT, EXTRA, GROUP, IMP_OP, N_IN, N_RULES, RES, SUGENO, UNIFORM
from gfstool.fis.fast_mf import _centre, _tsukamoto, mf_any, mf_mu
from gfstool.fis.membership import CONSTANT
from gfstool.fis.norms import nb_snorm, nb_tnorm
from gfstool.fis.registry import AGG_SNORM


KIND_SUGENO, KIND_TSUKAMOTO = C.KIND_SUGENO, C.KIND_TSUKAMOTO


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
