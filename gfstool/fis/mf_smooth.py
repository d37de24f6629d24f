"""Smooth membership functions: Gaussian family, bell, sigmoid family, S/Z/Pi shapes, concave, cosine, spike.

Same three forms per MF as ``mf_linear`` (``np_``, ``nb_``, ``ref_``); definitions and sources in
docs/fis.md. Parameter orders are the spec's (MATLAB's where MATLAB has the MF, else fuzzylite's).
"""

from __future__ import annotations

import math

import numpy as np

from gfstool.fis._jit import jit

# ------------------------------------------------------------------------------------------ gaussian


def np_gauss(p, x):
    return np.exp(-0.5 * ((x - p[..., 1]) / p[..., 0]) ** 2)


@jit
def nb_gauss(prm, j, x):
    z = (x - prm[j, 1]) / prm[j, 0]
    return math.exp(-0.5 * z * z)


def _ref_gauss(sigma, c, x):
    z = (x - c) / sigma
    return 0.0 if abs(z) > 1e150 else math.exp(-0.5 * z * z)  # z * z would overflow (OverflowError)


def ref_gauss(p, x):
    return _ref_gauss(p[0], p[1], x)


def np_gauss2(p, x):
    """MATLAB gauss2mf [sig1 c1 sig2 c2]: left Gaussian below c1, right Gaussian above c2, 1 between."""
    left = np.where(x < p[..., 1], np.exp(-0.5 * ((x - p[..., 1]) / p[..., 0]) ** 2), 1.0)
    right = np.where(x > p[..., 3], np.exp(-0.5 * ((x - p[..., 3]) / p[..., 2]) ** 2), 1.0)
    return left * right


@jit
def nb_gauss2(prm, j, x):
    v = 1.0
    if x < prm[j, 1]:
        z = (x - prm[j, 1]) / prm[j, 0]
        v = math.exp(-0.5 * z * z)
    if x > prm[j, 3]:
        z = (x - prm[j, 3]) / prm[j, 2]
        v *= math.exp(-0.5 * z * z)
    return v


def ref_gauss2(p, x):
    s1, c1, s2, c2 = p
    return (_ref_gauss(s1, c1, x) if x < c1 else 1.0) * (_ref_gauss(s2, c2, x) if x > c2 else 1.0)


def np_gbell(p, x):
    return 1.0 / (1.0 + np.abs((x - p[..., 2]) / p[..., 0]) ** (2.0 * p[..., 1]))


@jit
def nb_gbell(prm, j, x):
    return 1.0 / (1.0 + abs((x - prm[j, 2]) / prm[j, 0]) ** (2.0 * prm[j, 1]))


def ref_gbell(p, x):
    try:
        return 1.0 / (1.0 + abs((x - p[2]) / p[0]) ** (2 * p[1]))
    except OverflowError:  # the power overflows: mu underflows to 0
        return 0.0
    except ZeroDivisionError:  # 0 ** negative: mu is 0
        return 0.0


# ------------------------------------------------------------------------------------------- sigmoid


def _np_sig(a, c, x):
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-a * (x - c)))


def np_sigmoid(p, x):
    return _np_sig(p[..., 0], p[..., 1], x)


@jit
def _nb_sig(a, c, x):
    return 1.0 / (1.0 + math.exp(-a * (x - c)))


@jit
def nb_sigmoid(prm, j, x):
    return _nb_sig(prm[j, 0], prm[j, 1], x)


def _ref_sig(a, c, x):
    z = -a * (x - c)
    return 0.0 if z > 700 else 1.0 / (1.0 + math.exp(z))


def ref_sigmoid(p, x):
    return _ref_sig(p[0], p[1], x)


def np_dsigmoid(p, x):
    """MATLAB dsigmf [a1 c1 a2 c2]: |sig(a1, c1) - sig(a2, c2)| (MATLAB's dsigmf.m takes the abs)."""
    return np.abs(_np_sig(p[..., 0], p[..., 1], x) - _np_sig(p[..., 2], p[..., 3], x))


@jit
def nb_dsigmoid(prm, j, x):
    return abs(_nb_sig(prm[j, 0], prm[j, 1], x) - _nb_sig(prm[j, 2], prm[j, 3], x))


def ref_dsigmoid(p, x):
    return abs(_ref_sig(p[0], p[1], x) - _ref_sig(p[2], p[3], x))


def np_psigmoid(p, x):
    """MATLAB psigmf [a1 c1 a2 c2]: sig(a1, c1) * sig(a2, c2)."""
    return _np_sig(p[..., 0], p[..., 1], x) * _np_sig(p[..., 2], p[..., 3], x)


@jit
def nb_psigmoid(prm, j, x):
    return _nb_sig(prm[j, 0], prm[j, 1], x) * _nb_sig(prm[j, 2], prm[j, 3], x)


