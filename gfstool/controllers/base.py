"""Controller objects for the lockstep closed loop: immutable parameters plus pure ``init``/``step``.

A controller maps the error ``e (P, S)`` to a command ``u (P, S)``, threading an explicit state; nothing is
mutated. ``track`` receives the input the actuator actually applied (for back-calculation anti-windup).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from gfstool.controllers.pid import (
    GainsFn,
    PidConfig,
    PidState,
    as_ps,
    pid_init,
    pid_step,
    pid_track,
    scheduled_pid_step,
)


class Controller(Protocol):
    """``init(e0 (P, S)) -> state``; ``step(state, e (P, S)) -> (u (P, S), state)``; ``track(state, u)``."""

    def init(self, e0: np.ndarray) -> Any: ...

    def step(self, state: Any, e: np.ndarray) -> tuple[np.ndarray, Any]: ...

    def track(self, state: Any, u_applied: np.ndarray) -> Any: ...


@dataclass(frozen=True, eq=False)
class GainController:
    """Pure proportional gain ``u = k e``; ``k`` scalar, ``(P,)`` or ``(P, S)``."""

    k: np.ndarray | float

    def init(self, e0: np.ndarray) -> None:
        return None

    def step(self, state: None, e: np.ndarray) -> tuple[np.ndarray, None]:
        return as_ps(self.k, np.shape(e)) * e, None

    def track(self, state: None, u_applied: np.ndarray) -> None:
        return None


@dataclass(frozen=True, eq=False)
class PidController:
    """Fixed-gain parallel PID; gains scalar, ``(P,)`` or ``(P, S)``."""

    kp: np.ndarray | float
    ki: np.ndarray | float
    kd: np.ndarray | float
    cfg: PidConfig

    def init(self, e0: np.ndarray) -> PidState:
        return pid_init(e0)

    def step(self, state: PidState, e: np.ndarray) -> tuple[np.ndarray, PidState]:
        return pid_step(state, e, self.kp, self.ki, self.kd, self.cfg)

    def track(self, state: PidState, u_applied: np.ndarray) -> PidState:
        return pid_track(state, u_applied)


@dataclass(frozen=True, eq=False)
class ScheduledPidController:
    """PID whose gains come from ``gains_fn(e, e_int, e_der)`` every step (e.g. a fuzzy PID)."""

    gains_fn: GainsFn
    cfg: PidConfig

    def init(self, e0: np.ndarray) -> PidState:
        return pid_init(e0)

    def step(self, state: PidState, e: np.ndarray) -> tuple[np.ndarray, PidState]:
        u, new, _ = scheduled_pid_step(state, e, self.gains_fn, self.cfg)
        return u, new

    def track(self, state: PidState, u_applied: np.ndarray) -> PidState:
        return pid_track(state, u_applied)
