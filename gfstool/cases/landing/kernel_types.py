"""What travels into and out of the landing kernel (``kernel.run_batch``): named tuples, which numba passes as
records (fields by name, no index constants), and ``kernel_settings``, which builds the settings from a
``LandingConfig``. Plain Python: the kernel's numba code is all in ``kernel.py`` (one cache stamp)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class KernelSettings(NamedTuple):
    """Every constant of one batch (units as in the ``LandingConfig`` parameter classes they come from)."""

    # vehicle (vehicle.VehicleParams)
    tau_xy: float
    tau_z: float
    ki_xy: float
    ki_z: float
    tau_att: float
    a_max_xy: float
    a_max_up: float
    a_max_down: float
    tilt_max: float
    v_max_xy: float
    v_max_up: float
    v_max_down: float
    yaw_rate_max: float
    k_drag: float
    i_max: float
    # pad (platform.PadParams)
    pad_radius: float
    pad_height: float
    tag_size: float
    # camera (camera.CameraParams)
    cam_width: float
    cam_height: float
    f: float
    cx: float
    cy: float
    pixel_noise: float
    min_area: float
    tag_range: float
    tag_noise: float
    tag_noise_rel: float
    tag_yaw_noise: float
    # IMU (camera.ImuParams)
    att_noise: float
    yaw_noise: float
    accel_noise: float
    # filter (kalman.FilterParams)
    accel_psd: float
    v0: float
    gate: float
    # mission (mission.MissionParams)
    arm_time: float
    search_alt: float
    wp_gain: float
    wp_speed: float
    cov_enter: float
    cov_hold: float
    seek_timeout: float
    approach_alt: float
    prox_xy: float
    prox_v: float
    land_target: float
    cutoff: float
    lost_timeout: float
    cov_abort: float
    commit_alt: float
    max_retries: float
    t_max: float
    # the run (LandingConfig)
    dt: float  # s, physics step
    gear: float
    loss_gap: float
    pid_i_max: float
    seg_dt: float  # s, the pad's yaw-rate segments
    T: int  # physics steps
    camera_every: int  # physics steps per camera frame
    control_every: int  # physics steps per control step
    est_filter: bool  # the controller flies on the filter's estimate (else the raw measurement)
    fuzzy: bool  # FLC (else PID)
    record: bool  # fill the trajectory rows of ``KernelOutputs``


class KernelDraws(NamedTuple):
    """The S scenarios' start, GPS error and pad motion draws (``sim.Draws``, contiguous float64); their wind
    and sensor noise travel beside them as ``sim.SensorDraws`` (a tuple in a tuple cannot enter a prange)."""

    p0: np.ndarray  # (S, 3)
    psi0: np.ndarray  # (S,)
    gps: np.ndarray  # (S, 2)
    speed: np.ndarray  # (S,) pad speed
    head0: np.ndarray  # (S,) pad heading at t = 0
    yaw_rates: np.ndarray  # (S, n_seg)


class KernelControl(NamedTuple):
    """The controllers: PID gains per scenario, the P individuals' FLC rows (placeholders for the PID)."""

    u_max: np.ndarray  # (4,) output limits (vx, vy, vz, yaw rate)
    gains: np.ndarray  # (S, 4, 3) PID (kp, ki, kd) per axis
    scales: np.ndarray  # (P, 4, 3) FLC k_e, k_de, k_u per axis
    ip: np.ndarray  # (P, 4, 10, 4) FLC input MF rows per axis (error terms, then rate terms)
    op: np.ndarray  # (P, 4, 5, 4) FLC output MF rows per axis
    cons: np.ndarray  # (25, 1) int64 rule consequents (table 4.1)


class KernelOutputs(NamedTuple):
    """Filled per run n: out_f (N, 3) offset, t_land, effort; out_i (N, 6) success, landed, losses, retries,
    final mode, control steps; mode_log (n_ctrl, N); rec (9, n_ctrl, N, 3) and rec_b (2, n_ctrl, N) trajectory
    rows when recording (else (9, 1, 1, 3) / (2, 1, 1) placeholders)."""

    out_f: np.ndarray
    out_i: np.ndarray
    mode_log: np.ndarray
    rec: np.ndarray
    rec_b: np.ndarray


def kernel_settings(cfg, *, seg_dt: float, T: int, estimate: str = "filter", controller: str = "fuzzy",
                    record: bool = False) -> KernelSettings:
    """A ``LandingConfig`` and the run's choices -> ``KernelSettings``."""
    vp, pp, cp, ip, fp, mp = cfg.vehicle, cfg.pad, cfg.camera, cfg.imu, cfg.filter, cfg.mission
    vals = [vp.tau_xy, vp.tau_z, vp.ki_xy, vp.ki_z, vp.tau_att, vp.a_max_xy, vp.a_max_up, vp.a_max_down, vp.tilt_max,
            vp.v_max_xy, vp.v_max_up, vp.v_max_down, vp.yaw_rate_max, vp.k_drag, vp.i_max,
            pp.radius, pp.height, pp.tag_size,
            cp.width, cp.height, cp.f, cp.cx, cp.cy, cp.pixel_noise, cp.min_area, cp.tag_range, cp.tag_noise,
            cp.tag_noise_rel, cp.tag_yaw_noise,
            ip.att_noise, ip.yaw_noise, ip.accel_noise,
            fp.accel_psd, fp.v0, fp.gate,
            mp.arm_time, mp.search_alt, mp.wp_gain, mp.wp_speed, mp.cov_enter, mp.cov_hold, mp.seek_timeout,
            mp.approach_alt, mp.prox_xy, mp.prox_v, mp.land_target, mp.cutoff, mp.lost_timeout, mp.cov_abort,
            mp.commit_alt, mp.max_retries, mp.t_max,
            cfg.dt, cfg.gear, cfg.loss_gap, cfg.pid.i_max, seg_dt]
    return KernelSettings(*(float(v) for v in vals), int(T), int(cfg.camera_every), int(cfg.control_every),
                          estimate == "filter", controller == "fuzzy", bool(record))
