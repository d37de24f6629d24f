"""A full closed-loop tune of the cart, gfstool vs the same GA with a peer FIS library in the loop (issue 8, 1(b)).

    python bench/bench_tune_peers.py [--window 5] [--individuals 3] [--repeat 2] [--quick]

1. gfstool: the thesis tune of specs/cart.yaml (20 individuals, 50 bred generations: 870 closed-loop evaluations
   of 500 s each, DOP853 rtol = atol = 1e-10, the numba fast path) run in full and timed: wall time, closed-loop
   evaluations per second, and the total number of right-hand-side (rhs) evaluations the tune needed. The loop is
   run_tune's (ask, evaluate, tell) without the run directory's file writes.
2. Peers: the same continuous-time integration with the FIS evaluated inside the rhs, scipy
   ``solve_ivp(method="DOP853", rtol, atol)`` with
     * scikit-fuzzy ``ControlSystemSimulation.compute`` (one per individual; 1011-point input and 201-point output
       universes, as in bench/bench_fis.py),
     * pyfuzzylite ``Engine.process`` (``Centroid(200)``),
     * gfstool's numpy ``evaluate`` (the reference path, ``gfstool.sim.reference``), for scale.
   A full peer tune would take days, so it is NOT run: each peer integrates a WINDOW of the first --window
   seconds of simulated time for a few individuals (the hand-tuned FIS and members of the tuned population),
   interleaved and repeated; the seconds per rhs evaluation (median) times the rhs evaluations of the gfstool
   tune above (scaled by the ratio of the peer's to gfstool's rhs count over the same window) is the
   EXTRAPOLATED wall time of the full tune, plus one engine build per evaluation. The output says which figures
   are measured and which are extrapolated.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))  # fis_peers: builders of equivalent scikit-fuzzy / pyfuzzylite engines
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_scaling import cart_problem, machine, metrics_fn  # noqa: E402

from gfstool.fis.compiled import FisParams  # noqa: E402
from gfstool.fis.evaluate import evaluate  # noqa: E402


def gfstool_tune(problem, generations: int, population: int, seed: int):
    """The tune loop; returns (wall s, cpu s, evaluations, total nfev, final population X, best cost)."""
    from gfstool.experiment import load_experiment
    from gfstool.ga.engine import GeneticAlgorithm
    from gfstool.spec.base import validate
    from gfstool.spec.ga import GaSpec

    exp = load_experiment(str(REPO / "specs" / "cart.yaml"))
    data = dict(exp.data.get("ga") or {})
    data["termination"] = {**(data.get("termination") or {}), "generations": generations}
    if population != data.get("population", 20):
        data["population"] = population
        data.pop("composition", None)
    data["seed"] = seed
    spec = validate(GaSpec, data, exp.lines, ("ga",))
    ga = GeneticAlgorithm(problem.space, spec, repair=problem.repair, initial=problem.initial())
    fn = metrics_fn(problem)
    nfev = 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    while not ga.done:
        X = ga.ask()
        m = fn(X)
        nfev += float(np.sum(m["nfev"]))
        ga.tell(m["J"] if "J" in m else m["cost"])
    return (time.perf_counter() - t0, time.process_time() - c0, ga.evaluations, nfev, ga.population.copy(),
            ga.best_cost)


# ------------------------------------------------------------------------------------------------ peer loops
class PeerLoop:
    """The closed loop ``dx/dt = f(x, sat(FIS(x2, v2)))`` for solve_ivp, with one peer engine."""

    def __init__(self, tool: str, fis_spec, compiled, params1: FisParams, plant, in_idx, out_idx):
        import fis_peers

        self.tool, self.plant = tool, plant
        self.in_idx, self.out_idx = list(in_idx), list(out_idx)
        self.pp = np.asarray(plant.params, float)
        self.nan_outputs = 0
        t0 = time.perf_counter()
        if tool == "scikit-fuzzy":
            from skfuzzy import control as ctrl

            system = fis_peers.to_skfuzzy(fis_spec, n_universe=201, n_input_universe=1011)
            self.sim = ctrl.ControlSystemSimulation(system, clip_to_bounds=True, cache=False)
            self.names = [v.name for v in fis_spec.inputs]
            self.out_name = fis_spec.outputs[0].name
            self.default = float(fis_spec.outputs[0].default_value)
            self.u_of = self._sk
        elif tool == "pyfuzzylite":
            self.eng = fis_peers.to_fuzzylite(fis_spec, resolution=200)
            self.iv = [self.eng.input_variable(v.name) for v in fis_spec.inputs]
            self.ov = self.eng.output_variable(fis_spec.outputs[0].name)
            self.default = float(fis_spec.outputs[0].default_value)
            self.u_of = self._fl
        else:  # gfstool numpy evaluate (what gfstool.sim.reference does)
            self.compiled, self.params1 = compiled, params1
            self.u_of = self._np
        self.build_s = time.perf_counter() - t0
        self.u_lo, self.u_hi = float(plant.u_lo[0]), float(plant.u_hi[0])

    def _sk(self, z):
        for name, v in zip(self.names, z):
            self.sim.input[name] = float(v)
        try:
            self.sim.compute()
            return float(self.sim.output[self.out_name])
        except (ValueError, AssertionError, KeyError):  # nothing fired: the output's default
            self.nan_outputs += 1
            return self.default

    def _fl(self, z):
        for iv, v in zip(self.iv, z):
            iv.value = float(v)
        self.eng.process()
        y = float(np.asarray(self.ov.value, dtype=float).reshape(-1)[0])
        if math.isnan(y):
            self.nan_outputs += 1
            return self.default
        return y

    def _np(self, z):
        return float(evaluate(self.compiled, self.params1, np.asarray(z, float)[None, None])[0, 0, 0])

    def rhs(self, t, y):
        u = min(max(self.u_of(y[self.in_idx]), self.u_lo), self.u_hi)
        return self.plant.rhs_numpy(t, y[None], np.array([[u]]), self.pp)[0]


def run_window(loop: PeerLoop, x0, window: float, sim):
    t0 = time.perf_counter()
    sol = solve_ivp(loop.rhs, (0.0, window), np.asarray(x0, float), method="DOP853", rtol=sim.rtol, atol=sim.atol)
    return time.perf_counter() - t0, int(sol.nfev), sol.y[:, -1].copy(), int(sol.status)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--window", type=float, default=5.0, help="simulated seconds each peer integrates")
    ap.add_argument("--individuals", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--generations", type=int, default=50)
    ap.add_argument("--population", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tools", default="scikit-fuzzy,pyfuzzylite,gfstool-numpy")
    ap.add_argument("--quick", action="store_true", help="smoke run: 2 generations, 1 s window, 2 individuals")
    args = ap.parse_args()
    if args.quick:
        args.generations, args.window, args.individuals, args.repeat = 2, 1.0, 2, 1
    print(f"machine: {machine()}")
    problem, label = cart_problem()
    case = problem.case
    T = case.sim.horizon(case.plant)
    print(f"problem: {label}; horizon {T:g} s; DOP853 rtol {case.sim.rtol:g} atol {case.sim.atol:g}")

    t0 = time.perf_counter()
    metrics_fn(problem)(problem.repair(problem.space.sample(np.random.default_rng(0), 2)))
    print(f"gfstool warm-up (numba compilation or on-disk cache load): {time.perf_counter() - t0:.1f} s")
    wall, cpu, n_eval, nfev_tune, X_final, best = gfstool_tune(problem, args.generations, args.population,
                                                               args.seed)
    print(f"\nMEASURED gfstool tune {args.population} x {args.generations}: {n_eval} closed-loop evaluations of "
          f"{T:g} s in {wall:.1f} s wall ({cpu:.1f} s cpu): {n_eval / wall:.1f} evaluations/s; best J {best:.6f}; "
          f"{nfev_tune:.3g} rhs evaluations in all ({nfev_tune / n_eval:.0f} per evaluation), "
          f"{1e9 * wall / nfev_tune:.0f} ns wall per rhs evaluation")

    # individuals for the window: the hand-tuned genome and members of the tuned population
    X = np.vstack([problem.initial(), X_final])[:args.individuals]
    genome = problem.genome
    params = genome.decode(X)
    specs = [genome.to_fis_spec(x) for x in X]
    from gfstool.sim.closed_loop import Wiring

    wiring = Wiring.by_name(genome.compiled, case.plant, case.cost.inputs, case.cost.outputs)
    win_case = case.with_sim(t_end=args.window)
    from gfstool.cases.cart import evaluate_cart

    stop_off = type(win_case)(win_case.spec, win_case.plant, win_case.sim,
                              win_case.cost.model_copy(update={"stop_on_breach": False}))
    fast = evaluate_cart(genome.compiled, params, stop_off)
    from gfstool.sim.closed_loop import simulate

    fast_state = simulate(genome.compiled, params, case.plant, win_case.sim, wiring).x_final
    tools = args.tools.split(",")
    res: dict[str, list] = {t: [] for t in tools}
    builds: dict[str, list] = {t: [] for t in tools}
    for rep in range(args.repeat):
        for i in range(len(X)):
            p1 = FisParams(params.in_params[i:i + 1], params.out_params[i:i + 1], params.cons[i:i + 1])
            for tool in tools:
                loop = PeerLoop(tool, specs[i], genome.compiled, p1, case.plant, wiring.in_idx, wiring.out_idx)
                builds[tool].append(loop.build_s)
                w, nf, y_end, st = run_window(loop, case.plant.x0, args.window, case.sim)
                res[tool].append((w, nf, int(fast["nfev"][i]), float(np.max(np.abs(y_end - fast_state[i]))),
                                  loop.nan_outputs, st))
        print(f"  window repeat {rep + 1}/{args.repeat} done, load {__import__('os').getloadavg()[0]:.1f}")

    print(f"\n### Full cart tune ({args.population} x {args.generations}, {n_eval} evaluations of {T:g} s): "
          "gfstool measured, peers EXTRAPOLATED")
    print(f"(peers timed on the first {args.window:g} s of simulated time of {len(X)} individuals x {args.repeat} "
          "repeats, interleaved; extrapolated = median s per rhs evaluation x the gfstool tune's rhs evaluations "
          "x the peer/gfstool rhs-count ratio over the window + one engine build per evaluation; single process)")
    print("| FIS in the loop | integrator | s per rhs eval | rhs count vs gfstool (window) | tune wall | "
          "evaluations/s | ratio to gfstool | basis |")
    print("|---|---|---:|---:|---:|---:|---:|---|")
    print(f"| gfstool numba (`evaluate_cart`) | numba DOP853 (scipy's, step for step) | {wall / nfev_tune:.2e} | 1 | "
          f"{wall:.1f} s | {n_eval / wall:.1f} | 1 | measured, full tune |")
    names = {"scikit-fuzzy": "scikit-fuzzy ControlSystemSimulation", "pyfuzzylite": "pyfuzzylite Engine.process",
             "gfstool-numpy": "gfstool numpy `evaluate` (reference path)"}
    for tool in tools:
        r = res[tool]
        s_rhs = statistics.median(x[0] / x[1] for x in r)
        ratio_n = statistics.median(x[1] / x[2] for x in r)
        b = statistics.median(builds[tool])
        est = s_rhs * nfev_tune * ratio_n + b * n_eval
        est_s = f"{est / 3600:.1f} h" if est > 3600 else f"{est:.0f} s"
        print(f"| {names[tool]} | scipy solve_ivp DOP853 | {s_rhs:.2e} | {ratio_n:.2f} | {est_s} | "
              f"{n_eval / est:.4f} | {est / wall:,.0f} | extrapolated from {len(r)} windows of {args.window:g} s |")
    print("\nwindow detail (per run: wall s, peer nfev, gfstool nfev, max |state - gfstool| at the window end, "
          "no-fire fallbacks, solver status):")
    for tool in tools:
        r = res[tool]
        print(f"  {tool}: " + "; ".join(f"{w:.2f} s {nf}/{nff} d={d:.1e} nf={k} st={st}" for w, nf, nff, d, k, st in r)
              + f"; engine build median {1000 * statistics.median(builds[tool]):.1f} ms")
    print(f"\nmachine at the end: {machine()}")


if __name__ == "__main__":
    main()
