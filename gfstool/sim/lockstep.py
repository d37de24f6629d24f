"""A lockstep fixed-step closed loop: all N = P x S simulations advance together, one numpy step at a time.

``lockstep(rhs, control, x0, t_end=, dt=, ...)`` integrates ``dX/dt = rhs(t, X, U)`` for ``X (N, n)`` with
``U = control(t, X) (N, n_u)`` (already saturated by the caller) on the fixed grid ``t_k = k dt``:

- ``method``: ``rk4`` (classical 4th order) or ``euler`` (explicit, 1st order).
- ``hold``: 0 = continuous-time control, evaluated in every stage (four controller calls per RK4 step);
  ``h > 0`` = a sampled controller: evaluated every ``h`` steps (``t = j h dt``) and held (zero-order hold)
  in between; the plant is still integrated with ``dt``.
- failure: after every step a simulation whose state is not finite, or with ``|x_i| > bounds[i]`` for some
  state, is marked failed (``reason`` 1 = non-finite, 2 = bound exceeded, ``t_fail`` the time) and frozen at
  its last good state (so it can no longer overflow); the loop ends early when every simulation has failed.
- ``z0 (N, m)``: a continuous controller with its own states Z (an error integral, a derivative filter):
  then ``control(t, X, Z) -> (U, dZ/dt)`` and Z is integrated with X in every RK stage (``hold`` must be
  0). Z is the controller's: no bounds, not observed, not recorded in X; a non-finite Z fails the run.
- a sampled controller (``hold > 0``) is called exactly once per sample, in time order (``t = 0, h dt,
  2 h dt, ...``), so it may keep discrete states (a PID's integral) between calls.
- ``observe(t, X, U, alive)`` is called at ``t_0 .. t_K`` (K = number of steps) with the control applied
  from ``t`` on (continuous: ``control(t, X)``; held: the held value), so running metrics need no storage.
- ``record``: keep about that many samples per simulation (every ``ceil(K / record)``-th step) for plots.

There is no Python loop over simulations; the cost per step is a few numpy calls on (N, n) arrays plus the
controller (e.g. one ``evaluate_fast`` call per stage for a FIS).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Literal

import numpy as np

from gfstool.errors import SimulationError

Rhs = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
Control = Callable[[float, np.ndarray], np.ndarray]
Observer = Callable[[float, np.ndarray, np.ndarray, np.ndarray], None]

OK, NONFINITE, BOUND = 0, 1, 2
REASONS = {OK: "ok", NONFINITE: "non-finite state", BOUND: "state bound exceeded"}


@dataclass
class LockstepResult:
    """x_final (N, n); failed (N,) bool; reason (N,) int (OK, NONFINITE, BOUND); t_fail (N,) (nan if ok);
    n_steps; t_end; records: t (K,), X (K, N, n), U (K, N, n_u) when asked for."""

    x_final: np.ndarray
    failed: np.ndarray
    reason: np.ndarray
    t_fail: np.ndarray
    n_steps: int
    t_end: float
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    X: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    U: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))


def n_steps_of(t_end: float, dt: float, what: str = "sim.t_end", unit: str = "sim.dt") -> int:
    """The number of fixed steps: ``t_end / dt`` must be (within 1e-9) a whole number (``what`` and ``unit``
    name the two in the error; ``sim.t_end`` is the field ``horizon`` aliases). Also the compiled engine's."""
    if not (math.isfinite(t_end) and t_end > 0 and math.isfinite(dt) and dt > 0):
        raise SimulationError(f"{what} = {t_end} and {unit} = {dt} must be positive and finite")
    k = int(round(t_end / dt))
    if k < 1 or abs(k * dt - t_end) > 1e-9 * max(t_end, dt):
        raise SimulationError(f"{what} = {t_end:g} is not a whole number of {unit} = {dt:g} steps")
    return k


