"""F-4 closed loop: the thesis's root-locus check, the Bossert & Cohen PID, costs, the fuzzy-PID hook."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from gfstool.cases.f4 import (
    F4Spec,
    closed_loop_radius,
    compile_f4,
    costs_of,
    default_spec_path,
    fuzzy_pid_controller,
    load_f4,
    metrics_table,
    named_controller,
    pid_config,
    pid_evaluator,
    pid_ga_problem,
    simulate,
)
from gfstool.controllers.base import PidController, ScheduledPidController
from gfstool.controllers.fuzzy_pid import FuzzyGains, mimo_arrangement, three_fis_arrangement
from gfstool.errors import SimulationError, SpecError
from gfstool.fis import compile_fis
from gfstool.spec.fis import FisSpec


@pytest.fixture(scope="module")
def spec() -> F4Spec:
    return load_f4(default_spec_path())


@pytest.fixture(scope="module")
def rl60(spec):
    case = compile_f4(spec, conditions=["approach", "degraded"], horizon=60.0)
    return metrics_table(simulate(case, named_controller(spec, "root_locus", case), 1))


def test_spec_loads(spec):
    assert list(spec.conditions) == ["approach", "degraded", "subsonic", "supersonic"]
    assert spec.conditions["approach"].tf.den == [230.6, 2508, 2161, 1406, 63.04, 32.01]
    assert set(spec.controllers) == {"root_locus", "pid_bossert", "pid_ga", "fuzzy_pid"}
    assert spec.selected_cost == "original"
    assert costs_of(spec)["modified"].terms == (("Ts", 1.0), ("overshoot_frac", 3.0), ("Tr", 1.0), ("Tp", 1.0))


def test_root_locus_approach_check(rl60):
    # thesis-notes: about Ts 23.5, Tr 1.08, Tp 3.4, Mp 1.096, FV 0.615 (60 s horizon; Ts ~ 23.5 s needs it).
    m = rl60["approach"]
    assert m["Ts"] == pytest.approx(23.5, abs=0.05)
    assert m["Tr"] == pytest.approx(1.08, abs=0.005)
    assert m["Tp"] == pytest.approx(3.40, abs=0.01)
    assert m["Mp"] == pytest.approx(1.096, abs=0.002)
    assert m["FV"] == pytest.approx(0.615, abs=0.001)
    # FV is the closed-loop DC gain 0.5 G(0) / (1 + 0.5 G(0)).
    g0 = 102.2 / 32.01
    assert m["FV"] == pytest.approx(0.5 * g0 / (1 + 0.5 * g0), abs=5e-4)  # 60 s: phugoid still decaying


def test_root_locus_degraded_check(rl60):
    # thesis-notes: about 25.7 / 1.15 / 3.60 / 1.425 / 0.766.
    m = rl60["degraded"]
    assert m["Ts"] == pytest.approx(25.7, abs=0.05)
    assert m["Tr"] == pytest.approx(1.15, abs=0.005)
    assert m["Tp"] == pytest.approx(3.60, abs=0.01)
    assert m["Mp"] == pytest.approx(1.425, abs=0.003)
    assert m["FV"] == pytest.approx(0.766, abs=0.001)


def test_sampled_loop_matches_continuous_feedback(spec):
    # At dt = 0.003 s the sampled gain loop tracks the continuous unity-feedback loop closely.
    case = compile_f4(spec, conditions=["approach"], horizon=15.0)
    y = simulate(case, named_controller(spec, "root_locus", case), 1).y[0, 0]
    tf = spec.conditions["approach"].tf
    cl = ct.feedback(0.5 * ct.tf(tf.num, tf.den), 1)
    ref = ct.step_response(cl, case.t).outputs
    assert np.abs(y - ref).max() < 2e-3


def test_bossert_pid_plain_unity_feedback(spec):
    # A plain unity-feedback PID with KP 5.80, KI 0.47, KD 2.85 at 15 s. Their row (7.08 / 1.27 / 4.98 / 1.023 /
    # 1.00) is not reproduced: Tr is half of theirs; Tp and Mp are close.
    case = compile_f4(spec)
    tab = metrics_table(simulate(case, named_controller(spec, "pid_bossert", case), 1))
    a = tab["approach"]
    assert a["Ts"] == pytest.approx(7.84, abs=0.02)
    assert a["Tr"] == pytest.approx(0.654, abs=0.005)
    assert a["Tp"] == pytest.approx(4.84, abs=0.01)
    assert a["Mp"] == pytest.approx(1.0234, abs=5e-4)
    assert a["FV"] == pytest.approx(0.998, abs=1e-3)
    d = tab["degraded"]
    assert d["Tp"] == pytest.approx(1.35, abs=0.01)
    assert d["Mp"] == pytest.approx(1.051, abs=1e-3)


def test_closed_loop_radius_matches_continuous_poles(spec):
    case = compile_f4(spec)
    cfg = pid_config(case)
    rho = closed_loop_radius(case, np.array([5.8, 0.5]), np.array([0.47, 0.0]), np.array([2.85, 0.0]), cfg)
    for s, name in enumerate(case.names):
        tf = spec.conditions[name].tf
        g = ct.tf(tf.num, tf.den)
        cl = ct.feedback(ct.tf([2.85, 5.8, 0.47], [1, 0]) * g, 1)
        expect = math.exp(max(cl.poles().real) * case.dt)
        assert rho[0, s] == pytest.approx(expect, abs=1e-6), name
    # The supersonic plant's RHP zero (+0.0014 1/s) makes any integral action slowly unstable.
    assert rho[0, case.names.index("supersonic")] > 1.0
    assert np.all(rho[0, :3] < 1.0)


def test_pid_evaluator_costs(spec):
    case = compile_f4(spec, conditions=["approach"])
    costs = costs_of(spec)
    ev = pid_evaluator(case, costs["modified"])
    gains = np.array([[5.8, 0.47, 2.85], [0.5, 0.0, 0.0], [-5.0, 0.0, 0.0]])
    c = ev(gains)
    tab = metrics_table(simulate(case, PidController(5.8, 0.47, 2.85, pid_config(case)), 1))["approach"]
    assert c[0] == pytest.approx(tab["Ts"] + 3 * tab["overshoot"] / 100 + tab["Tr"] + tab["Tp"], rel=1e-12)
    assert c[0] == pytest.approx(13.41, abs=0.02)  # 7.84 + 3 * 0.0257 + 0.654 + 4.84
    assert np.isfinite(c[1])  # pure gain 0.5: stable, slow
    assert math.isinf(c[2])  # negative gain: unstable loop -> +inf
    ev_orig = pid_evaluator(case, costs["original"])
    assert ev_orig(gains[:1])[0] == pytest.approx(tab["Ts"])
    with pytest.raises(SimulationError):
        ev(np.ones((2, 2)))


def test_pid_ga_problem(spec):
    space, ev = pid_ga_problem(spec)
    assert space.names == ("kp", "ki", "kd")
    np.testing.assert_array_equal(space.upper, [20, 5, 10])
    assert ev(np.array([[5.8, 0.47, 2.85]])).shape == (1,)


def test_spec_errors(tmp_path, spec):
    bad = default_spec_path().read_text().replace("cost: original ", "cost: nope ")
    p = tmp_path / "f4.yaml"
    p.write_text(bad)
    with pytest.raises(SpecError, match=r"f4.yaml:\d+: cost: unknown cost 'nope'"):
        load_f4(p)
    with pytest.raises(SpecError, match="unknown F-4 condition"):
        compile_f4(spec, conditions=["cruise"])
    with pytest.raises(SpecError, match="whole number"):
        compile_f4(spec, horizon=1.0001)
    p.write_text(default_spec_path().read_text().replace("k: 0.5", "k: 0.5\n    kp: 1"))
    # the union tag (gain) is not part of the path
    with pytest.raises(SpecError, match=r"f4.yaml:\d+: controllers\.root_locus\.kp: unknown key 'kp'"):
        load_f4(p)


def test_divergence_is_flagged(spec):
    case = compile_f4(spec, conditions=["degraded"], horizon=15.0)
    res = simulate(case, PidController(-20.0, 0.0, 0.0, pid_config(case)), 1)
    assert res.diverged[0, 0]
    assert np.isfinite(res.y[0, 0]).all()
    assert math.isinf(float(res.metrics().Ts[0, 0]))


# ------------------------------------------------------------------ fuzzy-PID hook (gfstool.fis backed)

def _sugeno(name, n_in, outs):
    """A Sugeno FIS with one all-covering term per input and linear outputs ``a . x + c``."""
    inputs = [{"name": f"x{i}", "range": [0, 1], "terms": [{"name": "all", "trap": [-1, -1, 2, 2]}]}
              for i in range(n_in)]
    outputs = [{"name": f"y{j}", "range": [0, 1], "terms": [{"name": "o", "linear": list(coef)}]}
               for j, coef in enumerate(outs)]
    return compile_fis(FisSpec.model_validate({
        "name": name, "type": "sugeno", "defuzzification": "wtaver", "inputs": inputs, "outputs": outputs,
        "rules": {"grid": {f"y{j}": [0] for j in range(len(outs))}}}))


def test_fuzzy_gains_scaling_mimo():
    fis = _sugeno("mimo", 3, [(0.2, 0, 0, 0.1), (0, 0.5, 0, 0.0), (0, 0, 0, 0.3)])
    g = FuzzyGains(mimo_arrangement(fis))
    e = np.array([[0.5, -1.0]])
    kp, ki, kd = g(e, np.full_like(e, 2.5), np.zeros_like(e))
    np.testing.assert_allclose(kp, 20 * (0.2 * (e + 2.5) / 5 + 0.1))
    np.testing.assert_allclose(ki, 5 * 0.5 * 1.0)
    np.testing.assert_allclose(kd, 10 * 0.3)


def test_three_fis_arrangement_wiring():
    f_kp = _sugeno("kp", 1, [(1.0, 0.0)])
    f_ki = _sugeno("ki", 2, [(0.0, 1.0, 0.0)])  # uses its second input: e_int
    f_kd = _sugeno("kd", 2, [(0.0, 1.0, 0.0)])  # uses its second input: e_der
    g = FuzzyGains(three_fis_arrangement(f_kp, f_ki, f_kd))
    e, ei, ed = np.array([[0.0]]), np.array([[1.0]]), np.array([[-1.0]])
    kp, ki, kd = g(e, ei, ed)
    assert kp[0, 0] == pytest.approx(20 * 0.5)
    assert ki[0, 0] == pytest.approx(5 * 0.7)
    assert kd[0, 0] == pytest.approx(10 * 0.3)
    with pytest.raises(SimulationError, match="exactly one"):
        FuzzyGains(mimo_arrangement(_sugeno("m", 3, [(0, 0, 0, 0.1)] * 3)) + three_fis_arrangement(f_kp, f_ki, f_kd))


def test_constant_fuzzy_pid_equals_fixed_pid(spec):
    # Outputs y = (0.29, 0.094, 0.285) scale to exactly the Bossert gains (5.8, 0.47, 2.85).
    fis = _sugeno("const", 3, [(0, 0, 0, 0.29), (0, 0, 0, 0.094), (0, 0, 0, 0.285)])
    case = compile_f4(spec, conditions=["approach", "subsonic"], horizon=3.0)
    cfg = pid_config(case)
    fuzzy = simulate(case, ScheduledPidController(FuzzyGains(mimo_arrangement(fis)), cfg), 2)
    fixed = simulate(case, PidController(5.8, 0.47, 2.85, cfg), 2)
    np.testing.assert_allclose(fuzzy.y, fixed.y, rtol=1e-9, atol=1e-12)


_THREE_FIS_YAML = """
fuzzy_pid:
  arrangement: three
  fis_kp:
    name: kp
    type: sugeno
    defuzzification: wtaver
    inputs: [{name: e, range: [0, 1], terms: [{name: all, trap: [-1, -1, 2, 2]}]}]
    outputs: [{name: kp, range: [0, 1], terms: [{name: c, constant: [0.29]}]}]
    rules: {grid: {kp: [0]}}
  fis_ki:
    name: ki
    type: sugeno
    defuzzification: wtaver
    inputs:
      - {name: e, range: [0, 1], terms: [{name: all, trap: [-1, -1, 2, 2]}]}
      - {name: ei, range: [0, 1], terms: [{name: all, trap: [-1, -1, 2, 2]}]}
    outputs: [{name: ki, range: [0, 1], terms: [{name: c, constant: [0.094]}]}]
    rules: {grid: {ki: [0]}}
  fis_kd:
    name: kd
    type: sugeno
    defuzzification: wtaver
    inputs:
      - {name: e, range: [0, 1], terms: [{name: all, trap: [-1, -1, 2, 2]}]}
      - {name: ed, range: [0, 1], terms: [{name: all, trap: [-1, -1, 2, 2]}]}
    outputs: [{name: kd, range: [0, 1], terms: [{name: c, constant: [0.285]}]}]
    rules: {grid: {kd: [0]}}
