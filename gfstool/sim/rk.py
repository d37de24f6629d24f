"""Butcher tableaus of the integrators, taken from scipy's own solvers so that the numba stepper and
``scipy.integrate.solve_ivp`` take the same steps (same coefficients, same error norm, same step control).

``TABLEAU`` is the ``Tableau`` named tuple of arrays passed to the kernels: DOP853 with its three extra stages
for the 7th-order dense output, and Dormand-Prince 5(4) (RK45).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.integrate import DOP853, RK45

#: step-size control constants of scipy's RungeKutta solvers
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
DOP853_STAGES = DOP853.n_stages  # 12
RK45_STAGES = RK45.n_stages  # 6
DOP853_ERR_ORDER = DOP853.error_estimator_order  # 7
RK45_ERR_ORDER = RK45.error_estimator_order  # 4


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
    A[:n, :n] = DOP853.A
    A[n + 1:, :] = DOP853.A_EXTRA
    C = np.zeros(16)
    C[:n] = DOP853.C
    C[n + 1:] = DOP853.C_EXTRA
    A45 = np.zeros((7, 7))
    A45[:RK45_STAGES, :RK45_STAGES - 1] = RK45.A
    C45 = np.zeros(7)
    C45[:RK45_STAGES] = RK45.C
    arrays = (A, np.array(DOP853.B, float), C, np.array(DOP853.E3, float), np.array(DOP853.E5, float),
              np.array(DOP853.D, float), A45, np.array(RK45.B, float), C45, np.array(RK45.E, float))
    return Tableau(*(np.ascontiguousarray(a, dtype=np.float64) for a in arrays))


TABLEAU = _tableau()
