"""Standard-library FIS evaluator embedded (as source) in the Python export.

It mirrors ``gfstool.fis.evaluate`` operation by operation -- the same membership formulas, the same
order of reductions (sequential over rules and terms, numpy's pairwise summation over grid points), the
same grid, the same exact centroid -- so that its outputs equal gfstool's to rounding. ``D`` is the data
dict written by ``gfstool.formats.pycode``. This module imports nothing but ``math``.
"""

import math

TRI, TRAP, GAUSS, GBELL, SIGMOID, CONSTANT, LINEAR = range(7)
CENTROID, BISECTOR, MOM, SOM, LOM, WTAVER, WTSUM = range(7)


def _psum(a, lo=0, n=None):
    """numpy's pairwise summation (``pairwise_sum`` in numpy/core/src/umath/loops_utils.h)."""
    if n is None:
        n = len(a) - lo
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    if n <= 128:
        r = [a[lo + j] for j in range(8)]
        i = 8
        while i < n - (n % 8):
            for j in range(8):
                r[j] += a[lo + i + j]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        while i < n:
            res += a[lo + i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _psum(a, lo, n2) + _psum(a, lo + n2, n - n2)


def _trap(x, a, b, c, d):
    rise = (x - a) / (b - a) if b > a else (1.0 if x >= a else 0.0)
    fall = (d - x) / (d - c) if d > c else (1.0 if x <= d else 0.0)
    v = rise if rise < fall else fall
    return 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)


def _mu(kind, p, x):
    if kind == TRI:
        return _trap(x, p[0], p[1], p[1], p[2])
    if kind == TRAP:
        return _trap(x, p[0], p[1], p[2], p[3])
    if kind == GAUSS:
        return math.exp(-0.5 * ((x - p[1]) / p[0]) ** 2)
    if kind == GBELL:
        try:
            return 1.0 / (1.0 + abs((x - p[2]) / p[0]) ** (2.0 * p[1]))
        except (OverflowError, ZeroDivisionError):
            return 0.0
    try:
        return 1.0 / (1.0 + math.exp(-p[0] * (x - p[1])))
    except OverflowError:
        return 0.0


def _centre(kind, p):
    if kind == TRAP:
        return 0.5 * (p[1] + p[2])
    if kind in (TRI, GAUSS, SIGMOID):
        return p[1]
    return p[2]


def _log1m(v):
    """log1p(-min(v, 1)) with -inf at 1 (numpy's value)."""
    v = v if v < 1.0 else 1.0
    return -math.inf if v == 1.0 else math.log1p(-v)


def _probor_end(s):
    """-expm1(s): the probabilistic OR of memberships whose log1p(-m) sum to s (gfstool's _probor)."""
    return 1.0 if s == -math.inf else -math.expm1(s)


def _div(a, b):
    """a / b with IEEE results (inf/nan) instead of exceptions."""
    if b == 0.0 or b != b:
        return math.nan
    return a / b


def _exact_centroid(types, params, h, lo, hi, imp):
    K = len(types)
    up = 2.0 ** 900 if max(h) < 2.0 ** -900 else 1.0  # tiny activations: keep the areas out of subnormals
    if imp != 0:
        h = [v * up for v in h]
    q = []
    for t, p in zip(types, params):
        q.append((p[0], p[1], p[1], p[2]) if t == TRI else (p[0], p[1], p[2], p[3]))
    ms, ks = [], []
    for j in range(K):
        a, b = q[j][0], q[j][1]
        s = 1.0 if imp == 0 else h[j]
        m = s / (b - a) if b > a else math.nan
        ms.append(m)
        ks.append(-m * a)
    for j in range(K):
        c, d = q[j][2], q[j][3]
        s = 1.0 if imp == 0 else h[j]
        m = -s / (d - c) if d > c else math.nan
        ms.append(m)
        ks.append(-m * d)
    cand = [v for row in q for v in row]
    for e in range(2 * K):
        for j in range(K):
            cand.append(_div(h[j] - ks[e], ms[e]))
    for e1 in range(2 * K):
        for e2 in range(2 * K):
            cand.append(_div(ks[e2] - ks[e1], ms[e1] - ms[e2]))
    cand += [lo, hi]
    cand = sorted(min(max(v, lo), hi) if math.isfinite(v) else lo for v in cand)

    def g_at(x):
        best = None
        for j in range(K):
            a, b, c, d = q[j]
            mu = _trap(x, a, b, c, d)
            v = (h[j] if h[j] < mu else mu) * up if imp == 0 else h[j] * mu
            best = v if best is None or v > best else best
        return best

    areas, moments = [], []
    for x0, x1 in zip(cand[:-1], cand[1:]):
        L = x1 - x0
        g1, g3 = g_at(x0 + 0.25 * L), g_at(x0 + 0.75 * L)
        mid = 0.5 * (g1 + g3)
        slope = (g3 - g1) / (0.5 * L) if L > 0 else 0.0
        xm = x0 + 0.5 * L
        areas.append(mid * L)
        moments.append(L * (xm * mid + slope * L * L / 12.0))
    area = _psum(areas)
    if not area > 0:
        return None
    return _psum(moments) / area


