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

# counts checkpoint writes (checkpoint_text runs once per write) and arms the fault at the GFS_KILL_AT-th
_ARM = ("import os, signal\n"
        "import gfstool.ga.checkpoint as C\n"
        "_armed = [False]\n"
        "_n = [0]\n"
        "_text = C.checkpoint_text\n"
        "def _counting(state):\n"
        "    _n[0] += 1\n"
        "    _armed[0] = _n[0] == int(os.environ['GFS_KILL_AT'])\n"
        "    return _text(state)\n"
        "C.checkpoint_text = _counting\n"
        "def _die():\n"
        "    os.kill(os.getpid(), signal.SIGKILL)\n"
        "_replace = os.replace\n"
        "_fsync = os.fsync\n")

FAULTS = {
    # the new checkpoint's temp file torn: half of it on disk, then killed
    "torn-temp": _ARM + (
        "def _sync(fd):\n"
        "    if _armed[0] and os.path.basename(os.readlink(f'/proc/self/fd/{fd}')).startswith('.checkpoint.json.'):\n"
        "        os.ftruncate(fd, os.fstat(fd).st_size // 2); _fsync(fd); _die()\n"
        "    return _fsync(fd)\n"
        "os.fsync = _sync\n"),
    # the temp file whole and fsynced, killed before any rename
    "before-renames": _ARM + (
        "def _rep(src, dst, *a, **k):\n"
        "    if _armed[0] and os.path.basename(str(dst)).startswith('checkpoint.'):\n"
        "        _die()\n"
        "    return _replace(src, dst, *a, **k)\n"
        "os.replace = _rep\n"),
    # checkpoint.json already renamed to checkpoint.prev.json, the new one not yet in its place
    "between-renames": _ARM + (
        "def _rep(src, dst, *a, **k):\n"
        "    if _armed[0] and os.path.basename(str(dst)) == 'checkpoint.json':\n"
        "        _die()\n"
        "    return _replace(src, dst, *a, **k)\n"
        "os.replace = _rep\n"),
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
