"""Evaluate a population on a Dask cluster, with results identical to ``SerialExecutor``.

The GA runs in this process (the client); only ``fn(X[a:b])`` runs on the workers. ``map_chunks`` splits the rows
into contiguous chunks (default: one per worker thread the cluster has right now), submits one task per chunk,
gathers them in row order and concatenates exactly like the local executors, so the result does not depend on how
many workers there are, or on which worker evaluated which chunk.

Fault tolerance: a worker that dies while it runs a chunk loses nothing, the scheduler gives the task to another
worker (or to the worker the nanny restarts); ``retries`` re-runs a chunk whose ``fn`` raised. A chunk that kills
workers repeatedly (``distributed.scheduler.allowed-failures``) or a lost scheduler is a ``SimulationError``.

``distributed`` is imported only when a ``DaskExecutor`` is made: dask is an optional extra
(``pip install 'gfstool[dask]'``).
"""

from __future__ import annotations

from concurrent.futures import CancelledError
from typing import Any

import numpy as np

from gfstool.errors import GfsError, SimulationError, SpecError
from gfstool.ga.executor import EvalFn, Result, _check, _concat, measured_call, plan_rows
from gfstool.optional import install_hint, require

INSTALL_HINT = install_hint("dask")


def _distributed() -> Any:
    """The ``distributed`` module, or a MissingExtraError saying how to install it."""
    return require("distributed", "dask", "the dask executor")


def _gfstool_version() -> str:
    """Runs on a worker: the gfstool version installed there."""
    import gfstool

    return gfstool.__version__


