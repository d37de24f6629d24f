"""The fused numba landing kernel against the numpy reference path (same seeds -> same results).

Tolerances: the kernel's pieces (blob moments, FLC, filter update) agree with the numpy functions to rounding.
Whole landings agree to 1e-9 m for the FLC (measured: < 4e-15 m on 18 seeded runs); the PID flies on the raw
measurement with a derivative over a 1/30 s measurement gap, which amplifies rounding about 4x per control
step, so PID landings agree to 1e-4 m (measured ~6e-6 m). Comparisons use single-scenario numpy calls: the
numpy path's BLAS reductions round differently for different batch sizes, and pixel quantization of the blob
can amplify a 1e-17 difference into another pixel count; the kernel is batch-independent by construction.
"""

import numpy as np
import pytest

from gfstool.fis.fast import RES, WORK, fast_structure, output_table
from gfstool.cases.landing import camera as cam
from gfstool.cases.landing import controllers as ctl
from gfstool.cases.landing import kalman as kf
from gfstool.cases.landing import kernel
from gfstool.cases.landing.frames import cam_to_world
from gfstool.cases.landing.sim import TRAJ_KEYS, LandingConfig, simulate

CFG = LandingConfig()
CV = kernel.kernel_settings(CFG, seg_dt=5.0, T=10)


def test_moments_equal_numpy_disc_moments():
    rng = np.random.default_rng(7)
    n = 300
    c = np.c_[rng.uniform(-2, 2, (n, 2)), rng.uniform(0.5, 7, n)]
    att = rng.uniform(-0.4, 0.4, (n, 3))
    att[:, 2] = rng.uniform(-3, 3, n)
    M = cam_to_world(att[:, 0], att[:, 1], att[:, 2])
    pc = np.c_[rng.uniform(-1, 1, (n, 2)), np.full(n, 0.33)]
    ref = cam.disc_moments(CFG.camera, c, M, pc, CFG.pad.radius)
    out = np.zeros(5)
    seen = 0
    for i in range(n):
        kernel._moments(CV, c[i], np.ascontiguousarray(M[i]), pc[i], out)
        assert bool(out[4]) == bool(ref.in_front[i])
        if ref.in_front[i]:
            assert out[0] == ref.m00[i] and out[1] == pytest.approx(ref.m10[i], abs=1e-9)
            assert out[2] == pytest.approx(ref.m01[i], abs=1e-9) and bool(out[3]) == bool(ref.touches_border[i])
            seen += ref.m00[i] > 0
    assert seen > 100


def test_flc_equals_gfstool_fis():
    """The kernel's FLC (gfstool.fis.fast.fis_eval_table on the axis FIS's rows) against controllers.flc
    (gfstool.fis.evaluate)."""
    rng = np.random.default_rng(3)
    lo, hi = ctl.theta_bounds()
    theta = np.vstack([ctl.default_theta(), rng.uniform(lo, hi, (4, ctl.N_THETA))])
    p = ctl.decode_theta(theta)
    e = rng.normal(0, 1.5, (5, 7, 4))
    de = rng.normal(0, 1.5, (5, 7, 4))
    ref = ctl.flc(p, e, de)
    ip, op = ctl.fis_rows(p.e_mf, p.de_mf, p.u_mf)
    s = fast_structure(ctl.axis_fis())
    cons = np.ascontiguousarray(ctl.axis_fis().cons, dtype=np.int64)
    u, x, y, work = np.zeros(4), np.zeros(2), np.zeros(1), np.empty(s.ints[WORK])
    tab = np.empty((5, 4, 5, s.ints[RES]))
    for q in range(5):
        for a in range(4):
            output_table(s, op[q, a], tab[q, a])
        for b in range(7):
            kernel._flc(s, ip[q], cons, tab[q], p.scales[q], e[q, b], de[q, b], u, x, y, work)
            np.testing.assert_allclose(u, ref[q, b], atol=1e-12)


