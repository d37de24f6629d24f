"""The fused numba closed loop (gfstool.controllers.fused) against the numpy lockstep loop (the reference)."""

from __future__ import annotations

import numpy as np
import pytest

from gfstool.cases.f4 import (
    compile_f4,
    default_spec_path,
    fast_unsupported,
    fuzzy_pid_controller,
    load_f4,
    pid_config,
    simulate,
    simulate_gains,
)
from gfstool.controllers.base import GainController, PidController, ScheduledPidController
from gfstool.controllers.fuzzy_pid import FuzzyGains, mimo_arrangement, three_fis_arrangement
from gfstool.controllers.fused import fis_unsupported
from gfstool.errors import SimulationError
from gfstool.fis import compile_fis
from gfstool.genome.template import build_genome
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec


@pytest.fixture(scope="module")
def spec():
    return load_f4(default_spec_path())


@pytest.fixture(scope="module")
def genome(spec):
    return build_genome(spec.genome, spec.fuzzy_fis())


def _same(a, b, tol=1e-9):
    assert a.names == b.names
    np.testing.assert_array_equal(a.diverged, b.diverged)
    np.testing.assert_allclose(a.y, b.y, rtol=tol, atol=tol)
    np.testing.assert_allclose(a.u, b.u, rtol=tol, atol=tol)
    np.testing.assert_allclose(a.sat_frac, b.sat_frac)


def test_fixed_gains_equal_numpy(spec):
    case = compile_f4(spec, horizon=3.0)
    cfg = pid_config(case)
    for ctrl, P in ((GainController(0.5), 1), (PidController(np.array([5.8, 20.0, -20.0]), 0.47, 2.85, cfg), 3)):
        _same(simulate(case, ctrl, P, engine="numpy"), simulate(case, ctrl, P, engine="fast"))
    res = simulate(case, PidController(np.array([-20.0]), 0.0, 0.0, cfg), 1, engine="fast")
    assert res.diverged[0].any()  # a negative gain diverges; the kernel flags it like the numpy loop


def test_limited_plant_and_filter_equal_numpy(spec, tmp_path):
    data = spec.model_dump(by_alias=True, exclude_none=True)
    for c in data["conditions"].values():
        c["saturation"] = [-0.8, 1.5]
        c["rate_limit"] = 20.0
    from gfstool.cases.f4 import F4Spec

    sp = F4Spec.model_validate(data)
    case = compile_f4(sp, horizon=3.0)
    for aw in ("clamp", "none"):
        cfg = pid_config(case, n_filter=50.0, anti_windup=aw)
        ctrl = PidController(np.array([5.8, 15.0]), np.array([0.47, 3.0]), 2.85, cfg)
        a, b = simulate(case, ctrl, 2, engine="numpy"), simulate(case, ctrl, 2, engine="fast")
        _same(a, b)
        assert b.sat_frac.max() > 0  # the limits were active


def test_fuzzy_population_equals_numpy(spec, genome):
    case = compile_f4(spec, horizon=2.1)
    X = genome.repair(genome.space.sample(np.random.default_rng(3), 12))
    ctrl = fuzzy_pid_controller(spec.fuzzy_pid, case, genome.decode(X), fis=genome.compiled)
    assert fast_unsupported(ctrl) is None
    a, b = simulate(case, ctrl, 12, engine="numpy"), simulate(case, ctrl, 12, engine="fast")
    _same(a, b, tol=1e-8)
    (_, ga), (_, gb) = simulate_gains(case, ctrl, 12, engine="numpy"), simulate_gains(case, ctrl, 12, engine="fast")
    np.testing.assert_allclose(ga, gb, rtol=1e-8, atol=1e-8)
    assert ga.shape == (12, 4, a.t.size, 3)


def test_operator_variants_equal_numpy(spec, genome):
    case = compile_f4(spec, conditions=["approach"], horizon=0.9)
    X = genome.repair(genome.space.sample(np.random.default_rng(5), 6))
    base = spec.fuzzy_fis().model_dump(by_alias=True)
    for ops in ({"and": "prod"}, {"aggregation": "max"}):
        f = validate(FisSpec, {**base, **ops})
        g = build_genome(spec.genome, f)
        ctrl = fuzzy_pid_controller(spec.fuzzy_pid, case, g.decode(X), fis=g.compiled)
        _same(simulate(case, ctrl, 6, engine="numpy"), simulate(case, ctrl, 6, engine="fast"), tol=1e-8)


