"""Build the equivalent scikit-fuzzy and pyfuzzylite engines of a FisSpec (tests and bench/bench_fis.py).

Conventions that differ and how the builders bridge them:
- scikit-fuzzy: universes are grids (``n_universe`` points over each range). Input memberships are linearly
  interpolated on the input grid (exact for tri/trap corners on the grid); the output set is the piecewise-
  linear interpolant on the output grid, upsampled at the cut levels, and its centroid is integrated exactly.
  Implication is always min and terms are combined with max (a consequent's ``accumulation_method`` only
  combines rules of the same term), so only min/max Mamdani FISs are expressible. Weights: ``term % w``.
  When nothing fires it raises; callers skip such points.
- pyfuzzylite: MFs are exact; integral defuzzifiers sample ``resolution`` midpoints of the range. Weighted
  defuzzifiers first group the rules of one term with the output's aggregation operator, so a Sugeno FIS
  is built with ``UnboundedSum`` aggregation to get MATLAB's (and gfstool's) per-rule sum.
"""

from __future__ import annotations

import math
from functools import reduce
from typing import Any

import numpy as np

from gfstool.spec.fis import FisSpec, RuleGrid


def rules_of(spec: FisSpec) -> list[tuple[dict[str, tuple[str, bool]], str, float, dict[str, str]]]:
    """(antecedent {input: (term, negated)}, connective, weight, consequents {output: term}); grid expanded,
    'any' dropped, rules without a consequent dropped."""
    out = []
    if isinstance(spec.rules, RuleGrid):
        grid = spec.rules.grid if isinstance(spec.rules.grid, dict) else {spec.outputs[0].name: spec.rules.grid}
        sizes = [len(v.terms) for v in spec.inputs]
        for cell, idx in enumerate(np.ndindex(*sizes)):
            cons = {}
            for o in spec.outputs:
                c = grid[o.name][cell]
                k = -1 if (isinstance(c, str) and c.lower() == "none") else (o.labels.index(c) if isinstance(c, str) else c)
                if k >= 0:
                    cons[o.name] = o.terms[k].name
            if cons:
                out.append(({v.name: (v.terms[i].name, False) for v, i in zip(spec.inputs, idx)}, "and", 1.0, cons))
        return out
    for r in spec.rules:
        ante = {}
        for var, term in r.if_.items():
            t = term.strip()
            if t.lower() == "any":
                continue
            neg = t.lower().startswith("not ")
            ante[var] = (t[4:].strip() if neg else t, neg)
        out.append((ante, r.connective, r.weight, dict(r.then)))
    return out


# ---------------------------------------------------------------- pyfuzzylite
def _fl_term(fl, t, engine) -> Any:
    p = t.params
    if t.type == "tri":
        return fl.Triangle(t.name, *p)
    if t.type == "trap":
        return fl.Trapezoid(t.name, *p)
    if t.type == "gauss":
        return fl.Gaussian(t.name, p[1], p[0])
    if t.type == "gbell":
        return fl.Bell(t.name, p[2], p[0], p[1])
    if t.type == "sigmoid":
        return fl.Sigmoid(t.name, p[1], p[0])
    if t.type == "constant":
        return fl.Constant(t.name, p[0])
    if t.type == "linear":
        return fl.Linear(t.name, list(p), engine)
    raise ValueError(t.type)


