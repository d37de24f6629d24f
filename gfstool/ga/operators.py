"""Genetic operators: pure functions of arrays and a ``numpy.random.Generator``.

Conventions: costs are minimized and NaN counts as +inf; genomes are ``(N, G)`` float arrays (the population
is the first axis); ``lower``/``upper`` are ``(G,)`` bounds of the columns passed in. No operator mutates its
inputs, and every output lies inside the bounds (integer operators only recombine or draw integral values).
The engine applies the real operators to the real columns and the integer operators to the integer columns.
"""

from __future__ import annotations

import numpy as np


def _costs(costs: np.ndarray) -> np.ndarray:
    c = np.asarray(costs, dtype=float).reshape(-1)
    return np.where(np.isnan(c), np.inf, c)


# --------------------------------------------------------------------------------------------- selection
def tournament_select(
    rng: np.random.Generator,
    costs: np.ndarray,
    n: int,
    k: int = 3,
    exclude: np.ndarray | None = None,
) -> np.ndarray:
    """Indices (n,) of n tournament winners from costs (P,) (thesis 2.4.3).

    Each tournament draws k distinct individuals from the pool, keeps the cheapest (ties: the first drawn)
    and returns the losers to the pool. The winner does not go back: winners are distinct and distinct from
    ``exclude`` (e.g. the elites, which are parents already) as long as at least k candidates remain; after
    that, tournaments draw from the whole population, so repeats become possible. k is capped at P.
    """
    c = _costs(costs)
    P = c.size
    if P == 0:
        raise ValueError("tournament_select: empty population")
    k = max(1, min(int(k), P))
    available = np.ones(P, bool)
    if exclude is not None:
        available[np.asarray(exclude, dtype=np.int64)] = False
    out = np.empty(int(n), dtype=np.int64)
    for j in range(int(n)):
        pool = np.flatnonzero(available)
        if pool.size < k:
            pool = np.arange(P)
        drawn = rng.choice(pool, size=k, replace=False)
        win = drawn[np.argmin(c[drawn])]
        out[j] = win
        available[win] = False
    return out


def triangular_rank_weights(P: int) -> np.ndarray:
    """(P,) selection probabilities by rank (0 = best): linear (triangular) ``(P - r) / (P (P + 1) / 2)``."""
    w = np.arange(P, 0, -1, dtype=float)
    return w / w.sum()


def ranked_triangular_select(rng: np.random.Generator, costs: np.ndarray, n: int) -> np.ndarray:
    """Indices (n,) drawn with replacement from the ranked population (thesis 1.2.1, fig 1.7).

    Rank r (0 = cheapest; ties keep index order) is drawn with probability proportional to P - r: a
    triangular distribution over ranks peaked at the best, the worst still having probability 2/(P(P+1)).
    """
    c = _costs(costs)
    order = np.argsort(c, kind="stable")
    ranks = rng.choice(c.size, size=int(n), replace=True, p=triangular_rank_weights(c.size))
    return order[ranks].astype(np.int64)


