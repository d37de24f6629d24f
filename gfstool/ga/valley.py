"""Valley polish: a predictor-corrector pattern search for a cost whose minimum is the floor of a narrow,
V-shaped valley (a kink such as ``|L - x(t_end)|``), inside the gene bounds (``polish: {method: valley}``).

A compass search stalls on such a floor: every single-gene step leaves the floor and costs more than it
gains, so its step shrinks to nothing (docs/ga.md). Here every trial point is first moved back onto the
floor along the *stiff* gene, the one the cost is most sensitive to, and only then compared::

    probe      x +- probe * span along every gene (one batch of 2 G): the stiff gene s is the one with the
               largest cost change (a step that turns infeasible counts as the largest); the best probe
               point replaces x if it beats it
    correct    a 1-D search along s from x (``line_search``: bracket, then the kink of the V where the
               two secant lines meet, else bisection), so x starts on the floor
    predict    for each other gene k in turn and each sign: p = x +- step_k along k, with s moved by the
               coupling ds/dk learned from the last success on k
    correct    the 1-D search along s from p; the result replaces x if it beats it (``constraints.better``:
               Deb's rules or plain cost), and step_k doubles; both signs failing halve step_k

Every point is one evaluation (a batch of one; the probe is one batch). It stops when every step is below
``min_step`` of its gene's range or the budget is spent. The state is plain data (JSON-able), so a checkpoint
holds it; the search draws no random numbers.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gfstool.ga.constraints import better
from gfstool.ga.space import GeneSpace

#: first step of a correction, as a fraction of the probe step (the correction expands by 3x per step)
LINE_FIRST = 1e-2
#: a bracket narrower than this fraction of the stiff gene's range ends a correction
LINE_TOL = 1e-9


def start(x: np.ndarray, cost: float, key_violation: float, spec: Any, space: GeneSpace) -> dict[str, Any]:
    """State at ``x`` (G,) of known cost and key violation; ``spec`` is the ``PolishSpec``."""
    span = space.upper - space.lower
    return {"method": "valley", "x": [float(v) for v in x], "cost": float(cost), "violation": float(key_violation),
            "phase": "probe", "probe": float(spec.probe), "line_evals": int(spec.line_evals),
            "min_step": float(spec.min_step), "steps": [float(spec.step * s) for s in span],
            "ratio": [0.0] * int(x.size), "slope": [0.0] * int(x.size), "stiff": None, "shift": 0.0, "n0": 1,
            "k": 0, "sign": 1.0, "base": None, "pts": [],
            "first": 0.0, "trial": False, "done": False}


def _span(space: GeneSpace) -> np.ndarray:
    return space.upper - space.lower


def _point(state: dict[str, Any], t: float, space: GeneSpace) -> np.ndarray:
    p = np.asarray(state["base"], dtype=float).copy()
    s = state["stiff"]
    p[s] = min(max(p[s] + t, space.lower[s]), space.upper[s])
    return p


def candidates(state: dict[str, Any], space: GeneSpace) -> np.ndarray:
    """(n, G) points to evaluate next: the probe batch, or the one point of the current 1-D search; (0, G)
    once done."""
    G = space.size
    if state["done"]:
        return np.empty((0, G))
    if state["phase"] == "probe":
        x = np.asarray(state["x"], dtype=float)
        pts = []
        for g in np.flatnonzero(_span(space) > 0):
            for sign in (1.0, -1.0):
                p = x.copy()
                p[g] = min(max(p[g] + sign * state["probe"] * _span(space)[g], space.lower[g]), space.upper[g])
                pts.append(p)
        return np.asarray(pts).reshape(-1, G)
    t = next_t(state, space)
    assert t is not None  # update() never leaves a finished search pending (_settle)
    return _point(state, t, space)[None, :]


def update(state: dict[str, Any], X: np.ndarray, cost: np.ndarray, key_violation: np.ndarray,
           space: GeneSpace) -> dict[str, Any]:
    """The state after the batch ``X`` (n, G) of the last ``candidates`` scored ``cost`` / ``key_violation``."""
    new = {**state, "pts": [list(p) for p in state["pts"]], "steps": list(state["steps"]),
           "ratio": list(state["ratio"]), "slope": list(state["slope"])}
    if state["phase"] == "probe":
        _after_probe(new, X, cost, key_violation, space)
    elif X.shape[0]:
        s = new["stiff"]
        t = float(X[0, s] - new["base"][s])
        new["pts"].append([t, float(cost[0]), float(key_violation[0])])
    _settle(new, space)
    return new


def _settle(new: dict[str, Any], space: GeneSpace) -> None:
    """Finish 1-D searches that have no next point until one has (or the search is done)."""
    while not new["done"] and new["phase"] == "line" and next_t(new, space) is None:
        _finish_line(new, space)


def _after_probe(new: dict[str, Any], X: np.ndarray, cost: np.ndarray, kv: np.ndarray,
                 space: GeneSpace) -> None:
    free = np.flatnonzero(_span(space) > 0)
    c0, v0 = new["cost"], new["violation"]
    score = np.zeros(space.size)
    slope = np.zeros(space.size)  # |cost change| per gene unit on the sides that stayed feasible
    for j, g in enumerate(free):
        for i in (2 * j, 2 * j + 1):
            if i >= X.shape[0]:
                continue
            bad = kv[i] > v0 or not np.isfinite(cost[i])
            d = np.inf if bad else abs(float(cost[i]) - c0)
            score[g] = max(score[g], d)
            step = abs(float(X[i, g]) - new["x"][g])
            if not bad and step > 0:
                slope[g] = max(slope[g], d / step)
    best = None
    for i in range(X.shape[0]):
        ref = (c0, v0) if best is None else (float(cost[best]), float(kv[best]))
        if better(float(cost[i]), float(kv[i]), ref[0], ref[1]):
            best = i
    x_old = np.asarray(new["x"], dtype=float)
    if best is not None:
        new.update(x=[float(v) for v in X[best]], cost=float(cost[best]), violation=float(kv[best]))
    if free.size == 0 or X.shape[0] < 2 * free.size:  # nothing to move, or the budget cut the probe
        new["done"] = True
        return
    # the stiff gene: largest change; among infinite ones (steps that turn infeasible) the lowest index
    new["stiff"] = int(free[int(np.argmax(score[free]))])
    new["slope"] = [float(v) for v in slope]
    new["phase"] = "line"
    new["first"] = LINE_FIRST * new["probe"] * float(_span(space)[new["stiff"]])
    # the start correction begins with what the probe already knows on the stiff gene's line through x
    x = np.asarray(new["x"], dtype=float)
    sg = new["stiff"]
    rows = [(X[i], float(cost[i]), float(kv[i])) for i in range(X.shape[0])] + [(x_old, c0, v0)]
    pts = {0.0: [0.0, new["cost"], new["violation"]]}
    for row, c, v in rows:
        off = np.delete(row - x, sg)
        t = float(row[sg] - x[sg])
        if not off.any() and t not in pts:
            pts[t] = [t, c, v]
    _begin_line(new, new["x"], list(pts.values()), trial=False)
    new["n0"] = len(pts)


def _begin_line(new: dict[str, Any], base: list[float], pts: list[list[float]], trial: bool) -> None:
    new["base"] = [float(v) for v in base]
    new["pts"] = pts
    new["trial"] = trial


def _others(new: dict[str, Any], space: GeneSpace) -> list[int]:
    span = _span(space)
    return [g for g in range(space.size) if span[g] > 0 and g != new["stiff"]]


def _finish_line(new: dict[str, Any], space: GeneSpace) -> None:
    """Take the 1-D search's best point; accept it (start correction, or a trial that beats x) and move to
    the next trial."""
    t, c, v = _best(new["pts"])
    q = _point(new, t, space)
    if not new["trial"]:
        if better(c, v, new["cost"], new["violation"]) or t == 0.0:
            new.update(x=[float(u) for u in q], cost=c, violation=v)
        if t != 0.0:
            new["first"] = float(np.copysign(abs(new["first"]), t))
    else:
        k = new["k"]
        x = np.asarray(new["x"], dtype=float)
        if better(c, v, new["cost"], new["violation"]):
            dk = q[k] - x[k]
            if dk != 0.0:
                new["ratio"][k] = float((q[new["stiff"]] - x[new["stiff"]]) / dk)
            if t != 0.0:
                new["first"] = float(np.copysign(abs(new["first"]), t))
            new.update(x=[float(u) for u in q], cost=c, violation=v)
            new["steps"][k] *= 2.0
            _advance(new, space, next_gene=True)
        elif new["sign"] > 0:
            new["sign"] = -1.0
            _advance(new, space, next_gene=False)
        else:
            new["steps"][k] *= 0.5
            _advance(new, space, next_gene=True)
        return
    _advance(new, space, next_gene=False, first=True)


def _advance(new: dict[str, Any], space: GeneSpace, next_gene: bool, first: bool = False) -> None:
    """Set up the next trial point (predictor) and its correction, skipping trials a bound makes empty;
    done when every other gene's step is below ``min_step``."""
    others = _others(new, space)
    span = _span(space)
    if not others:
        new["done"] = True
        return
    if first:
        new["k"], new["sign"] = others[0], 1.0
    elif next_gene:
        new["k"], new["sign"] = _next_gene(new["k"], others), 1.0
    x = np.asarray(new["x"], dtype=float)
    s = new["stiff"]
    for _ in range(2 * len(others) + 1):
        if all(new["steps"][g] < new["min_step"] * span[g] for g in others):
            new["done"] = True
            return
        k = new["k"]
        if new["steps"][k] >= new["min_step"] * span[k]:
            p = x.copy()
            p[k] = min(max(x[k] + new["sign"] * new["steps"][k], space.lower[k]), space.upper[k])
            if p[k] != x[k]:
                p[s] = min(max(x[s] + new["ratio"][k] * (p[k] - x[k]), space.lower[s]), space.upper[s])
                _begin_line(new, list(p), [], trial=True)
                new["shift"] = _expected_shift(new, k, abs(p[k] - x[k]), span)
                return
        if new["sign"] > 0 and new["steps"][k] >= new["min_step"] * span[k]:
            new["sign"] = -1.0
        else:
            if new["sign"] < 0 and new["steps"][k] >= new["min_step"] * span[k]:
                new["steps"][k] *= 0.5  # both signs blocked by the bounds
            new["k"], new["sign"] = _next_gene(k, others), 1.0
    new["done"] = True


