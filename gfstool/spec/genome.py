"""Pydantic model of a genome template: how GA genes map onto a FIS spec (see docs/genome.md).

Example (the thesis's 7-gene reduction of the two-cart FIS, section 2.4.1)::

    genome:
      genes: {iTrap1: [0.05, 1], center: [45, 55], iTriBase1: [0.05, 1], ...}
      terms:
        x2.Far: [0, 0, center - iTrap1, center + iTrap1]
        F.Zero: [-oTriBase, 0, oTriBase]
      free: [v2]               # every point of v2's MFs is a gene
      rules: true              # every rule consequent is an integer gene
      scales: {e: [0.1, 10]}   # scaling factors returned to the controller
      initial: true            # seed generation 0 with the FIS's own genes

This module checks what needs no FIS (names, bounds, expression syntax); ``gfstool.genome.build_genome``
checks the template against the FIS.
"""

from __future__ import annotations

import math
from typing import Any, Union

from pydantic import Field, field_validator, model_validator

from gfstool.errors import SpecError
from gfstool.expr import compile_expr
from gfstool.spec.base import StrictModel, field_error
from gfstool.spec.fis import SHAPES, _check_identifier

Point = Union[float, str]


class TermTemplate(StrictModel):
    """The parameters of one term as numbers or expressions of named genes.

    YAML: a list ``[0, 0, "center - iTrap1", "center + iTrap1"]`` (the shape follows from the count: the
    term's own shape if it takes that many parameters, else 3 -> tri, 4 -> trap) or a mapping with one
    shape ``{gauss: ["sigma", 50]}``.
    """

    type: str | None = None
    points: list[Point] = Field(min_length=1)

    @model_validator(mode="before")
    @classmethod
    def _short_form(cls, data: Any) -> Any:
        if isinstance(data, (list, tuple)):
            _check_points(data, ())
            return {"points": list(data)}
        if isinstance(data, dict) and "points" not in data:
            shapes = [k for k in data if k in SHAPES]
            if len(data) != 1 or len(shapes) != 1:
                raise ValueError(f"a term template is a list of points or one shape {{tri: [...]}}, "
                                 f"got keys {list(data)}")
            _check_points(data[shapes[0]], (shapes[0],))
            return {"type": shapes[0], "points": data[shapes[0]]}
        return data

    @field_validator("type")
    @classmethod
    def _type(cls, v: str | None) -> str | None:
        if v is not None and v not in SHAPES:
            raise ValueError(f"unknown shape {v!r}; shapes are {', '.join(SHAPES)}")
        return v


def _check_points(points: Any, path: tuple[Any, ...]) -> None:
    if isinstance(points, (list, tuple)):
        for i, p in enumerate(points):
            if isinstance(p, bool) or p is None:
                raise field_error(path + (i,), f"a point is a number or an expression string, got {p!r}")


def _bounds(name: str, v: tuple[float, float], path: tuple[Any, ...]) -> None:
    lo, hi = v
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise field_error(path, f"{name}: bounds [{lo}, {hi}] must be finite")
    if lo > hi:
        raise field_error(path, f"{name}: lower bound {lo} exceeds upper bound {hi}")


class GenomeSpec(StrictModel):
    """A genome template. Gene order: ``genes`` (as written), free points (variable, term, point order),
    rule consequents (rule order, then output order), ``scales`` (as written)."""

    genes: dict[str, tuple[float, float]] = Field(default_factory=dict)
    terms: dict[str, TermTemplate] = Field(default_factory=dict)
    free: list[str] = Field(default_factory=list)
    rules: Union[bool, list[str]] = False
    scales: dict[str, tuple[float, float]] = Field(default_factory=dict)
    initial: bool = False

    @model_validator(mode="after")
    def _check(self) -> "GenomeSpec":
        for kind in ("genes", "scales"):
            for name, b in getattr(self, kind).items():
                try:
                    _check_identifier(name, "gene name")
                except ValueError as exc:
                    raise field_error((kind, name), str(exc)) from None
                _bounds(name, b, (kind, name))
        both = set(self.genes) & set(self.scales)
        if both:
            name = sorted(both)[0]
            raise field_error(("scales", name), f"{name!r} is both a gene and a scaling factor")
        used: set[str] = set()
        for key, tmpl in self.terms.items():
            if key.count(".") != 1 or not all(key.split(".")):
                raise field_error(("terms", key), f"a term is addressed as variable.term, got {key!r}")
            for i, p in enumerate(tmpl.points):
                if isinstance(p, str):
                    try:
                        used.update(compile_expr(p, self.genes).names_used)
                    except SpecError as exc:
                        raise field_error(("terms", key, i), str(exc)) from None
                elif not math.isfinite(p):
                    raise field_error(("terms", key, i), f"point {p} must be finite")
        unused = [g for g in self.genes if g not in used]
        if unused:
            raise field_error(("genes", unused[0]), f"gene {unused[0]!r} is not used by any term expression")
        for i, v in enumerate(self.free):
            if self.free.index(v) != i:
                raise field_error(("free", i), f"variable {v!r} listed twice")
        if isinstance(self.rules, list):
            for i, v in enumerate(self.rules):
                if self.rules.index(v) != i:
                    raise field_error(("rules", i), f"output {v!r} listed twice")
        return self

    @property
    def is_empty(self) -> bool:
        """True when the template has no gene at all."""
        return not (self.genes or self.free or self.rules or self.scales)


__all__ = ["GenomeSpec", "TermTemplate"]
