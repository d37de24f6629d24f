"""``gfstool plot RUN_DIR | SPEC [--fis FILE] [-o DIR]``: the case's figures as PNG and SVG."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from gfstool.cli.common import console, handle_errors
from gfstool.errors import SpecError


def register(app: typer.Typer) -> None:
    @app.command("plot")
    @handle_errors
    def plot_cmd(
        target: str = typer.Argument(..., help="A run directory, a spec YAML, a seed study "
                                     "(tune --seeds) or a trace directory (simulate --trace DIR)."),
        fis: Optional[str] = typer.Option(None, "--fis", help="With a spec: plot this FIS."),
        out: Optional[str] = typer.Option(None, "--out", "-o", help="Figure directory (default: RUN_DIR/figures)."),
        fmt: List[str] = typer.Option(["png", "svg"], "--format", help="Figure formats."),
        set_: Optional[List[str]] = typer.Option(None, "--set", help="Override a spec field: PATH=VALUE."),
        mark: Optional[List[str]] = typer.Option(None, "--mark", help="With an NSGA-II run directory: place the "
                                                 "best of this other run (same genes) on the Pareto front."),
    ) -> None:
        """Write the case study's figures (paper quality) as PNG and SVG."""
        import matplotlib

        matplotlib.use("Agg")
        from gfstool.experiment import load_experiment
        from gfstool.io import load_fis
        from gfstool.rundir import FIGURES, RunDir

        bad = [f for f in fmt if f not in ("png", "svg", "pdf")]
        if bad:
            raise SpecError(f"--format {bad[0]!r}: expected png, svg or pdf")
        p = Path(target)
        if p.is_dir() and (p / "trace.json").exists():  # simulate --trace DIR: the rule-activation heatmap
            from gfstool.coverage import trace_figures

            for path in trace_figures(p, out or str(p), tuple(fmt)):
                typer.echo(path)
            return
        if p.is_dir() and (p / "study.json").exists():  # tune --seeds: the spread of the seeds' histories
            from gfstool.plotting.history import study_figures

            for path in study_figures(p, out or str(RunDir(p).figures), tuple(fmt)):
                typer.echo(path)
            return
        run_dir = None
        fis_spec = load_fis(fis).spec if fis else None
        if p.is_dir():
            rd = RunDir(p)
            exp = rd.experiment()
            run_dir = str(p)
            if fis_spec is None and rd.best_fis.exists():
                fis_spec = load_fis(rd.best_fis).spec
            out_dir = out or str(rd.figures)
        else:
            exp = load_experiment(target, list(set_ or []))
            out_dir = out or FIGURES
        if mark and run_dir is None:
            raise SpecError("--mark needs a run directory of an NSGA-II run (pareto.csv) as the target")
        case = exp.load_case()
        # the figures simulate the closed loop again (a cart run: ~10-40 s): say so before the wait
        console.print(f"simulating and drawing the figures into {out_dir} ...")
        paths = case.plot(out_dir, fis=fis_spec, run_dir=run_dir, formats=tuple(fmt))
        from gfstool.coverage import case_trace_figures

        paths += case_trace_figures(case, fis_spec, run_dir, out_dir, tuple(fmt))
        if run_dir is not None:
            from gfstool.pareto import front_figures

            paths += front_figures(run_dir, out_dir, list(mark or []), tuple(fmt))
        for path in paths:
            typer.echo(path)
