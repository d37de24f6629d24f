"""``case: cart`` end to end: simulate (table 2.2), --json, --set, --fis best.fis, a golden seeded tune, plots.

Golden values (why they are right: docs/cart.md, "Golden tests"):
- hand-tuned FIS: J 0.3231927, t_f 32.301062 s, the converged value (DOP853 at rtol = atol = 1e-13 over
  the whole horizon: 0.32319268, 32.3010621 s). specs/cart.yaml's setting (rtol 1e-10, exact hold, linear
  tail) gives 0.32319260 (-9e-8), plain DOP853 at 1e-10 0.32319265 (-3e-8), the scipy reference (solve_ivp
  DOP853 + numpy FIS) agrees with plain DOP853 to 5e-8. The tolerances below (2e-7 in J, 2e-6 s in t_f) are
  that integration error with margin, far below the 9e-5 that separates it from table 2.2 (0.32328).
- tests/golden/cart/: ``gfstool tune specs/cart.yaml --seed 1 --generations 3 --population 10
  --set plant.params.horizon=60 --set genome.initial=false --set ga.thesis=true`` (the thesis GA, one
  ``--set`` away from the shipped valley polish; same seed, same spec, same platform -> same
  numbers; elapsed_s and the spec path in best.fis are dropped). Generation 0 is random (no seeding) so that
  the best improves within 3 generations (1.588 -> 0.909 -> 0.569): the file checks the GA, the genome decode
  and the simulations together, not just a copy of the seed.
"""

from __future__ import annotations

import csv
import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.experiment import load_experiment
from gfstool.spec.yamlload import load_yaml

REPO = Path(__file__).resolve().parents[3]
SPEC = REPO / "specs" / "cart.yaml"
GOLDEN = REPO / "tests" / "golden" / "cart"
GOLDEN_ARGS = ["--seed", "1", "--generations", "3", "--population", "10", "--set", "plant.params.horizon=60",
               "--set", "genome.initial=false", "--set", "ga.thesis=true"]
J_HAND, TF_HAND = 0.3231927, 32.301062

runner = CliRunner()


def _json(result):
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_simulate_table_beside_thesis():
    r = runner.invoke(app, ["simulate", str(SPEC)])
    assert r.exit_code == 0, r.output
    for text in ("32.301062", "0.323192", "32.303", "99.999821", "0.32328", "0.32311", "0.3219"):
        assert text in r.stdout


def test_simulate_json_hand_tuned_golden():
    d = _json(runner.invoke(app, ["simulate", str(SPEC), "--json"]))
    for k in ("J", "t_f", "x2_final", "x1_max", "x2_max", "breach", "limit_J"):
        assert k in d
    assert d["J"] == pytest.approx(J_HAND, abs=2e-7)
    assert d["t_f"] == pytest.approx(TF_HAND, abs=2e-6)
    assert d["x2_final"] == pytest.approx(99.999909, abs=2e-6)
    assert d["breach"] is False and d["status"] == "ok (linear tail)"
    assert d["limit_J"] == pytest.approx(0.32192, abs=1e-5)  # 0.3219, not the printed 0.3191
    # eq 2.4 recomputed from the reported t_f and x2(500)
    assert d["J"] == pytest.approx(d["t_f"] / 100 + 2 * abs(100 - d["x2_final"]), rel=1e-12)


def test_simulate_heavier_carts_breach_is_reported_not_a_number():
    d = _json(runner.invoke(app, ["simulate", str(SPEC), "--json", "--set", "plant.params.m1=4",
                                  "--set", "plant.params.m2=16"]))
    assert d["params"]["m1"] == 4 and d["params"]["m2"] == 16
    assert d["breach"] is True and d["J"] is None
    assert d["limit_J"] == pytest.approx(0.8312, abs=5e-5)
    r = runner.invoke(app, ["simulate", str(SPEC), "--set", "plant.params.m1=4", "--set", "plant.params.m2=16"])
    assert r.exit_code == 0 and "breach" in r.stdout and "3.3240" in r.stdout  # thesis table 2.4 alongside


def test_bad_override_is_one_line_error():
    r = runner.invoke(app, ["simulate", str(SPEC), "--set", "plant.params.m1=-"])
    assert r.exit_code != 0
    r = runner.invoke(app, ["simulate", str(SPEC), "--set", "cart.wall=nope"])
    assert r.exit_code != 0 and "nope" in r.output


def test_partial_specs_agree_with_cart_yaml():
    """specs/cart_{fis,plant,genome}.yaml are kept for the tests and benches that read them: same sections."""
    full, _ = load_yaml(SPEC)
    for name, keys in (("cart_fis.yaml", ["fis"]), ("cart_plant.yaml", ["plant", "sim", "cart"]),
                       ("cart_genome.yaml", ["genome"])):
        part, _ = load_yaml(REPO / "specs" / name)
        for k in keys:
            want = dict(full[k])
            if k == "sim":  # cart.yaml adds the linearised tail (docs/cart.md); cart_plant.yaml integrates it all
                assert want.pop("tail") == "linear" and want.pop("tail_quiet") == 1e-6 and want.pop("exact_hold")
            assert part[k] == want, (name, k)


