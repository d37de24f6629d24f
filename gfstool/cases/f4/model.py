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
from gfstool.fis import CompiledFis, FisParams, compile_fis
from gfstool.spec.base import StrictModel, field_error, validate
from gfstool.spec.wording import did_you_mean
from gfstool.spec.fis import FisSpec
from gfstool.spec.ga import GaSpec
from gfstool.spec.genome import GenomeSpec
from gfstool.spec.objectives import ObjectivesSpec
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
    engine: Literal["auto", "numpy", "fast"] = "auto"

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
    horizon: float | None = Field(default=None, gt=0)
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
    horizon: float | None = Field(default=None, gt=0)
    description: str = ""


class PidGaSpec(StrictModel):
    """PID gains as three genes ``(kp, ki, kd)`` tuned by the GA on ``cost`` (default: the spec's ``cost``)
    over ``conditions``. ``population``/``generations`` size the GA (the rest of its settings, and the seed
    unless ``seed`` is given, come from the spec's ``ga:`` section). ``gains``: skip the GA and use these."""

    type: Literal["pid_ga"] = "pid_ga"
    bounds: dict[Literal["kp", "ki", "kd"], tuple[float, float]] = {"kp": (0, 20), "ki": (0, 5), "kd": (0, 10)}
    cost: str | None = None
    conditions: list[str] = ["approach"]
    population: int = Field(default=20, ge=2)
    generations: int = Field(default=50, ge=0)
    seed: int | None = Field(default=None, ge=0)
    gains: tuple[float, float, float] | None = None
    n_filter: float | None = Field(default=None, gt=0)
    anti_windup: Literal["none", "clamp", "backcalc"] = "clamp"
    horizon: float | None = Field(default=None, gt=0)
    description: str = ""

    @model_validator(mode="after")
    def _bounds(self) -> PidGaSpec:
        if set(self.bounds) != {"kp", "ki", "kd"}:
            raise ValueError("bounds needs kp, ki and kd")
        for k, (lo, hi) in self.bounds.items():
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"bounds.{k} must be finite [lo, hi] with lo <= hi")
        return self


class FuzzyPidControllerSpec(StrictModel):
    """The fuzzy PID of the ``fuzzy_pid:`` section (its FIS: the spec's own, a tuned one from ``--fis``)."""

    type: Literal["fuzzy_pid"]
    horizon: float | None = Field(default=None, gt=0)
    description: str = ""


ControllerSpec = Annotated[Union[GainControllerSpec, PidControllerSpec, PidGaSpec, FuzzyPidControllerSpec],
                           Field(discriminator="type")]


