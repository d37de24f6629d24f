"""case: ode controllers: the error channels' e, de, ie, the pid and fuzzy_pid types, their spec errors, and
a run that never settles -- each loop against an independent scalar re-implementation of the documented
discrete controller with the plant integrated interval by interval by solve_ivp (DOP853, 1e-12)."""

from __future__ import annotations

import copy
import json
import math
import re

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from gfstool.cases.ode.study import load_case
from gfstool.cli.main import app
from gfstool.errors import SpecError
from gfstool.experiment import load_experiment

C_D, G_P = 2.0, 3.0  # x'' = -c x' + g F
H = 0.02  # controller sample period (s)
BIG = [-1e4, 1e4]


def _gain_fis(inputs, coef):
    """A one-rule Sugeno FIS whose output is ``sum coef_i x_i`` over its whole (huge) input range."""
    return {"name": "lin", "type": "sugeno", "defuzzification": "wtaver",
            "inputs": [{"name": n, "range": BIG, "terms": [{"name": "all", "trap": BIG[:1] * 2 + BIG[1:] * 2}]}
                       for n in inputs],
            "outputs": [{"name": "u", "range": [-1e6, 1e6], "terms": [{"name": "l", "linear": [*coef, 0.0]}]}],
            "rules": {"grid": {"u": ["l"]}}}


def _spec(controller, fis=None, F_max=1e9, horizon=3.0, **extra):
    data = {
        "case": "ode", "name": "lin",
        "plant": {"type": "ode", "states": ["x", "v"], "inputs": ["F"], "params": {"c": C_D, "g": G_P, "F_max": F_max},
                  "derivatives": {"x": "v", "v": "-c * v + g * F"}, "saturation": {"F": ["-F_max", "F_max"]},
                  "initial": {"x": 0.2, "v": -0.1}},
        "controller": controller,
        "reference": {"step": 1.0},
        "sim": {"method": "rk4", "dt": 1e-3, "horizon": horizon, "control_dt": H},
        "cost": {"output": "x", "terms": {"iae": 1.0}},
        **extra,
    }
    if fis is not None:
        data["fis"] = fis
    return data