def lockstep(rhs: Rhs, control: Control, x0: np.ndarray, *, t_end: float, dt: float,
             method: Literal["rk4", "euler"] = "rk4", hold: int = 0, bounds: np.ndarray | None = None,
             observe: Observer | None = None, record: int = 0, z0: np.ndarray | None = None) -> LockstepResult:
    """Integrate N closed loops at once (see the module docstring). ``x0 (N, n)``; ``bounds`` absolute
    state limits broadcast to (N, n) (inf: none); ``z0 (N, m)`` the states of a continuous controller."""
    if z0 is not None:
        return _with_controller_states(rhs, control, x0, z0, t_end=t_end, dt=dt, method=method, hold=hold,
                                       bounds=bounds, observe=observe, record=record)
    if method not in ("rk4", "euler"):
        raise SimulationError(f"sim.method {method!r}: the lockstep loop has rk4 and euler")
    if hold < 0:
        raise SimulationError(f"hold must be >= 0, got {hold}")
    X = np.array(x0, dtype=float, copy=True)
    if X.ndim != 2:
        raise SimulationError(f"x0 must be (N, n), got {X.shape}")
    N, n = X.shape
    K = n_steps_of(t_end, dt)
    lim = np.full((N, n), np.inf) if bounds is None else np.broadcast_to(np.asarray(bounds, dtype=float), (N, n))
    failed = np.zeros(N, dtype=bool)
    reason = np.zeros(N, dtype=np.int64)
    t_fail = np.full(N, np.nan)
    every = max(1, math.ceil(K / record)) if record > 0 else 0
    rec_t: list[float] = []
    rec_x: list[np.ndarray] = []
    rec_u: list[np.ndarray] = []

    def check(t: float, Xn: np.ndarray, Xprev: np.ndarray | None) -> np.ndarray:
        nonfin = ~np.isfinite(Xn).all(axis=1)
        over = (np.abs(np.where(np.isfinite(Xn), Xn, 0.0)) > lim).any(axis=1)
        new = (nonfin | over) & ~failed
        if new.any():
            reason[new] = np.where(nonfin[new], NONFINITE, BOUND)
            t_fail[new] = t
            failed[new] = True
        if Xprev is not None and failed.any():
            Xn[failed] = Xprev[failed]  # frozen at the last good state
        return Xn

    def u_of(t: float, Y: np.ndarray) -> np.ndarray:
        U = np.asarray(control(t, Y), dtype=float)
        if U.ndim != 2 or U.shape[0] != N:
            raise SimulationError(f"controller returned shape {U.shape}, expected ({N}, n_u)")
        return U

    def f(t: float, Y: np.ndarray, U: np.ndarray) -> np.ndarray:
        return np.asarray(rhs(t, Y, U), dtype=float)

    with np.errstate(all="ignore"):
        check(0.0, X, None)
        U_held = u_of(0.0, X)
        for k in range(K + 1):
            t = k * dt
            if k > 0 and (hold == 0 or k % hold == 0):
                U_held = u_of(t, X)
            U0 = U_held
            if failed.any():
                U0 = np.where(failed[:, None], 0.0, U0)
            if observe is not None:
                observe(t, X, U0, ~failed)
            if every and (k % every == 0 or k == K):
                rec_t.append(t)
                rec_x.append(X.copy())
                rec_u.append(U0.copy())
            if k == K or failed.all():
                break
            h = dt
            if method == "euler":
                Xn = X + h * f(t, X, U0)
            elif hold:
                k1 = f(t, X, U0)
                k2 = f(t + h / 2, X + h / 2 * k1, U0)
                k3 = f(t + h / 2, X + h / 2 * k2, U0)
                k4 = f(t + h, X + h * k3, U0)
                Xn = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            else:
                k1 = f(t, X, U0)
                Y = X + h / 2 * k1
                k2 = f(t + h / 2, Y, u_of(t + h / 2, Y))
                Y = X + h / 2 * k2
                k3 = f(t + h / 2, Y, u_of(t + h / 2, Y))
                Y = X + h * k3
                k4 = f(t + h, Y, u_of(t + h, Y))
                Xn = X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            X = check(t + h, Xn, X)
    res = LockstepResult(X, failed, reason, t_fail, K, K * dt)
    if every:
        res.t, res.X, res.U = np.array(rec_t), np.stack(rec_x), np.stack(rec_u)
    return res


