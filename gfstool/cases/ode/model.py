"""The compiled closed loop of a ``case: ode`` spec (``OdeLoop``): plant, scenarios, wiring, metrics and
cost of P x S simulations. They run on the compiled engine (``gfstool.sim.ode_engine``; metrics there); a
``type: python`` plant on the numpy fixed-step loop ``gfstool.sim.lockstep``. A failed simulation
(non-finite state or a ``cost.bounds`` limit exceeded) costs +inf.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np

from gfstool.cases.ode.control import CompiledController, Law, vector_function
from gfstool.cases.ode.spec import OdeSpec, Number, ReferenceSpec
from gfstool.errors import SimulationError, SpecError
from gfstool.expr import compile_expr
from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.plants.ode import CompiledPlant, OdePlantSpec, compile_plant
from gfstool.sim.lockstep import LockstepResult, Tracker, lockstep
from gfstool.sim.ode_engine import EngineResult, OdeEngine, control_period, metrics, n_steps_of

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

    def __init__(self, spec: OdeSpec, engine: Literal["compiled", "numpy"] = "compiled"):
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
            record: int = 0, needed: Any = None) -> Run:
        """P x S closed loops for the P individuals of ``params`` (``scales``: {name: (P,)}, default 1);
        ``fis``/``params`` None for a pid controller (P = 1); ``needed``: the metric names the caller reads
        (None: all; the exact hold computes only those, the others are nan)."""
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
            return self._run_engine(fis, params, env0, P, C, reference, x0, u_lo, u_hi, rep, record, needed)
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

    def _run_engine(self, fis, params, env0, P, C, reference, x0, u_lo, u_hi, rep, record, needed=None) -> Run:
        """The compiled engine (gfstool.sim.ode_engine): every method, the controller in every stage or sampled."""
        S = len(self.scenarios)
        N = P * S
        y0 = self.f_y(x0, 0.0, C)[:, 0]
        r_final = np.array(reference(self.t_end), dtype=float)
        band = np.full(N, self.spec.cost.band)
        if self.spec.cost.band_mode == "relative":
            band = band * np.abs(r_final - y0)
        res, raw, quad = self.engine.run(fis, params, env0, P, band, r_final, rep(self.bounds), record,
                                         needed)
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


__all__ = ["OdeLoop", "Run"]
