"""Your own ODE plant (``case: ode``): the numpy fixed-step loop (gfstool.sim.lockstep, the engine before) vs the
compiled engine (gfstool.sim.ode_engine), side by side in one run, on ``examples/dc_motor.yaml``.

    python bench/bench_ode.py [--repeat 3] [--no-tune]

- population evaluation: 20 random genomes x 2 scenarios (one GA generation), best of ``--repeat``, for the
  numpy RK4 loop and the compiled engine with rk4 (the example's own sim: section), dop853
  (``--set sim.method=dop853``, rtol = atol = 1e-10, the 1 kHz sampled controller unchanged) and the exact
  zero-order hold (``--set sim.method=exact``, gfstool.sim.ode_exact);
- the tune: ``gfstool tune examples/dc_motor.yaml`` in-process (seed 1, 20 x 20), kernels compiled or loaded
  before the clock starts, for the numpy loop and the compiled engine;
- accuracy: the cost J of the tuned controller and its metrics per scenario against an independent reference:
  the same sampled closed loop with scipy's solve_ivp (DOP853, rtol = atol = 1e-12, one solve per 1 ms control
  interval, IAE as an integrated state, the peak and the band crossing refined on the dense output), the FIS
  evaluated by the numpy evaluator ``gfstool.fis.evaluate``.
Wall times on a shared machine include waiting for a core; process CPU time is printed beside them.
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gfstool.cases.ode import study as ode_case  # noqa: E402
from gfstool.cases.ode.model import OdeLoop  # noqa: E402
from gfstool.cases.ode.study import OdeProblem, load_case  # noqa: E402
from gfstool.experiment import load_experiment  # noqa: E402
from gfstool.fis import evaluate  # noqa: E402
from gfstool.fis.compiled import compile_fis  # noqa: E402

SPEC = REPO / "examples" / "dc_motor.yaml"


def _timed(fn, repeat):
    best_wall, best_cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best_wall = min(best_wall, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best_wall, best_cpu, out


def _spec(method: str):
    case = load_case(load_experiment(str(SPEC)))
    if method == "rk4":
        return case.spec
    return case.spec.model_copy(update={"sim": case.spec.sim.model_copy(update={"method": method})})


def _tune(engine: str, method: str):
    """A full tune in-process; the problem's loop is the given engine (the benchmark's switch)."""
    from gfstool.tune import run_tune

    exp = load_experiment(str(SPEC))
    if method != "rk4":
        exp.data = copy.deepcopy(exp.data)
        exp.data["sim"]["method"] = method
    OdeProblem.loop = ode_case.cached_property(lambda self: OdeLoop(self.spec, engine=engine))
    OdeProblem.loop.__set_name__(OdeProblem, "loop")
    with tempfile.TemporaryDirectory() as d:
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_tune(exp, str(Path(d) / "run"))
        return time.perf_counter() - t0, time.process_time() - c0, res


def reference_cost(spec, fis_spec, scales) -> tuple[float, dict]:
    """J of the tuned controller on the sampled loop with solve_ivp at 1e-12 (see the module docstring)."""
    c = compile_fis(fis_spec)
    pl = spec.plant
    g = spec.controller.gains
    dt_c, T = spec.sim.control_dt, float(spec.sim.t_end)
    out = {}
    for name, sc in spec.scenarios.items():
        p = {**pl.params, **sc.params}
        Vm = p["V_max"]

        def f(t, z, V):
            th, om, i = z[:3]
            e = 1.0 - th
            return [om, (p["K"] * i - p["b"] * om - p["T_load"]) / p["J"], (V - p["R"] * i - p["K"] * om) / p["L"],
                    abs(e)]
        z = np.zeros(4)
        sols, us = [], []
        for k in range(int(round(T / dt_c))):
            x = np.array([[scales["ke"] * g["Ge"] * (1.0 - z[0]), -scales["kd"] * g["Gd"] * z[1]]])
            u = float(evaluate(c, None, x)[0, 0])
            V = float(np.clip(scales["ku"] * g["Gu"] * u, -Vm, Vm))
            sol = solve_ivp(f, (k * dt_c, (k + 1) * dt_c), z, method="DOP853", rtol=1e-12, atol=1e-12,
                            args=(V,), dense_output=True)
            sols.append(sol)
            us.append(V)
            z = sol.y[:, -1]
        peak = -np.inf
        t_out = 0.0
        band = spec.cost.band
        for sol in sols:
            a, b = sol.t[0], sol.t[-1]
            ts = np.linspace(a, b, 41)
            th = sol.sol(ts)[0]
            j = int(np.argmax(th))
            if th[j] > peak:
                lo, hi = ts[max(j - 1, 0)], ts[min(j + 1, 40)]
                r = minimize_scalar(lambda s: -sol.sol(s)[0], bounds=(lo, hi), method="bounded",
                                    options={"xatol": 1e-13})
                peak = max(peak, th[j], -r.fun)
            outside = np.abs(1.0 - th) > band
            for q in range(40):
                if outside[q] and not outside[q + 1]:
                    t_out = brentq(lambda s: abs(1.0 - sol.sol(s)[0]) - band, ts[q], ts[q + 1], xtol=1e-14)
            if outside[-1]:
                t_out = b
        m = {"iae": z[3], "overshoot": max(peak - 1.0, 0.0), "settling_time": t_out,
             "effort": float(np.sum(np.abs(us)) * dt_c)}
        m["cost"] = sum(w * m[k] for k, w in spec.cost.terms.items())
        out[name] = m
    return float(np.mean([m["cost"] for m in out.values()])), out


def _engine_cost(spec, engine, fis_spec, scales):
    loop = OdeLoop(spec, engine=engine)
    c = compile_fis(fis_spec)
    run = loop.run(c, c.params(1), {k: np.array([v]) for k, v in scales.items()})
    per = {s: {k: float(run.metrics[k][0, j]) for k in ("iae", "overshoot", "settling_time", "effort")}
           for j, s in enumerate(loop.scenarios)}
    return float(run.cost[0]), per


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-tune", action="store_true")
    args = ap.parse_args()
    paths = [("numpy loop, rk4 dt 0.1 ms", "numpy", "rk4"), ("compiled, rk4 dt 0.1 ms", "compiled", "rk4"),
             ("compiled, dop853 1e-10", "compiled", "dop853"), ("compiled, exact hold", "compiled", "exact")]
    prob = OdeProblem(_spec("rk4"))
    X = prob.repair(np.random.default_rng(7).uniform(prob.space.lower, prob.space.upper,
                                                       (20, prob.space.lower.size)))
    print("population of 20 genomes x 2 scenarios (one generation):")
    base = {}
    for label, engine, method in paths:
        spec = _spec(method)
        p = OdeProblem(spec)
        p.__dict__["loop"] = OdeLoop(spec, engine=engine)
        p.evaluate(X[:1])  # compile or load the kernels before the clock starts
        wall, cpu, out = _timed(lambda: p.evaluate(X), args.repeat)
        base.setdefault("gen", cpu)
        print(f"  {label:28s} {wall * 1e3:8.1f} ms wall ({cpu * 1e3:7.1f} ms CPU, {base['gen'] / cpu:4.1f}x)   "
              f"mean J {np.mean(out['cost'][np.isfinite(out['cost'])]):.6f}")
    if args.no_tune:
        return
    print("tune examples/dc_motor.yaml (seed 1, 20 x 20), kernels ready:")
    tuned = {}
    for label, engine, method in paths:
        wall, cpu, res = _tune(engine, method)
        tuned[label] = res
        base.setdefault("tune", cpu)
        print(f"  {label:28s} {wall:7.2f} s wall ({cpu:6.2f} s CPU, {base['tune'] / cpu:4.1f}x)   best J "
              f"{res.best_cost:.7f}   {res.evaluations} evaluations")
    res = tuned["numpy loop, rk4 dt 0.1 ms"]
    prob = OdeProblem(_spec("rk4"))
    x = np.asarray(res.ga.best_x, dtype=float)
    fis_spec = prob.to_fis_spec(x)
    scales = {k: float(v[0]) for k, v in prob.genome.scales(x[None]).items()}
    j_ref, per_ref = reference_cost(_spec("rk4"), fis_spec, scales)
    print(f"accuracy on the tuned controller of the numpy run (scales {scales}):")
    print(f"  reference solve_ivp DOP853 1e-12         J {j_ref:.10f}")
    for label, engine, method in paths:
        j, per = _engine_cost(_spec(method), engine, fis_spec, scales)
        errs = "  ".join(f"{s}: " + ", ".join(f"{k} {abs(per[s][k] - per_ref[s][k]):.1e}" for k in per[s])
                         for s in per)
        print(f"  {label:38s} J {j:.10f}  |J - J_ref| {abs(j - j_ref):.2e}   ({errs})")


if __name__ == "__main__":
    main()