class FuzzyPidSpec(StrictModel):
    """Fuzzy gain scheduling. ``arrangement: mimo`` takes ``fis`` (3 inputs e, e_int, e_der -> 3 outputs Kp,
    Ki, Kd; default: the spec's top-level ``fis:``, the GA template); ``arrangement: three`` takes ``fis_kp`` (e -> Kp), ``fis_ki`` ((e, e_int) -> Ki) and ``fis_kd``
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
                if key == "fis":
                    continue  # the spec's top-level fis: (checked by F4Spec)
                raise ValueError(f"arrangement {self.arrangement!r} needs {key}")
            n_in, n_out = need[key]
            if (len(f.inputs), len(f.outputs)) != (n_in, n_out):
                raise ValueError(f"{key} must have {n_in} input(s) and {n_out} output(s), "
                                 f"got {len(f.inputs)} and {len(f.outputs)}")
        return self


class TrainSpec(StrictModel):
    """What the fuzzy-PID GA (``gfstool tune``) simulates: the design condition(s) only, by default."""

    conditions: list[str] = ["approach"]
    #: a constraint ``violation.fv``: max over the training conditions of ``|FV - 1| - fv_band`` (>= 0);
    #: None (the thesis): no constraint
    fv_band: float | None = Field(None, ge=0, allow_inf_nan=False)


class SweepSpec(StrictModel):
    """``simulate --sweep degradation=LO:HI:N``: plants with coefficients ``base + d (toward - base)``."""

    base: str = "approach"
    toward: str = "degraded"


class F4Spec(StrictModel):
    """The ``specs/f4.yaml`` document: plants, named controllers and costs, and the fuzzy-PID GA sections
    (``fis:`` template, ``genome:``, ``ga:``; ``cost:`` names the cost the GA minimizes)."""

    case: Literal["f4"]
    name: str = ""
    description: str = ""
    settings: F4Settings = F4Settings()
    conditions: dict[str, LinearPlantSpec] = Field(min_length=1)
    controllers: dict[str, ControllerSpec] = {}
    costs: dict[str, CostSpec] = {}
    cost: str | None = None
    fuzzy_pid: FuzzyPidSpec | None = None
    fis: FisSpec | None = None
    genome: GenomeSpec | None = None
    ga: GaSpec | None = None
    train: TrainSpec = TrainSpec()
    sweep: SweepSpec = SweepSpec()
    #: several objectives (metric names, aggregated over the training conditions as ``cost:`` aggregates):
    #: ``gfstool tune`` runs NSGA-II and writes the Pareto front (docs/f4.md, "Pareto front")
    objectives: ObjectivesSpec | None = None

    @property
    def selected_cost(self) -> str:
        """The cost the GAs minimize: ``cost:``, else ``original`` if defined, else the first."""
        if self.cost is not None:
            return self.cost
        return "original" if "original" in self.costs else next(iter(self.costs))

    def fuzzy_fis(self) -> FisSpec | None:
        """The FIS of the mimo arrangement (``fuzzy_pid.fis`` or the top-level ``fis:``)."""
        if self.fuzzy_pid is None or self.fuzzy_pid.arrangement != "mimo":
            return None
        return self.fuzzy_pid.fis if self.fuzzy_pid.fis is not None else self.fis

    @model_validator(mode="after")
    def _refs(self) -> F4Spec:
        if self.cost is not None and self.cost not in self.costs:
            raise field_error(("cost",), f"unknown cost {self.cost!r}; costs: {', '.join(self.costs) or '(none)'}")
        for name, c in self.controllers.items():
            if isinstance(c, PidGaSpec):
                if c.cost is not None and c.cost not in self.costs:
                    raise field_error(("controllers", name, "cost"),
                                      f"unknown cost {c.cost!r}; costs: {', '.join(self.costs)}")
                for i, cond in enumerate(c.conditions):
                    if cond not in self.conditions:
                        raise field_error(("controllers", name, "conditions", i), f"unknown condition {cond!r}")
            if isinstance(c, FuzzyPidControllerSpec) and self.fuzzy_pid is None:
                raise field_error(("controllers", name), "a fuzzy_pid controller needs the fuzzy_pid: section")
        fz = self.fuzzy_pid
        if fz is not None and fz.arrangement == "mimo":
            f = self.fuzzy_fis()
            if f is None:
                raise field_error(("fuzzy_pid",), "arrangement 'mimo' needs fis (here or the top-level fis:)")
            if (len(f.inputs), len(f.outputs)) != (3, 3):
                raise field_error(("fis",), f"the mimo fuzzy PID needs 3 inputs (e, e_int, e_der) and 3 outputs "
                                            f"(Kp, Ki, Kd), got {len(f.inputs)} and {len(f.outputs)}")
        for i, cond in enumerate(self.train.conditions):
            if cond not in self.conditions:
                raise field_error(("train", "conditions", i), f"unknown condition {cond!r}")
        for key in ("base", "toward"):
            if getattr(self.sweep, key) not in self.conditions:
                raise field_error(("sweep", key), f"unknown condition {getattr(self.sweep, key)!r}")
        if self.objectives is not None:
            from gfstool.metrics.objectives import OBJECTIVE_NAMES

            self.objectives.validate_names(OBJECTIVE_NAMES)
        if self.genome is not None and (fz is None or fz.arrangement != "mimo"):
            raise field_error(("genome",), "the genome applies to the mimo fuzzy PID (fuzzy_pid.arrangement: "
                                           "mimo); write the three-FIS arrangement as one FIS with a rule list")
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
    return compile_plants(spec, {n: spec.conditions[n] for n in names}, dt=dt, horizon=horizon)


def compile_plants(spec: F4Spec, plants: dict[str, LinearPlantSpec], *, dt: float | None = None,
                   horizon: float | None = None) -> F4Case:
    """Like ``compile_f4`` for plants that are not the spec's conditions (e.g. a degradation sweep)."""
    st = spec.settings
    dt = st.dt if dt is None else dt
    horizon = st.horizon if horizon is None else horizon
    plant = compile_linear(plants, dt)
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


