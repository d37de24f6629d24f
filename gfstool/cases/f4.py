"""F-4 pitch-attitude hold (thesis chapter 3): the closed loop over population x flight conditions.

Loop (every array ``(P, S)``; ``k = 0 .. T-1``, ``t_k = k dt``):
``y_k = C x_k``, ``e_k = r - y_k``, ``u_k = actuate(controller(e_k), u_{k-1})``, ``x_{k+1} = A x_k + B u_k``.
The controller samples and holds at ``dt``; the plant is the exact ZOH discretization, so the only
approximation is the sampling itself. Unity feedback, step reference ``r`` (1 degree) at ``t = 0``.

Choice of ``dt = 0.003 s`` (default): the author's C code produced one output and one controller update every
15 s / 5000 = 0.003 s, holding u between updates (its rk8pd integration inside each interval was exact to
1e-10, which our ZOH matrices are too). Keeping the same sample rate keeps the controller the thesis tuned:
with derivative gains up to 10 a backward difference at a coarser step is a different controller. The
horizon defaults to the C code's 15 s and is a setting (the root-locus check needs ~60 s, since Ts ~ 23.5 s).

Divergence: a trace diverges when y is non-finite or ``|y| > divergence_bound`` (default 1000 deg, the C
code's kick-out); its states are frozen at 0 from then on so the batch stays finite; its metrics are +inf.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import Field, model_validator

from gfstool.controllers.base import Controller, GainController, PidController, ScheduledPidController
from gfstool.controllers.fuzzy_pid import FuzzyGains, mimo_arrangement, three_fis_arrangement
from gfstool.controllers.pid import PidConfig, as_ps
from gfstool.errors import SimulationError, SpecError
from gfstool.metrics.cost import CostSpec, WeightedCost, weighted_cost
from gfstool.metrics.step import StepMetrics, step_metrics
from gfstool.plants.linear import LinearPlant, LinearPlantSpec, compile_linear
from gfstool.fis import FisParams, compile_fis
from gfstool.spec.base import StrictModel, validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import load_yaml

# --------------------------------------------------------------------------------------------- spec


class F4Settings(StrictModel):
    """Simulation settings. ``dt``, ``horizon`` in s; ``reference`` and ``divergence_bound`` in degrees.

    ``final_value``: the steady-state value the metrics are relative to: ``last`` sample (``step_info`` on a
    time series, and the author's C code) or the ``reference`` (a response that settles fast to the wrong
    value then has an undefined, +inf, settling time instead of a good one).
    """

    dt: float = Field(default=0.003, gt=0)
    horizon: float = Field(default=15.0, gt=0)
    reference: float = 1.0
    divergence_bound: float = Field(default=1000.0, gt=0)
    final_value: Literal["last", "reference"] = "last"

    @model_validator(mode="after")
    def _steps(self) -> F4Settings:
        if self.horizon < 2 * self.dt:
            raise ValueError("horizon must cover at least two control steps")
        if self.reference == 0 or not math.isfinite(self.reference):
            raise ValueError("reference must be a nonzero number")
        return self


class GainControllerSpec(StrictModel):
    """Unity feedback through a pure gain ``u = k e``."""

    type: Literal["gain"]
    k: float
    description: str = ""


class PidControllerSpec(StrictModel):
    """Unity-feedback parallel PID; see ``gfstool.controllers.pid`` for the discretization."""

    type: Literal["pid"]
    kp: float
    ki: float
    kd: float
    n_filter: float | None = Field(default=None, gt=0)
    anti_windup: Literal["none", "clamp", "backcalc"] = "clamp"
    tracking_time: float | None = Field(default=None, gt=0)
    description: str = ""


ControllerSpec = Annotated[Union[GainControllerSpec, PidControllerSpec], Field(discriminator="type")]


class PidGaSpec(StrictModel):
    """PID gains as three genes ``(kp, ki, kd)`` tuned on ``cost`` over ``conditions``."""

    bounds: dict[Literal["kp", "ki", "kd"], tuple[float, float]] = {"kp": (0, 20), "ki": (0, 5), "kd": (0, 10)}
    cost: str = "modified"
    conditions: list[str] = ["approach"]
    n_filter: float | None = Field(default=None, gt=0)
    anti_windup: Literal["none", "clamp", "backcalc"] = "clamp"

    @model_validator(mode="after")
    def _bounds(self) -> PidGaSpec:
        if set(self.bounds) != {"kp", "ki", "kd"}:
            raise ValueError("bounds needs kp, ki and kd")
        for k, (lo, hi) in self.bounds.items():
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"bounds.{k} must be finite [lo, hi] with lo <= hi")
        return self


class FuzzyPidSpec(StrictModel):
    """Fuzzy gain scheduling. ``arrangement: mimo`` takes ``fis`` (3 inputs e, e_int, e_der -> 3 outputs Kp,
    Ki, Kd); ``arrangement: three`` takes ``fis_kp`` (e -> Kp), ``fis_ki`` ((e, e_int) -> Ki) and ``fis_kd``
    ((e, e_der) -> Kd). Signals enter as ``(v + in_offset) / in_scale``; outputs are scaled by ``out_scale``."""

    arrangement: Literal["mimo", "three"]
    fis: FisSpec | None = None
    fis_kp: FisSpec | None = None
    fis_ki: FisSpec | None = None
    fis_kd: FisSpec | None = None
    in_offset: float = 2.5
    in_scale: float = Field(default=5.0, gt=0)
    out_scale: tuple[float, float, float] = (20.0, 5.0, 10.0)
    n_filter: float | None = Field(default=None, gt=0)
    anti_windup: Literal["none", "clamp", "backcalc"] = "clamp"

    @model_validator(mode="after")
    def _shape(self) -> FuzzyPidSpec:
        want = {"mimo": {"fis": (3, 3)}, "three": {"fis_kp": (1, 1), "fis_ki": (2, 1), "fis_kd": (2, 1)}}
        need = want[self.arrangement]
        for key in ("fis", "fis_kp", "fis_ki", "fis_kd"):
            f = getattr(self, key)
            if key not in need:
                if f is not None:
                    raise ValueError(f"{key} is not used by arrangement {self.arrangement!r}")
                continue
            if f is None:
                raise ValueError(f"arrangement {self.arrangement!r} needs {key}")
            n_in, n_out = need[key]
            if (len(f.inputs), len(f.outputs)) != (n_in, n_out):
                raise ValueError(f"{key} must have {n_in} input(s) and {n_out} output(s), "
                                 f"got {len(f.inputs)} and {len(f.outputs)}")
        return self


class F4Spec(StrictModel):
    """The ``specs/f4.yaml`` document (the fuzzy-PID GA section is to come with ``gfstool.genome``)."""

    case: Literal["f4"]
    description: str = ""
    settings: F4Settings = F4Settings()
    conditions: dict[str, LinearPlantSpec] = Field(min_length=1)
    controllers: dict[str, ControllerSpec] = {}
    costs: dict[str, CostSpec] = {}
    pid_ga: PidGaSpec | None = None
    fuzzy_pid: FuzzyPidSpec | None = None

    @model_validator(mode="after")
    def _refs(self) -> F4Spec:
        if self.pid_ga is not None:
            if self.pid_ga.cost not in self.costs:
                raise ValueError(f"pid_ga.cost {self.pid_ga.cost!r} is not one of costs: {sorted(self.costs)}")
            for c in self.pid_ga.conditions:
                if c not in self.conditions:
                    raise ValueError(f"pid_ga.conditions: unknown condition {c!r}")
        return self


def load_f4(path: str | Path) -> F4Spec:
    """Load and validate an F-4 spec; errors name ``file:line: field.path``."""
    data, lines = load_yaml(path)
    return validate(F4Spec, data, lines)


# ------------------------------------------------------------------------------------------ compiled


@dataclass(frozen=True, eq=False)
class F4Case:
    """Compiled closed-loop setup: discrete plants for ``S`` conditions and the sample times ``t (T,)``."""

    plant: LinearPlant
    t: np.ndarray
    reference: float
    divergence_bound: float
    final_value: str = "last"

    @property
    def names(self) -> tuple[str, ...]:
        return self.plant.names

    @property
    def dt(self) -> float:
        return self.plant.dt


def compile_f4(spec: F4Spec, *, conditions: Sequence[str] | None = None, dt: float | None = None,
               horizon: float | None = None) -> F4Case:
    """Discretize the chosen conditions (default all, in spec order); ``dt``/``horizon`` override settings."""
    st = spec.settings
    dt = st.dt if dt is None else dt
    horizon = st.horizon if horizon is None else horizon
    names = list(spec.conditions) if conditions is None else list(conditions)
    for n in names:
        if n not in spec.conditions:
            raise SpecError(f"unknown F-4 condition {n!r}; known: {', '.join(spec.conditions)}")
    plant = compile_linear({n: spec.conditions[n] for n in names}, dt)
    if not plant.strictly_proper:
        raise SimulationError("the closed loop needs strictly proper plants (D = 0): no algebraic loop")
    n_steps = int(round(horizon / dt))
    if n_steps < 1 or not math.isclose(n_steps * dt, horizon, rel_tol=1e-9, abs_tol=1e-12):
        raise SpecError(f"horizon {horizon} s is not a whole number of control steps of {dt} s")
    t = np.arange(n_steps + 1) * dt
    t.setflags(write=False)
    return F4Case(plant, t, float(st.reference), float(st.divergence_bound), st.final_value)


# ------------------------------------------------------------------------------------------ simulate


@dataclass(frozen=True, eq=False)
class SimResult:
    """Closed-loop traces: ``y``, ``u`` (applied input) ``(P, S, T)``; ``diverged (P, S)``;
    ``sat_frac (P, S)`` fraction of samples the applied input sat on a limit or differed from the command."""

    names: tuple[str, ...]
    t: np.ndarray
    y: np.ndarray
    u: np.ndarray
    diverged: np.ndarray
    sat_frac: np.ndarray
    reference: float
    final_value: str = "last"

    def metrics(self, **kw: Any) -> StepMetrics:
        """Step metrics ``(P, S)`` (``control.step_info`` definitions; FV per the case's ``final_value``
        setting unless ``final_value=`` is given)."""
        if "final_value" not in kw and self.final_value == "reference":
            kw["final_value"] = self.reference
        kw.setdefault("diverged", self.diverged)
        return step_metrics(self.y, self.t, ref=self.reference, u=self.u, **kw)


def simulate(case: F4Case, controller: Controller, P: int) -> SimResult:
    """Run ``P`` individuals on every condition of ``case`` in lockstep."""
    plant = case.plant
    S, T = plant.n_conditions, case.t.shape[0]
    r = case.reference
    x = plant.initial_state(P)
    ys = np.empty((P, S, T))
    us = np.empty((P, S, T))
    limited = np.zeros((P, S))
    div = np.zeros((P, S), dtype=bool)
    u_prev = np.zeros((P, S))
    y = plant.output(x)
    state = controller.init(r - y)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(T):
            y = plant.output(x)
            bad = ~np.isfinite(y) | (np.abs(y) > case.divergence_bound)
            if bad.any():
                div |= bad
                x = np.where(div[..., None], 0.0, x)
            ys[..., k] = y
            e = r - np.where(div, 0.0, y)
            u_cmd, state = controller.step(state, e)
            u = plant.actuate(u_cmd, u_prev)
            u = np.where(div | ~np.isfinite(u), 0.0, u)
            state = controller.track(state, u)
            limited += (u != u_cmd) | (u <= plant.u_lo) | (u >= plant.u_hi)
            us[..., k] = u
            u_prev = u
            x = np.einsum("snm,psm->psn", plant.Ad, x) + plant.Bd * u[..., None]
    return SimResult(plant.names, case.t, ys, us, div, limited / T, r, case.final_value)


# ------------------------------------------------------------------------------------- controllers


def pid_config(case: F4Case, *, n_filter: float | None = None, anti_windup: str = "clamp",
               tracking_time: float | None = None) -> PidConfig:
    """PID settings at the case's ``dt`` with the plant's saturation as the anti-windup limits."""
    return PidConfig(case.dt, n_filter, anti_windup, tracking_time,  # type: ignore[arg-type]
                     np.asarray(case.plant.u_lo), np.asarray(case.plant.u_hi))


def named_controller(spec: F4Spec, name: str, case: F4Case) -> Controller:
    """One of ``spec.controllers`` bound to the case's step and limits."""
    if name not in spec.controllers:
        raise SpecError(f"unknown controller {name!r}; known: {', '.join(spec.controllers)}")
    c = spec.controllers[name]
    if isinstance(c, GainControllerSpec):
        return GainController(c.k)
    return PidController(c.kp, c.ki, c.kd, pid_config(case, n_filter=c.n_filter, anti_windup=c.anti_windup,
                                                      tracking_time=c.tracking_time))