def to_fuzzylite(spec: FisSpec, resolution: int = 2000):
    """A pyfuzzylite Engine equivalent to ``spec`` (integral defuzzifiers sample ``resolution`` midpoints)."""
    import fuzzylite as fl

    eng = fl.Engine(name=spec.name)
    sugeno = spec.type == "sugeno"
    for v in spec.inputs:
        iv = fl.InputVariable(name=v.name, minimum=v.range[0], maximum=v.range[1], lock_range=spec.clip_inputs)
        iv.terms = [_fl_term(fl, t, eng) for t in v.terms]
        eng.input_variables.append(iv)
    agg = {"max": fl.Maximum, "sum": fl.UnboundedSum, "probor": fl.AlgebraicSum}[spec.aggregation]
    for v in spec.outputs:
        d = spec.defuzzification
        defuzz = {"centroid": lambda: fl.Centroid(resolution), "bisector": lambda: fl.Bisector(resolution),
                  "mom": lambda: fl.MeanOfMaximum(resolution), "som": lambda: fl.SmallestOfMaximum(resolution),
                  "lom": lambda: fl.LargestOfMaximum(resolution), "wtaver": lambda: fl.WeightedAverage(),
                  "wtsum": lambda: fl.WeightedSum()}[d]()
        ov = fl.OutputVariable(name=v.name, minimum=v.range[0], maximum=v.range[1], lock_range=False,
                               aggregation=fl.UnboundedSum() if sugeno else agg(), defuzzifier=defuzz,
                               default_value=v.default_value)
        ov.terms = [_fl_term(fl, t, eng) for t in v.terms]
        eng.output_variables.append(ov)
    rb = fl.RuleBlock(name="rules",
                      conjunction=fl.Minimum() if spec.and_ == "min" else fl.AlgebraicProduct(),
                      disjunction=fl.Maximum() if spec.or_ == "max" else fl.AlgebraicSum(),
                      implication=fl.Minimum() if spec.implication == "min" else fl.AlgebraicProduct(),
                      activation=fl.General())
    for ante, conn, w, cons in rules_of(spec):
        lhs = f" {conn} ".join(f"{var} is {'not ' if neg else ''}{t}" for var, (t, neg) in ante.items())
        rhs = " and ".join(f"{var} is {t}" for var, t in cons.items())
        rb.rules.append(fl.Rule.create(f"if {lhs} then {rhs} with {w!r}", eng))
    eng.rule_blocks.append(rb)
    return eng


def fuzzylite_eval(engine, spec: FisSpec, x: np.ndarray) -> np.ndarray:
    """x (B, n_in) -> (B, n_out), one vectorized ``process`` call."""
    for i, v in enumerate(spec.inputs):
        engine.input_variable(v.name).value = np.asarray(x[:, i], dtype=float)
    engine.process()
    # an output that no rule concludes keeps a scalar value (its default): broadcast it
    return np.column_stack([np.broadcast_to(np.atleast_1d(engine.output_variable(v.name).value), (x.shape[0],))
                            for v in spec.outputs])


# ---------------------------------------------------------------- scikit-fuzzy
def skfuzzy_supports(spec: FisSpec) -> bool:
    return (spec.type == "mamdani" and spec.implication == "min" and spec.aggregation == "max"
            and spec.defuzzification in ("centroid", "bisector", "mom", "som", "lom"))


def _sk_mf(fuzz, t, u: np.ndarray) -> np.ndarray:
    p = t.params
    if t.type == "tri":
        return fuzz.trimf(u, p)
    if t.type == "trap":
        return fuzz.trapmf(u, p)
    if t.type == "gauss":
        return fuzz.gaussmf(u, p[1], p[0])
    if t.type == "gbell":
        return fuzz.gbellmf(u, p[0], p[1], p[2])
    if t.type == "sigmoid":
        return fuzz.sigmf(u, p[1], p[0])
    raise ValueError(t.type)


def to_skfuzzy(spec: FisSpec, n_universe: int = 2001, n_input_universe: int | None = None):
    """A scikit-fuzzy ``ControlSystem`` equivalent to ``spec`` (see the module notes): output universes of
    ``n_universe`` points, input universes of ``n_input_universe`` (default the same). Input memberships are
    interpolated on the input grid, so MF corners off that grid (or MFs narrower than a few steps) are
    misread: give a grid that contains the corners."""
    if not skfuzzy_supports(spec):
        raise ValueError("scikit-fuzzy has min implication and max aggregation only (Mamdani)")
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    ants, cons = {}, {}
    for v in spec.inputs:
        u = np.linspace(v.range[0], v.range[1], n_input_universe or n_universe)
        a = ctrl.Antecedent(u, v.name)
        for t in v.terms:
            a[t.name] = _sk_mf(fuzz, t, u)
        ants[v.name] = a
    for v in spec.outputs:
        u = np.linspace(v.range[0], v.range[1], n_universe)
        c = ctrl.Consequent(u, v.name, defuzzify_method=spec.defuzzification)
        for t in v.terms:
            c[t.name] = _sk_mf(fuzz, t, u)
        cons[v.name] = c
    and_f = np.fmin if spec.and_ == "min" else np.multiply
    or_f = np.fmax if spec.or_ == "max" else (lambda a, b: a + b - a * b)
    rules = []
    for ante, conn, w, then in rules_of(spec):
        terms = [(~ants[var][t]) if neg else ants[var][t] for var, (t, neg) in ante.items()]
        expr = reduce((lambda p, q: p & q) if conn == "and" else (lambda p, q: p | q), terms)
        rules.append(ctrl.Rule(expr, [cons[var][t] % w for var, t in then.items()], and_func=and_f, or_func=or_f))
    return ctrl.ControlSystem(rules)