def simulate(case: F4Case, controller: Controller, P: int, *, engine: str = "numpy") -> SimResult:
    """Run ``P`` individuals on every condition of ``case`` in lockstep.

    ``engine``: ``numpy`` (this module's loop, the reference), ``fast`` (the fused numba kernel; SimulationError
    where it does not apply) or ``auto``.
    """
    if engine not in ("numpy", "fast", "auto"):
        raise SimulationError(f"engine must be numpy, fast or auto, got {engine!r}")
    if engine != "numpy":
        res = simulate_fast(case, controller, P)
        if res is not None:
            return res
        if engine == "fast":
            raise SimulationError(f"the fast engine does not apply to this controller: {fast_unsupported(controller)}")
    return _simulate_numpy(case, controller, P)[0]


def simulate_gains(case: F4Case, controller: Controller, P: int, *, engine: str = "auto"
                   ) -> tuple[SimResult, np.ndarray]:
    """Like ``simulate`` and also the gains ``(P, S, T, 3)`` (Kp, Ki, Kd) the controller used at each step."""
    if engine != "numpy" and fast_unsupported(controller) is None:
        return _simulate_fused(case, controller, P, record_gains=True)
    return _simulate_numpy(case, controller, P, record_gains=True)


class _GainRecorder:
    def __init__(self, fn):
        self.fn, self.rows = fn, []

    def __call__(self, e, e_int, e_der):
        g = tuple(np.broadcast_to(np.asarray(v, dtype=float), np.shape(e)) for v in self.fn(e, e_int, e_der))
        self.rows.append(np.stack(g, axis=-1))
        return g


def _simulate_numpy(case: F4Case, controller: Controller, P: int, record_gains: bool = False
                    ) -> tuple[SimResult, np.ndarray | None]:
    """The lockstep numpy loop: the independent reference of the fused kernel (``gfstool.controllers.fused``;
    ``tests/cases/f4/test_f4_fast.py`` compares them to 1e-9), ``engine: numpy``, and the path of the controllers the
    fused kernel does not cover (``fast_unsupported``: several FISs, back-calculation, FIS classes beyond its
    own). It shares no loop code with the kernel; its FIS goes through ``gfstool.fis.evaluate``."""
    plant = case.plant
    S, T = plant.n_conditions, case.t.shape[0]
    rec = None
    if record_gains:
        if isinstance(controller, ScheduledPidController):
            rec = _GainRecorder(controller.gains_fn)
            controller = ScheduledPidController(rec, controller.cfg)
        else:
            kp, ki, kd = _fixed_gains(controller, (P, S))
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
    res = SimResult(plant.names, case.t, ys, us, div, limited / T, r, case.final_value)
    gains = None
    if record_gains:
        if rec is not None:
            gains = np.stack(rec.rows, axis=2)
        else:
            gains = np.broadcast_to(np.stack([kp, ki, kd], axis=-1)[:, :, None, :], (P, S, T, 3))
    return res, gains


def _fixed_gains(controller: Controller, shape: tuple[int, int]):
    if isinstance(controller, GainController):
        return as_ps(controller.k, shape), np.zeros(shape), np.zeros(shape)
    if isinstance(controller, PidController):
        return tuple(as_ps(g, shape) for g in (controller.kp, controller.ki, controller.kd))
    raise SimulationError(f"not a fixed-gain controller: {type(controller).__name__}")


def fast_unsupported(controller: Controller) -> str | None:
    """Why the fused kernel cannot run ``controller`` (None when it can)."""
    from gfstool.controllers.fused import fis_unsupported

    if isinstance(controller, GainController):
        return None
    if isinstance(controller, (PidController, ScheduledPidController)):
        if controller.cfg.anti_windup == "backcalc":
            return "back-calculation anti-windup"
        if isinstance(controller, PidController):
            return None
        g = controller.gains_fn
        if not isinstance(g, FuzzyGains):
            return "a gains function that is not a FuzzyGains"
        if len(g.blocks) != 1:
            return "several FISs (write the three-FIS arrangement as one FIS with a rule list)"
        return fis_unsupported(g.blocks[0].fis)
    return f"controller type {type(controller).__name__}"


