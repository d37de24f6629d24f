"""Fly the landing mission with RotorPy's quadrotor dynamics in place of gfstool's velocity-loop vehicle model.

RotorPy (https://pypi.org/project/rotorpy/, MIT) is a multirotor simulator with rigid-body dynamics, motor lag and
rotor aerodynamics (drag, induced inflow, translational lift). Its ``cmd_vel`` control abstraction takes a world-frame
velocity command: a P velocity loop (gain ``k_v``) gives a thrust vector, an SE(3) attitude loop (``kp_att``,
``kd_att``) gives body moments, and a mixer gives motor speeds; the dynamics are integrated with scipy's solve_ivp.

Everything except the vehicle is gfstool's own: the scenario draws (start, GPS error, pad motion, wind, sensor noise),
the camera/tag/IMU models fed by RotorPy's vehicle state, the Kalman filter, the mission state machine, the PID or FLC
velocity setpoints (clipped to the same flight-controller limits), touchdown and the metrics. This is done by running
``gfstool.cases.landing.sim.simulate`` (its numpy reference path, ``backend='numpy'``, which calls ``vehicle.step``; the
numba kernel inlines gfstool's vehicle) with its vehicle module swapped for ``RotorPyVehicle`` (``flown_with``), so
both simulations share every line of the mission code. The gfstool side of ``compare`` uses the default backend. If ``simulate`` ever stops calling ``vehicle.step``, ``fly`` raises
instead of silently flying gfstool's model.

Known differences of the RotorPy side (docs/landing_rotorpy.md):
- ``cmd_vel`` holds yaw at 0 (its desired body x is world x): the controllers' yaw-rate setpoint is not flown.
- The default airframe is RotorPy's AscTec Hummingbird (0.5 kg, 0.17 m arms), not the thesis's 1.5 kg 450 mm quad.
- The vehicle starts on RotorPy's ground plane (z = 0) with the rotors at hover speed.

RotorPy is optional (``pip install 'gfstool[landing]'``) and imported only when a RotorPy vehicle is built.
"""

from __future__ import annotations

import threading
import types
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from gfstool.errors import SimulationError
from gfstool.optional import install_hint, require
from gfstool.cases.landing import vehicle as veh

INSTALL_HINT = install_hint("landing")
METRICS = ("success", "offset", "time")
MODELS = ("gfstool", "rotorpy")
_SWAP_LOCK = threading.Lock()


def import_rotorpy():
    """``(Multirotor, {airframe name: quad_params})`` from RotorPy, or MissingExtraError naming the extra."""
    feature = "the RotorPy comparison"
    Multirotor = require("rotorpy.vehicles.multirotor", "landing", feature).Multirotor
    hummingbird = require("rotorpy.vehicles.hummingbird_params", "landing", feature).quad_params
    return Multirotor, {"hummingbird": hummingbird}


