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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gfstool.cases.f4.spec import F4Spec, FuzzyPidSpec, GainControllerSpec, PidControllerSpec, PidGaSpec
from gfstool.controllers.base import Controller, GainController, PidController, ScheduledPidController
from gfstool.controllers.fuzzy_pid import FuzzyGains, mimo_arrangement, three_fis_arrangement
from gfstool.controllers.pid import PidConfig, as_ps
from gfstool.errors import SimulationError, SpecError
from gfstool.metrics.cost import WeightedCost, weighted_cost
from gfstool.metrics.step import StepMetrics, step_metrics
from gfstool.plants.linear import LinearPlant, LinearPlantSpec, compile_linear
from gfstool.fis import CompiledFis, FisParams, compile_fis
from gfstool.spec.fis import FisSpec
from gfstool.spec.wording import did_you_mean

# ------------------------------------------------------------------------------------------ compiled


@dataclass(frozen=True, eq=False)
class F4Model:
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


#: the name before the case-package layout (issue 11)
F4Case = F4Model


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


def metrics_table(result: SimResult, p: int = 0) -> dict[str, dict[str, float]]:
    """``{condition: {Ts, Tr, Tp, Mp, FV, overshoot}}`` for individual ``p`` (for reports and tests)."""
    m = result.metrics()
    out: dict[str, dict[str, float]] = {}
    for s, name in enumerate(result.names):
        out[name] = {k: float(getattr(m, k)[p, s]) for k in ("Ts", "Tr", "Tp", "Mp", "FV", "overshoot")}
    return out



__all__ = [
    "F4Case", "F4Model", "SimResult", "compile_f4", "compile_plants", "costs_of", "evaluate_cost",
    "fast_unsupported", "fuzzy_pid_controller", "metrics_table", "named_controller", "pid_config", "simulate",
    "simulate_fast", "simulate_gains",
]
