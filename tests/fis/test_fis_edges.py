"""Edge behaviour of the FIS evaluator: clipping, no rule firing, no NaN, membership in [0, 1], memory."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gfstool.fis import compile_fis, evaluate, evaluate_with_info
from gfstool.fis.evaluate import firing
from gfstool.fis.membership import CODES, membership
from gfstool.fis.reference import evaluate_scalar, mu
from gfstool.spec.fis import FisSpec, TermSpec
from strategies import INPUT_SHAPES, fis_specs, ranges, term_params

ROOT = Path(__file__).resolve().parents[2]
SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _gap_fis(**kw) -> FisSpec:
    """One input whose two terms leave (0.4, 0.6) uncovered; output default 7."""
    return FisSpec.model_validate({
        "inputs": [{"name": "a", "range": [0, 1], "terms": [{"name": "L", "tri": [0, 0, 0.4]},
                                                             {"name": "H", "tri": [0.6, 1, 1]}]}],
        "outputs": [{"name": "y", "range": [0, 10], "default": 7,
                     "terms": [{"name": "Lo", "tri": [0, 2, 4]}, {"name": "Hi", "tri": [6, 8, 10]}]},
                    {"name": "z", "range": [-1, 1], "terms": [{"name": "Z", "tri": [-1, 0, 1]}]}],
        "rules": ["if a is L then y is Lo and z is Z", "if a is H then y is Hi"],
        **kw,
    })


@pytest.mark.parametrize("defuzz", ["centroid", "bisector", "mom", "som", "lom", "wtaver"])
@pytest.mark.parametrize("exact", [False, True])
def test_no_rule_fires_gives_default_and_is_reported(defuzz, exact):
    c = compile_fis(_gap_fis(defuzzification=defuzz, exact_centroid=exact))
    x = np.array([[0.5], [0.2], [0.9], [0.45]])
    y, nf = evaluate_with_info(c, None, x)
    assert nf.tolist() == [[True, True], [False, False], [False, True], [True, True]]
    assert y[0].tolist() == [7.0, 0.0]  # y's default, z's range midpoint
    assert y[3].tolist() == [7.0, 0.0]
    assert y[2, 1] == 0.0 and 0 < y[1, 0] < 4 and 6 < y[2, 0] < 10


@pytest.mark.parametrize("defuzz", ["wtaver", "wtsum"])
def test_sugeno_no_rule_fires(defuzz):
    spec = FisSpec.model_validate({
        "type": "sugeno", "defuzzification": defuzz,
        "inputs": [{"name": "a", "range": [0, 1], "terms": [{"name": "L", "tri": [0, 0, 0.4]}]}],
        "outputs": [{"name": "y", "range": [0, 10], "default": -3, "terms": [{"name": "K", "linear": [5, 1]}]}],
        "rules": ["if a is L then y is K with 0.5"],
    })
    y, nf = evaluate_with_info(compile_fis(spec), None, np.array([[0.2], [0.7]]))
    assert nf[:, 0].tolist() == [False, True]
    assert y[1, 0] == -3.0
    assert y[0, 0] == pytest.approx(2.0 if defuzz == "wtaver" else 0.5 * 0.5 * 2.0, abs=1e-12)


def test_zero_weight_rule_does_not_fire():
    spec = _gap_fis(rules=["if a is L then y is Lo with 0", "if a is H then y is Hi"])
    y, nf = evaluate_with_info(compile_fis(spec), None, np.array([[0.1]]))
    assert nf[0].tolist() == [True, True] and y[0, 0] == 7.0


@SETTINGS
@given(data=st.data())
def test_no_fire_flag_matches_firing_and_default(data):
    """no_fire is exactly "nothing to defuzzify"; then y is the default. For weighted averages (Sugeno and
    Mamdani wtaver) "nothing" means: no rule with a consequent for that output has positive strength."""
    spec = data.draw(fis_specs())
    c = compile_fis(spec)
    x = data.draw(st.sampled_from([None])) or np.array([[v.range[0] + f * (v.range[1] - v.range[0])
                                                         for v in spec.inputs] for f in (-0.1, 0.0, 0.37, 1.0)])
    y, nf = evaluate_with_info(c, None, x)
    default = np.array([o.default_value for o in spec.outputs])
    assert np.all(np.where(nf, y == default, True))
    if spec.type == "sugeno" or spec.defuzzification == "wtaver":
        w = firing(c, c.in_params[None], x[None])[0]  # (B, R)
        for o in range(c.n_out):
            fires = ((w > 0) & (c.cons[:, o] >= 0)).any(axis=-1)
            assert np.array_equal(nf[:, o], ~fires)


@SETTINGS
@given(data=st.data())
def test_inputs_outside_range_are_clipped(data):
    spec = data.draw(fis_specs(clip_inputs=True))
    c = compile_fis(spec)
    lo, hi = c.in_range[:, 0], c.in_range[:, 1]
    far = data.draw(st.floats(1.0, 1e6))
    x = np.array([lo - far * (hi - lo), hi + far * (hi - lo), lo - 1e-9, hi + 1e-9])
    np.testing.assert_array_equal(evaluate(c, None, x), evaluate(c, None, np.clip(x, lo, hi)))


def test_clip_off_extrapolates():
    spec = FisSpec.model_validate({
        "clip_inputs": False, "type": "sugeno", "defuzzification": "wtaver",
        "inputs": [{"name": "a", "range": [0, 1], "terms": [{"name": "G", "gauss": [0.5, 0.5]}]}],
        "outputs": [{"name": "y", "range": [0, 1], "terms": [{"name": "K", "linear": [2, 0]}]}],
        "rules": ["if a is G then y is K"],
    })
    c = compile_fis(spec)
    assert evaluate(c, None, np.array([[3.0]]))[0, 0] == pytest.approx(6.0)
    clipped = compile_fis(spec.model_copy(update={"clip_inputs": True}))
    assert evaluate(clipped, None, np.array([[3.0]]))[0, 0] == pytest.approx(2.0)


FINITE = st.floats(allow_nan=False, allow_infinity=False)


@SETTINGS
@given(data=st.data())
def test_no_nan_for_finite_inputs(data):
    """Any finite input with clipping; with clip_inputs off, |x| <= 1e100 (a linear Sugeno consequent of a
    larger input can overflow to inf, which is the arithmetic's answer, not a NaN of ours)."""
    spec = data.draw(fis_specs())
    c = compile_fis(spec)
    bound = 1e100 if not spec.clip_inputs else None
    elems = st.floats(-bound, bound) if bound else FINITE
    x = np.array(data.draw(st.lists(st.lists(elems, min_size=c.n_in, max_size=c.n_in), min_size=1, max_size=6)))
    with np.errstate(all="ignore"):
        y, nf = evaluate_with_info(c, None, x)
    assert not np.any(np.isnan(y)), (x, y)
    if spec.clip_inputs or spec.type == "mamdani":
        assert np.all(np.isfinite(y))


@settings(max_examples=300, deadline=None)
@given(shape=st.sampled_from(INPUT_SHAPES), rng=ranges(), data=st.data())
def test_membership_in_unit_interval_and_equals_reference(shape, rng, data):
    p = data.draw(term_params(shape, rng))
    xs = data.draw(st.lists(st.one_of(FINITE, st.floats(rng[0] - 1, rng[1] + 1)), min_size=1, max_size=20))
    row = np.zeros(4)
    row[:len(p)] = p
    with np.errstate(over="ignore"):
        m = membership(CODES[shape], row, np.array(xs))
    assert np.all((m >= 0) & (m <= 1)), (shape, p, xs, m)
    term = TermSpec(name="T", type=shape, params=p)
    ref = np.array([mu(term, x) for x in xs])
    np.testing.assert_allclose(m, ref, rtol=1e-12, atol=1e-300)


def test_vertical_shoulders_match_matlab():
    """trap(0, 0, 1, 2) is 1 at x == 0 (MATLAB trapmf), tri(0, 1, 1) is 1 at x == 1; 0 just outside."""
    x = np.array([-1e-12, 0.0, 1.0, 2.0, 2.0 + 1e-12])
    np.testing.assert_array_equal(membership(CODES["trap"], np.array([0, 0, 1, 2.0]), x), [0, 1, 1, 0, 0])
    np.testing.assert_array_equal(membership(CODES["tri"], np.array([0, 1, 1, 0.0]), np.array([0.0, 1.0, 1 + 1e-12])),
                                  [0, 1, 0])


def test_fan_known_values():
    """Thesis fan (section 1.3): at 60 degrees Cool = Warm = 0.5; at 70 Warm = Hot = 0.5 (hand-checked)."""
    from gfstool.spec.base import validate
    from gfstool.spec.yamlload import load_yaml

    data, lines = load_yaml(ROOT / "specs" / "fan.yaml")
    spec = validate(FisSpec, data["fis"], lines, ("fis",))
    c = compile_fis(spec)
    w = firing(c, c.in_params[None], np.array([[[60.0], [70.0], [10.0]]]))[0]
    np.testing.assert_allclose(w, [[0.5, 0.5, 0], [0, 0.5, 0.5], [1, 0, 0]])
    # at 10 degrees only Off = tri(0, 0, 0.25) fires fully: its centroid is 0.25 / 3 (exactly, on a fine grid)
    fine = compile_fis(spec.model_copy(update={"exact_centroid": True}))
    assert evaluate(fine, None, np.array([[10.0]]))[0, 0] == pytest.approx(0.25 / 3, abs=1e-12)


_MEMORY_SCRIPT = textwrap.dedent("""
    import json, resource, sys, time
    import numpy as np
    from gfstool.fis import compile_fis, evaluate
    from gfstool.spec.fis import FisSpec
    spec = FisSpec.model_validate(json.loads(sys.argv[1]))
    c = compile_fis(spec)
    n = int(sys.argv[2])
    rng = np.random.default_rng(0)
    x = c.in_range[:, 0] + (c.in_range[:, 1] - c.in_range[:, 0]) * rng.random((n, c.n_in))
    t = time.perf_counter()
    y = evaluate(c, None, x)
    dt = time.perf_counter() - t
    assert y.shape == (n, c.n_out) and np.all(np.isfinite(y))
    # VmHWM is this image's own peak; ru_maxrss after fork + exec carries the parent's (pytest's) RSS at the fork
    hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM:")]
    kib = int(hwm[0].split()[1]) if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"rss_mib": kib / 1024, "seconds": dt}))
""")


def _three_input_fis(**kw) -> dict:
    terms = [{"name": f"T{j}", "tri": [-1 + 0.5 * (j - 1), -1 + 0.5 * j, -1 + 0.5 * (j + 1)]} for j in range(5)]
    return {"inputs": [{"name": f"x{i}", "range": [-1, 1], "terms": terms} for i in range(3)],
            "outputs": [{"name": "u", "range": [-1, 1], "terms": terms}],
            "rules": {"grid": [(i + j + k) % 5 for i in range(5) for j in range(5) for k in range(5)]}, **kw}


def _rss(spec: dict, n: int) -> dict:
    out = subprocess.run([sys.executable, "-c", _MEMORY_SCRIPT, json.dumps(spec), str(n)], capture_output=True,
                         text=True, cwd=ROOT, check=True)
    return json.loads(out.stdout)


def _sugeno_cart_like() -> dict:
    tri = lambda a, b, c: {"tri": [a, b, c]}  # noqa: E731
    terms = [{"name": "N", **tri(-1, -1, 0)}, {"name": "Z", **tri(-1, 0, 1)}, {"name": "P", **tri(0, 1, 1)}]
    return {"type": "sugeno", "defuzzification": "wtaver",
            "inputs": [{"name": "e", "range": [-1, 1], "terms": terms}, {"name": "de", "range": [-1, 1], "terms": terms}],
            "outputs": [{"name": "u", "range": [-1, 1], "terms": [{"name": "N", "constant": [-1]}, {"name": "Z", "constant": [0]},
                                                               {"name": "P", "linear": [0.5, 0.5, 0]}]}],
            "rules": {"grid": [0, 0, 1, 0, 1, 2, 1, 2, 2]}}


def test_million_points_peak_rss_below_1gib():
    """10^6 points through a 2-input 9-rule Sugeno FIS in one call: the whole process (interpreter, numpy,
    pydantic, the 16 MB input and 8 MB output included) peaks below 1 GiB. The Mamdani variants, whose
    intermediates per point are 100x larger and so rely on chunking, run in the slow set (a minute each)."""
    r = _rss(_sugeno_cart_like(), 10**6)
    assert r["rss_mib"] < 1024, r


def test_chunk_boundaries_do_not_change_results(monkeypatch):
    """Force tiny chunks (7 points, B not a multiple): the result equals the one-chunk result exactly."""
    import importlib

    ev = importlib.import_module("gfstool.fis.evaluate")
    for spec in (FisSpec.model_validate(_three_input_fis(resolution=51)),
                 FisSpec.model_validate(_three_input_fis(exact_centroid=True)),
                 FisSpec.model_validate(_sugeno_cart_like())):
        c = compile_fis(spec)
        x = np.random.default_rng(3).uniform(-1.2, 1.2, (2, 101, c.n_in))
        params = c.params(2)
        whole = evaluate(c, params, x)
        monkeypatch.setattr(ev, "_chunk_size", lambda *a: 7)
        chunked = evaluate(c, params, x)
        monkeypatch.undo()
        np.testing.assert_array_equal(whole, chunked)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["grid", "exact"])
def test_million_points_mamdani_125_rules_peak_rss_below_1gib(which):
    kw = {"resolution": 201} if which == "grid" else {"exact_centroid": True}
    r = _rss(_three_input_fis(**kw), 10**6)
    assert r["rss_mib"] < 1024, r