def ref_psigmoid(p, x):
    return _ref_sig(p[0], p[1], x) * _ref_sig(p[2], p[3], x)


def np_sigdiff(p, x):
    """fuzzylite SigmoidDifference [left rising falling right]: |sig(rising, left) - sig(falling, right)|."""
    return np.abs(_np_sig(p[..., 1], p[..., 0], x) - _np_sig(p[..., 2], p[..., 3], x))


@jit
def nb_sigdiff(prm, j, x):
    return abs(_nb_sig(prm[j, 1], prm[j, 0], x) - _nb_sig(prm[j, 2], prm[j, 3], x))


def ref_sigdiff(p, x):
    return abs(_ref_sig(p[1], p[0], x) - _ref_sig(p[2], p[3], x))


# -------------------------------------------------------------------------------- S, Z and Pi shapes


def _np_s(s, e, x):
    m = 0.5 * (s + e)
    return np.where(x <= s, 0.0, np.where(x <= m, 2.0 * ((x - s) / (e - s)) ** 2,
                                          np.where(x < e, 1.0 - 2.0 * ((x - e) / (e - s)) ** 2, 1.0)))


def _np_z(s, e, x):
    m = 0.5 * (s + e)
    return np.where(x <= s, 1.0, np.where(x < m, 1.0 - 2.0 * ((x - s) / (e - s)) ** 2,
                                          np.where(x < e, 2.0 * ((x - e) / (e - s)) ** 2, 0.0)))


def np_sshape(p, x):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isnan(x), np.nan, _np_s(p[..., 0], p[..., 1], x))


def np_zshape(p, x):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isnan(x), np.nan, _np_z(p[..., 0], p[..., 1], x))


def np_pishape(p, x):
    with np.errstate(divide="ignore", invalid="ignore"):
        v = _np_s(p[..., 0], p[..., 1], x) * _np_z(p[..., 2], p[..., 3], x)
    return np.where(np.isnan(x), np.nan, v)


@jit
def _nb_s(s, e, x):
    if x <= s:
        return 0.0
    if x <= 0.5 * (s + e):
        z = (x - s) / (e - s)
        return 2.0 * z * z
    if x < e:
        z = (x - e) / (e - s)
        return 1.0 - 2.0 * z * z
    if x >= e:
        return 1.0
    return math.nan


@jit
def _nb_z(s, e, x):
    if x <= s:
        return 1.0
    if x < 0.5 * (s + e):
        z = (x - s) / (e - s)
        return 1.0 - 2.0 * z * z
    if x < e:
        z = (x - e) / (e - s)
        return 2.0 * z * z
    if x >= e:
        return 0.0
    return math.nan


@jit
def nb_sshape(prm, j, x):
    return _nb_s(prm[j, 0], prm[j, 1], x)


@jit
def nb_zshape(prm, j, x):
    return _nb_z(prm[j, 0], prm[j, 1], x)


@jit
def nb_pishape(prm, j, x):
    return _nb_s(prm[j, 0], prm[j, 1], x) * _nb_z(prm[j, 2], prm[j, 3], x)


def _ref_s(a, b, x):
    if math.isnan(x):
        return math.nan
    if x <= a:
        return 0.0
    if x >= b:
        return 1.0
    if x <= (a + b) / 2:
        return 2 * ((x - a) / (b - a)) ** 2
    return 1 - 2 * ((x - b) / (b - a)) ** 2


def ref_sshape(p, x):
    return _ref_s(p[0], p[1], x)


def ref_zshape(p, x):
    a, b = p
    if math.isnan(x):
        return math.nan
    if x <= a:
        return 1.0
    if x >= b:
        return 0.0
    if x < (a + b) / 2:
        return 1 - 2 * ((x - a) / (b - a)) ** 2
    return 2 * ((x - b) / (b - a)) ** 2


def ref_pishape(p, x):
    return _ref_s(p[0], p[1], x) * ref_zshape(p[2:], x)


# --------------------------------------------------------------------------- concave, cosine, spike


