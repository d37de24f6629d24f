"""Rotation matrices and frame conventions of the landing simulation.

World frame: x east, y north, z up (m). Body frame: x forward, y left, z up. Camera frame (eq 4.6):
``R_cam^body = R(pi, 0, 0)``, so camera x = body forward, camera y = body right, camera z = down (optical axis).

Eq 4.5 as printed in the thesis is not orthogonal (with theta = psi = 0 its first row is ``[1, -sin phi, 0]``).
We use the standard Z-Y-X (yaw, pitch, roll) rotation ``R = Rz(psi) Ry(theta) Rx(phi)`` from body to world,
which agrees with eq 4.5 for ``R(pi, 0, 0) = diag(1, -1, -1)`` and is what the thesis's EKF stack (ROS tf) uses.
"""

from __future__ import annotations

import numpy as np


def rotation(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Body -> world rotation ``Rz(psi) Ry(theta) Rx(phi)``: angles (...,) rad -> (..., 3, 3)."""
    phi, theta, psi = np.broadcast_arrays(np.asarray(phi, float), np.asarray(theta, float), np.asarray(psi, float))
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    R = np.empty(phi.shape + (3, 3))
    R[..., 0, 0] = ct * cp
    R[..., 0, 1] = sf * st * cp - cf * sp
    R[..., 0, 2] = cf * st * cp + sf * sp
    R[..., 1, 0] = ct * sp
    R[..., 1, 1] = sf * st * sp + cf * cp
    R[..., 1, 2] = cf * st * sp - sf * cp
    R[..., 2, 0] = -st
    R[..., 2, 1] = sf * ct
    R[..., 2, 2] = cf * ct
    return R


#: eq 4.6: camera -> body, a half turn about body x (the camera looks down)
R_CAM_BODY = np.diag([1.0, -1.0, -1.0])


def cam_to_world(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """``R_body^inert R_cam^body`` (eq 4.9's product): angles (...,) -> (..., 3, 3)."""
    return rotation(phi, theta, psi) @ R_CAM_BODY


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
