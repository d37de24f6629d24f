"""YAML spec of the landing case study (specs/landing.yaml) -> ``LandingConfig``.

The spec models are generated from the compiled dataclasses' fields (names, types and defaults), so a
parameter is declared once; unknown keys are errors with file:line (``gfstool.spec.base.validate``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Literal, Optional

import numpy as np
from pydantic import Field, create_model

from gfstool.errors import SpecError
from gfstool.cases.landing import camera as cam
from gfstool.cases.landing import kalman as kf
from gfstool.cases.landing import mission as msm
from gfstool.cases.landing import platform as plat
from gfstool.cases.landing import vehicle as veh
from gfstool.cases.landing.controllers import IN_MFS, OUT_MFS, SCALES, FuzzyParams, PidParams, default_theta
from gfstool.cases.landing.sim import CostParams, LandingConfig, ScenarioParams
from gfstool.spec.base import StrictModel, validate
from gfstool.spec.yamlload import load_yaml

_TYPES = {"float": float, "int": int, "bool": bool, "str": str, "float | None": Optional[float]}


def _model(dc: type, name: str, **override: Any) -> type[StrictModel]:
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(dc):
        if f.name in override:
            fields[f.name] = override[f.name]
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        ann = _TYPES.get(str(f.type))
        if ann is None:  # tuples: lists of numbers (or of lists)
            ann = list[list[float]] if default and isinstance(default[0], tuple) else list[float]
            default = [list(v) if isinstance(v, tuple) else v for v in default]
        fields[f.name] = (ann, default)
    return create_model(name, __base__=StrictModel, **fields)  # type: ignore[call-overload]


VehicleSpec = _model(veh.VehicleParams, "VehicleSpec")
PadSpec = _model(plat.PadParams, "PadSpec")
CameraSpec = _model(cam.CameraParams, "CameraSpec")
ImuSpec = _model(cam.ImuParams, "ImuSpec")
FilterSpec = _model(kf.FilterParams, "FilterSpec")
MissionSpec = _model(msm.MissionParams, "MissionSpec")
MotionSpec = _model(plat.MotionParams, "MotionSpec",
                    kind=(Literal["static", "straight", "uncertain"], "static"))
ScenarioSpec = _model(ScenarioParams, "ScenarioSpec", motion=(MotionSpec, MotionSpec()),
                      wind_mean=(list[float], [0.0, 0.0, 0.0]), start_dist=(list[float], [4.0, 8.0]))
PidSpec = _model(PidParams, "PidSpec", estimate=(Literal["raw", "filter"], "raw"))
CostSpec = _model(CostParams, "CostSpec")


class FuzzySpec(StrictModel):
    """The hand-tuned FLC: per-axis scales [k_e, k_de, k_u] (x, y, z, yaw) and the triangles shared by the axes."""

    scales: list[list[float]] = Field(default_factory=lambda: SCALES.tolist())
    input_mfs: list[list[float]] = Field(default_factory=lambda: IN_MFS.tolist())
    output_mfs: list[list[float]] = Field(default_factory=lambda: OUT_MFS.tolist())
    u_max: list[float] = [3.0, 3.0, 1.0, 1.0]
    estimate: Literal["raw", "filter"] = "filter"


class RatesSpec(StrictModel):
    dt: float = Field(default=1.0 / 60.0, gt=0)
    camera_every: int = Field(default=2, ge=1)
    control_every: int = Field(default=3, ge=1)
    gear: float = 0.1
    loss_gap: float = 0.2


class LandingSpec(StrictModel):
    """Top level of specs/landing.yaml."""

    vehicle: VehicleSpec = Field(default_factory=VehicleSpec)  # type: ignore[valid-type]
    pad: PadSpec = Field(default_factory=PadSpec)  # type: ignore[valid-type]
    camera: CameraSpec = Field(default_factory=CameraSpec)  # type: ignore[valid-type]
    imu: ImuSpec = Field(default_factory=ImuSpec)  # type: ignore[valid-type]
    filter: FilterSpec = Field(default_factory=FilterSpec)  # type: ignore[valid-type]
    mission: MissionSpec = Field(default_factory=MissionSpec)  # type: ignore[valid-type]
    rates: RatesSpec = Field(default_factory=RatesSpec)
    scenarios: dict[str, ScenarioSpec]  # type: ignore[valid-type]
    pid: PidSpec = Field(default_factory=PidSpec)  # type: ignore[valid-type]
    fuzzy: FuzzySpec = Field(default_factory=FuzzySpec)
    cost: CostSpec = Field(default_factory=CostSpec)  # type: ignore[valid-type]


def _dc(dc: type, model: StrictModel, **extra: Any):
    data = model.model_dump()
    data.update(extra)
    out = {}
    for f in dataclasses.fields(dc):
        if f.name in data:
            v = data[f.name]
            out[f.name] = tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v
    return dc(**out)


def compile_landing(spec: LandingSpec) -> LandingConfig:
    """Validated spec -> LandingConfig (frozen dataclasses). Shape errors raise SpecError."""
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
    """Load specs/landing.yaml (or the ``key`` section of a larger file) into a LandingConfig."""
    data, lines = load_yaml(path)
    prefix: tuple = ()
    if key is not None:
        if not isinstance(data, dict) or key not in data:
            raise SpecError(f"{path}: no top-level section {key!r}")
        data, prefix = data[key], (key,)
    return compile_landing(validate(LandingSpec, data, lines, prefix))


__all__ = ["LandingSpec", "compile_landing", "load_landing", "default_theta"]
