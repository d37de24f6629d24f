"""Tuning runs: drive the GA on a case's Problem, keep a run directory that survives any interruption.

A run directory holds::

    run.json         seed, the resolved spec and its hash, overrides, gfstool version, status, best cost and
                     metrics, wall time (rewritten atomically after every generation)
    history.csv      generation, best, mean, median, worst, evaluations, elapsed_s, failed
    best.fis         the best FIS so far, thesis notation with a '#' header naming the spec
    checkpoint.json  the complete GA state after the last whole generation (atomic)

Memory: run.json's "memory" records the budget (``memory_budget_mb``, default 1 GiB), the Problem's optional
``bytes_per_individual`` estimate, the row cap per chunk derived from them (``max_rows``: a population that would
not fit is evaluated in several chunks, same result), and each generation's peak RSS of the evaluating
process(es) (``peak_rss_mb`` per generation, see ``gfstool.ga.executor``); ``peak_rss_mb`` at the top level and in
the summary is the largest of them.

Resume reloads the checkpoint and the recorded spec, and continues: the random state is part of the checkpoint,
so the resumed run ends with the same best FIS and history as an uninterrupted one (elapsed_s aside).
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from gfstool import __version__
from gfstool.errors import ExportError, RunDirError, SpecError
from gfstool.coverage import prune_candidates
from gfstool.experiment import Experiment, apply_overrides
from gfstool.files import atomic_write_text
from gfstool.ga.checkpoint import load_checkpoint, save_checkpoint
from gfstool.ga.engine import HISTORY_FIELDS, GeneticAlgorithm
from gfstool.ga.executor import (DEFAULT_MEMORY_BUDGET_MB, bytes_per_individual, concurrency, make_executor,
                                 rows_for_budget)
from gfstool.spec.base import validate
from gfstool.spec.ga import GaSpec
from gfstool.spec.yamlload import LineMap

CHECKPOINT = "checkpoint.json"
RUN_JSON = "run.json"
HISTORY = "history.csv"
BEST_FIS = "best.fis"


def _jsonable(v: Any) -> Any:
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else ("inf" if f > 0 else "-inf" if f < 0 else "nan")
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.bool_,)):
        return bool(v)
    if isinstance(v, np.ndarray):
        return [_jsonable(x) for x in v.tolist()]
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def history_csv(ga: GeneticAlgorithm) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(HISTORY_FIELDS)
    for row in ga.history:
        w.writerow([repr(v) if isinstance(v, float) else v for v in
                    (row.generation, row.best, row.mean, row.median, row.worst, row.evaluations,
                     round(row.elapsed_s, 3), row.failed)])
    return buf.getvalue()


@dataclass
class TuneResult:
    out: str
    best_cost: float
    best_metrics: dict[str, Any]
    generations: int
    evaluations: int
    wall_s: float
    status: str
    ga: GeneticAlgorithm
    case: Any
    problem: Any
    executor: dict[str, Any] = field(default_factory=dict)
    memory: dict[str, Any] = field(default_factory=dict)
    prune_candidates: list[dict[str, Any]] | None = None

    def summary(self) -> dict[str, Any]:
        ex = {"executor": self.executor.get("kind"), "workers": self.executor.get("workers")}
        if "scheduler" in self.executor:
            ex["scheduler"] = self.executor["scheduler"]
        mem = {k: self.memory.get(k) for k in ("peak_rss_mb", "memory_budget_mb", "max_rows")}
        return _jsonable({"best_cost": self.best_cost, "generations": self.generations,
                          "evaluations": self.evaluations, "wall_s": round(self.wall_s, 3), "out": self.out,
                          "status": self.status, **ex, **mem, "metrics": self.best_metrics,
                          "prune_candidates": self.prune_candidates})


def _prepare_dir(out: Path, force: bool, clear: bool = True) -> None:
    """Refuse a non-empty ``out`` without ``force``; with ``clear``, remove the old run files and create ``out``."""
    if out.exists() and not out.is_dir():
        raise RunDirError(f"{out}: exists and is not a directory")
    if out.exists() and any(out.iterdir()):
        if not force:
            raise RunDirError(f"{out}: run directory exists; use --resume {out} to continue it or --force to "
                              "overwrite it")
    if not clear:
        return
    if out.exists():
        for name in (CHECKPOINT, RUN_JSON, HISTORY, BEST_FIS):
            try:
                (out / name).unlink()
            except FileNotFoundError:
                pass
    out.mkdir(parents=True, exist_ok=True)


def _best_metrics(problem: Any, x: np.ndarray | None) -> dict[str, Any]:
    if x is None:
        return {}
    res = problem.evaluate(x[None, :])
    return {k: _jsonable(np.asarray(v).reshape(-1)[0]) for k, v in res.items()}


def run_tune(
    exp: Experiment | None,
    out: str,
    *,
    seed: int | None = None,
    generations: int | None = None,
    population: int | None = None,
    workers: int | None = None,
    executor: str | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    force: bool = False,
    on_generation: Callable[[GeneticAlgorithm], None] | None = None,
    memory_budget_mb: float | None = None,
) -> TuneResult:
    """Run (or resume) a tune into ``out``. ``exp`` may be None when resuming (the run's spec is used).

    ``executor``/``workers``/``scheduler``: where the population is evaluated (``make_executor``); results do not
    depend on it, so a run may be resumed on another executor. run.json records it under "executor".
    ``memory_budget_mb``: memory the evaluation may use at once (all workers together; default: the run's
    recorded budget when resuming, else 1024); with the Problem's ``bytes_per_individual`` it caps the rows of
    a chunk. Results do not depend on it."""
    out_dir = Path(out)
    run_info: dict[str, Any]
    if resume:
        run_path = out_dir / RUN_JSON
        if not run_path.exists():
            raise RunDirError(f"{out_dir}: not a run directory (no {RUN_JSON})")
        try:
            run_info = json.loads(run_path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise RunDirError(f"{run_path}: unreadable: {exc}") from None
        exp = Experiment(run_info["spec_path"], run_info["spec"], LineMap(run_info["spec_path"]),
                         run_info.get("overrides", []))
    else:
        if exp is None:
            raise SpecError("a spec is needed to start a tune")
        extra = []
        if seed is not None:
            extra.append(f"ga.seed={int(seed)}")
        if generations is not None:
            extra.append(f"ga.termination.generations={int(generations)}")
        if population is not None:
            extra.append(f"ga.population={int(population)}")
        if extra:
            data = apply_overrides(exp.data, extra)
            if population is not None:  # the thesis proportions are scaled to the new size (GaSpec)
                data["ga"].pop("composition", None)
            exp = Experiment(exp.path, data, exp.lines, exp.overrides + extra)
        _prepare_dir(out_dir, force, clear=False)  # fail early; cleared once the executor is up
        run_info = {}

    case = exp.load_case()
    problem = case.problem()
    ga_spec = validate(GaSpec, exp.data.get("ga", {}), exp.lines, ("ga",))

    if resume:
        ckpt = out_dir / CHECKPOINT
        if not ckpt.exists():
            raise RunDirError(f"{out_dir}: no {CHECKPOINT}: the run stopped before its first generation; "
                              "start it again with --force")
        ga = GeneticAlgorithm.from_state_dict(load_checkpoint(ckpt), repair=problem.repair)
        wall0 = float(run_info.get("wall_s", 0.0))
    else:
        ga = GeneticAlgorithm(problem.space, ga_spec, repair=problem.repair, initial=problem.initial())
        wall0 = 0.0
        run_info = {
            "gfstool_version": __version__,
            "spec_path": exp.path,
            "overrides": exp.overrides,
            "spec": exp.data,
            "spec_hash": exp.spec_hash,
            "case": exp.case,
            "seed": ga_spec.seed,
            "genes": list(problem.space.names),
        }
    if memory_budget_mb is None:
        memory_budget_mb = float((run_info.get("memory") or {}).get("memory_budget_mb", DEFAULT_MEMORY_BUDGET_MB))
    if not memory_budget_mb > 0:
        raise SpecError(f"--memory-budget must be > 0 MB, got {memory_budget_mb:g}")
    per_row = bytes_per_individual(problem)
    peaks: list[float | None] = list((run_info.get("memory") or {}).get("peak_rss_mb_per_generation", []))
    peaks = peaks[:len(ga.history)]  # a resumed run keeps the generations of its checkpoint
    memory: dict[str, Any] = {}
    t0 = time.perf_counter()
    status = "running"

    def save(status_now: str) -> None:
        info = dict(run_info)
        best_x = ga.best_x
        info.update({
            "status": status_now,
            "generation": ga.generation,
            "evaluations": ga.evaluations,
            "best_cost": _jsonable(ga.best_cost),
            "best_genes": None if best_x is None else _jsonable(best_x),
            "wall_s": round(wall0 + time.perf_counter() - t0, 3),
            "executor": ex.describe(),
            "memory": memory,
            "peak_rss_mb": memory.get("peak_rss_mb"),
        })
        if status_now == "finished":
            info["best_metrics"] = _best_metrics(problem, best_x)
            info["prune_candidates"] = prune_candidates(case, problem, best_x)  # rules no training run fires
        atomic_write_text(out_dir / RUN_JSON, json.dumps(_jsonable(info), indent=2) + "\n")

    def write_best() -> None:
        if ga.best_x is None:
            return
        from gfstool import notation as thesis

        fis = problem.to_fis_spec(ga.best_x)
        extra = {"best_cost": _jsonable(ga.best_cost), "generation": ga.generation}
        if hasattr(problem, "fis_header"):
            extra.update(problem.fis_header(ga.best_x))
        try:
            text = thesis.to_file_text(fis, exp.path, extra)
        except ExportError:  # not expressible as a thesis string (e.g. Gaussian MFs): the YAML form
            from gfstool.io import fis_to_yaml

            text = fis_to_yaml(fis, f"best FIS of {exp.path}, cost {ga.best_cost!r} (generation {ga.generation})")
        atomic_write_text(out_dir / BEST_FIS, text)

    ex = make_executor(executor, workers, scheduler)
    ex.max_rows = rows_for_budget(per_row, memory_budget_mb, concurrency(ex))

    def note_memory() -> None:
        known = [v for v in peaks if v is not None]
        memory.update({"memory_budget_mb": memory_budget_mb, "bytes_per_individual": per_row,
                       "max_rows": ex.max_rows, "chunks_last_generation": getattr(ex, "last_chunks", None),
                       "peak_rss_kind": getattr(ex, "peak_rss_kind", None),
                       "peak_rss_mb": round(max(known), 1) if known else None,
                       "peak_rss_mb_per_generation": [None if v is None else round(v, 1) for v in peaks]})

    note_memory()
    try:
        if not resume:
            _prepare_dir(out_dir, force)
        save(status)
        while not ga.done:
            X = ga.ask()
            result = ex.map_chunks(problem.evaluate, X)
            ga.tell(result["cost"])
            peaks.append(getattr(ex, "last_peak_rss_mb", None))
            note_memory()
            save_checkpoint(out_dir / CHECKPOINT, ga.state_dict())
            atomic_write_text(out_dir / HISTORY, history_csv(ga))
            write_best()
            save("running")
            if on_generation is not None:
                on_generation(ga)
        status = "finished"
        save(status)
    except KeyboardInterrupt:
        save("interrupted")
        raise
    finally:
        ex.close()
    info = json.loads((out_dir / RUN_JSON).read_text())
    return TuneResult(str(out_dir), ga.best_cost, info.get("best_metrics", {}), ga.generation, ga.evaluations,
                      float(info["wall_s"]), status, ga, case, problem, info.get("executor", {}),
                      info.get("memory", {}), info.get("prune_candidates"))


def default_out_dir(exp: Experiment) -> str:
    """runs/<name>-seed<seed>[-N]: a fresh directory name."""
    seed = (exp.data.get("ga") or {}).get("seed", 1)
    base = Path("runs") / f"{exp.name}-seed{seed}"
    cand, n = base, 1
    while cand.exists():
        n += 1
        cand = Path(f"{base}-{n}")
    return str(cand)


__all__ = ["run_tune", "TuneResult", "default_out_dir"]
