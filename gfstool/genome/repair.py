"""Pure, vectorized repair of decoded MF parameters: every individual becomes a valid FIS.

All functions take ``p (P, n)`` (one term's parameters for P individuals) and return a new array.
"""

from __future__ import annotations

import numpy as np

#: the narrowest MF support kept by repair, as a fraction of the universe width
MIN_WIDTH_FRACTION = 1e-6


def min_width(lo: float, hi: float) -> float:
    """Smallest support width (or gauss/gbell width) repair allows on the universe [lo, hi]."""
    return MIN_WIDTH_FRACTION * (hi - lo)


def repair_points(p: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """tri/trap points ``(P, n)`` -> sorted, inside [lo, hi], first-to-last width >= ``min_width``.

    A non-finite point becomes the universe midpoint (+inf / -inf clip to hi / lo). A support narrower
    than the minimum is widened about its middle (moved inwards at the universe edges); the inner points
    are then clipped into the new support, so the order is kept.
    """
    p = np.array(p, dtype=float, copy=True)
    mid = 0.5 * (lo + hi)
    p = np.where(np.isnan(p), mid, p)
    p = np.sort(np.clip(p, lo, hi), axis=-1)
    w = min_width(lo, hi)
    narrow = (p[..., -1] - p[..., 0]) < w
    if narrow.any():
        centre = np.clip(0.5 * (p[..., 0] + p[..., -1]), lo + 0.5 * w, hi - 0.5 * w)
        a = np.where(narrow, centre - 0.5 * w, p[..., 0])
        d = np.where(narrow, centre + 0.5 * w, p[..., -1])
        # a and d are exactly representable neighbours only up to rounding: clip keeps a >= lo, d <= hi
        a, d = np.maximum(a, lo), np.minimum(d, hi)
        p = np.clip(p, a[..., None], d[..., None])
        p[..., 0], p[..., -1] = a, d
    return p


def repair_params(kind: str, p: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Parameters ``(P, n)`` of one term of shape ``kind`` on the universe [lo, hi], made valid.

    tri/trap: ``repair_points``. gauss ``(sigma, c)``, gbell ``(a, b, c)``: width >= ``min_width``,
    centre inside [lo, hi]; gbell's b nan -> 1. sigmoid ``(a, c)``: c inside [lo, hi], a nan -> 0.
    constant: inside [lo, hi]. linear: non-finite coefficients -> 0.
    """
    if kind in ("tri", "trap"):
        return repair_points(p, lo, hi)
    p = np.array(p, dtype=float, copy=True)
    mid, w = 0.5 * (lo + hi), min_width(lo, hi)

    def centre(c: np.ndarray) -> np.ndarray:
        return np.clip(np.where(np.isnan(c), mid, c), lo, hi)

    if kind == "gauss":
        p[..., 0] = np.clip(np.where(np.isnan(p[..., 0]), 0.25 * (hi - lo), np.abs(p[..., 0])), w, None)
        p[..., 1] = centre(p[..., 1])
    elif kind == "gbell":
        p[..., 0] = np.clip(np.where(np.isnan(p[..., 0]), 0.25 * (hi - lo), np.abs(p[..., 0])), w, None)
        p[..., 1] = np.where(np.isfinite(p[..., 1]), p[..., 1], 1.0)
        p[..., 2] = centre(p[..., 2])
    elif kind == "sigmoid":
        p[..., 0] = np.where(np.isfinite(p[..., 0]), p[..., 0], 0.0)
        p[..., 1] = centre(p[..., 1])
    elif kind == "constant":
        p = centre(p)
    elif kind == "linear":
        p = np.where(np.isfinite(p), p, 0.0)
    else:
        from gfstool.fis.registry import BY_NAME  # local: the registry imports this module

        if kind not in BY_NAME:
            raise ValueError(f"unknown shape {kind!r}")
        return BY_NAME[kind].repair(p, lo, hi)
    return p


def repair_columns(p: np.ndarray, lo: float, hi: float, *, widths=(), centres=(), slopes=()) -> np.ndarray:
    """Column-wise repair ``(P, n)``: ``widths`` |w| >= ``min_width`` (nan -> a quarter of the universe),
    ``centres`` inside [lo, hi] (nan -> the middle), ``slopes`` non-finite -> 0. Other columns unchanged."""
    p = np.array(p, dtype=float, copy=True)
    mid, w = 0.5 * (lo + hi), min_width(lo, hi)
    for k in widths:
        p[..., k] = np.clip(np.where(np.isnan(p[..., k]), 0.25 * (hi - lo), np.abs(p[..., k])), w, None)
    for k in centres:
        p[..., k] = np.clip(np.where(np.isnan(p[..., k]), mid, p[..., k]), lo, hi)
    for k in slopes:
        p[..., k] = np.where(np.isfinite(p[..., k]), p[..., k], 0.0)
    return p


def repair_ramp(p: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Ramp ``(start, end)``: both inside [lo, hi], ``|end - start| >= min_width`` keeping the direction
    (a tie rises); the end moves, or the start where the end is at the universe edge."""
    p = repair_columns(p, lo, hi, centres=(0, 1))
    w = min_width(lo, hi)
    s, e = p[..., 0], p[..., 1]
    up = e >= s
    narrow = np.abs(e - s) < w
    e_up = np.where(s + w <= hi, s + w, hi)
    s_up = np.where(s + w <= hi, s, hi - w)
    e_dn = np.where(s - w >= lo, s - w, lo)
    s_dn = np.where(s - w >= lo, s, lo + w)
    p[..., 0] = np.where(narrow, np.where(up, s_up, s_dn), s)
    p[..., 1] = np.where(narrow, np.where(up, e_up, e_dn), e)
    return p


def repair_discrete(p: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Discrete ``(x1, y1, ..., xn, yn)``: the x sorted inside [lo, hi], the y inside [0, 1] (nan -> 0)."""
    p = np.array(p, dtype=float, copy=True)
    mid = 0.5 * (lo + hi)
    xs = np.sort(np.clip(np.where(np.isnan(p[..., 0::2]), mid, p[..., 0::2]), lo, hi), axis=-1)
    p[..., 0::2] = xs
    p[..., 1::2] = np.clip(np.where(np.isnan(p[..., 1::2]), 0.0, p[..., 1::2]), 0.0, 1.0)
    return p


def clip_genes(X: np.ndarray, lower: np.ndarray, upper: np.ndarray, integer: np.ndarray) -> np.ndarray:
    """Copy of X (P, G) inside [lower, upper]: nan -> the bounds' midpoint, integer genes rounded."""
    X = np.array(X, dtype=float, copy=True)
    X = np.where(np.isnan(X), 0.5 * (lower + upper), X)
    X = np.clip(X, lower, upper)
    X[:, integer] = np.clip(np.round(X[:, integer]), lower[integer], upper[integer])
    return X


__all__ = ["MIN_WIDTH_FRACTION", "clip_genes", "min_width", "repair_columns", "repair_discrete", "repair_params",
           "repair_points", "repair_ramp"]
