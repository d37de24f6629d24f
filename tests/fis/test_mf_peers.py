"""Every MF type and operator against the independent implementations the peers ship: pyfuzzylite 8.0.6
(fuzzylite's definitions, point by point) and scikit-fuzzy 0.5.0 (MATLAB's smf/zmf/pimf/gauss2mf/dsigmf/psigmf).

Tolerance 1e-12 absolute on memberships in [0, 1]: the same formulas, evaluated with a different order of
a few floating-point operations. The Tsukamoto engine is compared on whole FIS (weighted defuzzifiers have
no grid, so the outputs agree to rounding, 1e-9 of the output range).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gfstool.fis import compile_fis, evaluate
from gfstool.fis import registry as REG
from gfstool.fis.membership import membership
from gfstool.fis.norms import np_snorm, np_tnorm
from gfstool.spec.fis import FisSpec
from strategies import ALL_SHAPES, term_params

pytestmark = pytest.mark.peers
try:
    import fuzzylite as fl
except ImportError:  # the main environment, where these tests are deselected (-m 'not peers'); selected
    fl = None        # without pyfuzzylite they fail on fl, never skip

FL_SHAPES = tuple(s for s in ALL_SHAPES if "fll" in REG.BY_NAME[s].formats)


def _row(kind, params, width=12):
    row = np.full(width, np.nan if kind == "discrete" else 0.0)
    row[: len(params)] = params
    return row


def _fl_term(kind, params):
    name, q = REG.to_format("fll", kind, params)
    cls = getattr(fl, name)
    if kind == "discrete":
        return cls("t", q)
    return cls("t", *q)


@settings(max_examples=300, deadline=None)
@given(kind=st.sampled_from(FL_SHAPES), data=st.data())
def test_membership_equals_pyfuzzylite(kind, data):
    lo = data.draw(st.integers(-10, 10)) * 0.5
    w = data.draw(st.sampled_from([0.3, 1.0, 5.0, 100.1]))
    params = data.draw(term_params(kind, (lo, lo + w)))
    x = np.concatenate([np.linspace(lo - 0.2 * w, lo + 1.2 * w, 301), np.array(params, dtype=float)])
    got = membership(REG.CODES[kind], np.broadcast_to(_row(kind, params), (x.size, 12)), x)
    want = np.asarray(_fl_term(kind, params).membership(x), dtype=float)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12, err_msg=f"{kind} {params}")


@pytest.mark.parametrize("kind", ["sshape", "zshape", "pishape", "gauss2", "dsigmoid", "psigmoid", "sigmoid",
                                  "gbell", "gauss", "tri", "trap"])
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_matlab_mfs_equal_scikit_fuzzy(kind, data):
    import skfuzzy as fuzz  # the test extra has it: missing, this fails instead of skipping
    params = data.draw(term_params(kind, (0.0, 1.0), inside=True))
    x = np.linspace(-0.2, 1.2, 281)
    p = params
    if (kind == "pishape" and p[1] > p[2]) or (kind == "gauss2" and p[1] > p[3]):
        return  # overlapping shoulders: skfuzzy refuses them (MATLAB and fuzzylite take the product)
    want = {
        "sshape": lambda: fuzz.smf(x, p[0], p[1]),
        "zshape": lambda: fuzz.zmf(x, p[0], p[1]),
        "pishape": lambda: fuzz.pimf(x, *p),
        "gauss2": lambda: fuzz.gauss2mf(x, p[1], p[0], p[3], p[2]),
        "dsigmoid": lambda: np.abs(fuzz.dsigmf(x, p[1], p[0], p[3], p[2])),  # MATLAB takes the abs; skfuzzy not
        "psigmoid": lambda: fuzz.psigmf(x, p[1], p[0], p[3], p[2]),
        "sigmoid": lambda: fuzz.sigmf(x, p[1], p[0]),
        "gbell": lambda: fuzz.gbellmf(x, *p),
        "gauss": lambda: fuzz.gaussmf(x, p[1], p[0]),
        "tri": lambda: fuzz.trimf(x, p),
        "trap": lambda: fuzz.trapmf(x, p),
    }[kind]()
    got = membership(REG.CODES[kind], np.broadcast_to(_row(kind, p), (x.size, 12)), x)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12, err_msg=f"{kind} {p}")


_FL_NORM = {o.name: o.formats["fll"][0] for o in REG.TNORMS + REG.SNORMS}


@pytest.mark.parametrize("name", list(_FL_NORM))
def test_norms_equal_pyfuzzylite(name):
    g = np.array([0.0, 1e-9, 0.1, 0.25, 0.3, 0.5, 0.7, 0.75, 0.9, 1.0 - 1e-12, 1.0])
    a, b = [v.ravel() for v in np.meshgrid(g, g)]
    op = getattr(fl, _FL_NORM[name])()
    tnorm = name in REG.TNORM_CODE
    got = np_tnorm(REG.TNORM_CODE[name], a, b) if tnorm else np_snorm(REG.SNORM_CODE[name], a, b)
    np.testing.assert_allclose(got, np.asarray(op.compute(a, b), dtype=float), rtol=0, atol=1e-15)


_TSUKAMOTO_FLL = """Engine: tsu
InputVariable: e
  enabled: true
  range: -1.0 1.0
  term: N Ramp 0.0 -1.0
  term: Z Triangle -0.5 0.0 0.5
  term: P Ramp 0.0 1.0
