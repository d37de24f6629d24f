"""The spec of the generic closed-loop case (``case: ode``): ``OdeSpec`` and its sections, and the checks
that need more than one section (the sim: methods, the exact hold's requirements).

Spec sections (see docs/ode_case.md and examples/dc_motor.yaml)::

    case: ode
    plant:      an ODE plant (gfstool.plants.ode: states, inputs, params, derivatives, saturation, initial)
    fis:        the controller's FIS;  genome: what the GA tunes (its scales: are names for the wiring)
    controller:   (gfstool.cases.ode.control)
      type:     fis (default) | pid | fuzzy_pid (the F-4 case's FIS-scheduled PID)
      gains:    {name: value}              named constants for the expressions
      errors:   {c: {output, reference, derivative, n_filter, anti_windup, actuator, limit}}  error channels:
                the names c, dc, ic (default one channel e: e, de, ie); controller states, not plant states
      inputs:   {fis_input: expression}    of states, t, r, plant params, gains, scales, channel names
      outputs:  {plant_input: expression}  of the FIS outputs and the same names; then saturated by the plant
    reference:  {step: amplitude, at: 0} or {signal: expression of t and the params}
    sim:        the one sim: schema (gfstool.sim.closed_loop.SimSpec): method dop853 | rk45 | rk4 | euler | zoh
                | exact (the sampled controller on an affine plant, gfstool.sim.ode_exact),
                t_end (or horizon), control_dt: null (continuous) | sample period, dt (rk4/euler), rtol, atol
    cost:       {output: expression of states, terms: {metric: weight}, band, aggregate, bounds: {state: limit}}
    scenarios:  {name: {params: {...}, initial: {...}, reference: {...}}}   (default: one, 'nominal')
    validation: {scenarios: {name: {...}}, alpha: 0.2}  held-out scenarios reported after the tune
    ga:         the GA (gfstool.spec.ga)
"""

from __future__ import annotations

import math
from typing import Any, Literal, Optional, Union

from pydantic import Field, model_validator

from gfstool.cases.ode.control import ControllerSpec, _expr, check_controller
from gfstool.plants.ode import OdePlantSpec, PlantSpec
from gfstool.sim.closed_loop import SimSpec
from gfstool.sim.ode_engine import BASE_METRICS
from gfstool.spec.base import StrictModel, field_error
from gfstool.spec.fis import FisSpec
from gfstool.spec.genome import GenomeSpec

Number = Union[float, str]
RESERVED = ("t", "r", "pi")
HEADER_KEY = "ode_scales"


class ReferenceSpec(StrictModel):
    """``step``: amplitude (number or expression of the params) from ``at`` s on; or ``signal``: r(t)."""

    step: Optional[Number] = None
    at: float = Field(default=0.0, ge=0)
    signal: Optional[str] = None

    @model_validator(mode="after")
    def _one(self) -> "ReferenceSpec":
        if (self.step is None) == (self.signal is None):
            raise ValueError("give exactly one of step: (an amplitude) and signal: (an expression of t)")
        return self


class CostSpec(StrictModel):
    """A weighted sum of tracking metrics of ``output`` (y; e = r - y), aggregated over the scenarios."""

    output: str
    terms: dict[str, float] = Field(min_length=1)
    band: float = Field(default=0.02, gt=0)
    band_mode: Literal["relative", "absolute"] = "relative"
    aggregate: Literal["mean", "max", "sum"] = "mean"
    bounds: dict[str, Number] = Field(default_factory=dict)


class ScenarioSpec(StrictModel):
    """One closed-loop run per individual: plant param overrides, initial-state overrides, a reference."""

    params: dict[str, float] = Field(default_factory=dict)
    initial: dict[str, Number] = Field(default_factory=dict)
    reference: Optional[ReferenceSpec] = None


class ValidationSpec(StrictModel):
    """Held-out scenarios: never seen by the optimizer, simulated after the tune for the hand-written and the
    tuned controller and reported per scenario and as mean / worst / CVaR of the worst ``alpha`` share
    (gfstool.metrics.aggregate.summarize). Disjoint from ``scenarios:`` (no shared name, no identical one)."""

    scenarios: dict[str, ScenarioSpec] = Field(min_length=1)
    alpha: float = Field(default=0.2, gt=0, le=1)


