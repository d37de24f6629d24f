"""Landing case: simulate --json shape, CLI errors, FIS <-> theta, a short seeded tune (deterministic, improves)."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool.cases.landing.controllers import fis_to_axis, theta_to_fis
from gfstool.errors import SpecError
from gfstool.experiment import load_experiment
from gfstool.fis import compile_fis, evaluate
from gfstool.cases.landing import controllers as ctl

runner = CliRunner()
FEW = ["--set", "evaluation.seeds.count=2"]


def run(*args):
    from gfstool.cli.main import app

    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture
def spec(repo):
    return repo / "specs" / "landing.yaml"


def test_simulate_json_shape(spec):
    r = run("simulate", spec, "--json", *FEW)
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert set(data["scenarios"]) == {"static", "moving", "uncertain"}
    for kind, per in data["scenarios"].items():
        assert set(per) == {"fuzzy", "pid"}
        for c in per.values():
            assert {"success_rate", "offset_mean", "offset_p95", "time_to_land"} <= set(c)
            assert 0.0 <= c["success_rate"] <= 1.0 and c["runs"] == 2
    assert data["seeds"] == {"start": 1, "count": 2}


def test_simulate_tables_name_the_thesis_reference(spec):
    r = run("simulate", spec, "--controller", "pid", "--set", "evaluation.seeds.count=1",
            "--set", "evaluation.kinds=[static]")
    assert r.exit_code == 0, r.output
    assert "offset_p95" in r.stdout and "offset < 0.05 m" in r.stdout
    assert "offset_p95 (m)" in r.stdout and "time_to_land (s)" in r.stdout and "success_rate (fraction)" in r.stdout
    words = " ".join(r.stdout.split())   # the notes wrap at the terminal's width
    assert "success: the vehicle centre touched down within the pad radius; landed: it touched down" in words


@pytest.mark.parametrize("args,msg", [
    (["--controller", "lqr"], "--controller 'lqr'"),
    (["--set", "evaluation.kinds=[windy]"], "unknown scenario 'windy'"),
    (["--set", "tuning.heldout_seeds.start=100001"], "overlap"),
    (["--set", "landing.mission.cov_entr=1"], "landing.mission.cov_entr"),
])
def test_cli_errors_are_one_line(spec, args, msg):
    r = run("simulate", spec, *args, *FEW)
    assert r.exit_code != 0
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert lines[0].startswith("error:") and msg in r.output and "Traceback" not in r.output
    assert len(lines) <= 2  # one line (pydantic errors may add one bullet)


def test_theta_fis_round_trip_is_the_same_controller():
    th = ctl.default_theta().reshape(4, ctl.N_AXIS)
    th[0, :3] = [2.0, 0.7, 1.2]
    fis = theta_to_fis(th.ravel())
    assert fis.inputs[0].range == (-0.5, 0.5) or list(fis.inputs[0].range) == [-0.5, 0.5]
    np.testing.assert_allclose(fis_to_axis(fis), th[0], atol=1e-12)
    # physical-units FIS == normalised FLC
    rng = np.random.default_rng(1)
    e, de = rng.normal(0, 0.6, (1, 50, 4)), rng.normal(0, 1, (1, 50, 4))
    ref = ctl.flc(ctl.decode_theta(th.ravel()[None]), e, de)[0, :, 0]
    y = evaluate(compile_fis(fis), None, np.stack([e[0, :, 0], de[0, :, 0]], axis=1)[None])[0, :, 0]
    np.testing.assert_allclose(y, ref, atol=1e-9)


def test_simulate_flies_header_theta(spec):
    exp = load_experiment(str(spec), ["evaluation.seeds.count=1", "evaluation.kinds=[static]"])
    case = exp.load_case()
    th = case.cfg.fuzzy.theta.copy()
    th[2] = 0.5  # slower x
    a = case.simulate(None, "fuzzy", fis_header={"landing_theta": th.tolist()})
    b = case.simulate(None, "fuzzy")
    assert a.data["scenarios"]["static"]["fuzzy"] != b.data["scenarios"]["static"]["fuzzy"]
    with pytest.raises(SpecError, match="landing_theta"):
        case.simulate(None, "fuzzy", fis_header={"landing_theta": [1.0, 2.0]})


def _tiny_tune(spec, out):
    from gfstool.tune import run_tune

    exp = load_experiment(str(spec), ["tuning.kinds=[moving]", "tuning.train_seeds.count=2",
                                      "tuning.heldout_seeds.count=2"])
    return run_tune(exp, str(out), seed=3, generations=2, population=6)


def test_short_seeded_tune_is_deterministic_and_improves(spec, tmp_path):
    a = _tiny_tune(spec, tmp_path / "a")
    b = _tiny_tune(spec, tmp_path / "b")
    assert a.best_cost == b.best_cost
    np.testing.assert_array_equal(a.ga.best_x, b.ga.best_x)
    init = a.problem.evaluate(a.problem.initial())["cost"][0]
    assert a.best_cost < init                         # better than the hand-tuned FLC it started from
    text = (tmp_path / "a" / "best.fis").read_text()
    assert "landing_theta" in text and "|" in text
    from gfstool.io import load_fis

    loaded = load_fis(tmp_path / "a" / "best.fis")
    th, _ = a.case.theta_from(loaded.spec, loaded.header)
    np.testing.assert_allclose(th, a.problem.theta(a.ga.best_x), atol=1e-12)
    rep = a.report  # run_tune's after-tune report: the held-out comparison of the best FLC
    assert set(rep.data["heldout"]["moving"]) == {"tuned", "hand", "pid"}
