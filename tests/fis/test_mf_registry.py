"""Every MF type of the registry: numpy == numba == the plain-Python reference, point by point, and the
membership stays in [0, 1].

Tolerance 1e-12 absolute: the three forms evaluate the same formula; they differ only in the order of a few
floating-point operations (e.g. ``(x - s) / (e - s)`` clipped vs a branch), a few ulps of values <= 1.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gfstool.fis import registry as REG
from gfstool.fis.fast import _centre, _tsukamoto, mf_any
from gfstool.fis.membership import membership, mf_centre
from strategies import ALL_SHAPES, MONOTONIC_SHAPES, term_params

SETTINGS = settings(max_examples=150, deadline=None)


def _row(kind: str, params: list[float], width: int = 14) -> np.ndarray:
    row = np.full(width, np.nan if kind == "discrete" else 0.0)
    row[: len(params)] = params
    return row


@st.composite
def mf_case(draw, shapes=ALL_SHAPES):
    kind = draw(st.sampled_from(shapes))
    lo = draw(st.integers(-10, 10)) * 0.5
    rng = (lo, lo + draw(st.sampled_from([0.3, 1.0, 5.0, 100.1])))
    params = draw(term_params(kind, rng))
    w = rng[1] - rng[0]
    xs = [rng[0] + k * w / 100 for k in draw(st.lists(st.integers(-40, 140), min_size=1, max_size=8))]
    xs += params[:: 2 if kind == "discrete" else 1]  # the corners themselves
    xs += draw(st.lists(st.floats(rng[0] - w, rng[1] + w, allow_nan=False), max_size=4))
    return kind, params, xs


@SETTINGS
@given(case=mf_case())
@example(case=("ramp", [1.0, 0.0], [0.0, 0.5, 1.0, -1.0, 2.0]))
@example(case=("sshape", [0.0, 1.0], [0.0, 0.5, 1.0, 0.25, 0.75]))
@example(case=("discrete", [0.0, 0.0, 0.0, 1.0, 1.0, 0.5], [-1.0, 0.0, 0.5, 1.0, 2.0]))
@example(case=("concave", [0.5, 0.5], [0.0, 0.5, 1.0]))
def test_numpy_numba_reference_agree(case):
    kind, params, xs = case
    t = REG.BY_NAME[kind]
    x = np.array(xs, dtype=float)
    row = _row(kind, params)
    got_np = membership(t.code, np.broadcast_to(row, (x.size, row.size)), x)
    prm = row[None, :].copy()
    got_nb = np.array([mf_any(t.code, prm, 0, float(v)) for v in x])
    want = np.array([t.ref(list(params), float(v)) for v in x])
    np.testing.assert_allclose(got_np, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got_nb, want, rtol=0, atol=1e-12)
    lo = 0.0
    assert np.all((want >= lo - 1e-15) & (want <= 1.0 + 1e-15)), (kind, params, xs, want)


@SETTINGS
@given(case=mf_case(tuple(s for s in ALL_SHAPES if s != "discrete")))
def test_centre_numpy_equals_numba_and_lies_in_the_parameters(case):
    kind, params, _ = case
    t = REG.BY_NAME[kind]
    row = _row(kind, params)
    c = float(mf_centre(t.code, row))
    assert c == pytest.approx(_centre(t.code, row[None, :].copy(), 0), abs=1e-12)
    assert min(params) - 1e-12 <= c <= max(params) + 1e-12 or kind in ("cosine", "spike")


@SETTINGS
@given(case=mf_case(MONOTONIC_SHAPES), y=st.sampled_from([0.05, 0.25, 0.5, 0.5000001, 0.75, 0.95, 1.0]))
def test_tsukamoto_inverts_the_membership(case, y):
    """mu(tsukamoto(y)) == y for each monotonic MF (where y is reached)."""
    kind, params, _ = case
    t = REG.BY_NAME[kind]
    row = _row(kind, params)
    x_np = float(t.tsukamoto[0](row, np.float64(y)))
    x_nb = _tsukamoto(t.code, row[None, :].copy(), 0, y)
    x_ref = t.tsukamoto[2](list(params), y)
    assert x_np == pytest.approx(x_ref, rel=1e-12, abs=1e-12) or (math.isinf(x_np) and x_np == x_ref)
    assert x_nb == pytest.approx(x_ref, rel=1e-12, abs=1e-12) or (math.isinf(x_nb) and x_nb == x_ref)
    if math.isfinite(x_ref) and not (kind == "concave" and params[0] == params[1]):  # i == e: a step
        assert t.ref(list(params), x_ref) == pytest.approx(y, abs=1e-9)


def test_every_type_has_a_code_names_and_three_forms():
    codes = [t.code for t in REG.MF_TYPES]
    assert sorted(codes) == list(range(len(codes)))
    for t in REG.MF_TYPES:
        assert t.formula and t.source
        if not t.sugeno and t.name not in REG.FORMULA_SHAPES:
            assert t.np is not None and t.nb is not None and t.ref is not None, t.name
            row = _row(t.name, [0.0, 1.0] if t.name == "discrete" else [0.1 * (k + 1) for k in range(t.n_params)])
            # the kernel's dispatch reaches the entry's own numba function
            assert mf_any(t.code, row[None].copy(), 0, 0.37) == t.nb(row[None].copy(), 0, 0.37), t.name


def test_format_names_round_trip():
    for fmt in ("matlab", "fll", "fcl", "fml"):
        for t in REG.MF_TYPES:
            if t.n_params is None or fmt not in t.formats:
                continue
            p = [0.1 * (k + 1) for k in range(t.n_params)]
            name, q = REG.to_format(fmt, t.name, p)
            assert REG.from_format(fmt, name, q) == (t.name, p), (fmt, t.name)
    assert REG.from_format("matlab", "linzmf", [1.0, 3.0]) == ("ramp", [3.0, 1.0])
    assert REG.to_format("matlab", "ramp", [3.0, 1.0]) == ("linzmf", [1.0, 3.0])
    assert REG.from_format("fll", "GaussianProduct", [1.0, 0.2, 2.0, 0.3]) == ("gauss2", [0.2, 1.0, 0.3, 2.0])
    assert REG.from_format("matlab", "nosuchmf", []) is None
    assert REG.operator_from("octave", "tnorm", "einstein_product") == "einstein"
    assert REG.operator_from("octave", "snorm", "algebraic_sum") == "probor"
    assert REG.operator_from("fll", "snorm", "UnboundedSum") == "sum"
    assert REG.operator_from("fcl", "snorm", "nsum") == "normalized_sum"
    assert REG.operator_names("fll", "defuzz")["wtaver"] == "WeightedAverage"


def test_docs_list_every_type_and_operator():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "fis.md").read_text()
    for name in [t.name for t in REG.MF_TYPES] + [o.name for o in REG.TNORMS + REG.SNORMS + REG.DEFUZZIFIERS]:
        assert f"| `{name}` |" in doc, name
