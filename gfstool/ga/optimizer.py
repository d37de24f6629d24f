"""The optimizer protocol every tuner implements (the thesis GA, SHADE, CMA-ES, PSO, ...): ask/tell over a
``GeneSpace``, the history rows the plots and the tune summary read, and a state that resumes bit for bit.

Usage (the same for every optimizer)::

    opt = make_optimizer(space, spec, repair=..., initial=...)   # gfstool.ga.optimizers
    while not opt.done:
        X = opt.ask()                 # (n, G): the rows that need a cost
        opt.tell(costs, violations)   # (n,) each, same order; violations >= 0 (0 = feasible), optional
    opt.best_x, opt.best_cost, opt.best_violation

``state_dict()`` is plain data and numpy arrays (``gfstool.ga.checkpoint`` writes it); the class's
``from_state_dict(state, repair)`` continues exactly where it stopped. Every optimizer draws all its
randomness from one ``numpy.random.Generator`` it owns, so the same seed gives the same history.
"""

from __future__ import annotations

import abc
import math
import time
from dataclasses import astuple, dataclass
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Mapping

import numpy as np

if TYPE_CHECKING:
    from gfstool.ga.space import GeneSpace
    from gfstool.spec.ga import GaSpec

Repair = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class HistoryRow:
    """Statistics of one evaluated generation (one batch of ``ask``/``tell``). ``best`` is the best cost so
    far (never increases); ``mean``/``median``/``worst`` are over the generation's finite costs (NaN if none);
    ``evaluations`` is cumulative; ``failed`` counts non-finite costs in the generation; ``elapsed_s`` is wall
    time since the run started (the only field that is not reproducible). ``feasible``: completed evaluations
    with violation 0 in the generation; ``min_violation``: the generation's smallest total violation (+inf if
    none completed); ``best_violation``: the best-so-far's. Statistics are over feasible rows in feasibility
    mode. What "the generation" holds is the optimizer's: the GA's population with its elites, SHADE's
    population after selection, the batch CMA-ES or PSO just sampled."""

    generation: int
    best: float
    mean: float
    median: float
    worst: float
    evaluations: int
    elapsed_s: float
    failed: int = 0
    feasible: int = 0
    min_violation: float = 0.0
    best_violation: float = 0.0


HISTORY_FIELDS = tuple(HistoryRow.__dataclass_fields__)


def history_row(generation: int, best: float, cost: np.ndarray, viol: np.ndarray, key_viol: np.ndarray,
                evaluations: int, elapsed_s: float, best_violation: float) -> HistoryRow:
    """The row of a generation whose rows have ``cost``, total ``viol`` and ranking ``key_viol`` (each (P,))."""
    ok = np.isfinite(cost)
    stat = cost[ok & (key_viol == 0)]
    stats = (float(stat.mean()), float(np.median(stat)), float(stat.max())) if stat.size else (
        math.nan, math.nan, math.nan)
    vmin = float(viol[ok].min()) if ok.any() else math.inf
    return HistoryRow(generation, best, *stats, evaluations, elapsed_s, int(cost.size - ok.sum()),
                      int((ok & (viol == 0)).sum()), vmin, best_violation)


def history_from_rows(rows: list[list[Any]]) -> list[HistoryRow]:
    """HistoryRows from a state's ``[list(astuple(row)), ...]`` (rows of 8 fields: before constraints)."""
    return [HistoryRow(int(r[0]), *map(float, r[1:5]), int(r[5]), float(r[6]), int(r[7]),
                       *([int(r[8]), float(r[9]), float(r[10])] if len(r) > 8 else []))
            for r in rows]


