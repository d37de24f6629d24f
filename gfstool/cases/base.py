"""What a case study provides to the runner: a Problem for the GA, simulation reports and figures.

A Problem is what pymoo calls a problem: it evaluates a whole population ``X (n, G)`` at once and knows how to
turn a genome back into a FIS. It must be picklable (``--workers`` sends it to other processes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Protocol

import numpy as np

from gfstool.ga.space import GeneSpace
from gfstool.spec.fis import FisSpec


class Problem(Protocol):
    space: GeneSpace

    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Costs and metrics of ``X (n, G)``: a dict with key ``cost`` (n,) and any metric (n,). Named
        constraint violations (>= 0, 0 = satisfied) go in keys ``violation.<name>`` (n,) and their sum in
        ``violation`` (``with_violations``); ``cost`` is +inf only where the evaluation could not be completed,
        and why goes in keys ``failure.<reason>`` (n,) flags (``with_failures``)."""

    def repair(self, X: np.ndarray) -> np.ndarray:
        """A valid copy of ``X`` (pure)."""

    def initial(self) -> np.ndarray | None:
        """Seed genomes for generation 0, (k, G), or None."""

    def to_fis_spec(self, x: np.ndarray) -> FisSpec:
        """The FIS an individual encodes (written as best.fis)."""


VIOLATION_PREFIX = "violation."
#: ``failure.<reason>`` (n,) flags: why an evaluation could not be completed (its cost is then non-finite)
FAILURE_PREFIX = "failure."
#: the reason counted for a non-finite cost no ``failure.<reason>`` flag explains
UNEXPLAINED_FAILURE = "non-finite cost"


def with_violations(out: dict[str, np.ndarray], **named: np.ndarray) -> dict[str, np.ndarray]:
    """``out`` plus ``violation.<name>`` for each named violation (n,) and their total ``violation`` (n,)."""
    total = None
    for name, v in named.items():
        v = np.asarray(v, dtype=float).reshape(-1)
        out[VIOLATION_PREFIX + name] = v
        total = v.copy() if total is None else total + v
    if total is not None:
        out["violation"] = total
    return out


def with_failures(out: dict[str, np.ndarray], **named: np.ndarray) -> dict[str, np.ndarray]:
    """``out`` plus ``failure.<reason>`` (n,) float flags (1 = this individual failed for that reason)."""
    for name, flag in named.items():
        out[FAILURE_PREFIX + name] = np.asarray(flag, dtype=bool).reshape(-1).astype(float)
    return out


def failure_counts(out: dict[str, np.ndarray]) -> dict[str, int]:
    """{reason: individuals} of one evaluated batch: the ``failure.<reason>`` flags, and
    ``UNEXPLAINED_FAILURE`` for the non-finite costs none of them flags. Reasons that count 0 are left out."""
    cost = np.asarray(out["cost"], dtype=float).reshape(-1)
    explained = np.zeros(cost.shape, dtype=bool)
    counts: dict[str, int] = {}
    for key, flag in out.items():
        if key.startswith(FAILURE_PREFIX):
            f = np.asarray(flag, dtype=float).reshape(-1) > 0
            explained |= f
            if f.any():
                counts[key[len(FAILURE_PREFIX):]] = int(f.sum())
    rest = int((~np.isfinite(cost) & ~explained).sum())
    if rest:
        counts[UNEXPLAINED_FAILURE] = rest
    return counts


@dataclass
class Report:
    """The result of ``simulate``: metrics as a JSON-able document plus tables to print.

    ``tables``: list of (title, column names, rows); ``data``: what ``--json`` prints.
    """

    data: dict[str, Any]
    tables: list[tuple[str, list[str], list[list[Any]]]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


class Case(Protocol):
    name: str

    def problem(self) -> Problem: ...

    def simulate(self, fis: FisSpec | None = None, controller: str | None = None, **options: Any) -> Report: ...

    def plot(self, out_dir: str, fis: FisSpec | None = None, run_dir: str | None = None,
             formats: tuple[str, ...] = ("png", "svg")) -> list[str]: ...

    def after_tune(self, best: FisSpec, x: np.ndarray) -> Report | None:
        """Optional: a report printed at the end of a tune (e.g. the F-4 test on all conditions)."""


class GenomeProblem:
    """The plumbing every FIS-genome Problem shares: the validated spec is all that is pickled (``--workers``
    and Dask send the problem to other processes; compiled arrays are rebuilt there, lazily), the genome is
    built once from ``fis_template()``, and repair / initial genes / best FIS come from it. Subclasses define
    ``evaluate`` and may override ``fis_template`` (default ``spec.fis``) and ``_state_keys``."""

    _state_keys: tuple[str, ...] = ("spec",)

    def __init__(self, spec: Any):
        self.spec = spec
        self.space = self.genome.space  # builds the genome now: a bad template fails at load, not mid-run

    def __getstate__(self) -> dict[str, Any]:
        return {k: self.__dict__[k] for k in self._state_keys}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.space = self.genome.space

    def fis_template(self) -> FisSpec:
        return self.spec.fis

    @cached_property
    def genome(self):
        from gfstool.genome.template import build_genome

        return build_genome(self.spec.genome, self.fis_template())

    def repair(self, X: np.ndarray) -> np.ndarray:
        return self.genome.repair(X)

    def initial(self) -> np.ndarray | None:
        return self.genome.initial_genes()

    def to_fis_spec(self, x: np.ndarray) -> FisSpec:
        return self.genome.to_fis_spec(np.asarray(x, dtype=float))
