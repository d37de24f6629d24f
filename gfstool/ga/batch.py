"""The bookkeeping the optimizers other than the thesis GA share (``BatchOptimizer``): the budget, the
best-so-far under the constraint mode, history rows, termination, the pattern-search polish, and the state.

A subclass proposes batches and learns from their results; this class owns everything else::

    _start(initial)            set the algorithm's state up; initial: (k, G) seed genomes or None
    _propose() -> X (n, G)     the next batch inside the bounds (before the problem's repair)
    _observe(X, c, kv, v)      learn from the first m <= n rows of the batch (m < n only at the budget's end)
    _generation() -> (c, v)    the rows the history row describes
    _algo_state() / _load_algo(d)   the algorithm's own state as plain data

The main phase ends when the budget (less the polish's share) is spent, the target cost is reached, or after
``stagnation`` generations without a strict improvement of the best; a batch that would overrun the budget
is cut. With ``spec.polish`` the pattern search of ``gfstool.ga.polish`` then spends the rest around the
best, as in the GA. All randomness comes from ``self._rng``, one ``numpy.random.Generator``.
"""

from __future__ import annotations

import abc

import math
from typing import Any, Mapping

import numpy as np

from gfstool.errors import GfsError, SpecError
from gfstool.ga import constraints as cons
from gfstool.ga import polish as pol
from gfstool.ga.optimizer import (HistoryRow, Optimizer, Repair, StoredOptimizer, apply_repair,  # noqa: F401
                                  check_space, history_row, seed_sequence, told)
from gfstool.ga.space import GeneSpace
from gfstool.spec.ga import GaSpec

STATE_FORMAT = "gfstool.optimizer.state/1"


def deb_values(cost: np.ndarray, key_viol: np.ndarray) -> np.ndarray:
    """(n,) one number per row that sorts as Deb's rules do (Deb 2000's penalty-free fitness): the cost of a
    feasible row, the worst feasible cost of the batch (0 if none) plus the violation for an infeasible one,
    +inf for a failed evaluation. For optimizers that rank by one value (CMA-ES)."""
    ok = np.isfinite(cost)
    feas = ok & (key_viol == 0)
    worst = float(cost[feas].max()) if feas.any() else 0.0
    out = np.where(feas, cost, worst + key_viol)
    return np.where(ok, out, np.inf)


def fits(initial: np.ndarray, population: int) -> np.ndarray:
    """``initial`` (k, G) if k <= population, else the GA's SpecError."""
    if initial.shape[0] > population:
        raise SpecError(f"{initial.shape[0]} initial genomes do not fit in a population of {population}")
    return initial


