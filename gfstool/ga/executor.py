"""Evaluate a population in chunks, serially or in worker processes, with identical results.

``fn`` is a picklable callable ``X (n, G) -> (n,)`` costs, or ``-> dict`` of (n,) arrays with key "cost".
Executors split the rows into contiguous chunks, call ``fn`` on each and concatenate in row order (each dict key
separately), so ``ProcessExecutor(k).map_chunks(fn, X)`` equals ``SerialExecutor().map_chunks(fn, X)`` whenever
``fn`` evaluates rows independently.

Memory: an executor's ``max_rows`` (None: no limit) caps the rows of one chunk; the rows are then split into
more chunks than workers (queued), so a population that would not fit is evaluated in pieces with the same
result. ``rows_for_budget`` derives it from a Problem's optional ``bytes_per_individual`` estimate and a memory
budget. After each ``map_chunks``, ``last_peak_rss_mb`` is the peak resident set size (MiB) of the process(es)
that evaluated it: the largest over the evaluating processes of that process's peak during its chunk
(``/proc/self/status`` VmHWM, reset before each chunk through ``/proc/self/clear_refs``; where the reset is not
available, ``resource.getrusage`` ru_maxrss, the process's lifetime peak; ``peak_rss_kind`` says which).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import resource
import sys
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Mapping, Protocol

import numpy as np

from gfstool.errors import SimulationError, SpecError

Result = np.ndarray | dict[str, np.ndarray]
EvalFn = Callable[[np.ndarray], Any]


class Executor(Protocol):
    """Every executor (serial, process, dask): ``max_rows`` is set by the tune; the other three are what its
    last ``map_chunks`` saw (chunks, peak RSS in MiB and how it was measured)."""

    max_rows: int | None
    last_chunks: int
    last_peak_rss_mb: float | None
    peak_rss_kind: str | None

    def map_chunks(self, fn: EvalFn, X: np.ndarray) -> Result: ...

    def describe(self) -> dict[str, Any]:
        """What run.json records: ``kind`` and the executor's own keys (``workers``, ``threads``, ``scheduler``)."""
        ...


def _check(result: Any, n: int) -> Result:
    """The chunk result as (n,) arrays; SimulationError if it is not one."""
    if isinstance(result, Mapping):
        if "cost" not in result:
            raise SimulationError(f"evaluation returned a dict without a 'cost' key (keys: {sorted(result)})")
        out = {str(k): np.asarray(v) for k, v in result.items()}
        for k, v in out.items():
            if v.shape != (n,):
                raise SimulationError(f"evaluation result {k!r} has shape {v.shape}, expected ({n},)")
        return out
    arr = np.asarray(result)
    if arr.shape != (n,):
        raise SimulationError(f"evaluation returned shape {arr.shape}, expected ({n},)")
    return arr


def _concat(parts: list[Result]) -> Result:
    if isinstance(parts[0], dict):
        keys = list(parts[0])
        for p in parts[1:]:
            if not isinstance(p, dict) or list(p) != keys:
                raise SimulationError("evaluation chunks returned different result keys")
        return {k: np.concatenate([p[k] for p in parts]) for k in keys}
    return np.concatenate(parts)