def simulate_fast(case: F4Case, controller: Controller, P: int) -> SimResult | None:
    """The fused-kernel simulation, or None when the controller is not covered (see ``fast_unsupported``)."""
    if fast_unsupported(controller) is not None:
        return None
    return _simulate_fused(case, controller, P)[0]


def _simulate_fused(case: F4Case, controller: Controller, P: int, record_gains: bool = False
                    ) -> tuple[SimResult, np.ndarray | None]:
    from gfstool.controllers.fused import run_loop

    plant = case.plant
    S, T = plant.n_conditions, case.t.shape[0]
    if isinstance(controller, GainController):
        cfg = PidConfig(case.dt, None, "none", None, np.asarray(plant.u_lo), np.asarray(plant.u_hi))
    else:
        cfg = controller.cfg  # type: ignore[union-attr]
    if isinstance(controller, ScheduledPidController):
        g: FuzzyGains = controller.gains_fn  # type: ignore[assignment]
        b = g.blocks[0]
        out = run_loop(plant, T, case.reference, case.divergence_bound, cfg, fis=b.fis, params=b.params,
                       in_sig=b.inputs, out_gain=b.outputs, in_offset=g.in_offset, in_scale=g.in_scale,
                       out_scale=g.out_scale, P=P, record_gains=record_gains)
    else:
        gains = np.stack(_fixed_gains(controller, (P, S)), axis=-1)
        out = run_loop(plant, T, case.reference, case.divergence_bound, cfg, gains=gains,
                       record_gains=record_gains)
    ys, us, div, lim, grec = out
    return SimResult(plant.names, case.t, ys, us, div, lim, case.reference, case.final_value), grec


# ------------------------------------------------------------------------------------- controllers


def pid_config(case: F4Case, *, n_filter: float | None = None, anti_windup: str = "clamp",
               tracking_time: float | None = None) -> PidConfig:
    """PID settings at the case's ``dt`` with the plant's saturation as the anti-windup limits."""
    return PidConfig(case.dt, n_filter, anti_windup, tracking_time,  # type: ignore[arg-type]
                     np.asarray(case.plant.u_lo), np.asarray(case.plant.u_hi))


def named_controller(spec: F4Spec, name: str, case: F4Case, *, gains: Sequence[float] | None = None,
                     fis_params: FisParams | None = None) -> Controller:
    """One of ``spec.controllers`` bound to the case's step and limits.

    A ``pid_ga`` controller needs its tuned ``gains`` (``tune_pid_ga``) unless the spec fixes them; a
    ``fuzzy_pid`` one uses ``fis_params`` (None: the spec's own FIS).
    """
    if name not in spec.controllers:
        raise SpecError(f"unknown controller {name!r}{did_you_mean(name, spec.controllers)}; "
                        f"known: {', '.join(spec.controllers)}")
    c = spec.controllers[name]
    if isinstance(c, GainControllerSpec):
        return GainController(c.k)
    if isinstance(c, PidControllerSpec):
        return PidController(c.kp, c.ki, c.kd, pid_config(case, n_filter=c.n_filter, anti_windup=c.anti_windup,
                                                          tracking_time=c.tracking_time))
    if isinstance(c, PidGaSpec):
        g = gains if gains is not None else c.gains
        if g is None:
            raise SpecError(f"controller {name!r} (pid_ga) has no gains: tune them first (tune_pid_ga)")
        return PidController(float(g[0]), float(g[1]), float(g[2]),
                             pid_config(case, n_filter=c.n_filter, anti_windup=c.anti_windup))
    if spec.fuzzy_pid is None:  # unreachable after validation
        raise SpecError(f"controller {name!r} needs the fuzzy_pid: section")
    return fuzzy_pid_controller(spec.fuzzy_pid, case, fis_params, fis=spec.fuzzy_fis())


def fuzzy_pid_controller(fz: FuzzyPidSpec, case: F4Case,
                         params: FisParams | Sequence[FisParams | None] | None = None, *,
                         fis: FisSpec | CompiledFis | None = None) -> ScheduledPidController:
    """The FIS-backed gain-scheduled PID of ``fz``. ``params``: one ``FisParams`` (mimo) or three (kp, ki, kd),
    each with ``P`` individuals or 1; None uses the spec's own FIS parameters. ``fis``: the mimo FIS when
    ``fz.fis`` is not given (the spec's top-level ``fis:``), or a compiled structure for ``params``."""
    if fz.arrangement == "mimo":
        if params is not None and not isinstance(params, FisParams):
            raise SimulationError("the mimo arrangement takes one FisParams")
        f = fis if fis is not None else fz.fis
        if f is None:
            raise SimulationError("the mimo arrangement needs a FIS")
        compiled = f if isinstance(f, CompiledFis) else compile_fis(f)
        blocks = mimo_arrangement(compiled, params)  # type: ignore[arg-type]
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


