"""Seed studies: one tune per seed, each in its own run directory under one study directory, and the
distribution of the results (``gfstool tune SPEC --seeds 1-10``).

Layout: ``STUDY/seed-N/`` (an ordinary run directory: ``gfstool tune --resume STUDY/seed-N`` continues it) and
``STUDY/study.json`` (rewritten after every seed). Running the same study again resumes unfinished seeds and
reuses finished ones, so an interrupted study loses at most one seed's unfinished generations. A seed meets the
target when the case's ``study_targets(fis, x)`` says so (cart: J <= 0.3231; F-4: the after-tune targets; cases
without a target: ``Case.study_targets``'s default, met = None). The seeds' tunes skip the after-tune report.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from gfstool.cases.base import Case, Problem
from gfstool.errors import RunDirError, SpecError
from gfstool.experiment import Experiment
from gfstool.files import atomic_write_text
from gfstool.rundir import RunDir, json_text, jsonable

STUDY_FORMAT = "gfstool.study/1"


def parse_seeds(text: str) -> list[int]:
    """``"1-10"``, ``"1,3,5"``, ``"1-5,8"`` -> sorted distinct seeds; a bad range is a SpecError naming --seeds."""
    seeds: set[int] = set()
    for part in str(text).split(","):
        m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not m:
            raise SpecError(f"--seeds {text}: {part.strip()!r} is not N or N-M (e.g. --seeds 1-10 or 1,3,5)")
        a, b = int(m.group(1)), int(m.group(2) or m.group(1))
        if b < a:
            raise SpecError(f"--seeds {text}: range {a}-{b} runs backwards")
        seeds.update(range(a, b + 1))
    return sorted(seeds)


@dataclass
class SeedRun:
    """One seed's result: the best cost and violation, whether the case's target is met, the run directory."""

    seed: int
    out: str
    best_cost: float
    best_violation: float
    evaluations: int
    wall_s: float
    met: bool | None
    checks: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class Study:
    spec_path: str
    overrides: list[str]
    out: str
    runs: list[SeedRun]

    def summary(self) -> dict[str, Any]:
        """min / median / max of the best costs (feasible runs only when any run is feasible), how many runs
        meet the target, and the best run."""
        costs = np.array([r.best_cost for r in self.runs], dtype=float)
        ok = np.isfinite(costs) & (np.array([r.best_violation for r in self.runs]) == 0)
        use = costs[ok]
        best = min((r for r, k in zip(self.runs, ok) if k), key=lambda r: (r.best_cost, r.seed), default=None)
        known = [r.met for r in self.runs if r.met is not None]
        return {"seeds": len(self.runs), "feasible": int(ok.sum()),
                "min": float(use.min()) if use.size else math.nan,
                "median": float(np.median(use)) if use.size else math.nan,
                "max": float(use.max()) if use.size else math.nan,
                "met": int(sum(known)) if known else None,
                "best_seed": None if best is None else best.seed, "best_out": None if best is None else best.out}

    def to_dict(self) -> dict[str, Any]:
        return jsonable({"format": STUDY_FORMAT, "spec_path": self.spec_path, "overrides": self.overrides,
                         "summary": self.summary(), "runs": [asdict(r) for r in self.runs]})

    def table(self) -> tuple[str, list[str], list[list[str]]]:
        """(title, columns, rows): one row per seed, then min, median and max (with the count meeting the
        target)."""
        def f(v: float) -> str:
            return f"{v:.7f}" if math.isfinite(v) else "-"

        rows = [[str(r.seed), f(r.best_cost), f"{r.best_violation:.3g}", str(r.evaluations),
                 "-" if r.met is None else ("yes" if r.met else "no"), f"{r.wall_s:.1f}"] for r in self.runs]
        s = self.summary()
        met = "-" if s["met"] is None else f"{s['met']} of {s['seeds']}"
        rows += [["min", f(s["min"]), "", "", "", ""], ["median", f(s["median"]), "", "", "", ""],
                 ["max", f(s["max"]), "", "", met, ""]]
        return (f"seed study {self.out} (best: seed {s['best_seed']})",
                ["seed", "best cost", "violation", "evaluations", "target met", "wall (s)"], rows)


def _targets(case: Case, problem: Problem, x: np.ndarray | None) -> tuple[bool | None, list[dict[str, Any]]]:
    if x is None:
        return None, []
    t = case.study_targets(problem.to_fis_spec(x), x)
    return t["met"], list(t["checks"])


def _seed_exp(exp: Experiment, seed: int) -> Experiment:
    from gfstool.tune import _with_cli_overrides

    return _with_cli_overrides(exp, seed, None, None)


def _seed_run(exp: Experiment, root: Path, seed: int, workers: int | None, executor: str | None,
              scheduler: str | None) -> SeedRun:
    """Tune seed ``seed`` into ``root/seed-N``: resumed if unfinished, reused if finished with the same spec."""
    from gfstool.tune import run_tune

    d = root / f"seed-{seed}"
    rd = RunDir(d)
    info = rd.read_info() if rd.is_run_dir() else None
    sexp = _seed_exp(exp, seed)
    if info is not None and info.get("status") == "finished" and info.get("spec_hash") == sexp.spec_hash:
        case = sexp.load_case()
        problem = case.problem()
        x = None if info.get("best_genes") is None else np.asarray(info["best_genes"], dtype=float)
        cost = math.inf if info.get("best_cost") is None else float(info["best_cost"])
        viol = math.inf if info.get("best_violation", 0.0) is None else float(info.get("best_violation", 0.0))
        evals, wall = int(info["evaluations"]), float(info.get("wall_s", 0.0))
    else:
        if info is not None and info.get("spec_hash") != sexp.spec_hash:
            raise RunDirError(f"{d}: holds a run of another spec or --set; give the study another --out")
        res = run_tune(None if info is not None else sexp, str(d), workers=workers, executor=executor,
                       scheduler=scheduler, resume=info is not None, after_tune=False)
        case, problem, x = res.case, res.problem, res.ga.best_x
        cost, viol, evals, wall = res.best_cost, res.ga.best_violation, res.evaluations, res.wall_s
    met, checks = _targets(case, problem, x)
    return SeedRun(seed, str(d), cost, viol, evals, wall, met, checks)


def _parallel_seeds(executor: str | None, workers: int | None) -> int:
    """How many seeds run at once: ``--workers N`` with the process executor (the default for N > 1) runs N
    seeds side by side, each evaluated in its own process (no per-generation traffic, the same results);
    the local and Dask executors run the seeds one after another."""
    if executor in (None, "process") and workers is not None and workers > 1:
        return int(workers)
    return 1


def run_study(exp: Experiment, out: str, seeds: list[int], *, workers: int | None = None,
              executor: str | None = None, scheduler: str | None = None,
              on_seed: Callable[[SeedRun], None] | None = None) -> Study:
    """Tune ``exp`` once per seed into ``out/seed-N`` (resuming unfinished ones, reusing finished ones) and
    write ``out/study.json`` after every seed; with ``--workers N`` (process executor) N seeds at a time."""
    if not seeds:
        raise SpecError("--seeds: no seeds given")
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    study = Study(exp.path, list(exp.overrides), str(root), [])

    def done(run: SeedRun) -> None:
        study.runs.append(run)
        study.runs.sort(key=lambda r: r.seed)
        atomic_write_text(root / "study.json", json_text(study.to_dict()), make_parents=False)
        if on_seed is not None:
            on_seed(run)

    k = min(_parallel_seeds(executor, workers), len(seeds))
    if k == 1:
        for seed in seeds:
            done(_seed_run(exp, root, seed, workers, executor, scheduler))
        return study
    import multiprocessing
    import os
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    from gfstool.ga.executor import _exit_with_parent

    methods = multiprocessing.get_all_start_methods()  # never fork a process that may run numba threads
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    with ProcessPoolExecutor(max_workers=k, mp_context=ctx, initializer=_exit_with_parent,
                             initargs=(os.getpid(),)) as pool:
        pending = {pool.submit(_seed_run, exp, root, seed, None, "local", None) for seed in seeds}
        try:
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    done(f.result())
        except BaseException:
            for f in pending:
                f.cancel()
            raise
    return study


def default_study_dir(exp: Experiment, seeds: list[int]) -> str:
    return str(Path("runs") / f"{exp.name}-seeds{seeds[0]}-{seeds[-1]}")


__all__ = ["SeedRun", "Study", "default_study_dir", "parse_seeds", "run_study"]