def fuzzy_pid_controller(fz: FuzzyPidSpec, case: F4Case,
                         params: FisParams | Sequence[FisParams | None] | None = None) -> ScheduledPidController:
    """The FIS-backed gain-scheduled PID of ``fz``. ``params``: one ``FisParams`` (mimo) or three (kp, ki, kd),
    each with ``P`` individuals or 1; None uses the spec's own FIS parameters."""
    if fz.arrangement == "mimo":
        if params is not None and not isinstance(params, FisParams):
            raise SimulationError("the mimo arrangement takes one FisParams")
        blocks = mimo_arrangement(compile_fis(fz.fis), params)  # type: ignore[arg-type]
    else:
        ps = (None, None, None) if params is None else tuple(params)  # type: ignore[arg-type]
        blocks = three_fis_arrangement(compile_fis(fz.fis_kp), compile_fis(fz.fis_ki),  # type: ignore[arg-type]
                                       compile_fis(fz.fis_kd), ps)  # type: ignore[arg-type]
    gains = FuzzyGains(blocks, fz.in_offset, fz.in_scale, fz.out_scale)
    return ScheduledPidController(gains, pid_config(case, n_filter=fz.n_filter, anti_windup=fz.anti_windup))


def costs_of(spec: F4Spec) -> dict[str, WeightedCost]:
    """The spec's named costs, compiled."""
    return {n: c.compile(n) for n, c in spec.costs.items()}