def _with_controller_states(rhs, control, x0, z0, *, t_end, dt, method, hold, bounds, observe, record):
    """lockstep over the joint state [X | Z]: Z's derivative is the controller's, X's the plant's; the bounds,
    the observer and the records see X (and U) only."""
    if hold:
        raise SimulationError("controller states z0 are for a continuous controller (hold = 0)")
    X0 = np.asarray(x0, dtype=float)
    Z0 = np.asarray(z0, dtype=float)
    N, n = X0.shape
    if Z0.ndim != 2 or Z0.shape[0] != N:
        raise SimulationError(f"z0 must be (N, m) with N = {N}, got {Z0.shape}")
    lim = np.full((N, n), np.inf) if bounds is None else np.broadcast_to(np.asarray(bounds, dtype=float), (N, n))
    lim = np.concatenate([lim, np.full(Z0.shape, np.inf)], axis=1)
    cache: dict[str, Any] = {}

    def u_joint(t: float, W: np.ndarray) -> np.ndarray:
        U, dZ = control(t, W[:, :n], W[:, n:])
        cache["dZ"] = np.asarray(dZ, dtype=float)
        return np.asarray(U, dtype=float)

    def f_joint(t: float, W: np.ndarray, U: np.ndarray) -> np.ndarray:
        # the stage's U was computed just before from the same (t, W): its dZ is in the cache
        return np.concatenate([np.asarray(rhs(t, W[:, :n], U), dtype=float), cache["dZ"]], axis=1)

    obs = None if observe is None else (lambda t, W, U, alive: observe(t, W[:, :n], U, alive))
    res = lockstep(f_joint, u_joint, np.concatenate([X0, Z0], axis=1), t_end=t_end, dt=dt, method=method,
                   hold=0, bounds=lim, observe=obs, record=record)
    res.x_final = res.x_final[:, :n]
    if res.X.size:
        res.X = res.X[:, :, :n]
    return res


