"""Batched discrete PID (parallel form) as pure step functions over state arrays.

``u = Kp e + Ki e_i + Kd e_d`` with every array ``(P, S)``. The gains multiply the *error* integral and
derivative (not an integral of ``Ki e``), as in the author's C code, so time-varying (fuzzy-scheduled) gains
act on the current integral; with fixed gains the two forms are identical.

Discretization at the control step ``dt`` (documented choices, see ``docs/f4.md``):
- integral: backward Euler ``e_i[k] = e_i[k-1] + dt e[k]`` (the C code's rule);
- derivative of the error, backward difference; with a filter ``N`` (rad/s) the derivative is passed through
  ``N / (s + N)`` discretized by backward Euler: ``e_d[k] = (e_d[k-1] + N (e[k] - e[k-1])) / (1 + N dt)``;
- the first derivative uses ``e_prev = e[0]`` (no derivative kick at the step, as the C code's ``ep[0] = 1``);
- ``d_src``: differentiate another signal than ``e`` (e.g. the measurement ``-y``, so that a reference step
  gives no derivative kick); ``e_prev`` then holds that signal's previous sample. Default: ``e`` (F-4).

Anti-windup when the actuator saturates at ``[u_lo, u_hi]``:
- ``none``: integrate always;
- ``clamp`` (conditional integration): skip this step's integration when the unsaturated output is beyond a
  limit and the integration would push it further (``sign(Ki e)`` away from the limit);
- ``backcalc``: feed back the previous step's saturation excess ``u_applied - u_unsat`` into the integrator,
  ``e_i[k] = e_i[k-1] + dt (e[k] + (u_applied - u_unsat)[k-1] / (Ki Tt))``; ``Tt`` is ``tracking_time`` or,
  when not set, Astrom-Hagglund's ``sqrt(Ti Td)`` with ``Ti = Kp/Ki``, ``Td = Kd/Kp`` (``Ti`` when Kd = 0).
  ``pid_track`` lets the caller supply the input actually applied (e.g. after a rate limit).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from gfstool.errors import SimulationError

GainsFn = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""``gains_fn(e, e_int, e_der) -> (Kp, Ki, Kd)``, every array ``(P, S)``."""


@dataclass(frozen=True)
class PidConfig:
    """Discretization and anti-windup settings. ``dt`` s; ``n_filter`` rad/s or None (raw difference);
    ``u_lo``/``u_hi`` the actuator limits, scalars or ``(S,)``."""

    dt: float
    n_filter: float | None = None
    anti_windup: Literal["none", "clamp", "backcalc"] = "clamp"
    tracking_time: float | None = None
    u_lo: float | np.ndarray = -math.inf
    u_hi: float | np.ndarray = math.inf

    def __post_init__(self) -> None:
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise SimulationError(f"PID: dt must be positive, got {self.dt}")
        if self.n_filter is not None and not self.n_filter > 0:
            raise SimulationError(f"PID: derivative filter N must be positive, got {self.n_filter}")
        if self.anti_windup not in ("none", "clamp", "backcalc"):
            raise SimulationError(f"PID: anti_windup must be none, clamp or backcalc, got {self.anti_windup!r}")
        if self.tracking_time is not None and not self.tracking_time > 0:
            raise SimulationError(f"PID: tracking_time must be positive, got {self.tracking_time}")
        if np.any(np.asarray(self.u_lo) >= np.asarray(self.u_hi)):
            raise SimulationError("PID: u_lo must be below u_hi")


class PidState(NamedTuple):
    """Controller state, each ``(P, S)``: error integral, previous error, (filtered) error derivative,
    previous unsaturated output and previous saturation excess ``u_applied - u_unsat``."""

    e_int: np.ndarray
    e_prev: np.ndarray
    e_der: np.ndarray
    u_unsat: np.ndarray
    excess: np.ndarray


def as_ps(g: np.ndarray | float, shape: tuple[int, int]) -> np.ndarray:
    """Gains ``(P,)``, ``(P, S)`` or scalar -> ``(P, S)``."""
    g = np.asarray(g, dtype=float)
    if g.ndim == 1:
        g = g[:, None]
    try:
        return np.broadcast_to(g, shape)
    except ValueError:
        raise SimulationError(f"gains of shape {g.shape} do not fit (P, S) = {shape}") from None


def pid_init(e0: np.ndarray) -> PidState:
    """State before the first sample, given the first error ``e0 (P, S)``."""
    e0 = np.asarray(e0, dtype=float)
    z = np.zeros_like(e0)
    return PidState(z, e0.copy(), z, z, z)