def test_problem_pickles_and_evaluates_population():
    exp = load_experiment(str(SPEC), ["plant.params.horizon=60"])
    problem = exp.load_case().problem()
    x0 = problem.initial()
    assert x0.shape == (1, 7)
    X = np.vstack([x0, problem.repair(problem.space.sample(np.random.default_rng(0), 3))])
    res = problem.evaluate(X)
    again = pickle.loads(pickle.dumps(problem)).evaluate(X)
    for k in res:
        assert res[k].shape == (4,)
        np.testing.assert_array_equal(res[k], again[k])
    assert math.isfinite(res["cost"][0])
    # the seed is the hand-tuned FIS but for oTrap = 0.05 (the range's floor; the hand-tuned force MFs are
    # triangles, oTrap = 0): a different controller, J 0.32713 (docs/cart.md)
    assert res["cost"][0] == pytest.approx(0.3271288, abs=2e-6)
    # the tune summary's maxima read as simulate prints them: mm past the wall (sub-millimetre here)
    m = problem.metrics(X)
    for k in ("x1_max", "x2_max"):
        np.testing.assert_allclose(res[f"{k}_minus_L_mm"], 1e3 * (m[k] - problem.case.wall), rtol=0, atol=1e-9)


def _strip_elapsed(path: Path) -> list[list[str]]:
    rows = list(csv.reader(path.open()))
    i = rows[0].index("elapsed_s")
    return [r[:i] + r[i + 1:] for r in rows]


def test_golden_short_tune(tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["tune", str(SPEC), *GOLDEN_ARGS, "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    assert _strip_elapsed(out / "history.csv") == list(csv.reader((GOLDEN / "history.csv").open()))
    got = [ln for ln in (out / "best.fis").read_text().splitlines() if not ln.startswith("# spec:")]
    assert got == (GOLDEN / "best.fis").read_text().splitlines()
    # best.fis names its spec: simulate --fis alone works, on the plant it was tuned on (horizon 60 s)
    d = _json(runner.invoke(app, ["simulate", "--fis", str(out / "best.fis"), "--json"]))
    assert d["params"]["horizon"] == 60.0
    hist = list(csv.DictReader((out / "history.csv").open()))
    assert d["J"] == pytest.approx(float(hist[-1]["best"]), rel=1e-12)
    # and plots: a run directory
    r = runner.invoke(app, ["plot", str(out), "--format", "png"])
    assert r.exit_code == 0, r.output
    assert "simulating and drawing the figures into" in r.stderr   # said before the wait, not on stdout
    names = {Path(p).stem for p in r.stdout.split()}
    assert {"cart_force", "cart_positions", "cart_history_best", "cart_history_mean", "cart_partitions",
            "cart_surface_hand", "cart_surface_tuned"} <= names
    for p in r.stdout.split():
        assert Path(p).stat().st_size > 10_000


@pytest.mark.slow
def test_full_tune_thesis_ga_seed_5_is_the_pinned_result(tmp_path):
    """The thesis GA (``--set ga.thesis=true``), 20 x 50, spec seed 5: the result every benchmark and doc
    quotes, bit for bit (docs/cart.md has its 10-seed distribution: 3 of 10 reach 0.3231)."""
    r = runner.invoke(app, ["tune", str(SPEC), "--set", "ga.thesis=true", "-o", str(tmp_path / "run"), "--json"])
    d = _json(r)
    assert d["best_cost"] == 0.3225653038135946 and d["evaluations"] == 870


@pytest.mark.slow
def test_full_tune_as_shipped_beats_hand_tuned(tmp_path):
    """The shipped optimizer (GA with feasibility rules, then the valley polish; 870 evaluations), seed 5:
    table 2.3's 0.32311 or better (issue 4; docs/cart.md has the 20-seed distribution)."""
    d = _json(runner.invoke(app, ["tune", str(SPEC), "-o", str(tmp_path / "run"), "--json"]))
    assert d["best_cost"] <= 0.3231 and d["evaluations"] <= 870


@pytest.mark.slow
def test_table_2_4_script(tmp_path):
    """Issue 4: with the script's defaults (thesis GA 20 x 50, thesis ranges, spec seed 5, generation 0 seeded
    with the hand-tuned genes, velocity breakpoints scaled by sqrt(3 kg / M)) the GA is within 3 % of the limit
    in all four cases (docs/cart.md "Table 2.4")."""
    import runpy
    import sys

    argv = sys.argv
    sys.argv = ["table_2_4.py", "--out", str(tmp_path / "t24"), "--json", str(tmp_path / "t24.json")]
    try:
        with pytest.raises(SystemExit) as exc:
            runpy.run_path(str(REPO / "scripts" / "table_2_4.py"), run_name="__main__")
    finally:
        sys.argv = argv
    doc = json.loads((tmp_path / "t24.json").read_text())
    rows = doc["rows"]
    assert [r["limit_J"] for r in rows] == pytest.approx([0.3219, 0.4553, 0.6438, 0.8312], abs=5e-5)
    assert exc.value.code == 0 and doc["within_3_percent"]
    assert all(r["ga_error"] is not None and r["ga_error"] <= 0.03 for r in rows)
    assert [(r["population"], r["generations"], r["seed"]) for r in rows] == [(20, 50, 5)] * 4
    assert [r["gen0"] for r in rows] == ["hand-tuned", "hand-tuned, v x 0.707", "hand-tuned, v x 0.500",
                                         "hand-tuned, v x 0.387"]
    assert all(r["velocity_ranges"] == {"iTrap2": [0.05, 2.0], "iTriBase2": [0.05, 2.0]} for r in rows)
