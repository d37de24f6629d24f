"""Tuning runs: drive the GA on a case's Problem, keep a run directory that survives any interruption.

The run directory's layout, run.json, its lock and its checkpoints are ``gfstool.rundir``'s. A tune holds the
directory's exclusive lock from start to end (a second tune or resume of it stops at once naming the holder's
pid); after every whole generation it writes, each atomically, the checkpoint (the one before it kept as
checkpoint.prev.json), history.csv, best.fis and run.json.

Memory: run.json's "memory" records the budget (``memory_budget_mb``, default 1 GiB), the Problem's optional
``bytes_per_individual`` estimate, the row cap per chunk derived from them (``max_rows``: a population that would
not fit is evaluated in several chunks, same result), and each generation's peak RSS of the evaluating
process(es) (``peak_rss_mb`` per generation, see ``gfstool.ga.executor``); ``peak_rss_mb`` at the top level and in
the summary is the largest of them.

Resume reloads the checkpoint and the recorded spec, and continues: the random state is part of the checkpoint,
so the resumed run ends with the same best FIS and history as an uninterrupted one (elapsed_s aside). It runs on
the executor settings run.json records ("executor_settings") unless new ones are given.

What a tune records and returns (history.csv, ``TuneResult``, phase and failure counts) is
``gfstool.tune_result``'s; this module re-exports it.
"""

from __future__ import annotations

import errno
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from gfstool import __version__
from gfstool.cases.base import FAILURE_PREFIX, failure_counts
from gfstool.coverage import prune_candidates
from gfstool.errors import ExportError, RunDirError, SpecError, WriteError
from gfstool.experiment import Experiment, apply_overrides
from gfstool.files import atomic_write_text
from gfstool.ga.nsga2 import Nsga2
from gfstool.ga.optimizer import Optimizer
from gfstool.ga.optimizers import make_optimizer, restore_optimizer
from gfstool.ga.executor import (DEFAULT_MEMORY_BUDGET_MB, bytes_per_individual, concurrency, make_executor,
                                 rows_for_budget)
from gfstool.rundir import RunDir, fresh_dir, jsonable
from gfstool.spec.base import validate
from gfstool.spec.ga import GaSpec
from gfstool.tune_result import TuneResult, history_csv, phase_counts, total_failures  # noqa: F401 (re-exported)

#: the header line of best.fis that changes with every generation (``Tune._best_text``)
_GENERATION_LINE = "\n# generation: "


def executor_settings(recorded: dict[str, Any] | None, executor: str | None, workers: int | None,
                      scheduler: str | None) -> dict[str, Any]:
    """{"executor", "workers", "scheduler"} to run on: the given ones, completed from ``recorded`` (a resumed
    run's settings) where they do not contradict it; ``recorded`` alone when nothing is given."""
    rec = dict(recorded or {})
    if executor is None and workers is None and scheduler is None:
        return {"executor": rec.get("executor"), "workers": rec.get("workers"), "scheduler": rec.get("scheduler")}
    if executor is None and scheduler is not None:
        executor = "dask"
    if executor is None and rec.get("executor") in ("process", "dask-local"):
        executor = rec["executor"]  # --workers N alone: the same kind with N workers
    if executor is not None and executor == rec.get("executor"):
        workers = rec.get("workers") if workers is None else workers
        scheduler = rec.get("scheduler") if scheduler is None else scheduler
    return {"executor": executor, "workers": workers, "scheduler": scheduler}


def _recorded_settings(info: dict[str, Any]) -> dict[str, Any]:
    """The executor settings of a run.json (those of runs older than "executor_settings" from "executor")."""
    if isinstance(info.get("executor_settings"), dict):
        return info["executor_settings"]
    ex = info.get("executor") or {}
    kind = ex.get("kind")
    return {"executor": kind, "workers": ex.get("workers") if kind in ("process", "dask-local") else None,
            "scheduler": ex.get("scheduler") if kind == "dask" else None}


def resume_command(out: str, settings: dict[str, Any]) -> str:
    """The command line that continues the run in ``out`` on the same executor."""
    cmd = f"gfstool tune --resume {out}"
    kind = settings.get("executor")
    if kind and kind != "local":
        cmd += f" --executor {kind}"
    if settings.get("workers") and kind != "dask":
        cmd += f" --workers {settings['workers']}"
    if settings.get("scheduler"):
        cmd += f" --scheduler {settings['scheduler']}"
    return cmd