def pid_signals(state: PidState, e: np.ndarray, cfg: PidConfig, ki: np.ndarray | None = None,
                kp: np.ndarray | None = None, kd: np.ndarray | None = None,
                d_src: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """This step's candidate error integral and error derivative, each ``(P, S)`` (before clamping).

    The back-calculation correction needs the gains; pass them for ``anti_windup='backcalc'``. ``d_src``:
    the signal differentiated (default ``e``).
    """
    dt = cfg.dt
    inc = e
    if cfg.anti_windup == "backcalc" and ki is not None:
        tt = _tracking_time(cfg, kp, ki, kd)
        with np.errstate(divide="ignore", invalid="ignore"):
            corr = np.where(ki * tt > 0, state.excess / (ki * tt), 0.0)
        inc = e + corr
    e_int = state.e_int + dt * inc
    de = (e if d_src is None else d_src) - state.e_prev
    if cfg.n_filter is None:
        e_der = de / dt
    else:
        n = cfg.n_filter
        e_der = (state.e_der + n * de) / (1.0 + n * dt)
    return e_int, e_der


def _tracking_time(cfg: PidConfig, kp, ki, kd) -> np.ndarray:
    if cfg.tracking_time is not None:
        return np.asarray(cfg.tracking_time)
    kp = np.asarray(kp, dtype=float)
    ki = np.asarray(ki, dtype=float)
    kd = np.zeros_like(ki) if kd is None else np.asarray(kd, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ti = np.where(ki > 0, kp / ki, np.inf)
        td = np.where(kp > 0, kd / kp, 0.0)
        tt = np.where(td > 0, np.sqrt(ti * td), ti)
    return np.where(np.isfinite(tt) & (tt > 0), tt, cfg.dt)


def pid_output(state: PidState, e: np.ndarray, e_int: np.ndarray, e_der: np.ndarray,
               kp: np.ndarray, ki: np.ndarray, kd: np.ndarray, cfg: PidConfig,
               d_src: np.ndarray | None = None) -> tuple[np.ndarray, PidState]:
    """Output saturated to ``[u_lo, u_hi]`` and the next state, all ``(P, S)``.

    ``e_int``/``e_der`` come from :func:`pid_signals` (with the same ``d_src``); ``clamp`` may drop this
    step's integration.
    """
    u = kp * e + ki * e_int + kd * e_der
    if cfg.anti_windup == "clamp":
        push = ki * e
        stop = ((u > cfg.u_hi) & (push > 0)) | ((u < cfg.u_lo) & (push < 0))
        e_int = np.where(stop, state.e_int, e_int)
        u = np.where(stop, kp * e + ki * e_int + kd * e_der, u)
    u_sat = np.clip(u, cfg.u_lo, cfg.u_hi)
    prev = np.asarray(e if d_src is None else d_src, dtype=float)
    return u_sat, PidState(e_int, prev, e_der, u, u_sat - u)


def pid_step(state: PidState, e: np.ndarray, kp, ki, kd, cfg: PidConfig,
             d_src: np.ndarray | None = None) -> tuple[np.ndarray, PidState]:
    """One PID step with gains scalars, ``(P,)`` or ``(P, S)``: ``e (P, S)`` -> ``(u (P, S), state)``."""
    shape = np.shape(e)
    kp, ki, kd = (as_ps(g, shape) for g in (kp, ki, kd))
    e_int, e_der = pid_signals(state, e, cfg, ki=ki, kp=kp, kd=kd, d_src=d_src)
    return pid_output(state, e, e_int, e_der, kp, ki, kd, cfg, d_src)


def scheduled_pid_step(state: PidState, e: np.ndarray, gains_fn: GainsFn, cfg: PidConfig,
                       d_src: np.ndarray | None = None
                       ) -> tuple[np.ndarray, PidState, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """One gain-scheduled step: gains from ``gains_fn(e, e_int, e_der)`` on this step's signals.

    Returns ``(u, state, (Kp, Ki, Kd))``. With ``backcalc`` the correction uses the raw integral increment to
    schedule the gains (the gains are not known before the call), then applies the correction with them.
    """
    e_int, e_der = pid_signals(state, e, cfg, d_src=d_src)
    kp, ki, kd = (as_ps(g, np.shape(e)) for g in gains_fn(e, e_int, e_der))
    if cfg.anti_windup == "backcalc":
        e_int, e_der = pid_signals(state, e, cfg, ki=ki, kp=kp, kd=kd, d_src=d_src)
    u, new = pid_output(state, e, e_int, e_der, kp, ki, kd, cfg, d_src)
    return u, new, (kp, ki, kd)


def pid_track(state: PidState, u_applied: np.ndarray) -> PidState:
    """Record the input actually applied (after rate limit/saturation) for back-calculation."""
    return state._replace(excess=np.asarray(u_applied, dtype=float) - state.u_unsat)
