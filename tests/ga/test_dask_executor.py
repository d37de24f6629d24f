"""The dask executor: identical results to the local executors on a LocalCluster of processes, a worker killed in
the middle of a generation loses nothing, clear one-line errors (unreachable scheduler, dask missing)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import distributed  # noqa: E402  (the test extra installs it: missing, the suite fails instead of skipping)

from gfstool.cli.main import app  # noqa: E402
from gfstool.errors import MissingExtraError, SimulationError, SpecError  # noqa: E402
from gfstool.experiment import load_experiment  # noqa: E402
from gfstool.ga.dask_executor import DaskExecutor  # noqa: E402
from gfstool.ga.executor import SerialExecutor, make_executor  # noqa: E402
from gfstool.tune import run_tune  # noqa: E402

TESTS = Path(__file__).resolve().parents[1]  # toycase.py's directory


pytestmark = pytest.mark.usefixtures("toy_case")  # tests/conftest.py: case: toy


@pytest.fixture(scope="module")
def cluster():
    """Two worker processes, one thread each; the workers import tests/toycase.py through PYTHONPATH."""
    env = {"PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                                  env=env, silence_logs=50) as c:
        yield c


@pytest.fixture(scope="module")
def client(cluster):
    with distributed.Client(cluster, set_as_default=False) as c:
        yield c


def _rows_fn(X):
    return np.asarray(X)[:, 0] * 2.0


def _dict_fn(X):
    X = np.asarray(X)
    return {"cost": X.sum(axis=1), "first": X[:, 0].copy()}


def test_map_chunks_equals_serial(cluster):
    X = np.random.default_rng(0).normal(size=(17, 3))
    with DaskExecutor(cluster) as ex:
        assert ex.describe()["threads"] == 2
        np.testing.assert_array_equal(ex.map_chunks(_rows_fn, X), SerialExecutor().map_chunks(_rows_fn, X))
        got, ref = ex.map_chunks(_dict_fn, X), SerialExecutor().map_chunks(_dict_fn, X)
        assert list(got) == list(ref) and all(np.array_equal(got[k], ref[k]) for k in ref)
        assert ex.map_chunks(_rows_fn, X[:0]).shape == (0,)
        d = ex.describe()
        assert d["kind"] == "dask" and d["workers"] == 2 and d["scheduler"] == cluster.scheduler_address
    with DaskExecutor(cluster.scheduler_address, chunks=5) as ex:  # by address; more chunks than workers
        np.testing.assert_array_equal(ex.map_chunks(_rows_fn, X), SerialExecutor().map_chunks(_rows_fn, X))


def test_workers_with_another_gfstool_version_are_refused(cluster, monkeypatch):
    import gfstool

    monkeypatch.setattr(gfstool, "__version__", "0.0.0-client")
    with DaskExecutor(cluster) as ex:
        with pytest.raises(SimulationError, match=r"runs gfstool \S+, this client 0.0.0-client"):
            ex.map_chunks(_rows_fn, np.ones((4, 2)))


def _raise_once(X):  # fails on the first try on each worker process, succeeds on the retry
    import builtins

    if not getattr(builtins, "_gfs_failed_once", False):
        builtins._gfs_failed_once = True
        raise RuntimeError("transient")
    return np.asarray(X)[:, 0]


def test_chunk_errors_are_retried_then_raised(cluster):
    X = np.ones((4, 2))
    with DaskExecutor(cluster, retries=2) as ex:
        np.testing.assert_array_equal(ex.map_chunks(_raise_once, X), np.ones(4))
    with DaskExecutor(cluster, retries=0) as ex:
        with pytest.raises(SimulationError, match="expected"):
            ex.map_chunks(lambda X: np.zeros(len(X) + 1), X)  # a bad result shape is our one-line error


def _spec(tmp_path: Path, sleep: float = 0.0, generations: int = 12) -> Path:
    p = tmp_path / "toy.yaml"
    p.write_text(f"case: toy\nname: toy\nsleep: {sleep}\nga:\n  seed: 7\n"
                 f"  termination: {{generations: {generations}}}\n")
    return p


def _rows(d: Path) -> list[list[str]]:
    return [line.split(",")[:6] for line in (d / "history.csv").read_text().splitlines()]


def test_dask_tune_identical_to_local_run(cluster, tmp_path):
    spec = _spec(tmp_path)
    local = run_tune(load_experiment(str(spec)), str(tmp_path / "local"))
    dask = run_tune(load_experiment(str(spec)), str(tmp_path / "dask"), executor="dask",
                    scheduler=cluster.scheduler_address)
    assert (tmp_path / "dask/best.fis").read_text() == (tmp_path / "local/best.fis").read_text()
    assert _rows(tmp_path / "dask") == _rows(tmp_path / "local") and len(_rows(tmp_path / "dask")) == 14
    assert dask.best_cost == local.best_cost
    info = json.loads((tmp_path / "dask/run.json").read_text())
    assert info["executor"]["kind"] == "dask" and info["executor"]["workers"] == 2
    assert info["executor"]["scheduler"] == cluster.scheduler_address
    s = dask.summary()
    assert s["executor"] == "dask" and s["workers"] == 2
    assert local.summary()["executor"] == "local" and local.summary()["workers"] == 1


def test_worker_killed_mid_generation_loses_nothing(cluster, client, tmp_path):
    spec = _spec(tmp_path, sleep=0.3, generations=4)
    ref = run_tune(load_experiment(str(spec)), str(tmp_path / "local"))
    pids = client.run(os.getpid)
    victim, victim_pid = sorted(pids.items())[0]
    killed = {}

    def kill_when_busy():
        t0 = time.time()
        while time.time() - t0 < 5:  # wait until the victim is running one of this generation's chunks
            if client.processing(workers=[victim]).get(victim):
                time.sleep(0.05)
                os.kill(victim_pid, signal.SIGKILL)
                killed["generation"] = gen
                return
            time.sleep(0.01)

    threads = []

    def on_generation(ga):
        nonlocal gen
        if ga.generation == 2 and not threads:  # kill during the evaluation of generation 2
            gen = ga.generation
            threads.append(threading.Thread(target=kill_when_busy))
            threads[0].start()

    gen = -1
    out = tmp_path / "dask"
    res = run_tune(load_experiment(str(spec)), str(out), executor="dask", scheduler=cluster.scheduler_address,
                   on_generation=on_generation)
    threads[0].join()
    assert killed.get("generation") == 2, "the victim never got a chunk"
    assert res.status == "finished" and res.best_cost == ref.best_cost
    assert (out / "best.fis").read_text() == (tmp_path / "local/best.fis").read_text()
    assert _rows(out) == _rows(tmp_path / "local")
    client.wait_for_workers(2, timeout=30)  # the nanny restarts the killed worker
    assert victim_pid not in client.run(os.getpid).values()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# the toy CLI of tests/runproc.py: it restores SIGINT, which a suite started as a shell's background job
# (nohup, `&`) passes on ignored, so the Ctrl-C test below failed there (exit 0 after all 50 generations)
from runproc import TOY_CLI  # noqa: E402


def _cli(*args, timeout=120, **env):
    e = dict(os.environ, **env)
    e["PYTHONPATH"] = os.pathsep.join([str(TESTS), e.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, "-c", TOY_CLI, *map(str, args)], env=e, capture_output=True,
                          text=True, timeout=timeout)


def test_unreachable_scheduler_is_a_one_line_error(tmp_path):
    spec = _spec(tmp_path, generations=2)
    addr = f"tcp://127.0.0.1:{_free_port()}"
    old = tmp_path / "old"
    run_tune(load_experiment(str(spec)), str(old))
    before = (old / "best.fis").read_text()
    t0 = time.time()
    r = _cli("tune", spec, "--out", old, "--force", "--executor", "dask", "--scheduler", addr,
             DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="1s")
    assert time.time() - t0 < 30
    assert r.returncode == 1, r.stderr
    assert f"cannot reach the dask scheduler at {addr}" in r.stderr and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1, r.stderr
    assert (old / "best.fis").read_text() == before, "--force must not delete the old run before connecting"
    with pytest.raises(SpecError, match="invalid dask scheduler address 'http://h:1'.*expected tcp://HOST:PORT"):
        DaskExecutor("http://h:1")
    with pytest.raises(SpecError, match="missing port"):
        make_executor("dask", None, "nohost")


def test_ctrl_c_on_the_dask_executor_saves_and_is_quiet(cluster, tmp_path):
    spec = _spec(tmp_path, sleep=0.2, generations=50)
    out = tmp_path / "run"
    e = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    p = subprocess.Popen([sys.executable, "-c", TOY_CLI, "tune", str(spec), "--out", str(out), "--scheduler",
                          cluster.scheduler_address], env=e, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while time.time() - t0 < 60:  # wait for a whole generation, then interrupt the next one
        try:
            if json.loads((out / "run.json").read_text()).get("generation", 0) >= 1:
                break
        except (FileNotFoundError, json.JSONDecodeError):
            pass
        assert p.poll() is None, p.communicate()
        time.sleep(0.02)
    time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    _, stderr = p.communicate(timeout=30)
    assert p.returncode == 130, stderr
    assert "Traceback" not in stderr and "never retrieved" not in stderr, stderr
    assert f"gfstool tune --resume {out}" in stderr
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"


def test_cli_dask_local_matches_local(tmp_path):
    spec = _spec(tmp_path, generations=5)
    run_tune(load_experiment(str(spec)), str(tmp_path / "local"))
    r = _cli("tune", spec, "--out", tmp_path / "dl", "--executor", "dask-local", "--workers", 2, "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["executor"] == "dask-local" and summary["workers"] == 2
    assert (tmp_path / "dl/best.fis").read_text() == (tmp_path / "local/best.fis").read_text()
    assert _rows(tmp_path / "dl") == _rows(tmp_path / "local")


def test_executor_choice_errors(tmp_path):
    with pytest.raises(SpecError, match="needs a scheduler address"):
        make_executor("dask")
    with pytest.raises(SpecError, match="only used by the dask executor"):
        make_executor("process", 2, "tcp://x:8786")
    with pytest.raises(SpecError, match="give no --workers"):
        make_executor("dask", 3, "tcp://x:8786")
    with pytest.raises(SpecError, match="expected one of local, process, dask, dask-local"):
        make_executor("threads")
    with pytest.raises(SpecError, match="--executor process"):
        make_executor("local", 4)
    assert make_executor("process", 2).describe() == {"kind": "process", "workers": 2}
    assert make_executor(None, 1).describe() == {"kind": "local", "workers": 1}
    spec = _spec(tmp_path, generations=1)
    r = CliRunner().invoke(app, ["tune", str(spec), "--out", str(tmp_path / "r"), "--executor", "dask"])
    assert r.exit_code == 2 and "--scheduler tcp://HOST:8786" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "r").exists() or not any((tmp_path / "r").iterdir())
    r = CliRunner().invoke(app, ["tune", str(spec), "--out", str(tmp_path / "r"), "--executor", "nope"])
    assert r.exit_code == 2 and "expected one of" in r.output


def test_dask_not_installed_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(MissingExtraError, match=r"pip install 'gfstool\[dask\]'"):
        make_executor("dask", None, "tcp://127.0.0.1:8786")
    with pytest.raises(MissingExtraError, match=r"pip install 'gfstool\[dask\]'"):
        make_executor("dask-local", 2)
