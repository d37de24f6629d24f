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


def history_rows(history: list[HistoryRow]) -> list[list[Any]]:
    """A state's ``history``: each row's fields as a list (``list(astuple(row))``; the fields are scalars, so
    no deep copy is needed)."""
    return [[getattr(h, f) for f in HISTORY_FIELDS] for h in history]


def history_from_rows(rows: list[list[Any]]) -> list[HistoryRow]:
    """HistoryRows from a state's ``history_rows`` (rows of 8 fields: before constraints)."""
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


def check_space(space: Any) -> None:
    """SpecError unless ``space`` is a GeneSpace with at least one gene."""
    from gfstool.errors import SpecError
    from gfstool.ga.space import GeneSpace

    if not isinstance(space, GeneSpace):
        raise SpecError(f"space must be a GeneSpace, got {type(space).__name__}")
    if space.size == 0:
        raise SpecError("the gene space has no genes")


def seed_sequence(seed: int | np.random.SeedSequence | None, spec_seed: int) -> np.random.SeedSequence:
    """The run's SeedSequence: ``seed`` itself, ``SeedSequence(seed)``, or ``SeedSequence(spec_seed)``."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    return np.random.SeedSequence(spec_seed if seed is None else int(seed))


def fit_initial(space: "GeneSpace", initial: np.ndarray, population: int) -> np.ndarray:
    """``initial`` (k, G) checked against ``space``; SpecError when k > population."""
    from gfstool.errors import SpecError

    init = space.check(initial, "initial genome")
    if init.shape[0] > population:
        raise SpecError(f"{init.shape[0]} initial genomes do not fit in a population of {population}")
    return init


def rng_from_state(state: Mapping[str, Any]) -> np.random.Generator:
    """The Generator a state's ``rng`` (``bit_generator.state``) describes."""
    rng_state = dict(state)
    rng = np.random.Generator(getattr(np.random, rng_state["bit_generator"])())
    rng.bit_generator.state = rng_state
    return rng


def told(costs: Any, violations: Any, n: int, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """The (n,) costs and violations a ``tell`` was given, checked against the n rows asked, cleaned and under
    the constraint ``mode`` (``gfstool.ga.constraints``); SimulationError on a wrong length."""
    from gfstool.errors import SimulationError
    from gfstool.ga import constraints as cons

    c = np.asarray(costs, dtype=float).reshape(-1) if np.ndim(costs) else np.asarray([costs], float)
    if c.size != n:
        raise SimulationError(f"tell() expected {n} costs (one per row of ask()), got shape {np.shape(costs)}")
    if violations is not None and np.size(violations) != n:
        raise SimulationError(f"tell() expected {n} violations, got shape {np.shape(violations)}")
    c, v = cons.clean(c, violations)
    c, _ = cons.apply_mode(c, v, mode)
    return c, v


def apply_repair(repair: Repair | None, space: "GeneSpace", X: np.ndarray) -> np.ndarray:
    """``repair`` of ``X`` (n, G) (a copy), its shape and bounds checked; X itself without repair or rows."""
    if repair is None or X.shape[0] == 0:
        return X
    out = np.asarray(repair(X.copy()), dtype=float)
    if out.shape != X.shape:
        from gfstool.errors import GfsError

        raise GfsError(f"repair returned shape {out.shape} for input of shape {X.shape}")
    return space.check(out, "repaired genome")


class StoredOptimizer(Optimizer):
    """The ``Optimizer`` properties every optimizer here keeps in the same attributes (``_gen``, ``_done``,
    ``_best_x``, ``_best_cost``, ``_best_viol``, ``_polish_start``, ``_history``, ``_evaluations``,
    ``_elapsed0`` / ``_t0``), read once here instead of in each class; ``_fresh`` sets them (and the polish
    and stall counters of the single-objective optimizers) for a new run, ``_common_state`` /
    ``_load_common`` write and read them in a state."""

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

    def _fresh(self) -> None:
        """Generation 0 of a new run: no best, no history, no polish, the clock started."""
        self._gen = 0
        self._best_x = None
        self._best_cost = math.inf
        self._best_viol = math.inf
        self._polish: dict[str, Any] | None = None
        self._polish_start = None
        self._history = []
        self._evaluations = 0
        self._stall = 0
        self._done = False
        self._elapsed0 = 0.0
        self._t0 = time.perf_counter()

    def _common_state(self) -> dict[str, Any]:
        """The state entries of the single-objective optimizers' shared attributes."""
        return {"generation": self._gen, "best_x": None if self._best_x is None else self._best_x.copy(),
                "best_cost": self._best_cost, "best_violation": self._best_viol,
                "polish": None if self._polish is None else dict(self._polish), "polish_start": self._polish_start,
                "history": history_rows(self._history), "evaluations": self._evaluations, "stall": self._stall,
                "done": self._done, "elapsed_s": self.elapsed_s}

    @classmethod
    def _restore(cls, state: Mapping[str, Any], repair: Repair | None, what: str,
                 load: Callable[[Any, Mapping[str, Any]], None]) -> Any:
        """A ``cls`` from ``state``: ``_setup`` of its space and spec, its Generator, ``_load_common``, then
        ``load(self, state)`` for the class's own entries; SpecError naming ``what`` if the state is bad."""
        from gfstool.errors import SpecError
        from gfstool.ga.space import GeneSpace
        from gfstool.spec.base import validate
        from gfstool.spec.ga import GaSpec

        try:
            self = cls.__new__(cls)
            self._setup(GeneSpace.from_dict(state["space"]), validate(GaSpec, state["spec"]), repair)
            self._rng = rng_from_state(state["rng"])
            self._load_common(state)
            load(self, state)
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
            raise SpecError(f"invalid {what} state: {type(exc).__name__}: {exc}") from None
        return self

    def _load_common(self, state: Mapping[str, Any]) -> None:
        """``_common_state``'s entries back (states from before constraints and polish have neither: the best
        violation is then 0 for a best, +inf without one)."""
        self._gen = int(state["generation"])
        self._best_x = None if state["best_x"] is None else np.array(state["best_x"], dtype=float)
        self._best_cost = float(state["best_cost"])
        bv = state.get("best_violation")
        self._best_viol = (0.0 if self._best_x is not None else math.inf) if bv is None else float(bv)
        self._polish = None if state.get("polish") is None else dict(state["polish"])
        self._polish_start = None if state.get("polish_start") is None else int(state["polish_start"])
        self._history = history_from_rows(state["history"])
        self._evaluations = int(state["evaluations"])
        self._stall = int(state["stall"])
        self._done = bool(state["done"])
        self._elapsed0 = float(state["elapsed_s"])
        self._t0 = time.perf_counter()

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

