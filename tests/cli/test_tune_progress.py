"""The tune progress line: a generation with no feasible finite cost shows its mean as '-', not 'nan'."""

import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app

pytestmark = pytest.mark.usefixtures("toy_case")  # tests/conftest.py: case: toy


def test_polish_generation_without_a_feasible_point_prints_no_nan(tmp_path):
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nlimit: 69.5\nga:\n  seed: 3\n  termination: {generations: 8}\n"
                    "  constraints: feasibility\n  polish: {method: valley, fraction: 0.5}\n")
    r = CliRunner().invoke(app, ["tune", str(spec), "--out", str(tmp_path / "run")])
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.output.splitlines() if ln.startswith(("gen ", "polish "))]
    assert lines and not any("nan" in ln for ln in lines)
    assert any("mean -" in ln for ln in lines)  # the polish tried points past the limit (infeasible)


def test_polish_steps_are_counted_apart_from_generations(tmp_path):
    """After the main phase the progress says 'polish N' (the trial's cart tune read 'gen 693' for 9
    generations and 684 polish steps); the counts agree with the summary's."""
    import json

    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nga:\n  seed: 3\n  termination: {generations: 8}\n"
                    "  polish: {method: pattern, fraction: 0.5}\n")
    r = CliRunner().invoke(app, ["tune", str(spec), "--out", str(tmp_path / "run"), "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    r = CliRunner().invoke(app, ["tune", str(spec), "--out", str(tmp_path / "run2")])
    gens = [ln for ln in r.output.splitlines() if ln.startswith("gen ")]
    polish = [ln for ln in r.output.splitlines() if ln.startswith("polish ")]
    assert summary["polish_steps"] > 0
    assert len(gens) == summary["generations"] + 1 and len(polish) == summary["polish_steps"]
    assert polish[0].startswith("polish   1 ") and gens[-1].startswith(f"gen {summary['generations']:3d} ")


def test_summary_caption_says_means_over_scenarios_at_the_terminal_width(tmp_path):
    """The summary's caption (what its metrics are: means over the scenarios for ode and landing) is a
    paragraph at the terminal's width, not wrapped into the two-column table's narrow width."""
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nga:\n  seed: 3\n  termination: {generations: 2}\n")
    r = CliRunner().invoke(app, ["tune", str(spec), "--out", str(tmp_path / "run")], env={"COLUMNS": "100"})
    assert r.exit_code == 0, r.output
    lines = r.output.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("metrics: the best individual's"))
    caption = []
    for ln in lines[start:]:
        if not ln.strip() or ln.startswith("best FIS"):
            break
        caption.append(ln)
    text = " ".join(" ".join(caption).split())
    assert "means over the scenarios" in text
    assert all(len(ln) <= 100 for ln in caption) and len(caption) <= 2, caption
    assert len(caption[0]) > 80  # filled to the terminal's width


def test_the_rate_leaves_the_kernel_compile_out(monkeypatch):
    """eval/s is evaluations over the run's time less the kernels' compile time (issue 16: 2 eval/s at
    generation 7 of a cold first tune, the compile counted)."""
    from types import SimpleNamespace

    from gfstool.cli import tune_cmd
    from gfstool.sim import notice

    monkeypatch.setattr(notice, "compile_seconds", lambda: 9.0)
    progress, on_generation = tune_cmd._progress(as_json=True)
    h = SimpleNamespace(generation=7, best=0.5, mean=0.75, evaluations=160)
    on_generation(SimpleNamespace(history=[h], evaluations=160, elapsed_s=11.0, progress=0.5))
    assert progress.tasks[0].fields["rate"] == "80"  # 160 evaluations in 11 s - 9 s of compile