class RotorPyVehicle:
    """Batched stand-in for ``gfstool.cases.landing.vehicle``'s ``initial_state``/``step``: one RotorPy ``Multirotor``
    state per run, advanced with the ``cmd_vel`` abstraction. ``quad_params`` is a RotorPy airframe dict or the
    name of a bundled one ('hummingbird'); ``integrator`` is solve_ivp's method; ``k_v`` (1/s) overrides the airframe's
    ``cmd_vel`` velocity gain (the Hummingbird's is 10)."""

    def __init__(self, quad_params: str | Mapping = "hummingbird", aero: bool = True, integrator: str = "RK45",
                 k_v: float | None = None):
        Multirotor, frames = import_rotorpy()
        if isinstance(quad_params, str):
            if quad_params not in frames:
                raise SimulationError(f"unknown RotorPy airframe {quad_params!r}; bundled: {', '.join(frames)}")
            quad_params = frames[quad_params]
        self.quad_params = dict(quad_params)
        if k_v is not None:
            if not np.isfinite(k_v) or k_v <= 0:
                raise SimulationError(f"RotorPy velocity gain k_v must be a positive number, got {k_v!r}")
            self.quad_params["k_v"] = float(k_v)
        self._Multirotor = Multirotor
        self.aero = aero
        self.integrator = integrator
        self.model = None
        self.states: list[dict] = []
        self.n_steps = 0

    def initial_state(self, p0: np.ndarray, psi0: np.ndarray) -> veh.VehicleState:
        from scipy.spatial.transform import Rotation

        p0 = np.array(p0, dtype=float)
        psi0 = np.asarray(psi0, dtype=float)
        qp = self.quad_params
        w_hover = np.sqrt(qp["mass"] * 9.81 / (qp["num_rotors"] * qp["k_eta"]))
        self.states = []
        for p, psi in zip(p0, psi0):
            self.states.append({"x": p.copy(), "v": np.zeros(3), "w": np.zeros(3), "wind": np.zeros(3),
                                "q": Rotation.from_euler("z", psi).as_quat(),  # [i, j, k, w]
                                "rotor_speeds": np.full(qp["num_rotors"], w_hover)})
        self.model = self._Multirotor(qp, initial_state=self.states[0] if self.states else None,
                                      control_abstraction="cmd_vel", aero=self.aero, enable_ground=True,
                                      integrator_kwargs={"method": self.integrator})
        self.n_steps = 0
        return self._as_state(np.zeros((len(self.states), 3)))

    def _as_state(self, acc: np.ndarray) -> veh.VehicleState:
        from scipy.spatial.transform import Rotation

        n = len(self.states)
        p = np.array([s["x"] for s in self.states]).reshape(n, 3)
        v = np.array([s["v"] for s in self.states]).reshape(n, 3)
        if n:
            ypr = Rotation.from_quat(np.array([s["q"] for s in self.states])).as_euler("ZYX")  # R = Rz Ry Rx
        else:
            ypr = np.zeros((0, 3))
        return veh.VehicleState(p, v, acc, np.zeros((n, 3)), ypr[:, 0].copy(), ypr[:, 2].copy(), ypr[:, 1].copy())

    def step(self, vp: veh.VehicleParams, x: veh.VehicleState, v_sp: np.ndarray, r_sp: np.ndarray,
             wind: np.ndarray, dt: float, active: np.ndarray | None = None) -> veh.VehicleState:
        """Same signature as ``gfstool.cases.landing.vehicle.step``. Setpoints get the same flight-controller limits;
        ``wind`` is written into RotorPy's wind state (it acts through RotorPy's drag model); inactive runs are
        frozen. ``r_sp`` is ignored: ``cmd_vel`` holds yaw 0."""
        if self.model is None or len(self.states) != len(x.p):
            raise SimulationError("RotorPyVehicle.step before initial_state (or with a different batch size)")
        v_sp, _ = veh.clip_setpoint(vp, v_sp, r_sp)
        act = np.ones(len(self.states), bool) if active is None else np.asarray(active, bool)
        acc = np.zeros((len(self.states), 3))
        for n in np.flatnonzero(act):
            st = self.states[n]
            st["wind"] = np.asarray(wind[n], float).copy()
            v_old = st["v"].copy()
            new = self.model.step(st, {"cmd_v": v_sp[n]}, dt)
            if not np.all(np.isfinite(new["x"])):
                raise SimulationError(f"RotorPy integration diverged in run {n} (position {new['x']})")
            acc[n] = (new["v"] - v_old) / dt
            self.states[n] = new
        self.n_steps += 1
        return self._as_state(acc)


@contextmanager
def flown_with(model: RotorPyVehicle):
    """While active, ``gfstool.cases.landing.sim.simulate`` flies ``model`` instead of gfstool's vehicle model (its
    ``initial_state`` and ``step``; everything else of ``gfstool.cases.landing.vehicle`` is kept). Not re-entrant across
    threads: a lock serialises swaps."""
    from gfstool.cases.landing import lockstep  # the numpy path's loop: it calls veh.initial_state / veh.step

    with _SWAP_LOCK:
        real = lockstep.veh
        proxy = types.ModuleType("gfstool.cases.landing.vehicle[rotorpy]")
        proxy.__dict__.update({k: v for k, v in vars(real).items() if not k.startswith("__")})
        proxy.initial_state = model.initial_state
        proxy.step = model.step
        lockstep.veh = proxy
        try:
            yield model
        finally:
            lockstep.veh = real


def fly(cfg, controller: str, scenarios: Sequence[tuple[str, int]], theta: np.ndarray | None = None,
        record: bool = False, quad_params: str | Mapping = "hummingbird", integrator: str = "RK45",
        k_v: float | str | None = "matched"):
    """``simulate(cfg, controller, scenarios, theta, record)`` with RotorPy's quadrotor as the vehicle; returns
    the ``LandingResult``. ``k_v``: RotorPy's velocity-loop gain (1/s); 'matched' = ``1 / cfg.vehicle.tau_xy``
    (the bandwidth of gfstool's PX4-like velocity loop, 2.9 1/s by default), None = the airframe's own."""
    import inspect

    from gfstool.cases.landing.sim import LandingConfig, simulate

    cfg = cfg or LandingConfig()
    # the numpy reference path routes the vehicle through ``vehicle.step``; the fused numba kernel does not
    kw = {"backend": "numpy"} if "backend" in inspect.signature(simulate).parameters else {}
    if isinstance(k_v, str):
        if k_v != "matched":
            raise SimulationError(f"k_v must be a number, 'matched' or None, got {k_v!r}")
        k_v = 1.0 / cfg.vehicle.tau_xy
    model = RotorPyVehicle(quad_params, integrator=integrator, k_v=k_v)
    with flown_with(model):
        res = simulate(cfg, controller, scenarios, theta=theta, record=record, **kw)
    if model.n_steps == 0:
        raise SimulationError("gfstool.cases.landing.sim.simulate did not call the vehicle model's step: the RotorPy "
                              "bridge no longer reaches the simulation loop and needs a vehicle hook in lockstep.py")
    return res


