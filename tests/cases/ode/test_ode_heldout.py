"""case: ode held-out scenarios (``validation:``, issue 13 item 5): disjoint from the training set, reported
after the tune per scenario and as mean / worst / CVaR, in the tune summary and in run.json."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml

from gfstool.errors import SpecError
from gfstool.experiment import load_experiment
from gfstool.metrics.aggregate import cvar

DC = "examples/dc_motor.yaml"


def _data(repo):
    with open(repo / DC) as fh:
        return yaml.safe_load(fh)


def _case(tmp_path, data):
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_experiment(str(p)).load_case()


@pytest.mark.parametrize("edit, words", [
    (lambda v: v["scenarios"].update(heavy={"params": {"J": 2e-4}}), "validation.scenarios.heavy: held-out "
     "scenario 'heavy' is also a training scenario"),
    (lambda v: v["scenarios"].update(twin={"params": {"J": 1.0e-4}}), "'twin' is the training scenario 'heavy' "
     "under another name"),
    (lambda v: v["scenarios"].update(bad={"params": {"JJ": 1.0}}), "validation.scenarios.bad.params.JJ: unknown "
     "plant param"),
    (lambda v: v.update(alpha=0.0), "alpha"),
    (lambda v: v.update(scenarios={}), "scenarios"),
])
def test_the_heldout_set_is_checked(repo, tmp_path, edit, words):
    data = copy.deepcopy(_data(repo))
    edit(data["validation"])
    with pytest.raises(SpecError, match=words):
        _case(tmp_path, data)


def test_heldout_report_is_the_heldout_scenarios_run_as_a_training_set(repo, tmp_path):
    data = _data(repo)
    case = _case(tmp_path, data)
    prob = case.problem()
    x = prob.repair(np.random.default_rng(4).uniform(prob.space.lower, prob.space.upper,
                                                       (1, prob.space.lower.size)))[0]
    rep = case.after_tune(prob.to_fis_spec(x), x)
    ho = rep.data["heldout"]
    names = list(data["validation"]["scenarios"])
    assert list(ho["scenarios"]) == names and ho["alpha"] == 0.5
    # independent path: the held-out scenarios as the training set of another spec, its per-scenario costs
    other = copy.deepcopy(data)
    other["scenarios"] = other.pop("validation")["scenarios"]
    ocase = _case(tmp_path, other)
    tuned = ocase.problem().run(x[None]).trace_cost[0]
    hand = ocase.summary(ocase.run_fis(None, {n: 1.0 for n in ocase.spec.scale_names}))
    for j, s in enumerate(names):
        assert ho["scenarios"][s]["tuned"] == pytest.approx(tuned[j], rel=1e-12)
        assert ho["scenarios"][s]["before"] == pytest.approx(hand["scenarios"][s]["cost"], rel=1e-12)
    for k, vals in (("tuned", tuned), ("before", [hand["scenarios"][s]["cost"] for s in names])):
        vals = np.sort(np.asarray(vals))
        assert ho[k]["mean"] == pytest.approx(vals.mean(), rel=1e-12)
        assert ho[k]["worst"] == pytest.approx(vals[-1], rel=1e-12)
        assert ho[k]["cvar"] == pytest.approx(vals[-2:].mean(), rel=1e-12)  # alpha 0.5 of 4: the worst two
        assert ho[k]["cvar"] == pytest.approx(float(cvar(vals, 0.5)), rel=1e-12)
    # the training report is unchanged by the held-out set
    no_ho = copy.deepcopy(data)
    no_ho.pop("validation")
    base = _case(tmp_path, no_ho).after_tune(prob.to_fis_spec(x), x)
    assert base.data["tuned"] == rep.data["tuned"] and "heldout" not in base.data
    assert rep.tables[-1][0].startswith("held-out scenarios (4")


def test_tune_writes_the_heldout_report_into_run_json_and_the_summary(repo, tmp_path):
    from typer.testing import CliRunner

    from gfstool.cli.main import app

    out = tmp_path / "run"
    r = CliRunner().invoke(app, ["tune", str(repo / DC), "-o", str(out), "--generations", "1", "--population", "4",
                                 "--set", "sim.horizon=0.05", "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    info = json.loads((out / "run.json").read_text())
    assert info["heldout"] == summary["report"]["heldout"]
    assert set(info["heldout"]["tuned"]) == {"mean", "worst", "cvar"}
    assert list(info["heldout"]["scenarios"]) == ["light", "loaded", "heavy_loaded", "stiff_bearing"]
