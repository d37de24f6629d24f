"""Pydantic model of several objectives (the ``objectives:`` section of a case spec) and the ``--pick`` rule.

Example::

    objectives: [Ts, overshoot, effort]          # shorthand for {names: [...]}
    objectives:
      names: [Ts, overshoot, effort]
      pick: knee                                 # or weights=1,0.5,0.2 (one weight per objective)

With several objectives ``gfstool tune`` runs NSGA-II (``gfstool.ga.nsga2``) and writes the Pareto front; ``pick``
says which front member becomes best.fis (``gfstool.pareto.pick``; ``--pick`` overrides it). Each case says
which names it knows (``validate_names``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

from pydantic import Field, field_validator, model_validator

from gfstool.errors import SpecError
from gfstool.spec.base import StrictModel, field_error
from gfstool.spec.wording import did_you_mean


@dataclass(frozen=True)
class Pick:
    """Which front member becomes best.fis: ``knee`` (weights None) or the least weighted sum of the
    normalised objectives (weights (k,), >= 0, not all 0)."""

    rule: str
    weights: tuple[float, ...] | None = None

    def __str__(self) -> str:
        if self.weights is None:
            return self.rule
        return "weights=" + ",".join(f"{w:g}" for w in self.weights)


def parse_pick(text: str, n_objectives: int | None = None, where: str = "--pick") -> Pick:
    """``'knee'`` or ``'weights=a,b,c'`` -> Pick; SpecError naming ``where`` otherwise (with ``n_objectives``
    the number of weights is checked too)."""
    t = str(text).strip()
    usage = "expected knee or weights=a,b,... (one weight >= 0 per objective)"
    if t == "knee":
        return Pick("knee")
    if not t.startswith("weights="):
        head = t.split("=", 1)[0]
        raise SpecError(f"{where} {text!r}: {usage}{did_you_mean(head, ('knee', 'weights'))}")
    try:
        w = tuple(float(v) for v in t[len("weights="):].split(","))
    except ValueError:
        raise SpecError(f"{where} {text!r}: the weights must be numbers; {usage}") from None
    if not all(math.isfinite(v) and v >= 0 for v in w) or not any(v > 0 for v in w):
        raise SpecError(f"{where} {text!r}: weights must be finite, >= 0 and not all 0")
    if n_objectives is not None and len(w) != n_objectives:
        raise SpecError(f"{where} {text!r}: {len(w)} weight(s) for {n_objectives} objectives")
    return Pick("weights", w)


class ObjectivesSpec(StrictModel):
    """Named objectives, all minimized (at least 2, distinct), and the pick rule."""

    names: list[str] = Field(min_length=2)
    pick: str = "knee"

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        return {"names": data} if isinstance(data, list) else data

    @field_validator("names")
    @classmethod
    def _distinct(cls, v: list[str]) -> list[str]:
        seen = [n for i, n in enumerate(v) if n in v[:i]]
        if seen:
            raise ValueError(f"objective {seen[0]!r} is named twice")
        return v

    @model_validator(mode="after")
    def _pick_ok(self) -> "ObjectivesSpec":
        try:
            parse_pick(self.pick, len(self.names), "pick")
        except SpecError as exc:
            raise field_error(("pick",), str(exc)) from None
        return self

    def validate_names(self, known: Iterable[str], path: tuple[Any, ...] = ("objectives",)) -> None:
        """Raise (a field error at ``path.names[i]``, for a model validator) for a name not in ``known``."""
        known = tuple(known)
        for i, n in enumerate(self.names):
            if n not in known:
                raise field_error((*path, "names", i), f"unknown objective {n!r}{did_you_mean(n, known)}; "
                                                        f"known: {', '.join(known)}")