# --------------------------------------------------------------------------------------------- crossover
def blx_interval(
    p1: np.ndarray, p2: np.ndarray, lower: np.ndarray, upper: np.ndarray, alpha: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (N, G): the interval BLX-alpha samples a child gene from.

    alpha=None, the thesis's adaptive form (2.4.3): ``[x_min - I a, x_max + I a]`` with
    ``I = (x_max - x_min) / (b - a_)`` and ``a = min(x_min - a_, b - x_max)`` for gene range ``[a_, b]``
    (I = 0 for a fixed gene). It never leaves the range, since I <= 1 and a is the distance to the nearer bound.
    alpha float (classic BLX-alpha): ``I = x_max - x_min``, interval ``[x_min - I alpha, x_max + I alpha]``
    clipped to ``[a_, b]``.
    """
    xmin, xmax = np.minimum(p1, p2), np.maximum(p1, p2)
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    if alpha is None:
        width = upper - lower
        I = np.divide(xmax - xmin, width, out=np.zeros(np.broadcast(xmax, width).shape), where=width > 0)
        a = np.maximum(np.minimum(xmin - lower, upper - xmax), 0.0)
        lo, hi = xmin - I * a, xmax + I * a
    else:
        I = xmax - xmin
        lo, hi = xmin - I * float(alpha), xmax + I * float(alpha)
    return np.clip(lo, lower, upper), np.clip(hi, lower, upper)


def blx_alpha(
    rng: np.random.Generator,
    p1: np.ndarray,
    p2: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    alpha: float | None = None,
) -> np.ndarray:
    """One child (N, G) per parent pair, each gene uniform on ``blx_interval(p1, p2, lower, upper, alpha)``."""
    lo, hi = blx_interval(np.asarray(p1, float), np.asarray(p2, float), lower, upper, alpha)
    u = rng.random(lo.shape)
    return np.clip(lo + u * (hi - lo), lo, hi)


def flat_crossover(rng: np.random.Generator, p1: np.ndarray, p2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Complementary children (c1, c2), each (N, G), eqs 1.1-1.2 with one lambda ~ U[0, 1) per gene.

    ``c1 = lam p_min + (1 - lam) p_max``, ``c2 = (1 - lam) p_min + lam p_max``, so c1 + c2 = p1 + p2
    (up to rounding) and both lie in [p_min, p_max].
    """
    p1 = np.asarray(p1, float)
    p2 = np.asarray(p2, float)
    pmin, pmax = np.minimum(p1, p2), np.maximum(p1, p2)
    lam = rng.random(pmin.shape)
    c1 = np.clip(lam * pmin + (1.0 - lam) * pmax, pmin, pmax)
    c2 = np.clip((1.0 - lam) * pmin + lam * pmax, pmin, pmax)
    return c1, c2


def n_point_crossover(
    rng: np.random.Generator, p1: np.ndarray, p2: np.ndarray, n_points: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """Children (c1, c2), each (N, G): cut each pair at n distinct points and swap alternate segments.

    Cut points lie between genes (positions 1..G-1), drawn per row; with fewer than n positions all are
    used. c1 starts with p1's genes, c2 with p2's; together they hold exactly the parents' genes.
    """
    p1 = np.asarray(p1, float)
    p2 = np.asarray(p2, float)
    N, G = p1.shape
    n = min(int(n_points), G - 1)
    if n <= 0 or N == 0:
        return p1.copy(), p2.copy()
    cuts = np.argsort(rng.random((N, G - 1)), axis=1)[:, :n] + 1
    marks = np.zeros((N, G), np.int64)
    np.put_along_axis(marks, cuts, 1, axis=1)
    swap = (np.cumsum(marks, axis=1) % 2).astype(bool)
    return np.where(swap, p2, p1), np.where(swap, p1, p2)


# --------------------------------------------------------------------------------------------- mutation
def _pick_genes(rng: np.random.Generator, N: int, G: int, n_genes: int) -> np.ndarray:
    """(N, G) bool mask with min(n_genes, G) distinct genes set per row."""
    m = min(int(n_genes), G)
    mask = np.zeros((N, G), bool)
    if m > 0 and N > 0:
        cols = np.argsort(rng.random((N, G)), axis=1)[:, :m]
        np.put_along_axis(mask, cols, True, axis=1)
    return mask


def non_uniform_delta(t: float, t_max: float, y: np.ndarray, lam: np.ndarray, b: float = 1.5) -> np.ndarray:
    """Michalewicz's step ``D(t, y) = y (1 - lam ** ((1 - t/t_max) ** b))`` in [0, y]; 0 once t >= t_max."""
    frac = 1.0 - min(max(float(t) / float(t_max), 0.0), 1.0) if t_max > 0 else 0.0
    return y * (1.0 - lam ** (frac**b))


def non_uniform_mutation(
    rng: np.random.Generator,
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    t: float,
    t_max: float,
    b: float = 1.5,
    n_genes: int = 2,
) -> np.ndarray:
    """Copy of x (N, G) with n_genes distinct genes per row mutated non-uniformly (thesis 2.4.4, erratum).

    For each chosen gene a fair coin tau picks the direction: ``x + D(t, upper - x)`` (tau = 0) or
    ``x - D(t, x - lower)`` (tau = 1), lam ~ U[0, 1) per gene; see ``non_uniform_delta``. At t = 0 the new
    value is uniform between x and the chosen bound; steps shrink to 0 as t reaches t_max.
    """
    x = np.asarray(x, float)
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    N, G = x.shape
    mask = _pick_genes(rng, N, G, n_genes)
    tau = rng.random((N, G)) < 0.5
    lam = rng.random((N, G))
    up = x + non_uniform_delta(t, t_max, upper - x, lam, b)
    down = x - non_uniform_delta(t, t_max, x - lower, lam, b)
    out = np.where(mask, np.where(tau, down, up), x)
    return np.clip(out, lower, upper)


def redraw_mutation(
    rng: np.random.Generator, x: np.ndarray, lower: np.ndarray, upper: np.ndarray, n_genes: int = 1
) -> np.ndarray:
    """Copy of x (N, G) of integer genes with n_genes distinct genes per row redrawn (thesis 1.2.1).

    A redrawn gene takes a value uniform on the *other* values of lower..upper, so a mutation always
    changes the gene (a gene with a single value is left as it is).
    """
    x = np.asarray(x, float)
    lo = np.asarray(lower, float)
    hi = np.asarray(upper, float)
    N, G = x.shape
    mask = _pick_genes(rng, N, G, n_genes)
    span = np.broadcast_to(hi - lo, (N, G))  # number of other values
    u = rng.random((N, G))
    offset = np.floor(u * span)  # 0 .. span-1
    cur = np.round(x) - lo
    new = lo + np.where(offset >= cur, offset + 1, offset)
    new = np.where(span > 0, new, x)
    return np.clip(np.where(mask, new, x), lo, hi)
