"""``gfstool.cases.ode.plots.case_figures``: the ODE case's figures, with the GA history of a run directory."""

from __future__ import annotations

from gfstool.experiment import load_experiment

HISTORY = ("generation,best,mean,median,worst,evaluations,elapsed_s,failed\n"
           "0,2.0,5.0,4.0,9.0,20,0.1,0\n1,1.5,3.0,2.5,6.0,40,0.2,1\n2,1.2,2.0,1.8,4.0,60,0.3,0\n")


def _names(paths):
    return sorted(p.rsplit("/", 1)[1] for p in paths)


def test_history_figures_of_a_run_directory(tmp_path, repo):
    case = load_experiment(str(repo / "examples/dc_motor.yaml"), []).load_case()
    run = tmp_path / "run"
    run.mkdir()
    assert _names(case.plot(str(tmp_path / "a"), fis=None, run_dir=str(run), formats=("png",))) == [
        "partitions.png", "response_heavy.png", "response_nominal.png"]  # no history.csv: no history figures
    (run / "history.csv").write_text(HISTORY)
    names = _names(case.plot(str(tmp_path / "b"), fis=None, run_dir=str(run), formats=("png",)))
    assert names == ["history_best.png", "history_mean.png", "partitions.png", "response_heavy.png",
                     "response_nominal.png"]
    assert all((tmp_path / "b" / n).stat().st_size > 5000 for n in names)
    (run / "history.csv").write_text("generation,evaluations,front\n0,20,3\n")  # NSGA-II: its figures are pareto's
    assert "history_best.png" not in _names(case.plot(str(tmp_path / "c"), fis=None, run_dir=str(run),
                                                      formats=("png",)))