def _defuzz_grid(op, y, g):
    area = _psum(g)
    if not area > 0:
        return None
    if op == CENTROID:
        return _psum([gi * yi for gi, yi in zip(g, y)]) / area
    if op == BISECTOR:
        cum, acc = [], 0.0
        for gi in g:
            acc += gi
            cum.append(acc)
        half = 0.5 * cum[-1]
        return y[next(i for i, c in enumerate(cum) if c >= half)]
    gmax = max(g)
    at = [gi >= gmax * (1 - 1e-12) for gi in g]
    if op == MOM:
        cnt = sum(at)
        return _psum([yi if a else 0.0 for a, yi in zip(at, y)]) / max(cnt, 1)
    if op == SOM:
        return y[at.index(True)]
    return y[len(y) - 1 - at[::-1].index(True)]


def evaluate_fis(D, inputs):
    """One input vector (sequence of n_in floats) -> list of n_out floats."""
    n_in = D["n_in"]
    if len(inputs) != n_in:
        raise ValueError("expected %d inputs, got %d" % (n_in, len(inputs)))
    x = [float(v) for v in inputs]
    if D["clip"]:
        x = [min(max(v, lo), hi) for v, (lo, hi) in zip(x, D["in_range"])]
    w = []
    for ante, neg, conn, weight in zip(D["ante"], D["neg"], D["conn"], D["weight"]):
        m = []
        for i in range(n_in):
            if ante[i] >= 0:
                t, p = D["in_terms"][i][ante[i]]
                v = _mu(t, p, x[i])
                m.append(1.0 - v if neg[i] else v)
        if conn == 0:
            if D["and_op"] == 0:
                r = 1.0
                for v in m:
                    r = v if v < r else r
            else:
                r = 1.0
                for v in m:
                    r *= v
        else:
            if D["or_op"] == 0:
                r = 0.0
                for v in m:
                    r = v if v > r else r
            else:
                r = 0.0
                for v in m:
                    r += _log1m(v)
                r = _probor_end(r)
        w.append(r * weight)
    out = []
    for o in range(D["n_out"]):
        terms = D["out_terms"][o]
        K = len(terms)
        cons = [row[o] for row in D["cons"]]
        val = _sugeno(D, x, w, terms, cons) if D["sugeno"] else _mamdani(D, o, w, terms, cons, K)
        out.append(D["default"][o] if val is None else val)
    return out


def _sugeno(D, x, w, terms, cons):
    z = []
    for t, p in terms:
        if t == CONSTANT:
            z.append(p[-1])
        else:
            s = 0.0
            for i in range(D["n_in"]):
                s += x[i] * p[i]
            z.append(s + p[-1])
    wr = [wi if c >= 0 else 0.0 for wi, c in zip(w, cons)]
    zr = [z[c if c >= 0 else 0] for c in cons]
    tot = _psum(wr)
    num = _psum([a * b for a, b in zip(wr, zr)])
    if not tot > 0:
        return None
    return num if D["defuzz_op"] == WTSUM else num / tot


def _mamdani(D, o, w, terms, cons, K):
    agg = D["agg_op"]
    acts = [0.0] * K
    for wi, c in zip(w, cons):
        for k in range(K):
            v = wi * (1.0 if c == k else 0.0)
            acts[k] = (v if v > acts[k] else acts[k]) if agg == 0 else acts[k] + v
    lo, hi = D["out_range"][o]
    if D["defuzz_op"] == WTAVER:
        tot = _psum(acts)
        if not tot > 0:
            return None
        return _psum([a * _centre(t, p) for a, (t, p) in zip(acts, terms)]) / tot
    if D["exact"]:
        return _exact_centroid([t for t, _ in terms], [p for _, p in terms], acts, lo, hi, D["imp_op"])
    N = D["resolution"]
    step = (hi - lo) / (N - 1)
    y = [i * step + lo for i in range(N)]
    y[-1] = hi
    imp = D["imp_op"]
    g = []
    if agg == 0 or (agg == 1 and imp == 1):
        for yv in y:
            best = 0.0
            for k, (t, p) in enumerate(terms):
                mu = _mu(t, p, yv)
                v = (acts[k] if acts[k] < mu else mu) if imp == 0 else acts[k] * mu
                if k == 0:
                    best = v
                elif agg == 0:
                    best = v if v > best else best
                else:
                    best += v
            g.append(best)
    else:
        for yv in y:
            res = 0.0
            for wi, c in zip(w, cons):
                mu = _mu(terms[c][0], terms[c][1], yv) if c >= 0 else 0.0
                wr = wi if c >= 0 else 0.0
                v = (wr if wr < mu else mu) if imp == 0 else wr * mu
                res += v if agg == 1 else _log1m(v)
            g.append(res if agg == 1 else _probor_end(res))
    return _defuzz_grid(D["defuzz_op"], y, g)