def np_concave(p, x):
    i, e = p[..., 0], p[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        inc = (e - i) / (2.0 * e - i - x)
        dec = (i - e) / (i - 2.0 * e + x)
    v = np.where((i <= e) & (x < e), inc, np.where((i >= e) & (x > e), dec, 1.0))
    return np.where(np.isnan(x), np.nan, v)


@jit
def nb_concave(prm, j, x):
    i = prm[j, 0]
    e = prm[j, 1]
    if math.isnan(x):
        return math.nan
    if i <= e and x < e:
        return (e - i) / (2.0 * e - i - x)
    if i >= e and x > e:
        return (i - e) / (i - 2.0 * e + x)
    return 1.0


def ref_concave(p, x):
    i, e = p
    if math.isnan(x):
        return math.nan
    if i <= e and x < e:
        return (e - i) / (2 * e - i - x)
    if i >= e and x > e:
        return (i - e) / (i - 2 * e + x)
    return 1.0


def np_cosine(p, x):
    c, w = p[..., 0], p[..., 1]
    inside = np.isfinite(x) & (x >= c - 0.5 * w) & (x <= c + 0.5 * w)
    with np.errstate(invalid="ignore"):
        v = 0.5 * (1.0 + np.cos(2.0 / w * np.pi * (x - c)))
    return np.where(np.isnan(x), np.nan, np.where(inside, v, 0.0))


@jit
def nb_cosine(prm, j, x):
    c = prm[j, 0]
    w = prm[j, 1]
    if math.isnan(x):
        return math.nan
    if math.isfinite(x) and c - 0.5 * w <= x <= c + 0.5 * w:
        return 0.5 * (1.0 + math.cos(2.0 / w * math.pi * (x - c)))
    return 0.0


def ref_cosine(p, x):
    c, w = p
    if math.isnan(x):
        return math.nan
    if not (math.isfinite(x) and c - w / 2 <= x <= c + w / 2):
        return 0.0
    return (1 + math.cos(2 * math.pi * (x - c) / w)) / 2


def np_spike(p, x):
    return np.exp(-np.abs(10.0 / p[..., 1] * (x - p[..., 0])))


@jit
def nb_spike(prm, j, x):
    return math.exp(-abs(10.0 / prm[j, 1] * (x - prm[j, 0])))


def ref_spike(p, x):
    c, w = p
    return math.exp(-abs(10 * (x - c) / w))


# -------------------------------------------------------- Tsukamoto: the x at which a monotonic MF is y
# fuzzylite's Term.tsukamoto (height 1). Used by the weighted defuzzifiers of a Tsukamoto output.


def ts_ramp(p, y):
    return p[..., 0] + (p[..., 1] - p[..., 0]) * y


def ts_sigmoid(p, y):
    with np.errstate(divide="ignore", invalid="ignore"):
        return p[..., 1] + np.log(1.0 / y - 1.0) / -p[..., 0]


def ts_sshape(p, y):
    s, e = p[..., 0], p[..., 1]
    with np.errstate(invalid="ignore"):
        return np.where(y <= 0.5, s + (e - s) * np.sqrt(y / 2.0), e - (e - s) * np.sqrt((1.0 - y) / 2.0))


def ts_zshape(p, y):
    s, e = p[..., 0], p[..., 1]
    with np.errstate(invalid="ignore"):
        return np.where(y <= 0.5, e - (e - s) * np.sqrt(y / 2.0), s + (e - s) * np.sqrt((1.0 - y) / 2.0))


def ts_concave(p, y):
    i, e = p[..., 0], p[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return (i - e) / y + 2.0 * e - i


@jit
def nbts_ramp(prm, j, y):
    return prm[j, 0] + (prm[j, 1] - prm[j, 0]) * y


@jit
def nbts_sigmoid(prm, j, y):
    return prm[j, 1] + math.log(1.0 / y - 1.0) / -prm[j, 0]


@jit
def nbts_sshape(prm, j, y):
    s = prm[j, 0]
    e = prm[j, 1]
    if y <= 0.5:
        return s + (e - s) * math.sqrt(y / 2.0)
    return e - (e - s) * math.sqrt((1.0 - y) / 2.0)


@jit
def nbts_zshape(prm, j, y):
    s = prm[j, 0]
    e = prm[j, 1]
    if y <= 0.5:
        return e - (e - s) * math.sqrt(y / 2.0)
    return s + (e - s) * math.sqrt((1.0 - y) / 2.0)


@jit
def nbts_concave(prm, j, y):
    return (prm[j, 0] - prm[j, 1]) / y + 2.0 * prm[j, 1] - prm[j, 0]


def rts_ramp(p, y):
    return p[0] + (p[1] - p[0]) * y


def rts_sigmoid(p, y):
    if y <= 0.0:
        return -math.inf if p[0] > 0 else math.inf
    if y >= 1.0:
        return math.inf if p[0] > 0 else -math.inf
    return p[1] - math.log(1 / y - 1) / p[0]


def rts_sshape(p, y):
    s, e = p
    return s + (e - s) * math.sqrt(y / 2) if y <= 0.5 else e - (e - s) * math.sqrt((1 - y) / 2)


def rts_zshape(p, y):
    s, e = p
    return e - (e - s) * math.sqrt(y / 2) if y <= 0.5 else s + (e - s) * math.sqrt((1 - y) / 2)


def rts_concave(p, y):
    i, e = p
    return math.inf if y == 0 else (i - e) / y + 2 * e - i
