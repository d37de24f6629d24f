"""The compiled landing model of a spec: ``compile_landing`` (the ``landing:`` section -> ``LandingConfig``, frozen
dataclasses of the simulator) and ``LandingModel`` (that config with the spec's scenario kinds and seed sets: what
the study flies).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from gfstool.cases.landing import camera as cam
from gfstool.cases.landing import kalman as kf
from gfstool.cases.landing import mission as msm
from gfstool.cases.landing import platform as plat
from gfstool.cases.landing import vehicle as veh
from gfstool.cases.landing.controllers import FuzzyParams, PidParams
from gfstool.cases.landing.montecarlo import monte_carlo, scenario_list
from gfstool.cases.landing.sim import CostParams, LandingConfig, LandingResult, ScenarioParams, simulate
from gfstool.cases.landing.spec import LandingSimSpec, LandingSpec
from gfstool.errors import SpecError
from gfstool.spec.base import StrictModel, validate
from gfstool.spec.yamlload import load_yaml


def _dc(dc: type, model: StrictModel, **extra: Any):
    data = model.model_dump()
    data.update(extra)
    out = {}
    for f in dataclasses.fields(dc):
        if f.name in data:
            v = data[f.name]
            out[f.name] = tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v
    return dc(**out)


def compile_landing(spec: LandingSimSpec) -> LandingConfig:
    """Validated ``landing:`` section -> LandingConfig (frozen dataclasses). Shape errors raise SpecError."""
    fz = spec.fuzzy

    def shape(rows: list[list[float]]) -> tuple[int, ...]:  # ragged rows: (n, None), never np.array's ValueError
        lens = {len(r) for r in rows}
        return (len(rows), lens.pop()) if len(lens) == 1 else (len(rows), None)

    for name, v, want in (("fuzzy.scales", fz.scales, (4, 3)), ("fuzzy.input_mfs", fz.input_mfs, (5, 3)),
                          ("fuzzy.output_mfs", fz.output_mfs, (5, 3))):
        if shape(v) != want:
            raise SpecError(f"{name}: expected {want[0]} rows of {want[1]} numbers, got rows of "
                            f"{[len(r) for r in v]} numbers")
    scales, in_mfs, out_mfs = (np.array(v, dtype=float) for v in (fz.scales, fz.input_mfs, fz.output_mfs))
    theta = np.concatenate([np.r_[scales[i], in_mfs.ravel(), in_mfs.ravel(), out_mfs.ravel()] for i in range(4)])
    for name in ("static", "moving"):
        if shape(getattr(spec.pid, name)) != (4, 3):
            raise SpecError(f"pid.{name}: expected 4 rows (x, y, z, yaw) of [kp, ki, kd]")
    scen = {k: _dc(ScenarioParams, s, motion=_dc(plat.MotionParams, s.motion)) for k, s in spec.scenarios.items()}
    return LandingConfig(
        vehicle=_dc(veh.VehicleParams, spec.vehicle), pad=_dc(plat.PadParams, spec.pad),
        camera=_dc(cam.CameraParams, spec.camera), imu=_dc(cam.ImuParams, spec.imu),
        filter=_dc(kf.FilterParams, spec.filter), mission=_dc(msm.MissionParams, spec.mission),
        scenarios=scen, pid=_dc(PidParams, spec.pid),
        fuzzy=FuzzyParams(theta=theta, u_max=tuple(fz.u_max), estimate=fz.estimate),
        cost=_dc(CostParams, spec.cost), **spec.rates.model_dump(),
    )


def load_landing(path: str | Path, key: str | None = None) -> LandingConfig:
    """Load a ``landing:`` section file (or the ``key`` section of a larger file, e.g. specs/landing.yaml with
    ``key="landing"``) into a LandingConfig."""
    data, lines = load_yaml(path)
    prefix: tuple = ()
    if key is not None:
        if not isinstance(data, dict) or key not in data:
            raise SpecError(f"{path}: no top-level section {key!r}")
        data, prefix = data[key], (key,)
    return compile_landing(validate(LandingSimSpec, data, lines, prefix))


def _kinds(cfg: LandingConfig, kinds: Optional[list[str]], where: str) -> tuple[str, ...]:
    if kinds is None:
        return tuple(cfg.scenarios)
    for k in kinds:
        if k not in cfg.scenarios:
            raise SpecError(f"{where}: unknown scenario {k!r}; landing.scenarios has {', '.join(cfg.scenarios)}")
    return tuple(kinds)


@dataclass(frozen=True)
class LandingModel:
    """A landing spec compiled: the simulator's ``cfg``, the scenario kinds of ``gfstool simulate`` (``eval_kinds``)
    and of the tune (``train_kinds``), and the seed sets (evaluation, training, held-out)."""

    cfg: LandingConfig
    eval_kinds: tuple[str, ...]
    train_kinds: tuple[str, ...]
    eval_seeds: tuple[int, ...]
    train_seeds: tuple[int, ...]
    heldout_seeds: tuple[int, ...]

    @classmethod
    def from_spec(cls, spec: LandingSpec) -> "LandingModel":
        cfg = compile_landing(spec.landing)
        ts = spec.tuning
        return cls(cfg, _kinds(cfg, spec.evaluation.kinds, "evaluation.kinds"),
                   _kinds(cfg, ts.kinds, "tuning.kinds"), tuple(spec.evaluation.seeds.seeds()),
                   tuple(ts.train_seeds.seeds()), tuple(ts.heldout_seeds.seeds()))

    def train_scenarios(self) -> list[tuple[str, int]]:
        """The tune's fixed (kind, seed) scenarios, kind-major."""
        return scenario_list(self.train_kinds, self.train_seeds)

    def monte_carlo(self, controller: str, seeds: Sequence[int], theta: np.ndarray | None = None,
                    ) -> dict[str, dict[str, Any]]:
        """``montecarlo.monte_carlo`` on the evaluation kinds: ``{kind: {stat: value}}``."""
        return monte_carlo(self.cfg, controller, self.eval_kinds, seeds, theta=theta)

    def fly(self, controller: str, scenarios: Sequence[tuple[str, int]], theta: np.ndarray | None = None,
            record: bool = False) -> LandingResult:
        """``sim.simulate`` of one controller (``theta (P, N_THETA)`` for the FLC) on ``scenarios``."""
        return simulate(self.cfg, controller, scenarios, theta=theta, record=record)


__all__ = ["LandingModel", "compile_landing", "load_landing"]
