"""The run directory (gfstool.rundir): the JSON rule for non-finite numbers, the resolved spec copy that travels
with the directory, file modes under the umask, the lock (real processes), executor settings kept for a resume,
the default directory name, and validation before the progress bar."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import stat
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import runproc
from gfstool.cli.main import app
from gfstool.experiment import load_experiment
from gfstool.files import atomic_write_text
from gfstool.rundir import JsonTextCache, RunDir, fresh_dir, json_text, jsonable, spec_of_fis
from gfstool.tune import executor_settings, prepare_tune, resume_command

runner = CliRunner()


pytestmark = pytest.mark.usefixtures("toy_case")  # tests/conftest.py: case: toy


@pytest.fixture
def spec(tmp_path):
    p = tmp_path / "toy.yaml"
    p.write_text("case: toy\nname: toy\nga:\n  seed: 7\n  termination: {generations: 6}\n")
    return p


def invoke(*args):
    return runner.invoke(app, [*map(str, args)])


def _strict(text: str):
    def refuse(name):
        raise AssertionError(f"non-strict JSON literal {name}")

    return json.loads(text, parse_constant=refuse)


# ------------------------------------------------------------------------------------------ the JSON rule

def test_nonfinite_rule_null_with_a_sibling_saying_which():
    doc = {"a": math.inf, "b": -np.inf, "c": np.float32("nan"), "d": 1.5, "n": np.int64(3), "t": True,
           "arr": np.array([1.0, np.inf]), "nested": [{"x": math.nan}], "keep": {"y": math.inf, "y_nonfinite": "z"}}
    back = _strict(json_text(doc))
    assert back["a"] is None and back["a_nonfinite"] == "inf"
    assert back["b"] is None and back["b_nonfinite"] == "-inf"
    assert back["c"] is None and back["c_nonfinite"] == "nan"
    assert back["d"] == 1.5 and "d_nonfinite" not in back and back["n"] == 3 and back["t"] is True
    assert back["arr"] == [1.0, None] and "arr_nonfinite" not in back  # in an array: null alone
    assert back["nested"] == [{"x": None, "x_nonfinite": "nan"}]
    assert back["keep"] == {"y": None, "y_nonfinite": "z"}  # a key of the document itself is never replaced
    assert jsonable((1, np.float64(2.0))) == [1, 2.0]


_SCALARS = (st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=True, allow_infinity=True)
            | st.text(max_size=4) | st.sampled_from([np.float64(1.5), np.int64(2), np.float64("inf")]))
_VALUES = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=3)
                       | st.dictionaries(st.text(max_size=3), inner, max_size=3), max_leaves=12)


@settings(max_examples=200, deadline=None)
@given(docs=st.lists(st.dictionaries(st.sampled_from(["spec", "a", "b", "a_nonfinite"]), _VALUES, min_size=1),
                     min_size=1, max_size=4), edits=st.lists(_SCALARS, min_size=4, max_size=4))
@example(docs=[{"spec": {"x": [1, 2.5]}}], edits=[True, 1.0, np.float64(1.0), None])
def test_json_text_cache_gives_the_bytes_of_json_text(docs, edits):
    """Documents rewritten with shared objects that change in place between writes (1 -> True -> 1.0 included):
    the cached text is always json_text's."""
    cache, shared = JsonTextCache(), {"x": [1, 2.5]}
    for doc, edit in zip(docs, edits):
        doc = {**doc, "spec": shared}
        assert cache.text(doc) == json_text(doc)
        assert cache.text(doc) == json_text(doc)  # a hit
        shared["x"][0] = edit


def test_every_json_writer_is_strict_and_follows_the_rule(spec, tmp_path, monkeypatch):
    """run.json of a run whose every individual failed (cost inf), tune --json, simulate --json, eval --json."""
    out = tmp_path / "allfail"
    tune = prepare_tune(load_experiment(str(spec)), str(out))
    try:
        tune.problem.evaluate = lambda X: {"cost": np.full(len(X), np.inf), "peak": np.full(len(X), np.nan)}
        res = tune.run()
    finally:
        tune.close()
    info = _strict((out / "run.json").read_text())
    assert info["best_cost"] is None and info["best_cost_nonfinite"] == "inf"
    assert "Infinity" not in (out / "run.json").read_text()
    assert _strict(json_text(res.summary()))["best_cost_nonfinite"] == "inf"
    r = invoke("tune", spec, "-o", tmp_path / "ok", "--json")
    assert r.exit_code == 0, r.output
    _strict(r.stdout)
    r = invoke("simulate", "--fis", tmp_path / "ok" / "best.fis", "--json")
    assert r.exit_code == 0, r.output
    assert _strict(r.stdout)["peak"] > 60
    fan = runproc.REPO / "specs" / "fan.yaml"
    r = invoke("eval", fan, "20", "--json")
    assert r.exit_code == 0, r.output
    assert len(_strict(r.stdout)["rows"]) == 1


# ------------------------------------------------------------------------------------------ layout, spec copy

