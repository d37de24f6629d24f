"""F-4 fuzzy-PID tune speed: the numpy-FIS lockstep loop against the fused numba kernel.

    python bench/bench_f4.py [--population 20] [--generations 50] [--numpy-generations 2]
    python bench/bench_f4.py --ref 3065a9a [--repeat 3] [--generations 50]

Prints, side by side, one generation's evaluation time on the approach condition (15 s horizon, dt 0.003 s)
for both engines, then a whole tune of population x generations through ``gfstool.tune.run_tune`` on the
fast path (the numpy tune is extrapolated from --numpy-generations whole generations, or run in full with
--full-numpy). Numba compilation is warmed up first and reported separately. With ``--ref COMMIT`` the fused
kernel's generation (best of ``--best``) and the fast tune are measured on this tree and on that commit side
by side, a fresh process per tree and repetition (``bench/reftree.py``), with the ratio this / ref; those
figures are process CPU time (the machine is shared) with ``--threads`` numba threads (default 1). The tune is
the thesis's problem on both trees (approach only, thesis GA: ``--set ga.thesis=true`` here), split into its
evaluations and the runner's own work, and run twice per process (the second without first-use imports).
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from gfstool.cases.f4 import default_spec_path
from gfstool.experiment import load_experiment
from gfstool.tune import run_tune


#: the thesis's problem (approach only, its GA) on every tree: the shipped spec's training family would make
#: the tune six plants wide (docs/f4.md)
def _child(a) -> None:
    """One process of a --ref comparison: the fast generation (best of --best) and the fast tune (JSON)."""
    exp = load_experiment(str(default_spec_path()), ["settings.engine=fast", "ga.thesis=true"])
    prob = exp.load_case().problem()
    X = prob.repair(prob.space.sample(np.random.default_rng(0), a.population))
    prob.evaluate(X[:1])
    gen = []
    for _ in range(a.best):
        t = time.process_time()
        prob.evaluate(X)
        gen.append(time.process_time() - t)
    with tempfile.TemporaryDirectory() as d:
        # the tune loop only: run_tune's after-tune report (a commit before issue 11 had none in run_tune)
        extra = {"after_tune": False} if "after_tune" in inspect.signature(run_tune).parameters else {}
        sets = ["settings.engine=fast", "ga.thesis=true"]
        try:  # the thesis's one-plant problem (trees before the shipped training family know no ga.thesis)
            exp = load_experiment(str(default_spec_path()), sets)
        except Exception:
            sets = ["settings.engine=fast"]
            exp = load_experiment(str(default_spec_path()), sets)
        spent = _time_evaluations()
        t = time.process_time()
        r = run_tune(exp, f"{d}/fast", seed=a.seed, generations=a.generations, population=a.population, **extra)
        tune_cpu = time.process_time() - t
        first_eval = spent[0]
        # the same tune again in this process: without the modules the first one imported on first use (the
        # formats registry for best.fis, ...), i.e. the runner's own work per tune
        exp = load_experiment(str(default_spec_path()), sets)
        spent[0] = 0.0
        t = time.process_time()
        run_tune(exp, f"{d}/again", seed=a.seed, generations=a.generations, population=a.population, **extra)
        again_cpu = time.process_time() - t
    print(json.dumps({"fast generation cpu s": min(gen), "fast tune cpu s": tune_cpu,
                      "tune evaluations cpu s": first_eval, "tune runner cpu s": tune_cpu - first_eval,
                      "tune again cpu s": again_cpu, "tune again runner cpu s": again_cpu - spent[0],
                      "best cost": r.best_cost}))


def _time_evaluations() -> list[float]:
    """[CPU s]: the process CPU the tune's executors spend in ``map_chunks`` (the population's evaluations),
    accumulated from now on, so that the tune's CPU splits into evaluations and the runner's own work
    (ask/tell, checkpoint, history, best.fis, run.json, the last best's metrics)."""
    from gfstool.ga import executor

    spent = [0.0]
    for cls in {c for c in vars(executor).values() if isinstance(c, type) and hasattr(c, "map_chunks")}:
        def timed(self, *args, _inner=cls.map_chunks, **kw):
            t = time.process_time()
            try:
                return _inner(self, *args, **kw)
            finally:
                spent[0] += time.process_time() - t
        cls.map_chunks = timed
    return spent


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--population", type=int, default=20)
    ap.add_argument("--generations", type=int, default=50)
    ap.add_argument("--numpy-generations", type=int, default=2)
    ap.add_argument("--full-numpy", action="store_true")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--ref", help="also measure the fast path on this commit, side by side")
    ap.add_argument("--repeat", type=int, default=3, help="with --ref: processes per tree")
    ap.add_argument("--best", type=int, default=3, help="with --ref: generations timed, the fastest counts")
    ap.add_argument("--threads", type=int, default=1, help="with --ref: numba threads per process")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    P, G = a.population, a.generations
    if a.ref:
        os.environ["NUMBA_NUM_THREADS"] = str(a.threads)  # inherited by both trees' processes
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from reftree import side_by_side

        side_by_side(__file__, a.ref, ["--population", str(P), "--generations", str(G), "--seed", str(a.seed),
                                       "--best", str(a.best)], a.repeat)
        return
    if a.child:
        _child(a)
        return

    def exp_for(engine: str):
        return load_experiment(str(default_spec_path()), [f"settings.engine={engine}", "ga.thesis=true"])

    case = exp_for("fast").load_case()
    prob = case.problem()
    X = prob.repair(prob.space.sample(np.random.default_rng(0), P))
    t = time.perf_counter()
    prob.evaluate(X[:1])
    compile_s = time.perf_counter() - t
    t = time.perf_counter()
    c_fast = prob.evaluate(X)["cost"]
    fast_gen = time.perf_counter() - t
    prob_np = exp_for("numpy").load_case().problem()
    t = time.perf_counter()
    c_np = prob_np.evaluate(X)["cost"]
    np_gen = time.perf_counter() - t
    same = np.array_equal(np.isfinite(c_np), np.isfinite(c_fast)) and np.allclose(
        c_np[np.isfinite(c_np)], c_fast[np.isfinite(c_fast)], rtol=1e-9)

    with tempfile.TemporaryDirectory() as d:
        r = run_tune(exp_for("fast"), f"{d}/fast", seed=a.seed, generations=G, population=P, after_tune=False)
        fast_tune, fast_best = r.wall_s, r.best_cost
        if a.full_numpy:
            r2 = run_tune(exp_for("numpy"), f"{d}/np", seed=a.seed, generations=G, population=P,
                          after_tune=False)
            np_tune, np_note = r2.wall_s, f"measured, best {r2.best_cost:.4g}"
        else:
            g = a.numpy_generations
            r2 = run_tune(exp_for("numpy"), f"{d}/np", seed=a.seed, generations=g, population=P,
                          after_tune=False)
            np_tune = r2.wall_s / (g + 1) * (G + 1)
            np_note = f"extrapolated from {g + 1} evaluated generations"

    print(f"F-4 fuzzy PID, approach, 15 s horizon, dt 0.003 s (5001 samples), {prob.genome.compiled.n_rules} rules, "
          f"{prob.space.size} genes; numba compile/cache load {compile_s:.2f} s")
    print(f"{'':34s} {'numpy FIS loop':>16s} {'fused kernel':>14s} {'speed-up':>9s}")
    print(f"{'one generation of ' + str(P):34s} {np_gen:14.3f} s {fast_gen:12.3f} s {np_gen / fast_gen:8.0f}x")
    print(f"{f'tune {P} x {G} (run_tune, seed {a.seed})':34s} {np_tune:14.1f} s {fast_tune:12.1f} s "
          f"{np_tune / fast_tune:8.0f}x")
    print(f"numpy tune: {np_note}; fast tune best cost {fast_best:.4g}; costs equal on both engines: {same}")
    print(f"target: tune {P} x {G} under 30 s: {'met' if fast_tune < 30 else 'NOT met'}")


if __name__ == "__main__":
    main()
