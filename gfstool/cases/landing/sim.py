"""Batched Monte Carlo precision landings (thesis chapter 4) and the GA entry point ``evaluate``.

One run = one (controller parameters, scenario) pair; ``simulate`` advances N = P * S runs in lockstep
(population-major: run n = p * S + s). Rates (see docs/landing.md): physics, IMU and filter prediction at
``1 / dt`` = 60 Hz (the velocity loop's fastest time constant, tau_att = 0.08 s, is ~5 steps); camera and tag at
30 Hz (every 2nd step; a typical camera frame rate); mission logic and controllers at 20 Hz (every 3rd step, the
thesis author's ROS control loop rate).

Touchdown: in LAND the motors are cut when the estimated camera height above the pad falls below ``cutoff``; the
vehicle then falls freely from its true height (keeping its horizontal velocity) onto the deck, or touches down
earlier if its gear reaches the deck first. Success = the vehicle centre is within the pad radius at contact.

Scenario randomness: each (kind, seed) pair draws everything (start position, GPS error, rover motion, wind,
sensor noise) from its own ``SeedSequence([seed, crc32(kind)])``, so every individual of a population sees the
same scenario realisations (common random numbers) and results do not depend on batch composition.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np

from gfstool.errors import SimulationError
from gfstool.cases.landing import camera as cam
from gfstool.cases.landing import kalman as kf
from gfstool.cases.landing import mission as msm
from gfstool.cases.landing import platform as plat
from gfstool.cases.landing import vehicle as veh
from gfstool.cases.landing.frames import cam_to_world
from gfstool.cases.landing.controllers import FuzzyParams, PidParams, decode_theta, flc, pid
from gfstool.cases.landing.vehicle import G


@dataclass(frozen=True)
class ScenarioParams:
    """One scenario family: rover motion, wind (mean m/s, gust std m/s, gust correlation s), start distance range
    from the pad (m), and the std of the rover's reported (GPS) position error (m, per horizontal axis)."""

    motion: plat.MotionParams = field(default_factory=plat.MotionParams)
    wind_mean: tuple = (0.0, 0.0, 0.0)
    gust_std: float = 0.0
    gust_tau: float = 2.0
    start_dist: tuple = (4.0, 8.0)
    gps_error: float = 0.5


def default_scenarios() -> dict[str, ScenarioParams]:
    return {
        "static": ScenarioParams(plat.MotionParams(kind="static")),
        "moving": ScenarioParams(plat.MotionParams(kind="straight", speed=0.1)),
        "uncertain": ScenarioParams(plat.MotionParams(kind="uncertain", speed_max=0.3, turns=True),
                                    wind_mean=(0.5, 0.0, 0.0), gust_std=0.5),
    }


@dataclass(frozen=True)
class CostParams:
    """GA cost per run: ``offset / radius`` if landed on the pad else ``fail``, plus ``w_time t_land / t_max``
    (t_max if not landed) plus ``w_effort effort``; ``evaluate`` averages it over scenarios."""

    fail: float = 3.0
    w_time: float = 0.5
    w_effort: float = 0.01


@dataclass(frozen=True)
class LandingConfig:
    """Everything a landing simulation needs (compiled from specs/landing.yaml by ``gfstool.cases.landing.spec``)."""

    vehicle: veh.VehicleParams = field(default_factory=veh.VehicleParams)
    pad: plat.PadParams = field(default_factory=plat.PadParams)
    camera: cam.CameraParams = field(default_factory=cam.CameraParams)
    imu: cam.ImuParams = field(default_factory=cam.ImuParams)
    filter: kf.FilterParams = field(default_factory=kf.FilterParams)
    mission: msm.MissionParams = field(default_factory=msm.MissionParams)
    scenarios: dict = field(default_factory=default_scenarios)
    pid: PidParams = field(default_factory=PidParams)
    fuzzy: FuzzyParams = field(default_factory=FuzzyParams)
    cost: CostParams = field(default_factory=CostParams)
    dt: float = 1.0 / 60.0
    camera_every: int = 2
    control_every: int = 3
    gear: float = 0.1             # m, camera (vehicle centre) height above the landing gear
    loss_gap: float = 0.2         # s without any measurement in APPROACH/LAND counts as one track loss


