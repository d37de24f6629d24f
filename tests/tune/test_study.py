"""Seed studies (``gfstool tune SPEC --seeds``): one run directory per seed, each identical to a plain tune
with that seed; study.json and the table; a rerun continues and reuses; bad --seeds is one line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.errors import SpecError
from gfstool.study import parse_seeds

runner = CliRunner()
SPEC = "case: toy\nname: toy\nlimit: 69\nga:\n  seed: 7\n  termination: {generations: 6}\n  constraints: feasibility\n"


pytestmark = pytest.mark.usefixtures("toy_case")  # tests/conftest.py: case: toy


@pytest.fixture
def spec(tmp_path):
    p = tmp_path / "toy.yaml"
    p.write_text(SPEC)
    return p


def test_parse_seeds():
    assert parse_seeds("1-3,7,2") == [1, 2, 3, 7]
    assert parse_seeds("5") == [5]
    for bad in ("3-1", "a", "1-", ""):
        with pytest.raises(SpecError, match="--seeds"):
            parse_seeds(bad)


def test_study_runs_each_seed_like_a_plain_tune(spec, tmp_path):
    out = tmp_path / "study"
    r = runner.invoke(app, ["tune", str(spec), "--seeds", "1-3", "-o", str(out), "--set", "ga.polish.fraction=0.3"])
    assert r.exit_code == 0, r.output
    assert "median" in r.output and "study.json" in r.output and " of 3" in r.output
    doc = json.loads((out / "study.json").read_text())
    assert [run["seed"] for run in doc["runs"]] == [1, 2, 3]
    costs = [run["best_cost"] for run in doc["runs"]]
    s = doc["summary"]
    assert (s["min"], s["median"], s["max"]) == (min(costs), float(np.median(costs)), max(costs))
    assert s["met"] == sum(run["met"] for run in doc["runs"]) and s["seeds"] == 3
    assert s["best_seed"] == doc["runs"][int(np.argmin(costs))]["seed"]
    for run in doc["runs"]:  # the constraint holds: peak <= 69 (the unconstrained optimum is 70)
        assert run["best_violation"] == 0.0
        info = json.loads((Path(run["out"]) / "run.json").read_text())
        assert info["best_genes"][0] <= 69.0 and info["status"] == "finished"
        assert info["evaluations"] == run["evaluations"] == 20 + 6 * 17
    # seed 2's run directory is the plain tune with --seed 2
    plain = tmp_path / "plain"
    r = runner.invoke(app, ["tune", str(spec), "--seed", "2", "-o", str(plain), "--set", "ga.polish.fraction=0.3"])
    assert r.exit_code == 0, r.output
    assert (plain / "best.fis").read_text().split("\n")[1:] == (out / "seed-2" / "best.fis").read_text().split("\n")[1:]
    strip = [lambda t: [ln.split(",")[:6] + ln.split(",")[7:] for ln in t.splitlines()]][0]
    assert strip((plain / "history.csv").read_text()) == strip((out / "seed-2" / "history.csv").read_text())
    # a rerun reuses finished seeds (nothing re-tuned: run.json untouched) and adds new ones
    before = (out / "seed-1" / "run.json").read_text()
    r = runner.invoke(app, ["tune", str(spec), "--seeds", "1-4", "-o", str(out), "--set", "ga.polish.fraction=0.3",
                            "--json"])
    assert r.exit_code == 0, r.output
    assert (out / "seed-1" / "run.json").read_text() == before
    again = json.loads(r.stdout)
    assert [run["best_cost"] for run in again["runs"][:3]] == costs and len(again["runs"]) == 4


def test_seeds_with_seed_is_one_line(spec, tmp_path):
    r = runner.invoke(app, ["tune", str(spec), "--seeds", "1-2", "--seed", "3", "-o", str(tmp_path / "s")])
    assert r.exit_code != 0 and "--seeds" in r.output and "Traceback" not in r.output
    r = runner.invoke(app, ["tune", str(spec), "--seeds", "2-1", "-o", str(tmp_path / "s")])
    assert r.exit_code != 0 and "runs backwards" in r.output


def test_a_study_directory_of_another_spec_is_not_overwritten(spec, tmp_path):
    out = tmp_path / "study"
    assert runner.invoke(app, ["tune", str(spec), "--seeds", "1", "-o", str(out)]).exit_code == 0
    before = (out / "seed-1" / "run.json").read_text()
    r = runner.invoke(app, ["tune", str(spec), "--seeds", "1", "-o", str(out), "--set", "limit=68"])
    assert r.exit_code != 0 and "another spec" in r.output and "Traceback" not in r.output
    assert (out / "seed-1" / "run.json").read_text() == before


def test_seeds_in_parallel_equal_seeds_in_turn(tmp_path):
    """``--workers 2`` runs two seeds at once, each in its own process: every seed's run directory holds the
    same history and best FIS as the seeds run one after another (a real example: the toy case is not
    importable in the child processes)."""
    repo = Path(__file__).resolve().parents[2]
    args = ["tune", str(repo / "examples/dc_motor.yaml"), "--seeds", "1-3", "--generations", "1",
            "--population", "6", "--json"]
    seq = runner.invoke(app, [*args, "-o", str(tmp_path / "seq")])
    par = runner.invoke(app, [*args, "-o", str(tmp_path / "par"), "--workers", "2"])
    assert seq.exit_code == 0 and par.exit_code == 0, (seq.output, par.output)
    a, b = json.loads(seq.stdout), json.loads(par.stdout)
    assert [r["seed"] for r in b["runs"]] == [1, 2, 3]
    assert [r["best_cost"] for r in a["runs"]] == [r["best_cost"] for r in b["runs"]]
    for seed in (1, 2, 3):
        for name in ("history.csv", "best.fis"):
            ra = (tmp_path / "seq" / f"seed-{seed}" / name).read_text()
            rb = (tmp_path / "par" / f"seed-{seed}" / name).read_text()
            if name == "history.csv":  # elapsed_s (column 7) is wall time
                ra, rb = ([ln.split(",")[:6] + ln.split(",")[7:] for ln in r.splitlines()] for r in (ra, rb))
            assert ra == rb, (seed, name)


def test_plot_of_a_study_draws_the_spread_of_the_seeds(spec, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from gfstool.plotting.history import read_history, study_figure

    out = tmp_path / "study"
    assert runner.invoke(app, ["tune", str(spec), "--seeds", "1-3", "-o", str(out)]).exit_code == 0
    r = runner.invoke(app, ["plot", str(out), "--format", "png"])
    assert r.exit_code == 0, r.output
    assert r.stdout.split() == [str(out / "figures" / "study_history.png")]
    assert (out / "figures" / "study_history.png").stat().st_size > 5000
    hist = {s: read_history(out / f"seed-{s}" / "history.csv") for s in (1, 2, 3)}
    ax = study_figure(hist).axes[0]
    median = ax.lines[-1].get_ydata()
    np.testing.assert_array_equal(median, np.median(np.stack([h["best"] for h in hist.values()]), axis=0))
    assert len(ax.lines) == 4  # one thin line per seed and the median
