"""Landing with several objectives (NSGA-II) on a small budget: the objectives are the Monte Carlo report's
statistics of the training runs (cross-checked against ``monte_carlo``), the off-pad constraint, the run
directory's Pareto front, --pick, the held-out aggregates, and spec errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import pymoo  # noqa: F401  (the test extra installs it: missing, the suite fails instead of skipping)

from gfstool.cases.landing.montecarlo import monte_carlo
from gfstool.cases.landing.sim import simulate
from gfstool.cases.landing.tuning import miss_distance, off_pad_violation
from gfstool.experiment import load_experiment
from gfstool.metrics.aggregate import cvar
from gfstool.pareto import dominates, read_front

runner = CliRunner()
OBJ = "objectives=[offset_p95, time_to_land, effort]"
SMALL = ["tuning.kinds=[static, uncertain]", "tuning.train_seeds.count=3", "tuning.heldout_seeds.count=2",
         "evaluation.kinds=[static]", OBJ, "tuning.constraints=[off_pad]"]


def run(*args):
    from gfstool.cli.main import app

    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture
def spec(repo):
    return repo / "specs" / "landing.yaml"


def test_objectives_are_the_monte_carlo_statistics_and_off_pad_the_mean_overshoot(spec):
    exp = load_experiment(str(spec), SMALL)
    case = exp.load_case()
    prob = case.problem()
    assert prob.objective_names == ("offset_p95", "time_to_land", "effort") and prob.violation_names == ("off_pad",)
    rng = np.random.default_rng(7)
    X = np.vstack([prob.initial(), rng.uniform(prob.space.lower, prob.space.upper, (3, prob.space.size))])
    X = prob.repair(X)
    out = prob.evaluate(X)
    theta = prob.genome.decode(X)
    seeds = list(range(100001, 100004))
    for p in range(X.shape[0]):
        # the independent path: the Monte Carlo of gfstool simulate on the same (kind, seed) runs
        mc = monte_carlo(case.cfg, "fuzzy", ["static", "uncertain"], seeds, theta=theta[p])
        for name in prob.objective_names:
            vals = [mc[k][name] for k in ("static", "uncertain")]
            want = np.inf if None in vals else np.mean(vals)
            assert out[f"objective.{name}"][p] == pytest.approx(want, rel=1e-12, abs=0), (p, name)
    m = simulate(case.cfg, "fuzzy", prob.scenarios, theta=theta).metrics
    r = case.cfg.pad.radius
    by_hand = [np.mean([max((o if ok else 3.0 * r) - r, 0.0) for o, ok in zip(m["offset"][p], m["landed"][p])])
               for p in range(X.shape[0])]
    np.testing.assert_allclose(out["violation.off_pad"], by_hand, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(out["violation"], out["violation.off_pad"])
    np.testing.assert_array_equal(off_pad_violation(case.cfg, m), out["violation.off_pad"])
    # the single cost is the same with and without objectives and the constraint
    plain = load_experiment(str(spec), SMALL[:4]).load_case().problem().evaluate(X)
    np.testing.assert_array_equal(plain["cost"], out["cost"])
    assert not any(k.startswith(("objective.", "violation")) for k in plain)


def test_tune_writes_the_front_and_pick_chooses_best_fis(spec, tmp_path, monkeypatch):
    out = tmp_path / "pareto"
    sets = [a for s in SMALL for a in ("--set", s)]
    r = run("tune", spec, "--out", out, "--seed", 2, "--generations", 2, "--population", 8, *sets, "--json")
    assert r.exit_code == 0, r.output
    info = json.loads((out / "run.json").read_text())
    assert info["optimizer"] == "nsga2" and info["objectives"] == ["offset_p95", "time_to_land", "effort"]
    assert info["constraints"] == "feasibility"
    fr = read_front(out / "pareto.csv")
    m = len(fr["members"])
    assert m >= 1 and len(list((out / "pareto").glob("member-*.fis"))) == m
    for i in range(m):
        for j in range(m):
            assert not dominates(fr["F"][i], fr["F"][j])
    assert info["best_genes"] == list(fr["X"][fr["picked"]])
    from gfstool.io import load_fis
    from gfstool.pareto import member_name

    best = load_fis(out / "best.fis")
    member = load_fis(out / "pareto" / f"{member_name(fr['picked'], m)}.fis")
    assert best.spec == member.spec and best.header["landing_theta"] == member.header["landing_theta"]
    # the summary holds the held-out report of the picked member with its aggregates
    summary = json.loads(r.stdout[r.stdout.index("{"):])
    agg = summary["report"]["aggregates"]
    assert set(agg) >= {"tuned", "hand", "pid", "cvar_alpha", "runs"} and agg["runs"] == 2
    assert json.loads((out / "run.json").read_text())["after_tune"]["aggregates"] == agg  # run.json has it too
    # re-pick the finished run: the member of least offset_p95 becomes best.fis, the front stays
    r2 = run("tune", "--resume", out, "--pick", "weights=1,0,0")
    assert r2.exit_code == 0, r2.output
    fr2 = read_front(out / "pareto.csv")
    np.testing.assert_array_equal(fr2["F"], fr["F"])
    assert fr2["F"][fr2["picked"], 0] == fr["F"][:, 0].min()
    assert json.loads((out / "run.json").read_text())["best_genes"] == list(fr2["X"][fr2["picked"]])
    # the front figure labels the landing's objectives with their own units (not the step metrics')
    import gfstool.plotting.pareto_plots as pp
    from gfstool.pareto import front_figures

    real, figs = pp.front_figure, []
    monkeypatch.setattr(pp, "front_figure", lambda *a, **k: figs.append(real(*a, **k)) or figs[-1])
    assert [p.name for p in map(__import__("pathlib").Path, front_figures(out, tmp_path / "f", formats=("png",)))] \
        == ["pareto_front.png"]
    labels = {ax.get_xlabel() for ax in figs[0].axes} | {ax.get_ylabel() for ax in figs[0].axes}
    assert {"offset_p95 (m)", "time_to_land (s)", "effort (m²/s)"} <= labels and "effort (deg s)" not in labels


def test_heldout_report_aggregates_are_summarize_of_the_runs(spec):
    exp = load_experiment(str(spec), ["tuning.heldout_seeds.count=5", "evaluation.kinds=[static, moving]",
                                      "tuning.cvar_alpha=0.4"])
    case = exp.load_case()
    theta = case.cfg.fuzzy.theta.copy()
    theta[2] = 1.2
    rep = case.heldout(theta)
    agg = rep.data["aggregates"]
    assert agg["runs"] == 10 and agg["cvar_alpha"] == 0.4
    scen = [(k, s) for k in ("static", "moving") for s in range(1, 6)]
    m = simulate(case.cfg, "fuzzy", scen, theta=theta).metrics
    miss = miss_distance(case.cfg, m)[0]
    assert agg["tuned"]["miss"]["mean"] == pytest.approx(miss.mean(), rel=1e-15)
    assert agg["tuned"]["miss"]["worst"] == miss.max()
    # CVaR 0.4 of 10 runs: the mean of the 4 largest
    assert agg["tuned"]["miss"]["cvar"] == pytest.approx(np.sort(miss)[-4:].mean(), rel=1e-15)
    assert agg["tuned"]["miss"]["cvar"] == pytest.approx(float(cvar(miss, 0.4)), rel=1e-15)
    for c in ("tuned", "hand", "pid"):
        a = agg[c]["run_cost"]
        assert a["mean"] <= a["cvar"] <= a["worst"]
    assert any("CVaR 0.4" in t[0] for t in rep.tables)


@pytest.mark.parametrize("sets,msg", [
    (["objectives=[offset_p96, effort]"], "unknown objective 'offset_p96'"),
    (["objectives=[success_rate, effort]"], "known: offset_mean"),
    (["tuning.constraints=[off_the_pad]"], "tuning.constraints"),
    (["objectives=[offset_p95, effort]", "ga.optimizer=ga"], "nsga2"),
])
def test_bad_objectives_are_one_line_errors(spec, tmp_path, sets, msg):
    r = run("tune", spec, "--out", tmp_path / "x", *[a for s in sets for a in ("--set", s)])
    assert r.exit_code != 0
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert lines[0].startswith("error:") and msg in r.output and "Traceback" not in r.output
    assert len(lines) <= 2