def metric_names(plant: OdePlantSpec | Any) -> list[str]:
    return (list(BASE_METRICS) + [f"{k}.{u}" for k in ("effort", "energy") for u in plant.inputs]
            + [f"max_abs.{x}" for x in plant.states])


class OdeSpec(StrictModel):
    """Top level of a ``case: ode`` experiment."""

    case: Literal["ode"]
    name: str = "ode"
    description: str = ""
    plant: PlantSpec
    fis: Optional[FisSpec] = None
    genome: Optional[GenomeSpec] = None
    ga: Optional[dict[str, Any]] = None
    controller: ControllerSpec
    reference: ReferenceSpec
    sim: SimSpec
    cost: CostSpec
    scenarios: dict[str, ScenarioSpec] = Field(default_factory=lambda: {"nominal": ScenarioSpec()})
    validation: Optional[ValidationSpec] = None

    @property
    def scale_names(self) -> list[str]:
        return list(self.genome.scales) if self.genome is not None else []

    @model_validator(mode="after")
    def _check(self) -> "OdeSpec":
        pl = self.plant
        params = list(pl.params)
        ctl = self.controller
        if ctl.type == "pid":
            for key in ("fis", "genome"):
                if getattr(self, key) is not None:
                    raise field_error((key,), f"controller type pid has no FIS ({key}: is for types fis and "
                                      "fuzzy_pid); remove it")
        elif self.fis is None:
            raise field_error(("fis",), f"controller type {ctl.type} needs the fis: section")
        fis_out = [v.name for v in self.fis.outputs] if self.fis is not None and ctl.type == "fis" else []
        taken = {n: "plant state" for n in pl.states}
        taken.update({n: "plant input" for n in pl.inputs})
        taken.update({n: "plant param" for n in params})
        for kind, names in (("gains", list(ctl.gains)), ("scales", self.scale_names)):
            loc0 = ("controller", "gains") if kind == "gains" else ("genome", "scales")
            for n in names:
                if n in RESERVED or n in taken:
                    what = "reserved (t time, r the reference, pi)" if n in RESERVED else f"a {taken[n]} name"
                    raise field_error(loc0 + (n,), f"{n!r} is {what}")
                taken[n] = "gain" if kind == "gains" else "scale"
        for n in fis_out:
            if n in taken:
                raise field_error(("fis", "outputs"), f"FIS output {n!r} is also a {taken[n]} name")
        for n, v in ctl.gains.items():
            if not math.isfinite(v):
                raise field_error(("controller", "gains", n), f"gain {n} must be finite, got {v}")
        base = list(pl.states) + params + list(ctl.gains) + self.scale_names + ["t", "r"]
        _expr(self.cost.output, list(pl.states) + params + ["t"], ("cost", "output"))
        used = check_controller(self, taken, base, fis_out)
        for n in self.scale_names:
            if n not in used:
                raise field_error(("genome", "scales", n), f"scale {n!r} is not used by any controller "
                                  "expression")
        _expr(self.cost.output, list(pl.states) + params + ["t"], ("cost", "output"))
        known = metric_names(pl)
        for k, w in self.cost.terms.items():
            if k not in known:
                raise field_error(("cost", "terms", k), f"unknown metric {k!r}; metrics are {', '.join(known)}")
            if not (math.isfinite(w) and w >= 0):
                raise field_error(("cost", "terms", k), f"weight must be finite and >= 0, got {w}")
        for k, b in self.cost.bounds.items():
            if k not in pl.states:
                raise field_error(("cost", "bounds", k), f"unknown state {k!r}; states are {list(pl.states)}")
            _expr(b, params, ("cost", "bounds", k))
        if not self.scenarios:
            raise field_error(("scenarios",), "at least one scenario is needed (or leave scenarios: out)")
        sets = [(("scenarios",), self.scenarios)]
        if self.validation is not None:
            sets.append((("validation", "scenarios"), self.validation.scenarios))
            for s, sc in self.validation.scenarios.items():
                if s in self.scenarios:
                    raise field_error(("validation", "scenarios", s), f"held-out scenario {s!r} is also a training "
                                      "scenario: the held-out set must be disjoint from scenarios:")
                same = [t for t, tr in self.scenarios.items() if tr == sc]
                if same:
                    raise field_error(("validation", "scenarios", s), f"held-out scenario {s!r} is the training "
                                      f"scenario {same[0]!r} under another name: the held-out set must be "
                                      "disjoint from scenarios:")
        refs = [(("reference",), self.reference)] + [
            (where + (s, "reference"), sc.reference) for where, group in sets for s, sc in group.items()
            if sc.reference]
        for loc, ref in refs:
            if ref.signal is not None:
                _expr(ref.signal, params + ["t"], loc + ("signal",))
            else:
                _expr(ref.step, params, loc + ("step",))  # type: ignore[arg-type]
        for where, group in sets:
            for s, sc in group.items():
                for p in sc.params:
                    if p not in params:
                        raise field_error(where + (s, "params", p), f"unknown plant param {p!r}; params are "
                                          f"{params}")
                for x, v in sc.initial.items():
                    if x not in pl.states:
                        raise field_error(where + (s, "initial", x), f"unknown state {x!r}; states are "
                                          f"{list(pl.states)}")
                    _expr(v, params, where + (s, "initial", x))
        _check_sim(self.sim, params, isinstance(pl, OdePlantSpec))
        if self.sim.method == "exact":
            _check_exact(self)
        return self


