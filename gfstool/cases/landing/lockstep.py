"""The landing simulation's numpy path (``simulate(..., backend='numpy')``): the lockstep array reference, in
which every one of the N = P S runs advances one step per array operation (run n = p S + s). The fused numba
kernel (``gfstool.cases.landing.kernel``) computes the same model one run per thread; the two agree to rounding
(tests/cases/landing/test_landing_fast.py). The vehicle goes through ``veh.step`` here, which is where the RotorPy
bridge (``gfstool.cases.landing.rotorpy_bridge.flown_with``) swaps in its own vehicle model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gfstool.cases.landing import camera as cam
from gfstool.cases.landing import kalman as kf
from gfstool.cases.landing import mission as msm
from gfstool.cases.landing import platform as plat
from gfstool.cases.landing import vehicle as veh
from gfstool.cases.landing.controllers import FuzzyParams, flc, pid
from gfstool.cases.landing.frames import cam_to_world
from gfstool.cases.landing.sim import TRAJ_KEYS, Draws, LandingConfig, LandingResult, n_ticks
from gfstool.cases.landing.vehicle import G


def _wp_velocity(mp: msm.MissionParams, p: np.ndarray, target: np.ndarray) -> np.ndarray:
    v = mp.wp_gain * (target - p)
    h = np.hypot(v[:, 0], v[:, 1])
    v[:, :2] *= np.minimum(1.0, mp.wp_speed / np.maximum(h, 1e-12))[:, None]
    v[:, 2] = np.clip(v[:, 2], -1.0, 1.0)
    return v


class _Lockstep(NamedTuple):
    """The numpy path's constants for N = P S runs in lockstep (run n = p S + s; ``si (N,)`` its scenario)."""

    cfg: LandingConfig
    controller: str
    est: str               # 'raw' / 'filter' error source
    P: int
    S: int
    si: np.ndarray         # (N,)
    dr: Draws
    motion: plat.PadMotion  # per run
    flc_p: FuzzyParams | None
    gains_n: np.ndarray | None  # (N, 4, 3) PID gains per run
    u_max: np.ndarray      # (4,)
    kf_mats: tuple         # kalman.transition: F (6, 6), Gu (6, 3), Q (6, 6)

    @staticmethod
    def build(cfg, controller, est, dr, P, S, flc_p, gains, u_max) -> "_Lockstep":
        si = np.tile(np.arange(S), P)
        motion = plat.PadMotion(dr.motion.speed[si], dr.motion.heading0[si], dr.motion.yaw_rates[si],
                                dr.motion.seg_dt)
        return _Lockstep(cfg, controller, est, P, S, si, dr, motion, flc_p, None if gains is None else gains[si],
                         u_max, kf.transition(cfg.dt, cfg.filter.accel_psd))


@dataclass
class _Runs:
    """The numpy path's state of the N runs between steps (leading axis N)."""

    x: veh.VehicleState
    pad: plat.PadState
    fs: kf.FilterState
    ms: msm.MissionState
    acc_true: np.ndarray   # (N, 3) m/s^2 over the last physics step
    att_prev: np.ndarray   # (N, 3) rad
    last_meas: np.ndarray  # (N,) s of the last vision or tag measurement
    # raw error memory (thesis PID: error, rate and integral updated when a measurement arrives)
    raw_e: np.ndarray      # (N, 4)
    raw_de: np.ndarray     # (N, 4)
    raw_t: np.ndarray      # (N,) s
    ie: np.ndarray         # (N, 4)
    yaw_e: np.ndarray      # (N,) rad, yaw_de (N,) rad/s, yaw_t (N,) s: the last tag's relative yaw
    yaw_de: np.ndarray
    yaw_t: np.ndarray
    v_sp: np.ndarray       # (N, 3) m/s velocity set-point, r_sp (N,) rad/s yaw rate
    r_sp: np.ndarray
    done: np.ndarray       # (N,) bool, and the outcome: success, landed, offset m, t_land s, effort, losses
    success: np.ndarray
    landed: np.ndarray
    offset: np.ndarray
    t_land: np.ndarray
    effort: np.ndarray
    losses: np.ndarray
    was_lost: np.ndarray
    vis_ok: np.ndarray     # (N,) bool, vis_r / tag_r (N, 3) m: the last camera frame's measurements
    tag_ok: np.ndarray
    vis_r: np.ndarray
    tag_r: np.ndarray

    @staticmethod
    def initial(c: _Lockstep) -> "_Runs":
        N, si, dr = c.P * c.S, c.si, c.dr
        x = veh.initial_state(dr.p0[si], dr.psi0[si])
        nan, inf, zeros = np.full(N, np.nan), np.full(N, -np.inf), np.zeros(N, dtype=bool)
        return _Runs(x, plat.initial_pad(c.cfg.pad, c.motion), kf.initial_filter(N), msm.initial_mission(N),
                     np.zeros((N, 3)), np.stack([x.roll, x.pitch, x.psi], axis=1), inf.copy(),
                     np.zeros((N, 4)), np.zeros((N, 4)), inf.copy(), np.zeros((N, 4)), np.zeros(N), np.zeros(N),
                     inf.copy(), np.zeros((N, 3)), np.zeros(N), zeros.copy(), zeros.copy(), zeros.copy(), nan.copy(),
                     nan.copy(), np.zeros(N), np.zeros(N, dtype=np.int64), zeros.copy(), zeros.copy(), zeros.copy(),
                     np.zeros((N, 3)), np.zeros((N, 3)))


