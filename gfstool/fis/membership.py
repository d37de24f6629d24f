"""Membership function kernels, vectorized over any leading axes.

Type codes are shared by the compiled arrays, the numpy kernels and the numba kernels.
"""

from __future__ import annotations

import numpy as np

TRI, TRAP, GAUSS, GBELL, SIGMOID, CONSTANT, LINEAR = range(7)
CODES = {"tri": TRI, "trap": TRAP, "gauss": GAUSS, "gbell": GBELL, "sigmoid": SIGMOID,
         "constant": CONSTANT, "linear": LINEAR}
NAMES = {v: k for k, v in CODES.items()}


def trapezoid(x: np.ndarray, a, b, c, d) -> np.ndarray:
    """Trapezoid (a <= b <= c <= d), 1 on [b, c]. A vertical edge (a == b or c == d) is a shoulder:
    1 from the edge inwards, matching MATLAB's trapmf/trimf at x == a == b."""
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = np.where(b > a, (x - a) / np.where(b > a, b - a, 1.0), np.where(x >= a, 1.0, 0.0))
        fall = np.where(d > c, (d - x) / np.where(d > c, d - c, 1.0), np.where(x <= d, 1.0, 0.0))
    return np.clip(np.minimum(rise, fall), 0.0, 1.0)


def membership(kind: int, p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """mu of one MF type. ``p (..., 4)`` parameters broadcast against ``x (...)``."""
    if kind == TRI:
        return trapezoid(x, p[..., 0], p[..., 1], p[..., 1], p[..., 2])
    if kind == TRAP:
        return trapezoid(x, p[..., 0], p[..., 1], p[..., 2], p[..., 3])
    if kind == GAUSS:
        return np.exp(-0.5 * ((x - p[..., 1]) / p[..., 0]) ** 2)
    if kind == GBELL:
        return 1.0 / (1.0 + np.abs((x - p[..., 2]) / p[..., 0]) ** (2.0 * p[..., 1]))
    if kind == SIGMOID:
        with np.errstate(over="ignore"):
            return 1.0 / (1.0 + np.exp(-p[..., 0] * (x - p[..., 1])))
    raise ValueError(f"not a membership function type code: {kind}")


def membership_mixed(types: np.ndarray, p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """mu for MFs of mixed types. ``types (M,)``, ``p (..., M, 4)``, ``x (..., M)`` -> ``(..., M)``."""
    present = np.unique(types)
    if len(present) == 1:
        return membership(int(present[0]), p, x)
    out = np.empty(np.broadcast_shapes(x.shape, p.shape[:-1]))
    x = np.broadcast_to(x, out.shape)  # x may broadcast along the MF axis (size 1): select after broadcasting
    for kind in present:
        sel = types == kind
        out[..., sel] = membership(int(kind), p[..., sel, :], x[..., sel])
    return out


def mf_centre(kind: int, p: np.ndarray) -> np.ndarray:
    """The 'centre' used by weighted-average-of-centres defuzzification: the peak (tri), plateau middle
    (trap), mean (gauss, gbell) or the 0.5 crossing (sigmoid)."""
    if kind == TRI:
        return p[..., 1]
    if kind == TRAP:
        return 0.5 * (p[..., 1] + p[..., 2])
    if kind == GAUSS:
        return p[..., 1]
    if kind == GBELL:
        return p[..., 2]
    if kind == SIGMOID:
        return p[..., 1]
    raise ValueError(f"not a membership function type code: {kind}")
