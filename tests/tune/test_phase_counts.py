"""The tune summary's generations and polish steps (``gfstool.tune.phase_counts``): a polish iteration is not a
generation (the F-4 ``--generations 5`` tune printed ``generations 4``: 3 GA generations + 1 polish step)."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.ga.optimizers import make_optimizer
from gfstool.ga.space import GeneSpace
from gfstool.spec.ga import GaSpec
from gfstool.tune import phase_counts

runner = CliRunner()


def _space() -> GeneSpace:
    return GeneSpace(np.zeros(4), np.ones(4), np.zeros(4, bool))


def _run(spec: GaSpec):
    opt = make_optimizer(_space(), spec)
    opt.run(lambda X: ((X - 0.3) ** 2).sum(axis=1))
    return opt


@pytest.mark.parametrize("name", ["ga", "shade", "cmaes", "pso"])
@pytest.mark.parametrize("polish", [None, {"method": "pattern", "fraction": 0.2}])
def test_generations_and_polish_steps_add_up_to_the_history(name, polish):
    spec = GaSpec(optimizer=name, population=10, termination={"generations": 8}, seed=2, polish=polish)
    opt = _run(spec)
    generations, steps = phase_counts(opt)
    assert len(opt.history) == generations + 1 + steps
    if polish is None:
        assert steps == 0 and generations == opt.generation
        if name == "ga":
            assert generations == 8
    else:
        assert opt.polish_start == generations + 1 and steps >= 1
        # the rows from polish_start on are the polish's, the ones before the main phase's
        assert [h.generation for h in opt.history][generations + 1:] == list(range(opt.polish_start,
                                                                                 opt.generation + 1))
        if name == "ga":
            assert generations == spec.ga_generations() < 8


@pytest.mark.usefixtures("toy_case")
def test_cli_summary_counts_a_polish_step_apart(tmp_path):
    # the F-4 shape of the bug: 5 generations of 20 (budget 105), polish 20 %: GA generations 0..3, then one
    # polish iteration of the 34 evaluations left; the summary said "generations 4"
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nga:\n  seed: 7\n  termination: {generations: 5}\n"
                    "  polish: {method: pattern, fraction: 0.2}\n")
    r = runner.invoke(app, ["tune", str(spec), "--out", str(tmp_path / "run"), "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    rows = list(csv.DictReader(io.StringIO((tmp_path / "run" / "history.csv").read_text())))
    assert GaSpec(termination={"generations": 5}, polish={"fraction": 0.2}).ga_generations() == 3
    assert summary["generations"] == 3 and summary["polish_steps"] == len(rows) - 4 >= 1
    assert summary["evaluations"] == int(rows[-1]["evaluations"]) == 105
    r = runner.invoke(app, ["tune", str(spec), "--out", str(tmp_path / "run2")])
    assert r.exit_code == 0, r.output
    table = {line.split("│")[1].strip(): line.split("│")[2].strip() for line in r.stdout.splitlines()
             if line.count("│") >= 3}
    assert table["generations"] == "3" and table["polish steps"] == str(summary["polish_steps"])
