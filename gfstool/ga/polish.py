"""Local polish: a deterministic pattern search (compass poll plus a Hooke-Jeeves pattern move) around the
best individual, inside the gene bounds, for the last part of a run's evaluation budget.

One iteration evaluates, as one batch, the points ``x +- step * (upper - lower)`` along every gene that can
move (integer genes move by at least 1 and are rounded) and, after a success, the pattern point
``x + (x - x_previous)``. The best of them replaces ``x`` if it beats it (``constraints.better``: feasibility
rules or plain cost); otherwise the step halves. It stops when the step falls below ``min_step`` or the budget
is spent. The state is plain data (JSON-able), so a checkpoint can hold it.

``begin`` / ``batch`` / ``tell`` are what the optimizers call: they dispatch on ``PolishSpec.method``
(``pattern``, here; ``valley``, the predictor-corrector search of ``gfstool.ga.valley``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gfstool.ga import valley
from gfstool.ga.constraints import better
from gfstool.ga.space import GeneSpace


def begin(x: np.ndarray, cost: float, key_violation: float, spec: Any, space: GeneSpace) -> dict[str, Any]:
    """The polish state of ``spec.method`` (a ``PolishSpec``) at ``x`` (G,) of known cost and key violation."""
    if spec.method == "valley":
        return valley.start(x, cost, key_violation, spec, space)
    return start(x, cost, key_violation, spec.step)


def batch(state: dict[str, Any], space: GeneSpace, spec: Any) -> np.ndarray:
    """(n, G) points of the next polish batch, (0, G) when the polish is over. The pattern search halves
    its step (in ``state``) while no poll point can move, and is over below ``spec.min_step``."""
    if state.get("method") == "valley":
        return valley.candidates(state, space)
    X = np.empty((0, space.size))
    if state["step"] >= spec.min_step:
        X = candidates(state, space)
        while X.shape[0] == 0 and state["step"] >= spec.min_step:
            state["step"] /= 2.0
            X = candidates(state, space)
    return X


def tell(state: dict[str, Any], X: np.ndarray, cost: np.ndarray, key_violation: np.ndarray,
         space: GeneSpace) -> dict[str, Any]:
    """The state after the batch ``X`` (n, G) (the first n rows of the last ``batch``) scored ``cost`` /
    ``key_violation`` (n,)."""
    if state.get("method") == "valley":
        return valley.update(state, X, cost, key_violation, space)
    return update(state, X, cost, key_violation)


def start(x: np.ndarray, cost: float, key_violation: float, step: float) -> dict[str, Any]:
    """Polish state at ``x`` (G,) of known cost and key violation, first step ``step`` (fraction of the span)."""
    return {"x": [float(v) for v in x], "cost": float(cost), "violation": float(key_violation),
            "step": float(step), "move": None}


def candidates(state: dict[str, Any], space: GeneSpace) -> np.ndarray:
    """(n, G) poll points of this iteration (pattern point first when there is one); duplicates of x and of
    each other removed, so n may be 0 (every gene at a bound with a step too small to move)."""
    x = np.asarray(state["x"], dtype=float)
    lo, hi = space.lower, space.upper
    span = hi - lo
    pts = []
    if state["move"] is not None:
        pts.append(x + np.asarray(state["move"], dtype=float))
    for g in np.flatnonzero(span > 0):
        d = state["step"] * span[g]
        if space.integer[g]:
            d = max(1.0, float(np.round(d)))
        for sign in (1.0, -1.0):
            p = x.copy()
            p[g] += sign * d
            pts.append(p)
    if not pts:
        return np.empty((0, x.size))
    P = np.clip(np.asarray(pts), lo, hi)
    P[:, space.integer] = np.round(P[:, space.integer])
    keep, seen = [], {tuple(x)}
    for row in P:
        t = tuple(row)
        if t not in seen:
            seen.add(t)
            keep.append(row)
    return np.asarray(keep).reshape(-1, x.size)


def update(state: dict[str, Any], X: np.ndarray, cost: np.ndarray, key_violation: np.ndarray) -> dict[str, Any]:
    """The state after the batch ``X`` (n, G) scored ``cost`` / ``key_violation`` (n,): move to the best point
    if it beats x (and remember the move for the pattern point), else halve the step."""
    new = dict(state)
    best = None
    for i in range(X.shape[0]):
        ref = (new["cost"], new["violation"]) if best is None else (cost[best], key_violation[best])
        if better(float(cost[i]), float(key_violation[i]), float(ref[0]), float(ref[1])):
            best = i
    if best is None:
        new["step"] = state["step"] / 2.0
        new["move"] = None
        return new
    x_old = np.asarray(state["x"], dtype=float)
    new.update(x=[float(v) for v in X[best]], cost=float(cost[best]), violation=float(key_violation[best]),
               move=[float(v) for v in X[best] - x_old])
    return new
