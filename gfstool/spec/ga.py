"""Pydantic model of the genetic algorithm's settings (the ``ga:`` section of a run spec).

Example (all keys optional; these are the thesis's values, section 2.4)::

    ga:
      population: 20
      composition: {elites: 3, crossover: 10, mutated: 5, immigrants: 2}
      selection: {type: tournament, k: 3}          # or {type: ranked_triangular}
      crossover: {type: blx_alpha, alpha: null}     # null = the thesis's adaptive BLX; or {type: flat}
      rule_crossover: {type: n_point, points: 2}
      mutation: {type: non_uniform, b: 1.5, genes: 2}
      rule_mutation: {type: redraw, genes: 1}
      termination: {generations: 50, target_cost: null, stagnation: null}
      seed: 1
      constraints: death      # or feasibility (Deb's rules; docs/ga.md)
      polish: null            # or {method: pattern | valley, fraction: 0.2, step: 0.02}
      thesis: false           # true: the thesis GA (optimizer ga, death, no polish), whatever the spec says
      optimizer: ga           # or shade, cmaes, pso (docs/ga.md); each has its own section below
      shade: {population: null, memory: 6, p_best: 0.11, archive: 1.0}
      cmaes: {sigma0: 0.3, population: null, increase: 2.0}
      pso: {population: null, inertia: 0.7298, c1: 1.49618, c2: 1.49618, topology: global,
            vmax: 0.5}

Every optimizer spends the same budget, ``budget()`` evaluations (the thesis GA's; 870 for the defaults), and
honours ``termination.target_cost``/``stagnation``, ``seed``, ``constraints`` and ``polish``; the GA-only keys
(composition, operators) then only set the budget. ``composition`` must sum to ``population``. Given only
``population``, the composition scales the thesis's proportions 3:10:5:2 (see ``scaled_composition``); given
only ``composition``, the population is its sum.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Union

from pydantic import Field, model_validator

from gfstool.spec.base import StrictModel, field_error

THESIS_POPULATION = 20


class Composition(StrictModel):
    """How each new generation is made up: kept elites, crossover children, mutated copies of some
    crossover children, random immigrants."""

    elites: int = Field(3, ge=0)
    crossover: int = Field(10, ge=0)
    mutated: int = Field(5, ge=0)
    immigrants: int = Field(2, ge=0)

    @property
    def total(self) -> int:
        return self.elites + self.crossover + self.mutated + self.immigrants

    @model_validator(mode="after")
    def _mutated_from_children(self) -> "Composition":
        if self.mutated > self.crossover:
            raise field_error(
                ("mutated",),
                f"mutated ({self.mutated}) cannot exceed crossover ({self.crossover}): mutated individuals are "
                "mutated copies of distinct crossover children"
            )
        return self


def scaled_composition(population: int) -> Composition:
    """The thesis's 3 : 10 : 5 : 2 (of 20) scaled to ``population``, rounding half up.

    elites = max(1, round(0.15 P)), mutated = round(0.25 P), immigrants = round(0.10 P), crossover = the rest;
    if the rest is smaller than mutated, mutated slots become crossover slots. P = 20 gives 3/10/5/2,
    P = 10 gives 2/4/3/1, P = 50 gives 8/24/13/5.
    """

    def r(v: float) -> int:
        return int(math.floor(v + 0.5))

    e = max(1, r(0.15 * population))
    m = r(0.25 * population)
    i = r(0.10 * population)
    c = population - e - m - i
    while c < m:
        m -= 1
        c += 1
    return Composition(elites=e, crossover=c, mutated=m, immigrants=i)


class TournamentSpec(StrictModel):
    """Tournament of k distinct individuals; losers go back, winners do not (thesis 2.4.3)."""

    type: Literal["tournament"] = "tournament"
    k: int = Field(3, ge=1)


class RankedTriangularSpec(StrictModel):
    """Draw with replacement from the ranked population, triangular over ranks (thesis 1.2.1)."""

    type: Literal["ranked_triangular"] = "ranked_triangular"


class BlxAlphaSpec(StrictModel):
    """BLX-alpha; ``alpha: null`` is the thesis's adaptive form, a number is classic BLX-alpha (clipped)."""

    type: Literal["blx_alpha"] = "blx_alpha"
    alpha: float | None = Field(None, ge=0, allow_inf_nan=False)