def split_rows(n: int, chunks: int) -> list[tuple[int, int]]:
    """Contiguous (start, stop) row ranges, at most ``chunks`` of them, sizes differing by at most one."""
    chunks = max(1, min(int(chunks), n))
    bounds = np.linspace(0, n, chunks + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def plan_rows(n: int, chunks: int, max_rows: int | None = None) -> list[tuple[int, int]]:
    """``split_rows(n, k)`` with k the larger of ``chunks`` and the number of chunks of at most ``max_rows``."""
    k = max(1, int(chunks))
    if max_rows is not None and n > 0:
        k = max(k, -(-n // max(1, int(max_rows))))
    return split_rows(n, k)


DEFAULT_MEMORY_BUDGET_MB = 1024.0


def bytes_per_individual(problem: Any) -> float | None:
    """A Problem's estimate of the memory one individual's evaluation needs (bytes): its
    ``bytes_per_individual``, a number or a method returning one (``gfstool.cases.base.Problem``'s default is
    None); None when it is unknown (or not a positive number)."""
    v = problem.bytes_per_individual
    if callable(v):
        v = v()
    try:
        v = float(v) if v is not None else None
    except (TypeError, ValueError):
        raise SpecError(f"bytes_per_individual must be a number of bytes, got {v!r}") from None
    return v if v is not None and math.isfinite(v) and v > 0 else None


def rows_for_budget(per_row_bytes: float | None, budget_mb: float | None, concurrent: int = 1) -> int | None:
    """Rows per chunk so that ``concurrent`` chunks in flight at once (one per worker) need at most
    ``budget_mb`` MiB: ``floor(budget / (concurrent * per_row_bytes))``, at least 1. None (no limit) when either
    is unknown."""
    if per_row_bytes is None or budget_mb is None:
        return None
    if budget_mb <= 0:
        raise SpecError(f"the memory budget must be > 0 MiB, got {budget_mb:g}")
    return max(1, int(budget_mb * 2 ** 20 // (max(1, int(concurrent)) * per_row_bytes)))


def concurrency(executor: Executor) -> int:
    """How many chunks an executor evaluates at once (its worker processes or threads)."""
    d = executor.describe()
    return max(1, int(d.get("threads") or d.get("workers") or 1))


_CLEAR_REFS = "/proc/self/clear_refs"


def reset_peak_rss() -> str:
    """Reset this process's peak RSS (Linux >= 4.0); returns the measure ``peak_rss_bytes`` will give:
    "vmhwm" (peak since this reset) or "ru_maxrss" (lifetime peak: no reset available)."""
    try:
        with open(_CLEAR_REFS, "w") as fh:
            fh.write("5")
        return "vmhwm"
    except OSError:
        return "ru_maxrss"


def peak_rss_bytes(kind: str = "vmhwm") -> int:
    """Peak resident set size of this process in bytes (VmHWM, or ru_maxrss when ``kind`` says so)."""
    if kind == "vmhwm":
        try:
            with open("/proc/self/status") as fh:
                for line in fh:
                    if line.startswith("VmHWM:"):
                        return int(line.split()[1]) * 1024
        except OSError:
            pass
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(r) if sys.platform == "darwin" else int(r) * 1024  # bytes on macOS, KiB on Linux


def measured_call(fn: EvalFn, X: np.ndarray) -> tuple[Any, int, str]:
    """``fn(X)`` and the peak RSS (bytes) of this process while it ran, and which measure that is."""
    kind = reset_peak_rss()
    result = fn(X)
    return result, peak_rss_bytes(kind), kind


class SerialExecutor:
    """Evaluate in this process, in chunks of at most ``chunk_size`` rows (None: all at once); ``max_rows``
    (the memory cap, see the module notes) caps them further."""

    def __init__(self, chunk_size: int | None = None, max_rows: int | None = None) -> None:
        self.chunk_size = chunk_size
        self.max_rows = max_rows
        self.last_peak_rss_mb: float | None = None
        self.peak_rss_kind: str | None = None
        self.last_chunks = 0

    def map_chunks(self, fn: EvalFn, X: np.ndarray) -> Result:
        X = np.asarray(X)
        n = X.shape[0]
        if n == 0:
            return _check(fn(X), 0)
        k = 1 if self.chunk_size is None else -(-n // max(1, int(self.chunk_size)))
        ranges = plan_rows(n, k, self.max_rows)
        self.last_chunks = len(ranges)
        kind = reset_peak_rss()
        parts = [_check(fn(X[a:b]), b - a) for a, b in ranges]
        self.last_peak_rss_mb, self.peak_rss_kind = peak_rss_bytes(kind) / 2 ** 20, kind
        return _concat(parts)

    def describe(self) -> dict[str, Any]:
        return {"kind": "local", "workers": 1}

    def close(self) -> None:
        pass

    def __enter__(self) -> "SerialExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _exit_with_parent(pid: int) -> None:
    """Worker initializer: exit once process ``pid`` (the pool's owner) is gone. A SIGKILLed tune cannot close its
    pool, and its workers would otherwise wait on the pool's queue forever."""
    import threading
    import time

    def gone() -> bool:
        try:
            with open(f"/proc/{pid}/stat") as fh:  # a killed owner not yet reaped is a zombie: gone too
                return fh.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
        except FileNotFoundError:
            return True
        except OSError:  # no /proc: ask the kernel
            try:
                os.kill(pid, 0)
                return False
            except OSError:
                return True

    def watch() -> None:
        while not gone():
            time.sleep(1.0)
        os._exit(0)

    threading.Thread(target=watch, name="gfstool-owner-watch", daemon=True).start()


class ProcessExecutor:
    """Evaluate in ``workers`` processes (a pool kept alive between calls), one contiguous chunk per worker
    (or ``chunks`` chunks). ``mp_context``: multiprocessing start method; default "forkserver" where
    available, else "spawn" (forking a process that already runs numba or BLAS threads is unsafe), so ``fn``
    must be importable by reference, i.e. defined at module level."""

    def __init__(self, workers: int, chunks: int | None = None, mp_context: str | None = None) -> None:
        if int(workers) < 1:
            raise SimulationError(f"workers must be >= 1, got {workers}")
        self.workers = int(workers)
        self.chunks = self.workers if chunks is None else max(1, int(chunks))
        methods = multiprocessing.get_all_start_methods()
        self.mp_context = mp_context or ("forkserver" if "forkserver" in methods else "spawn")
        self._pool: ProcessPoolExecutor | None = None
        self.max_rows: int | None = None
        self.last_peak_rss_mb: float | None = None
        self.peak_rss_kind: str | None = None
        self.last_chunks = 0

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            ctx = multiprocessing.get_context(self.mp_context)
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                             initializer=_exit_with_parent, initargs=(os.getpid(),))
        return self._pool

    def map_chunks(self, fn: EvalFn, X: np.ndarray) -> Result:
        X = np.asarray(X)
        n = X.shape[0]
        if n == 0:
            return _check(fn(X), 0)
        ranges = plan_rows(n, self.chunks, self.max_rows)
        self.last_chunks = len(ranges)
        try:
            futures = [self._get_pool().submit(measured_call, fn, X[a:b]) for a, b in ranges]
            done = [f.result() for f in futures]
        except BrokenProcessPool as exc:
            self.close()
            raise SimulationError(f"a worker process died while evaluating the population: {exc}") from None
        self.last_peak_rss_mb = max(d[1] for d in done) / 2 ** 20
        self.peak_rss_kind = done[0][2]
        return _concat([_check(d[0], b - a) for d, (a, b) in zip(done, ranges)])

    def describe(self) -> dict[str, Any]:
        return {"kind": "process", "workers": self.workers}

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> "ProcessExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


EXECUTORS = ("local", "process", "dask", "dask-local")


def make_executor(kind: str | int | None = None, workers: int | None = None, scheduler: str | None = None) -> Any:
    """An executor by kind: "local" (this process), "process" (``workers`` processes), "dask" (the cluster at
    ``scheduler``), "dask-local" (a LocalCluster of ``workers`` one-thread processes). ``kind`` None: "local" for
    workers None/0/1, else "process" (an int ``kind`` is the legacy ``make_executor(workers)``). Dask is imported
    only for the dask kinds."""
    if kind is None or isinstance(kind, int):
        workers = kind if isinstance(kind, int) else workers
        if not workers or int(workers) <= 1:
            kind, workers = "local", None
        else:
            kind = "process"
    if kind not in EXECUTORS:
        raise SpecError(f"unknown executor {kind!r} (--executor): expected one of {', '.join(EXECUTORS)}")
    if scheduler is not None and kind != "dask":
        raise SpecError(f"a scheduler address (--scheduler) is only used by the dask executor, not {kind!r}")
    if kind == "dask":
        if not scheduler:
            raise SpecError("the dask executor needs a scheduler address, e.g. --scheduler tcp://HOST:8786")
        if workers is not None and int(workers) != 1:
            raise SpecError("the dask executor uses the cluster's workers (start them with `dask worker "
                            "ADDRESS --nworkers N`): give no --workers")
        from gfstool.ga.dask_executor import DaskExecutor

        return DaskExecutor(scheduler)
    n = 1 if workers is None else int(workers)
    if n < 1:
        raise SpecError(f"workers must be >= 1, got {n}")
    if kind == "local":
        if n != 1:
            raise SpecError(f"the local executor runs in this process; use the process executor (--executor "
                            f"process) for {n} workers")
        return SerialExecutor()
    if kind == "process":
        return ProcessExecutor(n)
    from gfstool.ga.dask_executor import DaskExecutor

    return DaskExecutor.local(n)
