"""T-norms (AND, implication) and s-norms (OR, aggregation): numpy, numba and reference forms.

Codes: t-norms ``T_*``, s-norms ``S_*`` (the order of ``registry.TNORMS`` / ``registry.SNORMS``; min/prod
and max/probor keep the codes 0/1 they always had). The aggregation of a Mamdani output uses the
s-norm codes through ``registry.AGG_SNORM`` (aggregation codes 0 max, 1 sum, 2 probor are older).
Formulas are fuzzylite's (``fuzzylite/norm.py``); docs/fis.md lists them with their sources.
"""

from __future__ import annotations

import math

import numpy as np

from gfstool.fis._jit import jit

T_MIN, T_PROD, T_BOUNDED, T_DRASTIC, T_EINSTEIN, T_HAMACHER, T_NILPOTENT = range(7)
S_MAX, S_PROBOR, S_BOUNDED, S_DRASTIC, S_EINSTEIN, S_HAMACHER, S_NILPOTENT, S_NORMALIZED, S_SUM = range(9)


def np_tnorm(code: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """T(a, b) elementwise (broadcast)."""
    if code == T_MIN:
        return np.minimum(a, b)
    if code == T_PROD:
        return a * b
    if code == T_BOUNDED:
        return np.maximum(0.0, a + b - 1.0)
    if code == T_DRASTIC:
        return np.where(np.maximum(a, b) == 1.0, np.minimum(a, b), 0.0)
    if code == T_EINSTEIN:
        return (a * b) / (2.0 - (a + b - a * b))
    if code == T_HAMACHER:
        s = a + b
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(s != 0.0, (a * b) / (s - a * b), 0.0)
    if code == T_NILPOTENT:
        return np.where(a + b > 1.0, np.minimum(a, b), 0.0)
    raise ValueError(f"not a t-norm code: {code}")


def np_snorm(code: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """S(a, b) elementwise (broadcast)."""
    if code == S_MAX:
        return np.maximum(a, b)
    if code == S_PROBOR:
        return a + b - a * b
    if code == S_BOUNDED:
        return np.minimum(1.0, a + b)
    if code == S_DRASTIC:
        return np.where(np.minimum(a, b) == 0.0, np.maximum(a, b), 1.0)
    if code == S_EINSTEIN:
        return (a + b) / (1.0 + a * b)
    if code == S_HAMACHER:
        p = a * b
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(p != 1.0, (a + b - 2.0 * p) / (1.0 - p), 1.0)
    if code == S_NILPOTENT:
        return np.where(a + b < 1.0, np.maximum(a, b), 1.0)
    if code == S_NORMALIZED:
        return (a + b) / np.maximum(1.0, a + b)
    if code == S_SUM:
        return a + b
    raise ValueError(f"not an s-norm code: {code}")


def np_tnorm_reduce(code: int, m: np.ndarray, axis: int = -1) -> np.ndarray:
    """Fold T over ``axis`` in order, starting from 1 (every t-norm's identity)."""
    m = np.moveaxis(m, axis, -1)
    if code == T_MIN:
        return m.min(axis=-1)
    if code == T_PROD:
        return m.prod(axis=-1)
    acc = np.ones(m.shape[:-1])
    for k in range(m.shape[-1]):
        acc = np_tnorm(code, acc, m[..., k])
    return acc


def np_snorm_reduce(code: int, m: np.ndarray, axis: int = -1) -> np.ndarray:
    """Fold S over ``axis`` in order, starting from 0 (every s-norm's identity). max and probor are the
    closed forms the evaluator always used (probor as ``-expm1(sum log1p(-m))``, see ``evaluate._probor``)."""
    m = np.moveaxis(m, axis, -1)
    if code == S_MAX:
        return m.max(axis=-1)
    if code == S_SUM:
        return m.sum(axis=-1)
    if code == S_PROBOR:
        with np.errstate(divide="ignore"):
            return -np.expm1(np.log1p(-np.minimum(m, 1.0)).sum(axis=-1))
    acc = np.zeros(m.shape[:-1])
    for k in range(m.shape[-1]):
        acc = np_snorm(code, acc, m[..., k])
    return acc


@jit
def nb_tnorm(code, a, b):
    if code == T_MIN:
        return min(a, b)
    if code == T_PROD:
        return a * b
    if code == T_BOUNDED:
        return max(0.0, a + b - 1.0)
    if code == T_DRASTIC:
        return min(a, b) if max(a, b) == 1.0 else 0.0
    if code == T_EINSTEIN:
        return (a * b) / (2.0 - (a + b - a * b))
    if code == T_HAMACHER:
        s = a + b
        return (a * b) / (s - a * b) if s != 0.0 else 0.0
    if code == T_NILPOTENT:
        return min(a, b) if a + b > 1.0 else 0.0
    return math.nan


@jit
def nb_snorm(code, a, b):
    """S(a, b); probor here is the plain ``a + b - ab`` (the kernels fold probor in log space)."""
    if code == S_MAX:
        return max(a, b)
    if code == S_PROBOR:
        return a + b - a * b
    if code == S_BOUNDED:
        return min(1.0, a + b)
    if code == S_DRASTIC:
        return max(a, b) if min(a, b) == 0.0 else 1.0
    if code == S_EINSTEIN:
        return (a + b) / (1.0 + a * b)
    if code == S_HAMACHER:
        p = a * b
        return (a + b - 2.0 * p) / (1.0 - p) if p != 1.0 else 1.0
    if code == S_NILPOTENT:
        return max(a, b) if a + b < 1.0 else 1.0
    if code == S_NORMALIZED:
        return (a + b) / max(1.0, a + b)
    if code == S_SUM:
        return a + b
    return math.nan


def ref_tnorm(name: str, a: float, b: float) -> float:
    """Textbook t-norms by name (tests' oracle)."""
    if name == "min":
        return min(a, b)
    if name == "prod":
        return a * b
    if name == "bounded_difference":
        return max(0.0, a + b - 1)
    if name == "drastic":
        return b if a == 1 else (a if b == 1 else 0.0)
    if name == "einstein":
        return a * b / (2 - (a + b - a * b))
    if name == "hamacher":
        return 0.0 if a == b == 0 else a * b / (a + b - a * b)
    if name == "nilpotent_min":
        return min(a, b) if a + b > 1 else 0.0
    raise ValueError(name)


def ref_snorm(name: str, a: float, b: float) -> float:
    """Textbook s-norms by name (tests' oracle)."""
    if name == "max":
        return max(a, b)
    if name == "probor":
        return a + b - a * b
    if name == "bounded_sum":
        return min(1.0, a + b)
    if name == "drastic_sum":
        return b if a == 0 else (a if b == 0 else 1.0)
    if name == "einstein_sum":
        return (a + b) / (1 + a * b)
    if name == "hamacher_sum":
        return 1.0 if a * b == 1 else (a + b - 2 * a * b) / (1 - a * b)
    if name == "nilpotent_max":
        return max(a, b) if a + b < 1 else 1.0
    if name == "normalized_sum":
        return (a + b) / max(1.0, a + b)
    if name == "sum":
        return a + b
    raise ValueError(name)
