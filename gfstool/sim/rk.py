"""Butcher tableaus of the integrators, scipy's own solvers' coefficients bit for bit
(``gfstool.sim.rk_coefficients``, checked against scipy by ``tests/sim/test_rk_coefficients.py``) so that the
numba stepper and ``scipy.integrate.solve_ivp`` take the same steps (same coefficients, same error norm, same
step control), without importing scipy.integrate at start-up.

``TABLEAU`` is the ``Tableau`` named tuple of arrays passed to the kernels: DOP853 with its three extra stages
for the 7th-order dense output, and Dormand-Prince 5(4) (RK45).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from gfstool.sim import rk_coefficients as RC

#: step-size control constants of scipy's RungeKutta solvers
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
DOP853_STAGES = RC.DOP853_STAGES  # 12
RK45_STAGES = RC.RK45_STAGES  # 6
DOP853_ERR_ORDER = RC.DOP853_ERR_ORDER  # 7
RK45_ERR_ORDER = RC.RK45_ERR_ORDER  # 4


def coefficients(entry: tuple) -> np.ndarray:
    """An array of ``rk_coefficients`` ((shape, float.hex strings)) as float64."""
    shape, values = entry
    return np.array([float.fromhex(v) for v in values], dtype=np.float64).reshape(shape)


class Tableau(NamedTuple):
    A: np.ndarray  # (16, 16) DOP853 stages, rows 13..15 the dense-output extras
    B: np.ndarray  # (12,)
    C: np.ndarray  # (16,)
    E3: np.ndarray  # (13,)
    E5: np.ndarray  # (13,)
    D: np.ndarray  # (4, 16) dense-output coefficients
    A45: np.ndarray  # (7, 7) Dormand-Prince 5(4)
    B45: np.ndarray  # (6,)
    C45: np.ndarray  # (7,)
    E45: np.ndarray  # (7,)


def _tableau() -> Tableau:
    n = DOP853_STAGES
    A = np.zeros((16, 16))
    A[:n, :n] = coefficients(RC.DOP853_A)
    A[n + 1:, :] = coefficients(RC.DOP853_A_EXTRA)
    C = np.zeros(16)
    C[:n] = coefficients(RC.DOP853_C)
    C[n + 1:] = coefficients(RC.DOP853_C_EXTRA)
    A45 = np.zeros((7, 7))
    A45[:RK45_STAGES, :RK45_STAGES - 1] = coefficients(RC.RK45_A)
    C45 = np.zeros(7)
    C45[:RK45_STAGES] = coefficients(RC.RK45_C)
    arrays = (A, coefficients(RC.DOP853_B), C, coefficients(RC.DOP853_E3), coefficients(RC.DOP853_E5),
              coefficients(RC.DOP853_D), A45, coefficients(RC.RK45_B), C45, coefficients(RC.RK45_E))
    return Tableau(*(np.ascontiguousarray(a, dtype=np.float64) for a in arrays))


TABLEAU = _tableau()