def _load(tmp_path, data, name="spec.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_case(load_experiment(str(p)))


def _oracle(law, F_max=1e9, horizon=3.0, N=None, derivative="measurement", x0=(0.2, -0.1)):
    """States at every sample of a sampled controller ``law(e, de, ie_candidate, ie_prev) -> (F_unsat, ie)``
    (the law applies its own anti-windup) written from the docs: backward-Euler integral, derivative of -x
    (or of e) by backward difference or through N / (s + N) by backward Euler, zero-order hold."""
    z = np.array(x0, dtype=float)
    out = [z.copy()]
    ie, de = 0.0, 0.0
    m_prev = -z[0] if derivative == "measurement" else 1.0 - z[0]
    for _ in range(int(round(horizon / H))):
        e = 1.0 - z[0]
        m = -z[0] if derivative == "measurement" else e
        de = (m - m_prev) / H if N is None else (de + N * (m - m_prev)) / (1 + N * H)
        F, ie = law(e, de, ie + H * e, ie)
        F = min(max(F, -F_max), F_max)
        m_prev = m
        sol = solve_ivp(lambda s, y: [y[1], -C_D * y[1] + G_P * F], (0, H), z, method="DOP853",
                        rtol=1e-12, atol=1e-12)
        z = sol.y[:, -1]
        out.append(z.copy())
    return np.array(out)


def _states(case):
    run = case.run_fis(None, record=10_000)
    return run, run.loop.X[:: int(round(H / 1e-3)), 0, :]


# --------------------------------------------------------------------------------- FIS with e, de, ie

KP, KD, KI = 4.0, 1.5, 2.0


@pytest.mark.parametrize("N, derivative", [(None, "measurement"), (40.0, "measurement"), (40.0, "error")])
def test_fis_inputs_e_de_ie_follow_the_documented_discrete_signals(tmp_path, N, derivative):
    """u = KP e + KD de + KI ie through a linear FIS matches the scalar oracle to 1e-8 (the plant steps;
    RK4's error at dt = 1 ms is ~1e-11), for a raw and a filtered derivative, on the measurement and on e."""
    ch = {"derivative": derivative, **({"n_filter": N} if N else {})}
    ctl = {"inputs": {"a": "e", "b": "de", "c": "ie"}, "outputs": {"F": "u"}, "errors": {"e": ch}}
    run, X = _states(_load(tmp_path, _spec(ctl, _gain_fis(["a", "b", "c"], [KP, KD, KI]))))
    ref = _oracle(lambda e, de, ie, ie0: (KP * e + KD * de + KI * ie, ie), N=N, derivative=derivative)
    assert np.max(np.abs(X - ref)) < 1e-8
    if derivative == "error":  # the step at t = 0 gives no kick either (the first sample has no past)
        assert np.all(np.isfinite(X))


def test_derivative_on_the_measurement_has_no_kick_at_a_reference_step(tmp_path):
    """A step at t = 0.5 s: de on the error jumps by N * 1 (the filter's impulse) in the sample of the step,
    de on the measurement does not: F differs by KD * N / (1 + N h) * 1 there."""
    F = {}
    for d in ("measurement", "error"):
        ctl = {"inputs": {"a": "e", "b": "de"}, "outputs": {"F": "u"},
               "errors": {"e": {"derivative": d, "n_filter": 40.0}}}
        data = _spec(ctl, _gain_fis(["a", "b"], [KP, KD]))
        data["reference"] = {"step": 1.0, "at": 0.5}
        data["plant"]["initial"] = {"x": 0.0, "v": 0.0}
        F[d] = _load(tmp_path, data).run_fis(None, record=10_000).loop.U[:, 0, 0]
    k = 500  # t = 0.5 s, a sample
    assert np.all(F["measurement"][:k] == 0.0) and np.all(F["error"][:k] == 0.0)
    jump = F["error"][k] - F["measurement"][k]
    # the filtered derivative's first step is the closed form KD N / (1 + N h) times the unit step, a handful of
    # float operations on both sides: rel 1e-12 is many ulps above their rounding
    assert jump == pytest.approx(KD * 40.0 / (1 + 40.0 * H), rel=1e-12)


def test_ie_clamp_anti_windup_matches_the_documented_rule(tmp_path):
    """|F| <= 0.5 saturates through the rise: ie is held at a sample where F saturates and |ie| would grow
    (then F is recomputed). Oracle to 1e-8; without anti-windup the overshoot is larger."""
    def law(e, de, ie, ie0):
        u = KP * e + KD * de + KI * ie
        if abs(u) > 0.5 and abs(ie) > abs(ie0):
            ie = ie0
            u = KP * e + KD * de + KI * ie
        return u, ie

    ctl = {"inputs": {"a": "e", "b": "de", "c": "ie"}, "outputs": {"F": "u"},
           "errors": {"e": {"n_filter": 40.0, "anti_windup": "clamp"}}}
    fis = _gain_fis(["a", "b", "c"], [KP, KD, KI])
    run, X = _states(_load(tmp_path, _spec(ctl, fis, F_max=0.5, horizon=6.0)))
    ref = _oracle(law, F_max=0.5, horizon=6.0, N=40.0)
    assert np.max(np.abs(X - ref)) < 1e-8
    assert np.max(np.abs(run.loop.U)) == pytest.approx(0.5)
    ctl["errors"]["e"]["anti_windup"] = "none"
    wound = _load(tmp_path, _spec(ctl, fis, F_max=0.5, horizon=6.0)).run_fis(None)
    assert wound.metrics["overshoot"][0, 0] > run.metrics["overshoot"][0, 0] + 0.05


def test_ie_limit_clips_the_integral(tmp_path):
    ctl = {"inputs": {"a": "e", "c": "ie"}, "outputs": {"F": "u"},
           "errors": {"e": {"anti_windup": "none", "limit": [-0.1, 0.1]}}}

    def law(e, de, ie, ie0):
        ie = min(max(ie, -0.1), 0.1)
        return KP * e + KI * ie, ie

    _, X = _states(_load(tmp_path, _spec(ctl, _gain_fis(["a", "c"], [KP, KI]))))
    assert np.max(np.abs(X - _oracle(law))) < 1e-8


def test_controller_states_are_not_plant_states_nor_effort(tmp_path):
    """The channel's integral and filter are the controller's: the metrics have max_abs for x, v only, the
    effort is the integral of |F| alone (left sums of the held F), and a cost bound on x still works."""
    ctl = {"inputs": {"a": "e", "b": "de", "c": "ie"}, "outputs": {"F": "u"}, "errors": {"e": {"n_filter": 40.0}}}
    run = _load(tmp_path, _spec(ctl, _gain_fis(["a", "b", "c"], [KP, KD, KI]))).run_fis(None, record=10_000)
    assert sorted(k for k in run.metrics if k.startswith("max_abs.")) == ["max_abs.v", "max_abs.x"]
    assert run.loop.X.shape[2] == 2 and run.loop.U.shape[2] == 1
    U = run.loop.U[:, 0, 0]
    assert run.metrics["effort"][0, 0] == pytest.approx(1e-3 * np.sum(np.abs(U[:-1])), rel=1e-12)
    assert run.metrics["effort.F"][0, 0] == run.metrics["effort"][0, 0]


def test_a_second_channel_on_another_output(tmp_path):
    """errors: {e: ..., ev: {output: v, reference: 0}} gives ev = -v, dev, iev beside e, de, ie."""
    ctl = {"inputs": {"a": "e", "b": "ev"}, "outputs": {"F": "u"},
           "errors": {"e": {}, "ev": {"output": "v", "reference": "0"}}}
    _, X = _states(_load(tmp_path, _spec(ctl, _gain_fis(["a", "b"], [KP, KD]))))
    # ev = -v at the sample = the raw-difference-free PD with the exact speed
    z, out = np.array([0.2, -0.1]), [np.array([0.2, -0.1])]
    for _ in range(150):
        F = KP * (1 - z[0]) - KD * z[1]
        z = solve_ivp(lambda s, y: [y[1], -C_D * y[1] + G_P * F], (0, H), z, method="DOP853",
                      rtol=1e-12, atol=1e-12).y[:, -1]
        out.append(z)
    assert np.max(np.abs(X - np.array(out))) < 1e-8


def _continuous_ref(t_eval, N, F_max=1e9, clamp=False):
    """The continuous channel as one ODE [x, v, ie, x_f]: ie' = e (0 while F saturates and ie e >= 0 with
    clamp), x_f' = N (-x - x_f), de = N (-x - x_f), F = KP e + KD de + KI ie; DOP853 at 1e-12."""
    def f(t, z):
        x, v, ie, xf = z
        e, de = 1.0 - x, N * (-x - xf)
        u = KP * e + KD * de + KI * ie
        F = min(max(u, -F_max), F_max)
        die = 0.0 if clamp and F != u and ie * e >= 0 else e
        return [v, -C_D * v + G_P * F, die, N * (-x - xf)]
    return solve_ivp(f, (0, t_eval[-1]), [0.2, -0.1, 0.0, -0.2], method="DOP853", rtol=1e-12, atol=1e-12,
                     t_eval=t_eval, max_step=1e-3)


def test_continuous_de_ie_integrate_with_the_plant(tmp_path):
    """control_dt null: ie and the filter state x_f are integrated by RK4 in every stage with the plant. Against
    the joint ODE by DOP853: 1e-8 (RK4 at dt = 1 ms, the filter's N dt = 0.04: local error ~ (N dt)^5 / 120)."""
    ctl = {"inputs": {"a": "e", "b": "de", "c": "ie"}, "outputs": {"F": "u"}, "errors": {"e": {"n_filter": 40.0}}}
    data = _spec(ctl, _gain_fis(["a", "b", "c"], [KP, KD, KI]))
    data["sim"]["control_dt"] = None
    run = _load(tmp_path, data).run_fis(None, record=10_000)
    ref = _continuous_ref(run.loop.t, 40.0)
    assert run.loop.X.shape[2] == 2  # the controller's states are not in X
    assert np.max(np.abs(run.loop.X[:, 0, :] - ref.y[:2].T)) < 1e-8


def test_continuous_clamp_anti_windup(tmp_path):
    """|F| <= 0.5 with the continuous clamp: within 1e-4 of the switched ODE (RK4 across the switches is
    first order there: dt = 1 ms), and less overshoot than without anti-windup."""
    ctl = {"inputs": {"a": "e", "b": "de", "c": "ie"}, "outputs": {"F": "u"}, "errors": {"e": {"n_filter": 40.0}}}
    data = _spec(ctl, _gain_fis(["a", "b", "c"], [KP, KD, KI]), F_max=0.5, horizon=6.0)
    data["sim"]["control_dt"] = None
    run = _load(tmp_path, data).run_fis(None, record=10_000)
    ref = _continuous_ref(run.loop.t, 40.0, F_max=0.5, clamp=True)
    assert np.max(np.abs(run.loop.X[:, 0, :] - ref.y[:2].T)) < 1e-4
    ctl["errors"]["e"]["anti_windup"] = "none"
    wound = _load(tmp_path, data).run_fis(None)
    assert wound.metrics["overshoot"][0, 0] > run.metrics["overshoot"][0, 0] + 0.05


def test_lockstep_controller_states_and_sample_order():
    """lockstep with z0: x' = -x + z, z' = 1 (the controller integrates time), u unused: x(t) = t - 1 + e^-t
    from x(0) = z(0) = 0, to RK4's 1e-10; the returned X has the plant's column only. A sampled controller is
    called once per sample, in time order."""
    from gfstool.sim.lockstep import lockstep

    res = lockstep(lambda t, X, U: -X + U, lambda t, X, Z: (Z.copy(), np.ones_like(Z)), np.zeros((2, 1)),
                   t_end=2.0, dt=1e-3, z0=np.zeros((2, 1)), record=2001)
    assert res.X.shape == (2001, 2, 1)
    assert np.max(np.abs(res.X[:, 0, 0] - (res.t - 1 + np.exp(-res.t)))) < 1e-10
    seen = []

    def control(t, X):
        seen.append(t)
        return np.zeros((1, 1))
    lockstep(lambda t, X, U: -X, control, np.ones((1, 1)), t_end=0.1, dt=1e-3, hold=10)
    assert np.allclose(seen, np.arange(11) * 0.01, atol=1e-12)


# -------------------------------------------------------------------------------- pid and fuzzy_pid


def _pid_law(kp, ki, kd, F_max):
    def law(e, de, ie, ie0):  # gfstool.controllers.pid's clamp: the sign of Ki e decides
        u = kp * e + kd * de + ki * ie
        if (u > F_max and ki * e > 0) or (u < -F_max and ki * e < 0):
            ie = ie0
            u = kp * e + kd * de + ki * ie
        return u, ie
    return law


@pytest.mark.parametrize("F_max", [1e9, 0.5])
def test_pid_type_matches_the_oracle(tmp_path, F_max):
    ctl = {"type": "pid", "kp": KP, "ki": KI, "kd": KD, "errors": {"e": {"n_filter": 40.0}}}
    _, X = _states(_load(tmp_path, _spec(ctl, F_max=F_max, horizon=6.0)))
    ref = _oracle(_pid_law(KP, KI, KD, F_max), F_max=F_max, horizon=6.0, N=40.0)
    assert np.max(np.abs(X - ref)) < 1e-8


def _sched_fis(a):
    """Sugeno: Kp = a * x_e + 0.5 (x_e = the FIS's e input), Ki = Kd = 0.5."""
    def term(name, coef):
        return {"name": name, "range": [-10, 10], "terms": [{"name": "l", "linear": coef}]}
    return {"name": "sched", "type": "sugeno", "defuzzification": "wtaver",
            "inputs": [{"name": "e", "range": [-10, 10], "terms": [{"name": "all", "trap": [-10, -10, 10, 10]}]},
                       {"name": "de", "range": [-10, 10], "terms": [{"name": "all", "trap": [-10, -10, 10, 10]}]}],
            "outputs": [term("Kp", [a, 0.0, 0.5]), term("Ki", [0.0, 0.0, 0.5]), term("Kd", [0.0, 0.0, 0.5])],
            "rules": {"grid": {"Kp": ["l"], "Ki": ["l"], "Kd": ["l"]}}}


def test_fuzzy_pid_schedules_the_gains_like_the_f4_block(tmp_path):
    """Gains = out_scale * FIS((signal + in_offset) / in_scale): with Kp's output linear in e the scheduled
    PID matches the oracle that computes Kp(e) itself; a constant FIS (a = 0) equals the plain pid."""
    sc = {"Kp": 2 * KP, "Ki": 2 * KI, "Kd": 2 * KD}
    ctl = {"type": "fuzzy_pid", "errors": {"e": {"n_filter": 40.0}}, "in_offset": {"e": 0.1},
           "in_scale": {"e": 2.0, "de": 5.0}, "out_scale": sc}
    for a in (0.0, 0.3):
        _, X = _states(_load(tmp_path, _spec(ctl, _sched_fis(a), F_max=0.5, horizon=6.0)))

        def law(e, de, ie, ie0):
            kp = sc["Kp"] * (a * (e + 0.1) / 2.0 + 0.5)
            return _pid_law(kp, KI, KD, 0.5)(e, de, ie, ie0)
        ref = _oracle(law, F_max=0.5, horizon=6.0, N=40.0)
        assert np.max(np.abs(X - ref)) < 1e-8, a
    pid = _load(tmp_path, _spec({"type": "pid", "kp": KP, "ki": KI, "kd": KD, "errors": {"e": {"n_filter": 40.0}}},
                                F_max=0.5, horizon=6.0)).run_fis(None)
    ctl["in_offset"] = {}
    fz = _load(tmp_path, _spec(ctl, _sched_fis(0.0), F_max=0.5, horizon=6.0)).run_fis(None)
    assert fz.metrics["iae"][0, 0] == pytest.approx(pid.metrics["iae"][0, 0], rel=1e-12)


def test_fuzzy_pid_backcalc_runs_through_pid_py(tmp_path):
    """anti_windup: backcalc is gfstool.controllers.pid's (Astrom-Hagglund tracking time by default);
    against clamp and none on a saturating loop: it winds up less than none."""
    iae = {}
    for aw in ("none", "clamp", "backcalc"):
        ctl = {"type": "pid", "kp": KP, "ki": 4 * KI, "kd": KD, "errors": {"e": {"n_filter": 40.0, "anti_windup": aw}}}
        iae[aw] = _load(tmp_path, _spec(ctl, F_max=0.5, horizon=6.0)).run_fis(None).metrics["overshoot"][0, 0]
    assert iae["backcalc"] < iae["none"] and iae["clamp"] < iae["none"]


# ----------------------------------------------------------------------------------------- errors


GOOD_FIS_CTL = {"inputs": {"a": "e", "b": "de", "c": "ie"}, "outputs": {"F": "u"}}


@pytest.mark.parametrize("mutate, field, words", [
    (lambda d: d["sim"].update(control_dt=None), "controller.errors.e.n_filter", "give n_filter"),
    (lambda d: d["controller"]["inputs"].update(a="e + dee"), "controller.inputs.a", "unknown name 'dee'"),
    (lambda d: d["controller"].update(kp=3), "controller.kp", "type pid"),
    (lambda d: d["controller"].update(errors={"e": {"anti_windup": "backcalc"}}), "controller.errors.e.anti_windup",
     "clamp or none"),
    (lambda d: d["controller"].update(errors={"e": {"actuator": "G"}}), "controller.errors.e.actuator",
     "not a plant input"),
    (lambda d: d["controller"].update(errors={"e": {"output": "xx"}}), "controller.errors.e.output",
     "unknown name 'xx'"),
    (lambda d: d["controller"].update(errors={"x": {}}), "controller.errors.x", "plant state"),
    (lambda d: d["controller"].update(errors={"e": {"limit": [1, -1]}}), "controller.errors.e.limit", "lo < hi"),
    (lambda d: d["controller"].update(errors={"e": {"n_filter": 0}}), "controller.errors.e.n_filter",
     "greater than 0"),
])
def test_fis_channel_errors_name_the_field(tmp_path, mutate, field, words):
    data = _spec(copy.deepcopy(GOOD_FIS_CTL), _gain_fis(["a", "b", "c"], [1, 1, 1]))
    mutate(data)
    with pytest.raises(SpecError) as ei:
        _load(tmp_path, data)
    msg = str(ei.value)
    assert re.search(r"spec\.yaml:\d+: " + re.escape(field), msg), msg
    assert words in msg, msg


PID_CTL = {"type": "pid", "kp": 1.0}


@pytest.mark.parametrize("mutate, field, words", [
    (lambda d: d.update(fis=_gain_fis(["a"], [1])), "fis", "type pid has no FIS"),
    (lambda d: d["controller"].pop("kp"), "controller.kp", "needs kp"),
    (lambda d: d["controller"].update(ki="kk"), "controller.ki", "unknown name 'kk'"),
    (lambda d: d["controller"].update(error="q"), "controller.error", "unknown error channel 'q'"),
    (lambda d: d["controller"].update(inputs={"a": "e"}), "controller.inputs", "field of controller type fis, not "
     "of type pid"),
    (lambda d: d["controller"].update(type="pdi"), "controller.type", "'fis', 'pid' or 'fuzzy_pid'"),
    (lambda d: d["sim"].update(control_dt=None), "controller.type", "set sim.control_dt"),
    (lambda d: d["controller"].update(outputs={"F": "1"}), "controller.outputs.F", "driven by the pid"),
    (lambda d: d["controller"].update(in_scale={"e": 1}), "controller.in_scale", "type fuzzy_pid"),
])
def test_pid_errors_name_the_field(tmp_path, mutate, field, words):
    data = _spec(copy.deepcopy(PID_CTL))
    mutate(data)
    with pytest.raises(SpecError) as ei:
        _load(tmp_path, data)
    msg = str(ei.value)
    assert re.search(r"spec\.yaml:\d+: " + re.escape(field), msg), msg
    assert words in msg, msg


@pytest.mark.parametrize("mutate, field, words", [
    (lambda d: d.pop("fis"), "fis", "needs the fis: section"),
    (lambda d: (d["fis"]["outputs"][0].update(name="Kq"), d["fis"]["rules"]["grid"].update(Kq=["l"]),
                d["fis"]["rules"]["grid"].pop("Kp")), "fis.outputs", "Kp, Ki, Kd"),
    (lambda d: d["fis"]["inputs"][1].update(name="dx"), "fis.inputs", "e, de, ie"),
    (lambda d: d["controller"].update(in_scale={"ie": 1}), "controller.in_scale.ie", "not a FIS input"),
    (lambda d: d["controller"].update(in_scale={"e": -1}), "controller.in_scale.e", "> 0"),
    (lambda d: d["controller"].update(out_scale={"Kp": "2 * kq"}), "controller.out_scale.Kp", "unknown name 'kq'"),
])
def test_fuzzy_pid_errors_name_the_field(tmp_path, mutate, field, words):
    data = _spec({"type": "fuzzy_pid"}, _sched_fis(0.0))
    mutate(data)
    with pytest.raises(SpecError) as ei:
        _load(tmp_path, data)
    msg = str(ei.value)
    assert re.search(r"spec\.yaml:\d+: " + re.escape(field), msg), msg
    assert words in msg, msg


def test_cli_error_is_one_line(tmp_path):
    data = _spec({"type": "pid", "kp": 1.0, "kd": "kdd"})
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    r = CliRunner().invoke(app, ["simulate", str(p)])
    assert r.exit_code == 2
    assert "controller.kd" in r.stderr and "Traceback" not in r.stderr


# ------------------------------------------------------------------------------------ not settled


def test_a_run_that_never_settles_is_flagged(repo):
    """cart_pole.yaml's hand-written FIS never settles: JSON has settled false, settling_time null and the
    reason; the table says 'not settled'; the cost still counts the horizon (unchanged 8.67122)."""
    runner = CliRunner()
    r = runner.invoke(app, ["simulate", str(repo / "examples" / "cart_pole.yaml"), "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["cost"] == pytest.approx(8.67122, rel=1e-5)
    for sc in data["scenarios"].values():
        assert sc["settled"] is False and sc["settling_time"] is None
        assert re.match(r"\|r - y\| = [\d.e-]+ > band [\d.e-]+ at the horizon 3 s; the cost counts "
                        r"settling_time = 3 s", sc["not_settled"]), sc["not_settled"]
        assert sc["final_error"] > sc["band"]
    r = runner.invoke(app, ["simulate", str(repo / "examples" / "cart_pole.yaml")])
    row = next(line for line in r.stdout.splitlines() if "settling_time" in line)
    assert row.count("not settled") == 3 and "3 " not in row.replace("not settled", "")
    assert "not settled: small: |r - y|" in r.stdout.replace("\n", " ")


def test_a_settled_run_keeps_its_time(repo):
    rep = load_experiment(str(repo / "examples" / "dc_motor.yaml")).load_case().simulate()
    nom = rep.data["scenarios"]["nominal"]
    assert nom["settled"] is True and nom["settling_time"] == pytest.approx(0.1318, abs=1e-4)
    assert "not_settled" not in nom


# ----------------------------------------------------------------------------------------- examples

FPID_HAND = 0.495988  # examples/dc_motor_fuzzy_pid.yaml, hand-written, scales 1 (docs/ode_case.md)
PID_HAND = 0.520549   # examples/dc_motor_pid.yaml


def test_dc_motor_examples_simulate(repo):
    fz = load_experiment(str(repo / "examples" / "dc_motor_fuzzy_pid.yaml")).load_case().simulate().data
    pid = load_experiment(str(repo / "examples" / "dc_motor_pid.yaml")).load_case().simulate().data
    assert fz["cost"] == pytest.approx(FPID_HAND, rel=1e-5)
    assert pid["cost"] == pytest.approx(PID_HAND, rel=1e-5)
    assert fz["controller"] == "fuzzy_pid" and pid["controller"] == "pid"
    for d in (fz, pid):  # the integral removes the load's steady-state error
        assert all(s["settled"] and s["final_error"] < 0.005 for s in d["scenarios"].values())


def test_a_pid_cannot_be_tuned(repo, tmp_path):
    r = CliRunner().invoke(app, ["tune", str(repo / "examples" / "dc_motor_pid.yaml"), "-o", str(tmp_path / "x")])
    assert r.exit_code == 2 and "controller.type: a pid has no FIS to tune" in r.stderr, r.output


def test_pd_without_integral_leaves_the_load_error(repo):
    """The same plant under the pid type with ki = 0: the 0.03 N m load leaves e = 1.2 V / 40 V/rad = 0.03 rad
    > the 2 % band, flagged as not settled."""
    case = load_experiment(str(repo / "examples" / "dc_motor_pid.yaml"), ["controller.ki=0"]).load_case()
    sc = case.simulate().data["scenarios"]["loaded"]
    assert not sc["settled"] and sc["settling_time"] is None
    assert sc["final_error"] == pytest.approx(0.03 * 2.0 / 0.05 / 40.0, rel=0.02)


def test_fuzzy_pid_short_tune_improves_and_is_deterministic(tmp_path, repo):
    from gfstool.tune import run_tune

    exp = load_experiment(str(repo / "examples" / "dc_motor_fuzzy_pid.yaml"))
    a = run_tune(exp, str(tmp_path / "a"), population=6, generations=2, seed=3)
    b = run_tune(exp, str(tmp_path / "b"), population=6, generations=2, seed=3)
    assert a.best_cost == b.best_cost and a.best_cost <= FPID_HAND * (1 + 1e-9)
    runner = CliRunner()
    r = runner.invoke(app, ["simulate", str(repo / "examples" / "dc_motor_fuzzy_pid.yaml"), "--fis",
                            str(tmp_path / "a" / "best.fis"), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["cost"] == pytest.approx(a.best_cost, rel=1e-12)


# ---------------------------------------------------------------------------------------------- docs


def test_the_full_spec_in_the_docs_runs(repo, tmp_path):
    """docs/ode_case.md's complete spec (the first ```yaml block after '## A complete spec') validates and
    simulates as written."""
    text = (repo / "docs" / "ode_case.md").read_text()
    block = text.split("## A complete spec", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    p = tmp_path / "doc.yaml"
    p.write_text(block)
    rep = load_experiment(str(p)).load_case().simulate()
    assert math.isfinite(rep.data["cost"])
    data = yaml.safe_load(block)
    assert {"fis", "genome", "ga", "controller", "plant", "cost"} <= set(data)
    example = (repo / "examples" / "dc_motor.yaml").read_text()
    assert block == example[example.index("\ncase: ode\n") + 1:]  # "as it is"


def test_plots_of_the_pid_and_fuzzy_pid_examples(repo, tmp_path):
    for name, want in (("dc_motor_pid", ["response_heavy.png", "response_loaded.png", "response_nominal.png"]),
                       ("dc_motor_fuzzy_pid", ["partitions.png", "response_heavy.png", "response_loaded.png",
                                               "response_nominal.png"])):
        case = load_experiment(str(repo / "examples" / f"{name}.yaml")).load_case()
        paths = case.plot(str(tmp_path / name), fis=None, run_dir=None, formats=("png",))
        assert sorted(p.rsplit("/", 1)[1] for p in paths) == want


@pytest.mark.slow
def test_fuzzy_pid_full_tune_reproduces_the_docs(tmp_path, repo):
    """docs/ode_case.md: seed 3 of the five (20 x 20) -> 0.203237, 360 evaluations (a few minutes)."""
    from gfstool.tune import run_tune

    res = run_tune(load_experiment(str(repo / "examples" / "dc_motor_fuzzy_pid.yaml")), str(tmp_path / "f"), seed=3)
    assert res.best_cost == pytest.approx(0.2032371, rel=1e-6)
    assert res.evaluations == 360
