"""Landing simulation: vision geometry, filter, state machine, controllers, closed loop."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gfstool.errors import SimulationError
from gfstool.cases.landing import camera as cam
from gfstool.cases.landing import controllers as ctl
from gfstool.cases.landing import kalman as kf
from gfstool.cases.landing import mission as msm
from gfstool.cases.landing.frames import R_CAM_BODY, cam_to_world, rotation
from gfstool.cases.landing.sim import LandingConfig, evaluate, simulate

CP = cam.CameraParams()
R_PAD = 0.255


def _scene(x, y, h, roll=0.0, pitch=0.0, yaw=0.0):
    c = np.array([[0.0, 0.0, h + 0.33]])
    M = cam_to_world(np.array([roll]), np.array([pitch]), np.array([yaw]))
    pc = np.array([[x, y, 0.33]])
    return c, M, pc


def test_rotation_orthonormal_and_camera_axis():
    R = rotation(np.array([0.3]), np.array([-0.2]), np.array([1.1]))[0]
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(R_CAM_BODY, rotation(np.pi, 0.0, 0.0), atol=1e-12)  # eq 4.6
    # level camera looks straight down
    assert np.allclose(cam_to_world(0.0, 0.0, 0.0) @ [0, 0, 1], [0, 0, -1])


@pytest.mark.parametrize("x,y,h", [(0.0, 0.0, 3.0), (0.4, -0.3, 2.0), (-0.7, 0.5, 5.0)])
def test_moments_recover_level_pose(x, y, h):
    c, M, pc = _scene(x, y, h)
    img = cam.render_disc(CP, c, M, pc, R_PAD)
    m = cam.image_moments(img)[0]
    assert m[0] > 100
    xp, yp = m[1] / m[0] - CP.cx, m[2] / m[0] - CP.cy
    P_i = cam.pose_from_moments(CP, np.array([m[0]]), np.array([xp]), np.array([yp]), 2 * R_PAD)[0]
    # pixel-size tolerance: one pixel at range h is h / f metres; depth from the area within ~1 px of diameter
    px = h / CP.f
    d_p = 2 * R_PAD * CP.f / h
    assert abs(P_i[2] - h) < h / d_p * 1.0
    r = cam.correct_attitude(P_i[None], np.zeros(1), np.zeros(1), np.zeros(1))[0]
    assert abs(r[0] - x) < px and abs(r[1] - y) < px and abs(r[2] + h) < h / d_p


def test_span_moments_equal_rendered_image():
    rng = np.random.default_rng(3)
    n = 40
    c = np.c_[rng.uniform(-1, 1, (n, 2)), rng.uniform(0.8, 6, n)]
    att = rng.uniform(-0.35, 0.35, (n, 3))
    att[:, 2] = rng.uniform(-3, 3, n)
    M = cam_to_world(att[:, 0], att[:, 1], att[:, 2])
    pc = np.c_[rng.uniform(-1, 1, (n, 2)), np.full(n, 0.33)]
    img = cam.render_disc(CP, c, M, pc, R_PAD)
    m = cam.image_moments(img)
    d = cam.disc_moments(CP, c, M, pc, R_PAD)
    assert (m[:, 0] > 0).sum() > 10 and cam.touches_border(img).sum() > 0
    np.testing.assert_array_equal(d.m00, m[:, 0])
    np.testing.assert_array_equal(d.m10, m[:, 1])
    np.testing.assert_array_equal(d.m01, m[:, 2])
    np.testing.assert_array_equal(d.touches_border, cam.touches_border(img))


def test_attitude_correction_inverts_known_tilt():
    # a point 0.3 m east, 0.2 m south, 2 m below the camera, seen with roll 0.2, pitch -0.15, yaw 0.7
    roll, pitch, yaw = 0.2, -0.15, 0.7
    r_true = np.array([0.3, -0.2, -2.0])
    M = cam_to_world(roll, pitch, yaw)
    P_cam = M.T @ r_true  # what the camera sees (P_i, eq 4.8)
    r = cam.correct_attitude(P_cam[None], np.array([roll]), np.array([pitch]), np.array([yaw]))[0]
    np.testing.assert_allclose(r, r_true, atol=1e-12)
    # without the correction the offset is wrong by decimetres
    level = cam.correct_attitude(P_cam[None], np.zeros(1), np.zeros(1), np.array([yaw]))[0]
    assert np.abs(level[:2] - r_true[:2]).max() > 0.2


def test_vision_under_tilt_within_pixel_tolerance():
    roll, pitch, yaw = 0.1, -0.08, 0.4
    c, M, pc = _scene(0.1, -0.1, 3.0, roll, pitch, yaw)
    att = np.array([[roll, pitch, yaw]])
    meas = cam.vision_measure(CP, 2 * R_PAD, R_PAD, c, M, att, pc, np.zeros((1, 3)), np.zeros(1, bool), 0.0)
    assert meas.valid[0]
    err = meas.r[0] - (pc[0] - c[0])
    assert np.abs(err[:2]).max() < 0.03    # 3 cm at 3 m: a few pixels, the skew the thesis calls small
    assert abs(err[2]) < 0.05


def test_track_lost_when_pad_leaves_image_or_too_small():
    att = np.zeros((1, 3))
    for x, h in [(3.0, 2.0), (0.0, 0.3), (0.0, 60.0)]:  # outside, fills the image, too small
        c, M, pc = _scene(x, 0.0, h)
        meas = cam.vision_measure(CP, 2 * R_PAD, R_PAD, c, M, att, pc, np.zeros((1, 3)), np.zeros(1, bool), 0.0)
        assert not meas.valid[0], (x, h)


def test_apriltag_only_below_its_range():
    att = np.zeros((1, 3))
    for h, ok in [(1.0, True), (2.5, False)]:
        c, M, pc = _scene(0.05, 0.0, h)
        tag = cam.tag_measure(CP, 0.16, c, M, att, att, pc, np.zeros(1), np.zeros((1, 4)))
        assert bool(tag.valid[0]) is ok
        if ok:
            np.testing.assert_allclose(tag.r[0], pc[0] - c[0], atol=1e-12)


def test_filter_converges_and_predicts_through_dropout():
    rng = np.random.default_rng(0)
    fp = kf.FilterParams(accel_psd=0.05, gate=0.0)
    dt = 1 / 30
    F, Gu, Q = kf.transition(dt, fp.accel_psd)
    n = 200
    fs = kf.initial_filter(n)
    r = np.tile([1.0, -0.5, -3.0], (n, 1))
    w = np.tile([0.4, -0.3, 0.0], (n, 1))  # pad and vehicle drifting apart at 0.5 m/s
    sig = np.full((n, 3), 0.05)
    norms = []
    for k in range(300):
        r = r + w * dt
        if k > 0:
            fs = kf.predict(fs, F, Gu, Q, np.zeros((n, 3)))
        valid = np.full(n, not (200 <= k < 230))  # 1 s dropout
        fs = kf.update(fs, r + sig * rng.standard_normal((n, 3)), sig, valid, fp)
        norms.append(kf.cov_norm(fs).mean())
        if k == 199:
            err_before = np.abs(fs.x[:, :3] - r).mean()
            vel_bias = np.abs((fs.x[:, 3:] - w).mean(0)).max()
            vel_err = np.abs(fs.x[:, 3:] - w).mean()
        if k == 229:
            err_dropout = np.linalg.norm(fs.x[:, :3] - r, axis=1).mean()
    assert err_before < 0.02 and vel_bias < 0.01 and vel_err < 0.06
    # one second blind: the prediction keeps the error well below holding the last fix (|w| * 1 s = 0.5 m)
    assert err_dropout < 0.2
    assert norms[229] > 3 * norms[199]      # covariance grows through the dropout ...
    assert norms[-1] < 1.5 * norms[199]     # ... and shrinks back afterwards


def test_filter_does_not_mutate_inputs():
    fs = kf.initial_filter(2)
    z = np.ones((2, 3))
    before = (fs.x.copy(), fs.P.copy())
    kf.update(fs, z, np.full((2, 3), 0.1), np.array([True, False]), kf.FilterParams())
    np.testing.assert_array_equal(fs.x, before[0])
    np.testing.assert_array_equal(fs.P, before[1])


def _obs(n, tracked, cov, off, speed, height, alt):
    f = lambda v: np.full(n, v, dtype=float)
    return msm.MissionObs(np.full(n, tracked), f(cov), f(off), f(speed), f(height), f(alt))


def test_state_machine_documented_path_and_abort():
    mp = msm.MissionParams()
    ms = msm.initial_mission(1)
    log = []
    script = ([(False, np.inf, 9, 0, 9, 0)] * 25 + [(True, 0.001, 2, 0.5, 5, 6)] * 15
              + [(True, 0.001, 0.05, 0.1, 1.5, 1.8)] * 5 + [(True, 0.001, 0.05, 0.1, 1.0, 1.3)] * 3)
    t = 0.0
    for o in script:
        ms = msm.step(mp, ms, _obs(1, *o), t)
        log.append(int(ms.mode[0]))
        t += 0.05
    assert msm.sequence(np.array(log)) == ["ARM", "TRACK", "APPROACH", "LAND"]
    # lost track above the commit height -> ABORT, climb -> TRACK (one retry counted)
    for _ in range(3):
        ms = msm.step(mp, ms, _obs(1, False, 0.001, 0.05, 0.1, 1.0, 1.3), t)
        t += 0.05
    assert ms.mode[0] == msm.ABORT and ms.retries[0] == 1
    ms = msm.step(mp, ms, _obs(1, False, np.inf, 0, 0, 0, 6.0), t)
    assert ms.mode[0] == msm.TRACK
    # lost below the commit height: keep landing
    ms2 = msm.MissionState(np.array([msm.LAND], np.int8), np.zeros(1), -np.ones(1), np.zeros(1, np.int64))
    ms2 = msm.step(mp, ms2, _obs(1, False, 0.001, 0.05, 0.0, 0.4, 0.8), 10.0)
    assert ms2.mode[0] == msm.LAND


def test_state_machine_gives_up_after_max_retries():
    mp = msm.MissionParams(max_retries=1)
    ms = msm.MissionState(np.array([msm.ABORT], np.int8), np.zeros(1), -np.ones(1), np.array([2]))
    ms = msm.step(mp, ms, _obs(1, False, np.inf, 0, 0, 0, 6.0), 5.0)
    assert ms.mode[0] == msm.FAILED


def test_rule_table_signs_and_flc_output():
    assert ctl.RULE_TABLE[0, 0] == 4 and ctl.RULE_TABLE[4, 4] == 0 and ctl.RULE_TABLE[2, 2] == 2
    p = ctl.decode_theta(ctl.default_theta()[None])
    e = np.zeros((1, 3, 4))
    e[0, :, 0] = [-1.0, 0.0, 1.0]
    u = ctl.flc(p, e, np.zeros_like(e))[0, :, 0]
    assert u[0] > 0.3 and abs(u[1]) < 1e-9 and u[2] < -0.3
    np.testing.assert_allclose(u[0], -u[2])


def test_flc_matches_fis_reference_evaluator():
    from gfstool.fis.reference import evaluate_scalar

    spec = ctl.axis_fis_spec()
    p = ctl.decode_theta(ctl.default_theta()[None])
    k_e, k_de, k_u = ctl.SCALES[0]
    for e, de in [(0.3, -0.1), (-0.8, 0.4), (0.05, 0.02)]:
        E = np.zeros((1, 1, 4))
        D = np.zeros((1, 1, 4))
        E[0, 0, 0], D[0, 0, 0] = e, de
        y = ctl.flc(p, E, D)[0, 0, 0]
        ref = evaluate_scalar(spec, np.array([e * k_e, de * k_de]))[0] * k_u
        assert abs(y - ref) < 0.01


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-3, 3, allow_nan=False), min_size=ctl.N_THETA, max_size=ctl.N_THETA))
def test_decode_theta_always_valid(values):
    th = np.array(values)[None]
    before = th.copy()
    p = ctl.decode_theta(th)
    np.testing.assert_array_equal(th, before)
    for mf in (p.e_mf, p.de_mf, p.u_mf):
        assert np.all(np.diff(mf, axis=-1) >= 0)
        assert np.all(mf[..., 2] - mf[..., 0] >= 1e-3 - 1e-12)
        assert np.all((mf >= -1) & (mf <= 1))


def test_theta_layout():
    assert len(ctl.THETA_NAMES) == ctl.N_THETA == 192
    lo, hi = ctl.theta_bounds()
    th = ctl.default_theta()
    assert np.all((th >= lo) & (th <= hi))
    assert ctl.THETA_NAMES[0] == "x.k_e" and ctl.THETA_NAMES[3] == "x.e.N.a"
    with pytest.raises(SimulationError):
        ctl.decode_theta(np.zeros((1, 5)))


def test_pid_lands_on_static_pad_seeded():
    res = simulate(LandingConfig(), "pid", [("static", 1), ("static", 2)])
    m = res.metrics
    assert m["success"].all()
    assert np.all(m["offset"] < 0.1)              # thesis: < 5 cm; we allow 10 cm per run
    assert np.all((m["time"] > 5) & (m["time"] < 40))
    assert res.sequence(0, 0) == ["ARM", "TRACK", "APPROACH", "LAND", "LANDED"]
    again = simulate(LandingConfig(), "pid", [("static", 1), ("static", 2)])
    np.testing.assert_array_equal(again.metrics["offset"], m["offset"])


def test_evaluate_batched_shapes_and_consistency():
    th = np.stack([ctl.default_theta(), ctl.default_theta()])
    out = evaluate(th, seeds=[1], kinds=["static"])
    assert set(out) >= {"cost", "success_rate", "offset", "time", "effort", "track_losses", "aborts"}
    assert all(v.shape == (2,) for v in out.values())
    assert out["cost"][0] == out["cost"][1]       # identical individuals, common random numbers
    assert out["success_rate"][0] == 1.0
    with pytest.raises(SimulationError):
        evaluate(np.full((1, ctl.N_THETA), np.nan), seeds=[1], kinds=["static"])


def test_spec_file_matches_defaults_and_rejects_unknown_keys(tmp_path):
    from pathlib import Path

    from gfstool.errors import SpecError
    from gfstool.cases.landing.model import load_landing

    root = Path(__file__).resolve().parents[3]
    cfg = load_landing(root / "specs" / "landing.yaml", key="landing")
    ref = LandingConfig()
    for part in ("vehicle", "pad", "camera", "imu", "filter", "mission", "pid", "cost"):
        assert getattr(cfg, part) == getattr(ref, part), part
    assert cfg.scenarios == ref.scenarios
    np.testing.assert_allclose(cfg.fuzzy.theta, ref.fuzzy.theta)
    assert (cfg.dt, cfg.camera_every, cfg.control_every) == (ref.dt, ref.camera_every, ref.control_every)
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenarios: {}\nmission:\n  cov_enter: 0.01\n  cov_entr: 0.02\n")
    with pytest.raises(SpecError, match=r"bad.yaml:4: mission.cov_entr"):
        load_landing(bad)