@dataclass
class Comparison:
    """Metrics of the same controllers and scenarios under both vehicle models.

    ``runs``: one dict per (controller, scenario) with ``controller, kind, seed`` and, for each metric m in
    ``METRICS``, ``m_gfstool``, ``m_rotorpy`` and (offset, time) ``m_diff`` = RotorPy minus gfstool (NaN if either
    did not land). ``summary[controller]``: success rates, mean offset/time (over landed runs) of each model, the
    success agreement rate and the mean and max absolute difference of offset and time."""

    runs: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    results: dict = field(default_factory=dict)    # (model, controller) -> LandingResult

    def table(self) -> str:
        """Markdown table, one row per run."""
        head = ("| controller | scenario | success gfstool / RotorPy | offset gfstool / RotorPy (cm) | diff (cm) "
                "| time gfstool / RotorPy (s) | diff (s) |")
        rows = [head, "|" + "---|" * 7]
        for r in self.runs:
            rows.append(
                f"| {r['controller']} | {r['kind']} #{r['seed']} | {_yn(r['success_gfstool'])} / "
                f"{_yn(r['success_rotorpy'])} | {_f(r['offset_gfstool'], 100)} / {_f(r['offset_rotorpy'], 100)} "
                f"| {_f(r['offset_diff'], 100, sign=True)} | {_f(r['time_gfstool'])} / {_f(r['time_rotorpy'])} "
                f"| {_f(r['time_diff'], sign=True)} |")
        return "\n".join(rows)


def _yn(b) -> str:
    return "yes" if b else "no"


def _f(x, scale: float = 1.0, sign: bool = False) -> str:
    if x is None or not np.isfinite(x):
        return "-"
    return f"{x * scale:+.1f}" if sign else f"{x * scale:.1f}"


def compare(cfg=None, controllers: Sequence[str] = ("pid", "fuzzy"),
            scenarios: Sequence[tuple[str, int]] = (("static", 0), ("moving", 0)), record: bool = False,
            quad_params: str | Mapping = "hummingbird", integrator: str = "RK45",
            k_v: float | str | None = "matched") -> Comparison:
    """Fly each controller (its configured parameters: PID gains, the hand-tuned or given FLC in ``cfg``) on
    ``scenarios`` with gfstool's vehicle model and with RotorPy's, and compare success, offset and time."""
    from gfstool.cases.landing.sim import LandingConfig, simulate

    cfg = cfg or LandingConfig()
    scenarios = [(k, int(s)) for k, s in scenarios]
    out = Comparison()
    for ctrl in controllers:
        out.results[("gfstool", ctrl)] = simulate(cfg, ctrl, scenarios, record=record)
        out.results[("rotorpy", ctrl)] = fly(cfg, ctrl, scenarios, record=record, quad_params=quad_params,
                                             integrator=integrator, k_v=k_v)
        mg, mr = out.results[("gfstool", ctrl)].metrics, out.results[("rotorpy", ctrl)].metrics
        for s, (kind, seed) in enumerate(scenarios):
            row = {"controller": ctrl, "kind": kind, "seed": seed}
            for m in METRICS:
                row[f"{m}_gfstool"] = _item(mg[m][0, s])
                row[f"{m}_rotorpy"] = _item(mr[m][0, s])
            for m in ("offset", "time"):
                both = bool(mg["landed"][0, s]) and bool(mr["landed"][0, s])
                row[f"{m}_diff"] = row[f"{m}_rotorpy"] - row[f"{m}_gfstool"] if both else float("nan")
            out.runs.append(row)
        out.summary[ctrl] = _summary([r for r in out.runs if r["controller"] == ctrl])
    return out


def _item(x):
    return bool(x) if isinstance(x, (bool, np.bool_)) else float(x)


def _summary(rows: list[dict]) -> dict:
    def mean(vals):
        v = np.array([x for x in vals if np.isfinite(x)], float)
        return float(v.mean()) if v.size else float("nan")

    def amax(vals):
        v = np.abs(np.array([x for x in vals if np.isfinite(x)], float))
        return float(v.max()) if v.size else float("nan")

    out = {"n": len(rows)}
    for model in MODELS:
        out[f"success_rate_{model}"] = float(np.mean([r[f"success_{model}"] for r in rows]))
        out[f"offset_{model}"] = mean(r[f"offset_{model}"] for r in rows)
        out[f"time_{model}"] = mean(r[f"time_{model}"] for r in rows)
    out["success_agreement"] = float(np.mean([r["success_gfstool"] == r["success_rotorpy"] for r in rows]))
    for m in ("offset", "time"):
        out[f"{m}_mean_abs_diff"] = mean(abs(r[f"{m}_diff"]) for r in rows)
        out[f"{m}_max_abs_diff"] = amax(r[f"{m}_diff"] for r in rows)
    return out