class SensorDraws(NamedTuple):
    """Per-scenario wind and sensor noise (leading axis S; T physics steps, F camera frames); the fused kernel
    takes the same tuple (arrays made contiguous) beside ``kernel.KernelDraws``."""

    wind: np.ndarray        # (S, T, 3)
    imu_noise: np.ndarray   # (S, T, 9)
    imu_bias: np.ndarray    # (S, 3)
    cam_noise: np.ndarray   # (S, F, 3)
    cam_drop: np.ndarray    # (S, F) bool
    tag_noise: np.ndarray   # (S, F, 4)


class Draws(NamedTuple):
    """Per-scenario random draws (leading axis S)."""

    p0: np.ndarray          # (S, 3) vehicle start
    psi0: np.ndarray        # (S,)
    gps: np.ndarray         # (S, 2) reported rover position error
    motion: plat.PadMotion
    sensors: SensorDraws
    moving: np.ndarray      # (S,) bool: pad moves (PID uses its moving-pad gains)


def n_ticks(cfg: LandingConfig) -> int:
    return int(np.ceil(cfg.mission.t_max / cfg.dt)) + 1


def draw_scenarios(cfg: LandingConfig, scenarios: Sequence[tuple[str, int]]) -> Draws:
    """Draw the random realisation of each ``(kind, seed)`` scenario."""
    T = n_ticks(cfg)
    nf = T // cfg.camera_every + 1
    out: dict[str, list] = {k: [] for k in Draws._fields + SensorDraws._fields}
    motions = []
    for kind, seed in scenarios:
        if kind not in cfg.scenarios:
            raise SimulationError(f"unknown landing scenario {kind!r}; known: {', '.join(cfg.scenarios)}")
        sp: ScenarioParams = cfg.scenarios[kind]
        r_start, r_motion, r_wind, r_sens = (np.random.default_rng(s) for s in
                                             np.random.SeedSequence([int(seed), zlib.crc32(kind.encode())]).spawn(4))
        d = r_start.uniform(*sp.start_dist)
        ang = r_start.uniform(-np.pi, np.pi)
        out["p0"].append([d * np.cos(ang), d * np.sin(ang), 0.0])
        out["psi0"].append(r_start.uniform(-np.pi, np.pi))
        out["gps"].append(r_start.normal(0.0, sp.gps_error, 2))
        motions.append(plat.draw_motion(sp.motion, r_motion, cfg.mission.t_max))
        out["wind"].append(veh.wind_series(r_wind, T, cfg.dt, np.asarray(sp.wind_mean, float), sp.gust_std,
                                           sp.gust_tau))
        out["imu_noise"].append(r_sens.standard_normal((T, 9)))
        out["imu_bias"].append(r_sens.normal(0.0, cfg.imu.accel_bias, 3))
        out["cam_noise"].append(r_sens.standard_normal((nf, 3)))
        out["cam_drop"].append(r_sens.random(nf) < cfg.camera.dropout)
        out["tag_noise"].append(r_sens.standard_normal((nf, 4)))
        out["moving"].append(sp.motion.kind != "static")
    arrays = {k: np.array(v) for k, v in out.items() if k not in ("motion", "sensors")}
    sensors = SensorDraws(*(arrays.pop(k) for k in SensorDraws._fields))
    return Draws(motion=plat.stack_motions(motions), sensors=sensors, **arrays)


@dataclass
class LandingResult:
    """Metrics (P, S): success, landed (bool), offset (m, NaN if not landed), time (s, NaN if not landed),
    effort (m^2/s: integral of |v_sp|^2 in APPROACH and LAND), track_losses, aborts (int), final_mode (int).
    ``mode_log (T_c, P, S)`` int8 mode at every control step; ``traj`` (if recorded) arrays (T_c, P, S, ...)."""

    metrics: dict
    mode_log: np.ndarray
    t_control: np.ndarray
    scenarios: list
    traj: dict | None = None

    def sequence(self, p: int = 0, s: int = 0) -> list[str]:
        """Modes visited by run (p, s), e.g. ['ARM', 'TRACK', 'APPROACH', 'LAND', 'LANDED']."""
        return msm.sequence(self.mode_log[:, p, s])


