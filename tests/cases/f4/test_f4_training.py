"""The F-4 training set (conditions + family plants), the held-out validation report, the thesis path
(``ga.thesis: true``) and the pid_ga genes through the library's optimizer and run directory."""

from __future__ import annotations

import json

import control as ct
import numpy as np
import pytest

from gfstool.cases.f4 import (
    PidGaProblem,
    compile_f4,
    compile_plants,
    default_spec_path,
    family_plants,
    fuzzy_pid_controller,
    pid_config,
    pid_fis,
    simulate,
    training_plants,
    tune_pid_ga,
)
from gfstool.controllers.base import PidController
from gfstool.errors import SpecError
from gfstool.experiment import load_experiment
from gfstool.fis import compile_fis
from gfstool.tune import run_tune

SPEC = str(default_spec_path())


def study(*overrides):
    return load_experiment(SPEC, list(overrides)).load_case()


def test_family_plants_interpolate_the_monic_coefficients():
    spec = study().spec
    fam = family_plants(spec)
    assert list(fam) == ["approach>degraded@0.5", "approach>subsonic@0.33", "approach>subsonic@0.67",
                         "subsonic>supersonic@0.33", "subsonic>supersonic@0.67"]
    assert spec.training_conditions() == ["approach", *fam]
    a, b = spec.conditions["approach"].tf, spec.conditions["subsonic"].tf
    p = fam["approach>subsonic@0.33"].tf
    for key in ("num", "den"):
        x = np.asarray(getattr(a, key)) / a.den[0]
        y = np.asarray(getattr(b, key)) / b.den[0]
        # the same expression, evaluated in another order at most: a few ulps (1e-15 is 4.5 ulps)
        np.testing.assert_allclose(getattr(p, key), x + 0.33 * (y - x), rtol=1e-15, atol=0)
    # at d = 1 the monic plant is the condition itself: the same closed loop to rounding
    one = load_experiment(SPEC, ["train.family=[{base: approach, toward: subsonic, d: [1]}]",
                                 "train.validation=[degraded]"]).load_case().spec
    case = compile_plants(one, {"s": family_plants(one)["approach>subsonic@1"]})
    ref = compile_f4(one, conditions=["subsonic"])
    y1 = simulate(case, PidController(5.8, 0.47, 2.85, pid_config(case)), 1).y
    y0 = simulate(ref, PidController(5.8, 0.47, 2.85, pid_config(ref)), 1).y
    # the d = 1 plant is the subsonic one up to the rounding of its normalisation by den[0] (<= 1 ulp per
    # coefficient); over the 5000 ZOH steps of |y| ~ 1 that is at most ~5000 ulps (1.1e-12); measured 2.2e-16
    np.testing.assert_allclose(y1, y0, rtol=0, atol=2e-12)
    # the interpolated plant's DC gain, from python-control on the printed coefficients
    assert ct.dcgain(ct.tf(p.num, p.den)) == pytest.approx(np.polyval(p.num, 0) / np.polyval(p.den, 0))


@pytest.mark.parametrize("override, where", [
    ("train.validation=[approach, subsonic]", r"--set train\.validation=.*: train\.validation\[0\]: 'approach' is also a training condition"),
    ("train.validation=[subsonik]", r"--set train\.validation=.*: train\.validation\[0\]: unknown condition 'subsonik'.*subsonic"),
    ("train.family=[{base: approach, toward: subsonic, d: [0.5, 1]}]",
     r"train\.family\[0\]\.d\[1\]: d = 1 is the validation condition 'subsonic' itself"),
    ("train.family=[{base: aproach, toward: subsonic, d: [0.5]}]",
     r"train\.family\[0\]\.base: unknown condition 'aproach'.*approach"),
    ("train.controller=pid_bossert", r"train\.controller: 'pid_bossert' is not a pid_ga controller"),
])
def test_training_and_validation_sets_are_checked(override, where):
    with pytest.raises(SpecError, match=where):
        study(override)


def test_the_thesis_path_trains_on_approach_alone():
    thesis = study("ga.thesis=true")
    assert thesis.spec.training_conditions() == ["approach"] and thesis.spec.fv_band is None
    plain = study("train.family=[]", "train.fv_band=null")
    p1, p2 = thesis.problem(), plain.problem()
    assert p1.violation_names == () and list(training_plants(thesis.spec)) == ["approach"]
    X = np.vstack([p1.initial(), p1.repair(p1.space.sample(np.random.default_rng(1), 4))])
    r1, r2 = p1.evaluate(X), p2.evaluate(X)
    assert set(r1) == set(r2) and not any(k.startswith("violation") for k in r1)
    for k in r1:
        np.testing.assert_array_equal(r1[k], r2[k])


