"""Ask/tell genetic algorithm (thesis 2.4.2-2.4.4). Minimizes; knows nothing about what the genes mean.

Usage::

    ga = GeneticAlgorithm(space, spec)
    while not ga.done:
        X = ga.ask()            # (n, G): only the rows that still need a cost
        ga.tell(evaluate(X))    # (n,) costs, in the same order
    ga.best_x, ga.best_cost

Generation 0 is ``spec.population`` random genomes (the first rows may be given seeds, ``initial``). Each next
generation is, in this row order::

    elites      the `elites` cheapest of the current population, carried WITH their known cost
    crossover   children of pairs from the parent pool = elites + selection winners
    mutated     mutated copies of `mutated` distinct crossover children
    immigrants  random genomes

Constraints (``spec.constraints``, ``gfstool.ga.constraints``): ``tell`` may take a total violation (n,)
beside the costs. ``death`` (the thesis) makes a violated cost +inf; ``feasibility`` ranks by Deb's rules in
selection, elitism and the best-so-far. Polish (``spec.polish``, ``gfstool.ga.polish``): the GA phase stops
after ``spec.ga_generations()`` generations and a pattern search around the best spends the rest of the
budget ``spec.budget()``; each of its iterations is one more history row.

Elites are not re-evaluated (their cost is known and the evaluation is deterministic), which saves
``elites`` evaluations per generation; that is why ``ask()`` returns only the rows that need evaluation:
all P rows in generation 0, the P - elites new rows afterwards. ``population`` and ``costs`` give the whole
generation. See docs/ga.md for the pseudocode and every choice made where the thesis is silent.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from gfstool.errors import GfsError, SpecError
from gfstool.ga import constraints as cons
from gfstool.ga import operators as op
from gfstool.ga import polish as pol
# HISTORY_FIELDS and HistoryRow are imported from here too (their home before the Optimizer protocol)
from gfstool.ga.optimizer import (HISTORY_FIELDS, HistoryRow, Optimizer, Repair, StoredOptimizer,  # noqa: F401
                                  apply_repair, check_space, fit_initial, seed_sequence, told)
from gfstool.ga.space import GeneSpace
from gfstool.spec.ga import BlxAlphaSpec, GaSpec, TournamentSpec

STATE_FORMAT = "gfstool.ga.state/1"


class GeneticAlgorithm(StoredOptimizer):
    """GA over ``space`` configured by ``spec``.

    repair: applied to every new genome (seeds, random, children, mutants, immigrants), ``(n, G) -> (n, G)``;
    its output must stay inside ``space``. initial: (k, G) seed genomes, k <= population, placed in the first
    rows of generation 0. seed: overrides ``spec.seed`` (an int or a ``numpy.random.SeedSequence``, e.g. one
    spawned by a run). All randomness comes from one ``numpy.random.Generator`` owned by the engine.
    """

    name = "ga"

    def __init__(
        self,
        space: GeneSpace,
        spec: GaSpec | None = None,
        repair: Repair | None = None,
        initial: np.ndarray | None = None,
        seed: int | np.random.SeedSequence | None = None,
    ) -> None:
        self._setup(space, spec if spec is not None else GaSpec(), repair)
        self._rng = np.random.default_rng(seed_sequence(seed, self.spec.seed))
        P = self.spec.population
        X = self.space.sample(self._rng, P)
        if initial is not None:
            init = fit_initial(self.space, initial, P)
            X[: init.shape[0]] = init
        self._pop = self._repair(X)
        self._cost = np.full(P, np.nan)
        self._viol = np.zeros(P)
        self._pending = np.ones(P, bool)
        self._fresh()

    def _setup(self, space: GeneSpace, spec: GaSpec, repair: Repair | None) -> None:
        check_space(space)
        self.space = space
        self.spec = spec
        self.repair = repair
        self._real = np.flatnonzero(space.real)
        self._int = np.flatnonzero(space.integer)
        self._mode = spec.constraints
        self._ga_generations = spec.ga_generations()

    def _key(self, v: np.ndarray) -> np.ndarray:
        """Key violations: the violations in feasibility mode, zeros in death mode (cost says it all)."""
        return v if self._mode == "feasibility" else np.zeros_like(v)

    # ------------------------------------------------------------------------------------------ ask / tell
    def ask(self) -> np.ndarray:
        """(n, G) copy of the genomes of the current generation that need a cost (idempotent)."""
        if self._done:
            raise GfsError("the genetic algorithm has finished; nothing to ask")
        return self._pop[self._pending].copy()

    def tell(self, costs: np.ndarray, violations: np.ndarray | None = None) -> None:
        """Record costs (n,) and total constraint violations (n,), >= 0, default 0, for the rows of the last
        ``ask()``; update best and history; breed the next generation (or polish) unless done. NaN and +-inf
        costs become +inf (a failed evaluation): such an individual is never the best."""
        if self._done:
            raise GfsError("the genetic algorithm has finished; nothing to tell")
        n = int(self._pending.sum())
        c, v = told(costs, violations, n, self._mode)
        self._cost[self._pending] = c
        self._viol[self._pending] = v
        self._pending[:] = False
        self._evaluations += n

        kv = self._key(self._viol)
        i = int(cons.order(self._cost, kv, self._mode)[0])
        if cons.better(float(self._cost[i]), float(kv[i]), self._best_cost, self._best_viol_key()):
            self._best_cost = float(self._cost[i])
            self._best_viol = float(self._viol[i])
            self._best_x = self._pop[i].copy()
            self._stall = 0
        elif self._gen > 0 and self._polish is None:
            self._stall += 1
        self._record()
        if self._polish is not None:
            self._polish = pol.tell(self._polish, self._pop, self._cost, kv, self.space)
            self._polish_next()
            return
        term = self.spec.termination
        target = (term.target_cost is not None and self._best_cost <= term.target_cost
                  and self._best_viol_key() == 0)
        self._done = (self._gen >= self._ga_generations or target
                      or (term.stagnation is not None and self._stall >= term.stagnation))
        if self._done and self.spec.polish is not None and not target and self._best_x is not None:
            self._done = False
            self._polish_start = self._gen + 1
            kb = self._best_viol_key()
            self._polish = pol.begin(self._best_x, self._best_cost, kb, self.spec.polish, self.space)
            self._polish_next()
        elif not self._done:
            self._breed()

    def _best_viol_key(self) -> float:
        if self._mode != "feasibility":
            return 0.0
        return self._best_viol if self._best_x is not None else math.inf

    def _record(self) -> None:
        kv = self._key(self._viol)
        ok = np.isfinite(self._cost)
        feasible = ok & (self._viol == 0)
        stat = self._cost[ok & (kv == 0)]
        stats = (float(stat.mean()), float(np.median(stat)), float(stat.max())) if stat.size else (
            math.nan, math.nan, math.nan)
        vmin = float(self._viol[ok].min()) if ok.any() else math.inf
        self._history.append(HistoryRow(self._gen, self._best_cost, *stats, self._evaluations, self.elapsed_s,
                                        int(self._cost.size - ok.sum()), int(feasible.sum()), vmin,
                                        self._best_viol if self._best_x is not None else math.inf))

    def _polish_next(self) -> None:
        """The next batch of the polish as the current 'generation', or done when the budget or the polish
        is spent."""
        assert self._polish is not None and self.spec.polish is not None
        left = self.spec.budget() - self._evaluations
        X = np.empty((0, self.space.size))
        if left > 0:
            X = self._repair(pol.batch(self._polish, self.space, self.spec.polish)[:left])
        if X.shape[0] == 0:
            self._done = True
            return
        self._pop = X
        self._cost = np.full(X.shape[0], np.nan)
        self._viol = np.zeros(X.shape[0])
        self._pending = np.ones(X.shape[0], bool)
        self._gen += 1

    # ------------------------------------------------------------------------------------------ breeding
    def _repair(self, X: np.ndarray) -> np.ndarray:
        return apply_repair(self.repair, self.space, X)

    def _select(self, n: int, exclude: np.ndarray) -> np.ndarray:
        sel = self.spec.selection
        fit = cons.fitness(self._cost, self._key(self._viol), self._mode)
        if isinstance(sel, TournamentSpec):
            return op.tournament_select(self._rng, fit, n, sel.k, exclude=exclude)
        return op.ranked_triangular_select(self._rng, fit, n)

    def _crossover(self, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
        """Two children per pair, (2 N, G), interleaved (pair 0's two children first)."""
        c1, c2 = p1.copy(), p2.copy()
        r, k = self._real, self._int
        lo, hi = self.space.lower, self.space.upper
        if r.size:
            cx = self.spec.crossover
            if isinstance(cx, BlxAlphaSpec):
                c1[:, r] = op.blx_alpha(self._rng, p1[:, r], p2[:, r], lo[r], hi[r], cx.alpha)
                c2[:, r] = op.blx_alpha(self._rng, p1[:, r], p2[:, r], lo[r], hi[r], cx.alpha)
            else:
                c1[:, r], c2[:, r] = op.flat_crossover(self._rng, p1[:, r], p2[:, r])
        if k.size:
            c1[:, k], c2[:, k] = op.n_point_crossover(self._rng, p1[:, k], p2[:, k], self.spec.rule_crossover.points)
        return np.stack([c1, c2], axis=1).reshape(-1, self.space.size)

    def _mutate(self, X: np.ndarray) -> np.ndarray:
        out = X.copy()
        r, k = self._real, self._int
        lo, hi = self.space.lower, self.space.upper
        if r.size:
            m = self.spec.mutation
            # children of generation g + 1 are mutated with t = g: full-range steps at first, shrinking
            # towards 0 for the last generation (t_max = generations).
            out[:, r] = op.non_uniform_mutation(self._rng, X[:, r], lo[r], hi[r], self._gen,
                                                self._ga_generations, m.b, m.genes)
        if k.size:
            out[:, k] = op.redraw_mutation(self._rng, X[:, k], lo[k], hi[k], self.spec.rule_mutation.genes)
        return out

    def _breed(self) -> None:
        comp = self.spec.composition
        G = self.space.size
        order = cons.order(self._cost, self._key(self._viol), self._mode)
        elites = order[: comp.elites]
        n_pairs = (comp.crossover + 1) // 2
        children = np.empty((0, G))
        if n_pairs:
            # parent pool = elites + winners, one parent slot per child (thesis: 3 + 7 parents, 10 children)
            winners = self._select(max(2 * n_pairs - elites.size, 0), elites)
            pool = np.concatenate([elites, winners])
            pairs = pool[self._rng.permutation(pool.size)[: 2 * n_pairs]]
            children = self._crossover(self._pop[pairs[0::2]], self._pop[pairs[1::2]])[: comp.crossover]
            children = self._repair(children)
        mutated = np.empty((0, G))
        if comp.mutated:
            pick = self._rng.choice(comp.crossover, size=comp.mutated, replace=False)
            mutated = self._repair(self._mutate(children[pick]))
        immigrants = self._repair(self.space.sample(self._rng, comp.immigrants))
        self._pop = np.concatenate([self._pop[elites], children, mutated, immigrants])
        self._cost = np.concatenate([self._cost[elites], np.full(self._pop.shape[0] - elites.size, np.nan)])
        self._viol = np.concatenate([self._viol[elites], np.zeros(self._pop.shape[0] - elites.size)])
        self._pending = np.arange(self._pop.shape[0]) >= elites.size
        self._gen += 1

    # ------------------------------------------------------------------------------------------ properties

    @property
    def violations(self) -> np.ndarray:
        """(P,) copy of the current generation's total violations (0 for rows not evaluated yet)."""
        return self._viol.copy()

    @property
    def population(self) -> np.ndarray:
        """(P, G) copy of the current generation."""
        return self._pop.copy()

    @property
    def costs(self) -> np.ndarray:
        """(P,) copy of the current generation's costs; NaN for rows not evaluated yet."""
        return self._cost.copy()

    @property
    def progress(self) -> float:
        """Fraction in [0, 1] of the run done: evaluated generations over generations + 1, or the stagnation
        counter over its limit if that is further along; 1.0 once done."""
        if self._done:
            return 1.0
        term = self.spec.termination
        p = len(self._history) / (term.generations + 1)
        if self.spec.polish is not None:
            p = self._evaluations / self.spec.budget()
        if term.stagnation is not None:
            p = max(p, self._stall / term.stagnation)
        return float(min(max(p, 0.0), 1.0))

    # ------------------------------------------------------------------------------------------ state
    def state_dict(self) -> dict[str, Any]:
        """Complete state as plain data and numpy arrays (see ``gfstool.ga.checkpoint`` to save it).
        ``from_state_dict`` of it continues bit-identically to the uninterrupted run."""
        return {"format": STATE_FORMAT, "space": self.space.to_dict(), "spec": self.spec.model_dump(mode="json"),
                "population": self._pop.copy(), "costs": self._cost.copy(), "violations": self._viol.copy(),
                "pending": self._pending.copy(), **self._common_state(), "rng": self._rng.bit_generator.state}

    def _load_arrays(self, state: Mapping[str, Any]) -> None:
        self._pop = np.array(state["population"], dtype=float).reshape(-1, self.space.size)
        self._cost = np.array(state["costs"], dtype=float).reshape(-1)
        # states written before constraints and polish existed have neither
        self._viol = np.array(state.get("violations", np.zeros(self._cost.size)), dtype=float).reshape(-1)
        self._pending = np.array(state["pending"], dtype=bool).reshape(-1)

    @classmethod
    def from_state_dict(cls, state: Mapping[str, Any], repair: Repair | None = None) -> "GeneticAlgorithm":
        """Engine restored from ``state_dict()`` output; ``repair`` must be the same function as before."""
        if not isinstance(state, Mapping) or state.get("format") != STATE_FORMAT:
            raise SpecError(f"not a GA state (expected format {STATE_FORMAT!r})")
        self = cls._restore(state, repair, "GA", cls._load_arrays)
        if not (self._pop.shape[0] == self._cost.size == self._pending.size == self._viol.size):
            raise SpecError("invalid GA state: population, costs and pending disagree in length")
        return self