class Optimizer(abc.ABC):
    """What the tune loop, the run directory and the study rely on. Minimizes; knows nothing about what the
    genes mean. ``name`` is the value of ``ga.optimizer`` that selects the class."""

    name: ClassVar[str]
    space: "GeneSpace"
    spec: "GaSpec"
    repair: Repair | None

    @abc.abstractmethod
    def ask(self) -> np.ndarray:
        """(n, G) copy of the genomes that need a cost (idempotent until ``tell``)."""

    @abc.abstractmethod
    def tell(self, costs: np.ndarray, violations: np.ndarray | None = None) -> None:
        """Costs (n,) and total violations (n,) >= 0 for the rows of the last ``ask()``; non-finite costs are
        failed evaluations (+inf), never the best."""

    @property
    @abc.abstractmethod
    def done(self) -> bool: ...

    @property
    @abc.abstractmethod
    def best_x(self) -> np.ndarray | None:
        """(G,) copy of the best genome so far, None until some cost is finite."""

    @property
    @abc.abstractmethod
    def best_cost(self) -> float: ...

    @property
    @abc.abstractmethod
    def best_violation(self) -> float:
        """Total violation of the best so far (0 = feasible, +inf before any)."""

    @property
    @abc.abstractmethod
    def history(self) -> tuple[HistoryRow, ...]: ...

    @property
    @abc.abstractmethod
    def evaluations(self) -> int: ...

    @property
    @abc.abstractmethod
    def generation(self) -> int:
        """Index of the generation ``ask()`` returns (the last one once done)."""

    @property
    @abc.abstractmethod
    def progress(self) -> float:
        """Fraction of the run done, in [0, 1]; 1.0 once done."""

    @property
    @abc.abstractmethod
    def polish_start(self) -> int | None:
        """The first polish generation's index, None if no polish has started."""

    @property
    @abc.abstractmethod
    def elapsed_s(self) -> float: ...

    @abc.abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Complete state as plain data and numpy arrays; ``from_state_dict`` continues bit-identically."""

    @classmethod
    @abc.abstractmethod
    def from_state_dict(cls, state: Mapping[str, Any], repair: Repair | None = None) -> "Optimizer":
        """The optimizer restored from ``state_dict()``; ``repair`` must be the same function as before."""

    def history_array(self) -> np.ndarray:
        """(n_generations, len(HISTORY_FIELDS)) float array of the history, columns ``HISTORY_FIELDS``."""
        return np.array([astuple(h) for h in self.history], dtype=float).reshape(-1, len(HISTORY_FIELDS))

    def run(
        self,
        fn: Callable[[np.ndarray], Any],
        executor: Any = None,
        callback: Callable[["Optimizer", Any], None] | None = None,
    ) -> "Optimizer":
        """Ask/evaluate/tell until done. ``fn(X (n, G))`` returns costs (n,) or a dict with key "cost" and an
        optional "violation" (n,); ``executor.map_chunks(fn, X)`` is used when given; ``callback(self, result)``
        after every tell."""
        while not self.done:
            X = self.ask()
            result = executor.map_chunks(fn, X) if executor is not None else fn(X)
            if isinstance(result, Mapping):
                self.tell(result["cost"], result.get("violation"))
            else:
                self.tell(result)
            if callback is not None:
                callback(self, result)
        return self


class StoredOptimizer(Optimizer):
    """The ``Optimizer`` properties every optimizer here keeps in the same attributes (``_gen``, ``_done``,
    ``_best_x``, ``_best_cost``, ``_best_viol``, ``_polish_start``, ``_history``, ``_evaluations``,
    ``_elapsed0`` / ``_t0``), read once here instead of in each class."""

    _gen: int
    _done: bool
    _best_x: np.ndarray | None
    _best_cost: float
    _best_viol: float
    _polish_start: int | None
    _history: list[HistoryRow]
    _evaluations: int
    _elapsed0: float
    _t0: float

    @property
    def generation(self) -> int:
        """Index of the current generation: the one ``ask()`` returns, or the last one once done."""
        return self._gen

    @property
    def done(self) -> bool:
        return self._done

    @property
    def best_x(self) -> np.ndarray | None:
        """(G,) copy of the best genome seen so far, None until some cost is finite."""
        return None if self._best_x is None else self._best_x.copy()

    @property
    def best_cost(self) -> float:
        """Cost of the best individual so far (+inf until one is finite). Death mode: the cheapest, never
        increases; feasibility mode: the best by Deb's rules (an infeasible one's until one is feasible)."""
        return self._best_cost

    @property
    def best_violation(self) -> float:
        """Total violation of the best individual so far (0 = feasible; +inf before any)."""
        return self._best_viol if self._best_x is not None else math.inf

    @property
    def polish_start(self) -> int | None:
        """The first polish iteration's generation index, None if the polish has not started."""
        return self._polish_start

    @property
    def history(self) -> tuple[HistoryRow, ...]:
        return tuple(self._history)

    @property
    def evaluations(self) -> int:
        return self._evaluations

    @property
    def elapsed_s(self) -> float:
        return self._elapsed0 + (time.perf_counter() - self._t0)

