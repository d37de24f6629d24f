"""The formats' MF and operator tables come from the registry: a FIS with the registry's further MF types
written as FLL is read by pyfuzzylite with the same memberships; what a format cannot express is refused."""

from __future__ import annotations

import numpy as np
import pytest

from gfstool.errors import ExportError
from gfstool.fis import compile_fis, evaluate
from gfstool.formats import export
from gfstool.spec.fis import FisSpec

TERMS = [{"name": "S", "sshape": [2, 6]}, {"name": "Z", "zshape": [2, 6]}, {"name": "Pi", "pishape": [1, 3, 5, 8]},
         {"name": "G2", "gauss2": [1, 3, 0.5, 6]}, {"name": "D", "discrete": [0, 0, 2, 1, 5, 0.2, 10, 0]},
         {"name": "Co", "cosine": [5, 4]}, {"name": "Sp", "spike": [5, 8]}, {"name": "R", "ramp": [8, 2]},
         {"name": "Cc", "concave": [4, 6]}, {"name": "Re", "rectangle": [3, 4]}, {"name": "Bi", "binary": [5, 10]},
         {"name": "Ps", "psigmoid": [2, 3, -2, 7]}, {"name": "Sd", "sigdiff": [3, 2, 2, 7]}]


def _fis(terms, **kw):
    return FisSpec.model_validate({
        "name": "t", "and": kw.get("and_", "min"), "or": kw.get("or_", "max"),
        "inputs": [{"name": "x", "range": [0, 10], "terms": terms}],
        "outputs": [{"name": "u", "range": [0, 1], "terms": [{"name": "Lo", "tri": [0, 0, 0.5]},
                                                            {"name": "Hi", "tri": [0.5, 1, 1]}]}],
        "rules": [f"if x is {t['name']} then u is {'Hi' if k % 2 else 'Lo'}" for k, t in enumerate(terms)]})


@pytest.mark.peers
def test_fll_of_every_fuzzylite_type_reads_back_in_pyfuzzylite():
    import fuzzylite as fl  # peers environment: missing is a failure, not a skip
    spec = _fis(TERMS, and_="einstein", or_="hamacher_sum")
    text = export(spec, "fll")
    assert "EinsteinProduct" in text and "HamacherSum" in text
    engine = fl.FllImporter().from_string(text)
    x = np.linspace(-1, 11, 121)
    for t, term in zip(spec.inputs[0].terms, engine.input_variable("x").terms):
        from gfstool.fis.reference import mu

        np.testing.assert_allclose(np.asarray(term.membership(x), dtype=float), [mu(t, v) for v in x],
                                   rtol=0, atol=1e-12, err_msg=t.type)


def test_matlab_writes_its_names_and_refuses_the_others():
    text = export(_fis([{"name": "S", "sshape": [2, 6]}, {"name": "R", "ramp": [8, 2]},
                        {"name": "G2", "gauss2": [1, 3, 0.5, 6]}]), "matlab")
    assert "'smf',[2 6]" in text and "'linzmf',[2 8]" in text and "'gauss2mf',[1 3 0.5 6]" in text
    with pytest.raises(ExportError, match="x.Co \\(cosine\\) has no MATLAB membership function"):
        export(_fis([{"name": "Co", "cosine": [5, 4]}]), "matlab")


@pytest.mark.parametrize("fmt", ["c", "python"])
def test_code_exports_refuse_what_their_engines_do_not_implement(fmt):
    with pytest.raises(ExportError, match="membership functions cosine"):
        export(_fis([{"name": "Co", "cosine": [5, 4]}]), fmt)
    with pytest.raises(ExportError, match="t-norm einstein"):
        export(_fis([{"name": "A", "tri": [0, 5, 10]}], and_="einstein"), fmt)
    export(_fis([{"name": "A", "tri": [0, 5, 10]}]), fmt)  # the classic FIS still exports


def test_evaluates_what_it_exports():
    spec = _fis(TERMS)
    y = evaluate(compile_fis(spec), None, np.linspace(0, 10, 11)[:, None])
    assert np.all(np.isfinite(y)) and np.all((y >= 0) & (y <= 1))
