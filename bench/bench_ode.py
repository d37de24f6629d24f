"""Your own ODE plant (``case: ode``): the numpy fixed-step loop (gfstool.sim.lockstep, the engine before) vs the
compiled engine (gfstool.sim.ode_engine), side by side in one run, on ``examples/dc_motor.yaml``.

    python bench/bench_ode.py [--repeat 3] [--no-tune]
    python bench/bench_ode.py --ref 5a02cb4 [--repeat 3]

With ``--ref COMMIT``: ``gfstool tune examples/dc_motor.yaml`` (seed 1, 20 x 20, the tune loop of run_tune
without the after-tune report, kernels compiled or loaded by a one-generation tune first) in a fresh process
per tree and repetition, the trees interleaved (``bench/reftree.py``), process CPU time with one numba
thread: on the reference tree as it ships (5a02cb4: the numpy RK4 loop), on this tree as it ships and with
``--set sim.method=rk4`` / ``exact``; per key the min / median / max over the repetitions of the ratio
ref / this (each repetition's pair ran back to back), and the best J of each tuned controller against the
solve_ivp reference below.

- population evaluation: 20 random genomes x 2 scenarios (one GA generation), best of ``--repeat``, for the
  numpy RK4 loop and the compiled engine with rk4 (the example's method before it shipped exact), dop853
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
import inspect
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

REPO = Path(__file__).resolve().parents[1]
#: a --child process runs on the tree its PYTHONPATH names (this one or the reference), its own example
CHILD = "--child" in sys.argv
if not CHILD:
    sys.path.insert(0, str(REPO))
sys.path.insert(1, str(Path(__file__).resolve().parent))

from gfstool.experiment import load_experiment  # noqa: E402

if not CHILD:
    from gfstool.cases.ode import study as ode_case  # noqa: E402
    from gfstool.cases.ode.model import OdeLoop  # noqa: E402
    from gfstool.cases.ode.study import OdeProblem, load_case  # noqa: E402
    from gfstool.fis import evaluate  # noqa: E402
    from gfstool.fis.compiled import compile_fis  # noqa: E402

SPEC = (Path.cwd() if CHILD else REPO) / "examples" / "dc_motor.yaml"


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
    return case.spec.model_copy(update={"sim": case.spec.sim.model_copy(update={"method": method})})


def _tune(engine: str, method: str):
    """A full tune in-process; the problem's loop is the given engine (the benchmark's switch)."""
    from gfstool.tune import run_tune

    exp = load_experiment(str(SPEC))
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


def _child_tune() -> None:
    """One process of ``--ref``: the tune's CPU time and best genome as shipped and per method this tree has
    (one JSON line; run on either tree, so only APIs 5a02cb4 already had)."""
    from gfstool.tune import run_tune

    extra = {"after_tune": False} if "after_tune" in inspect.signature(run_tune).parameters else {}
    import importlib.util

    out = {}
    shipped = load_experiment(str(SPEC)).data["sim"].get("method")
    engine = importlib.util.find_spec("gfstool.sim.ode_engine") is not None  # the reference tree has none
    for key, sets in (("shipped", []), ("rk4", ["sim.method=rk4"]), ("exact", ["sim.method=exact"])):
        if key != "shipped" and (not engine or key == shipped):
            continue
        exp = load_experiment(str(SPEC), sets)
        with tempfile.TemporaryDirectory() as d:
            run_tune(exp, f"{d}/warm", generations=1, **extra)  # compile or load the kernels
            c0 = time.process_time()
            res = run_tune(load_experiment(str(SPEC), sets), f"{d}/run", **extra)
            method = exp.data["sim"].get("method") if key == "shipped" else key
            out[key] = {"method": method, "cpu": time.process_time() - c0, "best": float(res.best_cost),
                        "x": [float(v) for v in res.ga.best_x], "evaluations": int(res.evaluations)}
    print(json.dumps(out))


def _side_by_side(ref: str, repeat: int, this_cache: str | None = None) -> None:
    """--ref: the trees interleaved, ratios per repetition (see the module docstring); ``this_cache``: this
    tree's kernel cache (default a fresh one: the warm-up tune compiles, which the clock never sees)."""
    from reftree import _child

    os.environ["NUMBA_NUM_THREADS"] = "1"
    with tempfile.TemporaryDirectory(prefix="gfs-bench-ref-") as tmp:
        ref_tree = Path(tmp) / "ref"
        ref_tree.mkdir()
        archive = subprocess.run(["git", "-C", str(REPO), "archive", ref], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(ref_tree)], input=archive.stdout, check=True)
        print(f"bench_ode.py --ref {ref}: {repeat} repetitions per tree, interleaved; load average "
              f"{os.getloadavg()[0]:.1f}", flush=True)
        rows = []
        for rep in range(repeat):
            got = {}
            for name, tree in (("ref", ref_tree), ("this", REPO)):
                cache = Path(this_cache) if (name == "this" and this_cache) else Path(tmp) / f"cache-{name}"
                got[name] = _child(Path(__file__).resolve(), tree, ["--child"], cache)
                print(f"  {rep + 1} {name}: " + ", ".join(f"{k} {v['cpu']:.3f} s CPU (J {v['best']:.7f})"
                                                         for k, v in got[name].items()), flush=True)
            rows.append(got)
    base = [r["ref"]["shipped"]["cpu"] for r in rows]
    print(f"tune CPU s, median over {repeat}; ratio ref {ref} as shipped / this: min / median / max")
    print(f"  ref {ref} as shipped: {statistics.median(base):.3f} s")
    prob = OdeProblem(_spec("rk4"))
    for key in rows[0]["this"]:
        cpu = [r["this"][key]["cpu"] for r in rows]
        ratio = sorted(b / c for b, c in zip(base, cpu))
        key = f"{key} ({rows[0]['this'][key]['method']})"
        print(f"  this tree, {key:16s}: {statistics.median(cpu):.3f} s   ratio {ratio[0]:.2f} / "
              f"{statistics.median(ratio):.2f} / {ratio[-1]:.2f}")
    print("accuracy: best J of each tune (repetition 1) and the same controller on the solve_ivp reference")
    for tree, key in [("ref", "shipped")] + [("this", k) for k in rows[0]["this"]]:
        got = rows[0][tree][key]
        x = np.asarray(got["x"])
        scales = {k: float(v[0]) for k, v in prob.genome.scales(x[None]).items()}
        j_ref, _ = reference_cost(_spec("rk4"), prob.to_fis_spec(x), scales)
        print(f"  {tree} {key:8s} best J {got['best']:.10f}   reference {j_ref:.10f}   |J - J_ref| "
              f"{abs(got['best'] - j_ref):.2e}   {got['evaluations']} evaluations")
    print(f"load average now {os.getloadavg()[0]:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-tune", action="store_true")
    ap.add_argument("--ref", help="also time the tune on this commit, side by side (process CPU)")
    ap.add_argument("--this-cache", help="with --ref: this tree's kernel cache directory (saves its compile)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child_tune()
        return
    if args.ref:
        _side_by_side(args.ref, args.repeat, args.this_cache)
        return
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