def _wp_velocity(mp: msm.MissionParams, p: np.ndarray, target: np.ndarray) -> np.ndarray:
    v = mp.wp_gain * (target - p)
    h = np.hypot(v[:, 0], v[:, 1])
    v[:, :2] *= np.minimum(1.0, mp.wp_speed / np.maximum(h, 1e-12))[:, None]
    v[:, 2] = np.clip(v[:, 2], -1.0, 1.0)
    return v


#: trajectory keys of ``LandingResult.traj`` (float (T_c, P, S, 3) unless noted)
TRAJ_KEYS = ("p_vehicle", "p_pad", "r_est", "r_true", "v_sp", "att", "z_vision", "z_tag")


def simulate(cfg: LandingConfig, controller: str, scenarios: Sequence[tuple[str, int]],
             theta: np.ndarray | None = None, record: bool = False, estimate: str | None = None,
             draws: Draws | None = None, backend: str = "fast") -> LandingResult:
    """Run P x S landings. ``controller`` 'pid' (P = 1) or 'fuzzy' (``theta (P, N_THETA)``, default: the
    config's hand-tuned FLC). ``estimate`` overrides the controller's 'raw' / 'filter' error source.

    ``backend``: 'fast' (the fused numba kernel, ``gfstool.cases.landing.kernel``) or 'numpy' (the lockstep array
    reference). Both give the same results to rounding (tests/cases/landing/test_landing_fast.py)."""
    if backend not in ("fast", "numpy"):
        raise SimulationError(f"backend must be 'fast' or 'numpy', got {backend!r}")
    if controller not in ("pid", "fuzzy"):
        raise SimulationError(f"controller must be 'pid' or 'fuzzy', got {controller!r}")
    scenarios = list(scenarios)
    S = len(scenarios)
    if S == 0:
        raise SimulationError("no scenarios to simulate")
    dr = draws if draws is not None else draw_scenarios(cfg, scenarios)
    flc_p = gains = None
    if controller == "fuzzy":
        th = cfg.fuzzy.theta[None] if theta is None else np.atleast_2d(theta)
        flc_p = decode_theta(th)
        P = th.shape[0]
        u_max = np.array(cfg.fuzzy.u_max)
        est = estimate or cfg.fuzzy.estimate
    else:
        P = 1
        gains = np.stack([cfg.pid.gains(bool(m)) for m in dr.moving])  # (S, 4, 3)
        u_max = np.array(cfg.pid.u_max)
        est = estimate or cfg.pid.estimate
    if est not in ("raw", "filter"):
        raise SimulationError(f"estimate must be 'raw' or 'filter', got {est!r}")
    if backend == "fast":
        return _simulate_fast(cfg, controller, scenarios, dr, P, flc_p, gains, est, record)
    return _simulate_numpy(_Lockstep.build(cfg, controller, est, dr, P, S, flc_p, gains, u_max), scenarios,
                           record)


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


