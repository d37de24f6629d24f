"""Linear Kalman filter of the pad's position and velocity relative to the vehicle, batched over N.

State ``x = (r, w)`` (N, 6): ``r = p_pad - p_vehicle`` (m, world axes), ``w = v_pad - v_vehicle`` (m/s).
Model (constant pad velocity, vehicle acceleration known from the IMU), per step ``dt``:

    r <- r + w dt - a_imu dt^2 / 2,     w <- w - a_imu dt
    Q  = q [[dt^3/3, dt^2/2], [dt^2/2, dt]] per axis,   q = accel_psd (m^2/s^3): IMU noise + pad manoeuvres

Measurements (vision blob, AprilTag) are positions ``z = r + noise``, ``H = [I 0]``, with per-axis std given by
the sensor model. Update in Joseph form. Between measurements (dropouts) the filter predicts; its covariance
grows, which the mission's ``COV_MONITOR`` / abort logic reads through ``cov_norm``.

The thesis uses ROS ``robot_localization``'s EKF; here the camera and tag already deliver positions in world
axes (the rotations of eq 4.9 are applied by the sensor model), so the remaining model is linear and a plain
Kalman filter is exact for it. A filter is uninitialised until its first measurement, which sets ``r`` to the
measurement, ``w`` to 0 and the covariance to ``diag(sigma^2, v0^2)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


@dataclass(frozen=True)
class FilterParams:
    """accel_psd (m^2/s^3) process noise; v0 (m/s) initial velocity std; gate (sigma) innovation gate (0 = off)."""

    accel_psd: float = 0.05
    v0: float = 1.0
    gate: float = 5.0


class FilterState(NamedTuple):
    """x (N, 6) state, P (N, 6, 6) covariance, init (N,) bool initialised."""

    x: np.ndarray
    P: np.ndarray
    init: np.ndarray


def initial_filter(n: int) -> FilterState:
    """N uninitialised filters (covariance set to a large diagonal)."""
    return FilterState(np.zeros((n, 6)), np.broadcast_to(np.eye(6) * 1e6, (n, 6, 6)).copy(), np.zeros(n, dtype=bool))


def transition(dt: float, accel_psd: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """F (6, 6), input matrix Gu (6, 3) for the vehicle acceleration, Q (6, 6)."""
    I = np.eye(3)
    F = np.block([[I, dt * I], [np.zeros((3, 3)), I]])
    Gu = np.vstack([-0.5 * dt * dt * I, -dt * I])
    Q = accel_psd * np.block([[dt ** 3 / 3 * I, dt ** 2 / 2 * I], [dt ** 2 / 2 * I, dt * I]])
    return F, Gu, Q


def predict(fs: FilterState, F: np.ndarray, Gu: np.ndarray, Q: np.ndarray, a_imu: np.ndarray) -> FilterState:
    """Time update with the vehicle's measured acceleration ``a_imu (N, 3)``."""
    x = fs.x @ F.T + a_imu @ Gu.T
    P = F @ fs.P @ F.T + Q
    x = np.where(fs.init[:, None], x, fs.x)
    return FilterState(x, P, fs.init)


def update(fs: FilterState, z: np.ndarray, sigma: np.ndarray, valid: np.ndarray, fp: FilterParams) -> FilterState:
    """Measurement update with position ``z (N, 3)``, per-axis std ``sigma (N, 3)`` or (N,), where ``valid (N,)``.

    Uninitialised filters are initialised from a valid measurement instead. Measurements whose normalised
    innovation exceeds ``fp.gate`` on any axis are rejected (outliers)."""
    if not np.any(valid):
        return fs
    sigma = np.broadcast_to(sigma.reshape(sigma.shape[0], -1), z.shape)
    R = np.zeros(z.shape + (3,))
    R[:, [0, 1, 2], [0, 1, 2]] = sigma * sigma
    S = fs.P[:, :3, :3] + R
    y = z - fs.x[:, :3]
    ok = valid & fs.init
    if fp.gate > 0:
        d = np.diagonal(S, axis1=1, axis2=2)
        ok &= (np.abs(y) <= fp.gate * np.sqrt(d)).all(1)
    K = fs.P[:, :, :3] @ inv3(S)  # P H^T S^-1: (N, 6, 3)
    x = fs.x + np.einsum("nij,nj->ni", K, y)
    IKH = np.broadcast_to(np.eye(6), fs.P.shape).copy()
    IKH[:, :, :3] -= K
    P = IKH @ fs.P @ IKH.transpose(0, 2, 1) + K @ R @ K.transpose(0, 2, 1)
    x = np.where(ok[:, None], x, fs.x)
    P = np.where(ok[:, None, None], P, fs.P)
    new_init = valid & ~fs.init
    if np.any(new_init):
        P0 = np.zeros_like(P)
        P0[:, :3, :3] = R
        P0[:, [3, 4, 5], [3, 4, 5]] = fp.v0 ** 2
        x0 = np.concatenate([z, np.zeros_like(z)], axis=1)
        x = np.where(new_init[:, None], x0, x)
        P = np.where(new_init[:, None, None], P0, P)
    return FilterState(x, P, fs.init | valid)


def inv3(A: np.ndarray) -> np.ndarray:
    """Inverse of a stack of 3x3 matrices (N, 3, 3) by the adjugate (np.linalg is slow on tiny batches)."""
    a, b, c = A[:, 0, 0], A[:, 0, 1], A[:, 0, 2]
    d, e, f = A[:, 1, 0], A[:, 1, 1], A[:, 1, 2]
    g, h, i = A[:, 2, 0], A[:, 2, 1], A[:, 2, 2]
    co = np.stack([e * i - f * h, c * h - b * i, b * f - c * e,
                   f * g - d * i, a * i - c * g, c * d - a * f,
                   d * h - e * g, b * g - a * h, a * e - b * d], axis=1).reshape(-1, 3, 3)
    det = a * co[:, 0, 0] + b * co[:, 1, 0] + c * co[:, 2, 0]
    return co / det[:, None, None]


def cov_norm(fs: FilterState) -> np.ndarray:
    """Frobenius norm of the position covariance block (N,) in m^2 (inf when uninitialised)."""
    n = np.sqrt((fs.P[:, :3, :3] ** 2).sum(axis=(1, 2)))
    return np.where(fs.init, n, np.inf)
