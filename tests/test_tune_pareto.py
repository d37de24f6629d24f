"""``gfstool tune`` with several objectives (NSGA-II): the run directory's Pareto front (pareto.csv, one FIS per
member, best.fis the picked member), --pick, resume after SIGKILL giving the identical front, the front figure."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import pymoo  # noqa: E402,F401  (the test extra installs it: missing, the suite fails instead of skipping)

from gfstool.cli.main import app  # noqa: E402
from gfstool.experiment import CASES  # noqa: E402
from gfstool.pareto import dominates, read_front  # noqa: E402

HERE = Path(__file__).resolve().parent
runner = CliRunner()


@pytest.fixture(autouse=True)
def ptoy(monkeypatch):
    monkeypatch.setitem(CASES, "ptoy", "pareto_toycase")
    monkeypatch.syspath_prepend(str(HERE))


def write_spec(tmp_path, extra=""):
    p = tmp_path / "ptoy.yaml"
    p.write_text("case: ptoy\nname: ptoy\n" + extra + "ga:\n  seed: 3\n  termination: {generations: 8}\n")
    return p


def tune(*args):
    return runner.invoke(app, ["tune", *map(str, args)])


def test_run_directory_has_the_front(tmp_path):
    out = tmp_path / "run"
    r = tune(write_spec(tmp_path), "--out", out)
    assert r.exit_code == 0, r.output
    info = json.loads((out / "run.json").read_text())
    assert info["optimizer"] == "nsga2" and info["objectives"] == ["f1", "f2"] and info["pick"] == "knee"
    assert info["evaluations"] == 20 + 8 * 17 and info["status"] == "finished"
    fr = read_front(out / "pareto.csv")
    m = len(fr["members"])
    assert m >= 3 and sorted(p.name for p in (out / "pareto").iterdir()) == [f"member-{i:02d}.fis" for i in range(m)]
    for i in range(m):
        for j in range(m):
            assert not dominates(fr["F"][i], fr["F"][j])
    # best.fis is the picked member: same genes in run.json, same FIS body as its member file
    assert info["best_genes"] == list(fr["X"][fr["picked"]]) and info["best_cost"] == list(fr["F"][fr["picked"]])
    hist = list(csv.DictReader((out / "history.csv").open()))
    assert len(hist) == 9 and int(hist[-1]["front"]) == m and "f1_pick" in hist[0]


def test_pick_weights_and_repick_on_resume(tmp_path):
    out = tmp_path / "run"
    assert tune(write_spec(tmp_path), "--out", out, "--pick", "weights=1,0").exit_code == 0
    fr = read_front(out / "pareto.csv")
    assert fr["F"][fr["picked"], 0] == fr["F"][:, 0].min()
    r = tune("--resume", out, "--pick", "weights=0,1")  # a finished run: the same front, another best.fis
    assert r.exit_code == 0, r.output
    fr2 = read_front(out / "pareto.csv")
    assert (fr2["F"] == fr["F"]).all() and fr2["F"][fr2["picked"], 1] == fr2["F"][:, 1].min()
    assert json.loads((out / "run.json").read_text())["pick"] == "weights=0,1"


def test_force_removes_an_earlier_front(tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert tune(write_spec(tmp_path), "--out", out).exit_code == 0
    monkeypatch.setitem(CASES, "toy", "toycase")
    single = tmp_path / "toy.yaml"
    single.write_text("case: toy\nname: toy\nga:\n  termination: {generations: 2}\n")
    assert tune(single, "--out", out, "--force").exit_code == 0
    assert not (out / "pareto.csv").exists() and not (out / "pareto").exists()


def test_constraint_keeps_the_front_feasible(tmp_path):
    out = tmp_path / "run"
    assert tune(write_spec(tmp_path, "min_peak: 66\n"), "--out", out).exit_code == 0
    fr = read_front(out / "pareto.csv")
    assert (fr["X"][:, 0] >= 66).all() and (fr["V"] == 0).all()


@pytest.mark.parametrize("args, msg", [
    (["--pick", "kne"], "did you mean 'knee'"),
    (["--pick", "weights=1,2,3"], "3 weight(s) for 2 objectives"),
    (["--seeds", "1-2"], "--seeds studies a single cost"),
    (["--set", "ga.optimizer=ga"], "ga.optimizer is 'ga'"),
    (["--set", "ga.polish={}"], "ga.polish does not apply"),
])
def test_bad_options_are_one_line_errors(tmp_path, args, msg):
    r = tune(write_spec(tmp_path), "--out", tmp_path / "run", *args)
    assert r.exit_code != 0 and msg in r.output and "Traceback" not in r.output, r.output


def test_nsga2_without_objectives_and_pick_without_front(tmp_path, monkeypatch):
    monkeypatch.setitem(CASES, "toy", "toycase")
    p = tmp_path / "toy.yaml"
    p.write_text("case: toy\nname: toy\nga:\n  optimizer: nsga2\n")
    r = tune(p, "--out", tmp_path / "a")
    assert r.exit_code != 0 and "nsga2 needs several objectives" in r.output
    p.write_text("case: toy\nname: toy\n")
    r = tune(p, "--out", tmp_path / "b", "--pick", "knee")
    assert r.exit_code != 0 and "--pick chooses a member of a Pareto front" in r.output


PTOY_CLI = ("import sys; from gfstool.experiment import CASES; CASES['ptoy'] = 'pareto_toycase'; "
            "from gfstool.cli.main import run; sys.argv = ['gfstool'] + sys.argv[1:]; run()")


def test_resume_after_sigkill_gives_the_identical_front(tmp_path):
    from runproc import env as _env, wait_for_generation as _wait_for_generation

    spec = tmp_path / "ptoy.yaml"
    spec.write_text("case: ptoy\nname: ptoy\nsleep: 0.05\nga:\n  seed: 3\n  termination: {generations: 15}\n")

    def cli(*args):
        return subprocess.Popen([sys.executable, "-c", PTOY_CLI, *map(str, args)], env=_env(),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    ref = tmp_path / "ref"
    p = cli("tune", spec, "--out", ref)
    assert p.wait(120) == 0, p.communicate()
    out = tmp_path / "killed"
    p = cli("tune", spec, "--out", out)
    _wait_for_generation(out, 4, p)
    p.send_signal(signal.SIGKILL)
    p.wait(10)
    assert json.loads((out / "run.json").read_text())["generation"] < 15
    p = cli("tune", "--resume", out)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert (out / "pareto.csv").read_text() == (ref / "pareto.csv").read_text()
    assert (out / "best.fis").read_text() == (ref / "best.fis").read_text()
    for f in sorted((ref / "pareto").iterdir()):
        assert (out / "pareto" / f.name).read_text() == f.read_text()

    def rows(d):
        return [r[:2] + r[3:] for r in csv.reader((d / "history.csv").open())]  # elapsed_s aside

    assert rows(out) == rows(ref)


def test_plot_draws_the_front_and_marks(tmp_path):
    spec = write_spec(tmp_path)
    out = tmp_path / "run"
    assert tune(spec, "--out", out).exit_code == 0
    other = tmp_path / "other"
    assert tune(spec, "--out", other, "--seed", "9").exit_code == 0
    r = runner.invoke(app, ["plot", str(out), "--mark", str(other), "--format", "png"])
    assert r.exit_code == 0, r.output
    assert (out / "figures" / "pareto_front.png").stat().st_size > 1000
    r = runner.invoke(app, ["plot", str(spec), "--mark", str(other)])
    assert r.exit_code != 0 and "--mark needs a run directory" in r.output


def test_workers_give_the_identical_front(tmp_path):
    spec = write_spec(tmp_path)
    a, b = tmp_path / "serial", tmp_path / "procs"
    assert tune(spec, "--out", a).exit_code == 0
    r = tune(spec, "--out", b, "--workers", "2")
    assert r.exit_code == 0, r.output
    assert (a / "pareto.csv").read_text() == (b / "pareto.csv").read_text()
    assert (a / "best.fis").read_text() == (b / "best.fis").read_text()