def skfuzzy_eval(system, spec: FisSpec, x: np.ndarray) -> np.ndarray:
    """x (B, n_in) -> (B, n_out) one point at a time; NaN where scikit-fuzzy cannot defuzzify (nothing fired)
    or where an output has no rule at all."""
    from skfuzzy import control as ctrl

    out = np.full((x.shape[0], len(spec.outputs)), math.nan)
    used = {a.label for a in system.antecedents}  # an input no rule mentions is unknown to the system
    if not used:
        return out
    sim = ctrl.ControlSystemSimulation(system, clip_to_bounds=True, cache=False)
    for b in range(x.shape[0]):
        for i, v in enumerate(spec.inputs):
            if v.name in used:
                sim.input[v.name] = float(x[b, i])
        try:
            sim.compute()
        except (ValueError, AssertionError, KeyError):
            continue
        for o, v in enumerate(spec.outputs):
            if v.name in sim.output:
                out[b, o] = sim.output[v.name]
    return out


# ---------------------------------------------------------------- gfstool's grid rule vs pyfuzzylite's midpoints
# Both tools defuzzify the same aggregated set g(y) on [lo, hi] with h = (hi - lo) / n:
#   gfstool: the n + 1 nodes y_j = lo + j h, every node with full weight (MATLAB's sum(y g) / sum(g));
#   pyfuzzylite: the n midpoints m_k = lo + (k + 1/2) h (``Op.midpoints``; Centroid: sum(m g) / sum(g),
#   Bisector: the mean of the midpoints whose normalised running sum is closest to 1/2).
# With a_j = g(y_j), b_k = g(m_k), abar_k = (a_k + a_k+1) / 2 and d_k = abar_k - b_k, exactly:
#   sum_j a_j = sum_k abar_k + (a_0 + a_n) / 2,
#   sum_j y_j a_j = sum_k m_k abar_k + (h / 4)(a_n - a_0) + (lo a_0 + hi a_n) / 2,
# so, with T = pyfuzzylite's centroid (sum_k (m_k - T) b_k = 0):
#   ours - T = [sum_k (m_k - T) d_k + (h / 4)(a_n - a_0) + a_0 (lo - T) / 2 + a_n (hi - T) / 2] / sum_j a_j.
# a_k, a_k+1 and b_k all lie between the infimum and supremum of g on cell k, so |d_k| <= osc_k, which
# ``cell_envelope`` bounds from the MFs' shapes (each MF is unimodal or monotone: its extremes on a cell are
# at the cell's ends or at its peak; implication and aggregation are monotone). That holds for any set,
# narrow terms and vertical edges included (a term such as tri(-0.003, 0, 0) on [0, 0.3] is one node of
# height 1 that no midpoint sees: osc = 1 on the first cell, and the bound grows accordingly).


def midpoints(lo: float, hi: float, n: int) -> np.ndarray:
    """pyfuzzylite's ``Op.midpoints(lo, hi, n)`` (same arithmetic)."""
    return lo + (np.arange(n) + 0.5) * ((hi - lo) / n)


def _peak(kind: int, p: np.ndarray) -> tuple[float, float] | None:
    """The interval where an MF reaches 1 (None: monotone, e.g. a sigmoid)."""
    from gfstool.fis.membership import GAUSS, GBELL, TRAP, TRI

    return {TRI: (p[1], p[1]), TRAP: (p[1], p[2]), GAUSS: (p[1], p[1]), GBELL: (p[2], p[2])}.get(kind)


def aggregated_set(c, x: np.ndarray, o: int, y: np.ndarray) -> np.ndarray:
    """gfstool's aggregated set of output ``o`` at points ``y (N,)`` for inputs ``x (B, n_in)``: (B, N)."""
    return _aggregate(c, x, o, [lambda m, q: membership(int(c.out_type[m]), q, y)])[0]


