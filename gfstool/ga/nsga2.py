"""NSGA-II (Deb et al. 2002) for several objectives: pymoo's ``NSGA2`` driven through its ask/tell interface,
an ``Optimizer`` (``gfstool.ga.optimizer``: ask, tell, done, best_x, best_cost, ..., state_dict) like every other.

Usage::

    opt = Nsga2(space, spec, objectives=("Ts", "overshoot", "effort"))
    while not opt.done:
        X = opt.ask()                   # (n, G): the rows that need objectives
        opt.tell(F, V)                  # F (n, k) objectives, V (n,) or (n, m) constraint violations >= 0
    opt.front(), opt.best_x             # the Pareto front; the member the pick chose

Settings taken from ``GaSpec``: ``population`` (NSGA-II's population), ``termination.generations`` and
``seed``. Each generation evaluates ``population - composition.elites`` offspring, so a run spends exactly the
GA's budget ``spec.budget()`` (870 evaluations for the thesis's 20 x 50). Operators are pymoo's defaults for
NSGA-II: binary tournament on (constraint violation, rank, crowding), SBX (eta 15, p 0.9) and polynomial
mutation (eta 20) on every gene; integer genes are rounded and every genome then goes through ``repair``
before it is evaluated (the population holds the genomes as evaluated). Constraints: each violation column is
a pymoo inequality constraint ``G <= 0`` (pymoo's constrained domination: feasible first, then the smaller
total violation, Deb 2000) whatever ``spec.constraints`` says; a failed evaluation (a non-finite objective) gets
violation +inf in every column. ``target_cost``, ``stagnation`` and ``polish`` do not apply (SpecError).

Determinism: the initial population comes from a Generator of the seed's SeedSequence and pymoo gets its own
seed from the same SeedSequence; pymoo 0.6.2 draws only from the algorithm's ``random_state``. The state is the
pickled pymoo algorithm (with the offspring of the next generation already asked) beside its SHA-256; resume
checks the digest before unpickling.

Where it differs from the single-cost optimizers (the same attributes of ``StoredOptimizer`` hold it): ``tell``
takes objectives (n, k), ``best_cost`` is the picked front member's (k,) objectives, a history row has the fields
``history_fields`` (the front's size and per-objective columns instead of best / mean / median / worst), and
``run`` takes a Problem's evaluation dict (``objective.<name>`` and ``violation.<name>`` columns), (F, V) or F.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import io
import math
import pickle
import time
from types import SimpleNamespace
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from gfstool.errors import GfsError, SimulationError, SpecError
from gfstool.ga.optimizer import Repair, StoredOptimizer, apply_repair, check_space, fit_initial, seed_sequence
from gfstool.ga.space import GeneSpace
from gfstool.optional import require
from gfstool.pareto import Front, front_order, nondominated, pick
from gfstool.spec.base import validate
from gfstool.spec.ga import GaSpec
from gfstool.spec.objectives import Pick, parse_pick

STATE_FORMAT = "gfstool.nsga2.state/1"
BASE_FIELDS = ("generation", "evaluations", "elapsed_s", "failed", "feasible", "min_violation", "front")
#: history fields that are counts (ints in a row and in history.csv)
INT_FIELDS = ("generation", "evaluations", "failed", "feasible", "front")


def _pymoo():
    return require("pymoo", "moo", "several objectives (NSGA-II)")


def _problem(space: GeneSpace, k: int, m: int):
    from gfstool.ga._pymoo_problem import BoxProblem

    return BoxProblem(space.size, k, m, np.asarray(space.lower, float), np.asarray(space.upper, float))


class Nsga2(StoredOptimizer):
    """NSGA-II over ``space``: ``objectives`` names (k >= 2), ``constraints`` names of the violation columns
    (m; none: one column, the total violation); repair, initial and seed as for ``GeneticAlgorithm``;
    ``pick``: which front member is ``best_x`` (``knee`` or ``weights=...``)."""

    name = "nsga2"

    def __init__(self, space: GeneSpace, spec: GaSpec | None = None, objectives: Sequence[str] = ("f1", "f2"),
                 constraints: Sequence[str] = (), repair: Repair | None = None, initial: np.ndarray | None = None,
                 seed: int | np.random.SeedSequence | None = None, pick: str | Pick = "knee") -> None:
        self._setup(space, spec if spec is not None else GaSpec(), objectives, constraints, repair, pick)
        s_init, s_alg = seed_sequence(seed, self.spec.seed).spawn(2)
        P = self.spec.population
        X0 = self.space.sample(np.random.default_rng(s_init), P)
        if initial is not None:
            init = fit_initial(self.space, initial, P)
            X0[: init.shape[0]] = init
        X0 = self._repair(X0)
        from pymoo.algorithms.moo.nsga2 import NSGA2
        from pymoo.core.termination import NoTermination

        alg = NSGA2(pop_size=P, n_offsprings=P - self.spec.composition.elites, sampling=X0,
                    eliminate_duplicates=True)
        alg.setup(_problem(self.space, self.k, self.m), termination=NoTermination(),
                  seed=int(s_alg.generate_state(1, np.uint32)[0]), verbose=False)
        self._alg = alg
        self._gen = 0
        self._evaluations = 0
        self._history: list[SimpleNamespace] = []  # type: ignore[assignment]  # rows of history_fields
        self._done = False
        self._elapsed0 = 0.0
        self._t0 = time.perf_counter()
        self._set_best()
        self._infill = alg.ask()

    def _setup(self, space, spec, objectives, constraints, repair, pick_rule) -> None:
        _pymoo()
        check_space(space)
        self.objectives = tuple(str(o) for o in objectives)
        if len(self.objectives) < 2:
            raise SpecError(f"NSGA-II needs at least 2 objectives, got {len(self.objectives)}")
        term = spec.termination
        for what, bad in (("ga.termination.target_cost", term.target_cost is not None),
                          ("ga.termination.stagnation", term.stagnation is not None),
                          ("ga.polish", spec.polish is not None)):
            if bad:
                raise SpecError(f"{what} does not apply to several objectives (NSGA-II): remove it")
        if spec.population - spec.composition.elites < 1:
            raise SpecError("NSGA-II needs population - elites >= 1 offspring per generation")
        self.space, self.spec, self.repair = space, spec, repair
        self.constraint_names = tuple(str(c) for c in constraints) or ("violation",)
        self.pick = pick_rule if isinstance(pick_rule, Pick) else parse_pick(pick_rule, len(self.objectives))
        if self.pick.weights is not None and len(self.pick.weights) != len(self.objectives):
            raise SpecError(f"--pick {self.pick}: {len(self.pick.weights)} weight(s) for {len(self.objectives)} "
                            "objectives")
        self._polish_start = None

    @property
    def k(self) -> int:
        return len(self.objectives)

    @property
    def m(self) -> int:
        return len(self.constraint_names)

    def _repair(self, X: np.ndarray) -> np.ndarray:
        X = np.clip(np.asarray(X, dtype=float), self.space.lower, self.space.upper)
        X[:, self.space.integer] = np.round(X[:, self.space.integer])
        return apply_repair(self.repair, self.space, X)

    # ------------------------------------------------------------------------------------------ ask / tell
    def ask(self) -> np.ndarray:
        """(n, G) copy of the genomes that need objectives (idempotent until ``tell``)."""
        if self._done:
            raise GfsError("NSGA-II has finished; nothing to ask")
        return np.array(self._infill.get("X"), dtype=float).reshape(-1, self.space.size)

    def tell(self, costs: np.ndarray, violations: np.ndarray | None = None) -> None:
        """Record objectives ``costs`` (n, k) and violations (n,) or (n, m), >= 0 (default 0), for the rows of
        the last ``ask()``; survival; the next generation's offspring asked unless done. A row with a
        non-finite objective is a failed evaluation (violation +inf)."""
        if self._done:
            raise GfsError("NSGA-II has finished; nothing to tell")
        n = len(self._infill)
        F = np.asarray(costs, dtype=float)
        if F.shape != (n, self.k):
            raise SimulationError(f"tell() expected objectives of shape ({n}, {self.k}), got {F.shape}")
        if violations is None:
            V = np.zeros((n, self.m))
        else:
            V = np.asarray(violations, dtype=float).reshape(n, -1) if np.size(violations) == n * self.m else None
            if V is None:
                raise SimulationError(f"tell() expected violations of shape ({n},) or ({n}, {self.m}), "
                                      f"got {np.shape(violations)}")
        V = np.where(np.isnan(V), np.inf, np.maximum(V, 0.0))
        failed = ~np.isfinite(F).all(axis=1)
        V[failed] = np.inf
        F = np.where(np.isfinite(F), F, np.inf)
        from pymoo.core.evaluator import Evaluator
        from pymoo.problems.static import StaticProblem

        pop = self._infill  # its X are the genomes as evaluated (repaired when asked)
        Evaluator().eval(StaticProblem(self._alg.problem, F=F, G=V), pop)
        self._alg.tell(infills=pop)
        self._evaluations += n
        self._set_best()
        self._record(int(failed.sum()))
        if self._gen >= self.spec.termination.generations:
            self._done = True
            self._infill = None
            return
        self._gen += 1
        self._next_infill()

    def _next_infill(self) -> None:
        off = self._alg.ask()
        off.set("X", self._repair(off.get("X")))
        self._infill = off

    # ------------------------------------------------------------------------------------------ results
    def _pop_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pop = self._alg.pop
        X = np.asarray(pop.get("X"), dtype=float).reshape(-1, self.space.size)
        F = np.asarray(pop.get("F"), dtype=float).reshape(-1, self.k)
        G = np.asarray(pop.get("G"), dtype=float).reshape(-1, self.m)
        return X, F, G.sum(axis=1)

    def front(self) -> Front:
        """The population's Pareto front (its feasible non-dominated members; none feasible: the members of the
        least total violation), in ``front_order``, and the picked member."""
        X, F, V = self._pop_arrays()
        feas = np.flatnonzero(V <= 0)
        if feas.size:
            idx = feas[nondominated(F[feas])]
        else:
            vmin = V.min() if V.size else math.inf
            idx = np.flatnonzero(V == vmin) if math.isfinite(vmin) else np.array([], int)
            idx = idx[nondominated(F[idx])] if idx.size else idx
        idx = idx[front_order(F[idx])]
        # duplicates of one genome (pymoo removes most) would be one member twice
        _, first = np.unique(X[idx], axis=0, return_index=True)
        idx = idx[np.sort(first)]
        p = pick(F[idx], self.pick) if idx.size else -1
        return Front(X[idx].copy(), F[idx].copy(), V[idx].copy(), self.objectives, self.space.names, p,
                     str(self.pick))

    def _set_best(self) -> None:
        """The picked front member as the best so far (``StoredOptimizer``'s attributes; none before a tell)."""
        fr = self.front() if self._alg.pop is not None and len(self._alg.pop) else None
        if fr is None or fr.size == 0:
            self._best_x, self._best_viol = None, math.inf
            self._best_cost = np.full(self.k, math.inf)  # type: ignore[assignment]  # (k,): one per objective
        else:
            self._best_x, self._best_viol = fr.X[fr.picked].copy(), float(fr.V[fr.picked])
            self._best_cost = fr.F[fr.picked].copy()  # type: ignore[assignment]

    def _record(self, failed: int) -> None:
        X, F, V = self._pop_arrays()
        fr = self.front()
        ok = np.isfinite(V)
        best = fr.F[fr.picked] if fr.size else np.full(self.k, math.nan)
        row = (float(self._gen), float(self._evaluations), self.elapsed_s, float(failed),
               float((V <= 0).sum()), float(V[ok].min()) if ok.any() else math.inf, float(fr.size),
               *(float(v) for v in (fr.F.min(axis=0) if fr.size else np.full(self.k, math.nan))),
               *(float(v) for v in best))
        self._history.append(self._row(row))

    def _row(self, values: Sequence[float]) -> SimpleNamespace:
        return SimpleNamespace(**{f: (int(v) if f in INT_FIELDS else float(v))
                                  for f, v in zip(self.history_fields, values)})

    @property
    def population(self) -> np.ndarray:
        """(P, G) copy of the surviving population (genomes as evaluated); (0, G) before the first tell."""
        if self._alg.pop is None or len(self._alg.pop) == 0:
            return np.empty((0, self.space.size))
        return self._pop_arrays()[0]

    @property
    def costs(self) -> np.ndarray:
        """(P, k) objectives of ``population``."""
        if self._alg.pop is None or len(self._alg.pop) == 0:
            return np.empty((0, self.k))
        return self._pop_arrays()[1]

    @property
    def best_cost(self) -> np.ndarray:  # type: ignore[override]
        """(k,) objectives of the picked front member (+inf before any evaluation)."""
        return self._best_cost.copy()  # type: ignore[attr-defined]

    @property
    def progress(self) -> float:
        """Evaluated generations over generations + 1; 1.0 once done."""
        if self._done:
            return 1.0
        return float(min(len(self._history) / (self.spec.termination.generations + 1), 1.0))

    @property
    def history_fields(self) -> tuple[str, ...]:
        """generation ... front (the front's size), then ``<objective>_min`` (the least value on the front)
        and ``<objective>_pick`` (the picked member's) per objective."""
        return BASE_FIELDS + tuple(f"{o}_min" for o in self.objectives) + tuple(f"{o}_pick" for o in self.objectives)

    def _values(self, row: SimpleNamespace) -> list[float]:
        return [float(getattr(row, f)) for f in self.history_fields]

    def history_array(self) -> np.ndarray:
        """(n_generations, len(history_fields)) float array."""
        return np.array([self._values(r) for r in self._history], dtype=float).reshape(-1, len(self.history_fields))

    def history_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.history_fields)
        for r in self._history:
            w.writerow([getattr(r, f) if f in INT_FIELDS else
                        (round(getattr(r, f), 3) if f == "elapsed_s" else repr(getattr(r, f)))
                        for f in self.history_fields])
        return buf.getvalue()

    # ------------------------------------------------------------------------------------------ state
    def state_dict(self) -> dict[str, Any]:
        """Complete state: settings as plain data, the pymoo algorithm and the asked offspring pickled
        (base64) with the SHA-256 of the pickle. ``from_state_dict`` continues bit-identically."""
        blob = pickle.dumps((self._alg, self._infill), protocol=4)
        return {
            "format": STATE_FORMAT,
            "space": self.space.to_dict(),
            "spec": self.spec.model_dump(mode="json"),
            "objectives": list(self.objectives),
            "constraints": list(self.constraint_names),
            "pick": str(self.pick),
            "pymoo_version": _pymoo().__version__,
            "algorithm": base64.b64encode(blob).decode("ascii"),
            "algorithm_sha256": hashlib.sha256(blob).hexdigest(),
            "generation": self._gen,
            "evaluations": self._evaluations,
            "history": [self._values(r) for r in self._history],
            "done": self._done,
            "elapsed_s": self.elapsed_s,
        }

    @classmethod
    def from_state_dict(cls, state: Mapping[str, Any], repair: Repair | None = None,
                        pick: str | Pick | None = None) -> "Nsga2":
        """Optimizer restored from ``state_dict()``; ``repair`` must be the one used before; ``pick`` replaces
        the recorded pick (it chooses best_x only; the search is unchanged)."""
        if not isinstance(state, Mapping) or state.get("format") != STATE_FORMAT:
            raise SpecError(f"not an NSGA-II state (expected format {STATE_FORMAT!r})")
        self = cls.__new__(cls)
        try:
            self._setup(GeneSpace.from_dict(state["space"]), validate(GaSpec, state["spec"]), state["objectives"],
                        state["constraints"], repair, pick if pick is not None else state["pick"])
            blob = base64.b64decode(state["algorithm"].encode("ascii"), validate=True)
            if hashlib.sha256(blob).hexdigest() != state["algorithm_sha256"]:
                raise SpecError("invalid NSGA-II state: the pickled algorithm fails its SHA-256 check")
            self._gen = int(state["generation"])
            self._evaluations = int(state["evaluations"])
            self._history = [self._row([float(v) for v in r]) for r in state["history"]]
            self._done = bool(state["done"])
            self._elapsed0 = float(state["elapsed_s"])
            self._t0 = time.perf_counter()
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            if isinstance(exc, SpecError):
                raise
            raise SpecError(f"invalid NSGA-II state: {type(exc).__name__}: {exc}") from None
        try:
            self._alg, self._infill = pickle.loads(blob)
        except Exception as exc:  # noqa: BLE001 - any unpickling failure means the same thing here
            raise SpecError(f"cannot restore the NSGA-II state (written with pymoo {state.get('pymoo_version')}, "
                            f"this is pymoo {_pymoo().__version__}): {type(exc).__name__}: {exc}") from None
        self._set_best()  # of the restored population, under the (possibly new) pick
        return self

    def run(self, fn: Callable[[np.ndarray], Any], executor: Any = None,
            callback: Callable[["Nsga2", Any], None] | None = None) -> "Nsga2":
        """Ask/evaluate/tell until done (``Optimizer.run``); ``fn(X)`` returns (F (n, k), V), F, or a Problem's
        evaluation dict (its ``objective.<name>`` and ``violation.<name>`` columns, ``gfstool.pareto.tell_args``);
        ``executor.map_chunks(fn, X)`` is used when given; ``callback(self, result)`` after every tell."""
        from gfstool.pareto import tell_args

        while not self._done:
            X = self.ask()
            out = executor.map_chunks(fn, X) if executor is not None else fn(X)
            if isinstance(out, Mapping):
                self.tell(*tell_args(self, out))
            elif isinstance(out, tuple):
                self.tell(*out)
            else:
                self.tell(out)
            if callback is not None:
                callback(self, out)
        return self


def is_state(state: Any) -> bool:
    """True for an NSGA-II state (a checkpoint's content)."""
    return isinstance(state, Mapping) and state.get("format") == STATE_FORMAT
