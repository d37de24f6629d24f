"""Exact float64 text conversion in numba, for the CSV point files of ``gfstool eval`` (``formats/points.py``).

* ``parse_cell(buf, lo, hi)``: the decimal number in ``buf[lo:hi]`` (uint8) as the correctly rounded float64
  (Eisel-Lemire: one 64x128-bit product with a table of powers of ten; Go's ``strconv`` and fast_float use
  it). A cell it cannot decide (more than 19 digits, a subnormal or overflowing result, the rare halfway
  ambiguity, ``inf``/``nan``) is flagged for Python's ``float``, so the result always equals ``float(text)``.
* ``write_repr(v, out, pos)``: Python's ``repr(float)`` text of ``v`` (shortest round-trip digits, the
  closest of them to ``v``; positional for decimal exponents -4..15, else ``1.5e-05`` style) into ``out``
  (Schubfach, R. Giulietti 2020, as in Java's ``Double.toString``, without Java's at-least-two-digits rule).

Both are checked against ``float`` and ``repr`` on random bit patterns in ``tests/formats/test_floats.py``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from gfstool.fis._jit import jit

U64 = np.uint64
MASK64 = (1 << 64) - 1

# ---------------------------------------------------------------------------------------- tables (exact)
P10_MIN, P10_MAX = -348, 347  # Eisel-Lemire: 10^e truncated to its 128 leading bits (hi, lo)
G_MIN, G_MAX = -330, 330      # Schubfach: g = floor(10^-k 2^-r) + 1 with 2^125 <= 10^-k 2^-r < 2^126


def _p10_table() -> np.ndarray:
    t = np.empty((P10_MAX - P10_MIN + 1, 2), dtype=np.uint64)
    for i, e in enumerate(range(P10_MIN, P10_MAX + 1)):
        if e >= 0:
            v = 10 ** e
            n = v.bit_length()
            v = v >> (n - 128) if n > 128 else v << (128 - n)
        else:
            d = 10 ** -e
            v = (1 << (d.bit_length() + 127)) // d  # 128 bits: d is not a power of two
        t[i, 0], t[i, 1] = v >> 64, v & MASK64
    return t


def _g_table() -> np.ndarray:
    t = np.empty((G_MAX - G_MIN + 1, 2), dtype=np.uint64)
    for i, k in enumerate(range(G_MIN, G_MAX + 1)):
        num, den = (10 ** -k, 1) if k <= 0 else (1, 10 ** k)
        r = num.bit_length() - den.bit_length() - 126  # then adjust so that the quotient has 126 bits
        while True:
            q = (num << -r) // den if r < 0 else num // (den << r)
            if q.bit_length() == 126:
                break
            r += 1 if q.bit_length() > 126 else -1
        g = q + 1
        t[i, 0], t[i, 1] = g >> 63, g & ((1 << 63) - 1)
    return t


P10 = _p10_table()
G = _g_table()


# ---------------------------------------------------------------------------------------- 64-bit helpers
@jit
def _mul128(a, b):
    """Unsigned 64x64 -> (hi, lo) 128-bit product."""
    m32 = U64(0xFFFFFFFF)
    a0, a1 = a & m32, a >> U64(32)
    b0, b1 = b & m32, b >> U64(32)
    p00, p01, p10, p11 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    mid = (p00 >> U64(32)) + (p01 & m32) + (p10 & m32)
    lo = (p00 & m32) | (mid << U64(32))
    hi = p11 + (p01 >> U64(32)) + (p10 >> U64(32)) + (mid >> U64(32))
    return hi, lo


@jit
def _clz(x):
    n = 0
    for s in (32, 16, 8, 4, 2, 1):
        if x >> U64(64 - s) == U64(0):
            n += s
            x = x << U64(s)
    return n


# ------------------------------------------------------------------------------------------------ parse
@jit
def _eisel_lemire(man, e10, neg):
    """(value, ok) for ``man * 10^e10`` (man > 0, at most 19 digits); ok False: leave it to ``float``."""
    if e10 < P10_MIN or e10 > P10_MAX:
        return 0.0, False
    clz = _clz(man)
    man = man << U64(clz)
    ret_exp2 = ((217706 * e10) >> 16) + 64 + 1023 - clz
    hi_t, lo_t = P10[e10 - P10_MIN, 0], P10[e10 - P10_MIN, 1]
    x_hi, x_lo = _mul128(man, hi_t)
    if x_hi & U64(0x1FF) == U64(0x1FF) and x_lo + man < man:
        y_hi, y_lo = _mul128(man, lo_t)
        m_hi, m_lo = x_hi, x_lo + y_hi
        if m_lo < x_lo:
            m_hi += U64(1)
        if m_hi & U64(0x1FF) == U64(0x1FF) and m_lo + U64(1) == U64(0) and y_lo + man < man:
            return 0.0, False
        x_hi, x_lo = m_hi, m_lo
    msb = x_hi >> U64(63)
    mant = x_hi >> (msb + U64(9))
    ret_exp2 -= 1 - int(msb)
    if x_lo == U64(0) and x_hi & U64(0x1FF) == U64(0) and mant & U64(3) == U64(1):
        return 0.0, False
    mant += mant & U64(1)
    mant >>= U64(1)
    if mant >> U64(53) > U64(0):
        mant >>= U64(1)
        ret_exp2 += 1
    if ret_exp2 <= 0 or ret_exp2 >= 0x7FF:
        return 0.0, False
    v = math.ldexp(float(mant), ret_exp2 - 1075)  # mant has 53 bits, the result is normal: exact
    return (-v if neg else v), True


OK, SLOW, BAD = 0, 1, 2  # parse_cell status: value exact / grammatical, ask float() / not a number


@jit
def _lower(c):
    return c | 32 if 65 <= c <= 90 else c


@jit
def _word(buf, lo, hi, w0, w1, w2):
    """Whether ``buf[lo:hi]`` is the 3-letter word (case-insensitive), or ``inf`` + ``inity``."""
    if hi - lo == 3:
        return _lower(buf[lo]) == w0 and _lower(buf[lo + 1]) == w1 and _lower(buf[lo + 2]) == w2
    if hi - lo == 8 and w0 == 105:  # "infinity"
        tail = (105, 110, 102, 105, 110, 105, 116, 121)
        for j in range(8):
            if _lower(buf[lo + j]) != tail[j]:
                return False
        return True
    return False


@jit
def _read_digits(buf, i, hi, man, nd, frac):
    """Read the digits from ``buf[i]`` into the mantissa ``man`` (uint64) holding ``nd`` significant digits (at
    most 19 kept): ``(i after them, man, nd, seen: digits read, e10: minus the fraction digits kept (frac 1),
    drop: a digit not kept changes the value)``. An integer digit beyond 19 always drops (its place would raise
    the exponent), a fraction digit only when it is not 0."""
    seen = 0
    e10 = 0
    drop = False
    while i < hi and 48 <= buf[i] <= 57:
        seen += 1
        if nd < 19:
            if man or buf[i] != 48:
                man = man * U64(10) + U64(buf[i] - 48)
                nd += 1 if man else 0
            e10 -= frac
        elif frac == 0 or buf[i] != 48:
            drop = True
        i += 1
    return i, man, nd, seen, e10, drop


@jit
def parse_cell(buf, lo, hi):
    """``(value, status)`` of the number in ``buf[lo:hi]`` (no surrounding blanks): ``[+-] digits [. digits]
    [e [+-] digits]`` (digits on at least one side of the point), or ``inf``, ``infinity``, ``nan``."""
    if lo >= hi:
        return 0.0, BAD
    neg = buf[lo] == 45
    i = lo + 1 if buf[lo] == 45 or buf[lo] == 43 else lo
    if i < hi and (_word(buf, i, hi, 105, 110, 102) or _word(buf, i, hi, 110, 97, 110)):
        return 0.0, SLOW
    i, man, nd, seen, e10, drop = _read_digits(buf, i, hi, U64(0), 0, 0)
    if i < hi and buf[i] == 46:
        i, man, nd, seen_f, e10, drop_f = _read_digits(buf, i + 1, hi, man, nd, 1)
        seen += seen_f
        drop = drop or drop_f
    if seen == 0:
        return 0.0, BAD
    if i < hi and (buf[i] == 101 or buf[i] == 69):
        i += 1
        eneg = i < hi and buf[i] == 45
        if i < hi and (buf[i] == 45 or buf[i] == 43):
            i += 1
        if i >= hi:
            return 0.0, BAD
        ex = 0
        while i < hi and 48 <= buf[i] <= 57:
            if ex < 100000:
                ex = ex * 10 + (buf[i] - 48)
            i += 1
        e10 += -ex if eneg else ex
    if i != hi:
        return 0.0, BAD
    if drop:  # more than 19 significant digits: rare, float() rounds them exactly
        return 0.0, SLOW
    if man == U64(0):
        return -0.0 if neg else 0.0, OK
    v, ok = _eisel_lemire(man, e10, neg)
    return v, OK if ok else SLOW


# ------------------------------------------------------------------------------------------------- repr
@jit
def _rop(g1, g0, cp):
    x1, _ = _mul128(g0, cp)
    y1, y0 = _mul128(g1, cp)
    z = (y0 >> U64(1)) + x1
    vbp = y1 + (z >> U64(63))
    m63 = U64(0x7FFFFFFFFFFFFFFF)
    return vbp | (((z & m63) + m63) >> U64(63))


@jit
def _schubfach(q, c):
    """Shortest decimal ``(f, e)``, f * 10^e, of ``c * 2^q`` that reads back to it, closest of those."""
    out = int(c & U64(1))
    cb = c << U64(2)
    cbr = cb + U64(2)
    if c != U64(1 << 52) or q == -1074:
        cbl = cb - U64(2)
        k = (q * 661971961083) >> 41
    else:
        cbl = cb - U64(1)
        k = (q * 661971961083 - 274743187321) >> 41
    h = q + ((-k * 913124641741) >> 38) + 2
    g1, g0 = G[k - G_MIN, 0], G[k - G_MIN, 1]
    vb = _rop(g1, g0, cb << U64(h))
    vbl = _rop(g1, g0, cbl << U64(h))
    vbr = _rop(g1, g0, cbr << U64(h))
    s = vb >> U64(2)
    sp10 = U64(10) * _mul128(s, U64(115292150460684698 << 4))[0]
    tp10 = sp10 + U64(10)
    upin = vbl + U64(out) <= sp10 << U64(2)
    wpin = (tp10 << U64(2)) + U64(out) <= vbr
    if upin != wpin:
        return (sp10 if upin else tp10), k
    t = s + U64(1)
    uin = vbl + U64(out) <= s << U64(2)
    win = (t << U64(2)) + U64(out) <= vbr
    if uin != win:
        return (s if uin else t), k
    two_st = (s + t) << U64(1)
    if vb < two_st or (vb == two_st and s & U64(1) == U64(0)):
        return s, k
    return t, k


@jit
def _put(out, pos, text):
    for j in range(text.shape[0]):
        out[pos + j] = text[j]
    return pos + text.shape[0]


_NAN = np.frombuffer(b"nan", dtype=np.uint8)
_INF = np.frombuffer(b"inf", dtype=np.uint8)
_ZERO = np.frombuffer(b"0.0", dtype=np.uint8)


@jit
def write_repr(bits, out, pos):
    """Write ``repr(v)`` of the float64 whose bits are ``bits`` (uint64: ``y.view(np.uint64)``) into ``out``
    (uint8) at ``pos``; returns the position after it (at most 24 bytes later)."""
    t = bits & U64((1 << 52) - 1)
    bq = int((bits >> U64(52)) & U64(0x7FF))
    if bq == 0x7FF and t != U64(0):
        return _put(out, pos, _NAN)
    if bits >> U64(63):
        out[pos] = 45
        pos += 1
    if bq == 0x7FF:
        return _put(out, pos, _INF)
    if bq == 0 and t == U64(0):
        return _put(out, pos, _ZERO)
    if bq:
        mq = 1075 - bq
        c = U64(1 << 52) | t
        f, e = U64(0), 0
        if 0 < mq < 53 and (c >> U64(mq)) << U64(mq) == c:  # an integer below 2^53: its own digits
            f = c >> U64(mq)
        else:
            f, e = _schubfach(-mq, c)
    else:
        f, e = _schubfach(-1074, t)
    while f % U64(10) == U64(0):
        f //= U64(10)
        e += 1
    n = 1
    while n < 20 and f >= _POW10_U64[n]:
        n += 1
    x = e + n - 1  # decimal exponent of the leading digit
    if 0 <= x < 16:
        if e >= 0:  # an integer: its digits, e zeros, ".0"
            pos = _digits(out, pos, f, n, 0)
            for _ in range(e):
                out[pos] = 48
                pos += 1
            out[pos] = 46
            out[pos + 1] = 48
            return pos + 2
        return _digits(out, pos, f, n, x + 1)
    if -4 <= x < 0:
        out[pos] = 48
        out[pos + 1] = 46
        pos += 2
        for _ in range(-x - 1):
            out[pos] = 48
            pos += 1
        return _digits(out, pos, f, n, 0)
    pos = _digits(out, pos, f, n, 1)
    out[pos] = 101
    out[pos + 1] = 45 if x < 0 else 43
    pos += 2
    ax = -x if x < 0 else x
    if ax >= 100:
        out[pos] = 48 + ax // 100
        pos += 1
    out[pos] = 48 + (ax // 10) % 10
    out[pos + 1] = 48 + ax % 10
    return pos + 2


_POW10_U64 = np.array([10 ** i for i in range(20)], dtype=np.uint64)


@jit
def _digits(out, pos, f, n, point):
    """The ``n`` digits of ``f`` at ``out[pos:]``, a ``.`` after the first ``point`` of them when 0 < point
    < n; returns the position after them."""
    dot = 1 if 0 < point < n else 0
    for i in range(n - 1, -1, -1):
        out[pos + i + (dot if i >= point else 0)] = 48 + int(f % U64(10))
        f //= U64(10)
    if dot:
        out[pos + point] = 46
    return pos + n + dot


@nb.njit(cache=True)
def _repr_all(bits, out, ends):
    pos = 0
    for i in range(bits.shape[0]):
        pos = write_repr(bits[i], out, pos)
        ends[i] = pos
    return pos


def reprs(v: np.ndarray) -> list[str]:
    """``[repr(float(x)) for x in v]`` through ``write_repr`` (for the tests and small outputs)."""
    v = np.ascontiguousarray(v, dtype=float).ravel()
    out = np.empty(25 * len(v), dtype=np.uint8)
    ends = np.empty(len(v), dtype=np.int64)
    _repr_all(v.view(np.uint64), out, ends)
    text = out[:ends[-1] if len(v) else 0].tobytes().decode("ascii")
    starts = np.r_[0, ends[:-1]]
    return [text[a:b] for a, b in zip(starts.tolist(), ends.tolist())]


__all__ = ["parse_cell", "write_repr", "reprs", "OK", "SLOW", "BAD"]
