"""Membership function kernels, vectorized over any leading axes (numpy forms from the registry).

Type codes are shared by the compiled arrays, the numpy kernels and the numba kernels; the functions
themselves live in ``mf_linear`` / ``mf_smooth`` and are listed in ``gfstool.fis.registry``.
"""

from __future__ import annotations

import numpy as np

from gfstool.fis.mf_linear import trapezoid
from gfstool.fis.registry import BY_CODE, CODES

TRI, TRAP, GAUSS, GBELL, SIGMOID, CONSTANT, LINEAR = (CODES[k] for k in
                                                      ("tri", "trap", "gauss", "gbell", "sigmoid", "constant", "linear"))
NAMES = {v: k for k, v in CODES.items()}


def membership(kind: int, p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """mu of one MF type. ``p (..., W)`` parameters broadcast against ``x (...)``."""
    t = BY_CODE.get(int(kind))
    if t is None or t.np is None:
        raise ValueError(f"not a membership function type code: {kind}")
    return t.np(p, x)


def term_membership(kind: str, params, x: np.ndarray) -> np.ndarray:
    """mu of one term given by its spec ``kind`` and ``params`` over ``x``, its parameters laid out as in the
    compiled arrays (at least 4 slots; unused slots 0, or NaN for a discrete term's missing points)."""
    p = np.full(max(4, len(params)), np.nan if kind == "discrete" else 0.0)
    p[: len(params)] = params
    return membership(CODES[kind], p, x)


def membership_mixed(types: np.ndarray, p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """mu for MFs of mixed types. ``types (M,)``, ``p (..., M, W)``, ``x (..., M)`` -> ``(..., M)``."""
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
    """The 'centre' used by weighted-average-of-centres defuzzification (registry ``centre``): the peak
    (tri), plateau middle (trap), mean (gauss, gbell), the 0.5 crossing (sigmoid), ..."""
    t = BY_CODE.get(int(kind))
    if t is None or t.centre is None:
        raise ValueError(f"not a membership function type code with a centre: {kind}")
    return t.centre(p)


__all__ = ["CODES", "CONSTANT", "GAUSS", "GBELL", "LINEAR", "NAMES", "SIGMOID", "TRAP", "TRI", "membership",
           "membership_mixed", "mf_centre", "trapezoid"]
