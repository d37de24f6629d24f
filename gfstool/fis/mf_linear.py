"""Piecewise-linear and crisp membership functions: triangle, trapezoid, ramp, rectangle, binary, discrete.

Each MF has three implementations with the same definition (docs/fis.md gives the formulas and sources):

- ``np_<name>(p, x)``: numpy, ``p (..., W)`` parameter rows broadcast against ``x (...)``;
- ``nb_<name>(prm, j, x)``: numba scalar, parameters ``prm[j, :]`` (rows are indexed, not sliced: array
  views in a hot loop cost reference counting);
- ``ref_<name>(p, x)``: plain Python on a list of floats, the test oracle (shares no code with the others).
"""

from __future__ import annotations

import math

import numpy as np

from gfstool.fis._jit import jit

# --------------------------------------------------------------------------------- trapezoid, triangle


def trapezoid(x: np.ndarray, a, b, c, d) -> np.ndarray:
    """Trapezoid (a <= b <= c <= d), 1 on [b, c]. A vertical edge (a == b or c == d) is a shoulder:
    1 from the edge inwards, matching MATLAB's trapmf/trimf at x == a == b."""
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = np.where(b > a, (x - a) / np.where(b > a, b - a, 1.0), np.where(x >= a, 1.0, 0.0))
        fall = np.where(d > c, (d - x) / np.where(d > c, d - c, 1.0), np.where(x <= d, 1.0, 0.0))
    return np.clip(np.minimum(rise, fall), 0.0, 1.0)


def np_tri(p, x):
    return trapezoid(x, p[..., 0], p[..., 1], p[..., 1], p[..., 2])


def np_trap(p, x):
    return trapezoid(x, p[..., 0], p[..., 1], p[..., 2], p[..., 3])


@jit
def trap_mu(x, a, b, c, d):
    """Trapezoid membership with the shoulder convention of ``trapezoid``."""
    if b > a:
        rise = (x - a) / (b - a)
    else:
        rise = 1.0 if x >= a else 0.0
    if d > c:
        fall = (d - x) / (d - c)
    else:
        fall = 1.0 if x <= d else 0.0
    v = min(rise, fall)
    if v < 0.0:
        return 0.0
    if v > 1.0:
        return 1.0
    return v


@jit
def nb_tri(prm, j, x):
    return trap_mu(x, prm[j, 0], prm[j, 1], prm[j, 1], prm[j, 2])


@jit
def nb_trap(prm, j, x):
    return trap_mu(x, prm[j, 0], prm[j, 1], prm[j, 2], prm[j, 3])


def ref_trap(p, x):
    a, b, c, d = p
    if x < a or x > d:
        return 0.0
    if x < b:
        return (x - a) / (b - a)
    if x <= c:
        return 1.0
    return (d - x) / (d - c)


def ref_tri(p, x):
    return ref_trap([p[0], p[1], p[1], p[2]], x)


# ------------------------------------------------------------------------------------------- ramp
# fuzzylite Ramp(start, end): 0 at start, 1 at end, linear between; increasing when start < end,
# decreasing when start > end. MATLAB linsmf [a b] is ramp(a, b), linzmf [a b] is ramp(b, a).


def np_ramp(p, x):
    s, e = p[..., 0], p[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        v = (x - s) / (e - s)
    return np.clip(v, 0.0, 1.0)


@jit
def nb_ramp(prm, j, x):
    s = prm[j, 0]
    e = prm[j, 1]
    v = (x - s) / (e - s)
    if v < 0.0:
        return 0.0
    if v > 1.0:
        return 1.0
    return v


def ref_ramp(p, x):
    s, e = p
    if s < e:
        return 0.0 if x <= s else (1.0 if x >= e else (x - s) / (e - s))
    return 0.0 if x >= s else (1.0 if x <= e else (s - x) / (s - e))


# -------------------------------------------------------------------------------- rectangle, binary


def np_rectangle(p, x):
    lo = np.minimum(p[..., 0], p[..., 1])
    hi = np.maximum(p[..., 0], p[..., 1])
    return ((x >= lo) & (x <= hi)).astype(float)


@jit
def nb_rectangle(prm, j, x):
    lo = min(prm[j, 0], prm[j, 1])
    hi = max(prm[j, 0], prm[j, 1])
    return 1.0 if lo <= x <= hi else 0.0


def ref_rectangle(p, x):
    return 1.0 if min(p) <= x <= max(p) else 0.0


def np_binary(p, x):
    s, d = p[..., 0], p[..., 1]
    return (((d > s) & (x >= s)) | ((d < s) & (x <= s))).astype(float)


@jit
def nb_binary(prm, j, x):
    s = prm[j, 0]
    d = prm[j, 1]
    if (d > s and x >= s) or (d < s and x <= s):
        return 1.0
    return 0.0


def ref_binary(p, x):
    s, d = p
    if d > s:
        return 1.0 if x >= s else 0.0
    if d < s:
        return 1.0 if x <= s else 0.0
    return 0.0


# ------------------------------------------------------------------------------------------ discrete
# Points (x1, y1, x2, y2, ...) with x sorted: linear interpolation, the end values held outside
# (numpy.interp, as fuzzylite's Discrete; at a repeated x, a jump, the rightmost point's y). Compiled rows
# are padded with nan after the last pair.


def np_discrete(p, x):
    n = p.shape[-1] // 2
    xs, ys = p[..., 0:2 * n:2], p[..., 1:2 * n:2]
    valid = ~np.isnan(xs)
    count = valid.sum(axis=-1)
    last = np.maximum(count - 1, 0)
    x_last = np.take_along_axis(xs, last[..., None], -1)[..., 0]
    y_last = np.take_along_axis(ys, last[..., None], -1)[..., 0]
    out = np.where(x < xs[..., 0], ys[..., 0], y_last)
    done = (x < xs[..., 0]) | (x >= x_last)
    for k in range(n - 1):
        x0, x1, y0, y1 = xs[..., k], xs[..., k + 1], ys[..., k], ys[..., k + 1]
        inside = ~done & (x >= x0) & (x < x1)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = y0 + (x - x0) * (y1 - y0) / (x1 - x0)
        out = np.where(inside, v, out)
        done = done | inside
    return np.where(np.isnan(x), np.nan, out)


@jit
def nb_discrete(prm, j, x):
    W = prm.shape[1]
    n = 0
    while 2 * n + 1 < W and not math.isnan(prm[j, 2 * n]):
        n += 1
    if x < prm[j, 0]:
        return prm[j, 1]
    if x >= prm[j, 2 * (n - 1)]:
        return prm[j, 2 * n - 1]
    for k in range(n - 1):
        x0 = prm[j, 2 * k]
        x1 = prm[j, 2 * k + 2]
        if x0 <= x < x1:
            y0 = prm[j, 2 * k + 1]
            return y0 + (x - x0) * (prm[j, 2 * k + 3] - y0) / (x1 - x0)
    return math.nan


def ref_discrete(p, x):
    xs, ys = list(p[0::2]), list(p[1::2])
    if x < xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    for x0, x1, y0, y1 in zip(xs, xs[1:], ys, ys[1:]):
        if x0 <= x < x1:
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    return math.nan
