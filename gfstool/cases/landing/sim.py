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

``simulate`` runs either path on the same draws: the fused numba kernel (``gfstool.cases.landing.kernel``) or the
lockstep numpy reference (``gfstool.cases.landing.lockstep``).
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
from gfstool.cases.landing.controllers import FuzzyParams, PidParams, decode_theta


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
    from gfstool.cases.landing.lockstep import _Lockstep, _simulate_numpy

    return _simulate_numpy(_Lockstep.build(cfg, controller, est, dr, P, S, flc_p, gains, u_max), scenarios,
                           record)


def _simulate_fast(cfg: LandingConfig, controller: str, scenarios: list, dr: Draws, P: int, flc_p, gains,
                   est: str, record: bool) -> LandingResult:
    """The fused numba kernel (``gfstool.cases.landing.kernel``) on the same draws as the numpy path."""
    from gfstool.fis.fast import fast_structure, table_ok
    from gfstool.cases.landing import kernel
    from gfstool.cases.landing.controllers import axis_fis, fis_rows
    from gfstool.sim.notice import compiling_unless_cached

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
    with compiling_unless_cached(kernel.run_batch, "landing mission kernel"):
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