def _expected_shift(new: dict[str, Any], k: int, dk: float, span: np.ndarray) -> float:
    """First step of a trial's correction: with no coupling learned for gene k yet, the shift of the stiff
    gene that undoes a move dk at the probe's slopes (|dk| slope_k / slope_s); else the small first step."""
    s = new["stiff"]
    small = LINE_FIRST * new["probe"] * float(span[s])
    sk, ss = new["slope"][k], new["slope"][s]
    if new["ratio"][k] != 0.0 or not (ss > 0 and np.isfinite(ss)):
        return small
    return float(max(small, min(dk * sk / ss, 0.5 * float(span[s]))))


def _next_gene(k: int, others: list[int]) -> int:
    later = [g for g in others if g > k]
    return later[0] if later else others[0]


def _best(pts: list[list[float]]) -> tuple[float, float, float]:
    b = pts[0]
    for p in pts[1:]:
        if better(p[1], p[2], b[1], b[2]):
            b = p
    return float(b[0]), float(b[1]), float(b[2])


def next_t(state: dict[str, Any], space: GeneSpace) -> float | None:
    """The next offset along the stiff gene of the current 1-D search, or None when it is finished.

    Points are [t, cost, key violation]. With none, the trial point itself (t = 0); then the first step
    (signed as the last useful correction); while the best point is at an end, a step 3x as far beyond it
    (or the mirror image of the first step when the best is t = 0), clipped to the bounds; once bracketed
    (a < m < b, m best), where the two lines of a V meet (``v_kink``), else a bisection (``_halve``);
    finished after ``line_evals`` points (twice that for the start correction), at a bound, or when the
    bracket is narrower than ``LINE_TOL`` of the range."""
    pts = sorted(state["pts"], key=lambda p: p[0])
    s = state["stiff"]
    span = float(_span(space)[s])
    base = float(state["base"][s])
    tlo, thi = float(space.lower[s]) - base, float(space.upper[s]) - base
    if not pts:
        return 0.0
    if len(pts) - (0 if state["trial"] else state["n0"]) >= state["line_evals"] * (1 if state["trial"] else 2):
        return None
    ts = [p[0] for p in pts]
    bt, _, _ = _best(pts)
    i = ts.index(bt)
    if len(pts) == 1:
        first = float(np.copysign(state.get("shift") or abs(state["first"]), state["first"])) if state["trial"] \
            else state["first"]
        for t in (first, -first):
            t = float(np.clip(t, tlo, thi))
            if t not in ts:
                return t
        return None
    if i == 0 or i == len(pts) - 1:
        nb = ts[1] if i == 0 else ts[-2]
        t = -nb if bt == 0.0 and -nb not in ts else bt + 3.0 * (bt - nb)
        t = float(np.clip(t, tlo, thi))
        return None if t in ts else t
    a, m, b = pts[i - 1], pts[i], pts[i + 1]
    if b[0] - a[0] <= LINE_TOL * span:
        return None
    outer_l = pts[i - 2] if i >= 2 else None
    outer_r = pts[i + 2] if i + 2 < len(pts) else None
    t = v_kink(a, m, b, outer_l, outer_r)
    if t is None or min(abs(t - a[0]), abs(t - m[0]), abs(t - b[0])) < 1e-3 * (b[0] - a[0]):
        t = _halve(a, m, b)
    return None if t in ts else float(t)


