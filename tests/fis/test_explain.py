"""gfstool explain: strengths, shares and aggregated sets checked by hand (fan and two-cart FIS at two points
each, see docs/explain.md), the explained value against ``evaluate`` (1e-12) for every operator combination,
and the command's outputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.fis import compile_fis, evaluate
from gfstool.fis.explain import attribute, check_against_engine, explain
from gfstool.io import load_fis

runner = CliRunner()


def polygon_centroid(pts):
    """Area and centroid (x) of the region under a polygonal set, vertices in order along y (shoelace)."""
    p = np.array(pts + [pts[0]], dtype=float)
    x, y = p[:, 0], p[:, 1]
    cross = x[:-1] * y[1:] - x[1:] * y[:-1]
    area = 0.5 * cross.sum()
    cx = ((x[:-1] + x[1:]) * cross).sum() / (6 * area)
    return abs(area), cx


@pytest.fixture(scope="module")
def fan():
    return load_fis("specs/fan.yaml").spec


@pytest.fixture(scope="module")
def cart():
    return load_fis("specs/cart_fis.yaml").spec


def grid_tol(spec, o, area, gmax=1.0):
    """Bound on a grid centroid's error from the rectangle rule on ``resolution`` points: every point stands
    for one step h; a vertical edge or a corner misplaces at most one step of height gmax at each of the set's
    ends and kinks, so the moment and area are off by <= k h gmax (hi - lo) and h gmax, k = 4 kinks."""
    lo, hi = spec.outputs[o].range
    h = (hi - lo) / (spec.resolution - 1)
    return 4 * h * gmax * (hi - lo) / area


# --------------------------------------------------------------------------------------- by hand: fan


def test_fan_60_by_hand(fan):
    # temperature 60: Cool = (65 - 60)/10 = 0.5, Warm = (60 - 55)/10 = 0.5, Hot = 0.
    # Off (0, 0, 0.25) and Low (0, 0.25, 1) clipped at 0.5: the aggregated set is the polygon
    # (0, 0) (0, 0.5) (0.625, 0.5) (1, 0): area 0.40625, moment 0.16796875, centroid 0.4134615...
    e = explain(fan, [60])
    assert [r.strength for r in e.rules] == [0.5, 0.5, 0.0]
    assert [r.index for r in e.not_fired] == [3]
    area, c = polygon_centroid([(0, 0), (1, 0), (0.625, 0.5), (0, 0.5)])
    assert area == pytest.approx(0.40625, abs=1e-15) and c == pytest.approx(0.16796875 / 0.40625, abs=1e-15)
    y = e.outputs[0].value
    assert y == pytest.approx(float(evaluate(compile_fis(fan), None, [[60.0]])[0, 0]), abs=1e-12)
    assert abs(y - c) <= grid_tol(fan, 0, area, 0.5)  # the fan FIS defuzzifies on its 201-point grid
    exact = explain(fan.model_copy(update={"exact_centroid": True}), [60]).outputs[0]
    assert exact.value == pytest.approx(c, abs=1e-12)
    assert exact.aggregated.max() == 0.5


def test_fan_70_by_hand_with_shares(fan):
    # temperature 70: Warm = 0.5, Hot = 0.5. Low clipped at 0.5 rises to 0.5 at 0.125; High (0.25, 1, 1) clipped
    # at 0.5 from 0.625 (where it meets Low's falling edge) to 1: polygon (0,0) (0.125,0.5) (1,0.5) (1,0),
    # area 0.46875, centroid 0.5305555...; Low owns [0, 0.625] (area 0.28125, moment 0.0963541..),
    # High owns [0.625, 1] (area 0.1875, moment 0.15234375): shares 0.2055555 and 0.325.
    spec = fan.model_copy(update={"exact_centroid": True})
    e = explain(spec, [70])
    area, c = polygon_centroid([(0, 0), (1, 0), (1, 0.5), (0.125, 0.5)])
    assert area == pytest.approx(0.46875, abs=1e-15)
    assert e.outputs[0].value == pytest.approx(c, abs=1e-12)
    low, high = e.rules[1], e.rules[2]
    assert (low.strength, high.strength) == (0.5, 0.5)
    tol = grid_tol(spec.model_copy(update={"resolution": 4001}), 0, area, 0.5)
    assert low.value_share["speed"] == pytest.approx((0.03125 * 0.125 * 2 / 3 + 0.25 * 0.375) / area, abs=tol)
    assert high.value_share["speed"] == pytest.approx(0.1875 * 0.8125 / area, abs=tol)
    assert low.weight_share["speed"] == pytest.approx(0.28125 / area, abs=tol)
    assert low.value_share["speed"] + high.value_share["speed"] == pytest.approx(e.outputs[0].share_sum, abs=1e-12)


# ------------------------------------------------------------------------------------ by hand: two-cart


def test_cart_75_01_by_hand(cart):
    # x2 = 75: Close = 1 (Far = VeryClose = 0). v2 = 0.1: Zero = 1 - 0.1/0.2792, Positive = 0.1/0.2792.
    # Rule 5 (Close, Zero -> Zero) fires h1 = 0.641834, rule 6 (Close, Positive -> Negative) h2 = 0.358166.
    h2 = 0.1 / 0.2792
    h1 = 1 - h2
    e = explain(cart, [75, 0.1])
    assert [r.index for r in e.fired] == [5, 6]
    assert e.rules[4].strength == pytest.approx(h1, abs=1e-15) and e.rules[5].strength == pytest.approx(h2, abs=1e-15)
    assert e.rules[4].decided_by == "v2 is Zero"
    # aggregated: Negative clipped at h2 from -2 + h2 to where Zero's rising edge passes h2 (y = h2 - 1), Zero's
    # edge up to h1 (y = h1 - 1 = -h2), Zero's plateau to 1 - h1, down to (1, 0)
    area, c = polygon_centroid([(-2, 0), (1, 0), (1 - h1, h1), (h1 - 1, h1), (h2 - 1, h2), (-2 + h2, h2)])
    assert e.outputs[0].value == pytest.approx(c, abs=1e-12)
    assert e.outputs[0].value == pytest.approx(float(evaluate(compile_fis(cart), None, [[75, 0.1]])[0, 0]), abs=1e-12)
    # the Negative rule owns [-2, h2 - 1] (a trapezoid at height h2); the Zero rule the rest
    a_neg, c_neg = polygon_centroid([(-2, 0), (h2 - 1, 0), (h2 - 1, h2), (-2 + h2, h2)])
    tol = 4 * (4 / 4000) * 4 / area
    assert e.rules[5].value_share["F"] == pytest.approx(a_neg * c_neg / area, abs=tol)
    assert e.rules[5].weight_share["F"] == pytest.approx(a_neg / area, abs=tol)


def test_cart_99_95_by_hand_ties_split(cart):
    # x2 = 99.95: Close = (100 - 99.95)/0.1 = 0.5, VeryClose = (99.95 - 99.9)/0.1 = 0.5;
    # v2 = -0.1: Negative = 0.1/0.2792 = 0.358166, Zero = 1 - 0.1/0.2792 = 0.641834.
    # Rules 4 and 7 (-> Positive) fire 0.358166, rules 5 and 8 (-> Zero) fire 0.5 (set by x2).
    hp = 0.1 / 0.2792
    e = explain(cart, [99.95, -0.1])
    assert [r.index for r in e.fired] == [4, 5, 7, 8]
    s = {r.index: r.strength for r in e.fired}
    assert s[4] == s[7] == pytest.approx(hp, abs=1e-15)
    assert s[5] == s[8] == pytest.approx(0.5, abs=1e-12)
    assert e.rules[4].decided_by == "x2 is Close"
    # aggregated: Zero clipped at 0.5 on [-0.5, 0.5], its falling edge down to hp at 1 - hp, Positive's plateau
    # at hp to 2 - hp, down to (2, 0)
    area, c = polygon_centroid([(-1, 0), (2, 0), (2 - hp, hp), (1 - hp, hp), (0.5, 0.5), (-0.5, 0.5)])
    assert e.outputs[0].value == pytest.approx(c, abs=1e-12)
    # equal implied sets share equally
    assert e.rules[3].value_share["F"] == e.rules[6].value_share["F"]
    assert e.rules[4].value_share["F"] == e.rules[7].value_share["F"]
    # the Positive rules own [1 - hp, 2]: a trapezoid of height hp
    a_pos, c_pos = polygon_centroid([(1 - hp, 0), (2, 0), (2 - hp, hp), (1 - hp, hp)])
    tol = 4 * (4 / 4000) * 4 / area
    assert 2 * e.rules[3].value_share["F"] == pytest.approx(a_pos * c_pos / area, abs=tol)
    assert abs(e.outputs[0].share_sum - c) < tol


def test_no_rule_fired_is_the_default(cart):
    e = explain(cart, [100.5, 0.0])
    assert not e.fired and e.outputs[0].no_rule_fired and e.outputs[0].value == 0.0


# ------------------------------------------------------------------ every operator: explained == evaluate

OPS = st.fixed_dictionaries({
    "and_": st.sampled_from(["min", "prod"]), "implication": st.sampled_from(["min", "prod"]),
    "aggregation": st.sampled_from(["max", "sum", "probor"]),
    "defuzzification": st.sampled_from(["centroid", "wtaver", "bisector", "mom", "som", "lom"]),
    "exact_centroid": st.booleans()})


@settings(max_examples=40, deadline=None)
@given(ops=OPS, seed=st.integers(0, 2**16))
@example(ops={"and_": "min", "implication": "min", "aggregation": "max", "defuzzification": "centroid",
              "exact_centroid": True}, seed=0)
def test_explained_value_equals_evaluate(cart, ops, seed):
    spec = cart.model_copy(update=ops)
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(0, 101, 300), rng.uniform(-1, 1, 300)])
    x[:50, 0] = rng.uniform(99.8, 100.2, 50)
    assert check_against_engine(spec, x) <= 1e-12
    c = compile_fis(spec)
    _, (a,) = attribute(c, x)
    fired = ~a.no_fire
    assert np.allclose(a.weight_share[fired].sum(axis=1), 1.0, atol=1e-12)
    if ops["defuzzification"] == "wtaver" or (ops["defuzzification"] == "centroid" and not (
            ops["exact_centroid"] and ops["aggregation"] == "max")):
        assert np.allclose(a.share_sum[fired], a.value[fired], atol=1e-12)  # shares add up to the value


def test_sugeno_and_dc_motor_equal_evaluate(repo):
    from gfstool.experiment import load_experiment

    dc = load_experiment(str(repo / "examples/dc_motor.yaml")).fis()
    x = np.random.default_rng(1).uniform(-1.2, 1.2, (500, 2))
    assert check_against_engine(dc, x) <= 1e-12
    sug = dc.model_copy(update={"type": "sugeno", "defuzzification": "wtaver", "outputs": [
        dc.outputs[0].model_copy(update={"terms": [t.model_copy(update={"type": "constant", "params": [k - 2.0]})
                                                   for k, t in enumerate(dc.outputs[0].terms)]})]})
    for d in ("wtaver", "wtsum"):
        s = sug.model_copy(update={"defuzzification": d})
        assert check_against_engine(s, x) <= 1e-12
        _, (a,) = attribute(compile_fis(s), x)
        assert np.allclose(a.share_sum, a.value, atol=1e-12)


# -------------------------------------------------------------------------------------------- command


def test_cli_json_csv_text(repo):
    r = runner.invoke(app, ["explain", str(repo / "specs/cart_fis.yaml"), "99.95", "-0.1", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert [x["rule"] for x in doc["fired"]][0] == "if x2 is Close and v2 is Negative then F is Positive"
    assert all({"rule", "strength"} <= set(x) for x in doc["fired"] + doc["not_fired"])
    assert len(doc["fired"]) + len(doc["not_fired"]) == 9
    assert doc["outputs"][0]["value"] == pytest.approx(float(evaluate(compile_fis(load_fis(
        repo / "specs/cart_fis.yaml").spec), None, [[99.95, -0.1]])[0, 0]), abs=1e-12)
    r = runner.invoke(app, ["explain", str(repo / "specs/fan.yaml"), "60", "--csv"])
    lines = r.stdout.strip().splitlines()
    assert lines[0].startswith("index,rule,fired,strength") and len(lines) == 4
    assert lines[3].split(",")[2] == "0"  # the Hot rule did not fire
    r = runner.invoke(app, ["explain", str(repo / "specs/fan.yaml"), "60"], env={"COLUMNS": "200"})
    assert "rules that did not fire (1)" in r.stdout and "speed = 0.412188139" in r.stdout


def test_cli_plot_and_errors(repo, tmp_path):
    out = tmp_path / "viewer.png"
    r = runner.invoke(app, ["explain", str(repo / "specs/cart_fis.yaml"), "75", "0.1", "--plot", str(out)])
    assert r.exit_code == 0 and out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"
    r = runner.invoke(app, ["explain", str(repo / "specs/cart_fis.yaml"), "75"])
    assert r.exit_code == 2 and "expected 2 input value(s) (x2, v2), got 1" in r.output
    assert "Traceback" not in r.output
    r = runner.invoke(app, ["explain", str(repo / "specs/cart_fis.yaml"), "75", "abc"])
    assert r.exit_code == 2 and "must be numbers" in r.output