def _land(c: _Lockstep, r: _Runs, mask: np.ndarray, t: float, drop: np.ndarray) -> None:
    """Touchdown of the runs in ``mask`` after a free fall of ``drop (N,)`` s from time t s."""
    if not np.any(mask):
        return
    x, pad = r.x, r.pad
    rel = x.p[:, :2] - pad.p[:, :2] + (x.v[:, :2] - pad.v[:, :2]) * drop[:, None]
    off = np.hypot(rel[:, 0], rel[:, 1])
    r.offset[mask] = off[mask]
    r.t_land[mask] = t + drop[mask]
    r.landed[mask] = True
    r.success[mask] = off[mask] <= c.cfg.pad.radius
    r.done[mask] = True
    r.ms = msm.touchdown(r.ms, mask, t)


def _camera_frame(c: _Lockstep, r: _Runs, imu, att: np.ndarray, t: float, j: int) -> None:
    """Camera frame j at t s: blob vision, AprilTag, filter update, raw error memory."""
    cfg, si, sensors, x, pad = c.cfg, c.si, c.dr.sensors, r.x, r.pad
    cp, pp = cfg.camera, cfg.pad
    M = cam_to_world(x.roll, x.pitch, x.psi)
    vis = cam.vision_measure(cp, 2 * pp.radius, pp.radius, x.p, M, imu.att, pad.p, sensors.cam_noise[si, j],
                             sensors.cam_drop[si, j], cfg.imu.att_noise)
    tag = cam.tag_measure(cp, pp.tag_size, x.p, M, att, imu.att, pad.p, pad.heading, sensors.tag_noise[si, j])
    vis_ok, tag_ok = vis.valid & ~r.done, tag.valid & ~r.done
    r.vis_ok, r.tag_ok = vis_ok, tag_ok
    r.vis_r, r.tag_r = vis.r, tag.r
    r.fs = kf.update(r.fs, tag.r, tag.sigma, tag_ok, cfg.filter)
    r.fs = kf.update(r.fs, vis.r, vis.sigma, vis_ok, cfg.filter)
    got = vis_ok | tag_ok
    if np.any(got):
        raw_e, raw_t = r.raw_e, r.raw_t
        z = np.where(tag_ok[:, None], tag.r, vis.r)
        e_new = np.stack([-z[:, 0], -z[:, 1], -z[:, 2], raw_e[:, 3]], axis=1)  # z slot: height above pad
        fresh = got & np.isfinite(raw_t)
        gap = np.where(fresh, t - raw_t, 1.0)
        r.raw_de[:, :3] = np.where(fresh[:, None], (e_new[:, :3] - raw_e[:, :3]) / gap[:, None], r.raw_de[:, :3])
        flying = (r.ms.mode == msm.APPROACH) | (r.ms.mode == msm.LAND)
        if c.est == "raw":
            acc = flying & fresh
            r.ie[:, :2] += np.where(acc[:, None], 0.5 * (e_new[:, :2] + raw_e[:, :2]) * gap[:, None], 0.0)
        raw_e[:, :3] = np.where(got[:, None], e_new[:, :3], raw_e[:, :3])
        r.raw_t = np.where(got, t, raw_t)
        r.last_meas = np.where(got, t, r.last_meas)
    if np.any(tag_ok):
        fresh = tag_ok & np.isfinite(r.yaw_t)
        r.yaw_de = np.where(fresh, (tag.yaw_rel - r.yaw_e) / np.where(fresh, t - r.yaw_t, 1.0), r.yaw_de)
        r.yaw_e = np.where(tag_ok, tag.yaw_rel, r.yaw_e)
        r.yaw_t = np.where(tag_ok, t, r.yaw_t)