def _halve(a: list[float], m: list[float], b: list[float]) -> float:
    """The middle of one half of the bracket: the half towards an infeasible neighbour when the cost falls
    towards it from the other side (the floor or the constraint's edge is there), else the larger half."""
    feas_a, feas_b = a[2] == 0 and np.isfinite(a[1]), b[2] == 0 and np.isfinite(b[1])
    if feas_a and not feas_b and a[1] > m[1]:
        return 0.5 * (m[0] + b[0])
    if feas_b and not feas_a and b[1] > m[1]:
        return 0.5 * (a[0] + m[0])
    return 0.5 * (m[0] + b[0]) if b[0] - m[0] >= m[0] - a[0] else 0.5 * (a[0] + m[0])


def v_kink(a: list[float], m: list[float], b: list[float], outer_l: list[float] | None = None,
           outer_r: list[float] | None = None) -> float | None:
    """Where the two lines of a V through the bracket a < m < b ([t, cost, key violation], m lowest) meet,
    or None. The kink is right of m (a and m on the left line) or left of it (m and b on the right line);
    a line through one point has the slope of its outer pair when both points are feasible, else the mirror
    slope of the other line. Of the hypotheses that give a kink inside their interval, the V (the max of its
    lines) that passes closest to the known points wins. Infeasible points are on no line."""
    def ok(p):
        return p is not None and p[2] == 0 and bool(np.isfinite(p[1]))

    def line(p, q):
        return (p[0], p[1], (q[1] - p[1]) / (q[0] - p[0])) if ok(p) and ok(q) else None

    def through(p, slope):
        return (p[0], p[1], slope) if ok(p) else None

    if not ok(m):
        return None
    L1, L0, R1, R0 = line(a, m), line(outer_l, a), line(m, b), line(b, outer_r)
    hyps = []  # (left line, right line, interval)
    if L1 is not None:  # kink in (m, b)
        right = R0 or through(b, -L1[2])
        hyps.append((L1, right, (m[0], b[0])))
    elif R0 is not None:  # a infeasible: the right line through b and its outer point, the left through m
        hyps.append((through(m, -R0[2]), R0, (m[0], b[0])))
    if R1 is not None:  # kink in (a, m)
        left = L0 or through(a, -R1[2])
        hyps.append((left, R1, (a[0], m[0])))
    elif L0 is not None:  # b infeasible: the left line through a and its outer point, the right through m
        hyps.append((L0, through(m, -L0[2]), (a[0], m[0])))
    known = [p for p in (outer_l, a, m, b, outer_r) if ok(p)]
    fits = []
    for left, right, (lo, hi) in hyps:
        if left is None or right is None or not (left[2] < 0 < right[2]):
            continue
        (t1, c1, s1), (t2, c2, s2) = left, right
        t = (c2 - c1 + s1 * t1 - s2 * t2) / (s1 - s2)
        if lo < t < hi:
            miss = sum(abs(max(c1 + s1 * (p[0] - t1), c2 + s2 * (p[0] - t2)) - p[1]) for p in known)
            fits.append((miss, float(t)))
    return min(fits)[1] if fits else None
