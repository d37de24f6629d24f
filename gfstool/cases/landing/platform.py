"""Landing pad (radius 0.255 m) on a ground rover: static, straight at constant speed, or uncertain.

Motion is a unicycle with piecewise-constant speed and yaw rate, drawn once per scenario from that scenario's own
Generator (so a scenario's motion does not depend on which other scenarios share the batch):

- ``static``: speed 0.
- ``straight``: speed ``speed`` (thesis: 0.1 m/s) along ``heading`` (rad; None = uniform random).
- ``uncertain``: heading uniform in [-pi, pi), speed uniform in [0, speed_max]; with ``turns`` the yaw rate
  is redrawn uniformly in [-turn_rate_max, turn_rate_max] every ``turn_interval`` s.

The pad's top surface is ``height`` m above the ground (the rover deck); its centre starts at (0, 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gfstool.errors import SimulationError


@dataclass(frozen=True)
class PadParams:
    """Pad geometry: radius (m), deck height above ground (m), AprilTag side length (m)."""

    radius: float = 0.255
    height: float = 0.33
    tag_size: float = 0.16


@dataclass(frozen=True)
class MotionParams:
    """How the rover moves in one scenario family (see module docstring)."""

    kind: str = "static"          # static | straight | uncertain
    speed: float = 0.1            # m/s, straight
    heading: float | None = None  # rad, straight; None = random per scenario
    speed_max: float = 0.3        # m/s, uncertain
    turns: bool = True            # uncertain
    turn_rate_max: float = 0.1    # rad/s
    turn_interval: float = 5.0    # s

    def __post_init__(self) -> None:
        if self.kind not in ("static", "straight", "uncertain"):
            raise SimulationError(f"platform motion kind must be static, straight or uncertain, got {self.kind!r}")


class Motion(NamedTuple):
    """One scenario's drawn motion: speed (m/s), heading0 (rad), yaw_rates (n_seg,) rad/s, seg_dt (s)."""

    speed: float
    heading0: float
    yaw_rates: np.ndarray
    seg_dt: float


def draw_motion(mp: MotionParams, rng: np.random.Generator, horizon: float) -> Motion:
    """Draw one scenario's rover motion for ``horizon`` seconds."""
    heading = rng.uniform(-np.pi, np.pi)
    n_seg = int(np.ceil(horizon / mp.turn_interval)) + 1
    rates = np.zeros(n_seg)
    if mp.kind == "static":
        return Motion(0.0, heading, rates, mp.turn_interval)
    if mp.kind == "straight":
        return Motion(mp.speed, heading if mp.heading is None else mp.heading, rates, mp.turn_interval)
    speed = rng.uniform(0.0, mp.speed_max)
    if mp.turns:
        rates = rng.uniform(-mp.turn_rate_max, mp.turn_rate_max, n_seg)
    return Motion(speed, heading, rates, mp.turn_interval)


class PadState(NamedTuple):
    """Batched pad state: p (N, 3) centre of the top surface (m), v (N, 3) m/s, heading (N,) rad."""

    p: np.ndarray
    v: np.ndarray
    heading: np.ndarray


class PadMotion(NamedTuple):
    """Motion of N pads as arrays: speed (N,), heading0 (N,), yaw_rates (N, n_seg), seg_dt (s)."""

    speed: np.ndarray
    heading0: np.ndarray
    yaw_rates: np.ndarray
    seg_dt: float


def stack_motions(motions: list[Motion]) -> PadMotion:
    """Stack per-scenario motions into arrays (S, ...)."""
    n_seg = max(len(m.yaw_rates) for m in motions)
    rates = np.zeros((len(motions), n_seg))
    for k, m in enumerate(motions):
        rates[k, : len(m.yaw_rates)] = m.yaw_rates
    return PadMotion(np.array([m.speed for m in motions]), np.array([m.heading0 for m in motions]), rates,
                     motions[0].seg_dt)


def initial_pad(pp: PadParams, motion: PadMotion) -> PadState:
    """Pads at the origin on their deck, moving at their initial speed and heading."""
    n = motion.speed.shape[0]
    p = np.zeros((n, 3))
    p[:, 2] = pp.height
    h = motion.heading0.astype(float)
    v = np.stack([motion.speed * np.cos(h), motion.speed * np.sin(h), np.zeros(n)], axis=1)
    return PadState(p, v, h.copy())


def step_pad(x: PadState, motion: PadMotion, t: float, dt: float) -> PadState:
    """Advance pads from time ``t`` by ``dt`` (exact for a constant yaw rate within the step)."""
    seg = min(int(t / motion.seg_dt), motion.yaw_rates.shape[1] - 1)
    r = motion.yaw_rates[:, seg]
    h_new = x.heading + r * dt
    h_mid = x.heading + 0.5 * r * dt
    # midpoint heading: exact chord direction of a constant-rate arc, length error O((r dt)^2)
    p = x.p.copy()
    p[:, 0] += motion.speed * np.cos(h_mid) * dt
    p[:, 1] += motion.speed * np.sin(h_mid) * dt
    v = np.stack([motion.speed * np.cos(h_new), motion.speed * np.sin(h_new), np.zeros_like(h_new)], axis=1)
    return PadState(p, v, h_new)
