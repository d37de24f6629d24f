"""The run directory: its layout, ``run.json``, the Experiment rebuilt from it, its lock, its checkpoints, and the
one rule for non-finite numbers in every JSON document gfstool writes.

Layout (names relative to the directory; see ``RunDir``)::

    run.json              seed, the resolved spec and its hash, overrides, version, status, executor settings,
                          best cost and metrics, wall time (rewritten atomically after every generation)
    spec.yaml             the resolved spec the run ran (``--set`` applied): ``gfstool simulate --fis
                          DIR/best.fis`` uses it wherever the directory is moved
    history.csv           generation, best, mean, median, worst, evaluations, elapsed_s, failed
    best.fis              the best FIS so far, thesis notation with a '#' header
    checkpoint.json       the complete GA state after the last whole generation (checksummed, atomic)
    checkpoint.prev.json  the generation before it, resumed from when checkpoint.json is damaged
    checkpoint.bad.json   a damaged checkpoint set aside by a resume (kept for inspection)
    pareto.csv, pareto/   NSGA-II runs: the Pareto front and one FIS per member (``gfstool.pareto``)
    .lock                 the pid of the process holding the directory's exclusive lock
    figures/              ``gfstool plot DIR`` output

Non-finite numbers in JSON: every document is strict JSON (no ``NaN``/``Infinity``). A float that is not finite
is written as ``null``; as the value of a key ``K`` in an object, the object also gets ``K_nonfinite`` with
``"inf"``, ``"-inf"`` or ``"nan"`` (nothing is lost); inside an array it is ``null`` alone (the document says why
elsewhere, e.g. a ``status``). ``jsonable``/``json_text`` apply it; the checkpoint is the one exception (see
``gfstool.ga.checkpoint``).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from gfstool.errors import GfsError, RunDirError, SpecError
from gfstool.experiment import Experiment
from gfstool.files import atomic_write_text

RUN_JSON = "run.json"
SPEC = "spec.yaml"
HISTORY = "history.csv"
BEST_FIS = "best.fis"
CHECKPOINT = "checkpoint.json"
CHECKPOINT_PREV = "checkpoint.prev.json"
CHECKPOINT_BAD = "checkpoint.bad.json"
LOCK = ".lock"
FIGURES = "figures"
#: what ``--force`` removes before a new run (figures and foreign files stay)
RUN_FILES = (RUN_JSON, SPEC, HISTORY, BEST_FIS, CHECKPOINT, CHECKPOINT_PREV, CHECKPOINT_BAD)
NONFINITE_SUFFIX = "_nonfinite"


# ---------------------------------------------------------------------------------------------- JSON rule

def _nonfinite_name(f: float) -> str:
    return "nan" if math.isnan(f) else ("inf" if f > 0 else "-inf")


def _float(v: Any) -> float | None:
    """``v`` as a Python float if it is a float scalar (numpy included), else None."""
    if isinstance(v, (float, np.floating)):
        return float(v)
    if isinstance(v, np.ndarray) and v.ndim == 0 and v.dtype.kind == "f":
        return float(v)
    return None


def jsonable(v: Any) -> Any:
    """Plain JSON data for ``v`` under the non-finite rule (module docstring): numpy scalars and arrays become
    Python numbers and lists, a non-finite float becomes None (plus ``K_nonfinite`` beside it in an object),
    tuples become lists. Other objects are returned unchanged (``json.dumps`` decides)."""
    f = _float(v)
    if f is not None:
        return f if math.isfinite(f) else None
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.ndarray):
        return [jsonable(x) for x in v.tolist()]
    if isinstance(v, dict):
        out: dict[Any, Any] = {}
        for k, x in v.items():
            out[k] = jsonable(x)
            fx = _float(x)
            if fx is not None and not math.isfinite(fx) and f"{k}{NONFINITE_SUFFIX}" not in v:
                out[f"{k}{NONFINITE_SUFFIX}"] = _nonfinite_name(fx)
        return out
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    return v


def json_text(v: Any, indent: int | None = 2) -> str:
    """Strict JSON text of ``v`` under the non-finite rule, ending in a newline (what every writer uses)."""
    return json.dumps(jsonable(v), indent=indent, allow_nan=False, default=_default) + "\n"


_PLAIN_SCALARS = (str, int, float, bool, type(None))


def _plain(v: Any) -> bool:
    """True when ``v`` is built of dicts with str keys, lists and Python scalars only (its ``repr`` then
    determines it, types included)."""
    if type(v) is dict:
        return all(type(k) is str and _plain(x) for k, x in v.items())
    if type(v) is list:
        return all(_plain(x) for x in v)
    return type(v) in _PLAIN_SCALARS


class JsonTextCache:
    """``json_text(info)`` of a document rewritten again and again with mostly the same values (run.json after
    every generation): the text of a top-level container of plain data is kept and reused while the document
    holds the same object with the same ``repr`` (not changed in place since), so that a large part that does
    not change (the resolved spec) is not encoded again. The result is the bytes ``json_text(info)`` gives
    (tests/tune/test_rundir.py)."""

    def __init__(self) -> None:
        self._texts: dict[str, tuple[Any, str, str]] = {}  # key -> (the object, its repr, its text)

    def _value_text(self, key: str, v: Any) -> str:
        hit = self._texts.get(key)
        if hit is not None and hit[0] is v and hit[1] == repr(v):
            return hit[2]
        text = json.dumps(jsonable(v), indent=2, allow_nan=False, default=_default).replace("\n", "\n  ")
        if type(v) in (dict, list) and _plain(v):  # a scalar is encoded faster than it is compared
            self._texts[key] = (v, repr(v), text)
        return text

    def text(self, info: dict[str, Any]) -> str:
        """``json_text(info)`` (indent 2)."""
        if not info or not all(type(k) is str for k in info):
            return json_text(info)
        parts = []
        for k, v in info.items():
            parts.append(f"{json.dumps(k)}: {self._value_text(k, v)}")
            f = _float(v)
            if f is not None and not math.isfinite(f) and f"{k}{NONFINITE_SUFFIX}" not in info:
                parts.append(f"{json.dumps(k + NONFINITE_SUFFIX)}: {json.dumps(_nonfinite_name(f))}")
        return "{\n  " + ",\n  ".join(parts) + "\n}\n"


def _default(o: Any) -> Any:
    if hasattr(o, "item"):  # other numpy scalars
        return jsonable(o.item())
    if isinstance(o, (set, frozenset)):
        return sorted(o)
    return str(o)


# ---------------------------------------------------------------------------------------------- lock

class RunLock:
    """An exclusive ``flock`` on ``DIR/.lock``, held for the whole run. The OS drops it when the process dies
    (SIGKILL included), so a stale lock file never blocks; the file records the holder's pid for the error."""

    def __init__(self, directory: str | os.PathLike[str]):
        self.directory = Path(directory)
        self.path = self.directory / LOCK
        self._fd: int | None = None

    @staticmethod
    def _open(path: Path, create: bool) -> int:
        flags = os.O_CLOEXEC
        try:
            return os.open(path, flags | os.O_RDWR | (os.O_CREAT if create else 0), 0o666)
        except OSError as exc:
            if exc.errno not in (errno.EACCES, errno.EROFS, errno.EPERM) or not path.exists():
                raise
            return os.open(path, flags | os.O_RDONLY)  # a read-only directory: flock works on it too

    def holder(self) -> int | None:
        """The pid recorded in the lock file (None when unknown)."""
        try:
            text = self.path.read_text().strip()
            return int(text) if text else None
        except (OSError, ValueError):
            return None

    def busy_error(self) -> RunDirError:
        pid = self.holder()
        who = f"pid {pid}" if pid is not None else "another process"
        return RunDirError(f"{self.directory}: in use by another gfstool tune ({who}); wait for it to finish or "
                           "stop it, then resume")

    def acquire(self, create: bool = True) -> "RunLock":
        """Take the lock or raise RunDirError naming the holder's pid at once (never waits)."""
        try:
            fd = self._open(self.path, create)
        except OSError as exc:
            raise RunDirError(f"{self.path}: cannot open the run directory's lock: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise self.busy_error() from None
        except OSError as exc:
            os.close(fd)
            raise RunDirError(f"{self.path}: cannot lock: {exc.strerror or exc}") from None
        with contextlib.suppress(OSError):  # read-only: the lock holds, the pid is not recorded
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def is_held_elsewhere(self) -> bool:
        """True when another process holds the lock (checked without creating the lock file)."""
        if self._fd is not None or not self.path.exists():
            return False
        try:
            fd = self._open(self.path, create=False)
        except OSError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return False
        except OSError:
            return True
        finally:
            os.close(fd)  # closing drops a lock this probe took

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "RunLock":
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


# ---------------------------------------------------------------------------------------------- directory

class RunDir:
    """One run directory: file paths (attributes named after the layout), run.json, spec copy, checkpoints."""

    def __init__(self, path: str | os.PathLike[str]):
        self.path = Path(path)
        self.run_json = self.path / RUN_JSON
        self.spec = self.path / SPEC
        self.history = self.path / HISTORY
        self.best_fis = self.path / BEST_FIS
        self.checkpoint = self.path / CHECKPOINT
        self.checkpoint_prev = self.path / CHECKPOINT_PREV
        self.checkpoint_bad = self.path / CHECKPOINT_BAD
        self.figures = self.path / FIGURES
        self.lock = RunLock(self.path)
        self._current_bad = False  # checkpoint.json failed its check and could not be set aside
        self._info_text = JsonTextCache()  # run.json is rewritten after every generation

    def __str__(self) -> str:
        return str(self.path)

    def is_run_dir(self) -> bool:
        return self.run_json.is_file()

    def is_empty(self) -> bool:
        """No entries but (possibly) the lock file."""
        return not self.path.exists() or all(p.name == LOCK for p in self.path.iterdir())

    # -- run.json
    def read_info(self) -> dict[str, Any]:
        """run.json as a dict; RunDirError when the directory is not a run directory or the file is unreadable."""
        if not self.run_json.exists():
            raise RunDirError(f"{self.path}: not a run directory (no {RUN_JSON})")
        try:
            info = json.loads(self.run_json.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise RunDirError(f"{self.run_json}: unreadable: {exc}") from None
        if not isinstance(info, dict) or not isinstance(info.get("spec"), dict):
            raise RunDirError(f"{self.run_json}: not a gfstool run record (no spec)")
        return info

    def write_info(self, info: dict[str, Any]) -> None:
        atomic_write_text(self.run_json, self._info_text.text(info), make_parents=False)

    # -- the spec
    def write_spec(self, exp: Experiment) -> None:
        """The resolved spec as YAML, with a header saying where it came from."""
        import yaml

        head = [f"# resolved spec of this run: {exp.path}"]
        if exp.overrides:
            head.append("# with --set " + " --set ".join(exp.overrides))
        head.append(f"# sha256 of the resolved spec (as in run.json): {exp.spec_hash}")
        body = yaml.safe_dump(exp.data, sort_keys=False, allow_unicode=True, width=1000)
        atomic_write_text(self.spec, "\n".join(head) + "\n" + body, make_parents=False)

    def experiment(self, info: dict[str, Any] | None = None) -> Experiment:
        """The Experiment the run ran, under the original spec path (which best.fis headers name): the spec copy
        when its hash is run.json's (lossless YAML, errors name its lines), else run.json's resolved spec."""
        from gfstool.spec.yamlload import LineMap, load_yaml

        info = self.read_info() if info is None else info
        spec_path = str(info.get("spec_path") or self.spec)
        overrides = list(info.get("overrides", []))
        if self.spec.is_file():
            with contextlib.suppress(GfsError, OSError):
                data, lines = load_yaml(str(self.spec))
                if isinstance(data, dict):
                    exp = Experiment(spec_path, data, lines, overrides)
                    if exp.spec_hash == info.get("spec_hash"):
                        return exp
        return Experiment(spec_path, info["spec"], LineMap(spec_path), overrides)

    # -- checkpoints
    def save_checkpoint(self, state: dict[str, Any]) -> None:
        """Write ``state`` as checkpoint.json; the one it replaces becomes checkpoint.prev.json (renamed once the
        new one is whole on disk: two files, never one shared inode). A kill at any moment leaves checkpoint.json
        a whole generation, or (between the two renames) no checkpoint.json and the previous one."""
        from gfstool.ga.checkpoint import save_checkpoint  # the GA package only for a tune

        save_checkpoint(self.checkpoint, state, None if self._current_bad else self.checkpoint_prev)
        self._current_bad = False

    def load_checkpoint(self) -> tuple[dict[str, Any] | None, str | None]:
        """(GA state, note). A damaged or missing checkpoint.json falls back to checkpoint.prev.json with a note
        saying so (the damaged file is kept as checkpoint.bad.json); (None, note) when the run never finished a
        generation (no checkpoint at all: start over, same result); RunDirError when none is good."""
        from gfstool.ga.checkpoint import load_checkpoint

        try:
            return load_checkpoint(self.checkpoint), None
        except RunDirError as exc:
            first = str(exc)
        if not self.checkpoint_prev.exists():
            if not self.checkpoint.exists():
                return None, (f"{self.path}: no {CHECKPOINT}: the run stopped before its first whole generation; "
                              "starting it over from generation 0 (same seed, same result)")
            raise RunDirError(f"{first}; no previous checkpoint to resume from: start again with --force") from None
        try:
            state = load_checkpoint(self.checkpoint_prev)
        except RunDirError as exc:
            raise RunDirError(f"{first}; and {exc}: start again with --force") from None
        if self.checkpoint.exists():
            try:
                os.replace(self.checkpoint, self.checkpoint_bad)
                first += f" (kept as {CHECKPOINT_BAD})"
            except OSError:  # a read-only directory: the write that follows says so
                self._current_bad = True
        gen = state.get("generation")
        return state, f"{first}; resuming from the previous good checkpoint ({CHECKPOINT_PREV}, generation {gen})"

    # -- housekeeping
    def clear(self) -> None:
        """Remove the files of an earlier run (``--force``); other files stay."""
        for name in RUN_FILES:
            with contextlib.suppress(FileNotFoundError):
                (self.path / name).unlink()

    def remove_temp_files(self) -> None:
        """Delete temporary files a killed writer left (``.<name>.<random>.tmp``); only while holding the lock."""
        names = RUN_FILES
        for p in self.path.glob(".*.tmp"):
            if any(p.name.startswith(f".{n}.") for n in names):
                with contextlib.suppress(OSError):
                    p.unlink()


# ---------------------------------------------------------------------------------------------- lookups

def fresh_dir(base: str | os.PathLike[str]) -> tuple[str, str | None]:
    """(a directory name that does not exist yet, the taken name it replaces or None): ``base``, else
    ``base-2``, ``base-3``..."""
    base = Path(base)
    cand, n = base, 1
    while cand.exists():
        n += 1
        cand = Path(f"{base}-{n}")
    return str(cand), (str(base) if cand != base else None)


def spec_of_fis(fis_path: str | os.PathLike[str]) -> str | None:
    """The resolved spec copy of the run directory a FIS file sits in (``DIR/best.fis`` -> ``DIR/spec.yaml``),
    found from any working directory; None when the file is not in a run directory with a spec copy."""
    d = RunDir(Path(fis_path).resolve().parent)
    return str(d.spec) if d.is_run_dir() and d.spec.is_file() else None


def spec_lookup_error(fis_path: str, spec: str | None) -> SpecError | None:
    """A clear error when a FIS header names a spec that is not there (None when it is)."""
    if spec is None or Path(spec).exists():
        return None
    return SpecError(f"{fis_path}: its header names the spec {spec}, which is not there (from {os.getcwd()}); "
                     f"give the spec: gfstool simulate SPEC --fis {fis_path}")


__all__ = ["RunDir", "RunLock", "jsonable", "json_text", "fresh_dir", "spec_of_fis", "RUN_JSON", "SPEC", "HISTORY",
           "BEST_FIS", "CHECKPOINT", "CHECKPOINT_PREV", "CHECKPOINT_BAD", "LOCK", "FIGURES"]