def pid_ga_problem(spec: F4Spec, name: str = "pid_ga", *, engine: str | None = None
                   ) -> tuple[Any, Callable[[np.ndarray], np.ndarray]]:
    """``(GeneSpace, evaluate)`` for the ``pid_ga`` controller ``name``; the GA wiring is left to the caller."""
    from gfstool.ga.space import GeneSpace

    c = spec.controllers.get(name)
    if not isinstance(c, PidGaSpec):
        raise SpecError(f"the spec has no pid_ga controller {name!r}")
    case = compile_f4(spec, conditions=c.conditions)
    lo = [c.bounds[k][0] for k in ("kp", "ki", "kd")]
    hi = [c.bounds[k][1] for k in ("kp", "ki", "kd")]
    space = GeneSpace(np.array(lo), np.array(hi), names=("kp", "ki", "kd"))
    cost = costs_of(spec)[c.cost or spec.selected_cost]
    return space, pid_evaluator(case, cost, n_filter=c.n_filter, anti_windup=c.anti_windup,
                                engine=engine or spec.settings.engine)


def tune_pid_ga(spec: F4Spec, name: str = "pid_ga", *, seed: int | None = None) -> tuple[np.ndarray, float, Any]:
    """Tune the ``pid_ga`` controller ``name`` with the GA: ``(gains (3,), best cost, GeneticAlgorithm)``.

    The GA's settings are the spec's ``ga:`` section (seed included, unless ``seed`` or the controller's
    ``seed`` is given) with the controller's ``population`` and ``generations``; the cost is the controller's
    ``cost`` or the spec's ``cost``. Fixed ``gains`` in the spec are returned as they are.
    """
    from gfstool.ga.engine import GeneticAlgorithm

    c = spec.controllers.get(name)
    if not isinstance(c, PidGaSpec):
        raise SpecError(f"the spec has no pid_ga controller {name!r}")
    space, evaluate = pid_ga_problem(spec, name)
    if c.gains is not None:
        g = np.asarray(c.gains, dtype=float)
        return g, float(evaluate(g[None])[0]), None
    base = spec.ga.model_dump() if spec.ga is not None else {}
    base.pop("composition", None)
    base["population"] = c.population
    base.setdefault("termination", {})
    base["termination"] = dict(base["termination"], generations=c.generations)
    s = seed if seed is not None else (c.seed if c.seed is not None else base.get("seed", 1))
    base["seed"] = s
    ga = GeneticAlgorithm(space, GaSpec.model_validate(base))
    ga.run(evaluate)
    if ga.best_x is None:
        raise SimulationError(f"{name}: every PID the GA tried failed (unstable or never settled)")
    return np.asarray(ga.best_x, dtype=float), float(ga.best_cost), ga


def metrics_table(result: SimResult, p: int = 0) -> dict[str, dict[str, float]]:
    """``{condition: {Ts, Tr, Tp, Mp, FV, overshoot}}`` for individual ``p`` (for reports and tests)."""
    m = result.metrics()
    out: dict[str, dict[str, float]] = {}
    for s, name in enumerate(result.names):
        out[name] = {k: float(getattr(m, k)[p, s]) for k in ("Ts", "Tr", "Tp", "Mp", "FV", "overshoot")}
    return out


def default_spec_path() -> Path:
    """``specs/f4.yaml`` of the source tree."""
    return Path(__file__).resolve().parents[3] / "specs" / "f4.yaml"


__all__ = [
    "F4Case", "F4Settings", "F4Spec", "SimResult", "closed_loop_radius", "compile_f4", "compile_plants", "costs_of",
    "default_spec_path", "evaluate_cost", "fast_unsupported", "fuzzy_pid_controller", "load_f4", "metrics_table",
    "named_controller", "pid_config", "pid_evaluator", "pid_ga_problem", "simulate", "simulate_fast",
    "simulate_gains", "tune_pid_ga",
]