def evaluate_cost(result: SimResult, cost: WeightedCost) -> np.ndarray:
    """Cost ``(P,)`` of a simulation result."""
    return weighted_cost(cost, result.metrics(), {"sat_frac": result.sat_frac})


def closed_loop_radius(case: F4Case, kp, ki, kd, cfg: PidConfig) -> np.ndarray:
    """Spectral radius ``(P, S)`` of the sampled linear loop with a fixed PID (no limits): > 1 is unstable.

    Augmented state ``[x, e_int, e_prev, e_der]``; exact for ``anti_windup`` without active limits.
    """
    pl = case.plant
    S, n = pl.n_conditions, pl.n_states
    P = np.shape(np.asarray(kp))[0] if np.ndim(kp) else 1
    kp, ki, kd = (as_ps(g, (P, S)) for g in (kp, ki, kd))
    dt = cfg.dt
    # e = -C x (the reference only shifts the fixed point). Derivative: e_der' = a e_der + b (e - e_prev).
    a, b = (0.0, 1.0 / dt) if cfg.n_filter is None else (1 / (1 + cfg.n_filter * dt), cfg.n_filter / (1 + cfg.n_filter * dt))
    m = n + 3
    M = np.zeros((P, S, m, m))
    C = pl.Cd[None]  # (1, S, n)
    # u = kp e + ki (ei + dt e) + kd (a ed + b (e - ep)), e = -C x
    gx = -(kp + ki * dt + kd * b)[..., None] * C  # (P, S, n)
    gi, gp, gd = ki, -kd * b, kd * a
    B = pl.Bd[None]
    M[..., :n, :n] = pl.Ad[None] + B[..., :, None] * gx[..., None, :]
    M[..., :n, n] = B * gi[..., None]
    M[..., :n, n + 1] = B * gp[..., None]
    M[..., :n, n + 2] = B * gd[..., None]
    M[..., n, :n] = -dt * C
    M[..., n, n] = 1.0
    M[..., n + 1, :n] = -C
    M[..., n + 2, :n] = -b * C
    M[..., n + 2, n + 1] = -b
    M[..., n + 2, n + 2] = a
    return np.abs(np.linalg.eigvals(M)).max(axis=-1)


