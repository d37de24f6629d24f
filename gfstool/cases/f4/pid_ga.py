"""The ``pid_ga`` controller: PID gains ``(kp, ki, kd)`` as three genes, tuned by the spec's optimizer on the
spec's cost (the fixed-gain baseline beside the fuzzy PID)."""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property
from typing import Any

import numpy as np

from gfstool.cases.base import Problem
from gfstool.cases.f4.model import F4Case, compile_f4, costs_of, pid_config, simulate
from gfstool.cases.f4.spec import F4Spec, PidGaSpec
from gfstool.cases.f4.stability import closed_loop_radius
from gfstool.controllers.base import PidController
from gfstool.errors import SimulationError, SpecError
from gfstool.metrics.cost import WeightedCost, weighted_cost
from gfstool.ga.optimizers import make_optimizer
from gfstool.ga.space import GeneSpace
from gfstool.spec.fis import FisSpec
from gfstool.spec.ga import GaSpec


def pid_evaluator(case: F4Case, cost: WeightedCost, *, n_filter: float | None = None,
                  anti_windup: str = "clamp", engine: str = "auto") -> Callable[[np.ndarray], np.ndarray]:
    """``evaluate(gains (P, 3)) -> cost (P,)``: PID gains ``(kp, ki, kd)`` as genes (the ``pid_ga`` path).

    Fixed-gain loops that are unstable by their closed-loop spectral radius (> 1 + 1e-9, exact for plants
    without actuator limits) also get the cost's failure penalty, even if they have not yet left the
    divergence bound within the horizon.
    """
    cfg = pid_config(case, n_filter=n_filter, anti_windup=anti_windup)

    def evaluate(gains: np.ndarray) -> np.ndarray:
        g = np.asarray(gains, dtype=float)
        if g.ndim != 2 or g.shape[1] != 3:
            raise SimulationError(f"PID genes must be (P, 3), got {g.shape}")
        res = simulate(case, PidController(g[:, 0], g[:, 1], g[:, 2], cfg), g.shape[0], engine=engine)
        m = res.metrics()
        if not case.plant.limited:
            unstable = closed_loop_radius(case, g[:, 0], g[:, 1], g[:, 2], cfg) > 1 + 1e-9
            m = res.metrics(diverged=res.diverged | unstable)
        return weighted_cost(cost, m, {"sat_frac": res.sat_frac})

    return evaluate


class PidGaProblem(Problem):
    """The ``pid_ga`` controller ``name`` as a Problem: genes ``(kp, ki, kd)`` in the controller's bounds, cost
    (``pid_evaluator``) on its ``conditions``. Picklable (the spec travels, the evaluator is rebuilt). Its FIS
    (best.fis) is the same PID as a fuzzy PID: a Sugeno FIS whose one rule always fires with constant outputs
    ``gain / out_scale`` (``pid_fis``), so ``gfstool simulate --fis best.fis`` flies the tuned PID."""

    def __init__(self, spec: F4Spec, name: str = "pid_ga", *, engine: str | None = None):
        c = spec.controllers.get(name)
        if not isinstance(c, PidGaSpec):
            raise SpecError(f"the spec has no pid_ga controller {name!r}")
        self.spec, self.name, self.engine = spec, name, engine
        lo = [c.bounds[k][0] for k in GENES]
        hi = [c.bounds[k][1] for k in GENES]
        self.space = GeneSpace(np.array(lo), np.array(hi), names=GENES)

    def __getstate__(self) -> dict[str, Any]:
        return {k: self.__dict__[k] for k in ("spec", "name", "engine", "space")}

    @cached_property
    def controller(self) -> PidGaSpec:
        return self.spec.controllers[self.name]  # type: ignore[return-value]

    @cached_property
    def cost_name(self) -> str:
        return self.controller.cost or self.spec.selected_cost

    @cached_property
    def _evaluate(self) -> Callable[[np.ndarray], np.ndarray]:
        c = self.controller
        case = compile_f4(self.spec, conditions=c.conditions)
        return pid_evaluator(case, costs_of(self.spec)[self.cost_name], n_filter=c.n_filter,
                             anti_windup=c.anti_windup, engine=self.engine or self.spec.settings.engine)

    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        return {"cost": self._evaluate(np.asarray(X, dtype=float))}

    def repair(self, X: np.ndarray) -> np.ndarray:
        return np.array(X, dtype=float)  # every point of the box is a PID

    def initial(self) -> np.ndarray | None:
        return None

    def to_fis_spec(self, x: np.ndarray) -> FisSpec:
        return pid_fis(self.spec, np.asarray(x, dtype=float), self.name)

    def fis_header(self, x: np.ndarray) -> dict[str, Any]:
        return {"case": "f4", "controller": self.name, "cost": self.cost_name,
                "gains": {k: float(v) for k, v in zip(GENES, np.asarray(x, dtype=float))}}