class FlatSpec(StrictModel):
    """Flat crossover with complementary children (eqs 1.1-1.2)."""

    type: Literal["flat"] = "flat"


class NPointSpec(StrictModel):
    """n-point crossover of the integer (rule) genes."""

    type: Literal["n_point"] = "n_point"
    points: int = Field(2, ge=1)


class NonUniformSpec(StrictModel):
    """Michalewicz's non-uniform mutation of ``genes`` real genes per mutated child."""

    type: Literal["non_uniform"] = "non_uniform"
    b: float = Field(1.5, gt=0, allow_inf_nan=False)
    genes: int = Field(2, ge=0)


class RedrawSpec(StrictModel):
    """Redraw ``genes`` integer genes per mutated child."""

    type: Literal["redraw"] = "redraw"
    genes: int = Field(1, ge=0)


class TerminationSpec(StrictModel):
    """Stop after ``generations`` bred generations (generation 0 is the random one, so generations + 1
    populations are evaluated), or as soon as the best cost is <= ``target_cost``, or after ``stagnation``
    generations in a row without a strict improvement of the best cost."""

    generations: int = Field(50, ge=0)
    target_cost: float | None = Field(None, allow_inf_nan=False)
    stagnation: int | None = Field(None, ge=1)


class PolishSpec(StrictModel):
    """A local search around the best individual for the last ``fraction`` of the evaluation budget
    (``gfstool.ga.polish``): ``pattern`` (compass poll + pattern move) or ``valley`` (predictor-corrector:
    every trial point corrected along the stiff gene, ``gfstool.ga.valley``). ``step``: the first poll step as
    a fraction of each gene's range; ``min_step``: the smallest. ``valley`` only: ``probe``, the step (fraction
    of the range) that finds the stiff gene; ``line_evals``, evaluations per correction."""

    method: Literal["pattern", "valley"] = "pattern"
    fraction: float = Field(0.2, gt=0, lt=1, allow_inf_nan=False)
    step: float = Field(0.02, gt=0, le=1, allow_inf_nan=False)
    min_step: float = Field(1e-6, gt=0, allow_inf_nan=False)
    probe: float = Field(1e-3, gt=0, le=1, allow_inf_nan=False)
    line_evals: int = Field(6, ge=2)


class ShadeSpec(StrictModel):
    """Success-history adaptive differential evolution (Tanabe & Fukunaga 2013): current-to-pbest/1/bin with
    an archive. ``population: null`` is ``ga.population``; ``memory`` is H, the length of the F / CR
    histories; ``p_best`` the fraction of the population the pbest is drawn from; ``archive`` the archive
    size as a multiple of the population."""

    population: int | None = Field(None, ge=4)
    memory: int = Field(6, ge=1)
    p_best: float = Field(0.11, gt=0, le=1, allow_inf_nan=False)
    archive: float = Field(1.0, ge=0, allow_inf_nan=False)


class CmaesSpec(StrictModel):
    """CMA-ES with IPOP restarts (the ``cmaes`` package; CMA-ES with margin for integer genes).
    ``sigma0``: first step size as a fraction of each gene's range; ``population: null``: CMA-ES's default
    4 + floor(3 ln G) for the first run; ``increase``: factor on the population at each restart."""

    sigma0: float = Field(0.3, gt=0, le=1, allow_inf_nan=False)
    population: int | None = Field(None, ge=2)
    increase: float = Field(2.0, ge=1, allow_inf_nan=False)


class PsoSpec(StrictModel):
    """Particle swarm with a constriction-equivalent inertia (Clerc & Kennedy 2002: w 0.7298, c1 = c2 1.49618).
    ``population: null`` is ``ga.population``; ``topology``: ``global`` (one best for the swarm) or ``ring``
    (each particle follows the best of itself and its two neighbours); ``vmax``: speed limit as a fraction
    of each gene's range."""

    population: int | None = Field(None, ge=2)
    inertia: float = Field(0.7298, ge=0, lt=1, allow_inf_nan=False)
    c1: float = Field(1.49618, ge=0, allow_inf_nan=False)
    c2: float = Field(1.49618, ge=0, allow_inf_nan=False)
    topology: Literal["global", "ring"] = "global"
    vmax: float = Field(0.5, gt=0, le=1, allow_inf_nan=False)


