"""What a tune records and returns: history.csv's rows (``history_csv``), the generations and polish steps
of a run (``phase_counts``), the failure counts summed over generations (``total_failures``) and the
``TuneResult`` of ``gfstool.tune.run_tune`` with its summary."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from typing import Any

from gfstool.cases.base import Case, Problem, Report
from gfstool.ga.engine import HISTORY_FIELDS
from gfstool.ga.nsga2 import Nsga2
from gfstool.ga.optimizer import Optimizer
from gfstool.rundir import jsonable


def history_csv(ga: Optimizer) -> str:
    """history.csv: the thesis GA's 8 columns; with ``constraints: feasibility`` also feasible, min_violation and
    best_violation (the feasibility per generation; run.json's "feasibility" has it for every run)."""
    if isinstance(ga, Nsga2):  # NSGA-II: its own columns (gfstool.ga.nsga2)
        return ga.history_csv()
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    extra = ga.spec.constraints == "feasibility"
    w.writerow(HISTORY_FIELDS if extra else HISTORY_FIELDS[:8])
    for row in ga.history:
        vals = [row.generation, row.best, row.mean, row.median, row.worst, row.evaluations,
                round(row.elapsed_s, 3), row.failed]
        if extra:
            vals += [row.feasible, row.min_violation, row.best_violation]
        w.writerow([repr(v) if isinstance(v, float) else v for v in vals])
    return buf.getvalue()


def phase_counts(ga: Optimizer) -> tuple[int, int]:
    """(generations, polish steps) of a run: the generations bred after generation 0 in the optimizer's main
    phase (``ga.termination.generations`` for a whole run without a polish step), and the polish iterations
    evaluated after it (each one history row, ``gfstool.ga.polish``), 0 without a polish."""
    start = ga.polish_start
    if start is None:
        return ga.generation, 0
    return start - 1, len(ga.history) - start


@dataclass
class TuneResult:
    """``generations``: the main phase's bred generations and ``polish_steps`` the polish iterations after it
    (``phase_counts``); ``len(ga.history)`` = generations + 1 + polish_steps for a finished run."""

    out: str
    best_cost: float
    best_metrics: dict[str, Any]
    generations: int
    evaluations: int
    wall_s: float
    status: str
    ga: Optimizer
    case: Case
    problem: Problem
    executor: dict[str, Any] = field(default_factory=dict)
    memory: dict[str, Any] = field(default_factory=dict)
    prune_candidates: list[dict[str, Any]] | None = None
    #: {reason: evaluations} over the whole run (elites are not re-evaluated, so each is counted once)
    failures: dict[str, int] = field(default_factory=dict)
    #: the case's after-tune report of the best individual (``Case.after_tune``); None when the case has none,
    #: no individual has a finite cost, or the tune was run with ``after_tune=False``
    report: Report | None = None
    polish_steps: int = 0

    def summary(self) -> dict[str, Any]:
        ex = {"executor": self.executor.get("kind"), "workers": self.executor.get("workers")}
        if "scheduler" in self.executor:
            ex["scheduler"] = self.executor["scheduler"]
        mem = {k: self.memory.get(k) for k in ("peak_rss_mb", "memory_budget_mb", "max_rows")}
        return jsonable({"best_cost": self.best_cost, "generations": self.generations,
                         "polish_steps": self.polish_steps, "evaluations": self.evaluations, "wall_s": round(self.wall_s, 3), "out": self.out,
                         "status": self.status, **ex, **mem, "failures": self.failures, "metrics": self.best_metrics,
                         "prune_candidates": self.prune_candidates,
                         **({"report": self.report.data} if self.report is not None else {})})


def total_failures(per_generation: list[dict[str, int]]) -> dict[str, int]:
    """{reason: count} summed over the generations, largest first."""
    total: dict[str, int] = {}
    for counts in per_generation:
        for reason, n in counts.items():
            total[reason] = total.get(reason, 0) + int(n)
    return dict(sorted(total.items(), key=lambda kv: (-kv[1], kv[0])))