"""


def _spec_file(tmp_path, edit):
    """specs/f4.yaml loaded as data, edited by ``edit(data)``, written to a temporary file."""
    import yaml

    data = yaml.safe_load(default_spec_path().read_text())
    edit(data)
    p = tmp_path / "f4.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def _three(data):
    data.pop("genome")
    data["fuzzy_pid"] = yaml_load(_THREE_FIS_YAML)["fuzzy_pid"]


def yaml_load(text):
    import yaml

    return yaml.safe_load(text)


def test_fuzzy_pid_section_three_fis(tmp_path, spec):
    sp = load_f4(_spec_file(tmp_path, _three))
    case = compile_f4(sp, conditions=["degraded"], horizon=3.0)
    fuzzy = simulate(case, fuzzy_pid_controller(sp.fuzzy_pid, case), 1)
    fixed = simulate(case, named_controller(sp, "pid_bossert", case), 1)
    np.testing.assert_allclose(fuzzy.y, fixed.y, rtol=1e-9, atol=1e-12)
    # the named fuzzy_pid controller uses the section too
    named = simulate(case, named_controller(sp, "fuzzy_pid", case), 1)
    np.testing.assert_array_equal(named.y, fuzzy.y)


def test_fuzzy_pid_section_validation(tmp_path):
    def mimo_with_three(data):
        _three(data)
        data["fuzzy_pid"]["arrangement"] = "mimo"

    with pytest.raises(SpecError, match="fuzzy_pid: fis_kp is not used by arrangement 'mimo'"):
        load_f4(_spec_file(tmp_path, mimo_with_three))

    def no_fis(data):
        data.pop("genome")
        data.pop("fis")

    with pytest.raises(SpecError, match="fuzzy_pid: arrangement 'mimo' needs fis"):
        load_f4(_spec_file(tmp_path, no_fis))

    def genome_three(data):
        _three(data)
        data["genome"] = {"rules": True}

    with pytest.raises(SpecError, match="genome: the genome applies to the mimo"):
        load_f4(_spec_file(tmp_path, genome_three))


def test_final_value_reference_setting(tmp_path):
    # The root-locus loop settles (slowly) to 0.615, not to the 1 deg reference: relative to the last sample
    # Ts is finite; relative to the reference it is undefined (+inf) and so is the cost.
    p = tmp_path / "f4.yaml"
    p.write_text(default_spec_path().read_text().replace("divergence_bound: 1000.0",
                                                         "divergence_bound: 1000.0\n  final_value: reference"))
    sp = load_f4(p)
    case = compile_f4(sp, conditions=["approach"], horizon=60.0)
    res = simulate(case, named_controller(sp, "root_locus", case), 1)
    m_ref = res.metrics()
    m_last = res.metrics(final_value=None)
    assert float(m_ref.FV[0, 0]) == 1.0
    assert math.isinf(float(m_ref.Ts[0, 0]))
    assert float(m_last.Ts[0, 0]) == pytest.approx(23.5, abs=0.05)
    assert math.isinf(float(pid_evaluator(case, costs_of(sp)["original"])(np.array([[0.5, 0.0, 0.0]]))[0]))