def _sugeno_1(name, n_in, c):
    ins = [{"name": f"x{i}", "range": [0, 1], "terms": [{"name": "lo", "tri": [0, 0, 1]},
                                                        {"name": "hi", "tri": [0, 1, 1]}]} for i in range(n_in)]
    cells = 2 ** n_in
    return {"name": name, "type": "sugeno", "defuzzification": "wtaver", "inputs": ins,
            "outputs": [{"name": "y", "range": [0, 1], "terms": [{"name": f"c{k}", "constant": [v]}
                                                                   for k, v in enumerate(c)]}],
            "rules": {"grid": {"y": [k % len(c) for k in range(cells)]}}}


def test_three_fis_arrangement_is_one_fis_with_a_rule_list(spec):
    # The author's three FISs (e -> Kp, (e, e_int) -> Ki, (e, e_der) -> Kd) are one 3 -> 3 FIS whose rules
    # for each output use only that FIS's inputs; the single FIS runs on the fused kernel.
    kp = validate(FisSpec, _sugeno_1("kp", 1, [0.2, 0.6]))
    ki = validate(FisSpec, _sugeno_1("ki", 2, [0.05, 0.3, 0.1]))
    kd = validate(FisSpec, _sugeno_1("kd", 2, [0.4, 0.1, 0.25]))
    lo_hi = [{"name": "lo", "tri": [0, 0, 1]}, {"name": "hi", "tri": [0, 1, 1]}]
    rules = [{"if": {"e": a}, "then": {"Kp": f"c{i % 2}"}} for i, a in enumerate(("lo", "hi"))]
    for out, sig, f in (("Ki", "e_int", ki), ("Kd", "e_der", kd)):
        consts = [t.params[0] for t in f.outputs[0].terms]
        for i, (a, b) in enumerate([(a, b) for a in ("lo", "hi") for b in ("lo", "hi")]):
            rules.append({"if": {"e": a, sig: b}, "then": {out: f"c{i % len(consts)}"}})
    one = validate(FisSpec, {
        "name": "three_in_one", "type": "sugeno", "defuzzification": "wtaver",
        "inputs": [{"name": n, "range": [0, 1], "terms": lo_hi} for n in ("e", "e_int", "e_der")],
        "outputs": [{"name": "Kp", "range": [0, 1], "terms": [{"name": "c0", "constant": [0.2]}, {"name": "c1", "constant": [0.6]}]},
                    {"name": "Ki", "range": [0, 1], "terms": [{"name": f"c{k}", "constant": [v]} for k, v in enumerate([0.05, 0.3, 0.1])]},
                    {"name": "Kd", "range": [0, 1], "terms": [{"name": f"c{k}", "constant": [v]} for k, v in enumerate([0.4, 0.1, 0.25])]}],
        "rules": rules,
    })
    case = compile_f4(spec, horizon=2.1)
    cfg = pid_config(case)
    three = ScheduledPidController(FuzzyGains(three_fis_arrangement(compile_fis(kp), compile_fis(ki), compile_fis(kd))), cfg)
    assert "several FISs" in fast_unsupported(three)
    single = ScheduledPidController(FuzzyGains(mimo_arrangement(compile_fis(one))), cfg)
    ref = simulate(case, three, 1, engine="numpy")
    _same(ref, simulate(case, single, 1, engine="fast"), tol=1e-9)


def test_unsupported_cases(spec):
    case = compile_f4(spec, conditions=["approach"], horizon=0.3)
    cfg = pid_config(case, anti_windup="backcalc")
    ctrl = PidController(5.8, 0.47, 2.85, cfg)
    assert "back-calculation" in fast_unsupported(ctrl)
    with pytest.raises(SimulationError, match="back-calculation"):
        simulate(case, ctrl, 1, engine="fast")
    auto = simulate(case, ctrl, 1, engine="auto")  # falls back to numpy
    np.testing.assert_array_equal(auto.y, simulate(case, ctrl, 1, engine="numpy").y)
    f = spec.fuzzy_fis().model_dump(by_alias=True)
    f["defuzzification"] = "centroid"
    assert fis_unsupported(compile_fis(validate(FisSpec, f))) == "Mamdani defuzzification other than wtaver"
