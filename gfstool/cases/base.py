"""The contract between a case study and the rest of gfstool: ``Problem`` (what the GA evaluates) and ``Case``
(what the commands and the library call), both abstract base classes every case inherits.

A Problem is what pymoo calls a problem: it evaluates a whole population ``X (n, G)`` at once and knows how to
turn a genome back into a FIS. It must be picklable (``--workers`` sends it to other processes).

Every method the CLI and the library call on a case is declared on ``Case`` with typed arguments; a capability a
case does not have is a default here (no rule traces, no sweep, no after-tune report, no seed-study target), so
no caller asks ``hasattr``. Why abstract base classes and not protocols: docs/internals.md ("Problems and cases").
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, ClassVar, TypedDict

import numpy as np

from gfstool.errors import SpecError
from gfstool.ga.space import GeneSpace
from gfstool.spec.fis import FisSpec

if TYPE_CHECKING:
    from gfstool.fis.explain import RuleTrace

#: the figure formats ``plot`` writes unless told otherwise
FORMATS: tuple[str, ...] = ("png", "svg")


class Problem(ABC):
    """A population evaluator for the GA. Subclasses set ``space`` and define the four abstract methods."""

    space: GeneSpace

    @abstractmethod
    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Costs and metrics of ``X (n, G)``: a dict with key ``cost`` (n,) and any metric (n,). Named
        constraint violations (>= 0, 0 = satisfied) go in keys ``violation.<name>`` (n,) and their sum in
        ``violation`` (``with_violations``); ``cost`` is +inf only where the evaluation could not be completed,
        and why goes in keys ``failure.<reason>`` (n,) flags (``with_failures``)."""

    @abstractmethod
    def repair(self, X: np.ndarray) -> np.ndarray:
        """A valid copy of ``X`` (pure)."""

    @abstractmethod
    def initial(self) -> np.ndarray | None:
        """Seed genomes for generation 0, (k, G), or None."""

    @abstractmethod
    def to_fis_spec(self, x: np.ndarray) -> FisSpec:
        """The FIS an individual encodes (written as best.fis)."""

    @property
    def objective_names(self) -> tuple[str, ...]:
        """Several named objectives (``evaluate`` then adds ``objective.<name>`` (n,)): NSGA-II runs; () a
        single cost."""
        return ()

    @property
    def violation_names(self) -> tuple[str, ...]:
        """The named constraints ``evaluate`` returns as ``violation.<name>`` (NSGA-II keeps them apart)."""
        return ()

    @property
    def objectives_pick(self) -> str | None:
        """The spec's rule for the Pareto-front member that becomes best.fis (``knee``, ``weights=...``)."""
        return None

    def fis_header(self, x: np.ndarray) -> dict[str, Any] | None:
        """What best.fis's header records beside the FIS for individual ``x (G,)`` (genes, scales, plant
        params: what ``simulate --fis best.fis`` needs to fly the tuned controller); None: nothing."""
        return None

    #: bytes one individual's evaluation needs (a number, or a method returning one); None: unknown. With the
    #: memory budget it caps the rows of an evaluation chunk (``gfstool.ga.executor.bytes_per_individual``).
    bytes_per_individual: Any = None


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


class Targets(TypedDict):
    """A seed study's verdict on one tuned individual: ``met`` (None: the case sets no target here) and the
    checks behind it (``{"what", "value", "met"}`` each)."""

    met: bool | None
    checks: list[dict[str, Any]]


class Case(ABC):
    """A case study as the commands see it: a GA problem, a simulation report, figures, and the optional
    capabilities (defaults: the case has none). ``name`` is the ``case:`` value. Subclasses define
    ``problem``, ``simulate`` and ``plot``; they override the others where they have something to offer."""

    name: ClassVar[str]

    @abstractmethod
    def problem(self) -> Problem:
        """The GA problem of the spec's genome (SpecError when the spec has nothing to tune)."""

    @abstractmethod
    def simulate(self, fis: FisSpec | None = None, controller: str | None = None, *,
                 fis_header: dict[str, Any] | None = None) -> Report:
        """``gfstool simulate``: ``fis`` (default: the spec's own) or the named ``controller`` in closed loop;
        ``fis_header``: the header of the FIS file (a tuned run's genes, scales, plant params)."""

    def sweep(self, sweep: str, controller: str | None = None, fis: FisSpec | None = None, *,
              out: str | None = None, formats: tuple[str, ...] = FORMATS) -> Report:
        """``gfstool simulate --sweep PARAM=LO:HI:N``: a robustness sweep, figures into ``out``. Default: the
        case has none (a one-line SpecError naming the option and the case)."""
        raise SpecError(f"--sweep is not available for the {self.name} case (only case: f4 has a sweep)")

    @abstractmethod
    def plot(self, out_dir: str, fis: FisSpec | None = None, run_dir: str | None = None,
             formats: tuple[str, ...] = FORMATS) -> list[str]:
        """``gfstool plot``: the case's figures into ``out_dir`` (of ``fis``, or of ``run_dir``'s best FIS);
        the paths written."""

    def after_tune(self, best: FisSpec, x: np.ndarray) -> Report | None:
        """The report a tune ends with (``TuneResult.report``), for the best FIS ``best`` and its genes
        ``x (G,)``; None: the case has none."""
        return None

    def study_targets(self, best: FisSpec, x: np.ndarray) -> Targets:
        """A seed study's target check of one tuned individual (cheaper than ``after_tune``); default: none."""
        return {"met": None, "checks": []}

    def supports_traces(self) -> bool:
        """Whether ``rule_traces`` works for this spec (``simulate --trace``, coverage, prune candidates)."""
        return False

    def trace_scenarios(self) -> list[str]:
        """The scenario names ``rule_traces`` can trace (empty without traces)."""
        return []

    def rule_traces(self, fis: FisSpec | None = None, fis_header: dict[str, Any] | None = None,
                    scenarios: list[str] | None = None) -> list[RuleTrace]:
        """Rule activity along the closed loop of ``fis`` (default the spec's), one trace per scenario of
        ``scenarios`` (default all)."""
        raise SpecError(f"case {self.name!r} does not record rule traces "
                        "(available for the cart case and ode cases whose FIS gives the plant input)")


class GenomeProblem(Problem):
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
