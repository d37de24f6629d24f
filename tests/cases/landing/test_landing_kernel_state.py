"""The landing kernel's per-run state record (``kernel._STATE``): its array fields carry no reference count, so
the record must stay alive and private to its run. Checked by running the same batch on one numba thread and on
all of them (other runs on other threads must not write into a run's state), bit for bit."""

import os
import subprocess
import sys

import numba
import numpy as np

from gfstool.cases.landing import kernel
from gfstool.cases.landing.sim import LandingConfig, simulate

CFG = LandingConfig()


def test_new_state_is_zeroed_float_fields():
    st = kernel._new_state()
    assert st.shape == (1,) and st.dtype == kernel._STATE
    for name in kernel._STATE.names:
        assert st[0][name].dtype == np.float64 and not st[0][name].any(), name


def _compare_thread_counts() -> None:
    """The same batch on one numba thread and on all of them: bit for bit."""
    sc = [("static", 21), ("moving", 22), ("uncertain", 23), ("moving", 24)]
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        one = simulate(CFG, "pid", sc, record=True)
    finally:
        numba.set_num_threads(threads)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    try:
        many = simulate(CFG, "pid", sc, record=True)
    finally:
        numba.set_num_threads(threads)
    for k, v in one.metrics.items():
        assert v.tobytes() == many.metrics[k].tobytes(), k
    assert one.mode_log.tobytes() == many.mode_log.tobytes()
    for k, v in one.traj.items():
        assert v.tobytes() == many.traj[k].tobytes(), k


def test_fast_kernel_does_not_depend_on_thread_count():
    if numba.config.NUMBA_NUM_THREADS >= 2:
        _compare_thread_counts()
        return
    # a one-core machine: numba still runs two threads when asked to, in a process of its own
    code = f"import runpy; runpy.run_path({__file__!r})['_compare_thread_counts']()"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**os.environ, "NUMBA_NUM_THREADS": "2"}, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