def _simulate_fast(cfg: LandingConfig, controller: str, scenarios: list, dr: Draws, P: int, flc_p, gains,
                   est: str, record: bool) -> LandingResult:
    """The fused numba kernel (``gfstool.cases.landing.kernel``) on the same draws as the numpy path."""
    from gfstool.fis.fast import fast_structure, table_ok
    from gfstool.cases.landing import kernel
    from gfstool.cases.landing.controllers import axis_fis, fis_rows

    S = len(scenarios)
    N = P * S
    T = n_ticks(cfg)
    n_ctrl = (T - 1) // cfg.control_every + 1
    st = kernel.kernel_settings(cfg, seg_dt=float(dr.motion.seg_dt), T=T, estimate=est, controller=controller,
                                record=record)
    fis = axis_fis()
    if not table_ok(fis):  # the axis FIS is fixed (controllers.axis_fis_spec): a classic grid-centroid Mamdani
        raise SimulationError("the landing FLC's FIS is not one fis_eval_table evaluates")
    c = np.ascontiguousarray
    if controller == "fuzzy":
        ip, op = fis_rows(flc_p.e_mf, flc_p.de_mf, flc_p.u_mf)
        ctl = kernel.KernelControl(c(cfg.fuzzy.u_max, dtype=float), np.zeros((S, 4, 3)),
                                   c(flc_p.scales, dtype=float), c(ip), c(op), c(fis.cons, dtype=np.int64))
    else:
        ctl = kernel.KernelControl(c(cfg.pid.u_max, dtype=float), c(gains, dtype=float), np.zeros((1, 4, 3)),
                                   np.zeros((1, 4, 10, 4)), np.zeros((1, 4, 5, 4)), c(fis.cons, dtype=np.int64))
    draws = kernel.KernelDraws(c(dr.p0, dtype=float), c(dr.psi0, dtype=float), c(dr.gps, dtype=float),
                               c(dr.motion.speed, dtype=float), c(dr.motion.heading0, dtype=float),
                               c(dr.motion.yaw_rates, dtype=float))
    sensors = SensorDraws(*(c(a) for a in dr.sensors))
    if record:
        rec = np.full((9, n_ctrl, N, 3), np.nan)
        rec_b = np.zeros((2, n_ctrl, N), dtype=np.bool_)
    else:
        rec = np.zeros((9, 1, 1, 3))
        rec_b = np.zeros((2, 1, 1), dtype=np.bool_)
    out = kernel.KernelOutputs(np.zeros((N, 3)), np.zeros((N, 6), dtype=np.int64),
                               np.zeros((n_ctrl, N), dtype=np.int8), rec, rec_b)
    kernel.run_batch(N, S, st, draws, sensors, ctl, fast_structure(fis), out)
    out_f, out_i, mode_log = out.out_f, out.out_i, out.mode_log
    kc = int(out_i[:, 5].max())
    shape = (P, S)
    metrics = {
        "success": out_i[:, 0].astype(bool).reshape(shape), "landed": out_i[:, 1].astype(bool).reshape(shape),
        "offset": out_f[:, 0].reshape(shape), "time": out_f[:, 1].reshape(shape), "effort": out_f[:, 2].reshape(shape),
        "track_losses": out_i[:, 2].reshape(shape), "aborts": out_i[:, 3].reshape(shape),
        "final_mode": out_i[:, 4].reshape(shape),
    }
    traj = None
    if record:
        traj = {k: rec[i, :kc].reshape((kc, P, S, 3)) for i, k in enumerate(
            ("p_vehicle", "p_pad", "r_est", "r_true", "v_sp", "att", "z_vision", "z_tag"))}
        traj["cov"] = rec[8, :kc, :, 0].reshape(kc, P, S)
        traj["vision"] = rec_b[0, :kc].reshape(kc, P, S)
        traj["tag"] = rec_b[1, :kc].reshape(kc, P, S)
    t_ctrl = np.arange(kc) * (cfg.dt * cfg.control_every)
    return LandingResult(metrics, mode_log[:kc].reshape(kc, P, S), t_ctrl, list(scenarios), traj)


def run_cost(cfg: LandingConfig, metrics: dict) -> np.ndarray:
    """Per-run GA cost (P, S), see ``CostParams``."""
    c = cfg.cost
    on_pad = metrics["success"]
    acc = np.where(on_pad, metrics["offset"] / cfg.pad.radius, c.fail)
    t = np.where(metrics["landed"], metrics["time"], cfg.mission.t_max)
    return acc + c.w_time * t / cfg.mission.t_max + c.w_effort * metrics["effort"]


def evaluate(theta: np.ndarray, seeds: Sequence[int], cfg: LandingConfig | None = None,
             kinds: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """GA entry point: ``theta (P, N_THETA)`` FLC parameter vectors, one scenario per (kind, seed) ->
    dict of (P,) arrays: cost, success_rate, offset (mean over landed runs, NaN if none), time (mean over
    landed), effort, track_losses, aborts (means). NaN/inf parameters raise SimulationError."""
    cfg = cfg or LandingConfig()
    kinds = list(kinds or cfg.scenarios)
    scen = [(k, int(s)) for k in kinds for s in seeds]
    res = simulate(cfg, "fuzzy", scen, theta=theta)
    m = res.metrics
    with np.errstate(invalid="ignore"):
        out = {
            "cost": run_cost(cfg, m).mean(1),
            "success_rate": m["success"].mean(1),
            "offset": np.nanmean(np.where(m["landed"], m["offset"], np.nan), 1) if m["landed"].any() else
            np.full(m["success"].shape[0], np.nan),
            "time": np.nanmean(np.where(m["landed"], m["time"], np.nan), 1) if m["landed"].any() else
            np.full(m["success"].shape[0], np.nan),
            "effort": m["effort"].mean(1),
            "track_losses": m["track_losses"].mean(1),
            "aborts": m["aborts"].mean(1),
        }
    return out