def _best_metrics(problem: Any, x: np.ndarray | None) -> dict[str, Any]:
    if x is None:
        return {}
    res = problem.evaluate(x[None, :])  # the best is never a failure: its failure flags are all 0, not shown
    return {k: np.asarray(v).reshape(-1)[0].item() for k, v in res.items() if not k.startswith(FAILURE_PREFIX)}


def _with_cli_overrides(exp: Experiment, seed: int | None, generations: int | None,
                        population: int | None) -> Experiment:
    extra = []
    if seed is not None:
        extra.append(f"ga.seed={int(seed)}")
    if generations is not None:
        extra.append(f"ga.termination.generations={int(generations)}")
    if population is not None:
        extra.append(f"ga.population={int(population)}")
    if not extra:
        return exp
    data = apply_overrides(exp.data, extra)
    if population is not None:  # the thesis proportions are scaled to the new size (GaSpec)
        data["ga"].pop("composition", None)
    return Experiment(exp.path, data, exp.lines, exp.overrides + extra)


def _claim_new_dir(rd: RunDir, force: bool) -> bool:
    """Check that ``rd`` may take a new run, create it and take its lock; True when the directory was created."""
    if rd.path.exists() and not rd.path.is_dir():
        raise RunDirError(f"{rd.path}: exists and is not a directory")
    if rd.lock.is_held_elsewhere():
        raise rd.lock.busy_error()
    if not rd.is_empty() and not force:
        raise RunDirError(f"{rd.path}: run directory exists; use --resume {rd.path} to continue it or --force to "
                          "overwrite it")
    created = not rd.path.exists()
    try:
        rd.path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunDirError(f"{rd.path}: cannot create the run directory: {exc.strerror or exc}") from None
    rd.lock.acquire()
    return created


