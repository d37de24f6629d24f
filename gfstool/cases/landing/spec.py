"""The pydantic models of a landing spec (specs/landing.yaml): ``LandingSpec`` (the whole file, ``case: landing``)
and its sections: ``LandingSimSpec`` (``landing:``, the simulation; ``model.compile_landing`` turns it into a
``LandingConfig``), ``EvaluationSpec`` (``evaluation:``), ``TuningSpec`` (``tuning:``) and ``objectives:``.

The simulation's section models are generated from the compiled dataclasses' fields (names, types and
defaults), so a parameter is declared once; unknown keys are errors with file:line (``gfstool.spec.base.validate``).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal, Optional

from pydantic import Field, create_model, model_validator

from gfstool.cases.landing import camera as cam
from gfstool.cases.landing import kalman as kf
from gfstool.cases.landing import mission as msm
from gfstool.cases.landing import platform as plat
from gfstool.cases.landing import vehicle as veh
from gfstool.cases.landing.controllers import IN_MFS, OUT_MFS, SCALES, PidParams
from gfstool.cases.landing.sim import CostParams, ScenarioParams
from gfstool.spec.base import StrictModel
from gfstool.spec.genome import GenomeSpec
from gfstool.spec.objectives import ObjectivesSpec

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


class LandingSimSpec(StrictModel):
    """The ``landing:`` section: the simulation's parameters (``model.compile_landing`` -> ``LandingConfig``)."""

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


#: the names ``objectives:`` may use: the Monte Carlo statistics (``montecarlo.STATS``) that are minimized, over
#: the training scenarios (``tuning.py``, "Several objectives")
OBJECTIVE_NAMES: tuple[str, ...] = ("offset_mean", "offset_p95", "time_to_land", "effort", "track_losses", "aborts")
#: their units (the Pareto-front figure's axis labels, ``gfstool.pareto.front_figures``)
OBJECTIVE_UNITS: dict[str, str] = {"offset_mean": "m", "offset_p95": "m", "time_to_land": "s", "effort": "m²/s",
                                   "track_losses": "per run", "aborts": "per run"}
#: the named constraints ``tuning.constraints`` may switch on (``tuning.off_pad_violation``)
CONSTRAINT_NAMES: tuple[str, ...] = ("off_pad",)


class SeedRange(StrictModel):
    """Seeds ``start, start + 1, ..., start + count - 1``."""

    start: int = 1
    count: int = Field(default=30, ge=1)

    def seeds(self) -> list[int]:
        return list(range(self.start, self.start + self.count))


class EvaluationSpec(StrictModel):
    """``gfstool simulate``: N seeded runs per scenario kind (default: every kind of ``landing.scenarios``)."""

    kinds: Optional[list[str]] = None
    seeds: SeedRange = Field(default_factory=SeedRange)


class GroupSpec(StrictModel):
    """Axes sharing one genome template on the one-axis FIS (inputs error, rate; output u)."""

    axes: list[Literal["x", "y", "z", "yaw"]] = Field(min_length=1)
    genome: GenomeSpec


class TuningSpec(StrictModel):
    """GA tuning: training seeds (fixed for the whole run), held-out seeds (after the tune), cost tail term,
    named constraints (``off_pad``: none by default, so the thesis-style cost alone decides), and the CVaR
    fraction of the held-out report's aggregates."""

    kinds: Optional[list[str]] = None
    train_seeds: SeedRange = Field(default_factory=lambda: SeedRange(start=100001, count=16))
    heldout_seeds: SeedRange = Field(default_factory=lambda: SeedRange(start=1, count=50))
    tail_weight: float = Field(default=0.5, ge=0)
    tail_quantile: float = Field(default=0.95, gt=0, le=1)
    constraints: list[Literal["off_pad"]] = Field(default_factory=list)
    cvar_alpha: float = Field(default=0.2, gt=0, le=1)
    groups: dict[str, GroupSpec] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _disjoint(self) -> "TuningSpec":
        both = set(self.train_seeds.seeds()) & set(self.heldout_seeds.seeds())
        if both:
            raise ValueError(f"train_seeds and heldout_seeds overlap (e.g. seed {min(both)}): held-out seeds must "
                             "not be trained on")
        if len(set(self.constraints)) != len(self.constraints):
            raise ValueError("constraints: a constraint is named twice")
        return self


class LandingSpec(StrictModel):
    """A landing experiment spec (specs/landing.yaml): ``case: landing`` and its sections."""

    case: Literal["landing"]
    name: str = "landing"
    landing: LandingSimSpec
    evaluation: EvaluationSpec = Field(default_factory=EvaluationSpec)
    tuning: TuningSpec = Field(default_factory=TuningSpec)
    #: several objectives (Monte Carlo statistics over the training scenarios): ``gfstool tune`` runs NSGA-II
    objectives: Optional[ObjectivesSpec] = None
    ga: Optional[dict[str, Any]] = None

    @model_validator(mode="after")
    def _objectives(self) -> "LandingSpec":
        if self.objectives is not None:
            self.objectives.validate_names(OBJECTIVE_NAMES)
        return self


__all__ = ["CONSTRAINT_NAMES", "EvaluationSpec", "GroupSpec", "LandingSimSpec", "LandingSpec", "OBJECTIVE_NAMES",
           "OBJECTIVE_UNITS", "SeedRange", "TuningSpec"]
