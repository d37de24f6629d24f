"""``gfstool tune SPEC``: run the GA with a progress bar; a run directory that survives interruption."""

from __future__ import annotations

import math
import sys
from typing import TYPE_CHECKING, Any, Callable, List, Optional

import typer

from gfstool.cli.common import console, handle_errors, out_console
from gfstool.cli.render import print_report, table
from gfstool.errors import SpecError

if TYPE_CHECKING:
    from rich.progress import Progress


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else str(v)
    return str(v)


def _progress(as_json: bool) -> tuple[Progress, Callable[[Any], None]]:
    """The progress bar and the per-generation callback that advances it (one line per generation when stderr
    is not a terminal and the summary is not JSON)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from gfstool.ga.nsga2 import Nsga2
    from gfstool.sim.notice import compile_seconds

    progress = Progress(
        TextColumn("[bold]{task.fields[step]}"), BarColumn(),
        TextColumn("best {task.fields[best]}  mean {task.fields[mean]}  {task.fields[rate]} eval/s"),
        TimeElapsedColumn(), TimeRemainingColumn(), console=console, transient=False,
        disable=not console.is_terminal,
    )
    task = progress.add_task("tune", total=1.0, step="gen   0", best="-", mean="-", rate="-")

    def on_generation(ga) -> None:
        h = ga.history[-1]
        rate = ga.evaluations / max(ga.elapsed_s - compile_seconds(), 1e-9)  # kernel compile left out
        if isinstance(ga, Nsga2):  # NSGA-II: the picked member's objectives and the front's size
            best = " ".join(_fmt(float(getattr(h, f"{o}_pick"))) for o in ga.objectives)
            mean = f"front {h.front}"
        else:
            # the mean is over the generation's feasible, finite costs: '-' when it has none (a polish step)
            best, mean = _fmt(h.best), (_fmt(h.mean) if math.isfinite(h.mean) else "-")
        start = getattr(ga, "polish_start", None)  # polish iterations are counted apart (phase_counts)
        step = f"gen {h.generation:3d}" if start is None or h.generation < start else \
            f"polish {h.generation - start + 1:3d}"
        progress.update(task, completed=ga.progress, step=step, best=best, mean=mean, rate=f"{rate:.0f}")
        if not console.is_terminal and not as_json:
            console.print(f"{step}  best {best}  mean {mean}  evals {h.evaluations}")

    return progress, on_generation


def _study(exp, seeds_text: str, out: Optional[str], generations: Optional[int], population: Optional[int],
           workers: Optional[int], executor: Optional[str], scheduler: Optional[str], as_json: bool) -> None:
    from gfstool.rundir import json_text
    from gfstool.study import default_study_dir, parse_seeds, run_study
    from gfstool.tune import _with_cli_overrides

    seeds = parse_seeds(seeds_text)
    exp = _with_cli_overrides(exp, None, generations, population)
    out_dir = out or default_study_dir(exp, seeds)

    def on_seed(run) -> None:
        if not as_json:
            met = "" if run.met is None else f"  target {'met' if run.met else 'NOT met'}"
            console.print(f"seed {run.seed:3d}  best {_fmt(run.best_cost)}  violation {_fmt(run.best_violation)}"
                          f"{met}  ({run.out})")

    study = run_study(exp, out_dir, seeds, workers=workers, executor=executor, scheduler=scheduler,
                      on_seed=on_seed)
    if as_json:
        sys.stdout.write(json_text(study.to_dict()))
        return
    out_console.print(table(*study.table()))
    out_console.print(f"study: {out_dir}/study.json")


def register(app: typer.Typer) -> None:
    @app.command("tune")
    @handle_errors
    def tune_cmd(
        spec: Optional[str] = typer.Argument(None, help="Experiment spec YAML (omit with --resume)."),
        seed: Optional[int] = typer.Option(None, "--seed", help="Random seed (ga.seed)."),
        seeds: Optional[str] = typer.Option(None, "--seeds", help="A seed study: one tune per seed (1-10, "
                                            "1,3,5), each run directory kept under --out (default "
                                            "runs/<name>-seedsA-B), the distribution printed and written to "
                                            "study.json; run again to continue it."),
        generations: Optional[int] = typer.Option(None, "--generations", help="ga.termination.generations"),
        population: Optional[int] = typer.Option(None, "--population", help="ga.population (composition scaled)"),
        out: Optional[str] = typer.Option(None, "--out", "-o", help="Run directory (default runs/<name>-seed<N>)."),
        set_: Optional[List[str]] = typer.Option(None, "--set", help="Override a spec field: PATH=VALUE."),
        resume: Optional[str] = typer.Option(None, "--resume", help="Continue the run in this directory."),
        force: bool = typer.Option(False, "--force", help="Overwrite an existing run directory."),
        workers: Optional[int] = typer.Option(None, "--workers", help="Evaluate the population in N processes "
                                              "(--executor process, the default for N > 1) or N dask-local "
                                              "workers (default 1; with --resume: the run's; with --seeds and "
                                              "the process executor: N seeds at a time)."),
        executor: Optional[str] = typer.Option(None, "--executor", help="Where to evaluate: local | process | "
                                               "dask (needs --scheduler) | dask-local (a LocalCluster of N workers); "
                                               "with --resume: the run's unless given."),
        scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address, "
                                                "tcp://HOST:8786 (--executor dask)."),
        cost: Optional[str] = typer.Option(None, "--cost", help="Named cost of the spec (sets cost=NAME)."),
        as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON on stdout."),
        pick: Optional[str] = typer.Option(None, "--pick", help="With several objectives (NSGA-II): the Pareto-"
                                           "front member that becomes best.fis: knee | weights=a,b,... "
                                           "(default: the spec's objectives.pick, else knee; docs/ga.md)."),
        memory_budget: Optional[float] = typer.Option(None, "--memory-budget", metavar="MB", help="Memory the "
                                                      "evaluation may use at once, all workers together (default "
                                                      "1024, or the run's when resuming): a population that "
                                                      "would not fit is evaluated in chunks."),
    ) -> None:
        """Tune a controller with the genetic algorithm."""
        from gfstool.experiment import load_experiment
        from gfstool.tune import default_out, prepare_tune

        _check_options(spec, resume, set_, seed, seeds, generations, population, cost, workers)
        if scheduler and executor is None:
            executor = "dask"  # --scheduler alone means the dask executor; make_executor checks the rest
        overrides = list(set_ or [])
        if cost:
            overrides.append(f"cost={cost}")
        exp = None if resume else load_experiment(spec, overrides)
        if seeds is not None:
            from gfstool.pareto import objective_names

            if pick is not None or len(objective_names(exp.load_case().problem())) > 1:
                raise SpecError("--seeds studies a single cost; several objectives (NSGA-II) give one Pareto "
                                "front per run")
        if seeds is not None:
            _study(exp, seeds, out, generations, population, workers, executor, scheduler, as_json)
            return
        taken = None
        if resume or out:
            out_dir = resume or out
        else:
            out_dir, taken = default_out(exp)
        # everything is validated (spec, executor settings, run directory and its lock) before the bar is drawn
        tune = prepare_tune(exp, out_dir, seed=seed, generations=generations, population=population,
                            workers=workers, executor=executor, scheduler=scheduler, resume=bool(resume),
                            force=force, memory_budget_mb=memory_budget, pick=pick)
        result = _run(tune, out_dir, taken, as_json)
        _print_result(result, tune.rd.best_fis, out_dir, as_json)


def _check_options(spec, resume, set_, seed, seeds, generations, population, cost, workers) -> None:
    """The option combinations ``tune`` refuses, each with a one-line SpecError."""
    if resume and spec:
        raise SpecError("--resume continues a run with its recorded spec: give no SPEC")
    if resume and (set_ or seed is not None or generations is not None or population is not None or cost):
        raise SpecError("--resume takes no --set/--seed/--generations/--population/--cost: the run's spec is fixed")
    if not resume and not spec:
        raise SpecError("give a SPEC to tune, or --resume DIR")
    if seeds is not None and (resume or seed is not None):
        raise SpecError("--seeds runs one tune per seed: give no --seed/--resume (rerun the study to continue)")
    if workers is not None and workers < 1:
        raise SpecError(f"--workers must be >= 1, got {workers}")


def _run(tune, out_dir: str, taken: Optional[str], as_json: bool):
    """Run a prepared tune under the progress bar and close it; Ctrl-C exits 130 naming the resume command."""
    from gfstool.sim.notice import show_compile_notice

    try:
        if taken:
            console.print(f"{taken} exists: this run goes to {out_dir}")
        for note in tune.notes:
            console.print(f"note: {note}")
        progress, on_generation = _progress(as_json)
        show_compile_notice(console)
        with progress:
            return tune.run(on_generation)
    except KeyboardInterrupt:
        console.print(f"interrupted: the last whole generation is saved in {out_dir}; "
                      f"continue with: {tune.resume_command()}")
        raise typer.Exit(130)
    finally:
        tune.close()


def _print_result(result, best, out_dir: str, as_json: bool) -> None:
    """The tune's summary (JSON on stdout, or a table, the prune candidates, the after-tune report and where
    best.fis is); a run in which every individual failed is a SimulationError."""
    from gfstool.ga.nsga2 import Nsga2
    from gfstool.rundir import json_text

    if result.ga.best_x is None:  # every cost was non-finite: nothing to write or report
        from gfstool.errors import SimulationError

        why = ", ".join(f"{reason} {n}" for reason, n in result.failures.items())
        raise SimulationError(f"{out_dir}: every individual failed ({why}) in {len(result.ga.history)} "
                              f"generation(s), {result.evaluations} evaluations: no best FIS; failures per "
                              f"generation are in {out_dir}/history.csv (column failed)")
    summary = result.summary()  # with the case's after-tune report under "report" (TuneResult.report)
    if as_json:
        sys.stdout.write(json_text(summary))
        return
    bc = result.best_cost
    if isinstance(result.ga, Nsga2):  # the picked front member's objectives
        bc = ", ".join(f"{o} {_fmt(float(v))}" for o, v in zip(result.ga.objectives, bc))
    rows = {**summary, "best_cost": bc}
    cells = [[k.replace("_", " ") if k == "polish_steps" else k, _fmt(rows[k])]
             for k in ("best_cost", "generations", "polish_steps", "evaluations", "wall_s", "executor",
                       "workers", "scheduler", "peak_rss_mb", "memory_budget_mb", "max_rows")
             if rows.get(k) is not None and (k != "polish_steps" or rows[k])]
    n_failed = sum(result.failures.values())
    cells.append(["failed evaluations", f"{n_failed}" + (" (" + ", ".join(
        f"{reason} {n}" for reason, n in result.failures.items()) + ")" if n_failed else "")])
    cells += [[k, _fmt(v)] for k, v in result.best_metrics.items() if k != "cost"]
    out_console.print(table(f"tune {out_dir}", ["quantity", "value"], cells,
                            caption="metrics: the best individual's, as its cost computed them (case: ode and "
                                    "landing: means over the scenarios; f4: the first training condition)"))
    if summary.get("prune_candidates") is not None:
        out_console.print("rules that fire in no training scenario (prune candidates): "
                          + ("; ".join(f"{r['index']}: {r['rule']}" for r in summary["prune_candidates"]) or "none"))
    if result.report is not None:
        print_report(result.report)
    if isinstance(result.ga, Nsga2):
        out_console.print(f"Pareto front: {result.ga.front().size} members in {out_dir}/pareto.csv and "
                          f"{out_dir}/pareto/; best.fis is the {result.ga.pick} member (--pick)")
    out_console.print(f"best FIS: {best}   (gfstool simulate --fis {best})")
