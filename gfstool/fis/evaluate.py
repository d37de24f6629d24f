"""Vectorized FIS evaluation: P parameter sets of one structure on B inputs each.

``evaluate(compiled, params, x)`` with ``x (P, B, n_in)`` returns ``y (P, B, n_out)``. Large batches are cut
into chunks along B so that no intermediate array exceeds ``CHUNK_BYTES``.
"""

from __future__ import annotations

import numpy as np

from gfstool.errors import SpecError
from gfstool.fis import compiled as C
from gfstool.fis import hedges as HG
from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.fis.membership import CONSTANT, TRI, membership_mixed, mf_centre, trapezoid
from gfstool.fis.norms import np_snorm, np_snorm_reduce, np_tnorm, np_tnorm_reduce
from gfstool.fis.registry import AGG_SNORM, BY_CODE

CHUNK_BYTES = 64 * 2**20  # bound on the largest intermediate array, per chunk


def _as_params(compiled: CompiledFis, params: FisParams | None, P: int) -> FisParams:
    if params is None:
        return compiled.params(P)
    return params


def firing(compiled: CompiledFis, in_params: np.ndarray, x: np.ndarray, cons: np.ndarray | None = None) -> np.ndarray:
    """Rule firing strengths (weight included). ``x (P, B, n_in)`` -> ``w (P, B, R)``.

    Rules that read outputs (chained outputs, ``compiled.n_levels > 1``) need the consequents ``cons (P, R,
    n_out)``: their clauses on an output use that output term's activation (``_chain``)."""
    c = compiled
    if c.clip_inputs:
        x = np.clip(x, c.in_range[:, 0], c.in_range[:, 1])
    xm = x[..., c.in_var]  # (P, B, Mi)
    mu = membership_mixed(c.in_type, in_params[:, None, :, :], xm)  # (P, B, Mi)
    for j, expr in c.in_funcs:  # function terms: their formula of the (clipped) inputs and x
        env = {v.name: x[..., i] for i, v in enumerate(c.spec.inputs)}
        env["x"] = xm[..., j]
        mu[..., j] = np.broadcast_to(expr(env), mu.shape[:-1])
    used = c.ante >= 0  # (R, n_in)
    gidx = np.where(used, c.in_start[:-1][None, :] + np.maximum(c.ante, 0), 0)
    m = mu[..., gidx]  # (P, B, R, n_in)
    m = np.where(c.neg, 1.0 - m, m)
    if c.hedge.shape[-1]:  # hedged clauses: their chains (innermost first) on their columns
        for r, i in zip(*np.nonzero(c.hedge[..., 0])):
            m[..., r, i] = HG.np_chain(c.hedge[r, i][None], m[..., r, i][..., None])[..., 0]
    w_and = w_or = None
    if np.any(c.conn == 0):
        ma = np.where(used, m, 1.0)
        if c.and_op == C.AND_MIN:
            w_and = ma.min(axis=-1)
        elif c.and_op == C.AND_PROD:
            w_and = ma.prod(axis=-1)
        else:  # the registry's further t-norms, folded over the inputs from their identity 1
            w_and = np_tnorm_reduce(c.and_op, ma)
    if np.any(c.conn == 1):
        mo = np.where(used, m, 0.0)
        if c.or_op == C.OR_MAX:
            w_or = mo.max(axis=-1)
        elif c.or_op == C.OR_PROBOR:
            w_or = _probor(mo, axis=-1)
        else:
            w_or = np_snorm_reduce(c.or_op, mo)
    if w_or is None:
        w = w_and
    elif w_and is None:
        w = w_or
    else:
        w = np.where(c.conn == 1, w_or, w_and)
    if c.n_levels > 1:
        if cons is None:
            raise ValueError("rules read outputs: firing needs the consequents (cons)")
        return _chain(c, np.array(w, dtype=float), cons)
    return w * c.weight