class Tune:
    """A tune ready to run: spec validated, case and Problem built, the run directory locked, the executor up.
    ``notes``: lines for the user (a damaged checkpoint resumed from the previous one). Use ``run`` then
    ``close`` (or ``run_tune``)."""

    def __init__(self, exp: Experiment | None, out: str, *, seed: int | None = None,
                 generations: int | None = None, population: int | None = None, workers: int | None = None,
                 executor: str | None = None, scheduler: str | None = None, resume: bool = False,
                 force: bool = False, memory_budget_mb: float | None = None, pick: str | None = None) -> None:
        self.rd = RunDir(out)
        self.pick = pick
        self.notes: list[str] = []
        self.ex: Any = None
        self._created = False
        info: dict[str, Any] = {}
        if resume:
            info = self.rd.read_info()
            self.rd.lock.acquire(create=True)
        try:
            self._setup(exp, info, seed, generations, population, workers, executor, scheduler, resume, force,
                        memory_budget_mb)
        except BaseException:
            self.close()
            raise

    def _setup(self, exp, info, seed, generations, population, workers, executor, scheduler, resume, force,
               memory_budget_mb) -> None:
        rd = self.rd
        if resume:
            exp = rd.experiment(info)
        elif exp is None:
            raise SpecError("a spec is needed to start a tune")
        else:
            exp = _with_cli_overrides(exp, seed, generations, population)
        self.exp = exp
        self.case = exp.load_case()
        self.problem = problem = self.case.problem()
        ga_spec = validate(GaSpec, exp.data.get("ga", {}), exp.lines, ("ga",))
        settings = executor_settings(_recorded_settings(info) if resume else None, executor, workers, scheduler)
        if memory_budget_mb is None:
            memory_budget_mb = float((info.get("memory") or {}).get("memory_budget_mb", DEFAULT_MEMORY_BUDGET_MB))
        if not memory_budget_mb > 0:
            raise SpecError(f"--memory-budget must be > 0 MB, got {memory_budget_mb:g}")
        from gfstool import pareto

        multi = pareto.uses_nsga2(problem, ga_spec, self.pick)
        if resume:
            rd.remove_temp_files()
            state, note = rd.load_checkpoint()
            if note:
                self.notes.append(note)
            if multi:
                self.ga = pareto.optimizer(problem, ga_spec, state, self.pick or info.get("pick"))
            else:
                self.ga = (restore_optimizer(state, repair=problem.repair) if state is not None else
                           make_optimizer(problem.space, ga_spec, repair=problem.repair, initial=problem.initial()))
            if state is not None and "failures" in state:  # the checkpoint's counts match its generation
                info = {**info, "failures": {"per_generation": state["failures"]}}
        else:
            self._created = _claim_new_dir(rd, force)
            self.ga = (pareto.optimizer(problem, ga_spec, None, self.pick) if multi else
                       make_optimizer(problem.space, ga_spec, repair=problem.repair, initial=problem.initial()))
            info = {"gfstool_version": __version__, "spec_path": exp.path, "overrides": exp.overrides,
                    "spec": exp.data, "spec_hash": exp.spec_hash, "case": exp.case, "seed": ga_spec.seed,
                    "genes": list(problem.space.names), "optimizer": ga_spec.optimizer}
        if multi:
            info.update({"optimizer": "nsga2", "objectives": list(self.ga.objectives),
                              "pick": str(self.ga.pick)})
        self.info, self.resume, self.force = info, resume, force
        self.wall0 = float(info.get("wall_s", 0.0)) if resume else 0.0
        self.ex = make_executor(settings["executor"], settings["workers"], settings["scheduler"])
        kind = self.ex.describe().get("kind")
        self.settings = {"executor": kind,  # as run: what a resume uses unless told otherwise
                         "workers": int(settings["workers"] or 1) if kind in ("process", "dask-local") else None,
                         "scheduler": settings["scheduler"] if kind == "dask" else None}
        self.info["executor_settings"] = self.settings
        self.per_row = bytes_per_individual(problem)
        self.budget = memory_budget_mb
        self.ex.max_rows = rows_for_budget(self.per_row, memory_budget_mb, concurrency(self.ex))
        peaks = list((info.get("memory") or {}).get("peak_rss_mb_per_generation", []))
        self.peaks: list[float | None] = peaks[:len(self.ga.history)]  # a resume keeps its checkpoint's
        failures = list((info.get("failures") or {}).get("per_generation", []))
        self.failures: list[dict[str, int]] = failures[:len(self.ga.history)]
        self.memory: dict[str, Any] = {}
        self._best_cache: tuple[Any, tuple[str, ...]] | None = None

    @property
    def out(self) -> str:
        return str(self.rd.path)

    def resume_command(self) -> str:
        return resume_command(self.out, self.settings)

    # -- writing the run directory
    def _save(self, status: str, t0: float, best_metrics: dict[str, Any] | None = None,
              prune: list[dict[str, Any]] | None = None) -> None:
        info = dict(self.info)
        best_x = self.ga.best_x
        info.update({"status": status, "generation": self.ga.generation, "evaluations": self.ga.evaluations,
                     "best_cost": self.ga.best_cost, "best_genes": best_x,
                     "best_violation": self.ga.best_violation,
                     "constraints": "feasibility" if isinstance(self.ga, Nsga2) else self.ga.spec.constraints,
                     "polish_start": self.ga.polish_start,
                     "feasibility": {"columns": ["generation", "feasible", "min_violation"],
                                     "rows": [[h.generation, h.feasible, h.min_violation] for h in self.ga.history]},
                     "wall_s": round(self.wall0 + time.perf_counter() - t0, 3), "executor": self.ex.describe(),
                     "memory": self.memory, "peak_rss_mb": self.memory.get("peak_rss_mb"),
                     "failures": {"total": total_failures(self.failures), "per_generation": self.failures}})
        if best_metrics is not None:
            info["best_metrics"] = best_metrics
        if prune is not None:
            info["prune_candidates"] = prune  # rules no training run fires
        self.rd.write_info(info)
        self.wall_s = info["wall_s"]

    def _best_text(self) -> str:
        """best.fis's text for the current best and generation. The FIS, its header and their YAML depend on
        the best individual alone but for the header's ``generation`` line: a best kept from the generation
        before reuses its text with that line replaced (the same bytes a full rendering gives)."""
        ga = self.ga
        key = (ga.best_x.tobytes(), ga.best_x.shape, repr(ga.best_cost))
        cached = self._best_cache
        if cached is not None and cached[0] == key:
            head, tail = cached[1]
            return f"{head}{_GENERATION_LINE}{ga.generation}\n{tail}"
        text = self._render_best()
        parts = text.split(f"{_GENERATION_LINE}{ga.generation}\n")
        self._best_cache = (key, tuple(parts)) if len(parts) == 2 else None  # the YAML form: rendered each time
        return text

    def _render_best(self) -> str:
        ga, problem, exp = self.ga, self.problem, self.exp
        from gfstool.formats import notation as thesis

        fis = problem.to_fis_spec(ga.best_x)
        extra = {"best_cost": jsonable(ga.best_cost), "generation": ga.generation}
        extra.update(problem.fis_header(ga.best_x) or {})
        try:
            return thesis.to_file_text(fis, exp.path, extra)
        except ExportError:  # not expressible as a thesis string (e.g. Gaussian MFs): the YAML form
            from gfstool.io import fis_to_yaml

            return fis_to_yaml(fis, f"best FIS of {exp.path}, cost {ga.best_cost!r} (generation {ga.generation})")

    def _write_best(self) -> None:
        if self.ga.best_x is None:
            return
        atomic_write_text(self.rd.best_fis, self._best_text(), make_parents=False)

    def _write_front(self) -> None:
        """NSGA-II: pareto.csv and pareto/member-NN.fis (``gfstool.pareto``)."""
        if isinstance(self.ga, Nsga2):
            from gfstool.pareto import write_run_front

            write_run_front(self.rd.path, self.ga, self.problem, self.exp.path)

    def _note_memory(self) -> None:
        ex, known = self.ex, [v for v in self.peaks if v is not None]
        self.memory.update({"memory_budget_mb": self.budget, "bytes_per_individual": self.per_row,
                            "max_rows": ex.max_rows, "chunks_last_generation": ex.last_chunks,
                            "peak_rss_kind": ex.peak_rss_kind,
                            "peak_rss_mb": round(max(known), 1) if known else None,
                            "peak_rss_mb_per_generation": [None if v is None else round(v, 1) for v in self.peaks]})

    def _start_files(self) -> None:
        rd = self.rd
        if not self.resume:
            if self.force:
                from gfstool.pareto import clear_front

                rd.clear()
                clear_front(rd.path)
            rd.remove_temp_files()
            rd.write_spec(self.exp)
        elif not rd.spec.exists():  # a run directory from before the spec copy
            rd.write_spec(self.exp)

    # -- the loop
    def run(self, on_generation: Callable[[Optimizer], None] | None = None, *,
            after_tune: bool = True) -> TuneResult:
        """Run the optimizer to its end, writing the run directory after every generation, then (``after_tune``)
        the case's after-tune report of the best individual. A failed write (full disk, read-only directory)
        stops the run with one RunDirError; the files already written stay as they were."""
        ga, ex, rd = self.ga, self.ex, self.rd
        t0 = time.perf_counter()
        status, metrics, prune = "running", {}, None
        self._note_memory()
        try:
            self._start_files()
            self._save(status, t0)
            while not ga.done:
                X = ga.ask()
                result = ex.map_chunks(self.problem.evaluate, X)
                if isinstance(ga, Nsga2):  # NSGA-II: objectives (n, k) and the named violations
                    from gfstool.pareto import tell_args

                    ga.tell(*tell_args(ga, result))
                else:
                    ga.tell(result["cost"], result.get("violation"))
                self.failures.append(failure_counts(result))
                self.peaks.append(ex.last_peak_rss_mb)
                self._note_memory()
                rd.save_checkpoint({**ga.state_dict(), "failures": self.failures})  # counts resume with the GA
                atomic_write_text(rd.history, history_csv(ga), make_parents=False)
                self._write_best()
                self._write_front()
                self._save("running", t0)
                if on_generation is not None:
                    on_generation(ga)
            status = "finished"
            if isinstance(ga, Nsga2):  # a resumed finished run may have a new --pick
                self._write_best()
                self._write_front()
            metrics = _best_metrics(self.problem, ga.best_x)
            prune = prune_candidates(self.case, self.problem, ga.best_x)
            self._save(status, t0, metrics, prune)
        except KeyboardInterrupt:
            try:
                self._save("interrupted", t0)
            except WriteError:
                pass
            raise
        except WriteError as exc:
            done = ga.history[-1].generation if ga.history else None
            where = f"after generation {done}" if done is not None else "before its first generation"
            fix = "make room" if exc.errno in (errno.ENOSPC, errno.EDQUOT) else f"make {rd.path} writable"
            raise RunDirError(f"{exc}; the run stopped {where}, every file already written is intact: {fix} and "
                              f"continue with {self.resume_command()}") from None
        report = None
        if after_tune and ga.best_x is not None:
            report = self.case.after_tune(self.problem.to_fis_spec(ga.best_x), ga.best_x)
            if report is not None:  # run.json keeps it too (the held-out aggregates, the landing's tables)
                info = {**rd.read_info(), "after_tune": jsonable(report.data)}
                if report.data.get("heldout") is not None:  # every case's held-out report, at the top level too
                    self.info["heldout"] = report.data["heldout"]
                    info["heldout"] = jsonable(report.data["heldout"])
                rd.write_info(info)
        generations, polish_steps = phase_counts(ga)
        return TuneResult(self.out, ga.best_cost, metrics, generations, ga.evaluations, float(self.wall_s),
                          status, ga, self.case, self.problem, ex.describe(), dict(self.memory), prune,
                          total_failures(self.failures), report, polish_steps)

    def close(self) -> None:
        """Stop the executor, then release the lock (so no worker still runs when another process may resume)."""
        try:
            if self.ex is not None:
                self.ex.close()
                self.ex = None
        finally:
            if self._created and self.rd.is_empty():  # nothing was written: leave no empty directory behind
                self.rd.lock.release()
                for p in (self.rd.lock.path, self.rd.path):
                    try:
                        p.unlink() if p.is_file() else p.rmdir()
                    except OSError:
                        break
            self.rd.lock.release()