OPTIMIZERS: tuple[str, ...] = ("ga", "shade", "cmaes", "pso")

Selection = Annotated[Union[TournamentSpec, RankedTriangularSpec], Field(discriminator="type")]
Crossover = Annotated[Union[BlxAlphaSpec, FlatSpec], Field(discriminator="type")]


class GaSpec(StrictModel):
    """Settings of the genetic algorithm (defaults: the thesis, section 2.4)."""

    population: int = Field(THESIS_POPULATION, ge=2)
    composition: Composition = Field(default_factory=Composition)
    selection: Selection = Field(default_factory=TournamentSpec)
    crossover: Crossover = Field(default_factory=BlxAlphaSpec)
    rule_crossover: NPointSpec = Field(default_factory=NPointSpec)
    mutation: NonUniformSpec = Field(default_factory=NonUniformSpec)
    rule_mutation: RedrawSpec = Field(default_factory=RedrawSpec)
    termination: TerminationSpec = Field(default_factory=TerminationSpec)
    seed: int = Field(1, ge=0)
    constraints: Literal["death", "feasibility"] = "death"
    polish: PolishSpec | None = None
    thesis: bool = False
    #: nsga2: several objectives (the case's ``objectives:``, gfstool.ga.nsga2); chosen by default with them
    optimizer: Literal["ga", "shade", "cmaes", "pso", "nsga2"] = "ga"
    shade: ShadeSpec = Field(default_factory=ShadeSpec)
    cmaes: CmaesSpec = Field(default_factory=CmaesSpec)
    pso: PsoSpec = Field(default_factory=PsoSpec)

    @model_validator(mode="before")
    @classmethod
    def _fill_composition(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        if data.get("thesis") is True:  # the thesis's GA one --set away from a spec that changed these
            data = {**data, "constraints": "death", "polish": None, "optimizer": "ga"}
        has_pop = data.get("population") is not None
        has_comp = data.get("composition") is not None
        if has_pop and not has_comp:
            pop = data["population"]
            if isinstance(pop, int) and not isinstance(pop, bool) and pop >= 2:
                data = {**data, "composition": scaled_composition(pop).model_dump()}
        elif has_comp and not has_pop and isinstance(data["composition"], dict):
            defaults = Composition.model_fields
            comp = data["composition"]
            try:
                total = sum(int(comp.get(k, defaults[k].default)) for k in defaults)
            except (TypeError, ValueError):
                return data  # field validation reports the bad value
            data = {**data, "population": total}
        return data

    @model_validator(mode="after")
    def _consistent(self) -> "GaSpec":
        c = self.composition
        if c.total != self.population:
            raise field_error(
                ("composition",),
                f"composition elites + crossover + mutated + immigrants = {c.elites} + {c.crossover} + "
                f"{c.mutated} + {c.immigrants} = {c.total}, but population is {self.population}"
            )
        if c.elites >= self.population:
            raise field_error(
                ("composition", "elites"), f"elites ({c.elites}) must be smaller than population ({self.population})"
            )
        if isinstance(self.selection, TournamentSpec) and self.selection.k > self.population:
            raise field_error(
                ("selection", "k"), f"tournament size {self.selection.k} cannot exceed population ({self.population})"
            )
        return self

    def budget(self) -> int:
        """Evaluations of the thesis's GA with these settings: population + generations * (population - elites);
        a polish step spends the last part of the same budget."""
        return self.population + self.termination.generations * (self.population - self.composition.elites)

    def ga_generations(self) -> int:
        """Bred generations of the GA phase: all of them, or, with a polish step, as many as fit in the budget
        left once the polish fraction (rounded) is set aside."""
        if self.polish is None:
            return self.termination.generations
        per = self.population - self.composition.elites
        left = self.budget() - int(round(self.polish.fraction * self.budget())) - self.population
        return max(0, left // per)