def _chain(c: CompiledFis, w: np.ndarray, cons: np.ndarray) -> np.ndarray:
    """Complete the strengths of rules that read outputs, level by level. w (P, B, R) holds every rule's
    input part (unweighted); a clause ``o is k`` is term k's activation: the weighted strengths of the
    lower-level rules concluding it, folded with o's aggregation s-norm (``not``: 1 - that)."""
    w[..., c.rule_level == 0] *= c.weight[c.rule_level == 0]
    for lev in range(1, c.n_levels):
        done = c.rule_level < lev
        for r in np.flatnonzero(c.rule_level == lev):
            acc = w[..., r]
            for o in np.flatnonzero(c.ante_out[r] >= 0):
                sel = done[None, :] & (cons[:, :, o] == c.ante_out[r, o])  # (P, R)
                act = np_snorm_reduce(int(AGG_SNORM[c.out_agg[o]]), np.where(sel[:, None, :], conclusion_strengths(c, w, o), 0.0), axis=-1)
                m = 1.0 - act if c.neg_out[r, o] else act
                if c.hedge_out.shape[-1] and c.hedge_out[r, o, 0]:
                    m = HG.np_chain(c.hedge_out[r, o][None], m[..., None])[..., 0]
                acc = np_snorm(c.or_op, acc, m) if c.conn[r] == 1 else np_tnorm(c.and_op, acc, m)
            w[..., r] = acc * c.weight[r]
    return w


def conclusion_strengths(c: CompiledFis, w: np.ndarray, o: int) -> np.ndarray:
    """The rule strengths ``w (P, B, R)`` as output ``o`` sees them: each rule's hedges on its conclusion about
    ``o`` applied (``then o is very Low``: very(w)); ``w`` itself when no conclusion about ``o`` is hedged."""
    if not c.cons_hedge.shape[-1] or not c.cons_hedge[:, o, 0].any():
        return w
    return HG.np_chain(c.cons_hedge[:, o, :], w)


def _probor(m: np.ndarray, axis: int) -> np.ndarray:
    """Probabilistic OR ``1 - prod(1 - m)`` along ``axis`` for m in [0, 1], as ``-expm1(sum(log1p(-m)))``:
    ``1 - prod(1 - m)`` rounds memberships below ~1e-16 to 0 (so a rule that fires weakly would count as not
    firing at all and the output would fall back to its default)."""
    with np.errstate(divide="ignore"):
        return -np.expm1(np.log1p(-np.minimum(m, 1.0)).sum(axis=axis))


def _onehot(cons_o: np.ndarray, k: int) -> np.ndarray:
    """cons_o (P, R) local indices -> (P, R, k) bool."""
    return cons_o[..., None] == np.arange(k)


