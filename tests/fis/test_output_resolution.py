"""An output's own resolution (fuzzylite's per-output ``Centroid 500``): evaluated on that output's grid, read
and written by every format (FLL natively, the others in the gfstool comment)."""

from __future__ import annotations

import numpy as np
import pytest

from gfstool.errors import SpecError
from gfstool.fis import compile_fis, evaluate
from gfstool.fis.fast import evaluate_fast
from gfstool.fis.reference import evaluate_scalar
from gfstool.formats import export, import_text
from gfstool.spec.fis import FisSpec

_TERMS = [{"name": "L", "tri": [0, 0, 0.6]}, {"name": "H", "trap": [0.3, 0.8, 1, 1]}]


def _spec(res_v=None, resolution=101):
    return FisSpec.model_validate({
        "resolution": resolution,
        "inputs": [{"name": "a", "range": [0, 1], "terms": [{"name": "S", "tri": [0, 0, 1]}, {"name": "B", "tri": [0, 1, 1]}]}],
        "outputs": [{"name": "u", "range": [0, 1], "terms": _TERMS},
                    {"name": "v", "range": [0, 1], "terms": _TERMS, **({"resolution": res_v} if res_v else {})}],
        "rules": ["if a is S then u is L and v is L", "if a is B then u is H and v is H"]})


def test_each_output_uses_its_own_grid():
    x = np.linspace(0, 1, 17)[:, None]
    y = evaluate(compile_fis(_spec(res_v=503)), None, x)
    np.testing.assert_array_equal(y[:, 0], evaluate(compile_fis(_spec()), None, x)[:, 0])
    np.testing.assert_array_equal(y[:, 1], evaluate(compile_fis(_spec(resolution=503)), None, x)[:, 1])
    assert np.abs(y[:, 1] - y[:, 0]).max() > 1e-6  # the grids differ, so do the centroids
    spec = _spec(res_v=503)
    for b in range(len(x)):
        np.testing.assert_allclose(y[b], evaluate_scalar(spec, x[b]), rtol=0, atol=1e-12)


def test_the_compiled_kernel_refuses_it_with_one_line():
    with pytest.raises(SpecError, match="own resolution are evaluated by the numpy evaluator only"):
        evaluate_fast(compile_fis(_spec(res_v=503)), None, np.zeros((1, 1)))
    assert compile_fis(_spec(res_v=101)).beyond_classic() is None  # the FIS's own value is no per-output grid


@pytest.mark.parametrize("fmt", ["fll", "matlab", "fcl", "fml", "json", "yaml"])
def test_round_trips_through_every_format(fmt):
    spec = _spec(res_v=503)
    back = import_text(export(spec, fmt), fmt)
    assert [o.resolution for o in back.outputs] in ([None, 503], [101, 503]) and back.resolution == 101
    x = np.linspace(0, 1, 9)[:, None]
    np.testing.assert_array_equal(evaluate(compile_fis(back), None, x), evaluate(compile_fis(spec), None, x))


def test_fll_reads_fuzzylites_per_output_resolutions():
    text = ("Engine: e\nInputVariable: a\n  range: 0 1\n  term: S Triangle 0 0 1\n  term: B Triangle 0 1 1\n"
            + "".join(f"OutputVariable: {n}\n  range: 0 1\n  aggregation: Maximum\n  defuzzifier: Centroid {r}\n"
                      "  default: nan\n  term: L Triangle 0 0 0.6\n  term: H Trapezoid 0.3 0.8 1 1\n"
                      for n, r in (("u", 200), ("v", 500)))
            + "RuleBlock: r\n  conjunction: Minimum\n  disjunction: Maximum\n  implication: Minimum\n"
              "  rule: if a is S then u is L and v is L\n  rule: if a is B then u is H and v is H\n")
    spec = import_text(text, "fll", "t.fll")
    assert spec.resolution == 200 and [o.resolution for o in spec.outputs] == [None, 500]
    assert "Centroid 500" in export(spec, "fll") and "Centroid 200" in export(spec, "fll")


def test_inputs_refuse_a_resolution():
    data = _spec().model_dump(by_alias=True)
    data["inputs"][0]["resolution"] = 300
    with pytest.raises(ValueError, match="resolution belong to outputs"):
        FisSpec.model_validate(data)
