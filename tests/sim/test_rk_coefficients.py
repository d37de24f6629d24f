"""``gfstool.sim.rk_coefficients`` is scipy's DOP853 / RK45 bit for bit: the stepper takes scipy's steps."""

from __future__ import annotations

import numpy as np
from scipy.integrate import DOP853, RK45

from gfstool.sim import rk
from gfstool.sim import rk_coefficients as RC


def test_every_coefficient_is_scipys_to_the_bit():
    pairs = {"DOP853_A": DOP853.A, "DOP853_A_EXTRA": DOP853.A_EXTRA, "DOP853_B": DOP853.B, "DOP853_C": DOP853.C,
             "DOP853_C_EXTRA": DOP853.C_EXTRA, "DOP853_E3": DOP853.E3, "DOP853_E5": DOP853.E5,
             "DOP853_D": DOP853.D, "RK45_A": RK45.A, "RK45_B": RK45.B, "RK45_C": RK45.C, "RK45_E": RK45.E}
    for name, want in pairs.items():
        got = rk.coefficients(getattr(RC, name))
        want = np.asarray(want, dtype=np.float64)
        assert got.shape == want.shape, name
        assert got.tobytes() == want.tobytes(), name
    assert (RC.DOP853_STAGES, RC.DOP853_ERR_ORDER) == (DOP853.n_stages, DOP853.error_estimator_order)
    assert (RC.RK45_STAGES, RC.RK45_ERR_ORDER) == (RK45.n_stages, RK45.error_estimator_order)


def test_the_tableau_does_not_import_scipy_integrate():
    import subprocess
    import sys

    code = "import sys, gfstool.sim.rk; print('scipy.integrate' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
