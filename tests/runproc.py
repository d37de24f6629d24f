"""Real `gfstool tune` subprocesses on the toy case (tests/toycase.py), for the lock, kill and fault tests and
for scripts/kill_campaign.py. ``FAULTS`` are snippets run in the child before the CLI: each SIGKILLs the process
at one exact place inside the N-th checkpoint write (N from the environment variable GFS_KILL_AT)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent

# SIGINT is restored to KeyboardInterrupt: a shell's background job starts with it ignored, which the child inherits
TOY_CLI = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
           "from gfstool.experiment import CASES; CASES['toy'] = 'toycase'; "
           "from gfstool.cli.main import run; sys.argv = ['gfstool'] + sys.argv[1:]; run()")

_COUNT = ("import os, signal\n"
          "_n = [0]\n"
          "def _due():\n"
          "    _n[0] += 1\n"
          "    return _n[0] == int(os.environ['GFS_KILL_AT'])\n"
          "def _die():\n"
          "    os.kill(os.getpid(), signal.SIGKILL)\n")

FAULTS = {
    # the new checkpoint's temp file half written (a torn write)
    "torn-temp": _COUNT + (
        "import gfstool.ga.checkpoint as C\n"
        "from gfstool.files import atomic_target\n"
        "_write = C.atomic_write_text\n"
        "def _torn(path, text, make_parents=True):\n"
        "    if not _due():\n"
        "        return _write(path, text, make_parents)\n"
        "    with atomic_target(path, make_parents=make_parents) as tmp:\n"
        "        with open(tmp, 'w') as fh:\n"
        "            fh.write(text[:len(text) // 2]); fh.flush(); os.fsync(fh.fileno())\n"
        "        _die()\n"
        "C.atomic_write_text = _torn\n"),
    # the temp file whole and fsynced, killed just before its rename over checkpoint.json
    "before-rename": _COUNT + (
        "_replace = os.replace\n"
        "def _rep(src, dst, *a, **k):\n"
        "    if os.path.basename(str(dst)) == 'checkpoint.json' and _due():\n"
        "        _die()\n"
        "    return _replace(src, dst, *a, **k)\n"
        "os.replace = _rep\n"),
    # checkpoint.prev.json just updated, the new checkpoint not yet started
    "after-prev-link": _COUNT + (
        "import gfstool.rundir as R\n"
        "_save = R.save_checkpoint\n"
        "def _after_link(path, state):\n"
        "    if _due():\n"
        "        _die()\n"
        "    return _save(path, state)\n"
        "R.save_checkpoint = _after_link\n"),
}


def env(**extra: str) -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = os.pathsep.join([str(HERE), str(REPO), e.get("PYTHONPATH", "")])
    e.update(extra)
    return e


def cli(*args, fault: str | None = None, kill_at: int | None = None, cwd=None, **kw) -> subprocess.Popen:
    """`gfstool ARGS` on the toy case in a new process (its own session, so its workers can be reaped)."""
    code = (FAULTS[fault] if fault else "") + TOY_CLI
    extra = {"GFS_KILL_AT": str(kill_at)} if kill_at is not None else {}
    return subprocess.Popen([sys.executable, "-c", code, *map(str, args)], env=env(**extra), cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, **kw)


def generation(out: Path) -> int:
    """The last generation run.json records (-1 when there is none yet)."""
    try:
        return int(json.loads((Path(out) / "run.json").read_text()).get("generation", -1))
    except (FileNotFoundError, json.JSONDecodeError, ValueError):
        return -1


def wait_for_generation(out: Path, gen: int, proc: subprocess.Popen, timeout: float = 90.0) -> None:
    t0 = time.time()
    while time.time() - t0 < timeout:
        if generation(out) >= gen:
            return
        if proc.poll() is not None:
            raise AssertionError(proc.communicate())
        time.sleep(0.01)
    raise AssertionError(f"timed out waiting for generation {gen} in {out}")


def history_rows(d: Path) -> list[list[str]]:
    """history.csv without its elapsed_s column (the only one a resume may change)."""
    return [line.split(",")[:6] + line.split(",")[7:] for line in (Path(d) / "history.csv").read_text().splitlines()]


def reap(proc: subprocess.Popen) -> None:
    """Kill what is left of ``proc``'s session (orphaned workers of a SIGKILLed tune)."""
    import signal

    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