class Tracker:
    """Running tracking metrics of N closed loops, fed by ``lockstep``'s ``observe`` hook.

    ``output(t, X) -> y (N,)`` the tracked output, ``reference(t) -> r (N,)``; ``r_final (N,)`` = r(t_end),
    ``band (N,)`` the absolute settling band, ``held``: the control is piecewise constant (effort and energy
    by left sums, exact for a zero-order hold; else the trapezoidal rule, as for the error integrals).
    Definitions (e = r - y, integrals over [0, t_end] by the trapezoidal rule on the dt grid):
    iae = int |e|, ise = int e^2, itae = int t |e|; overshoot = max(0, max_t s (y - r_f)) / |r_f - y(0)|
    with s = sign(r_f - y(0)) (the absolute peak deviation when r_f = y(0)); settling_time = the last sample
    time with |y - r| > band (0 if none); a run that ends outside the band has ``settled`` = 0 and
    settling_time = t_end (its value in a cost: the largest possible; reports show it as not settled, not as a
    time); band = the absolute band used; final_error = |r - y| at t_end;
    max_error = max |e|; effort_j = int |u_j|, energy_j = int u_j^2; max_abs_i = max |x_i|.
    """

    def __init__(self, output: Callable[[float, np.ndarray], np.ndarray],
                 reference: Callable[[float], np.ndarray], r_final: np.ndarray, band: np.ndarray, dt: float,
                 held: bool = False, band_relative: bool = True):
        self.output, self.reference = output, reference
        self.r_final = np.asarray(r_final, dtype=float)
        self.band_arg = np.asarray(band, dtype=float)
        self.band_relative = band_relative
        self.dt, self.held = dt, held
        self.k = 0
        self._prev: tuple[np.ndarray, float] | None = None

    def __call__(self, t: float, X: np.ndarray, U: np.ndarray, alive: np.ndarray) -> None:
        y = np.asarray(self.output(t, X), dtype=float)
        r = np.asarray(self.reference(t), dtype=float)
        e = np.broadcast_to(r - y, y.shape)
        ae = np.abs(e)
        N = y.shape[0]
        if self.k == 0:
            self.y0 = y.copy()
            step = self.r_final - self.y0
            self.sign = np.where(step < 0, -1.0, 1.0)
            self.step = np.where(np.abs(step) > 0, np.abs(step), 1.0)
            self.band = self.band_arg * (np.abs(step) if self.band_relative else 1.0)
            z = np.zeros(N)
            self.iae, self.ise, self.itae = z.copy(), z.copy(), z.copy()
            self.dev = np.full(N, -np.inf)
            self.t_out = np.full(N, -1.0)
            self.max_error = z.copy()
            self.effort = np.zeros_like(U)
            self.energy = np.zeros_like(U)
            self.max_abs = np.abs(X).copy()
        else:
            pae, pt = self._prev
            w = 0.5 * self.dt
            self.iae += w * (ae + pae)
            self.ise += w * (ae * ae + pae * pae)
            self.itae += w * (t * ae + pt * pae)
        if self._prev is not None:  # held: u on [t - dt, t) was the previous sample's U (left sum)
            pu = self._pu
            if self.held:
                self.effort += self.dt * np.abs(pu)
                self.energy += self.dt * pu * pu
            else:
                self.effort += 0.5 * self.dt * (np.abs(pu) + np.abs(U))
                self.energy += 0.5 * self.dt * (pu * pu + U * U)
        self._pu = U.copy()
        self.dev = np.maximum(self.dev, self.sign * (y - self.r_final))
        self.t_out = np.where(ae > self.band, t, self.t_out)
        self.max_error = np.maximum(self.max_error, ae)
        self.max_abs = np.maximum(self.max_abs, np.abs(X))
        self.final_error = ae.copy()
        self.t_last = t
        self._prev = (ae.copy(), t)
        self.k += 1

    def metrics(self, states: tuple[str, ...], inputs: tuple[str, ...]) -> dict[str, np.ndarray]:
        """Every metric by name, each (N,): iae ise itae overshoot settling_time settled band final_error
        max_error effort energy (summed over inputs), effort.<u>, energy.<u>, max_abs.<x>."""
        if self.k == 0:
            raise SimulationError("Tracker.metrics: no sample was observed")
        m = {"iae": self.iae, "ise": self.ise, "itae": self.itae,
             "overshoot": np.maximum(self.dev, 0.0) / self.step,
             "settling_time": np.maximum(self.t_out, 0.0),
             "settled": (self.t_out < self.t_last).astype(float), "band": self.band,
             "final_error": self.final_error, "max_error": self.max_error,
             "effort": self.effort.sum(axis=1), "energy": self.energy.sum(axis=1)}
        for j, u in enumerate(inputs):
            m[f"effort.{u}"] = self.effort[:, j]
            m[f"energy.{u}"] = self.energy[:, j]
        for i, x in enumerate(states):
            m[f"max_abs.{x}"] = self.max_abs[:, i]
        return {k: np.array(v, dtype=float) for k, v in m.items()}


#: metric names of ``Tracker.metrics`` that need no state or input name
BASE_METRICS = ("iae", "ise", "itae", "overshoot", "settling_time", "settled", "final_error", "max_error",
                "effort", "energy")

__all__ = ["BASE_METRICS", "BOUND", "LockstepResult", "NONFINITE", "OK", "REASONS", "Tracker", "lockstep",
           "n_steps_of"]