def pid_fis(spec: F4Spec, gains: np.ndarray, name: str = "pid_ga") -> FisSpec:
    """The fixed PID ``gains (3,)`` as the fuzzy PID's FIS: 3 inputs (e, e_int, e_der) with one term covering
    the universe, one rule, constant Sugeno outputs ``gain / out_scale`` (the fuzzy PID then is this PID)."""
    scale = spec.fuzzy_pid.out_scale if spec.fuzzy_pid is not None else (1.0, 1.0, 1.0)
    outs = [{"name": k, "range": [0, 1], "terms": [{"name": "gain", "constant": [float(g) / s]}]}
            for k, g, s in zip(("Kp", "Ki", "Kd"), gains, scale)]
    return FisSpec.model_validate({
        "name": name, "type": "sugeno", "defuzzification": "wtaver",
        "inputs": [{"name": n, "range": [0, 1], "terms": [{"name": "all", "trap": [0, 0, 1, 1]}]}
                   for n in ("e", "e_int", "e_der")],
        "outputs": outs, "rules": [{"if": {"e": "all"}, "then": {"Kp": "gain", "Ki": "gain", "Kd": "gain"}}]})


def pid_ga_problem(spec: F4Spec, name: str = "pid_ga", *, engine: str | None = None
                   ) -> tuple[GeneSpace, Callable[[np.ndarray], np.ndarray]]:
    """``(GeneSpace, evaluate)`` of ``PidGaProblem`` (``evaluate(gains (P, 3)) -> cost (P,)``)."""
    problem = PidGaProblem(spec, name, engine=engine)
    return problem.space, problem._evaluate


def pid_ga_settings(spec: F4Spec, name: str = "pid_ga", seed: int | None = None) -> GaSpec:
    """The optimizer settings of the ``pid_ga`` controller ``name``: the spec's ``ga:`` section (its optimizer,
    constraints and polish) with the controller's ``population`` and ``generations``, and the seed ``seed``,
    else the controller's, else the section's."""
    c = spec.controllers[name]
    assert isinstance(c, PidGaSpec)
    base = spec.ga.model_dump() if spec.ga is not None else {}
    base.pop("composition", None)
    base["population"] = c.population
    base.setdefault("termination", {})
    base["termination"] = dict(base["termination"], generations=c.generations)
    base["seed"] = seed if seed is not None else (c.seed if c.seed is not None else base.get("seed", 1))
    return GaSpec.model_validate(base)


def tune_pid_ga(spec: F4Spec, name: str = "pid_ga", *, seed: int | None = None) -> tuple[np.ndarray, float, Any]:
    """Tune the ``pid_ga`` controller ``name``: ``(gains (3,), best cost, the Optimizer)``.

    ``PidGaProblem`` driven by the optimizer ``ga.optimizer`` names (``make_optimizer``, ask/tell, as
    ``gfstool.tune`` drives it) with ``pid_ga_settings``; the cost is the controller's ``cost`` or the spec's
    ``cost``. Fixed ``gains`` in the spec are returned as they are. The same genes through a run directory:
    ``gfstool tune SPEC --set train.controller=pid_ga`` (docs/f4.md).
    """
    problem = PidGaProblem(spec, name)
    c = problem.controller
    if c.gains is not None:
        g = np.asarray(c.gains, dtype=float)
        return g, float(problem.evaluate(g[None])["cost"][0]), None
    opt = make_optimizer(problem.space, pid_ga_settings(spec, name, seed), repair=problem.repair,
                         initial=problem.initial())
    opt.run(problem.evaluate)
    if opt.best_x is None:
        raise SimulationError(f"{name}: every PID the optimizer tried failed (unstable or never settled)")
    return np.asarray(opt.best_x, dtype=float), float(opt.best_cost), opt


GENES = ("kp", "ki", "kd")

__all__ = ["GENES", "PidGaProblem", "pid_evaluator", "pid_fis", "pid_ga_problem", "pid_ga_settings", "tune_pid_ga"]