class DaskExecutor:
    """Evaluate on a Dask cluster.

    ``target``: a scheduler address (``"tcp://HOST:8786"``), a cluster object (e.g. ``LocalCluster``) or a
    ``distributed.Client``. ``chunks``: number of tasks per call (None: the cluster's worker threads at call time).
    ``retries``: re-runs of a chunk whose evaluation raised. ``timeout``: seconds to connect (None: dask's
    ``distributed.comm.timeouts.connect``). ``worker_timeout``: seconds to wait for a first worker.
    ``own_cluster``: close ``target`` (a cluster) in ``close()``.
    """

    def __init__(self, target: Any, chunks: int | None = None, *, retries: int = 2, timeout: float | None = None,
                 worker_timeout: float = 60.0, own_cluster: bool = False) -> None:
        distributed = _distributed()
        self.chunks = None if chunks is None else max(1, int(chunks))
        self.retries = max(0, int(retries))
        self.worker_timeout = float(worker_timeout)
        self._cluster = target if own_cluster else None
        self.kind = "dask-local" if own_cluster else "dask"
        self._own_client = not isinstance(target, distributed.Client)
        if isinstance(target, distributed.Client):
            self.client = target
        else:
            name = target if isinstance(target, str) else getattr(target, "scheduler_address", repr(target))
            if isinstance(target, str):
                try:
                    distributed.comm.get_address_host_port(target)
                except ValueError as exc:
                    raise SpecError(f"invalid dask scheduler address {target!r}: {exc}; expected "
                                    "tcp://HOST:PORT") from None
            try:
                kw = {} if timeout is None else {"timeout": timeout}
                self.client = distributed.Client(target, set_as_default=False, **kw)
            except (OSError, TimeoutError) as exc:
                self._close_cluster()
                raise SimulationError(f"cannot reach the dask scheduler at {name}: {exc}") from None
        self.address = str(self.client.scheduler.address)
        self._checked: set[str] = set()
        try:
            self._nthreads: dict[str, int] = dict(self.client.nthreads())
        except (OSError, CancelledError) as exc:
            self.close()
            raise SimulationError(f"lost the dask scheduler at {self.address}: {exc}") from None
        self.max_workers = len(self._nthreads)
        self.max_rows: int | None = None  # memory cap on a chunk's rows (gfstool.ga.executor notes)
        self.last_peak_rss_mb: float | None = None
        self.peak_rss_kind: str | None = None
        self.last_chunks = 0

    @classmethod
    def local(cls, workers: int, chunks: int | None = None, **kwargs: Any) -> "DaskExecutor":
        """Start a ``LocalCluster(n_workers=workers, threads_per_worker=1)`` of processes, closed with the executor."""
        if int(workers) < 1:
            raise SimulationError(f"workers must be >= 1, got {workers}")
        import logging

        distributed = _distributed()
        cluster = distributed.LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                                           dashboard_address=None, silence_logs=logging.ERROR)
        return cls(cluster, chunks, own_cluster=True, **kwargs)

    # -- workers -------------------------------------------------------------------------------------------------
    def _workers(self) -> dict[str, int]:
        """Worker address -> threads, waiting up to ``worker_timeout`` for a first worker."""
        try:
            nthreads = dict(self.client.nthreads())
            if not nthreads:
                try:
                    self.client.wait_for_workers(1, timeout=self.worker_timeout)
                except (TimeoutError, OSError):
                    raise SimulationError(f"no dask worker joined the scheduler at {self.address} within "
                                          f"{self.worker_timeout:g} s; start some with: dask worker "
                                          f"{self.address} --nthreads 1") from None
                nthreads = dict(self.client.nthreads())
        except (OSError, CancelledError) as exc:
            raise SimulationError(f"lost the dask scheduler at {self.address}: {exc}") from None
        self._check_versions([w for w in nthreads if w not in self._checked])
        self._nthreads = nthreads
        self.max_workers = max(self.max_workers, len(nthreads))
        return nthreads

    def _check_versions(self, workers: list[str]) -> None:
        """New workers must run this gfstool version (else their results could differ)."""
        if not workers:
            return
        from gfstool import __version__

        try:
            found = self.client.run(_gfstool_version, workers=workers, on_error="return")
        except Exception:  # noqa: BLE001 - a worker leaving mid-call: check again on the next call
            return
        for addr, v in found.items():
            if isinstance(v, ImportError):
                raise SimulationError(f"dask worker {addr} cannot import gfstool ({v}); install gfstool=="
                                      f"{__version__} on every worker")
            if isinstance(v, BaseException):
                continue  # the worker went away; not checked, not used for long
            if v != __version__:
                raise SimulationError(f"dask worker {addr} runs gfstool {v}, this client {__version__}; "
                                      "install the same version everywhere")
            self._checked.add(addr)

    # -- evaluation ----------------------------------------------------------------------------------------------
    def map_chunks(self, fn: EvalFn, X: np.ndarray) -> Result:
        X = np.asarray(X)
        n = X.shape[0]
        if n == 0:
            return _check(fn(X), 0)
        threads = sum(self._workers().values())
        ranges = plan_rows(n, self.chunks or max(1, threads), self.max_rows)
        self.last_chunks = len(ranges)
        distributed = _distributed()
        futures = [self.client.submit(measured_call, fn, X[a:b], pure=False, retries=self.retries)
                   for a, b in ranges]
        try:  # one result() per chunk, not client.gather: an interrupted gather leaves noisy orphan tasks behind
            parts = [f.result() for f in futures]
        except GfsError:
            raise
        except distributed.KilledWorker as exc:
            raise SimulationError(f"an evaluation chunk killed dask workers repeatedly, giving up: {exc}") from None
        except (OSError, CancelledError) as exc:
            raise SimulationError(f"lost the dask scheduler at {self.address} while evaluating: "
                                  f"{type(exc).__name__}: {exc}") from None
        finally:
            self.client.cancel(futures)
        self.last_peak_rss_mb = max(p[1] for p in parts) / 2 ** 20
        self.peak_rss_kind = parts[0][2]
        return _concat([_check(p[0], b - a) for p, (a, b) in zip(parts, ranges)])

    def describe(self) -> dict[str, Any]:
        """What run.json records: kind, scheduler, workers and threads seen at the last call, most workers seen."""
        return {"kind": self.kind, "scheduler": self.address, "workers": len(self._nthreads),
                "threads": sum(self._nthreads.values()), "max_workers": self.max_workers}

    def _close_cluster(self) -> None:
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def close(self) -> None:
        try:
            if self._own_client:
                self.client.close()
        finally:
            self._close_cluster()

    def __enter__(self) -> "DaskExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["DaskExecutor", "INSTALL_HINT"]