def _control_step(c: _Lockstep, r: _Runs, t: float) -> np.ndarray:
    """Control step at t s: mission state machine, guidance, PID / FLC, motor cut-off; -> the filter's
    covariance norm (N,) m (what the trajectory records)."""
    cfg, mp, N, x = c.cfg, c.cfg.mission, c.P * c.S, r.x
    dtc = cfg.dt * cfg.control_every
    fs = r.fs
    r_hat, w_hat = fs.x[:, :3], fs.x[:, 3:]
    cov = kf.cov_norm(fs)
    tracked = fs.init & (t - r.last_meas <= mp.lost_timeout)
    height = -r_hat[:, 2]
    obs = msm.MissionObs(tracked, cov, np.hypot(r_hat[:, 0], r_hat[:, 1]), np.sqrt((w_hat ** 2).sum(1)), height,
                         x.p[:, 2])
    prev_mode = r.ms.mode
    r.ms = msm.step(mp, r.ms, obs, t)
    mode = r.ms.mode
    flying = (mode == msm.APPROACH) | (mode == msm.LAND)
    entering = (mode == msm.APPROACH) & (prev_mode != msm.APPROACH)
    r.ie[entering] = 0.0
    v_sp = np.zeros((N, 3))
    r_sp = np.zeros(N)
    trk = mode == msm.TRACK
    if np.any(trk):
        # SEEK: fly to the rover's reported position; once the filter tracks the pad, to its estimate
        goal = np.where(tracked[:, None], x.p[:, :2] + r_hat[:, :2], r.pad.p[:, :2] + c.dr.gps[c.si])
        wp = np.concatenate([goal, np.full((N, 1), mp.search_alt)], axis=1)
        v_sp = np.where(trk[:, None], _wp_velocity(mp, x.p, wp), v_sp)
    ab = mode == msm.ABORT
    if np.any(ab):
        hold = np.concatenate([x.p[:, :2], np.full((N, 1), mp.search_alt)], axis=1)
        v_sp = np.where(ab[:, None], _wp_velocity(mp, x.p, hold), v_sp)
    if np.any(flying):
        z_ref = np.where(mode == msm.APPROACH, mp.approach_alt, mp.land_target)
        if c.est == "filter":
            e = np.stack([-r_hat[:, 0], -r_hat[:, 1], height - z_ref, r.yaw_e], axis=1)
            de = np.stack([-w_hat[:, 0], -w_hat[:, 1], -w_hat[:, 2], r.yaw_de], axis=1)
            r.ie[:, :2] += np.where(flying[:, None], e[:, :2] * dtc, 0.0)
        else:
            e = np.concatenate([r.raw_e[:, :2], (r.raw_e[:, 2] - z_ref)[:, None], r.yaw_e[:, None]], axis=1)
            de = np.concatenate([r.raw_de[:, :3], r.yaw_de[:, None]], axis=1)
        if c.controller == "pid":
            ie_c = np.clip(r.ie, -cfg.pid.i_max, cfg.pid.i_max)
            u = pid(c.gains_n, e, ie_c, de, c.u_max)
        else:
            u = flc(c.flc_p, e.reshape(c.P, c.S, 4), de.reshape(c.P, c.S, 4)).reshape(N, 4)
            u = np.clip(u, -c.u_max, c.u_max)
        v_sp = np.where(flying[:, None], u[:, :3], v_sp)
        r_sp = np.where(flying, u[:, 3], r_sp)
        r.effort += np.where(flying, (u[:, :3] ** 2).sum(1) * dtc, 0.0)
        h_est = height if c.est == "filter" else r.raw_e[:, 2]
        cut = (mode == msm.LAND) & (h_est <= mp.cutoff) & ~r.done
        if np.any(cut):
            h_gear = np.maximum(x.p[:, 2] - cfg.gear - r.pad.p[:, 2], 0.0)
            vz = x.v[:, 2] - r.pad.v[:, 2]
            drop = (vz + np.sqrt(vz * vz + 2 * G * h_gear)) / G
            _land(c, r, cut, t, drop)
    r.v_sp, r.r_sp = v_sp, r_sp
    lost_now = flying & (t - r.last_meas > cfg.loss_gap)  # per run: reset whenever not flying
    r.losses += lost_now & ~r.was_lost
    r.was_lost = lost_now
    failed = (r.ms.mode == msm.FAILED) & ~r.done
    r.done |= failed
    return cov