def test_the_fv_constraint_covers_every_training_plant():
    case = study()
    prob = case.problem()
    assert prob.violation_names == ("fv",)
    X = np.vstack([prob.initial(), prob.repair(prob.space.sample(np.random.default_rng(2), 3))])
    res = prob.evaluate(X)
    # independently: each training plant simulated on its own, the band excess, the worst over the plants
    fv = []
    for name, plant in training_plants(case.spec).items():
        one = compile_plants(case.spec, {name: plant})
        ctrl = fuzzy_pid_controller(case.spec.fuzzy_pid, one, prob.genome.decode(X), fis=prob.genome.compiled)
        fv.append(simulate(one, ctrl, X.shape[0], engine="numpy").metrics().FV[:, 0])
    fv = np.stack(fv, axis=1)
    want = np.maximum(np.abs(fv - 1.0) - 0.02, 0.0).max(axis=1)
    ok = np.isfinite(res["cost"])
    np.testing.assert_allclose(res["violation.fv"][ok], want[ok], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(res["violation"], res["violation.fv"])


def test_validation_report_is_the_held_out_conditions_aggregated():
    case = study()
    tmpl = case.fuzzy_structure(None)[1]
    val = case.validation(tmpl)
    assert val["conditions"] == ["degraded", "subsonic", "supersonic"]
    assert val["training"] == case.spec.training_conditions()
    full = case.metrics("fuzzy_pid", tmpl)  # all four conditions in one simulation
    ts = np.array([full[c]["Ts"] for c in val["conditions"]])
    for c in val["conditions"]:
        assert val["per_condition"][c]["Ts"] == pytest.approx(full[c]["Ts"], abs=1e-12)
        assert val["per_condition"][c]["cost"] == val["per_condition"][c]["Ts"]  # the original cost is Ts
    agg = val["aggregates"]["Ts"]
    assert agg["mean"] == pytest.approx(ts.mean(), abs=1e-12)
    assert agg["worst"] == ts.max()
    # CVaR 0.2 of 3 scenarios: 0.6 of one scenario, i.e. the worst one (alpha <= 1/n)
    assert agg["cvar"] == pytest.approx(ts.max(), abs=1e-12)
    half = study("train.cvar_alpha=0.5").validation(tmpl)["aggregates"]["Ts"]["cvar"]
    s = np.sort(ts)[::-1]
    assert half == pytest.approx((s[0] + 0.5 * s[1]) / 1.5, abs=1e-12)
    t = case.study_targets(tmpl, np.zeros(0))
    held = [c for c in t["checks"] if c.get("kind") == "held-out"]
    assert [c["what"] for c in held[:3]] == ["held-out degraded Ts < thesis 1.87 s",
                                             "held-out subsonic Ts < thesis 0.93 s",
                                             "held-out supersonic Ts < thesis 3.84 s"]
    assert t["met"] == all(c["met"] for c in t["checks"] if "kind" not in c)


@pytest.mark.parametrize("engine", ["numpy", "fast"])
def test_pid_fis_flies_the_pid(engine):
    spec = study().spec
    case = compile_f4(spec)
    g = np.array([15.02, 1.241, 5.103])
    fz = fuzzy_pid_controller(spec.fuzzy_pid, case, None, fis=compile_fis(pid_fis(spec, g)))
    pid = PidController(*g, pid_config(case))
    np.testing.assert_allclose(simulate(case, fz, 1, engine=engine).y, simulate(case, pid, 1, engine=engine).y,
                               rtol=0, atol=1e-12)


def test_pid_ga_through_the_run_directory(tmp_path):
    """``--set train.controller=pid_ga``: the same genes through gfstool.tune as ``tune_pid_ga`` finds."""
    small = ["controllers.pid_ga.population=8", "controllers.pid_ga.generations=3", "ga.thesis=true"]
    exp = load_experiment(SPEC, small + ["train.controller=pid_ga"])
    res = run_tune(exp, str(tmp_path / "pid"), population=8, generations=3)
    assert isinstance(res.problem, PidGaProblem) and res.problem.space.names == ("kp", "ki", "kd")
    gains, cost, opt = tune_pid_ga(study(*small).spec)
    np.testing.assert_array_equal(res.ga.best_x, gains)
    assert res.best_cost == cost and opt.evaluations == res.evaluations
    info = json.loads((tmp_path / "pid" / "run.json").read_text())
    assert info["genes"] == ["kp", "ki", "kd"] and info["best_genes"] == list(gains)
    # best.fis is that PID: the report's fuzzy_pid row (best.fis) equals its pid_ga row
    rep = res.report.data["controllers"]
    for c in ("approach", "degraded", "subsonic", "supersonic"):
        assert rep["fuzzy_pid"][c] == pytest.approx(rep["pid_ga"][c], abs=1e-12)


@pytest.mark.slow
def test_pid_ga_thesis_gains_are_kept():
    """docs/f4.md's pid_ga column (seed 3, thesis GA): kp 15.02, ki 1.241, kd 5.103 through the Optimizer."""
    g, _, _ = tune_pid_ga(study("ga.thesis=true").spec)
    assert [float(f"{v:.4g}") for v in g] == [15.02, 1.241, 5.103]
