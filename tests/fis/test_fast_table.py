"""``fis_eval_table`` (output MFs tabulated once per individual, the landing FLC's path) against ``fis_eval``:
the same numbers to the bit for every FIS ``table_ok`` takes (the max over terms does not depend on their
order, sums keep it, and a term no rule activates contributes exactly 0)."""

from __future__ import annotations

import numba as nb
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gfstool.fis import compile_fis
from gfstool.fis.fast import RES, WORK, fast_params, fast_structure, fis_eval, fis_eval_table, output_table, table_ok
from gfstool.cases.landing.controllers import axis_fis
from strategies import fis_inputs, fis_params, fis_specs


@nb.njit(cache=True)
def _both(s, ip, op, cons, x, y1, y2):
    """Every individual p at every point b: y1 by fis_eval, y2 by fis_eval_table."""
    work = np.empty(s.ints[WORK])
    tab = np.empty((s.out_type.shape[0], s.ints[RES]))
    for p in range(ip.shape[0]):
        output_table(s, op[p], tab)
        for b in range(x.shape[0]):
            fis_eval(s, ip[p], op[p], cons[p], x[b], y1[p, b], work)
            fis_eval_table(s, ip[p], cons[p], tab, x[b], y2[p, b], work)


def _compare(compiled, params, x):
    ip, op, cons = fast_params(params)
    y1 = np.full((params.size, x.shape[0], compiled.n_out), -7.0)
    y2 = np.full_like(y1, -9.0)
    _both(fast_structure(compiled), ip, op, cons, np.ascontiguousarray(x, dtype=float), y1, y2)
    np.testing.assert_array_equal(y1, y2)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_table_path_equals_fis_eval(data):
    spec = data.draw(fis_specs(kind=("mamdani",), defuzzification=("centroid", "bisector", "mom", "som", "lom"),
                               exact_centroid=(False,)))
    c = compile_fis(spec)
    assert table_ok(c)
    _compare(c, data.draw(fis_params(c)), data.draw(fis_inputs(spec)))


def test_table_ok_refuses_what_it_does_not_take():
    from gfstool.spec.fis import FisSpec

    base = {"name": "t", "type": "mamdani", "defuzzification": "centroid", "exact_centroid": False,
            "inputs": [{"name": "x", "range": [0, 1], "terms": [{"name": "a", "tri": [0, 0.5, 1]}]}],
            "outputs": [{"name": "y", "range": [0, 1], "terms": [{"name": "b", "tri": [0, 0.5, 1]}]}],
            "rules": {"grid": ["b"]}}
    assert table_ok(compile_fis(FisSpec.model_validate(base)))
    assert not table_ok(compile_fis(FisSpec.model_validate(dict(base, defuzzification="wtaver"))))
    assert not table_ok(compile_fis(FisSpec.model_validate(dict(base, exact_centroid=True))))
    sugeno = dict(base, type="sugeno", defuzzification="wtaver",
                  outputs=[{"name": "y", "range": [0, 1], "terms": [{"name": "b", "constant": [0.5]}]}])
    assert not table_ok(compile_fis(FisSpec.model_validate(sugeno)))


def test_landing_axis_fis_takes_the_table_path():
    c = axis_fis()
    assert table_ok(c)
    rng = np.random.default_rng(1)
    _compare(c, c.params(1), rng.uniform(-1.3, 1.3, (400, 2)))