def prepare_tune(exp: Experiment | None, out: str, **options: Any) -> Tune:
    """A ``Tune`` (see ``run_tune`` for the options); errors in the spec, the executor settings or the run
    directory are raised here, before anything runs."""
    return Tune(exp, out, **options)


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
    on_generation: Callable[[Optimizer], None] | None = None,
    memory_budget_mb: float | None = None,
    after_tune: bool = True,
    pick: str | None = None,
) -> TuneResult:
    """Run (or resume) a tune into ``out``. ``exp`` may be None when resuming (the run's spec is used).

    ``executor``/``workers``/``scheduler``: where the population is evaluated (``make_executor``); results do not
    depend on it, so a run may be resumed on another executor. run.json records the settings under
    "executor_settings" (a resume uses them unless given others) and what was seen under "executor".
    ``memory_budget_mb``: memory the evaluation may use at once (all workers together; default: the run's
    recorded budget when resuming, else 1024); with the Problem's ``bytes_per_individual`` it caps the rows of
    a chunk. Results do not depend on it. ``after_tune``: compute the case's after-tune report
    (``TuneResult.report``; a seed study, which checks ``Case.study_targets`` instead, skips it). ``pick``: with
    several objectives, which Pareto-front member becomes best.fis (``knee`` or ``weights=a,b,...``; default the
    spec's ``objectives.pick``, on resume the run's)."""
    tune = Tune(exp, out, seed=seed, generations=generations, population=population, workers=workers,
                executor=executor, scheduler=scheduler, resume=resume, force=force,
                memory_budget_mb=memory_budget_mb, pick=pick)
    try:
        return tune.run(on_generation, after_tune=after_tune)
    finally:
        tune.close()


def default_out_dir(exp: Experiment) -> str:
    """runs/<name>-seed<seed>[-N]: a fresh directory name."""
    return default_out(exp)[0]


def default_out(exp: Experiment) -> tuple[str, str | None]:
    """(runs/<name>-seed<seed>[-N], the existing runs/<name>-seed<seed> it avoids or None)."""
    seed = (exp.data.get("ga") or {}).get("seed", 1)
    return fresh_dir(Path("runs") / f"{exp.name}-seed{seed}")


__all__ = ["run_tune", "prepare_tune", "Tune", "TuneResult", "phase_counts", "default_out_dir", "default_out", "resume_command",
           "executor_settings"]
