"""The ``specs/f4.yaml`` document (``case: f4``): simulation settings, the flight conditions (linear plants),
named controllers and costs, the fuzzy-PID section, training conditions and the sweep (pydantic models)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from gfstool.metrics.cost import CostSpec
from gfstool.plants.linear import LinearPlantSpec
from gfstool.spec.base import StrictModel, field_error, validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.ga import GaSpec
from gfstool.spec.genome import GenomeSpec
from gfstool.spec.wording import did_you_mean
from gfstool.spec.objectives import ObjectivesSpec
from gfstool.spec.yamlload import load_yaml


class F4Settings(StrictModel):
    """Simulation settings. ``dt``, ``horizon`` in s; ``reference`` and ``divergence_bound`` in degrees.

    ``final_value``: the steady-state value the metrics are relative to: ``last`` sample (``step_info`` on a
    time series, and the author's C code) or the ``reference`` (a response that settles fast to the wrong
    value then has an undefined, +inf, settling time instead of a good one).
    """

    dt: float = Field(default=0.003, gt=0)
    horizon: float = Field(default=15.0, gt=0)
    reference: float = 1.0
    divergence_bound: float = Field(default=1000.0, gt=0)
    final_value: Literal["last", "reference"] = "last"
    engine: Literal["auto", "numpy", "fast"] = "auto"

    @model_validator(mode="after")
    def _steps(self) -> F4Settings:
        if self.horizon < 2 * self.dt:
            raise ValueError("horizon must cover at least two control steps")
        if self.reference == 0 or not math.isfinite(self.reference):
            raise ValueError("reference must be a nonzero number")
        return self


class GainControllerSpec(StrictModel):
    """Unity feedback through a pure gain ``u = k e``."""

    type: Literal["gain"]
    k: float
    horizon: float | None = Field(default=None, gt=0)
    description: str = ""


class PidControllerSpec(StrictModel):
    """Unity-feedback parallel PID; see ``gfstool.controllers.pid`` for the discretization."""

    type: Literal["pid"]
    kp: float
    ki: float
    kd: float
    n_filter: float | None = Field(default=None, gt=0)
    anti_windup: Literal["none", "clamp", "backcalc"] = "clamp"
    tracking_time: float | None = Field(default=None, gt=0)
    horizon: float | None = Field(default=None, gt=0)
    description: str = ""


class PidGaSpec(StrictModel):
    """PID gains as three genes ``(kp, ki, kd)`` tuned by the GA on ``cost`` (default: the spec's ``cost``)
    over ``conditions``. ``population``/``generations`` size the GA (the rest of its settings, and the seed
    unless ``seed`` is given, come from the spec's ``ga:`` section). ``gains``: skip the GA and use these."""

    type: Literal["pid_ga"] = "pid_ga"
    bounds: dict[Literal["kp", "ki", "kd"], tuple[float, float]] = {"kp": (0, 20), "ki": (0, 5), "kd": (0, 10)}
    cost: str | None = None
    conditions: list[str] = ["approach"]
    population: int = Field(default=20, ge=2)
    generations: int = Field(default=50, ge=0)
    seed: int | None = Field(default=None, ge=0)
    gains: tuple[float, float, float] | None = None
    n_filter: float | None = Field(default=None, gt=0)
    anti_windup: Literal["none", "clamp", "backcalc"] = "clamp"
    horizon: float | None = Field(default=None, gt=0)
    description: str = ""

    @model_validator(mode="after")
    def _bounds(self) -> PidGaSpec:
        if set(self.bounds) != {"kp", "ki", "kd"}:
            raise ValueError("bounds needs kp, ki and kd")
        for k, (lo, hi) in self.bounds.items():
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"bounds.{k} must be finite [lo, hi] with lo <= hi")
        return self


class FuzzyPidControllerSpec(StrictModel):
    """The fuzzy PID of the ``fuzzy_pid:`` section (its FIS: the spec's own, a tuned one from ``--fis``)."""

    type: Literal["fuzzy_pid"]
    horizon: float | None = Field(default=None, gt=0)
    description: str = ""


ControllerSpec = Annotated[Union[GainControllerSpec, PidControllerSpec, PidGaSpec, FuzzyPidControllerSpec],
                           Field(discriminator="type")]


class FuzzyPidSpec(StrictModel):
    """Fuzzy gain scheduling. ``arrangement: mimo`` takes ``fis`` (3 inputs e, e_int, e_der -> 3 outputs Kp,
    Ki, Kd; default: the spec's top-level ``fis:``, the GA template); ``arrangement: three`` takes ``fis_kp`` (e -> Kp), ``fis_ki`` ((e, e_int) -> Ki) and ``fis_kd``
    ((e, e_der) -> Kd). Signals enter as ``(v + in_offset) / in_scale``; outputs are scaled by ``out_scale``."""

    arrangement: Literal["mimo", "three"]
    fis: FisSpec | None = None
    fis_kp: FisSpec | None = None
    fis_ki: FisSpec | None = None
    fis_kd: FisSpec | None = None
    in_offset: float = 2.5
    in_scale: float = Field(default=5.0, gt=0)
    out_scale: tuple[float, float, float] = (20.0, 5.0, 10.0)
    n_filter: float | None = Field(default=None, gt=0)
    anti_windup: Literal["none", "clamp", "backcalc"] = "clamp"

    @model_validator(mode="after")
    def _shape(self) -> FuzzyPidSpec:
        want = {"mimo": {"fis": (3, 3)}, "three": {"fis_kp": (1, 1), "fis_ki": (2, 1), "fis_kd": (2, 1)}}
        need = want[self.arrangement]
        for key in ("fis", "fis_kp", "fis_ki", "fis_kd"):
            f = getattr(self, key)
            if key not in need:
                if f is not None:
                    raise ValueError(f"{key} is not used by arrangement {self.arrangement!r}")
                continue
            if f is None:
                if key == "fis":
                    continue  # the spec's top-level fis: (checked by F4Spec)
                raise ValueError(f"arrangement {self.arrangement!r} needs {key}")
            n_in, n_out = need[key]
            if (len(f.inputs), len(f.outputs)) != (n_in, n_out):
                raise ValueError(f"{key} must have {n_in} input(s) and {n_out} output(s), "
                                 f"got {len(f.inputs)} and {len(f.outputs)}")
        return self


class FamilySpec(StrictModel):
    """Training plants between two conditions: for each ``d``, the transfer function with the coefficients
    ``base + d (toward - base)``, both first scaled to a monic denominator (``family_plants``). Between two flight
    conditions (0 < d < 1) this is an intermediate condition; ``d > 1`` goes past ``toward``."""

    base: str
    toward: str
    d: list[float] = Field(min_length=1)

    @model_validator(mode="after")
    def _finite(self) -> FamilySpec:
        if not all(math.isfinite(v) for v in self.d):
            raise ValueError("d values must be finite")
        if self.base == self.toward:
            raise ValueError("base and toward must be two different conditions")
        return self


class TrainSpec(StrictModel):
    """What the fuzzy-PID optimizer (``gfstool tune``) simulates, and what it is validated on after the tune.

    ``conditions`` (named flight conditions) plus the ``family`` plants are the training set; ``validation``
    (named conditions, disjoint from the training set; default: every condition not trained on) is simulated
    after the tune and reported per condition and as the mean, worst and CVaR (``cvar_alpha``) over the set.
    ``ga.thesis: true`` trains like the thesis: ``conditions`` alone, no ``family``, no ``fv_band``."""

    conditions: list[str] = ["approach"]
    family: list[FamilySpec] = []
    #: what ``gfstool tune`` tunes: None, the fuzzy PID of ``genome:``; or the name of a ``pid_ga`` controller
    #: (its three gains, on its own ``conditions``, with the ``ga:`` section's settings)
    controller: str | None = None
    validation: list[str] | None = None
    cvar_alpha: float = Field(0.2, gt=0, le=1)
    #: a constraint ``violation.fv``: max over the training conditions of ``|FV - 1| - fv_band`` (>= 0);
    #: None (the thesis): no constraint
    fv_band: float | None = Field(None, ge=0, allow_inf_nan=False)


class SweepSpec(StrictModel):
    """``simulate --sweep degradation=LO:HI:N``: plants with coefficients ``base + d (toward - base)``."""

    base: str = "approach"
    toward: str = "degraded"


class F4Spec(StrictModel):
    """The ``specs/f4.yaml`` document: plants, named controllers and costs, and the fuzzy-PID GA sections
    (``fis:`` template, ``genome:``, ``ga:``; ``cost:`` names the cost the GA minimizes)."""

    case: Literal["f4"]
    name: str = ""
    description: str = ""
    settings: F4Settings = F4Settings()
    conditions: dict[str, LinearPlantSpec] = Field(min_length=1)
    controllers: dict[str, ControllerSpec] = {}
    costs: dict[str, CostSpec] = {}
    cost: str | None = None
    fuzzy_pid: FuzzyPidSpec | None = None
    fis: FisSpec | None = None
    genome: GenomeSpec | None = None
    ga: GaSpec | None = None
    train: TrainSpec = TrainSpec()
    sweep: SweepSpec = SweepSpec()
    #: several objectives (metric names, aggregated over the training conditions as ``cost:`` aggregates):
    #: ``gfstool tune`` runs NSGA-II and writes the Pareto front (docs/f4.md, "Pareto front")
    objectives: ObjectivesSpec | None = None

    @property
    def selected_cost(self) -> str:
        """The cost the GAs minimize: ``cost:``, else ``original`` if defined, else the first."""
        if self.cost is not None:
            return self.cost
        return "original" if "original" in self.costs else next(iter(self.costs))

    def fuzzy_fis(self) -> FisSpec | None:
        """The FIS of the mimo arrangement (``fuzzy_pid.fis`` or the top-level ``fis:``)."""
        if self.fuzzy_pid is None or self.fuzzy_pid.arrangement != "mimo":
            return None
        return self.fuzzy_pid.fis if self.fuzzy_pid.fis is not None else self.fis

    @property
    def thesis_training(self) -> bool:
        """``ga.thesis: true``: train like the thesis (``train.conditions`` alone, no family, no FV band)."""
        return self.ga is not None and self.ga.thesis

    def training_conditions(self) -> list[str]:
        """Names of the training set: ``train.conditions``, then the family plants (``family_name``)."""
        names = list(self.train.conditions)
        if not self.thesis_training:
            names += [family_name(f.base, f.toward, d) for f in self.train.family for d in f.d]
        return names

    def validation_conditions(self) -> list[str]:
        """The held-out conditions: ``train.validation``, or every named condition not in the training set."""
        if self.train.validation is not None:
            return list(self.train.validation)
        return [c for c in self.conditions if c not in self.train.conditions]

    @property
    def fv_band(self) -> float | None:
        """The training FV band (None under ``ga.thesis``: the thesis has no constraint)."""
        return None if self.thesis_training else self.train.fv_band

    def _check_train(self) -> None:
        tr = self.train
        if tr.controller is not None and not isinstance(self.controllers.get(tr.controller), PidGaSpec):
            pids = [n for n, c in self.controllers.items() if isinstance(c, PidGaSpec)]
            raise field_error(("train", "controller"), f"{tr.controller!r} is not a pid_ga controller"
                              f"{did_you_mean(tr.controller, pids)}; pid_ga controllers: {', '.join(pids) or '(none)'}"
                              " (leave it out to tune the fuzzy PID)")
        for i, cond in enumerate(tr.conditions):
            if cond not in self.conditions:
                raise field_error(("train", "conditions", i), f"unknown condition {cond!r}"
                                  f"{did_you_mean(cond, self.conditions)}")
        for i, cond in enumerate(tr.validation or []):
            if cond not in self.conditions:
                raise field_error(("train", "validation", i), f"unknown condition {cond!r}"
                                  f"{did_you_mean(cond, self.conditions)}")
            if cond in tr.conditions:
                raise field_error(("train", "validation", i), f"{cond!r} is also a training condition: the "
                                                              "validation set must be disjoint from the training set")
        held = set(self.validation_conditions())
        for i, f in enumerate(tr.family):
            for key in ("base", "toward"):
                name = getattr(f, key)
                if name not in self.conditions:
                    raise field_error(("train", "family", i, key), f"unknown condition {name!r}"
                                      f"{did_you_mean(name, self.conditions)}")
                if self.conditions[name].tf is None:
                    raise field_error(("train", "family", i, key), f"{name!r} must be a tf plant to interpolate")
            for j, d in enumerate(f.d):
                same = f.base if d == 0 else f.toward if d == 1 else None
                if same is not None and same in held:
                    raise field_error(("train", "family", i, "d", j), f"d = {d:g} is the validation condition "
                                      f"{same!r} itself: the validation set must be disjoint from the training set")

    @model_validator(mode="after")
    def _refs(self) -> F4Spec:
        if self.cost is not None and self.cost not in self.costs:
            raise field_error(("cost",), f"unknown cost {self.cost!r}; costs: {', '.join(self.costs) or '(none)'}")
        for name, c in self.controllers.items():
            if isinstance(c, PidGaSpec):
                if c.cost is not None and c.cost not in self.costs:
                    raise field_error(("controllers", name, "cost"),
                                      f"unknown cost {c.cost!r}; costs: {', '.join(self.costs)}")
                for i, cond in enumerate(c.conditions):
                    if cond not in self.conditions:
                        raise field_error(("controllers", name, "conditions", i), f"unknown condition {cond!r}")
            if isinstance(c, FuzzyPidControllerSpec) and self.fuzzy_pid is None:
                raise field_error(("controllers", name), "a fuzzy_pid controller needs the fuzzy_pid: section")
        fz = self.fuzzy_pid
        if fz is not None and fz.arrangement == "mimo":
            f = self.fuzzy_fis()
            if f is None:
                raise field_error(("fuzzy_pid",), "arrangement 'mimo' needs fis (here or the top-level fis:)")
            if (len(f.inputs), len(f.outputs)) != (3, 3):
                raise field_error(("fis",), f"the mimo fuzzy PID needs 3 inputs (e, e_int, e_der) and 3 outputs "
                                            f"(Kp, Ki, Kd), got {len(f.inputs)} and {len(f.outputs)}")
        self._check_train()
        for key in ("base", "toward"):
            if getattr(self.sweep, key) not in self.conditions:
                raise field_error(("sweep", key), f"unknown condition {getattr(self.sweep, key)!r}")
        if self.objectives is not None:
            from gfstool.metrics.objectives import OBJECTIVE_NAMES

            self.objectives.validate_names(OBJECTIVE_NAMES)
        if self.genome is not None and (fz is None or fz.arrangement != "mimo"):
            raise field_error(("genome",), "the genome applies to the mimo fuzzy PID (fuzzy_pid.arrangement: "
                                           "mimo); write the three-FIS arrangement as one FIS with a rule list")
        return self


def family_name(base: str, toward: str, d: float) -> str:
    """The training plant ``base + d (toward - base)``'s name, e.g. ``approach>subsonic@0.5``."""
    return f"{base}>{toward}@{d:g}"


def family_plants(spec: F4Spec) -> dict[str, LinearPlantSpec]:
    """The ``train.family`` plants by name (``family_name``): the coefficients of the two conditions' transfer
    functions, each divided by its denominator's leading coefficient, interpolated at ``d``."""
    from gfstool.plants.linear import interpolate_tf

    out: dict[str, LinearPlantSpec] = {}
    for f in spec.train.family:
        base, toward = (_monic(spec.conditions[n]) for n in (f.base, f.toward))
        for d in f.d:
            out[family_name(f.base, f.toward, d)] = interpolate_tf(
                base, toward, float(d), f"{f.base} + {d:g} ({f.toward} - {f.base}), monic coefficients")
    return out


def _monic(plant: LinearPlantSpec) -> LinearPlantSpec:
    tf = plant.tf
    assert tf is not None  # F4Spec checks that family end points are tf plants
    lead = float(tf.den[0])
    return plant.model_copy(update={"tf": tf.model_copy(update={"num": [v / lead for v in tf.num],
                                                                "den": [v / lead for v in tf.den]})})


def training_plants(spec: F4Spec) -> dict[str, LinearPlantSpec]:
    """The training set's plants by name, in ``training_conditions`` order."""
    plants = {n: spec.conditions[n] for n in spec.train.conditions}
    if not spec.thesis_training:
        plants.update(family_plants(spec))
    return plants


def load_f4(path: str | Path) -> F4Spec:
    """Load and validate an F-4 spec; errors name ``file:line: field.path``."""
    data, lines = load_yaml(path)
    return validate(F4Spec, data, lines)



def default_spec_path() -> Path:
    """``specs/f4.yaml`` of the source tree."""
    return Path(__file__).resolve().parents[3] / "specs" / "f4.yaml"


__all__ = ["ControllerSpec", "F4Settings", "F4Spec", "FuzzyPidControllerSpec", "FuzzyPidSpec", "GainControllerSpec",
           "PidControllerSpec", "PidGaSpec", "SweepSpec", "TrainSpec", "FamilySpec", "default_spec_path", "family_name",
           "family_plants", "load_f4", "training_plants"]
