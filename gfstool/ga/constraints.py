"""Constraint handling: how a cost (P,) and a total constraint violation (P,) become one ranking.

A violation is >= 0 (0 = every constraint satisfied); a cost of +inf means the evaluation could not be
completed (a failed simulation) and ranks below every completed one. Two modes:

- ``death`` (the thesis): a violated individual's cost becomes +inf; ranking is by cost alone.
- ``feasibility`` (Deb 2000): feasible beats infeasible; among infeasible, the smaller total violation wins
  (the cost breaks ties); among feasible, the lower cost wins.

Both give a sort key ``(v, c)``: compare ``v`` first, then ``c``. In death mode ``v`` is 0 for every row.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

Mode = Literal["death", "feasibility"]
MODES: tuple[str, ...] = ("death", "feasibility")


def clean(cost: np.ndarray, violation: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(cost, violation), each (n,) float: NaN/-inf/+inf costs -> +inf; violations NaN -> +inf, < 0 -> 0,
    None -> zeros; a failed evaluation (cost +inf) gets violation +inf."""
    c = np.asarray(cost, dtype=float).reshape(-1)
    c = np.where(np.isfinite(c), c, np.inf)
    if violation is None:
        v = np.zeros_like(c)
    else:
        v = np.asarray(violation, dtype=float).reshape(-1)
        if v.size != c.size:
            raise ValueError(f"{v.size} violations for {c.size} costs")
        v = np.where(np.isnan(v), np.inf, np.maximum(v, 0.0))
    return c, np.where(np.isinf(c), np.inf, v)


def apply_mode(cost: np.ndarray, violation: np.ndarray, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """The (cost, key violation) the engine ranks by: death -> (cost, +inf where violated; 0 elsewhere);
    feasibility -> unchanged."""
    if mode == "death":
        return np.where(violation > 0, np.inf, cost), np.zeros_like(violation)
    return cost, violation


def fitness(cost: np.ndarray, key_violation: np.ndarray, mode: str) -> np.ndarray:
    """(P,) values the selection operators minimize: the cost itself in death mode (the thesis's GA, bit for
    bit), the rank under Deb's rules in feasibility mode (0 = best; ties keep index order)."""
    if mode == "death":
        return cost
    order = np.lexsort((cost, key_violation))
    rank = np.empty(cost.size)
    rank[order] = np.arange(cost.size, dtype=float)
    return rank


def order(cost: np.ndarray, key_violation: np.ndarray, mode: str) -> np.ndarray:
    """Indices (P,) best first (stable)."""
    if mode == "death":
        return np.argsort(cost, kind="stable")
    return np.lexsort((cost, key_violation))


def better(c1: float, v1: float, c2: float, v2: float) -> bool:
    """True when (c1, v1) strictly beats (c2, v2) under Deb's rules (key violations, see ``apply_mode``)."""
    return v1 < v2 or (v1 == v2 and c1 < c2)