def _record_row(traj: dict, kc: int, r: _Runs, att: np.ndarray, cov: np.ndarray, logged_final: np.ndarray) -> None:
    """Control step kc into ``traj``: rows up to and including each run's terminal row (NaN / False after)."""
    N = r.done.shape[0]
    lv = ~logged_final
    lv3 = lv[:, None]
    nan3 = np.full((N, 3), np.nan)
    traj["p_vehicle"][kc] = np.where(lv3, r.x.p, nan3)
    traj["p_pad"][kc] = np.where(lv3, r.pad.p, nan3)
    traj["r_est"][kc] = np.where(lv3 & r.fs.init[:, None], r.fs.x[:, :3], nan3)
    traj["r_true"][kc] = np.where(lv3, r.pad.p - r.x.p, nan3)
    traj["v_sp"][kc] = np.where(lv3, r.v_sp, nan3)
    traj["att"][kc] = np.where(lv3, att, nan3)
    traj["z_vision"][kc] = np.where(lv3 & r.vis_ok[:, None], r.vis_r, nan3)
    traj["z_tag"][kc] = np.where(lv3 & r.tag_ok[:, None], r.tag_r, nan3)
    traj["vision"][kc] = r.vis_ok & lv
    traj["tag"][kc] = r.tag_ok & lv
    traj["cov"][kc] = np.where(lv & r.fs.init, cov, np.nan)
    logged_final |= r.done


def _physics(c: _Lockstep, r: _Runs, att: np.ndarray, k: int, t: float) -> None:
    """Physics step k at t s: vehicle (``vehicle.step``), pad (``platform.step_pad``), gear contact."""
    cfg, dt = c.cfg, c.cfg.dt
    r.att_prev = att
    v_old = r.x.v
    r.x = veh.step(cfg.vehicle, r.x, r.v_sp, r.r_sp, c.dr.sensors.wind[c.si, k], dt, active=~r.done)
    r.acc_true = (r.x.v - v_old) / dt
    r.pad = plat.step_pad(r.pad, c.motion, t, dt)
    contact = (r.ms.mode == msm.LAND) & ~r.done & (r.x.p[:, 2] - cfg.gear - r.pad.p[:, 2] <= 0.0)
    _land(c, r, contact, t + dt, np.zeros(r.done.shape[0]))


def _simulate_numpy(c: _Lockstep, scenarios: list, record: bool) -> LandingResult:
    """The lockstep array reference: every run advances one step per array operation."""
    cfg, si, P, S = c.cfg, c.si, c.P, c.S
    N = P * S
    dt, ce, ke = cfg.dt, cfg.camera_every, cfg.control_every
    T = n_ticks(cfg)
    r = _Runs.initial(c)
    bias = c.dr.sensors.imu_bias[si]
    n_ctrl = (T - 1) // ke + 1
    mode_log = np.full((n_ctrl, N), msm.FAILED, dtype=np.int8)
    t_ctrl = np.arange(n_ctrl) * (dt * ke)
    if record:
        traj = {k: np.full((n_ctrl, N, 3), np.nan) for k in TRAJ_KEYS}
        traj.update({k: np.zeros((n_ctrl, N), dtype=bool) for k in ("vision", "tag")})
        traj["cov"] = np.full((n_ctrl, N), np.nan)
        logged_final = np.zeros(N, dtype=bool)
    F, Gu, Q = c.kf_mats
    kc = 0
    for k in range(T):
        t = k * dt
        att = np.stack([r.x.roll, r.x.pitch, r.x.psi], axis=1)
        imu = cam.imu_measure(cfg.imu, att, r.att_prev, r.acc_true, bias, c.dr.sensors.imu_noise[si, k], dt)
        if k > 0:
            r.fs = kf.predict(r.fs, F, Gu, Q, imu.accel)
        if k % ce == 0:
            _camera_frame(c, r, imu, att, t, k // ce)
        if k % ke == 0:
            cov = _control_step(c, r, t)
            mode_log[kc] = r.ms.mode
            if record:
                _record_row(traj, kc, r, att, cov, logged_final)
            kc += 1
            if np.all(r.done):
                break
        _physics(c, r, att, k, t)
    unfinished = ~r.done
    ms = r.ms
    if np.any(unfinished):  # horizon reached
        ms = msm.MissionState(np.where(unfinished, msm.FAILED, ms.mode).astype(np.int8), ms.t_enter,
                              ms.cov_since, ms.retries)
        mode_log[kc - 1] = ms.mode
    shape = (P, S)
    metrics = {
        "success": r.success.reshape(shape), "landed": r.landed.reshape(shape), "offset": r.offset.reshape(shape),
        "time": r.t_land.reshape(shape), "effort": r.effort.reshape(shape), "track_losses": r.losses.reshape(shape),
        "aborts": ms.retries.reshape(shape), "final_mode": ms.mode.astype(np.int64).reshape(shape),
    }
    out_traj = None
    if record:
        out_traj = {k: v[:kc].reshape((kc, P, S) + v.shape[2:]) for k, v in traj.items()}
    return LandingResult(metrics, mode_log[:kc].reshape(kc, P, S), t_ctrl[:kc], scenarios, out_traj)