def pid_evaluator(case: F4Case, cost: WeightedCost, *, n_filter: float | None = None,
                  anti_windup: str = "clamp") -> Callable[[np.ndarray], np.ndarray]:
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
        res = simulate(case, PidController(g[:, 0], g[:, 1], g[:, 2], cfg), g.shape[0])
        m = res.metrics()
        if not case.plant.limited:
            unstable = closed_loop_radius(case, g[:, 0], g[:, 1], g[:, 2], cfg) > 1 + 1e-9
            m = res.metrics(diverged=res.diverged | unstable)
        return weighted_cost(cost, m, {"sat_frac": res.sat_frac})

    return evaluate


def pid_ga_problem(spec: F4Spec) -> tuple[Any, Callable[[np.ndarray], np.ndarray]]:
    """``(GeneSpace, evaluate)`` for ``spec.pid_ga``; the GA wiring is left to the caller."""
    from gfstool.ga.space import GeneSpace

    if spec.pid_ga is None:
        raise SpecError("the spec has no pid_ga section")
    ga = spec.pid_ga
    case = compile_f4(spec, conditions=ga.conditions)
    lo = [ga.bounds[k][0] for k in ("kp", "ki", "kd")]
    hi = [ga.bounds[k][1] for k in ("kp", "ki", "kd")]
    space = GeneSpace(np.array(lo), np.array(hi), names=("kp", "ki", "kd"))
    cost = costs_of(spec)[ga.cost]
    return space, pid_evaluator(case, cost, n_filter=ga.n_filter, anti_windup=ga.anti_windup)


def metrics_table(result: SimResult, p: int = 0) -> dict[str, dict[str, float]]:
    """``{condition: {Ts, Tr, Tp, Mp, FV, overshoot}}`` for individual ``p`` (for reports and tests)."""
    m = result.metrics()
    out: dict[str, dict[str, float]] = {}
    for s, name in enumerate(result.names):
        out[name] = {k: float(getattr(m, k)[p, s]) for k in ("Ts", "Tr", "Tp", "Mp", "FV", "overshoot")}
    return out


def default_spec_path() -> Path:
    """``specs/f4.yaml`` of the source tree."""
    return Path(__file__).resolve().parents[2] / "specs" / "f4.yaml"


__all__ = [
    "F4Case", "F4Settings", "F4Spec", "SimResult", "closed_loop_radius", "compile_f4", "costs_of",
    "default_spec_path", "evaluate_cost", "fuzzy_pid_controller", "load_f4", "metrics_table", "named_controller", "pid_config",
    "pid_evaluator", "pid_ga_problem", "simulate",
]