def _check_sim(sim: SimSpec, params: list[str], compiled: bool) -> None:
    """What the unified ``sim:`` (gfstool.sim.closed_loop.SimSpec) means under case: ode."""
    if "t_end" not in sim.model_fields_set:
        raise field_error(("sim",), "give the simulated time: t_end (or horizon) in s, a number or an "
                          "expression of the plant params")
    if isinstance(sim.t_end, str):
        _expr(sim.t_end, params, ("sim", "t_end"))
    for key in ("exact_hold", "tail"):
        if key in sim.model_fields_set and getattr(sim, key) not in (False, "none"):
            raise field_error(("sim", key), f"sim.{key} is for case: cart (a FIS reading plant states directly); "
                              "case: ode integrates with dop853, rk45, rk4, euler, zoh or exact: remove it")
    if sim.method == "zoh" and sim.control_dt is not None:
        raise field_error(("sim", "control_dt"), "method zoh samples every dt; for another period use method: "
                          "dop853 with control_dt")
    if sim.method in ("rk4", "euler") and "dt" not in sim.model_fields_set:
        raise field_error(("sim", "dt"), f"method {sim.method} needs its fixed step dt (s)")
    if not compiled and sim.method not in ("rk4", "euler"):
        raise field_error(("sim", "method"), f"a python plant runs on the numpy fixed-step loop: method rk4 or "
                          f"euler, not {sim.method} (write the plant as type: ode for the adaptive methods)")


def _check_exact(spec: "OdeSpec") -> None:
    """``sim.method: exact`` needs a sampled controller, a plant and cost output proven affine
    (gfstool.sim.ode_affine) and step references that change on the control grid."""
    from gfstool.sim.ode_affine import nonaffine_parts

    sim = spec.sim
    if sim.control_dt is None:
        raise field_error(("sim", "control_dt"), "method exact holds a sampled controller: give its period "
                          "control_dt (s)")
    bad = nonaffine_parts(spec.plant, spec.cost.output)
    if bad:
        raise field_error(("sim", "method"), f"method exact needs a plant affine in its states and inputs and a "
                          f"cost output affine in the states (no t); not affine: {', '.join(bad)} (use dop853 "
                          "or rk4)")
    held = spec.validation.scenarios if spec.validation is not None else {}
    groups = ((("scenarios",), spec.scenarios), (("validation", "scenarios"), held))
    for where, ref in [(("reference",), spec.reference)] + [
            (group + (k, "reference"), sc.reference) for group, scs in groups for k, sc in scs.items()]:
        if ref is None:
            continue
        if ref.signal is not None:
            raise field_error(where + ("signal",), "method exact needs step references (a signal changes "
                              "between samples); use dop853 or rk4")
        k = ref.at / sim.control_dt
        if abs(k - round(k)) > 1e-9 * max(1.0, k):
            raise field_error(where + ("at",), f"method exact: the step at {ref.at:g} s must fall on the control "
                              f"grid (a multiple of control_dt = {sim.control_dt:g} s)")




__all__ = ["OdeSpec", "CostSpec", "HEADER_KEY", "RESERVED", "ReferenceSpec", "ScenarioSpec", "ValidationSpec",
           "metric_names"]
