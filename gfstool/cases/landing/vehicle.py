"""Multirotor (450 mm quad) following velocity setpoints through a flight-controller-like inner loop.

The thesis's flight controller (PX4) takes velocity setpoints ``(vx, vy, vz, yaw rate)``. We model its velocity
loop, batched over N = P * S vehicles, with time step ``dt`` (s):

    e      = v_sp - v                                   (setpoint clipped to the speed limits)
    a_cmd  = e / tau + i,     i <- clip(i + k_i e dt)    (PI velocity loop; the integrator rejects wind)
    a_cmd  : horizontal norm <= min(a_max_xy, g tan(tilt_max)),  vertical in [-a_max_down, a_max_up]
    a      <- a + (a_cmd - a) (1 - exp(-dt / tau_att))   (attitude/thrust lag)
    v      <- v + (a + k_drag (w - v)) dt,   p <- p + v dt
    roll, pitch: the thrust direction (a_x, a_y, g + a_z) in the yaw frame (exact for Z-Y-X Euler angles)

``w`` is the wind (constant + gusts, see ``wind_series``). The vehicle cannot go below the ground (z >= 0).
All arrays are float64; positions in m, velocities m/s, angles rad.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.signal import lfilter

G = 9.81


@dataclass(frozen=True)
class VehicleParams:
    """Inner-loop and limit parameters (defaults: a 450 mm, ~1.5 kg quad under PX4-like tuning)."""

    diagonal: float = 0.45        # m, motor-to-motor (only informative: the vehicle is a point for landing)
    tau_xy: float = 0.35          # s, horizontal velocity time constant
    tau_z: float = 0.25           # s, vertical velocity time constant
    ki_xy: float = 1.0            # 1/s^2, velocity-loop integral gain
    ki_z: float = 1.0
    tau_att: float = 0.08         # s, attitude / thrust response
    a_max_xy: float = 5.0         # m/s^2
    a_max_up: float = 4.0
    a_max_down: float = 3.0
    tilt_max: float = 0.61        # rad (35 deg)
    v_max_xy: float = 3.0         # m/s, setpoint limits
    v_max_up: float = 2.0
    v_max_down: float = 1.0
    yaw_rate_max: float = 1.0     # rad/s
    k_drag: float = 0.3           # 1/s, linear drag towards the air velocity
    i_max: float = 2.0            # m/s^2, integrator clamp (anti-windup)


class VehicleState(NamedTuple):
    """Batched vehicle state. p, v, a, i (N, 3); psi, roll, pitch (N,)."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    i: np.ndarray
    psi: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray


def initial_state(p0: np.ndarray, psi0: np.ndarray) -> VehicleState:
    """At rest at ``p0 (N, 3)`` with yaw ``psi0 (N,)``, level."""
    p0 = np.array(p0, dtype=float)
    n = p0.shape[0]
    z = np.zeros((n, 3))
    return VehicleState(p0, z.copy(), z.copy(), z.copy(), np.array(psi0, dtype=float), np.zeros(n), np.zeros(n))


def clip_setpoint(vp: VehicleParams, v_sp: np.ndarray, r_sp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Apply the flight controller's setpoint limits: ``v_sp (N, 3)``, ``r_sp (N,)`` -> clipped copies."""
    v = np.array(v_sp, dtype=float)
    h = np.hypot(v[:, 0], v[:, 1])
    scale = np.minimum(1.0, vp.v_max_xy / np.maximum(h, 1e-12))
    v[:, :2] *= scale[:, None]
    v[:, 2] = np.clip(v[:, 2], -vp.v_max_down, vp.v_max_up)
    return v, np.clip(r_sp, -vp.yaw_rate_max, vp.yaw_rate_max)


def tilt_from_accel(a: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roll, pitch (N,) that point the thrust along ``(a_x, a_y, g + a_z)``; a (N, 3) world, psi (N,)."""
    c, s = np.cos(psi), np.sin(psi)
    af = c * a[:, 0] + s * a[:, 1]
    al = -s * a[:, 0] + c * a[:, 1]
    az = G + a[:, 2]
    norm = np.sqrt(af * af + al * al + az * az)
    roll = np.arcsin(np.clip(-al / norm, -1.0, 1.0))
    pitch = np.arctan2(af, az)
    return roll, pitch


def step(vp: VehicleParams, x: VehicleState, v_sp: np.ndarray, r_sp: np.ndarray, wind: np.ndarray,
         dt: float, active: np.ndarray | None = None) -> VehicleState:
    """Advance by ``dt``. ``v_sp (N, 3)``, ``r_sp (N,)`` setpoints; ``wind (N, 3)`` m/s; ``active (N,)`` bool
    (inactive vehicles, e.g. landed, are frozen). Returns a new state; inputs are not modified."""
    v_sp, r_sp = clip_setpoint(vp, v_sp, r_sp)
    e = v_sp - x.v
    k_i = np.array([vp.ki_xy, vp.ki_xy, vp.ki_z])
    tau = np.array([vp.tau_xy, vp.tau_xy, vp.tau_z])
    i_new = np.clip(x.i + k_i * e * dt, -vp.i_max, vp.i_max)
    a_cmd = e / tau + i_new
    a_h_max = min(vp.a_max_xy, G * np.tan(vp.tilt_max))
    h = np.hypot(a_cmd[:, 0], a_cmd[:, 1])
    a_cmd[:, :2] *= np.minimum(1.0, a_h_max / np.maximum(h, 1e-12))[:, None]
    a_cmd[:, 2] = np.clip(a_cmd[:, 2], -vp.a_max_down, vp.a_max_up)
    a_new = x.a + (a_cmd - x.a) * (1.0 - np.exp(-dt / vp.tau_att))
    acc = a_new + vp.k_drag * (wind - x.v)
    v_new = x.v + acc * dt
    p_new = x.p + v_new * dt
    below = p_new[:, 2] < 0.0
    if np.any(below):
        p_new[below, 2] = 0.0
        v_new[below, 2] = np.maximum(v_new[below, 2], 0.0)
    psi_new = x.psi + r_sp * dt
    roll, pitch = tilt_from_accel(a_new, psi_new)
    new = VehicleState(p_new, v_new, a_new, i_new, psi_new, roll, pitch)
    if active is None or np.all(active):
        return new
    m = np.asarray(active, dtype=bool)
    return VehicleState(*(np.where(m.reshape((-1,) + (1,) * (n.ndim - 1)), n, o) for n, o in zip(new, x)))


def wind_series(rng: np.random.Generator, n_steps: int, dt: float, mean: np.ndarray, gust_std: float,
                gust_tau: float) -> np.ndarray:
    """One scenario's wind (n_steps, 3) m/s: ``mean (3,)`` plus a first-order Gauss-Markov gust per axis with
    stationary std ``gust_std`` (vertical at half of it) and correlation time ``gust_tau`` (s)."""
    if gust_std <= 0.0:
        return np.broadcast_to(np.asarray(mean, float), (n_steps, 3)).copy()
    phi = np.exp(-dt / gust_tau)
    sig = gust_std * np.array([1.0, 1.0, 0.5])
    noise = rng.standard_normal((n_steps, 3)) * sig * np.sqrt(1.0 - phi * phi)
    g0 = rng.standard_normal(3) * sig
    out = lfilter([1.0], [1.0, -phi], noise, axis=0, zi=(phi * g0)[None, :])[0]
    return out + mean