def cell_envelope(c, x: np.ndarray, o: int, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (B, N - 1) of gfstool's aggregated set of output ``o`` on each cell
    [y_k, y_k+1] of the nodes ``y (N,)``."""
    u, v = y[:-1], y[1:]

    def lower(m, q):
        t = int(c.out_type[m])
        return np.minimum(membership(t, q, u), membership(t, q, v))

    def upper(m, q):
        t = int(c.out_type[m])
        top = np.maximum(membership(t, q, u), membership(t, q, v))
        peak = _peak(t, q)
        return top if peak is None else np.where((u <= peak[1]) & (v >= peak[0]), 1.0, top)

    return tuple(_aggregate(c, x, o, [lower, upper]))


def _aggregate(c, x, o, mfs) -> list[np.ndarray]:
    from gfstool.fis.evaluate import _aggregate_grid, _onehot, firing

    p = c.params(1)
    w = firing(c, p.in_params, np.asarray(x, float)[None])
    s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
    onehot = _onehot(p.cons[:, :, o], s1 - s0)
    return [_aggregate_grid(c, w, np.stack([f(m, p.out_params[0, m]) for m in range(s0, s1)])[None], onehot)[0]
            for f in mfs]


def membership(kind: int, p: np.ndarray, y: np.ndarray) -> np.ndarray:
    from gfstool.fis.membership import membership as mu

    return mu(kind, p, y)


#: float rounding of two sums of ~2000 products of the same set (relative to the range's magnitude)
ROUNDING = 1e-9


def centroid_gap_bound(a: np.ndarray, g_lo: np.ndarray, g_hi: np.ndarray, lo: float, hi: float,
                       theirs: np.ndarray, rule: str = "midpoint") -> np.ndarray:
    """Bound (B,) on |gfstool's node centroid - the peer's centroid ``theirs``|; ``a (B, n + 1)`` our node
    samples, ``g_lo, g_hi (B, n)`` the cell envelope.

    ``rule="midpoint"``: pyfuzzylite, from the identity above. ``rule="linear"``: scikit-fuzzy, the exact
    centroid C of a piecewise-linear set through our nodes (plus points it adds inside cells, at cut levels,
    all within the cell envelope). Its per-cell integrals give sum_j (y_j - C) a_j = (h / 6)(a_n - a_0) +
    a_0 (lo - C) / 2 + a_n (hi - C) / 2 - R / h with |R| <= sum_k h (|m_k - C| + h / 2) osc_k."""
    n = a.shape[1] - 1
    h = (hi - lo) / n
    m = midpoints(lo, hi, n)
    T = theirs[:, None]
    dist = np.abs(m - T) if rule == "midpoint" else np.abs(m - T) + h / 2
    end = (h / 4 if rule == "midpoint" else h / 6) * (a[:, -1] - a[:, 0]) \
        + a[:, 0] * (lo - theirs) / 2 + a[:, -1] * (hi - theirs) / 2
    area = a.sum(-1)
    gap = ((dist * (g_hi - g_lo)).sum(-1) + np.abs(end)) / np.where(area > 0, area, 1.0)
    return np.where(area > 0, gap, hi - lo) + ROUNDING * max(abs(lo), abs(hi), hi - lo)


def bisector_gap_bound(a: np.ndarray, g_lo: np.ndarray, g_hi: np.ndarray, lo: float, hi: float,
                       shift: float = 0.5) -> np.ndarray:
    """Bound (B,) on |gfstool's bisector (first node where the running sum reaches half) - pyfuzzylite's|.

    With D = sum_j a_j, A_J = sum_{j<=J} a_j, B_K = sum_{k<=K} b_k (total D'): A_J - B_J-1 =
    sum_{k<J} d_k + (a_0 + a_J) / 2 and D - D' = sum_k d_k + (a_0 + a_n) / 2, both within
    Delta = sum_k osc_k + a_0 / 2 + max a / 2, so the normalised running sums differ by at most
    eps = 2 Delta / D. pyfuzzylite's closest-to-half value is within max b / D' <= max g_hi / (D - Delta) of
    1/2, ours within max a / D. Both bisectors therefore lie among the nodes J where our normalised running
    sum is within r = max(eps + max g_hi / (D - Delta), max a / D) of 1/2 (theirs shifted by h / 2): the
    bound is the width of that run of nodes plus h / 2. A flat running sum at 1/2 (two lumps of equal area
    with a gap between, where any point of the gap is a bisector) makes it as wide as the gap.
    scikit-fuzzy's exact bisector b of its piecewise-linear set (within the envelope, so its running integral
    at each node is within the same Delta of ours) lies in a cell one of whose ends is such a node:
    ``shift=1`` (h instead of h / 2)."""
    n = a.shape[1] - 1
    h = (hi - lo) / n
    area = a.sum(-1)
    delta = (g_hi - g_lo).sum(-1) + a[:, 0] / 2 + a.max(-1) / 2
    ok = area > delta
    safe = np.where(ok, area, 1.0)
    r = np.maximum(2 * delta / safe + g_hi.max(-1) / np.where(ok, area - delta, 1.0), a.max(-1) / safe)
    F = np.cumsum(a, axis=-1) / safe[:, None]
    near = np.abs(F - 0.5) <= r[:, None]
    first = np.argmax(near, axis=-1)
    last = n - np.argmax(near[:, ::-1], axis=-1)
    return np.where(ok, (last - first) * h + shift * h, hi - lo) + ROUNDING * max(abs(lo), abs(hi), hi - lo)


def fuzzylite_rule_on_our_set(c, x: np.ndarray, o: int, n: int, bisector: bool) -> tuple[np.ndarray, np.ndarray]:
    """pyfuzzylite's own rule applied to gfstool's aggregated set at pyfuzzylite's midpoints: (lo, hi) (B,)
    between which pyfuzzylite's value must lie, to float rounding (NaN where the set misses every midpoint).
    Centroid: one value. Bisector: the midpoints whose normalised running sum is within rounding of the
    closest to 1/2 (pyfuzzylite averages its exact ties, which rounding may split differently)."""
    lo, hi = c.out_range[o]
    m = midpoints(lo, hi, n)
    g = aggregated_set(c, x, o, m)
    area = g.sum(-1)
    safe = np.where(area > 0, area, 1.0)
    if not bisector:
        val = np.where(area > 0, (g * m).sum(-1) / safe, np.nan)
        return val, val
    dist = np.abs(np.cumsum(g, axis=-1) / safe[:, None] - 0.5)
    ties = dist <= dist.min(axis=-1, keepdims=True) + ROUNDING
    first = m[np.argmax(ties, axis=-1)]
    last = m[n - 1 - np.argmax(ties[:, ::-1], axis=-1)]
    return np.where(area > 0, first, np.nan), np.where(area > 0, last, np.nan)


def midpoint_error_bound(g_lo: np.ndarray, g_hi: np.ndarray, lo: float, hi: float, theirs: np.ndarray) -> np.ndarray:
    """Bound (B,) on |exact centroid C - pyfuzzylite's midpoint centroid T| (gfstool's ``exact_centroid``);
    the same bound holds for scikit-fuzzy's exact centroid T of a set within the envelope (then
    sum_k int_cell (y - T)(g - ghat) with |g - ghat| <= osc_k):
    int (y - T) g dy = sum_k int_cell (y - T)(g(y) - b_k) dy (sum_k h (m_k - T) b_k = 0 and the cell's
    int (y - m_k) dy = 0), and |g - b_k| <= osc_k, so |C - T| <= sum_k h (|m_k - T| + h / 2) osc_k / int g with
    int g >= h sum_k g_lo,k. ``g_lo, g_hi (B, n)`` on the n cells of pyfuzzylite's midpoints."""
    n = g_lo.shape[1]
    h = (hi - lo) / n
    m = midpoints(lo, hi, n)
    area = h * g_lo.sum(-1)
    num = (h * (np.abs(m - theirs[:, None]) + h / 2) * (g_hi - g_lo)).sum(-1)
    gap = num / np.where(area > 0, area, 1.0)
    return np.where(area > 0, gap, hi - lo) + ROUNDING * max(abs(lo), abs(hi), hi - lo)


def to_fuzzylite_hedged(spec: FisSpec, resolution: int = 2000):
    """``to_fuzzylite`` for explicit rules with hedges: each rule's antecedent text as the spec writes it (the
    spec's clause values are fuzzylite's ``[hedge]* term``), one pyfuzzylite rule per conclusion, so that
    fuzzylite's carry-over of a conclusion's hedged degree to the next conclusion never applies. Returns
    (engine, index of the gfstool rule behind each pyfuzzylite rule)."""
    import fuzzylite as fl

    eng = to_fuzzylite(spec, resolution)
    rb = eng.rule_blocks[0]
    rb.rules = []
    source = []
    for r, rule in enumerate(spec.rules):
        lhs = f" {rule.connective} ".join(f"{v} is {t}" for v, t in rule.if_.items() if t.strip().lower() != "any")
        for v, t in rule.then.items():
            rb.rules.append(fl.Rule.create(f"if {lhs} then {v} is {t} with {rule.weight!r}", eng))
            source.append(r)
    return eng, source
