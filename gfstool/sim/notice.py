"""Saying that the kernels are being compiled, and how long it took (kept out of evaluation rates).

The first call of a batch kernel on a machine compiles it (tens of seconds); later processes load it from the
cache. There is one kernel per set of integrator phases (``gfstool.sim.phases``), so a spec whose settings take
other phases (rk4 instead of dop853, or the exact hold switched on) compiles its own kernel once too, and the
notice names the phases. ``compiling(where, what)`` wraps that first call: it tells the reporter installed by
the CLI (``show_compile_notice(console)``: a spinner with the elapsed time on stderr) and adds the interval to
``compile_seconds()``, which rates such as tune's evaluations per second leave out. Python's cyclic garbage
collector is off while it runs: numba's compiler builds and copies millions of small IR objects, and every
collection traverses them all (about 4 s of a 30 s cold compile, docs/benchmarks.md "Cold compile"); what the
compile left is collected once at its end.
"""

from __future__ import annotations

import gc
import time
from contextlib import contextmanager, nullcontext
from typing import Callable, ContextManager, Iterator

MESSAGE = "compiling kernels for this machine (first run only, cached in {where})"
_state: dict = {"reporter": None, "seconds": 0.0}


def compile_seconds() -> float:
    """Wall seconds this process has spent compiling kernels (0.0 when they came from the cache)."""
    return float(_state["seconds"])


def set_reporter(reporter: Callable[[str], ContextManager] | None) -> None:
    """Install ``reporter(message)``, a context manager shown while a compile runs (None: silent)."""
    _state["reporter"] = reporter


@contextmanager
def compiling(where: str, what: str = "") -> Iterator[None]:
    """Around a call that compiles: report it (``what``: which kernel, appended to the message) and count its
    wall time in ``compile_seconds``; the garbage collector is off meanwhile (see the module)."""
    reporter = _state["reporter"]
    message = MESSAGE.format(where=where) + (f": {what}" if what else "")
    t0 = time.perf_counter()
    was_enabled = gc.isenabled()
    try:
        with (reporter(message) if reporter is not None else nullcontext()):
            gc.disable()
            try:
                yield
            finally:
                if was_enabled:
                    gc.enable()
                gc.collect()
    finally:
        _state["seconds"] += time.perf_counter() - t0


def kernel_cached(kernel) -> bool:
    """True when a numba dispatcher is compiled in this process or numba's disk cache of it exists."""
    from pathlib import Path

    if kernel.signatures:
        return True
    index = getattr(getattr(getattr(kernel, "_cache", None), "_cache_file", None), "_index_path", None)
    return index is not None and Path(index).exists()


_READY: set = set()  # dispatchers that compiling_unless_cached has seen compiled or cached in this process
_NOTHING = nullcontext()


def compiling_unless_cached(kernel, what: str) -> ContextManager:
    """``compiling(where, what)`` around the first call of a numba dispatcher that is not cached yet (``where``:
    numba's cache directory of it), else nothing. Cheap after the first call (numba's ``signatures`` costs
    about 10 us, a quarter of a small FIS batch)."""
    if kernel in _READY:
        return _NOTHING
    _READY.add(kernel)  # compiled after this call
    if kernel_cached(kernel):
        return _NOTHING
    return compiling(str(getattr(getattr(kernel, "_cache", None), "_cache_path", "memory")), what)


def show_compile_notice(console) -> None:
    """Report compiles on a rich ``console`` (stderr): the message (what and where it is cached) as a line, then
    on a terminal a live spinner with the elapsed seconds (inside another live display, such as tune's progress
    bar, where rich supports it), and a line with the time when done."""

    @contextmanager
    def report(message: str) -> Iterator[None]:
        t0 = time.perf_counter()
        live = None
        console.print(message + " ...")  # whole, wrapped: a live line is cut at the terminal's width
        if console.is_terminal:
            from rich.errors import LiveError
            from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

            live = Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                            console=console, transient=True)
            live.add_task("compiling", total=None)
            try:
                live.start()
            except LiveError:  # an older rich without nested live displays
                live = None
        try:
            yield
        finally:
            if live is not None:
                live.stop()
            console.print(f"compiled kernels in {time.perf_counter() - t0:.1f} s (cached for the next run)")

    set_reporter(report)