def test_filter_update_equals_numpy_kalman():
    rng = np.random.default_rng(5)
    fs = kf.initial_filter(1)
    F, Gu, Q = kf.transition(CFG.dt, CFG.filter.accel_psd)
    fx, fP, init = np.zeros(6), np.zeros((3, 3)), np.zeros(1, dtype=bool)
    for _ in range(40):
        a = rng.normal(0, 1, 3)
        fs = kf.predict(fs, F, Gu, Q, a[None])
        if init[0]:
            dt = CFG.dt
            for i in range(3):
                fx[i] += dt * fx[3 + i] - 0.5 * dt * dt * a[i]
                fx[3 + i] -= dt * a[i]
                prr, prw, pww = fP[i]
                q = CFG.filter.accel_psd
                fP[i] = [prr + 2 * dt * prw + dt * dt * pww + q * dt ** 3 / 3, prw + dt * pww + q * dt ** 2 / 2,
                         pww + q * dt]
        z = rng.normal(0, 0.5, 3) + fs.x[0, :3]
        sig = rng.uniform(0.01, 0.3, 3)
        fs = kf.update(fs, z[None], sig[None], np.array([True]), CFG.filter)
        kernel._kf_update(fx, fP, init, z, sig, CV)
        np.testing.assert_allclose(fx, fs.x[0], atol=1e-12)
        for i in range(3):
            np.testing.assert_allclose(fP[i], [fs.P[0, i, i], fs.P[0, i, 3 + i], fs.P[0, 3 + i, 3 + i]], atol=1e-12)
        assert np.allclose(fs.P[0, :3, :3], np.diag(np.diag(fs.P[0, :3, :3])))  # block structure holds


@pytest.mark.parametrize("controller,scenario,tol", [
    ("fuzzy", ("static", 2), 1e-9), ("fuzzy", ("moving", 4), 1e-9), ("fuzzy", ("uncertain", 1), 1e-9),
    ("pid", ("moving", 1), 1e-4), ("pid", ("uncertain", 3), 1e-4),
])
def test_fast_equals_numpy_reference(controller, scenario, tol):
    a = simulate(CFG, controller, [scenario], backend="fast")
    b = simulate(CFG, controller, [scenario], backend="numpy")
    for k in ("success", "landed", "track_losses", "aborts", "final_mode"):
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)
    for k, t in (("offset", tol), ("time", 1e-9), ("effort", 1e3 * tol)):
        np.testing.assert_allclose(a.metrics[k], b.metrics[k], atol=t, err_msg=k)
    assert a.sequence() == b.sequence()


def test_fast_is_batch_independent_and_theta_rows_independent():
    sc = [("static", 11), ("moving", 12), ("uncertain", 13)]
    th = np.stack([ctl.default_theta(), ctl.default_theta()])
    th[1, 0] *= 1.2  # x.k_e
    both = simulate(CFG, "fuzzy", sc, theta=th)
    for p in range(2):
        for s in range(3):
            one = simulate(CFG, "fuzzy", [sc[s]], theta=th[p])
            for k in ("offset", "time", "effort"):
                assert np.array_equal(one.metrics[k][0, 0], both.metrics[k][p, s], equal_nan=True)


def test_record_keeps_trajectories_for_plots():
    res = simulate(CFG, "fuzzy", [("moving", 2), ("uncertain", 5)], record=True)
    tr = res.traj
    T = res.mode_log.shape[0]
    for k in TRAJ_KEYS:
        assert tr[k].shape == (T, 1, 2, 3), k
    for k in ("vision", "tag", "cov"):
        assert tr[k].shape == (T, 1, 2)
    assert res.t_control.shape == (T,)
    for s in range(2):
        live = ~np.isnan(tr["p_vehicle"][:, 0, s, 0])
        last = np.nonzero(live)[0][-1]
        assert live[: last + 1].all()                                  # contiguous up to the terminal row
        assert res.mode_log[last, 0, s] in (5, 6)                      # ... which is LANDED or FAILED
        assert (tr["vision"][:, 0, s]).any() and (tr["tag"][:, 0, s]).any()
        assert np.isnan(tr["z_vision"][~tr["vision"][:, 0, s], 0, s]).all()
        # the filter estimate follows the truth where it tracks
        est, true = tr["r_est"][:, 0, s], tr["r_true"][:, 0, s]
        ok = tr["tag"][:, 0, s]
        assert np.nanmedian(np.abs(est[ok] - true[ok])) < 0.05
    rn = simulate(CFG, "fuzzy", [("moving", 2)], record=True, backend="numpy")
    n = min(rn.mode_log.shape[0], T)
    np.testing.assert_allclose(rn.traj["r_est"][:n, 0, 0], tr["r_est"][:n, 0, 0], atol=1e-9)
    np.testing.assert_array_equal(rn.traj["tag"][:n, 0, 0], tr["tag"][:n, 0, 0])
