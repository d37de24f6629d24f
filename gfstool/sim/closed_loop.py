"""Closed loop FIS -> ODE plant at compiled speed: the spec of the integrator and the batched entry point.

``simulate(fis, params (P), plant, sim, wiring, monitor)`` runs P simulations in parallel (threads, the kernel
releases the GIL), one per individual, with the numba kernels of ``gfstool.sim.kernel``. See
``gfstool.sim.reference`` for the plain scipy path the tests compare it against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, Mapping, Optional, Sequence, Union

import numpy as np
from pydantic import Field, field_validator, model_validator

from gfstool.errors import SimulationError, SpecError
from gfstool.expr import compile_expr
from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.fis.fast import fast_params, fast_structure
from gfstool.plants.ode import CompiledPlant
from gfstool.sim import kernel as kn
from gfstool.sim.rk import TABLEAU
from gfstool.spec.base import StrictModel


class SimSpec(StrictModel):
    """How the closed loop is integrated.

    method: ``dop853`` (default; adaptive 8th order, controller inside every stage: continuous-time control),
    ``rk45`` (Dormand-Prince 5(4), likewise), ``rk4`` (fixed step ``dt``, controller in every stage) or ``zoh``
    (controller sampled every ``dt`` s and held; DOP853 integrates the plant in between).
    rtol/atol: tolerances of the adaptive methods (scipy's meaning). t_end: horizon in s, a number or an
    expression of the plant params (e.g. ``horizon``). max_step: cap on adaptive steps (s).
    tail: ``linear`` ends a run of an autonomous plant (dop853/rk45) in closed form once every component of
    the closed-loop derivative is below ``tail_quiet`` (state units per s): the loop linearised there is
    solved with matrix exponentials (``gfstool.sim.tail``; checks and measured error in docs/cart.md). ``none``
    (default) integrates to t_end. exact_hold: for a plant affine in its states (dx/dt = A x + b(u)), while
    every FIS input stays where all its memberships are constant (so the FIS output is), the plant is stepped
    exactly with matrix exponentials instead of the Runge-Kutta method (``gfstool.sim.hold``).
    control_dt (``case: ode``): the controller's sample period (zero-order hold; the steps end on every
    sample), null = the controller inside every stage; ``zoh`` is ``dop853`` with ``control_dt = dt``.
    ``euler`` (``case: ode``): explicit first-order fixed step. ``exact`` (``case: ode``): the sampled
    controller (``control_dt``) on a plant proven affine in its states and inputs, stepped with matrix
    exponentials and its metrics taken from the exact solution (``gfstool.sim.ode_exact``).
    ``horizon`` is accepted for ``t_end``.
    """

    method: Literal["dop853", "rk45", "rk4", "euler", "zoh", "exact"] = "dop853"
    rtol: float = Field(default=1e-10, gt=0, lt=1)
    atol: float = Field(default=1e-10, gt=0)
    dt: float = Field(default=0.01, gt=0)
    t_end: Union[float, str] = "horizon"
    max_step: float = Field(default=math.inf, gt=0)
    max_steps: int = Field(default=20_000_000, ge=1)
    tail: Literal["none", "linear"] = "none"
    exact_hold: bool = False
    tail_quiet: float = Field(default=1e-6, gt=0)
    control_dt: Optional[float] = Field(default=None, gt=0)

    @model_validator(mode="before")
    @classmethod
    def _horizon(cls, data: Any) -> Any:
        if isinstance(data, dict) and "horizon" in data:
            if "t_end" in data:
                raise ValueError("give t_end or horizon (the same: the simulated time in s), not both")
            data = {("t_end" if k == "horizon" else k): v for k, v in data.items()}
        return data

    @field_validator("t_end")
    @classmethod
    def _t_end(cls, v: float | str) -> float | str:
        if isinstance(v, (int, float)) and not (math.isfinite(v) and v > 0):
            raise ValueError(f"t_end must be a positive number of seconds, got {v}")
        return v

    def horizon(self, plant: CompiledPlant) -> float:
        """t_end in s, evaluated against the plant params."""
        if isinstance(self.t_end, (int, float)):
            return float(self.t_end)
        env = dict(zip(plant.param_names, plant.params))
        value = float(compile_expr(self.t_end, list(env))(env))
        if not (math.isfinite(value) and value > 0):
            raise SpecError(f"sim.t_end = {self.t_end!r} evaluates to {value}; it must be a positive time")
        return value


@dataclass(frozen=True)
class Wiring:
    """FIS input i reads plant state ``in_idx[i]``; FIS output o drives plant input ``out_idx[o]`` (-1: unused).
    Plant inputs no FIS output drives are ``u_default`` (then saturated)."""

    in_idx: np.ndarray
    out_idx: np.ndarray
    u_default: np.ndarray

    @classmethod
    def by_name(cls, fis: CompiledFis, plant: CompiledPlant, inputs: Mapping[str, str] | None = None,
                outputs: Mapping[str, str] | None = None) -> "Wiring":
        """Map FIS variables to plant states/inputs by name (``inputs``: FIS input -> state; ``outputs``: FIS
        output -> plant input; both default to equal names)."""
        spec = fis.spec
        inputs = dict(inputs or {})
        outputs = dict(outputs or {})
        in_idx = []
        for v in spec.inputs:
            state = inputs.get(v.name, v.name)
            if state not in plant.states:
                raise SpecError(f"FIS input {v.name!r} reads plant state {state!r}, but the states are "
                                f"{list(plant.states)}")
            in_idx.append(plant.states.index(state))
        out_idx = []
        for v in spec.outputs:
            target = outputs.get(v.name, v.name)
            if target not in plant.inputs:
                raise SpecError(f"FIS output {v.name!r} drives plant input {target!r}, but the inputs are "
                                f"{list(plant.inputs)}")
            out_idx.append(plant.inputs.index(target))
        return cls(np.array(in_idx, dtype=np.int64), np.array(out_idx, dtype=np.int64),
                   np.zeros(plant.n_inputs))


@dataclass(frozen=True)
class Monitor:
    """What the kernel watches: settling of state ``track`` within ``band`` of ``target`` (last time
    outside), and the stop rule: any state of ``stop_idx`` above ``stop_limit`` ends the run."""

    track: int = -1
    target: float = 0.0
    band: float = math.inf
    stop_idx: Sequence[int] = ()
    stop_limit: float = math.inf


@dataclass
class LoopResult:
    """Per individual (P,): status (kernel.ST_*), t_stop (time reached), t_out (last time outside the band;
    t_end if it ends outside), counters; x_final, x_max (P, n); effort (P, n_u) = integral of |u| dt;
    trajectories (list of (T_p, 1 + n + n_u) arrays t, x, u) when recorded."""

    status: np.ndarray
    t_stop: np.ndarray
    t_out: np.ndarray
    nfev: np.ndarray
    nstep: np.ndarray
    nrej: np.ndarray
    x_final: np.ndarray
    x_max: np.ndarray
    effort: np.ndarray
    t_end: float
    trajectories: list[np.ndarray] = field(default_factory=list)


def state_matrices(plant: CompiledPlant, PP: np.ndarray) -> np.ndarray:
    """A (P, n, n) with dx/dt = A x + b(u) for each params row; SpecError unless the plant is autonomous and
    affine in its states (checked exactly at unit vectors and at two random points per params row)."""
    if not plant.autonomous:
        raise SpecError("sim.exact_hold needs an autonomous plant (no t in the derivatives)")
    n, nu = plant.n_states, plant.n_inputs
    rng = np.random.default_rng(0)
    u_mid = np.where(np.isfinite(plant.u_lo) & np.isfinite(plant.u_hi), 0.5 * (plant.u_lo + plant.u_hi), 0.0)
    out = np.empty((PP.shape[0], n, n))
    cache: dict[bytes, np.ndarray] = {}
    for k, p in enumerate(PP):
        key = p.tobytes()
        if key not in cache:
            U = np.broadcast_to(u_mid, (n + 1, nu))
            X = np.vstack([np.zeros(n), np.eye(n)])
            F = plant.rhs_numpy(0.0, X, U, p)
            A = (F[1:] - F[0]).T
            Xr = rng.uniform(-100.0, 100.0, (2, n))
            Ur = u_mid + rng.uniform(-1.0, 1.0, (2, nu))
            with np.errstate(all="ignore"):  # a plant with x / 0 is refused below, without a RuntimeWarning
                got = plant.rhs_numpy(0.0, Xr, Ur, p) - plant.rhs_numpy(0.0, np.zeros((2, n)), Ur, p)
            want = Xr @ A.T
            if not np.all(np.isfinite(A)) or not np.allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max()):
                raise SpecError("sim.exact_hold needs a plant affine in its states (dx/dt = A x + b(u)); "
                                f"the derivatives of {list(plant.states)} are not")
            cache[key] = A
        out[k] = cache[key]
    return np.ascontiguousarray(out)


def simulate(fis: CompiledFis, params: FisParams, plant: CompiledPlant, sim: SimSpec, wiring: Wiring,
             monitor: Monitor = Monitor(), *, plant_params: np.ndarray | None = None,
             x0: np.ndarray | None = None, record: int = 0) -> LoopResult:
    """P closed-loop simulations (one per individual of ``params``) with the numba kernels.

    plant_params (P, n_p) and x0 (P, n) default to the plant's own; ``record`` > 0 keeps up to that many
    accepted steps per individual (t, x, u) for plots.
    """
    if plant.rhs_cfunc is None:
        raise SimulationError("a 'python' plant has no compiled right-hand side; use gfstool.sim.reference")
    if sim.method in ("euler", "exact") or sim.control_dt is not None:
        raise SpecError("sim.method euler, exact and sim.control_dt are for case: ode; here the sampled "
                        "controller is method: zoh with its period dt")
    P = params.size
    n, nu = plant.n_states, plant.n_inputs
    # writable C copies: a read-only array is another numba type, i.e. another compilation
    PP = np.array(np.broadcast_to(plant.params if plant_params is None else plant_params,
                                  (P, len(plant.params))), dtype=np.float64, order="C")
    X0 = np.array(np.broadcast_to(plant.x0 if x0 is None else x0, (P, n)), dtype=np.float64, order="C")
    t_end = sim.horizon(plant)
    st = kn.Settings(method=kn.METHODS[sim.method], rtol=float(sim.rtol), atol=float(sim.atol), dt=float(sim.dt),
                     t_end=float(t_end), max_step=float(sim.max_step), max_steps=int(sim.max_steps),
                     target=float(monitor.target), band=float(monitor.band), track=int(monitor.track),
                     stop_limit=float(monitor.stop_limit), autonomous=bool(plant.autonomous),
                     exact_hold=bool(sim.exact_hold), tail=sim.tail == "linear", tail_quiet=float(sim.tail_quiet))
    # writable C arrays throughout: a read-only array is another numba type, i.e. another compilation
    ip, op, cons = (np.array(a, order="C") for a in fast_params(params))
    job = kn.Batch(kn.writable(fast_structure(fis)), ip, op, cons, PP, X0,
                   state_matrices(plant, PP) if sim.exact_hold else np.zeros((P, n, n)),
                   *(np.array(a, dtype=d) for a, d in ((wiring.in_idx, np.int64), (wiring.out_idx, np.int64),
                     (plant.u_lo, np.float64), (plant.u_hi, np.float64), (wiring.u_default, np.float64))),
                   np.array(monitor.stop_idx, dtype=np.int64).reshape(-1))
    out = kn.Outputs(np.zeros((P, kn.R_N)), np.zeros((P, n)), np.zeros((P, n)), np.zeros((P, nu)),
                     np.zeros((P, max(int(record), 0), 1 + n + nu)), np.zeros(P, dtype=np.int64))
    kn.run_batch(plant.rhs_cfunc, job, TABLEAU, st, out)
    RES, YFIN, YMAX, EFF, REC, NREC = out.res, out.yfin, out.ymax, out.effort, out.rec, out.nrec
    return LoopResult(
        status=RES[:, kn.R_STATUS].astype(np.int64), t_stop=RES[:, kn.R_TSTOP], t_out=RES[:, kn.R_TOUT],
        nfev=RES[:, kn.R_NFEV].astype(np.int64), nstep=RES[:, kn.R_NSTEP].astype(np.int64),
        nrej=RES[:, kn.R_NREJ].astype(np.int64), x_final=YFIN, x_max=YMAX, effort=EFF, t_end=t_end,
        trajectories=[REC[p, :NREC[p]].copy() for p in range(P)] if record else [],
    )


__all__ = ["LoopResult", "Monitor", "SimSpec", "Wiring", "simulate", "state_matrices"]
