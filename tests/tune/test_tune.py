"""The tune runner: run directories, determinism, resume after SIGKILL, Ctrl-C, --force, --set, --json."""

from __future__ import annotations

import json
import signal

import pytest
from typer.testing import CliRunner

import runproc
from gfstool.cli.main import app

runner = CliRunner()


pytestmark = pytest.mark.usefixtures("toy_case")  # tests/conftest.py: case: toy


@pytest.fixture
def spec(tmp_path):
    p = tmp_path / "toy.yaml"
    p.write_text("case: toy\nname: toy\nga:\n  seed: 7\n  termination: {generations: 12}\n")
    return p


def tune(*args):
    return runner.invoke(app, ["tune", *map(str, args)])


def test_run_directory_contents(spec, tmp_path):
    out = tmp_path / "run"
    r = tune(spec, "--out", out, "--json")
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    assert {"best_cost", "generations", "evaluations", "wall_s", "out"} <= set(summary)
    assert summary["generations"] == 12 and summary["out"] == str(out)
    info = json.loads((out / "run.json").read_text())
    assert info["seed"] == 7 and info["status"] == "finished" and len(info["spec_hash"]) == 64
    assert info["best_cost"] == summary["best_cost"] and "peak" in info["best_metrics"]
    hist = (out / "history.csv").read_text().splitlines()
    assert hist[0].split(",")[:7] == ["generation", "best", "mean", "median", "worst", "evaluations", "elapsed_s"]
    assert len(hist) == 1 + 13
    bests = [float(line.split(",")[1]) for line in hist[1:]]
    assert all(b2 <= b1 for b1, b2 in zip(bests, bests[1:])), "best cost never increases"
    fis = (out / "best.fis").read_text()
    assert fis.startswith("# gfstool-fis: 1") and "| (0, 0, 0.25)" in fis
    assert (out / "checkpoint.json").exists()


def test_failures_are_counted_by_reason_and_never_best(tmp_path):
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nfail_above: 68\nnan_below: 58\nga:\n  seed: 4\n"
                    "  termination: {generations: 6}\n")
    out = tmp_path / "run"
    r = tune(spec, "--out", out)
    assert r.exit_code == 0, r.output
    info = json.loads((out / "run.json").read_text())
    per_gen = info["failures"]["per_generation"]
    hist = (out / "history.csv").read_text().splitlines()
    failed = [int(line.split(",")[-1]) for line in hist[1:]]
    assert [sum(g.values()) for g in per_gen] == failed and sum(failed) > 0
    total = info["failures"]["total"]
    assert set(total) == {"peak past limit", "non-finite cost"} and sum(total.values()) == sum(failed)
    assert 58 <= info["best_metrics"]["peak"] <= 68 and "failure.peak past limit" not in info["best_metrics"]
    shown = ", ".join(f"{k} {v}" for k, v in total.items())
    assert f"failed evaluations" in r.stdout and f"{sum(failed)} ({shown})" in " ".join(r.stdout.split())


def test_same_seed_same_best_and_history(spec, tmp_path):
    for name in ("a", "b"):
        assert tune(spec, "--out", tmp_path / name).exit_code == 0

    def strip_elapsed(p):
        return [line.split(",")[:6] for line in p.read_text().splitlines()]

    assert (tmp_path / "a/best.fis").read_text() == (tmp_path / "b/best.fis").read_text()
    assert strip_elapsed(tmp_path / "a/history.csv") == strip_elapsed(tmp_path / "b/history.csv")
    assert tune(spec, "--out", tmp_path / "c", "--seed", 8).exit_code == 0
    assert strip_elapsed(tmp_path / "c/history.csv") != strip_elapsed(tmp_path / "a/history.csv")


def test_existing_run_dir_needs_force(spec, tmp_path):
    out = tmp_path / "run"
    assert tune(spec, "--out", out).exit_code == 0
    r = tune(spec, "--out", out)
    assert r.exit_code != 0 and "--force" in r.output and "Traceback" not in r.output
    assert tune(spec, "--out", out, "--force").exit_code == 0


