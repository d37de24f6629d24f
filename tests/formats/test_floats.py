"""``gfstool.formats.floats``: the numba float text equals Python's ``repr`` and the numba parser equals
``float``, bit for bit, on random bit patterns, the edges of the format and random decimal strings."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gfstool.formats import floats as F


def _bits(v) -> np.ndarray:
    return np.asarray(v, dtype=float).view(np.uint64)


def _edges() -> np.ndarray:
    p2 = np.ldexp(1.0, np.arange(-1074, 1024))
    sub = np.arange(1, 20001, dtype=np.uint64).view(np.float64)  # the smallest subnormals, one by one
    p10 = np.array([float(f"1e{e}") for e in range(-323, 309)] + [float(f"5e{e}") for e in range(-324, 308)])
    v = np.concatenate([p2, np.nextafter(p2, 0), np.nextafter(p2, np.inf), sub, p10,
                        [0.0, -0.0, np.inf, -np.inf, np.nan, 1e-310, 2.0 ** 53 + 2, 9007199254740993.0,
                         1e15, 1e16 - 2, 1e16, 1e-4, 1e-5, 0.1, 1 / 3, np.finfo(float).max, np.finfo(float).tiny]])
    return np.concatenate([v, -v])


def test_repr_equals_python_on_edges_and_random_bit_patterns():
    rng = np.random.default_rng(12)
    bits = rng.integers(0, 2**64 - 1, 200_000, dtype=np.uint64, endpoint=True)
    for v in (_edges(), bits.view(np.float64), rng.uniform(-100, 100, 100_000),
              rng.integers(-2**53, 2**53, 50_000).astype(float)):
        got = F.reprs(v)
        want = [repr(x) for x in v.tolist()]
        bad = [(g, w) for g, w in zip(got, want) if g != w]
        assert not bad, bad[:5]


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True))
@example(-0.0)
@example(1e-310)
@example(5e-324)
@example(float("nan"))
@example(float("-inf"))
def test_repr_equals_python(v):
    assert F.reprs(np.array([v])) == [repr(v)]


@nb.njit
def _parse_all(buf, starts, ends, out, status):
    for i in range(starts.shape[0]):
        out[i], status[i] = F.parse_cell(buf, starts[i], ends[i])


def _parse(cells: list[str]) -> tuple[np.ndarray, np.ndarray]:
    raw = [c.encode() for c in cells]
    buf = np.frombuffer(b"".join(raw) or b" ", dtype=np.uint8)
    ends = np.cumsum([len(r) for r in raw], dtype=np.int64)
    starts = ends - [len(r) for r in raw]
    out, status = np.empty(len(cells)), np.empty(len(cells), dtype=np.int64)
    _parse_all(buf, starts, ends, out, status)
    return out, status


def _check_parse(cells: list[str]) -> int:
    """Every cell the parser decides equals ``float`` bit for bit; SLOW cells are grammatical for ``float``;
    BAD cells are not numbers by the module's grammar. Returns the number decided in numba."""
    out, status = _parse(cells)
    fast = 0
    for c, v, s in zip(cells, out.tolist(), status.tolist()):
        assert (s == F.BAD) != _grammatical(c), (c, s)
        if s == F.BAD:
            continue
        w = float(c)
        if s == F.OK:
            fast += 1
            assert _bits(v) == _bits(w), (c, v, w)
    return fast


def _grammatical(c: str) -> bool:
    import re

    return bool(re.fullmatch(r"[+-]?(([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?|inf|infinity|nan)", c, re.IGNORECASE))


def test_parse_equals_float_on_repr_and_printf_texts():
    rng = np.random.default_rng(5)
    bits = rng.integers(0, 2**64 - 1, 100_000, dtype=np.uint64, endpoint=True).view(np.float64)
    finite = bits[np.isfinite(bits)].tolist()
    for cells in ([repr(v) for v in finite], ["%.17g" % v for v in finite], ["%.6e" % v for v in finite],
                  [repr(v) for v in rng.uniform(0, 100, 100_000).tolist()]):
        assert _check_parse(cells) > 0.99 * len(cells)  # undecided in numba: rare (subnormals, ~0.3% of bits)
    _check_parse([repr(v) for v in _edges().tolist()])  # mostly subnormals: left to float()


def test_parse_edge_texts():
    cells = ["0", "-0", "+0.0", "00012", "1.", ".5", "+.5", "-.5e-3", "1E+05", "1e400", "-1e-400", "5e-324",
             "2.4703282292062328e-324", "2.4703282292062327e-324", "9007199254740993", "1.7976931348623158e308",
             "1.7976931348623159e308", "0.30000000000000004", "123456789012345678901234567890", "inf", "-Infinity",
             "NaN", "", ".", "-", "+", "e5", "1e", "1e+", ".e1", "1..2", "1e5.5", "infinit", "1 2", "0x10", "1_0",
             "1d5", "\u0663", "--1", "1e-", "nan(1)"]
    _check_parse(cells)
    out, status = _parse(["-0", "1e", "inf"])
    assert math.copysign(1, out[0]) == -1 and status.tolist() == [F.OK, F.BAD, F.SLOW]


_DIGITS = st.text("0123456789", min_size=1, max_size=25)


@settings(max_examples=300, deadline=None)
@given(sign=st.sampled_from(["", "-", "+"]), whole=st.one_of(st.just(""), _DIGITS),
       frac=st.one_of(st.none(), st.text("0123456789", max_size=25)),
       exp=st.one_of(st.none(), st.integers(-400, 400)))
@example(sign="", whole="4", frac="9406564584124654", exp=-324)  # the smallest subnormal
@example(sign="", whole="2", frac="4703282292062327208828439643411068618252990130716238221279284125033775364",
         exp=-324)  # halfway between 0 and the smallest subnormal
def test_parse_equals_float_on_random_decimals(sign, whole, frac, exp):
    text = sign + whole + ("" if frac is None else "." + frac) + ("" if exp is None else f"e{exp}")
    _check_parse([text])
