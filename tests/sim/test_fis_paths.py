"""A batch kernel compiles only the FIS evaluator its spec's FIS takes (gfstool.sim.phases: fis_paths, fis_stubs,
rebind): the cart's path, every stub matching the function it replaces, the stubbed evaluator equal to the full
one on random classic FIS (bit for bit: the same code runs), and a wrongly chosen path showing as NaN."""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gfstool.fis import compile_fis
from gfstool.fis import fast as F
from gfstool.sim import phases
from gfstool.sim.phases import (FIS_ALL, FIS_EXACT, FIS_GENERAL, FIS_GRID, FIS_WEIGHTED, fis_names, fis_paths,
                                fis_stubs, rebind)
from gfstool.spec.fis import FisSpec
from strategies import fis_dicts, fis_inputs

_SERIAL: dict = {}


def _serial(paths: int):
    """gfstool.fis.fast._eval_serial with the FIS functions outside ``paths`` stubbed (one per set)."""
    if paths not in _SERIAL:
        _SERIAL[paths] = rebind(F._eval_serial, fis_stubs(paths))
    return _SERIAL[paths]


def _run(kernel, c, x: np.ndarray) -> np.ndarray:
    y = np.empty((1, x.shape[0], c.n_out))
    kernel(F.fast_structure(c), *F.fast_params(c.params(1)), np.ascontiguousarray(x[None]), y)
    return y[0]


def _cart():
    """The compiled FIS of specs/cart.yaml."""
    data = yaml.safe_load((Path(__file__).resolve().parents[2] / "specs" / "cart.yaml").read_text())
    return compile_fis(FisSpec.model_validate(data["fis"]))


def test_cart_takes_the_exact_centroid_path_only():
    c = _cart()
    assert fis_paths(F.fast_structure(c).ints) == FIS_EXACT
    assert fis_names(FIS_EXACT) == ("classic exact-centroid FIS",)
    stubbed = fis_stubs(FIS_EXACT)
    assert F._eval_general in stubbed and F._grid_any in stubbed and F._eval_classic in stubbed
    assert F._exact_centroid not in stubbed and F._eval_grid not in stubbed
    assert fis_stubs(FIS_ALL) == {}


def test_stubs_have_the_signature_of_their_function():
    """A stub replaces its function at every call site: same parameters (a renamed or re-signed kernel in
    gfstool.fis.fast fails here, not as a typing error inside the batch kernel)."""
    for name, (stub, _) in phases.FIS_STUBS.items():
        real = getattr(F, name)
        want = list(inspect.signature(real.py_func).parameters)
        assert list(inspect.signature(stub.py_func).parameters) == want, name


def test_rebind_copies_only_the_functions_on_the_way():
    serial = _serial(FIS_EXACT)
    assert serial is not F._eval_serial
    fis_eval = serial.py_func.__globals__["fis_eval"]
    assert fis_eval is not F.fis_eval
    g = fis_eval.py_func.__globals__
    assert g["_eval_general"] is phases._no_eval_general and g["_eval_classic"] is phases._no_eval_classic
    assert g["_eval_grid"] is not F._eval_grid  # it reaches the stubbed grid loop
    assert g["mf_mu"] is F.mf_mu  # reaches no stub: the function itself
    assert rebind(F._eval_serial, {}) is F._eval_serial


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_stubbed_evaluator_equals_the_full_one_on_classic_fis(data):
    """Classic Mamdani (grid, exact centroid, wtaver) and Sugeno FIS: the evaluator of their path alone gives
    exactly what fis_eval with every path gives (no NaN from a stub)."""
    spec = FisSpec.model_validate(data.draw(fis_dicts()))
    c = compile_fis(spec)
    x = data.draw(fis_inputs(spec, n=(1, 6)))
    paths = fis_paths(F.fast_structure(c).ints)
    assert paths in (FIS_WEIGHTED, FIS_GRID, FIS_EXACT)
    want = _run(F._eval_serial, c, x)
    got = _run(_serial(paths), c, x)
    np.testing.assert_array_equal(got, want)


def test_a_wrong_path_shows_as_nan():
    """The stubs are not silent: the cart's FIS through the grid-only evaluator gives NaN."""
    c = _cart()
    x = np.array([[50.0, 0.5], [99.0, -1.0]])
    assert np.isfinite(_run(_serial(FIS_EXACT), c, x)).all()
    assert np.isnan(_run(_serial(FIS_GRID), c, x)).all()


@pytest.mark.slow
def test_general_path_equals_the_full_evaluator():
    """A FIS beyond the classic set (a gauss2 term, the einstein t-norm) takes the general evaluator only."""
    spec = FisSpec.model_validate({
        "and": "einstein",
        "inputs": [{"name": "e", "range": [-1, 1], "terms": [{"name": "N", "gauss2": [0.3, -1, 0.3, -0.5]},
                                                            {"name": "P", "tri": [-1, 1, 1]}]},
                   {"name": "d", "range": [-1, 1], "terms": [{"name": "N", "tri": [-1, -1, 1]},
                                                            {"name": "P", "tri": [-1, 1, 1]}]}],
        "outputs": [{"name": "u", "range": [-1, 1], "terms": [{"name": "N", "tri": [-1, -1, 0]},
                                                             {"name": "P", "tri": [0, 1, 1]}]}],
        "rules": {"grid": ["N", "P", "P", "P"]},
    })
    c = compile_fis(spec)
    assert fis_paths(F.fast_structure(c).ints) == FIS_GENERAL
    x = np.random.default_rng(1).uniform(-1, 1, size=(50, 2))
    np.testing.assert_array_equal(_run(_serial(FIS_GENERAL), c, x), _run(F._eval_serial, c, x))
