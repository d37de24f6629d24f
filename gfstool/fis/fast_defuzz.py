"""Defuzzification in the FIS kernel: an aggregated output set on its grid (``_grid_defuzz``: centroid, bisector,
mom, som, lom) and the exact centroid of a set of triangles and trapezoids (``_exact_centroid``)."""

from __future__ import annotations

from gfstool.fis import compiled as C
from gfstool.fis._jit import jit as _jit
from gfstool.fis._jit import jit_inline as _jit_in
from gfstool.fis.membership import TRI
from gfstool.fis.mf_linear import trap_mu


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
def _g_exact(x, s0, K, out_type, op, work, o_act, imp_prod, up):
    """g(x) * up; ``up`` is a power of two (``compiled.ACTIVATION_SCALE`` or 1)."""
    g = 0.0
    for k in range(K):
        h = work[o_act + k]
        if h <= 0.0:
            continue
        a, b, c, d = _corners(out_type[s0 + k], op, s0 + k)
        mu = trap_mu(x, a, b, c, d)
        v = (h * up) * mu if imp_prod else min(h, mu) * up
        if v > g:
            g = v
    return g


@_jit
def _exact_centroid(out_type, op, s0, K, lo, hi, imp_prod, work, o_act, o_lm, o_lk, o_c):
    """Exact centroid of max_k imp(act_k, mu_k) on [lo, hi]; see ``evaluate.exact_centroid``: g is piecewise
    linear with kinks among the MF corners, edge x activation-level crossings and edge x edge crossings, so
    two interior evaluations per piece integrate it exactly. Only MFs with act_k > 0 contribute (a zero
    activation gives a zero set). Tiny activations are scaled as in ``evaluate.exact_centroid``.
    Returns (value, empty)."""
    top = 0.0
    for k in range(K):
        top = max(top, work[o_act + k])
    up = C.ACTIVATION_SCALE if top < C.TINY_ACTIVATION else 1.0
    level = up if imp_prod else 1.0  # the activation levels' scale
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
        sc = h * up if imp_prod else 1.0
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
            z = (h * level - ke) / me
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
        g1 = _g_exact(x0 + 0.25 * L, s0, K, out_type, op, work, o_act, imp_prod, up)
        g3 = _g_exact(x0 + 0.75 * L, s0, K, out_type, op, work, o_act, imp_prod, up)
        mid = 0.5 * (g1 + g3)
        slope = (g3 - g1) / (0.5 * L)
        xm = x0 + 0.5 * L
        area += mid * L
        moment += L * (xm * mid + slope * L * L / 12.0)
    if not (area > 0.0):
        return 0.0, True
    return moment / area, False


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