class BatchOptimizer(StoredOptimizer):
    """Base of SHADE, CMA-ES and PSO (see the module docstring); arguments as ``GeneticAlgorithm``'s."""

    def __init__(self, space: GeneSpace, spec: GaSpec | None = None, repair: Repair | None = None,
                 initial: np.ndarray | None = None, seed: int | np.random.SeedSequence | None = None) -> None:
        self._setup(space, spec if spec is not None else GaSpec(), repair)
        self._rng = np.random.default_rng(seed_sequence(seed, self.spec.seed))
        init = None
        if initial is not None:
            init = self.space.check(initial, "initial genome")
        self._fresh()
        self._start(init)
        self._set_batch(self._cut(self._propose()))

    def _setup(self, space: GeneSpace, spec: GaSpec, repair: Repair | None) -> None:
        check_space(space)
        self.space, self.spec, self.repair = space, spec, repair
        self._mode = spec.constraints
        budget = spec.budget()
        self._main_budget = budget - (int(round(spec.polish.fraction * budget)) if spec.polish else 0)
        self._lo, self._hi = space.lower, space.upper
        self._span = space.upper - space.lower
        self._free = self._span > 0

    # -------------------------------------------------------------------------------- subclass hooks
    @abc.abstractmethod
    def _start(self, initial: np.ndarray | None) -> None:
        """Set up the algorithm's state from the seed genomes ``initial (k, G)`` or None."""

    @abc.abstractmethod
    def _propose(self) -> np.ndarray:
        """The next batch of genomes ``(n, G)``, inside the box."""

    @abc.abstractmethod
    def _observe(self, X: np.ndarray, cost: np.ndarray, key_viol: np.ndarray, viol: np.ndarray) -> None:
        """Take the batch's costs and violations (``key_viol``: the ranking's, 0 under death)."""

    def _generation(self) -> tuple[np.ndarray, np.ndarray]:
        return self._cost, self._viol

    @abc.abstractmethod
    def _algo_state(self) -> dict[str, Any]:
        """The algorithm's own state, plain data and arrays (``state_dict``'s ``algo``)."""

    @abc.abstractmethod
    def _load_algo(self, d: Mapping[str, Any]) -> None:
        """Restore ``_algo_state``'s output."""

    # -------------------------------------------------------------------------------- helpers
    def _key(self, v: np.ndarray) -> np.ndarray:
        return v if self._mode == "feasibility" else np.zeros_like(v)

    def _bounded(self, X: np.ndarray) -> np.ndarray:
        """X clipped into the box, integer genes rounded (fixed genes at their value)."""
        return self.space.clip(X)

    def _repair(self, X: np.ndarray) -> np.ndarray:
        """The problem's repair of a batch inside the bounds, checked (as the GA's)."""
        return apply_repair(self.repair, self.space, self.space.check(X, "proposed genome"))

    def _cut(self, X: np.ndarray) -> np.ndarray:
        return X[: max(self._main_budget - self._evaluations, 0)]

    def _set_batch(self, X: np.ndarray) -> None:
        self._X = self._repair(np.asarray(X, dtype=float).reshape(-1, self.space.size))
        self._cost = np.full(self._X.shape[0], np.nan)
        self._viol = np.zeros(self._X.shape[0])
        self._pending = self._X.shape[0] > 0
        if not self._pending:
            self._done = True

    def _best_key(self) -> float:
        if self._mode != "feasibility":
            return 0.0
        return self._best_viol if self._best_x is not None else math.inf

    # -------------------------------------------------------------------------------- ask / tell
    def ask(self) -> np.ndarray:
        if self._done:
            raise GfsError(f"the {self.name} optimizer has finished; nothing to ask")
        return self._X.copy()

    def tell(self, costs: np.ndarray, violations: np.ndarray | None = None) -> None:
        if self._done:
            raise GfsError(f"the {self.name} optimizer has finished; nothing to tell")
        n = self._X.shape[0]
        c, v = told(costs, violations, n, self._mode)
        kv = self._key(v)
        self._cost, self._viol = c, v
        self._evaluations += n
        i = int(cons.order(c, kv, self._mode)[0])
        if cons.better(float(c[i]), float(kv[i]), self._best_cost, self._best_key()):
            self._best_cost, self._best_viol, self._best_x = float(c[i]), float(v[i]), self._X[i].copy()
            self._stall = 0
        elif self._gen > 0 and self._polish is None:
            self._stall += 1
        if self._polish is not None:
            self._record(c, v)
            self._polish = pol.tell(self._polish, self._X, c, kv, self.space)
            self._polish_next()
            return
        self._observe(self._X, c, kv, v)
        self._record(*self._generation())
        term = self.spec.termination
        target = (term.target_cost is not None and self._best_cost <= term.target_cost and self._best_key() == 0)
        end = (self._evaluations >= self._main_budget or target
               or (term.stagnation is not None and self._stall >= term.stagnation))
        self._gen += 1
        if not end:
            self._set_batch(self._cut(self._propose()))
            if not self._done:
                return
        if self.spec.polish is not None and not target and self._best_x is not None:
            self._done = False
            self._polish_start = self._gen
            self._polish = pol.begin(self._best_x, self._best_cost, self._best_key(), self.spec.polish,
                                     self.space)
            self._polish_next(first=True)
        else:
            self._gen -= 1
            self._done = True

    def _record(self, cost: np.ndarray, viol: np.ndarray) -> None:
        self._history.append(history_row(self._gen, self._best_cost, cost, viol, self._key(viol),
                                         self._evaluations, self.elapsed_s,
                                         self._best_viol if self._best_x is not None else math.inf))

    def _polish_next(self, first: bool = False) -> None:
        """The pattern search's next batch (as the GA's), or done when the budget or the step is spent."""
        assert self._polish is not None and self.spec.polish is not None
        if not first:
            self._gen += 1
        left = self.spec.budget() - self._evaluations
        X = np.empty((0, self.space.size))
        if left > 0:
            X = pol.batch(self._polish, self.space, self.spec.polish)[:left]
        self._set_batch(X)
        if self._done:
            self._gen -= 1

    # -------------------------------------------------------------------------------- properties

    @property
    def progress(self) -> float:
        if self._done:
            return 1.0
        p = self._evaluations / self.spec.budget()
        if self.spec.termination.stagnation is not None:
            p = max(p, self._stall / self.spec.termination.stagnation)
        return float(min(max(p, 0.0), 1.0))

    # -------------------------------------------------------------------------------- state
    def state_dict(self) -> dict[str, Any]:
        return {"format": STATE_FORMAT, "optimizer": self.name, "space": self.space.to_dict(),
                "spec": self.spec.model_dump(mode="json"), "batch": self._X.copy(), "costs": self._cost.copy(),
                "violations": self._viol.copy(), "pending": bool(self._pending), **self._common_state(),
                "rng": self._rng.bit_generator.state, "algo": self._algo_state()}

    def _load_batch(self, state: Mapping[str, Any]) -> None:
        self._X = np.array(state["batch"], dtype=float).reshape(-1, self.space.size)
        self._cost = np.array(state["costs"], dtype=float).reshape(-1)
        self._viol = np.array(state["violations"], dtype=float).reshape(-1)
        self._pending = bool(state["pending"])
        self._load_algo(state["algo"])

    @classmethod
    def from_state_dict(cls, state: Mapping[str, Any], repair: Repair | None = None) -> "BatchOptimizer":
        if (not isinstance(state, Mapping) or state.get("format") != STATE_FORMAT
                or state.get("optimizer") != cls.name):
            raise SpecError(f"not a {cls.name} optimizer state (expected format {STATE_FORMAT!r})")
        self = cls._restore(state, repair, f"{cls.name} optimizer", cls._load_batch)
        if not (self._X.shape[0] == self._cost.size == self._viol.size):
            raise SpecError(f"invalid {cls.name} optimizer state: batch, costs and violations disagree in length")
        return self
