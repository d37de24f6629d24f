"""Whole-FIS checks over the registry: every MF type and operator, the Tsukamoto and hybrid engines and
grouped weighted defuzzifiers. numpy evaluator == scalar reference (tolerances and tie handling of
tests/fis/test_fis_reference.py), numba kernel == numpy evaluator (tests/fis/test_fast.py's)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from gfstool.fis import compile_fis, evaluate
from gfstool.fis.fast import evaluate_fast
from gfstool.spec.fis import FisSpec
from strategies import (ALL_AGGREGATIONS, ALL_SHAPES, ALL_SNORMS, ALL_TNORMS, MONOTONIC_SHAPES, fis_dicts,
                        fis_inputs, term_params)
from test_fast import _compare
from test_fis_reference import _check

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                           HealthCheck.filter_too_much])
# or 'sum' (fuzzylite's UnboundedSum) is left out here: it takes a rule's firing strength above 1, where the
# evaluators part ways (test_an_unbounded_or_takes_degrees_above_one below; docs/fis.md, "Degrees above 1")
SMOOTH_OPS = dict(and_=("min", "prod", "einstein", "hamacher", "bounded_difference"),
                  or_=("max", "probor", "einstein_sum", "hamacher_sum", "bounded_sum", "normalized_sum"),
                  implication=("min", "prod", "einstein", "hamacher", "bounded_difference"),
                  aggregation=("max", "sum", "probor", "einstein_sum", "hamacher_sum", "bounded_sum",
                               "normalized_sum"))


def _spec(d: dict) -> FisSpec:
    try:
        return FisSpec.model_validate(d)
    except ValidationError as exc:  # a draw the spec refuses (e.g. wtaver of a discrete term): not a case
        assume(False)
        raise AssertionError from exc


def _both(spec: FisSpec, x: np.ndarray) -> None:
    c = compile_fis(spec)
    y = evaluate(c, None, x)
    _check(spec, y, x)
    _compare(spec, c, None, x[None], evaluate_fast(c, None, x[None]))


@SETTINGS
@given(data=st.data())
def test_every_mf_type_and_continuous_operator(data):
    """All MF types in and out; t-norms / s-norms that are continuous in their arguments (an ulp cannot
    flip them), so the reference tolerance applies as is."""
    d = data.draw(fis_dicts(kind="mamdani", input_shapes=ALL_SHAPES, output_shapes=ALL_SHAPES, n_inputs=(1, 2),
                            n_terms=(1, 3), exact_centroid=False, **SMOOTH_OPS))
    spec = _spec(d)
    _both(spec, data.draw(fis_inputs(spec, n=(1, 4))))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(data=st.data())
def test_every_operator_on_lattice_inputs(data):
    """Every t-norm, s-norm and aggregation, the discontinuous ones included (drastic, nilpotent), on tri/trap
    terms whose memberships at lattice inputs are exact enough that numpy and the reference see the same
    side of each threshold."""
    d = data.draw(fis_dicts(kind=("mamdani", "sugeno"), input_shapes=("tri", "trap"), n_inputs=(1, 2),
                            n_terms=(1, 3), exact_centroid=False, and_=ALL_TNORMS, or_=ALL_SNORMS,
                            implication=ALL_TNORMS, aggregation=ALL_AGGREGATIONS,
                            output_shapes=None))
    spec = _spec(d)
    lo = np.array([v.range[0] for v in spec.inputs])
    hi = np.array([v.range[1] for v in spec.inputs])
    k = np.array(data.draw(st.lists(st.lists(st.integers(0, 4), min_size=len(lo), max_size=len(lo)),
                                    min_size=1, max_size=4)), dtype=float)
    _both(spec, lo + k * (hi - lo) / 4)


def test_tsukamoto_sshape_at_its_top_within_the_derived_bound():
    """Found by hypothesis: a rule at full strength and one at 0.036 on the same S-shape [0, 0.135], probor
    aggregation: the kernel's log-space probor gives 1 exactly, the reference's a + b - ab 1 - 2^-53, and the
    inverse turns that ulp into 0.135 * sqrt(2^-54) = 1.0e-9 (over the fixed 1e-9 alone)."""
    d = {"name": "random", "type": "tsukamoto", "and": "min", "or": "max", "implication": "min",
         "aggregation": "probor", "defuzzification": "wtaver", "resolution": 11,
         "inputs": [{"name": "x0", "range": [0.0, 0.3], "terms": [{"name": "T0", "type": "gauss", "params": [0.009, 0.0]},
                                                                  {"name": "T1", "type": "gauss", "params": [0.009, 0.0]}]},
                    {"name": "x1", "range": [0.0, 0.3], "terms": [{"name": "T0", "type": "tri", "params": [0.0, 0.0, 0.003]},
                                                                  {"name": "T1", "type": "tri", "params": [0.0, 0.0, 0.003]},
                                                                  {"name": "T2", "type": "tri", "params": [-0.003, -0.003, 0.081]}]}],
         "outputs": [{"name": "y0", "range": [0.0, 0.3], "terms": [{"name": "T0", "type": "sshape", "params": [0.0, 0.135]},
                                                                   {"name": "T1", "type": "sshape", "params": [0.0, 0.001]}]}],
         "rules": [{"if": {"x0": "T0"}, "then": {"y0": "T0"}}, {"if": {"x1": "not T2"}, "then": {"y0": "T0"}}]}
    _both(_spec(d), np.array([[0.0, 0.0]]))


@SETTINGS
@given(data=st.data())
def test_tsukamoto(data):
    d = data.draw(fis_dicts(kind="tsukamoto", output_shapes=MONOTONIC_SHAPES, n_inputs=(1, 2), n_terms=(1, 3),
                            defuzzification=("wtaver", "wtsum"), aggregation=("max", "sum", "probor"),
                            exact_centroid=False))
    spec = _spec(d)
    _both(spec, data.draw(fis_inputs(spec, n=(1, 4))))


@SETTINGS
@given(data=st.data())
def test_hybrid_and_grouped_terms(data):
    """A Mamdani output (centroid) beside a Sugeno output (per-output wtaver/wtsum) and a Tsukamoto one."""
    d = data.draw(fis_dicts(kind="mamdani", n_inputs=(1, 2), n_outputs=(3, 3), n_terms=(1, 3),
                            defuzzification="centroid", exact_centroid=False, rules="grid"))
    n_in = len(d["inputs"])
    sug, tsu = d["outputs"][1], d["outputs"][2]
    for t in sug["terms"]:
        t["type"] = data.draw(st.sampled_from(["constant", "linear"]))
        t["params"] = data.draw(term_params(t["type"], tuple(sug["range"]), n_in))
    for t in tsu["terms"]:
        t["type"] = data.draw(st.sampled_from(MONOTONIC_SHAPES))
        t["params"] = data.draw(term_params(t["type"], tuple(tsu["range"]), n_in))
    sug["defuzzification"] = data.draw(st.sampled_from(["wtaver", "wtsum"]))
    tsu["defuzzification"] = data.draw(st.sampled_from(["wtaver", "wtsum"]))
    d["type"] = "hybrid"
    d["group_terms"] = data.draw(st.booleans())
    spec = _spec(d)
    c = compile_fis(spec)
    assert list(c.out_kind) == [0, 1, 2]
    _both(spec, data.draw(fis_inputs(spec, n=(1, 4))))


def test_dsigmoid_is_the_absolute_difference_under_hamacher():
    """Found by test_every_mf_type_and_continuous_operator: an output dsigmoid whose two sigmoids cross nowhere
    on the range (a signed difference is negative everywhere); with MATLAB's abs (dsigmf.m) numpy, numba and the
    reference agree."""
    d = {'name': 'random', 'type': 'mamdani', 'and': 'min', 'or': 'max', 'implication': 'hamacher', 'aggregation': 'max', 'defuzzification': 'centroid', 'resolution': 11, 'exact_centroid': False, 'clip_inputs': True, 'inputs': [{'name': 'x0', 'range': [0.0, 0.3], 'terms': [{'name': 'T0', 'type': 'tri', 'params': [0.0, 0.0, 0.003]}, {'name': 'T1', 'type': 'tri', 'params': [0.0, 0.0, 0.003]}]}, {'name': 'x1', 'range': [0.0, 0.3], 'terms': [{'name': 'T0', 'type': 'tri', 'params': [0.0, 0.0, 0.003]}, {'name': 'T1', 'type': 'sigdiff', 'params': [0.0, -133.33333333333334, -133.33333333333334, 0.003]}]}], 'outputs': [{'name': 'y0', 'range': [0.0, 0.3], 'terms': [{'name': 'T0', 'type': 'tri', 'params': [0.0, 0.0, 0.003]}]}, {'name': 'y1', 'range': [0.0, 0.3], 'terms': [{'name': 'T0', 'type': 'dsigmoid', 'params': [-133.33333333333334, 0.0, -133.33333333333334, 0.006]}]}], 'rules': {'grid': {'y0': [0, 0, 0, 0], 'y1': [0, 0, 0, 0]}}}
    _both(_spec(d), np.array([[0.0, 0.0]]))


def _unbounded_or(implication, aggregation, defuzzification, out_params, x1_term):
    """The three cases hypothesis found with or 'sum': 'x0 is not T0 or x1 is not T0' fires 1 + 1 = 2."""
    return FisSpec.model_validate({
        "type": "mamdani", "and": "min", "or": "sum", "implication": implication, "aggregation": aggregation,
        "defuzzification": defuzzification, "resolution": 11, "clip_inputs": True,
        "inputs": [{"name": "x0", "range": [-9.0, -8.7],
                    "terms": [{"name": "T0", "type": "tri", "params": [-9.0, -9.0, -8.997]}]},
                   {"name": "x1", "range": [0.0, 0.3], "terms": [x1_term]}],
        "outputs": [{"name": "y0", "range": [0.0, 0.3], "terms": [{"name": "T0", "type": "tri", "params": out_params}]}],
        "rules": [{"if": {"x0": "not T0", "x1": "not T0"}, "then": {"y0": "T0"}, "connective": "or"}]})


_X_UNBOUNDED = np.array([[-8.75, 0.0]])


def test_an_unbounded_or_takes_degrees_above_one():
    """With a firing strength of 2 and prod implication, the numpy evaluator and the numba kernel agree (both
    clip a degree to 1 inside probor's log-space fold); the scalar reference (fuzzylite's a + b - ab, no clip)
    gives 0.0025 and 0.0 instead of 0.00262 and 0.03: the operators are not defined above 1 and the tools
    differ there (docs/fis.md)."""
    cosine = {"name": "T0", "type": "cosine", "params": [0.006, 0.009]}
    gauss = {"name": "T0", "type": "gauss", "params": [0.009, 0.003]}
    for spec in (_unbounded_or("prod", "probor", "bisector", [0.0, 0.0, 0.063], cosine),
                 _unbounded_or("prod", "probor", "centroid", [0.0, 0.0, 0.033], gauss)):
        c = compile_fis(spec)
        _compare(spec, c, None, _X_UNBOUNDED[None], evaluate_fast(c, None, _X_UNBOUNDED[None]))  # test_fast's


@pytest.mark.xfail(strict=True, reason="known: einstein implication of a firing strength 2 and a membership 0 is "
                   "0/0; the numpy evaluator then gives 0.15, the numba kernel 0.0 and the reference raises "
                   "ZeroDivisionError (docs/fis.md, 'Degrees above 1')")
def test_einstein_implication_of_a_degree_above_one_agrees():
    spec = _unbounded_or("einstein", "max", "centroid", [0.0, 0.0, 0.003],
                         {"name": "T0", "type": "cosine", "params": [0.006, 0.009]})
    c = compile_fis(spec)
    with np.errstate(invalid="ignore"):
        y = evaluate(c, None, _X_UNBOUNDED)
    assert np.array_equal(evaluate_fast(c, None, _X_UNBOUNDED[None])[0], y)