def test_layout_names_and_fresh_dir(tmp_path):
    rd = RunDir(tmp_path / "r")
    assert [p.name for p in (rd.run_json, rd.spec, rd.history, rd.best_fis, rd.checkpoint, rd.checkpoint_prev,
                             rd.figures, rd.lock.path)] == ["run.json", "spec.yaml", "history.csv", "best.fis",
                                                            "checkpoint.json", "checkpoint.prev.json", "figures",
                                                            ".lock"]
    assert fresh_dir(tmp_path / "r") == (str(tmp_path / "r"), None)
    (tmp_path / "r").mkdir()
    (tmp_path / "r-2").mkdir()
    assert fresh_dir(tmp_path / "r") == (str(tmp_path / "r-3"), str(tmp_path / "r"))


def test_spec_copy_travels_with_the_directory(spec, tmp_path, monkeypatch):
    out = tmp_path / "work" / "run"
    r = invoke("tune", spec, "-o", out, "--set", "ga.population=12", "--seed", 9)
    assert r.exit_code == 0, r.output
    info = json.loads((out / "run.json").read_text())
    copy = load_experiment(str(out / "spec.yaml"))
    assert copy.data == info["spec"] and copy.spec_hash == info["spec_hash"]
    assert copy.data["ga"]["population"] == 12 and copy.data["ga"]["seed"] == 9
    assert RunDir(out).experiment().lines.source == str(out / "spec.yaml")  # errors name the copy's lines
    expected = invoke("simulate", "--fis", out / "best.fis", "--json").stdout
    # the original spec is gone, the directory moved, and simulate runs from another working directory
    spec.unlink()
    moved = tmp_path / "elsewhere" / "moved"
    moved.parent.mkdir()
    shutil.move(str(out), moved)
    other = tmp_path / "cwd"
    other.mkdir()
    monkeypatch.chdir(other)
    assert spec_of_fis("../elsewhere/moved/best.fis") == str(moved / "spec.yaml")
    r = invoke("simulate", "--fis", "../elsewhere/moved/best.fis", "--json")
    assert r.exit_code == 0, r.output
    assert r.stdout == expected
    # plot and resume rebuild the same experiment from the moved directory
    exp = RunDir(moved).experiment()
    assert exp.data == info["spec"] and exp.path == str(spec) and exp.overrides == info["overrides"]
    best = (moved / "best.fis").read_text()
    r = invoke("tune", "--resume", "../elsewhere/moved", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["generations"] == 6 and (moved / "best.fis").read_text() == best


def test_fis_outside_a_run_dir_with_a_missing_spec_is_one_line(spec, tmp_path):
    out = tmp_path / "run"
    assert invoke("tune", spec, "-o", out).exit_code == 0
    lone = tmp_path / "lone.fis"
    shutil.copy(out / "best.fis", lone)
    spec.unlink()
    r = invoke("simulate", "--fis", lone)
    assert r.exit_code == 2 and "names the spec" in r.output and "gfstool simulate SPEC --fis" in r.output
    assert len(r.output.strip().splitlines()) == 1


# ------------------------------------------------------------------------------------------ file modes

@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_written_files_get_the_umask_mode(spec, tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        out = tmp_path / "run"
        assert invoke("tune", spec, "-o", out).exit_code == 0
        exported = tmp_path / "best.fll"
        r = invoke("export", out / "best.fis", "--format", "fll", "-o", exported)
        assert r.exit_code == 0, r.output
        atomic_write_text(tmp_path / "plain.txt", "x\n")
        atomic_write_text(tmp_path / "plain.txt", "y\n")  # replacing keeps the umask mode too
    finally:
        os.umask(old)
    files = [p for p in out.iterdir()] + [exported, tmp_path / "plain.txt"]
    assert len(files) >= 9
    assert {p.name: oct(stat.S_IMODE(p.stat().st_mode)) for p in files} == {p.name: oct(mode) for p in files}
    assert stat.S_IMODE(out.stat().st_mode) == (0o777 & ~mask)


# ------------------------------------------------------------------------------------------ lock

def test_second_tune_on_a_locked_directory_stops_at_once_naming_the_pid(tmp_path):
    spec = tmp_path / "toy.yaml"
    pause = tmp_path / "pause"  # the holder waits in its 4th generation until the file goes: no race with the load
    pause.write_text("")
    spec.write_text(f"case: toy\nname: toy\npause_file: {pause}\nga:\n  seed: 3\n  termination: {{generations: 60}}\n")
    out = tmp_path / "run"
    holder = runproc.cli("tune", spec, "--out", out)
    try:
        runproc.wait_for_generation(out, 2, holder)
        before = (out / "spec.yaml").read_bytes()
        for args in (("tune", "--resume", out), ("tune", spec, "--out", out, "--force"), ("tune", spec, "-o", out)):
            t0 = time.time()
            p = runproc.cli(*args)
            stdout, stderr = p.communicate(timeout=60)
            assert p.returncode == 1, (args, stderr)
            assert stderr.strip() == (f"error: {out}: in use by another gfstool tune (pid {holder.pid}); wait for it "
                                      "to finish or stop it, then resume"), args
            assert time.time() - t0 < 30
        assert holder.poll() is None and (out / "spec.yaml").read_bytes() == before  # --force cleared nothing
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(10)
        pause.unlink()
    assert (out / ".lock").read_text().strip() == str(holder.pid)  # the stale lock file stays ...
    p = runproc.cli("tune", "--resume", out, "--json")  # ... and blocks nothing
    stdout, stderr = p.communicate(timeout=300)
    assert p.returncode == 0, stderr
    assert json.loads(stdout)["generations"] == 60


# ------------------------------------------------------------------------------------------ executor settings

def test_executor_settings_resolution():
    proc2 = {"executor": "process", "workers": 2, "scheduler": None}
    assert executor_settings(proc2, None, None, None) == proc2
    assert executor_settings(proc2, None, 3, None) == {"executor": "process", "workers": 3, "scheduler": None}
    assert executor_settings(proc2, "local", None, None) == {"executor": "local", "workers": None, "scheduler": None}
    assert executor_settings(None, None, None, None) == {"executor": None, "workers": None, "scheduler": None}
    dask = {"executor": "dask", "workers": None, "scheduler": "tcp://h:8786"}
    assert executor_settings(dask, None, None, None) == dask
    assert executor_settings(dask, None, None, "tcp://g:1") == {"executor": "dask", "workers": None,
                                                                "scheduler": "tcp://g:1"}
    assert resume_command("runs/x", proc2) == "gfstool tune --resume runs/x --executor process --workers 2"
    assert resume_command("runs/x", {"executor": "local"}) == "gfstool tune --resume runs/x"
    assert resume_command("r", dask) == "gfstool tune --resume r --executor dask --scheduler tcp://h:8786"


def test_ctrl_c_keeps_the_executor_settings_and_resume_uses_them(tmp_path):
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nsleep: 0.05\nga:\n  seed: 3\n  termination: {generations: 40}\n")
    out = tmp_path / "run"
    p = runproc.cli("tune", spec, "--out", out, "--workers", 2)
    runproc.wait_for_generation(out, 2, p)
    os.kill(p.pid, signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    runproc.reap(p)
    assert p.returncode == 130, stderr
    assert f"continue with: gfstool tune --resume {out} --executor process --workers 2" in stderr
    info = json.loads((out / "run.json").read_text())
    assert info["executor_settings"] == {"executor": "process", "workers": 2, "scheduler": None}
    p = runproc.cli("tune", "--resume", out, "--json")
    stdout, stderr = p.communicate(timeout=300)
    assert p.returncode == 0, stderr
    summary = json.loads(stdout)
    assert summary["executor"] == "process" and summary["workers"] == 2 and summary["generations"] == 40


def test_resume_with_an_executor_given_overrides_the_recorded_one(spec, tmp_path):
    out = tmp_path / "run"
    p = runproc.cli("tune", spec, "--out", out, "--workers", 2)
    assert p.wait(120) == 0, p.communicate()
    r = invoke("tune", "--resume", out, "--executor", "local", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["executor"] == "local"
    assert json.loads((out / "run.json").read_text())["executor_settings"]["executor"] == "local"


# ------------------------------------------------------------------------------------------ tune's first words

def test_existing_default_directory_is_said(spec, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert invoke("tune", spec).exit_code == 0
    r = invoke("tune", spec)
    assert r.exit_code == 0, r.output
    assert f"{Path('runs/toy-seed7')} exists: this run goes to {Path('runs/toy-seed7-2')}" in r.output
    assert (tmp_path / "runs" / "toy-seed7-2" / "best.fis").exists()


def test_spec_is_validated_before_the_progress_bar(spec, tmp_path, monkeypatch):
    import gfstool.cli.tune_cmd as tc

    drawn = []
    real = tc._progress
    monkeypatch.setattr(tc, "_progress", lambda as_json: drawn.append(1) or real(as_json))
    r = invoke("tune", spec, "-o", tmp_path / "a", "--set", "ga.population=lots")
    assert r.exit_code == 2 and "ga.population" in r.output and drawn == []
    r = invoke("tune", spec, "-o", tmp_path / "b", "--executor", "nope")
    assert r.exit_code == 2 and "unknown executor" in r.output and drawn == []
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()  # no empty directory left behind
    assert invoke("tune", spec, "-o", tmp_path / "c").exit_code == 0 and drawn == [1]


def test_checkpoints_without_the_checksum_wrapper_still_load(tmp_path):
    """Run directories written before the checksum keep resuming; a damaged wrapper is not taken for one."""
    from gfstool.errors import RunDirError
    from gfstool.ga.checkpoint import checkpoint_text, load_checkpoint, to_jsonable

    state = {"format": "x", "a": np.array([1.5, np.inf]), "n": 3}
    old = tmp_path / "old.json"
    old.write_text(json.dumps(to_jsonable(state), allow_nan=False, separators=(",", ":")))
    back = load_checkpoint(old)
    assert back["n"] == 3 and back["a"][1] == np.inf
    new = tmp_path / "new.json"
    new.write_text(checkpoint_text(state).replace('{"checksum"', '{"checksun"', 1))  # still valid JSON
    with pytest.raises(RunDirError, match="checksum wrapper is damaged"):
        load_checkpoint(new)
