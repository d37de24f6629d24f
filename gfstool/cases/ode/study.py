"""The generic closed-loop case (``case: ode``): tune a FIS controller on any plant written in YAML.

Spec sections (see docs/ode_case.md and examples/dc_motor.yaml)::

    case: ode
    plant:      an ODE plant (gfstool.plants.ode: states, inputs, params, derivatives, saturation, initial)
    fis:        the controller's FIS;  genome: what the GA tunes (its scales: are names for the wiring)
    controller:   (gfstool.cases.ode.control)
      type:     fis (default) | pid | fuzzy_pid (the F-4 case's FIS-scheduled PID)
      gains:    {name: value}              named constants for the expressions
      errors:   {c: {output, reference, derivative, n_filter, anti_windup, actuator, limit}}  error channels:
                the names c, dc, ic (default one channel e: e, de, ie); controller states, not plant states
      inputs:   {fis_input: expression}    of states, t, r, plant params, gains, scales, channel names
      outputs:  {plant_input: expression}  of the FIS outputs and the same names; then saturated by the plant
    reference:  {step: amplitude, at: 0} or {signal: expression of t and the params}
    sim:        the one sim: schema (gfstool.sim.closed_loop.SimSpec): method dop853 | rk45 | rk4 | euler | zoh
                | exact (the sampled controller on an affine plant, gfstool.sim.ode_exact),
                t_end (or horizon), control_dt: null (continuous) | sample period, dt (rk4/euler), rtol, atol
    cost:       {output: expression of states, terms: {metric: weight}, band, aggregate, bounds: {state: limit}}
    scenarios:  {name: {params: {...}, initial: {...}, reference: {...}}}   (default: one, 'nominal')
    ga:         the GA (gfstool.spec.ga)

The P x S closed loops run on the compiled engine (``gfstool.sim.ode_engine``; metrics there); a ``type: python``
plant on the numpy fixed-step loop ``gfstool.sim.lockstep``. A failed simulation (non-finite state or a
``cost.bounds`` limit exceeded) costs +inf.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal, Optional, Union

import numpy as np
from pydantic import Field, model_validator

from gfstool.cases.base import FORMATS, Case, GenomeProblem, Report, with_failures
from gfstool.cases.ode.control import CompiledController, ControllerSpec, Law, check_controller, vector_function
from gfstool.errors import SimulationError, SpecError
from gfstool.expr import Expr, compile_expr
from gfstool.fis.compiled import CompiledFis, FisParams, compile_fis
from gfstool.plants.ode import CompiledPlant, OdePlantSpec, PlantSpec, compile_plant
from gfstool.sim.closed_loop import SimSpec
from gfstool.sim.lockstep import LockstepResult, Tracker, lockstep
from gfstool.sim.ode_engine import (BASE_METRICS, OK, REASONS, EngineResult, OdeEngine, control_period, metrics,
                                   n_steps_of)
from gfstool.spec.base import StrictModel, field_error, validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.genome import GenomeSpec

Number = Union[float, str]
RESERVED = ("t", "r", "pi")
HEADER_KEY = "ode_scales"


class ReferenceSpec(StrictModel):
    """``step``: amplitude (number or expression of the params) from ``at`` s on; or ``signal``: r(t)."""

    step: Optional[Number] = None
    at: float = Field(default=0.0, ge=0)
    signal: Optional[str] = None

    @model_validator(mode="after")
    def _one(self) -> "ReferenceSpec":
        if (self.step is None) == (self.signal is None):
            raise ValueError("give exactly one of step: (an amplitude) and signal: (an expression of t)")
        return self


class CostSpec(StrictModel):
    """A weighted sum of tracking metrics of ``output`` (y; e = r - y), aggregated over the scenarios."""

    output: str
    terms: dict[str, float] = Field(min_length=1)
    band: float = Field(default=0.02, gt=0)
    band_mode: Literal["relative", "absolute"] = "relative"
    aggregate: Literal["mean", "max", "sum"] = "mean"
    bounds: dict[str, Number] = Field(default_factory=dict)


class ScenarioSpec(StrictModel):
    """One closed-loop run per individual: plant param overrides, initial-state overrides, a reference."""

    params: dict[str, float] = Field(default_factory=dict)
    initial: dict[str, Number] = Field(default_factory=dict)
    reference: Optional[ReferenceSpec] = None


def metric_names(plant: OdePlantSpec | Any) -> list[str]:
    return (list(BASE_METRICS) + [f"{k}.{u}" for k in ("effort", "energy") for u in plant.inputs]
            + [f"max_abs.{x}" for x in plant.states])


def _expr(text: Number, names: list[str], loc: tuple) -> Expr | None:
    if isinstance(text, (int, float)):
        return None
    try:
        return compile_expr(str(text), names)
    except SpecError as exc:
        raise field_error(loc, str(exc)) from None


class CaseSpec(StrictModel):
    """Top level of a ``case: ode`` experiment."""

    case: Literal["ode"]
    name: str = "ode"
    description: str = ""
    plant: PlantSpec
    fis: Optional[FisSpec] = None
    genome: Optional[GenomeSpec] = None
    ga: Optional[dict[str, Any]] = None
    controller: ControllerSpec
    reference: ReferenceSpec
    sim: SimSpec
    cost: CostSpec
    scenarios: dict[str, ScenarioSpec] = Field(default_factory=lambda: {"nominal": ScenarioSpec()})

    @property
    def scale_names(self) -> list[str]:
        return list(self.genome.scales) if self.genome is not None else []

    @model_validator(mode="after")
    def _check(self) -> "CaseSpec":
        pl = self.plant
        params = list(pl.params)
        ctl = self.controller
        if ctl.type == "pid":
            for key in ("fis", "genome"):
                if getattr(self, key) is not None:
                    raise field_error((key,), f"controller type pid has no FIS ({key}: is for types fis and "
                                      "fuzzy_pid); remove it")
        elif self.fis is None:
            raise field_error(("fis",), f"controller type {ctl.type} needs the fis: section")
        fis_out = [v.name for v in self.fis.outputs] if self.fis is not None and ctl.type == "fis" else []
        taken = {n: "plant state" for n in pl.states}
        taken.update({n: "plant input" for n in pl.inputs})
        taken.update({n: "plant param" for n in params})
        for kind, names in (("gains", list(ctl.gains)), ("scales", self.scale_names)):
            loc0 = ("controller", "gains") if kind == "gains" else ("genome", "scales")
            for n in names:
                if n in RESERVED or n in taken:
                    what = "reserved (t time, r the reference, pi)" if n in RESERVED else f"a {taken[n]} name"
                    raise field_error(loc0 + (n,), f"{n!r} is {what}")
                taken[n] = "gain" if kind == "gains" else "scale"
        for n in fis_out:
            if n in taken:
                raise field_error(("fis", "outputs"), f"FIS output {n!r} is also a {taken[n]} name")
        for n, v in ctl.gains.items():
            if not math.isfinite(v):
                raise field_error(("controller", "gains", n), f"gain {n} must be finite, got {v}")
        base = list(pl.states) + params + list(ctl.gains) + self.scale_names + ["t", "r"]
        _expr(self.cost.output, list(pl.states) + params + ["t"], ("cost", "output"))
        used = check_controller(self, taken, base, fis_out)
        for n in self.scale_names:
            if n not in used:
                raise field_error(("genome", "scales", n), f"scale {n!r} is not used by any controller "
                                  "expression")
        _expr(self.cost.output, list(pl.states) + params + ["t"], ("cost", "output"))
        known = metric_names(pl)
        for k, w in self.cost.terms.items():
            if k not in known:
                raise field_error(("cost", "terms", k), f"unknown metric {k!r}; metrics are {', '.join(known)}")
            if not (math.isfinite(w) and w >= 0):
                raise field_error(("cost", "terms", k), f"weight must be finite and >= 0, got {w}")
        for k, b in self.cost.bounds.items():
            if k not in pl.states:
                raise field_error(("cost", "bounds", k), f"unknown state {k!r}; states are {list(pl.states)}")
            _expr(b, params, ("cost", "bounds", k))
        if not self.scenarios:
            raise field_error(("scenarios",), "at least one scenario is needed (or leave scenarios: out)")
        refs = [(("reference",), self.reference)] + [
            (("scenarios", s, "reference"), sc.reference) for s, sc in self.scenarios.items() if sc.reference]
        for loc, ref in refs:
            if ref.signal is not None:
                _expr(ref.signal, params + ["t"], loc + ("signal",))
            else:
                _expr(ref.step, params, loc + ("step",))  # type: ignore[arg-type]
        for s, sc in self.scenarios.items():
            for p in sc.params:
                if p not in params:
                    raise field_error(("scenarios", s, "params", p), f"unknown plant param {p!r}; params are "
                                      f"{params}")
            for x, v in sc.initial.items():
                if x not in pl.states:
                    raise field_error(("scenarios", s, "initial", x), f"unknown state {x!r}; states are "
                                      f"{list(pl.states)}")
                _expr(v, params, ("scenarios", s, "initial", x))
        _check_sim(self.sim, params, isinstance(pl, OdePlantSpec))
        if self.sim.method == "exact":
            _check_exact(self)
        return self


def _check_sim(sim: SimSpec, params: list[str], compiled: bool) -> None:
    """What the unified ``sim:`` (gfstool.sim.closed_loop.SimSpec) means under case: ode."""
    if "t_end" not in sim.model_fields_set:
        raise field_error(("sim",), "give the simulated time: t_end (or horizon) in s, a number or an "
                          "expression of the plant params")
    if isinstance(sim.t_end, str):
        _expr(sim.t_end, params, ("sim", "t_end"))
    for key in ("exact_hold", "tail"):
        if key in sim.model_fields_set and getattr(sim, key) not in (False, "none"):
            raise field_error(("sim", key), f"sim.{key} is for case: cart (a FIS reading plant states directly); "
                              "case: ode integrates with dop853, rk45, rk4, euler, zoh or exact: remove it")
    if sim.method == "zoh" and sim.control_dt is not None:
        raise field_error(("sim", "control_dt"), "method zoh samples every dt; for another period use method: "
                          "dop853 with control_dt")
    if sim.method in ("rk4", "euler") and "dt" not in sim.model_fields_set:
        raise field_error(("sim", "dt"), f"method {sim.method} needs its fixed step dt (s)")
    if not compiled and sim.method not in ("rk4", "euler"):
        raise field_error(("sim", "method"), f"a python plant runs on the numpy fixed-step loop: method rk4 or "
                          f"euler, not {sim.method} (write the plant as type: ode for the adaptive methods)")


def _check_exact(spec: "CaseSpec") -> None:
    """``sim.method: exact`` needs a sampled controller, a plant and cost output proven affine
    (gfstool.sim.ode_affine) and step references that change on the control grid."""
    from gfstool.sim.ode_affine import nonaffine_parts

    sim = spec.sim
    if sim.control_dt is None:
        raise field_error(("sim", "control_dt"), "method exact holds a sampled controller: give its period "
                          "control_dt (s)")
    bad = nonaffine_parts(spec.plant, spec.cost.output)
    if bad:
        raise field_error(("sim", "method"), f"method exact needs a plant affine in its states and inputs and a "
                          f"cost output affine in the states (no t); not affine: {', '.join(bad)} (use dop853 "
                          "or rk4)")
    for where, ref in [(("reference",), spec.reference)] + [(("scenarios", k, "reference"), sc.reference)
                                                          for k, sc in spec.scenarios.items()]:
        if ref is None:
            continue
        if ref.signal is not None:
            raise field_error(where + ("signal",), "method exact needs step references (a signal changes "
                              "between samples); use dop853 or rk4")
        k = ref.at / sim.control_dt
        if abs(k - round(k)) > 1e-9 * max(1.0, k):
            raise field_error(where + ("at",), f"method exact: the step at {ref.at:g} s must fall on the control "
                              f"grid (a multiple of control_dt = {sim.control_dt:g} s)")


# ------------------------------------------------------------------------------------------ compiled


def _compact(a: Any) -> Any:
    """A per-simulation array that holds one value -> that float (cheaper in the hot loop)."""
    a = np.asarray(a, dtype=float)
    return float(a.flat[0]) if a.size and np.all(a == a.flat[0]) else a


def _value(v: Number, env: dict[str, float]) -> float:
    return float(v) if isinstance(v, (int, float)) else float(compile_expr(str(v), list(env))(env))


@dataclass
class Run:
    """One batch: metrics {name: (P, S)}, cost (P,), per-trace cost (P, S), the loop result (N = P S),
    and recorded y, r (K, P, S) when asked for."""

    metrics: dict[str, np.ndarray]
    trace_cost: np.ndarray
    cost: np.ndarray
    loop: EngineResult | LockstepResult
    y: np.ndarray | None = None
    r: np.ndarray | None = None
    fis_in: np.ndarray | None = None  # (K, P, S, n_in) the FIS inputs at the recorded steps
    u_of: Any = None  # (k, Y (N, n_out)) -> the saturated plant inputs (N, n_u) at recorded step k


class OdeLoop:
    """The compiled closed loop of a spec: plant, scenarios, wiring expressions, metrics and cost."""

    def __init__(self, spec: CaseSpec, engine: Literal["compiled", "numpy"] = "compiled"):
        """``engine``: ``compiled`` (gfstool.sim.ode_engine; a python plant always runs on ``numpy``, the
        fixed-step loop of gfstool.sim.lockstep, which the benchmark and the tests compare against)."""
        self.spec = spec
        self.use_engine = engine == "compiled" and isinstance(spec.plant, OdePlantSpec)
        if not self.use_engine and spec.sim.method not in ("rk4", "euler"):
            raise SpecError(f"sim.method {spec.sim.method}: the numpy loop has rk4 and euler")
        self.plant: CompiledPlant = compile_plant(spec.plant)
        pl = spec.plant
        self.states, self.inputs = tuple(pl.states), tuple(pl.inputs)
        self.param_names = list(self.plant.param_names)
        self.scenarios = list(spec.scenarios)
        S = len(self.scenarios)
        self.PS = np.zeros((S, len(self.param_names)))
        self.x0 = np.zeros((S, len(self.states)))
        self.u_lo = np.zeros((S, len(self.inputs)))
        self.u_hi = np.zeros((S, len(self.inputs)))
        self.bounds = np.full((S, len(self.states)), np.inf)
        self.refs: list[ReferenceSpec] = []
        for s, sc in enumerate(spec.scenarios.values()):
            p = self.plant.with_params(**sc.params) if sc.params else self.plant
            self.PS[s], self.u_lo[s], self.u_hi[s] = p.params, p.u_lo, p.u_hi
            env = dict(zip(self.param_names, map(float, p.params)))
            self.x0[s] = p.x0
            for x, v in sc.initial.items():
                self.x0[s, self.states.index(x)] = _value(v, env)
            for x, b in spec.cost.bounds.items():
                self.bounds[s, self.states.index(x)] = abs(_value(b, env))
            self.refs.append(sc.reference or spec.reference)
        horizons = {_value(spec.sim.t_end, dict(zip(self.param_names, map(float, row)))) for row in self.PS}
        if len(horizons) != 1:
            raise SpecError(f"sim.t_end = {spec.sim.t_end!r} differs between scenarios ({sorted(horizons)}); "
                            "the scenarios share one horizon")
        self.t_end = horizons.pop()
        if not (math.isfinite(self.t_end) and self.t_end > 0):
            raise SpecError(f"sim.t_end = {spec.sim.t_end!r} evaluates to {self.t_end}; it must be > 0 s")
        self.period = control_period(spec.sim)
        self.hold = 0
        try:
            if spec.sim.method in ("rk4", "euler"):
                n_steps_of(self.t_end, spec.sim.dt)
                if self.period is not None:
                    self.hold = n_steps_of(self.period, spec.sim.dt, "sim.control_dt", "sim.dt")
            if spec.sim.method == "exact":
                n_steps_of(self.t_end, self.period, "sim.t_end", "sim.control_dt")
        except SimulationError as exc:
            raise SpecError(str(exc)) from None
        names = list(self.states) + self.param_names
        base = names + list(spec.controller.gains) + spec.scale_names + ["t", "r"]
        # generated numpy functions; every user name becomes a slice of X (states), Y (FIS outputs), E (the
        # error channels' e, de, ie) or an entry of C (params, gains, scales: a float or an (N,) array)
        self.const_names = self.param_names + list(spec.controller.gains) + spec.scale_names
        self.control = CompiledController(spec, self.states, self.inputs, self.const_names, base)
        self.in_names, self.fis_out = self.control.in_names, self.control.fis_out
        rename = {x: f"X[:, {i}]" for i, x in enumerate(self.states)}
        rename.update({c: f"C[{k}]" for k, c in enumerate(self.const_names)})
        self.f_y = vector_function([spec.cost.output], names + ["t"], {k: v for k, v in rename.items()
                                                                        if k in names}, "X, t, C")

    # -------------------------------------------------------------------------------- one batch

    def run(self, fis: CompiledFis | None, params: FisParams | None, scales: dict[str, np.ndarray] | None = None,
            record: int = 0) -> Run:
        """P x S closed loops for the P individuals of ``params`` (``scales``: {name: (P,)}, default 1);
        ``fis``/``params`` None for a pid controller (P = 1)."""
        P, S = (params.size if params is not None else 1), len(self.scenarios)
        N = P * S
        if fis is not None and (fis.n_in != len(self.in_names) or [v.name for v in fis.spec.inputs] != self.in_names
                                or (self.control.type == "fis"
                                    and [v.name for v in fis.spec.outputs] != self.fis_out)):
            raise SpecError(f"FIS {fis.spec.name!r} has inputs {[v.name for v in fis.spec.inputs]} and outputs "
                            f"{[v.name for v in fis.spec.outputs]}; controller: wires {self.in_names} -> "
                            f"{self.fis_out}")
        rep = lambda a: np.repeat(np.asarray(a, dtype=float)[None], P, axis=0).reshape((N,) + np.shape(a)[1:])  # noqa: E731
        env0: dict[str, Any] = {n: rep(self.PS[:, k]) for k, n in enumerate(self.param_names)}
        env0.update({n: float(v) for n, v in self.spec.controller.gains.items()})
        scales = dict(scales or {})
        for n in self.spec.scale_names:
            v = np.broadcast_to(np.asarray(scales.get(n, 1.0), dtype=float), (P,))
            env0[n] = np.repeat(v, S)
        penv = {n: env0[n] for n in self.param_names}
        ref_fns = [self._reference(ref) for ref in self.refs]
        same_ref = all(r is self.refs[0] for r in self.refs)
        sidx = np.tile(np.arange(S), P)  # scenario of each simulation (N = P x S, individual-major)

        def reference(t: float) -> np.ndarray:
            if same_ref:
                return np.broadcast_to(ref_fns[0](t, penv), (N,))
            vals = np.stack([np.broadcast_to(f(t, penv), (N,)) for f in ref_fns])  # (S, N)
            return vals[sidx, np.arange(N)]

        u_lo, u_hi = rep(self.u_lo), rep(self.u_hi)

        C = [_compact(env0[c]) for c in self.const_names]
        f_y = self.f_y
        x0 = rep(self.x0)
        if self.use_engine:
            return self._run_engine(fis, params, env0, P, C, reference, x0, u_lo, u_hi, rep, record)
        law = Law(fis, params, C, env0, reference, u_lo, u_hi, (self.u_lo, self.u_hi), P, S,
                  log={} if record and fis is not None and self.control.type == "fis" else None)
        control, z0 = self.control.law(law, x0)

        rhs = self._rhs(env0, P, S)

        def output(t: float, X: np.ndarray) -> np.ndarray:
            return f_y(X, t, C)[:, 0]

        r_final = reference(self.t_end).copy()
        sim = self.spec.sim
        tracker = Tracker(output, reference, r_final, np.full(N, self.spec.cost.band), sim.dt,
                          held=self.hold > 0, band_relative=self.spec.cost.band_mode == "relative")
        loop = lockstep(rhs, control, x0, t_end=self.t_end, dt=sim.dt, method=sim.method,
                        hold=self.hold, bounds=rep(self.bounds), observe=tracker, record=record, z0=z0)
        m = {k: v.reshape(P, S) for k, v in tracker.metrics(self.states, self.inputs).items()}
        m["failed"] = loop.failed.reshape(P, S).astype(float)
        per = self.trace_cost(m)
        run = Run(m, per, self.aggregate(per), loop)
        if record:
            K = loop.t.shape[0]
            run.y = np.stack([output(t, loop.X[k]) for k, t in enumerate(loop.t)]).reshape(K, P, S)
            run.r = np.stack([reference(t) for t in loop.t]).reshape(K, P, S)
            if law.log:  # the FIS inputs of the last FIS call at or before each recorded step (a held control)
                times = np.array(sorted(law.log))
                tl = [float(times[max(int(np.searchsorted(times, t + 1e-12 * max(1.0, abs(t)))) - 1, 0)])
                      for t in loop.t]
                at = [(t,) + law.log[t] for t in tl]
                f_out = self.control.f_out
                run.fis_in = np.stack([a[4] for a in at]).reshape(K, P, S, -1)
                run.u_of = lambda k, Y: np.minimum(np.maximum(
                    f_out(at[k][1], Y, at[k][2], at[k][0], at[k][3], C), u_lo), u_hi)
        return run

    @cached_property
    def engine(self) -> OdeEngine:
        return OdeEngine(self)

    def _run_engine(self, fis, params, env0, P, C, reference, x0, u_lo, u_hi, rep, record) -> Run:
        """The compiled engine (gfstool.sim.ode_engine): every method, the controller in every stage or sampled."""
        S = len(self.scenarios)
        N = P * S
        y0 = self.f_y(x0, 0.0, C)[:, 0]
        r_final = np.array(reference(self.t_end), dtype=float)
        band = np.full(N, self.spec.cost.band)
        if self.spec.cost.band_mode == "relative":
            band = band * np.abs(r_final - y0)
        res, raw, quad = self.engine.run(fis, params, env0, P, band, r_final, rep(self.bounds), record)
        m = {k: v.reshape(P, S) for k, v in metrics(raw, quad, y0, r_final, band, self.t_end, self.states,
                                                    self.inputs).items()}
        m["failed"] = res.failed.reshape(P, S).astype(float)
        per = self.trace_cost(m)
        run = Run(m, per, self.aggregate(per), res)
        if record:
            K = res.t.shape[0]
            run.y = np.stack([self.f_y(res.X[k], t, C)[:, 0] for k, t in enumerate(res.t)]).reshape(K, P, S)
            run.r = np.stack([reference(t) for t in res.t]).reshape(K, P, S)
            if fis is not None and self.control.type == "fis":
                run.fis_in = res.fis_in.reshape(K, P, S, -1)
                f_out = self.control.f_out
                run.u_of = lambda k, Y: np.minimum(np.maximum(f_out(res.X[k], Y, res.E[k][:, 1:], res.t[k],
                                                                    res.E[k][:, 0], C), u_lo), u_hi)
        return run

    def _reference(self, ref: ReferenceSpec):
        if ref.signal is not None:
            e = compile_expr(ref.signal, self.param_names + ["t"])
            return lambda t, penv: e({**penv, "t": t})
        amp = ref.step
        e = None if isinstance(amp, (int, float)) else compile_expr(str(amp), self.param_names)
        at = ref.at

        def step(t: float, penv: dict) -> np.ndarray:
            a = float(amp) if e is None else e(penv)  # type: ignore[arg-type]
            return np.asarray(a if t >= at else 0.0 * np.asarray(a), dtype=float)
        return step

    def _rhs(self, env0: dict[str, Any], P: int, S: int):
        N = P * S
        if isinstance(self.spec.plant, OdePlantSpec):
            pl = self.spec.plant
            rename = {x: f"X[:, {i}]" for i, x in enumerate(self.states)}
            rename.update({u: f"U[:, {j}]" for j, u in enumerate(self.inputs)})
            rename.update({q: f"C[{k}]" for k, q in enumerate(self.param_names)})
            dn = list(self.states) + list(self.inputs) + self.param_names + ["t"]
            fn = vector_function([pl.derivatives[x] for x in self.states], dn, rename, "X, U, t, C")
            C = [_compact(env0[q]) for q in self.param_names]
            return lambda t, X, U: fn(X, U, t, C)
        f = self.plant.rhs_numpy
        groups = [(np.arange(N).reshape(P, S)[:, s], self.PS[s]) for s in range(S)]

        def rhs_py(t: float, X: np.ndarray, U: np.ndarray) -> np.ndarray:
            out = np.empty_like(X)
            for idx, p in groups:  # one call per scenario (its params), never per individual
                out[idx] = f(t, X[idx], U[idx], p)
            return out
        return rhs_py

    def trace_cost(self, m: dict[str, np.ndarray]) -> np.ndarray:
        total = np.zeros_like(m["iae"])
        for k, w in self.spec.cost.terms.items():
            if w:
                total = total + w * m[k]
        return np.where((m["failed"] > 0) | ~np.isfinite(total), np.inf, total)

    def aggregate(self, per: np.ndarray) -> np.ndarray:
        how = self.spec.cost.aggregate
        return per.max(axis=1) if how == "max" else per.sum(axis=1) if how == "sum" else per.mean(axis=1)


# ------------------------------------------------------------------------------------------- problem


class OdeProblem(GenomeProblem):
    """GA problem: genes -> FisParams + scales -> P x S closed loops -> cost (P,). Picklable (the spec only)."""

    def __init__(self, spec: CaseSpec):
        if spec.controller.type == "pid":
            raise SpecError("controller.type: a pid has no FIS to tune (its gains are not genes); tune a "
                            "fuzzy_pid, or see docs/ode_case.md for a GA-tuned fixed-gain PID")
        if spec.genome is None or spec.genome.is_empty:
            raise SpecError("genome: the spec has no genome section (what the GA tunes); see docs/ode_case.md")
        super().__init__(spec)

    @cached_property
    def loop(self) -> OdeLoop:
        return OdeLoop(self.spec)

    def run(self, X: np.ndarray, record: int = 0) -> Run:
        X = np.asarray(X, dtype=float)
        return self.loop.run(self.genome.compiled, self.genome.decode(X), self.genome.scales(X), record)

    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        run = self.run(X)
        out = {"cost": run.cost}
        for k in list(self.spec.cost.terms) + ["failed"]:
            out[k] = run.metrics[k].mean(axis=1)
        reason = run.loop.reason.reshape(run.trace_cost.shape)  # (P, S): a failed scenario's reason code
        return with_failures(out, **{REASONS[code]: (reason == code).any(axis=1) for code in REASONS if code != OK})

    def fis_header(self, x: np.ndarray) -> dict[str, Any]:
        sc = self.genome.scales(np.asarray(x, dtype=float)[None])
        return {"case": "ode", HEADER_KEY: {k: float(v[0]) for k, v in sc.items()}}


# ---------------------------------------------------------------------------------------------- case


def _num(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


class OdeCase(Case):
    name = "ode"

    def __init__(self, spec: CaseSpec, path: str = "<spec>"):
        self.spec = spec
        self.path = path
        self.loop = OdeLoop(spec)

    def problem(self) -> OdeProblem:
        return OdeProblem(self.spec)

    def scales_from(self, header: dict | None) -> tuple[dict[str, float], list[str]]:
        """Scale values for a simulation: the FIS header's ``ode_scales`` (a tuned run's), else 1."""
        names = self.spec.scale_names
        got = dict((header or {}).get(HEADER_KEY) or {})
        notes = []
        if names and not got:
            notes.append(f"scales {', '.join(names)} = 1 (no {HEADER_KEY} in the FIS header)")
        out = {}
        for n in names:
            try:
                out[n] = float(got.get(n, 1.0))
            except (TypeError, ValueError):
                raise SpecError(f"fis header: {HEADER_KEY}.{n} must be a number, got {got.get(n)!r}") from None
        return out, notes

    def run_fis(self, fis: FisSpec | None, scales: dict[str, float] | None = None, record: int = 0) -> Run:
        spec = fis if fis is not None else self.spec.fis
        sc = {k: np.array([v]) for k, v in (scales or {}).items()}
        if spec is None:  # a pid controller
            return self.loop.run(None, None, sc, record)
        c = compile_fis(spec)
        return self.loop.run(c, c.params(1), sc, record)

    def summary(self, run: Run, p: int = 0) -> dict[str, Any]:
        """JSON-able metrics of individual ``p``: cost, per-scenario metrics and failures."""
        sc = {}
        reasons = run.loop.reason.reshape(run.trace_cost.shape)
        t_fail = run.loop.t_fail.reshape(run.trace_cost.shape)
        for s, name in enumerate(self.loop.scenarios):
            d = {k: _num(v[p, s]) for k, v in run.metrics.items() if k not in ("failed", "settled")}
            d["settled"] = bool(run.metrics["settled"][p, s])
            d["failed"] = bool(run.metrics["failed"][p, s])
            d["cost"] = _num(run.trace_cost[p, s])
            if d["failed"]:
                d["failure"] = f"{REASONS[int(reasons[p, s])]} at t = {t_fail[p, s]:.6g} s"
            elif not d["settled"]:
                d["settling_time"] = None  # not a time: the run ends outside the band
                d["not_settled"] = (f"|r - y| = {run.metrics['final_error'][p, s]:.4g} > band "
                                    f"{run.metrics['band'][p, s]:.4g} at the horizon {self.loop.t_end:g} s"
                                    + (f"; the cost counts settling_time = {self.loop.t_end:g} s"
                                       if self.spec.cost.terms.get("settling_time") else ""))
            sc[name] = d
        return {"cost": _num(run.cost[p]), "aggregate": self.spec.cost.aggregate,
                "terms": dict(self.spec.cost.terms), "scenarios": sc}

    def _rows(self, columns: dict[str, dict[str, Any]]) -> list[list[Any]]:
        keys = ["cost"] + list(self.spec.cost.terms) + [k for k in ("iae", "overshoot", "settling_time",
                                                                      "final_error", "effort")
                                                         if k not in self.spec.cost.terms] + ["failed"]
        rows = []
        for k in keys:
            row: list[Any] = [k]
            for col in columns.values():
                v = col.get(k)
                if k == "settling_time" and col.get("settled") is False and not col.get("failed"):
                    v = "not settled"
                row.append("-" if v is None else ("yes" if v is True else "no" if v is False else v))
            rows.append(row)
        return rows

    def simulate(self, fis: FisSpec | None = None, controller: str | None = None, *,
                 fis_header: dict[str, Any] | None = None) -> Report:
        if controller not in (None, "fis"):
            raise SpecError(f"--controller {controller!r}: the ode case runs the spec's controller (controller.type: "
                            f"{self.spec.controller.type}; change it with --set controller.type=...), its FIS "
                            "from fis: or --fis FILE")
        scales, notes = self.scales_from(fis_header)
        run = self.run_fis(fis, scales)
        data = self.summary(run)
        data.update({"case": "ode", "name": self.spec.name, "fis": getattr(fis or self.spec.fis, "name", None), "scales": scales,
                     "sim": self._sim_data()})
        cols = {s: {**d} for s, d in data["scenarios"].items()}
        data["controller"] = self.spec.controller.type
        what = {"fis": f"FIS {data['fis']!r}", "fuzzy_pid": f"fuzzy PID (FIS {data['fis']!r})",
                "pid": "PID"}[data["controller"]]
        tables = [(f"{self.spec.name}: {what}, cost {_fmt_cost(data['cost'])} "
                   f"({self.spec.cost.aggregate} over {len(cols)} scenario(s))",
                   ["metric"] + list(cols), self._rows(cols))]
        fails = [f"{s}: {d['failure']}" for s, d in cols.items() if d.get("failure")]
        if fails:
            notes.append("failed: " + "; ".join(fails))
        unsettled = [f"{s}: {d['not_settled']}" for s, d in cols.items() if d.get("not_settled")]
        if unsettled:
            notes.append("not settled: " + "; ".join(unsettled))
        sim = self.spec.sim
        how = f"dt {sim.dt:g} s" if sim.method in ("rk4", "euler") else "exact hold" if sim.method == "exact" \
            else f"rtol {sim.rtol:g}, atol {sim.atol:g}"
        period = self.loop.period
        notes.append(f"cost = {' + '.join(f'{w:g} {k}' for k, w in self.spec.cost.terms.items())} per scenario "
                     f"(+inf on failure); {sim.method}, {how}, horizon {self.loop.t_end:g} s"
                     + (f", controller sampled every {period:g} s" if period else ", continuous controller"))
        return Report(data, tables, notes)

    def _sim_data(self) -> dict[str, Any]:
        sim = self.spec.sim
        d: dict[str, Any] = {"method": sim.method, "dt": sim.dt, "horizon": self.loop.t_end,
                             "control_dt": sim.control_dt}
        if sim.method not in ("rk4", "euler", "exact"):
            d.update(rtol=sim.rtol, atol=sim.atol)
        return d

    def after_tune(self, best: FisSpec, x: np.ndarray) -> Report:
        """The hand-written controller (spec fis:, scales 1) against the tuned one, per scenario."""
        prob = self.problem()
        before = self.summary(self.run_fis(None, {n: 1.0 for n in self.spec.scale_names}))
        after = self.summary(prob.run(np.asarray(x, dtype=float)[None]))
        cols = {}
        for s in self.loop.scenarios:
            cols[f"{s} before"] = before["scenarios"][s]
            cols[f"{s} tuned"] = after["scenarios"][s]
        b, a = before["cost"], after["cost"]
        gain = None if b is None or a is None or b == 0 else 1.0 - a / b
        data = {"before": before, "tuned": after, "scales": prob.fis_header(x)[HEADER_KEY],
                "improvement": gain}
        title = (f"{self.spec.name}: hand-written cost {_fmt_cost(b)} -> tuned {_fmt_cost(a)}"
                 + (f" ({100 * gain:.1f} % lower)" if gain is not None else ""))
        return Report(data, [(title, ["metric"] + list(cols), self._rows(cols))],
                      ["before: the spec's fis: with every scale = 1; tuned: the GA's best genome"])

    def supports_traces(self) -> bool:
        """Rule traces exist for a FIS that gives the plant inputs (not for a pid or a gain-scheduling FIS)."""
        return self.loop.control.type == "fis" and self.spec.fis is not None

    def trace_scenarios(self) -> list[str]:
        return list(self.loop.scenarios)

    def rule_traces(self, fis: FisSpec | None = None, fis_header: dict[str, Any] | None = None,
                    scenarios: list[str] | None = None, max_points: int = 20_000) -> list:
        """Rule activity at the control steps of each scenario (``gfstool.fis.explain.trace``); the recorded
        plant inputs are checked against the FIS outputs recomputed from the recorded FIS inputs."""
        from gfstool.fis.explain import trace

        spec = fis if fis is not None else self.spec.fis
        scales, _ = self.scales_from(fis_header)
        period = self.loop.period
        if period is not None:  # one row per control sample
            K = max(1, int(math.floor(self.loop.t_end / period + 1e-9)))
        else:
            K = int(round(self.loop.t_end / self.spec.sim.dt)) if self.spec.sim.method in ("rk4", "euler") \
                else max_points
        run = self.run_fis(spec, scales, record=min(K, max_points) if period is None else K)
        names = list(self.loop.scenarios)
        out = []
        for s, name in enumerate(names):
            if scenarios is not None and name not in scenarios:
                continue
            X, U = run.loop.X[:, s], run.loop.U[:, s]  # (K, n), (K, n_u)
            cols = {x: X[:, i] for i, x in enumerate(self.loop.states)}
            cols.update({"r": run.r[:, 0, s], "y": run.y[:, 0, s]})
            cols.update({u: U[:, j] for j, u in enumerate(self.loop.inputs)})
            tr = trace(spec, run.loop.t, run.fis_in[:, 0, s], scenario=name, columns={"t": run.loop.t, **cols})
            Y = np.repeat(tr.control[:, None, :], run.loop.X.shape[1], axis=1)  # every simulation: only s is read
            t_fail = run.loop.t_fail[s]  # a failed loop is frozen with u = 0 from then on: not checked
            live = [k for k in range(U.shape[0]) if not run.loop.t[k] >= t_fail]
            err = max((float(np.abs(run.u_of(k, Y[k])[s] - U[k]).max()) for k in live), default=0.0)
            tr.control_error = err
            out.append(tr)
        return out

    def responses(self, fis: FisSpec | None, scales: dict[str, float], points: int = 1500) -> Run:
        return self.run_fis(fis, scales, record=points)

    def plot(self, out_dir: str, fis: FisSpec | None = None, run_dir: str | None = None,
             formats: tuple[str, ...] = FORMATS) -> list[str]:
        from gfstool.plotting import ode_plots

        header = None
        if run_dir is not None:
            from gfstool.notation import read_header
            from gfstool.rundir import RunDir

            best = RunDir(run_dir).best_fis
            if best.exists():
                header = read_header(best.read_text())
        runs = self.figure_runs(fis, header, "tuned" if run_dir is not None else None)
        return ode_plots.case_figures(self, runs, out_dir, fis, run_dir, formats)

    def figure_runs(self, fis: FisSpec | None, header: dict[str, Any] | None = None,
                    label: str | None = None) -> dict[str, Run]:
        """Recorded responses for the figures: the hand-written controller (scales 1) and, with ``fis``, that
        FIS with the header's scales (labelled ``label``, default "FIS <name>")."""
        runs = {"hand-written": self.responses(None, {n: 1.0 for n in self.spec.scale_names})}
        if fis is not None:
            scales, _ = self.scales_from(header)
            runs[label or f"FIS {fis.name}"] = self.responses(fis, scales)
        return runs


