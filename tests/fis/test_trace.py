"""Closed-loop rule traces: the hand-tuned two-cart FIS hands over Far -> Close -> VeryClose as in the run of
thesis figure 2.5 (bang-bang, brake, damp); the recomputed control equals the simulated one; coverage in
``simulate --json``; the trace files and the heatmap; the ode case's traces."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool import coverage as cov
from gfstool.cli.main import app
from gfstool.experiment import load_experiment
from gfstool.fis.compiled import compile_fis
from gfstool.fis.explain import memberships

runner = CliRunner()


@pytest.fixture(scope="module")
def cart_trace():
    case = load_experiment("specs/cart.yaml").load_case()
    (tr,) = cov.traces(case, None)
    return case, tr


def test_cart_hand_over_far_close_veryclose(cart_trace):
    _, tr = cart_trace
    c = compile_fis(tr.spec)
    mu = memberships(c, tr.inputs)[:, :3]  # x2: Far, Close, VeryClose
    dominant = mu.argmax(axis=1)
    # the dominant x2 term only ever moves forward: Far, then Close, then VeryClose
    changes = np.flatnonzero(np.diff(dominant)) + 1
    assert dominant[0] == 0 and dominant[-1] == 2 and list(dominant[changes]) == [1, 2]
    t_close, t_very = tr.t[changes]
    # x2 passes 50 m (Far -> Close) at about the midpoint of the bang-bang run and enters VeryClose (99.95 m)
    # after the braking phase; the thesis's figure 2.5 switches force at about 17 s and damps from about 34 s
    assert 16.5 < t_close < 18.0 and 33.0 < t_very < 36.0
    s = tr.strengths
    ws = tr.weight_share[..., 0]  # the rules' shares of the aggregated area, grouped by their x2 term
    far, close, very = ws[:, 0:3].sum(axis=1), ws[:, 3:6].sum(axis=1), ws[:, 6:9].sum(axis=1)
    before, between, after = tr.t < t_close - 0.5, (tr.t > t_close + 0.5) & (tr.t < 33.0), tr.t > 40.0
    assert far[before].min() == pytest.approx(1, abs=1e-12) and s[before, 3:].max() == 0
    assert close[between].min() == pytest.approx(1, abs=1e-12) and s[between, :3].max() == 0
    assert s[between, 6:].max() == 0
    assert very[after].min() > 0.99 and s[after, :3].max() == 0
    # force: +1 N (rule 3, Far/Positive) then -1 N (rule 6, Close/Positive) then damping by rule 8 (VeryClose/Zero)
    assert np.all(tr.control[before & (tr.t > 1.0), 0] == pytest.approx(1.0, abs=1e-12))
    assert np.all(tr.control[between, 0] == pytest.approx(-1.0, abs=1e-12))
    assert s[before & (tr.t > 1.0), 2].min() > 0.99 and s[between, 5].min() > 0.99 and s[after, 7].min() > 0.99


def test_cart_recomputed_control_equals_simulated(cart_trace):
    _, tr = cart_trace
    assert tr.control_error <= 1e-12
    assert np.array_equal(tr.simulated[:, 0], tr.columns["F"])


def test_cart_coverage(cart_trace):
    _, tr = cart_trace
    doc = cov.coverage_doc([tr])
    rules = doc["scenarios"]["plant"]["rules"]
    assert [r["index"] for r in doc["never_fired"]] == [1]  # Far and Negative: cart 2 never backs off while far
    assert sum(r["mean_weight_share"]["F"] for r in rules) == pytest.approx(1.0, abs=1e-9)
    by = {r["index"]: r for r in rules}
    assert by[3]["time_fired"] > 0.25 and by[6]["time_fired"] > 0.25 and by[8]["time_fired"] > 0.35


def test_simulate_json_trace_and_plot(repo, tmp_path):
    out = tmp_path / "trace"
    r = runner.invoke(app, ["simulate", str(repo / "specs/cart.yaml"), "--json", "--trace", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["rule_coverage"]["never_fired"] == [{"index": 1, "rule": "if x2 is Far and v2 is Negative then F is Positive"}]
    assert doc["rule_coverage"]["scenarios"]["plant"]["control_error"] <= 1e-12
    back = cov.read_trace(str(out))
    assert back.strengths.shape == (doc["rule_coverage"]["scenarios"]["plant"]["steps"], 9)
    head = (out / "trace.csv").read_text().splitlines()[0].split(",")
    assert head[:6] == ["t", "x1", "x2", "v1", "v2", "F"] and "strength:9" in head
    r = runner.invoke(app, ["plot", str(out), "--format", "png", "-o", str(tmp_path / "fig")])
    assert r.exit_code == 0 and (tmp_path / "fig" / "rule_activation.png").stat().st_size > 20_000
    r = runner.invoke(app, ["simulate", str(repo / "specs/cart.yaml"), "--trace", str(out), "--trace-scenario", "plnt"])
    assert r.exit_code == 2 and "did you mean 'plant'" in r.output and "Traceback" not in r.output


def test_ode_case_traces(repo):
    case = load_experiment(str(repo / "examples/dc_motor.yaml")).load_case()
    trs = cov.traces(case, None, all_scenarios=True)
    assert [t.scenario for t in trs] == ["nominal", "heavy"]
    for tr in trs:
        # control sampled every 1 ms over 0.4 s: 401 control steps, the plant input recomputed through u = V
        assert tr.t.size == 401 and tr.control_error <= 1e-9 * 24
        assert np.allclose(tr.weight_share.sum(axis=1), 1.0, atol=1e-12)
    assert [r["index"] for r in cov.coverage_doc(trs)["never_fired"]] == []


def test_f4_has_no_traces(repo):
    case = load_experiment(str(repo / "specs/f4.yaml")).load_case()
    with pytest.raises(Exception, match="does not record rule traces"):
        cov.scenario_name(case, None)