def test_set_and_overrides_are_recorded(spec, tmp_path):
    out = tmp_path / "run"
    r = tune(spec, "--out", out, "--set", "ga.termination.generations=3", "--population", 10)
    assert r.exit_code == 0, r.output
    info = json.loads((out / "run.json").read_text())
    assert "ga.termination.generations=3" in info["overrides"] and "ga.population=10" in info["overrides"]
    assert info["generation"] == 3


def test_bad_set_is_one_line_error(spec, tmp_path):
    r = tune(spec, "--out", tmp_path / "r", "--set", "ga.population")
    assert r.exit_code == 2 and "expected PATH=VALUE" in r.output and "Traceback" not in r.output
    r = tune(spec, "--out", tmp_path / "r2", "--set", "ga.selection.k=zero")
    assert r.exit_code == 2 and "ga.selection" in r.output


def test_resume_after_sigkill_matches_uninterrupted_run(tmp_path):
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nsleep: 0.05\nfail_above: 69\nga:\n  seed: 3\n"
                    "  termination: {generations: 15}\n")
    ref = tmp_path / "ref"
    p = runproc.cli("tune", spec, "--out", ref)
    assert p.wait(120) == 0, p.communicate()
    out = tmp_path / "killed"
    p = runproc.cli("tune", spec, "--out", out)
    runproc.wait_for_generation(out, 4, p)
    p.send_signal(signal.SIGKILL)
    p.wait(10)
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "running" and info["generation"] < 15
    p = runproc.cli("tune", "--resume", out)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 0, stderr
    assert (out / "best.fis").read_text() == (ref / "best.fis").read_text()

    def rows(d):
        return [line.split(",")[:6] for line in (d / "history.csv").read_text().splitlines()]

    assert rows(out) == rows(ref)
    info, ref_info = (json.loads((d / "run.json").read_text()) for d in (out, ref))
    assert info["status"] == "finished"
    assert info["failures"] == ref_info["failures"] and info["failures"]["total"]  # counts survive the kill


def test_ctrl_c_saves_and_says_how_to_resume(tmp_path):
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nsleep: 0.05\nga:\n  seed: 3\n  termination: {generations: 200}\n")
    out = tmp_path / "run"
    p = runproc.cli("tune", spec, "--out", out)
    runproc.wait_for_generation(out, 2, p)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=30)
    assert p.returncode == 130
    assert f"gfstool tune --resume {out}" in stderr and "Traceback" not in stderr
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    p = runproc.cli("tune", "--resume", out, "--json")
    stdout, stderr = p.communicate(timeout=200)
    assert p.returncode == 0, stderr
    assert json.loads(stdout)["generations"] == 200


def test_resume_of_a_non_run_dir_is_a_clear_error(tmp_path):
    r = tune("--resume", tmp_path)
    assert r.exit_code != 0 and "not a run directory" in r.output


def test_workers_give_identical_results(spec, tmp_path):
    assert tune(spec, "--out", tmp_path / "w1").exit_code == 0
    p = runproc.cli("tune", spec, "--out", tmp_path / "w2", "--workers", 2)
    assert p.wait(120) == 0, p.communicate()
    assert (tmp_path / "w1/best.fis").read_text() == (tmp_path / "w2/best.fis").read_text()


def test_best_fis_written_from_the_cache_is_a_full_rendering(spec, tmp_path):
    """best.fis of a best kept from the generation before reuses its text (the header's generation line
    replaced): after every generation the file is what a full rendering of the best writes."""
    from gfstool.experiment import load_experiment
    from gfstool.tune import prepare_tune

    t = prepare_tune(load_experiment(str(spec)), str(tmp_path / "run"))
    seen = []

    def check(ga):
        text = t.rd.best_fis.read_text()
        assert text == t._render_best()
        assert f"\n# generation: {ga.generation}\n" in text
        seen.append(t._best_cache is not None and t._best_cache[0][2] == repr(ga.best_cost))

    try:
        t.run(check, after_tune=False)
    finally:
        t.close()
    assert len(seen) == 13 and all(seen)
    bests = [h.best for h in t.ga.history]
    assert any(b1 == b2 for b1, b2 in zip(bests, bests[1:])), "no generation kept its best: the cache untested"