OutputVariable: u
  enabled: true
  range: 0.0 10.0
  aggregation: {agg}
  defuzzifier: {defuzz}
  default: nan
  term: LOW {low}
  term: HIGH {high}
RuleBlock: rules
  conjunction: Minimum
  disjunction: Maximum
  implication: none
  activation: General
  rule: if e is N then u is LOW
  rule: if e is Z then u is HIGH
  rule: if e is P then u is LOW
  rule: if e is Z then u is LOW with 0.5
"""


@pytest.mark.parametrize("low,high", [(("ramp", [10.0, 0.0]), ("ramp", [0.0, 10.0])),
                                      (("zshape", [0.0, 10.0]), ("sshape", [2.0, 8.0])),
                                      (("concave", [8.0, 0.0]), ("concave", [2.0, 10.0])),
                                      (("sigmoid", [-2.0, 5.0]), ("sigmoid", [1.5, 4.0]))])
@pytest.mark.parametrize("defuzz", ["wtaver", "wtsum"])
@pytest.mark.parametrize("agg", ["sum", "max"])
def test_tsukamoto_engine_equals_pyfuzzylite(low, high, defuzz, agg):
    def fll_term(t):
        name, q = REG.to_format("fll", t[0], t[1])
        return f"{name} {' '.join(repr(v) for v in q)}"

    text = _TSUKAMOTO_FLL.format(agg={"sum": "UnboundedSum", "max": "Maximum"}[agg],
                                 defuzz={"wtaver": "WeightedAverage", "wtsum": "WeightedSum"}[defuzz],
                                 low=fll_term(low), high=fll_term(high))
    engine = fl.FllImporter().from_string(text)
    for term in engine.output_variable("u").terms:
        # gfstool's documented differences, applied to fuzzylite's inverse: the activation at most 1 (a sum
        # may exceed it), the inverse clipped to the range (fuzzylite: an x outside it, or inf: nan results)
        term.tsukamoto = (lambda y, f=term.tsukamoto: np.clip(f(np.minimum(y, 1.0)), 0.0, 10.0))
    spec = FisSpec.model_validate({
        "type": "tsukamoto", "aggregation": agg, "defuzzification": defuzz,
        "inputs": [{"name": "e", "range": [-1, 1], "terms": [
            {"name": "N", "ramp": [0, -1]}, {"name": "Z", "tri": [-0.5, 0, 0.5]}, {"name": "P", "ramp": [0, 1]}]}],
        "outputs": [{"name": "u", "range": [0, 10], "terms": [
            {"name": "LOW", "type": low[0], "params": low[1]}, {"name": "HIGH", "type": high[0], "params": high[1]}]}],
        "rules": ["if e is N then u is LOW", "if e is Z then u is HIGH", "if e is P then u is LOW",
                  "if e is Z then u is LOW with 0.5"]})
    xs = np.linspace(-1, 1, 41)
    got = evaluate(compile_fis(spec), None, xs[:, None])[:, 0]
    want = []
    for x in xs:
        engine.input_variable("e").value = x
        engine.process()
        want.append(float(engine.output_variable("u").value))
    np.testing.assert_allclose(got, np.array(want), rtol=0, atol=1e-9 * 10)
