"""``ga.optimizer`` through the tune runner: the run directory, a resume after SIGKILL equal to the
uninterrupted run, and the one-line error of a misspelled optimizer (the toy case of tests/toycase.py)."""

from __future__ import annotations

import json
import signal

import pytest
from typer.testing import CliRunner

import runproc
from gfstool.cli.main import app

runner = CliRunner()
NEW = ("shade", "cmaes", "pso")


pytestmark = pytest.mark.usefixtures("toy_case")  # tests/conftest.py: case: toy


def write_spec(tmp_path, name, extra="", generations=15):
    p = tmp_path / f"toy-{name}.yaml"
    p.write_text(f"case: toy\nname: toy\n{extra}ga:\n  seed: 3\n  optimizer: {name}\n"
                 f"  termination: {{generations: {generations}}}\n  constraints: feasibility\n")
    return p


def rows(d):
    return [line.split(",")[:6] + line.split(",")[7:] for line in (d / "history.csv").read_text().splitlines()]


@pytest.mark.parametrize("name", NEW)
def test_tune_writes_the_run_directory(name, tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["tune", str(write_spec(tmp_path, name, "limit: 69.5\n")), "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads((out / "run.json").read_text())
    assert info["optimizer"] == name and info["status"] == "finished"
    assert info["evaluations"] == 20 + 15 * 17  # the thesis GA's budget, whatever the optimizer
    assert info["best_violation"] == 0.0 and info["best_genes"][0] <= 69.5
    hist = (out / "history.csv").read_text().splitlines()
    assert hist[0].split(",")[-3:] == ["feasible", "min_violation", "best_violation"]
    assert int(hist[-1].split(",")[5]) == 275
    assert json.loads((out / "checkpoint.json").read_text())["state"]["optimizer"] == name


def test_misspelled_optimizer_is_one_line(tmp_path):
    r = runner.invoke(app, ["tune", str(write_spec(tmp_path, "shade")), "--out", str(tmp_path / "o"),
                            "--set", "ga.optimizer=cmaess"])
    assert r.exit_code != 0
    assert "ga.optimizer" in r.output and "did you mean 'cmaes'" in r.output and "Traceback" not in r.output


@pytest.mark.parametrize("name", NEW)
def test_resume_after_sigkill_matches_uninterrupted_run(name, tmp_path):
    spec = write_spec(tmp_path, name, "sleep: 0.03\nlimit: 69.5\n", generations=8)
    ref = tmp_path / "ref"
    r = runner.invoke(app, ["tune", str(spec), "--out", str(ref)])  # in this process: the same numbers
    assert r.exit_code == 0, r.output
    info = _kill_resume_and_compare(spec, tmp_path / "killed", ref, at_generation=4)
    assert info["evaluations"] < 20 + 8 * 17


def _kill_resume_and_compare(spec, out, ref, at_generation: int) -> dict:
    """Tune ``spec`` into ``out``, SIGKILL it once run.json records ``at_generation``, resume it, and check
    that the finished run equals the uninterrupted ``ref`` (best.fis, history rows, best genes); returns the
    killed run's run.json."""
    p = runproc.cli("tune", spec, "--out", out)
    runproc.wait_for_generation(out, at_generation, p)
    p.send_signal(signal.SIGKILL)
    p.wait(10)
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "running"
    p = runproc.cli("tune", "--resume", out)
    _, stderr = p.communicate(timeout=180)
    assert p.returncode == 0, stderr
    assert (out / "best.fis").read_text() == (ref / "best.fis").read_text()
    assert rows(out) == rows(ref)
    done = json.loads((out / "run.json").read_text())
    assert done["status"] == "finished"
    assert done["best_genes"] == json.loads((ref / "run.json").read_text())["best_genes"]
    return info


@pytest.mark.parametrize("name", ["ga", "cmaes"])
def test_valley_polish_resumes_after_sigkill_like_the_uninterrupted_run(name, tmp_path):
    """Killed inside the valley polish (one evaluation per generation from generation 5 on): the resumed
    run's history, best genes and best.fis equal the uninterrupted run's."""
    spec = tmp_path / f"toy-valley-{name}.yaml"
    spec.write_text(f"case: toy\nname: toy\nsleep: 0.03\nlimit: 69.5\nga:\n  seed: 3\n  optimizer: {name}\n"
                    "  termination: {generations: 8}\n  constraints: feasibility\n"
                    "  polish: {method: valley, fraction: 0.5}\n")
    ref = tmp_path / "ref"
    r = runner.invoke(app, ["tune", str(spec), "--out", str(ref)])
    assert r.exit_code == 0, r.output
    ref_info = json.loads((ref / "run.json").read_text())
    assert ref_info["polish_start"] is not None and ref_info["generation"] > ref_info["polish_start"] + 8
    info = _kill_resume_and_compare(spec, tmp_path / "killed", ref, at_generation=ref_info["polish_start"] + 4)
    assert info["generation"] < ref_info["generation"]
