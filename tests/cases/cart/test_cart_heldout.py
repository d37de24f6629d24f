"""case: cart held-out plants (``validation:`` of specs/cart.yaml, issue 13 item 5): the set is checked (names,
disjointness), reported after the tune and by simulate under ``heldout`` with mean / worst / CVaR, and its
numbers are those of the same plant reached another way (the training plant, ``--set plant.params``, the
closed-form spring mode)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from gfstool.cases.cart import cart_trajectory
from gfstool.cases.cart.heldout import AGGREGATED, scenario_rows
from gfstool.cli.main import app
from gfstool.errors import SpecError
from gfstool.experiment import load_experiment
from gfstool.fis.compiled import compile_fis

REPO = Path(__file__).resolve().parents[3]
SPEC = REPO / "specs" / "cart.yaml"
runner = CliRunner()


@pytest.fixture(scope="module")
def data():
    with open(SPEC) as fh:
        return yaml.safe_load(fh)


@pytest.fixture(scope="module")
def case():
    return load_experiment(str(SPEC)).load_case()


def _load(tmp_path, data):
    p = tmp_path / "cart.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_experiment(str(p)).load_case()


@pytest.mark.parametrize("edit, words", [
    (lambda v: v["scenarios"].update(soft={"params": {"k": 100.0}}),
     r"cart.yaml:\d+: validation.scenarios.soft.params.k: 'k' is not a plant param \(did you mean 'K'\?\)"),
    (lambda v: v["scenarios"].update(heavy2={"params": {"m_2": 3.0}}), r"params.m_2: .*did you mean 'm2'"),
    (lambda v: v["scenarios"].update(same={"params": {"K": 250.0, "m1": 1.0}}),
     "validation.scenarios.same: held-out scenario 'same' is the trained plant itself"),
    (lambda v: v["scenarios"].update(twin={"params": {"K": 500}}), "'twin' is the held-out scenario 'K_double' again"),
    (lambda v: v["scenarios"].update(bad={"params": {"K": float("inf")}}), "validation.scenarios.bad.params.K"),
    (lambda v: v["scenarios"].update(empty={"params": {}}), "validation.scenarios.empty.params"),
    (lambda v: v.update(alpha=0.0), "validation.alpha"),
    (lambda v: v.update(scenarios={}), "validation.scenarios"),
    (lambda v: v.update(aplha=0.2), r"unknown key 'aplha' \(did you mean 'alpha'\?\)"),
])
def test_the_heldout_set_is_checked(tmp_path, data, edit, words):
    d = copy.deepcopy(data)
    edit(d["validation"])
    with pytest.raises(SpecError, match=words):
        _load(tmp_path, d)


def test_a_set_that_makes_the_training_plant_a_heldout_one_is_a_one_line_error():
    r = runner.invoke(app, ["simulate", str(SPEC), "--set", "plant.params.K=500"])
    assert r.exit_code != 0 and "Traceback" not in r.output
    assert "validation.scenarios.K_double: held-out scenario 'K_double' is the trained plant itself" in r.output
    assert "--set validation=null" in r.output   # the way out is named
    r = runner.invoke(app, ["simulate", str(SPEC), "--set", "validation.scenarios.K_half.params.KK=100"])
    assert r.exit_code != 0 and "did you mean 'K'" in r.output and "Traceback" not in r.output
    assert "--set validation.scenarios.K_half.params.KK=100" in r.output


def _cvar(vals, alpha):
    """Independent CVaR: the worst alpha n values (alpha n whole here) averaged."""
    k = alpha * len(vals)
    assert k == int(k)
    return float(np.mean(np.sort(vals)[::-1][:int(k)]))


def test_after_tune_report_shape_and_aggregates(case, data):
    prob = case.problem()
    x = prob.initial()[0]
    rep = case.after_tune(prob.to_fis_spec(x), x)
    ho = rep.data["heldout"]
    names = list(data["validation"]["scenarios"])
    assert list(ho["scenarios"]) == names and ho["controllers"] == ["tuned", "hand"]
    assert ho["alpha"] == data["validation"]["alpha"] == 0.25
    assert ho["trained_params"] == data["plant"]["params"]
    for s in names:
        d = ho["scenarios"][s]
        assert d["params"] == data["validation"]["scenarios"][s]["params"]
        for label in ("tuned", "hand"):
            r = d[label]
            assert r["feasible"] == (not r["breach"] and not r["failed"])
            # eq 2.4 recomputed from the row's t_f and x2(500): the kernel adds the same two terms (J ~ 0.32), in
            # another order at most, so the two differ by a few ulp (< 1e-15 relative); 1e-12 leaves margin and
            # still catches a wrong weight or term (>= 1e-7 of J for any x2 error the report can show)
            if r["feasible"]:
                assert r["J"] == pytest.approx(r["t_f"] / 100 + 2 * abs(100 - r["x2_final"]), rel=1e-12)
                assert r["past_wall_mm"] <= 1.0
            else:
                assert r["J"] == np.inf and np.isnan(r["t_f"]) and r["past_wall_mm"] > 1.0
    for label in ("tuned", "hand"):
        agg = ho[label]
        assert agg["scenarios"] == len(names)
        assert agg["feasible"] == sum(ho["scenarios"][s][label]["feasible"] for s in names)
        for k in AGGREGATED:
            # 8 values summed by numpy here and by gfstool.metrics.aggregate there, perhaps in another order:
            # at most 8 roundings apart (< 2e-15 relative for same-sign values of one magnitude); 1e-12 is margin
            vals = np.array([ho["scenarios"][s][label][k] for s in names])
            assert agg[k]["mean"] == (np.inf if np.isinf(vals).any() else pytest.approx(vals.mean(), rel=1e-12))
            assert agg[k]["worst"] == vals.max()
            assert agg[k]["cvar"] == pytest.approx(_cvar(vals, 0.25), rel=1e-12)
    # the training report is the one without a held-out set
    base = _load_none(case)
    assert base.after_tune(prob.to_fis_spec(x), x).data == {k: v for k, v in rep.data.items() if k != "heldout"}
    assert rep.tables[-1][0].startswith("held-out plants (8")
    rows = rep.tables[-1][2]   # one row per scenario and FIS (7 columns: it reads at 80)
    assert len(rep.tables[-1][1]) == 7
    assert [row[0] for row in rows[::2]] == names + ["mean", "worst", "CVaR 0.25", "feasible"]
    assert [row[2] for row in rows] == ["tuned", "hand"] * (len(names) + 4) and all(r[0] == "" for r in rows[1::2])


def _load_none(case):
    from gfstool.cases.cart.study import CartStudy

    return CartStudy(case.spec.model_copy(update={"validation": None}), case.path)


def test_simulate_json_adds_heldout_and_keeps_every_other_key():
    with_ho = json.loads(runner.invoke(app, ["simulate", str(SPEC), "--json"]).stdout)
    without = json.loads(runner.invoke(app, ["simulate", str(SPEC), "--json", "--set", "validation=null"]).stdout)
    assert set(with_ho) - set(without) == {"heldout"}
    assert {k: v for k, v in with_ho.items() if k != "heldout"} == without
    ho = with_ho["heldout"]
    assert ho["controllers"] == ["hand"] and ho["scenarios"]["K_half"]["hand"]["J"] is None  # a breach: null
    assert ho["hand"]["J"]["worst"] is None and ho["hand"]["J"]["worst_nonfinite"] == "inf"


def test_heldout_at_the_trained_params_is_the_training_J_exactly(case):
    """The tuned genome's training cost (the Problem, as the optimizer saw it) and its held-out run on a plant
    with the trained params are the same simulation: bit for bit."""
    prob = case.problem()
    x = prob.initial()
    fis = prob.to_fis_spec(x[0])
    rows = scenario_rows(fis, case.case, {"nominal": {}, "nominal_again": {"K": 250.0, "m2": 2.0}})
    trained = prob.evaluate(x)["cost"][0]
    assert rows["nominal"]["J"] == trained == rows["nominal_again"]["J"]
    assert rows["nominal"]["t_f"] == prob.evaluate(x)["t_f"][0]


def test_heldout_plant_is_the_plant_set_on_the_command_line(case):
    """Held-out K_double and m2_light: the J and t_f of ``simulate --set plant.params...`` (another path: the spec
    is overridden before it is compiled), exactly."""
    ho = json.loads(runner.invoke(app, ["simulate", str(SPEC), "--json"]).stdout)["heldout"]["scenarios"]
    for name, sets in (("K_double", ["plant.params.K=500"]), ("m2_light", ["plant.params.m2=1.8"])):
        args = ["simulate", str(SPEC), "--json", "--set", "validation=null"]
        for s in sets:
            args += ["--set", s]
        d = json.loads(runner.invoke(app, args).stdout)
        assert ho[name]["hand"]["J"] == d["J"] and ho[name]["hand"]["t_f"] == d["t_f"]
        assert ho[name]["hand"]["limit_J"] == d["limit_J"]


def test_heldout_plants_move_the_result_the_way_the_physics_says(case):
    """Lighter carts: t_f falls like the bang-bang part, sqrt(M) (the rigid-body limit's law; the switch is at
    a position, so a rigid body's full-force and braking phases both scale so); only the excess over the limit
    (the fuzzy tail, velocity breakpoints in m/s, and the spring) need not scale, so t_f(M) is t_f(3 kg)
    sqrt(M / 3) to within that excess. A heavier cart 2 needs longer to shed the last of its speed under the
    fading braking force and crosses the wall (docs/cart.md, table 2.4's reasoning). The spring: from rest
    under F = 1 N, x2 - x1 = F m1 / (K M) (1 - cos(w t)), w^2 = K M / (m1 m2): a stiffer spring stretches less
    and rings faster, checked against the closed form over the first second."""
    fis = case.spec.fis
    rows = scenario_rows(fis, case.case, {"nominal": {}, "m2_light": {"m2": 1.8}, "m1_light": {"m1": 0.9},
                                          "m2_heavy": {"m2": 2.2}})
    nominal = rows["nominal"]["t_f"]
    excess = nominal - (2 * np.sqrt(300) - np.sqrt(6))  # 0.11 s over the rigid-body limit's time
    assert 0 < excess < 0.2
    for s, M in (("m2_light", 2.8), ("m1_light", 2.9)):
        assert rows[s]["t_f"] < nominal
        assert abs(rows[s]["t_f"] - nominal * np.sqrt(M / 3.0)) < excess
    assert rows["m2_heavy"]["breach"] and not rows["nominal"]["breach"]
    c = compile_fis(fis)
    for K in (125.0, 250.0, 500.0):
        tr = cart_trajectory(c, None, case.case.with_params(K=K, horizon=1.0).with_sim(tail="none", exact_hold=False))
        t = tr["t"]
        early = t <= 1.0  # the whole run: horizon 1 s
        w = np.sqrt(K * 3.0 / 2.0)
        want = 1.0 / (3.0 * K) * (1 - np.cos(w * t[early]))
        # DOP853 at rtol = atol = 1e-10 on positions of up to ~0.2 m in the first second: 1e-9 m with margin
        np.testing.assert_allclose(tr["x2"][early] - tr["x1"][early], want, rtol=0, atol=1e-9)
        assert (tr["x2"][early] - tr["x1"][early]).max() <= 2.0 / (3.0 * K) + 1e-9


def test_seed_study_targets_list_the_heldout_plants_without_counting_them(case):
    prob = case.problem()
    x = prob.initial()[0]
    fis = prob.to_fis_spec(x)
    t = case.study_targets(fis, x)
    held = [c for c in t["checks"] if c.get("kind") == "held-out"]
    plain = [c for c in t["checks"] if "kind" not in c]
    assert [c["what"] for c in plain] == ["J <= 0.3231"] and t["met"] is plain[0]["met"] is False  # J 0.32713
    ho = case.heldout({"tuned": fis})
    assert len(held) == len(ho["scenarios"]) + 1
    for c, (s, d) in zip(held, ho["scenarios"].items()):
        assert c["what"].startswith(f"held-out {s} (") and c["met"] == d["tuned"]["feasible"]
        assert c["value"] == (None if d["tuned"]["breach"] else d["tuned"]["J"])
    assert held[-1]["feasible"] == f"{ho['tuned']['feasible']} of 8" and held[-1]["met"] is None


def test_tune_writes_the_heldout_report_into_run_json_and_the_summary(tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["tune", str(SPEC), "-o", str(out), "--generations", "1", "--population", "4",
                            "--set", "plant.params.horizon=60", "--set", "ga.thesis=true", "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    info = json.loads((out / "run.json").read_text())
    assert info["heldout"] == summary["report"]["heldout"] == info["after_tune"]["heldout"]
    ho = info["heldout"]
    assert ho["trained_params"]["horizon"] == 60.0 and list(ho["scenarios"])[0] == "K_half"
    assert set(ho["tuned"]) == set(ho["hand"]) == {"J", "gap_pct", "past_wall_mm", "feasible", "scenarios"}
    assert set(ho["tuned"]["J"]) >= {"mean", "worst", "cvar"}