def _imp(op: int, a: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """Implication T(a, mu) (min and prod as always, the further t-norms from the registry)."""
    if op == C.IMP_MIN:
        return np.minimum(a, mu)
    if op == C.IMP_PROD:
        return a * mu
    return np_tnorm(op, a, mu)


def _aggregate_grid(c: CompiledFis, w: np.ndarray, mu_out: np.ndarray, onehot: np.ndarray,
                    agg: int | None = None) -> np.ndarray:
    """Aggregated output set on the grid. w (P, B, R), mu_out (P, K, N), onehot (P, R, K) -> (P, B, N)."""
    agg = c.agg_op if agg is None else agg
    if agg == C.AGG_MAX or (agg == C.AGG_SUM and c.imp_op == C.IMP_PROD):
        # max_r imp(w_r, mu_k) = imp(max_r w_r, mu_k) for min and prod; sum_r w_r mu_k = (sum_r w_r) mu_k.
        wk = w[..., None] * onehot[:, None, :, :]  # (P, B, R, K)
        a = wk.max(axis=2) if agg == C.AGG_MAX else wk.sum(axis=2)  # (P, B, K)
        clipped = _imp(c.imp_op, a[..., None], mu_out[:, None])  # (P, B, K, N)
        return clipped.max(axis=2) if agg == C.AGG_MAX else clipped.sum(axis=2)
    # general case: per rule, (P, B, R, N)
    k_of_r = np.argmax(onehot, axis=-1)  # (P, R)
    has = onehot.any(axis=-1)  # (P, R)
    mu_r = np.take_along_axis(mu_out, k_of_r[..., None], axis=1)  # (P, R, N)
    mu_r = np.where(has[..., None], mu_r, 0.0)
    wr = np.where(has[:, None, :], w, 0.0)[..., None]  # (P, B, R, 1)
    imp = _imp(c.imp_op, wr, mu_r[:, None])
    if c.imp_op > C.IMP_PROD:
        imp = np.where(has[:, None, :, None], imp, 0.0)  # a rule without this output adds nothing
    if agg == C.AGG_SUM:
        return imp.sum(axis=2)
    if agg == C.AGG_PROBOR:
        return _probor(imp, axis=2)
    return np_snorm_reduce(int(AGG_SNORM[agg]), imp, axis=2)


def _term_activations(w: np.ndarray, onehot: np.ndarray, agg: int) -> np.ndarray:
    """Per-term activation (P, B, K): the strengths w (P, B, R) of each term's rules, combined with max,
    with the sum for the codes sum and probor (as this evaluator always did), or the further s-norms."""
    wk = w[..., None] * onehot[:, None]  # (P, B, R, K)
    if agg == C.AGG_MAX:
        return wk.max(axis=2)
    if agg in (C.AGG_SUM, C.AGG_PROBOR):
        return wk.sum(axis=2)
    return np_snorm_reduce(int(AGG_SNORM[agg]), wk, axis=2)


def _defuzz_grid(op: int, y: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Defuzzify sets g (..., N) on grid y (N,). Returns (value (...), empty (...) bool)."""
    area = g.sum(axis=-1)
    empty = ~(area > 0)
    safe = np.where(empty, 1.0, area)
    if op == C.CENTROID:
        return (g * y).sum(axis=-1) / safe, empty
    if op == C.BISECTOR:
        cum = np.cumsum(g, axis=-1)
        idx = np.argmax(cum >= 0.5 * cum[..., -1:], axis=-1)
        return y[idx], empty
    gmax = g.max(axis=-1, keepdims=True)
    at_max = g >= gmax * (1 - 1e-12)
    if op == C.MOM:
        cnt = at_max.sum(axis=-1)
        return (at_max * y).sum(axis=-1) / np.maximum(cnt, 1), empty
    if op == C.SOM:
        return y[np.argmax(at_max, axis=-1)], empty
    if op == C.LOM:
        return y[y.size - 1 - np.argmax(at_max[..., ::-1], axis=-1)], empty
    raise ValueError(f"not a grid defuzzifier: {op}")


def _trap4(types: np.ndarray, p: np.ndarray) -> np.ndarray:
    """tri/trap parameters as trapezoid corners (..., K, 4)."""
    tri = types == TRI
    q = p.copy()
    q[..., tri, 3] = p[..., tri, 2]
    q[..., tri, 2] = p[..., tri, 1]
    return q


def exact_centroid(types: np.ndarray, p: np.ndarray, h: np.ndarray, lo: float, hi: float,
                   imp_op: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact centroid of ``g(y) = max_k imp(h_k, mu_k(y))`` on [lo, hi] for tri/trap MFs.

    ``types (K,)``, ``p (P, K, 4)``, ``h (P, B, K)`` activations. g is piecewise linear; its kinks lie among
    the MF corners, the crossings of each edge with every activation level, and the pairwise crossings of
    edges. Between consecutive candidates g is linear, so evaluating it at two interior points gives the
    exact integrals of g and y*g (vertical shoulders are handled because no evaluation sits on a jump).
    Where every activation is below ``compiled.TINY_ACTIVATION`` (a rule fired at 1e-300, say), g is computed scaled
    by ``compiled.ACTIVATION_SCALE``, a power of two that changes no bit of the centroid but keeps the areas out of
    the subnormal numbers (where a product keeps only a few of its 53 bits).
    Returns (centroid (P, B), empty (P, B) bool).
    """
    q = _trap4(types, p)[:, None]  # (P, 1, K, 4)
    a, b, cc, d = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    up = np.where(h.max(axis=-1, keepdims=True, initial=0.0) < C.TINY_ACTIVATION, C.ACTIVATION_SCALE, 1.0)
    if imp_op != C.IMP_MIN:
        h = h * up  # exact: a power of two
    s = np.ones_like(h) if imp_op == C.IMP_MIN else h  # edge scale
    with np.errstate(divide="ignore", invalid="ignore"):
        # lines y = m x + k of every rising and falling edge (non-vertical)
        mr = np.where(b > a, s / (b - a), np.nan)
        kr = -mr * a
        mf = np.where(d > cc, -s / (d - cc), np.nan)
        kf = -mf * d
        m = np.concatenate([mr, mf], axis=-1)  # (P, B, 2K)
        k = np.concatenate([kr, kf], axis=-1)
        levels = h  # (P, B, K)
        cross_level = (levels[..., None, :] - k[..., :, None]) / m[..., :, None]  # (P, B, 2K, K)
        dm = m[..., :, None] - m[..., None, :]
        cross_edges = (k[..., None, :] - k[..., :, None]) / dm  # (P, B, 2K, 2K)
    shape = h.shape[:-1]
    corners = np.broadcast_to(q.reshape(q.shape[0], 1, -1), shape + (q.shape[2] * 4,))
    cand = np.concatenate([
        corners,
        cross_level.reshape(shape + (-1,)),
        cross_edges.reshape(shape + (-1,)),
        np.full(shape + (2,), [lo, hi]),
    ], axis=-1)
    cand = np.clip(np.where(np.isfinite(cand), cand, lo), lo, hi)
    cand.sort(axis=-1)
    x0, x1 = cand[..., :-1], cand[..., 1:]
    L = x1 - x0
    q1 = x0 + 0.25 * L
    q3 = x0 + 0.75 * L

    def g_at(x):  # x (P, B, J) -> (P, B, J)
        mu = trapezoid(x[..., None, :], a[..., None], b[..., None], cc[..., None], d[..., None])  # (P,B,K,J)
        v = np.minimum(h[..., None], mu) * up[..., None] if imp_op == C.IMP_MIN else h[..., None] * mu
        return v.max(axis=-2)

    g1, g3 = g_at(q1), g_at(q3)
    mid = 0.5 * (g1 + g3)
    slope = np.where(L > 0, (g3 - g1) / np.where(L > 0, 0.5 * L, 1.0), 0.0)
    xm = x0 + 0.5 * L
    area = (mid * L).sum(axis=-1)
    moment = (L * (xm * mid + slope * L * L / 12.0)).sum(axis=-1)
    empty = ~(area > 0)
    return moment / np.where(empty, 1.0, area), empty


def _mamdani_one(c: CompiledFis, params: FisParams, w: np.ndarray, o: int, agg: int,
                 defz: int) -> tuple[np.ndarray, np.ndarray]:
    """Mamdani output o: (value (P, B), empty (P, B))."""
    s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
    K = s1 - s0
    types = c.out_type[s0:s1]
    p = params.out_params[:, s0:s1, :]
    onehot = _onehot(params.cons[:, :, o], K)  # (P, R, K)
    lo, hi = c.out_range[o]
    if defz == C.WTAVER:
        act = _term_activations(w, onehot, agg)  # (P, B, K)
        centres = np.stack([mf_centre(int(t), p[:, j]) for j, t in enumerate(types)], axis=-1)  # (P, K)
        tot = act.sum(axis=-1)
        empty = ~(tot > 0)
        val = (act * centres[:, None]).sum(axis=-1) / np.where(empty, 1.0, tot)
    elif c.exact_centroid and c.exact_ok:
        wk = w[..., None] * onehot[:, None]
        act = wk.max(axis=2)
        val, empty = exact_centroid(types, p, act, lo, hi, c.imp_op)
    else:
        y = np.linspace(lo, hi, int(c.out_res[o]))
        # membership_mixed wants the MF axis last: (P, N, K), then K before N
        mu_out = membership_mixed(types, p[:, None, :, :], y[None, :, None]).transpose(0, 2, 1)  # (P, K, N)
        g = _aggregate_grid(c, w, mu_out, onehot, agg)
        val, empty = _defuzz_grid(defz, y, g)
    return val, empty


def _mamdani(c: CompiledFis, params: FisParams, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    P, B = w.shape[:2]
    y_out = np.empty((P, B, c.n_out))
    empty_out = np.empty((P, B, c.n_out), dtype=bool)
    for o in range(c.n_out):
        val, empty = _mamdani_one(c, params, conclusion_strengths(c, w, o), o, c.agg_op, c.defuzz_op)
        y_out[..., o] = np.where(empty, c.default[o], val)
        empty_out[..., o] = empty
    return y_out, empty_out


def _sugeno_z(c: CompiledFis, params: FisParams, o: int, x: np.ndarray, done: dict | None = None) -> np.ndarray:
    """Crisp consequents (P, B, K) of output o's Sugeno terms at the (clipped) inputs x (P, B, n_in)."""
    s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
    coef = params.out_params[:, s0:s1, :]
    const = c.out_type[s0:s1] == CONSTANT
    n_in = c.n_in
    z_lin = np.einsum("pbi,pki->pbk", x, coef[..., :n_in]) + coef[:, None, :, -1]
    return _function_z(c, o, x, np.where(const, coef[:, None, :, -1], z_lin), done)


def _function_z(c: CompiledFis, o: int, x: np.ndarray, z: np.ndarray, done: dict | None = None) -> np.ndarray:
    """z (P, B, K) of output o with its function consequents' formulas of the (clipped) inputs filled in;
    ``done`` holds the values (P, B) of the outputs evaluated before o (formulas that read outputs)."""
    s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
    mine = [(m - s0, e) for m, e in c.out_funcs if s0 <= m < s1]
    if not mine:
        return z
    z = np.array(z, dtype=float)
    env = {v.name: x[..., i] for i, v in enumerate(c.spec.inputs)} | (done or {})
    for k, expr in mine:
        z[..., k] = np.broadcast_to(expr(env), z.shape[:-1])
    return z


def _tsukamoto_z(c: CompiledFis, params: FisParams, o: int, act: np.ndarray) -> np.ndarray:
    """x (P, B, K) at which each monotonic term of output o reaches its activation act (P, B, K)."""
    s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
    z = np.empty(act.shape)
    for j, t in enumerate(c.out_type[s0:s1]):
        z[..., j] = BY_CODE[int(t)].tsukamoto[0](params.out_params[:, None, s0 + j, :], np.minimum(act[..., j], 1.0))
    lo, hi = c.out_range[o]
    return np.clip(z, lo, hi)  # a sigmoid reaches 0 and 1 only at infinity


def _weighted_one(c: CompiledFis, params: FisParams, w: np.ndarray, x: np.ndarray, o: int, kind: int,
                  agg: int, defz: int, done: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A Tsukamoto output, or a Sugeno output under per-output settings / grouped terms (see
    ``fast._weighted_out``): (value (P, B), empty (P, B))."""
    K = int(c.out_start[o + 1] - c.out_start[o])
    cons = params.cons[:, :, o]
    if kind == C.KIND_SUGENO and not c.group_terms:
        P, B = w.shape[:2]
        z = _sugeno_z(c, params, o, x, done)
        zr = np.take_along_axis(z, np.broadcast_to(np.maximum(cons, 0)[:, None, :], (P, B, cons.shape[1])), axis=2)
        wr = np.where((cons >= 0)[:, None, :], w, 0.0)
        tot, num = wr.sum(axis=-1), (wr * zr).sum(axis=-1)
    else:
        onehot = _onehot(cons, K)
        wk = np.where(onehot[:, None], w[..., None], 0.0)  # (P, B, R, K)
        act = np_snorm_reduce(int(AGG_SNORM[agg]), wk, axis=2)  # (P, B, K)
        z = _sugeno_z(c, params, o, x, done) if kind == C.KIND_SUGENO else _tsukamoto_z(c, params, o, act)
        on = act > 0
        a = np.where(on, act, 0.0)
        tot, num = a.sum(axis=-1), np.where(on, a * z, 0.0).sum(axis=-1)
    empty = ~(tot > 0)
    val = num if defz == C.WTSUM else num / np.where(empty, 1.0, tot)
    return val, empty


def _each_output(c: CompiledFis, w: np.ndarray, x: np.ndarray, one) -> tuple[np.ndarray, np.ndarray]:
    """The outputs in evaluation order: ``one(o, x, done) -> (value (P, B), empty (P, B))`` for output ``o``, with
    ``x`` clipped to the input ranges when the FIS clips them and ``done`` the outputs so far (name -> (P, B)), for
    formulas that read outputs. ``(y (P, B, n_out), empty (P, B, n_out))``, an output no rule fires at its default."""
    P, B = w.shape[:2]
    if c.clip_inputs:
        x = np.clip(x, c.in_range[:, 0], c.in_range[:, 1])
    y_out = np.empty((P, B, c.n_out))
    empty_out = np.empty((P, B, c.n_out), dtype=bool)
    done: dict = {}
    for o in c.out_order or range(c.n_out):
        val, empty = one(o, x, done)
        y_out[..., o] = np.where(empty, c.default[o], val)
        empty_out[..., o] = empty
        done[c.spec.outputs[o].name] = y_out[..., o]
    return y_out, empty_out


def _mixed(c: CompiledFis, params: FisParams, w: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outputs with their own engine, defuzzifier and aggregation (hybrid / Tsukamoto / per-output)."""

    def one(o: int, x: np.ndarray, done: dict) -> tuple[np.ndarray, np.ndarray]:
        kind, agg, defz = int(c.out_kind[o]), int(c.out_agg[o]), int(c.out_defuzz[o])
        wo = conclusion_strengths(c, w, o)
        if kind == C.KIND_MAMDANI:
            return _mamdani_one(c, params, wo, o, agg, defz)
        return _weighted_one(c, params, wo, x, o, kind, agg, defz, done)

    return _each_output(c, w, x, one)


def _sugeno(c: CompiledFis, params: FisParams, w: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    P, B = w.shape[:2]

    def one(o: int, x: np.ndarray, done: dict) -> tuple[np.ndarray, np.ndarray]:
        s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
        coef = params.out_params[:, s0:s1, :]  # (P, K, n_in + 1)
        const = c.out_type[s0:s1] == CONSTANT
        z_lin = np.einsum("pbi,pki->pbk", x, coef[..., :-1]) + coef[:, None, :, -1]
        z = np.where(const, coef[:, None, :, -1], z_lin)  # (P, B, K)
        if c.out_funcs:
            z = _function_z(c, o, x, z, done)
        cons = params.cons[:, :, o]
        has = cons >= 0
        zr = np.take_along_axis(z, np.broadcast_to(np.maximum(cons, 0)[:, None, :], (P, B, cons.shape[1])), axis=2)
        wr = np.where(has[:, None, :], conclusion_strengths(c, w, o), 0.0)
        tot = wr.sum(axis=-1)
        num = (wr * zr).sum(axis=-1)
        empty = ~(tot > 0)
        return (num if c.defuzz_op == C.WTSUM else num / np.where(empty, 1.0, tot)), empty

    return _each_output(c, w, x, one)


#: bound on the largest intermediate array for one individual at one input point; a FIS beyond it is refused
POINT_BYTES_MAX = 256 * 2**20


def point_width(n_in: int, n_rules: int, out_sizes: list[int], resolution: int, sugeno: bool, general: bool,
                exact: bool, wtaver: bool) -> tuple[int, str]:
    """Elements of the largest intermediate array for one individual at one point, and what it is.

    ``general``: the per-rule aggregation path (sum or probor aggregation other than sum with prod
    implication), (R, N) per output; else (R, K) and (K, N) for the max path; ``exact``: the exact centroid,
    about 6 K^3 per output (candidates x terms); ``wtaver``: (R, K) only."""
    items = [(n_rules * max(n_in, 1), f"{n_rules} rules x {n_in} inputs")]
    for k in out_sizes:
        if sugeno:
            items.append((n_rules + k, f"{n_rules} rules + {k} terms"))
            continue
        items.append((n_rules * k, f"{n_rules} rules x {k} output terms"))
        if wtaver:
            continue
        if exact:
            items.append((6 * k ** 3 + 4 * k, f"{k} output terms (exact centroid, ~6 K^3)"))
        elif general:
            items.append((n_rules * resolution, f"{n_rules} rules x resolution {resolution}"))
        else:
            items.append((k * resolution, f"{k} output terms x resolution {resolution}"))
    return max(items)


def _point_width(c: CompiledFis) -> tuple[int, str]:
    general = not (c.agg_op == C.AGG_MAX or (c.agg_op == C.AGG_SUM and c.imp_op == C.IMP_PROD))
    return point_width(c.n_in, c.n_rules, [int(k) for k in c.out_sizes], c.max_resolution, c.is_sugeno, general,
                       bool(c.exact_centroid and c.exact_ok), c.defuzz_op == C.WTAVER)


def check_size(c: CompiledFis) -> int:
    """Elements per individual and point (see ``point_width``); SpecError when over ``POINT_BYTES_MAX``."""
    width, what = _point_width(c)
    if 8 * width > POINT_BYTES_MAX:
        raise SpecError(f"resolution: evaluating this FIS needs {8 * width / 2**20:.0f} MiB per point ({what}), "
                        f"over the {POINT_BYTES_MAX // 2**20} MiB bound: lower the resolution or use fewer "
                        "terms or rules")
    return width


def _chunk_size(c: CompiledFis, P: int, B: int) -> int:
    width = max(c.n_rules * max(c.n_in, 1), c.n_rules * (1 if c.exact_centroid else c.max_resolution), 1)
    if not c.is_sugeno and (c.agg_op != C.AGG_MAX or not c.uniform):
        width = max(width, c.n_rules * c.max_resolution)
    if c.exact_centroid:
        width = max(width, 64 * c.n_out_mfs ** 2)
    width = max(width, _point_width(c)[0])
    per_point = 8 * P * width
    return max(1, min(B, CHUNK_BYTES // max(per_point, 1)))


def as_points(c: CompiledFis, x) -> tuple[np.ndarray, bool]:
    """``x`` as float ``(P, B, n_in)`` and whether it came as ``(B, n_in)`` (a leading axis added), or ValueError."""
    x = np.asarray(x, dtype=float)
    squeeze = x.ndim == 2
    if squeeze:
        x = x[None]
    if x.ndim != 3 or x.shape[-1] != c.n_in:
        raise ValueError(f"x must be (P, B, {c.n_in}), got {x.shape}")
    return x, squeeze


def evaluate_with_info(compiled: CompiledFis, params: FisParams | None, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate and also return which outputs had no rule firing: ``(y (P, B, n_out), no_fire (P, B, n_out))``.

    ``params`` None uses the spec's own parameters. ``x`` may be (B, n_in) when params has P = 1 / is None.
    """
    c = compiled
    x, squeeze = as_points(c, x)
    params = _as_params(c, params, x.shape[0])
    P = params.size
    if x.shape[0] != P:
        x = np.broadcast_to(x, (P,) + x.shape[1:])
    B = x.shape[1]
    y = np.empty((P, B, c.n_out))
    nf = np.empty((P, B, c.n_out), dtype=bool)
    # individuals in slices too when even one point of all P would pass CHUNK_BYTES (results are per individual)
    p_step = max(1, min(P, CHUNK_BYTES // max(8 * check_size(c), 1)))
    for p0 in range(0, P, p_step):
        ps = slice(p0, p0 + p_step)
        sub = FisParams(params.in_params[ps], params.out_params[ps], params.cons[ps]) if p_step < P else params
        step = _chunk_size(c, sub.size, B)
        for s in range(0, B, step):
            xs = x[ps, s:s + step]
            w = firing(c, sub.in_params, xs, sub.cons)
            if not c.uniform:
                ys, es = _mixed(c, sub, w, xs)
            elif c.is_sugeno:
                ys, es = _sugeno(c, sub, w, xs)
            else:
                ys, es = _mamdani(c, sub, w)
            y[ps, s:s + step] = ys
            nf[ps, s:s + step] = es
    nan_in = np.isnan(x).any(axis=-1)  # a NaN input is no input: NaN out (not the no-rule default), so a
    if nan_in.any():                   # closed loop's finiteness check ends that individual
        y[nan_in] = np.nan
        nf[nan_in] = False
    if squeeze and P == 1:
        return y[0], nf[0]
    return y, nf


def evaluate(compiled: CompiledFis, params: FisParams | None, x: np.ndarray) -> np.ndarray:
    """``x (P, B, n_in)`` -> ``y (P, B, n_out)``; see ``evaluate_with_info``. A row with a NaN input gives NaN."""
    return evaluate_with_info(compiled, params, x)[0]