def _fmt_cost(v: float | None) -> str:
    return "inf" if v is None else f"{v:.6g}"


def load_case(exp) -> OdeCase:
    try:
        spec = validate(CaseSpec, exp.data, exp.lines)
    except SpecError as exc:
        # gfstool.spec.base keeps the union tag of ``plant`` (type: ode|python) in the path of an error raised
        # by the plant's own model validator ('plant.ode.derivatives.i'); the YAML has no such key
        raise SpecError(re.sub(r"(: plant)\.(?:ode|python)(?=[.:\[])", r"\1", str(exc))) from None
    if spec.genome is not None:
        from gfstool.genome.template import build_genome

        build_genome(spec.genome, spec.fis, lines=exp.lines)  # errors name genome.<field> and the line
    if spec.ga is not None:
        from gfstool.spec.ga import GaSpec

        validate(GaSpec, spec.ga, exp.lines, ("ga",))
    try:
        return OdeCase(spec, exp.path)
    except SpecError as exc:  # a message that starts with a field path: add the file and line
        msg = str(exc)
        m = re.match(r"([a-z_]+(?:\.[A-Za-z_]\w*)*) ", msg)
        if m is None or ":" in m.group(1):
            raise
        raise SpecError(f"{exp.lines.where(tuple(m.group(1).split('.')))}: {msg}") from None


__all__ = ["CaseSpec", "OdeCase", "OdeLoop", "OdeProblem", "Run", "load_case", "metric_names"]
