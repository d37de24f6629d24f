"""Closed-loop two-cart simulations per second, numpy/scipy reference vs the numba fast path.

    python bench/bench_cart.py [--P 20] [--reference-runs 1] [--method dop853]

Prints sims/s for a population of P hand-tuned-FIS variants (each individual's MFs jittered, so the runs
differ) and the projected wall time of a 20 x 50 tune (1000 simulations of the full horizon). Also prints
process CPU time: on a shared machine wall time includes waiting for a core.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numba
import numpy as np

from gfstool.cases.cart import evaluate_cart, load_cart_case
from gfstool.fis import compile_fis
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import load_yaml

REPO = Path(__file__).resolve().parents[1]


def population(c, P: int, seed: int = 0):
    """P variants of the hand-tuned FIS: position/velocity MF corners moved a little (sorted, in range)."""
    params = c.params(P)
    rng = np.random.default_rng(seed)
    ip = params.in_params
    ip[1:, 0, 2:4] += rng.uniform(-0.5, 0.5, (P - 1, 1))  # Far/Close boundary (center)
    ip[1:, 1, 0:2] = ip[1:, 0, 2:4]
    ip[1:, 4, [0, 2]] *= rng.uniform(0.5, 2.0, (P - 1, 1))  # Zero velocity base
    return params


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--P", type=int, default=20)
    ap.add_argument("--reference-runs", type=int, default=1)
    ap.add_argument("--method", default="dop853")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    data, lines = load_yaml(REPO / "specs" / "cart_fis.yaml")
    c = compile_fis(validate(FisSpec, data["fis"], lines, ("fis",)))
    case = load_cart_case(REPO / "specs" / "cart_plant.yaml").with_sim(method=args.method)
    params = population(c, args.P)
    print(f"two-cart closed loop, method {case.sim.method}, rtol {case.sim.rtol:g}, atol {case.sim.atol:g}, "
          f"horizon {case.sim.horizon(case.plant):g} s; numba threads {numba.get_num_threads()}, "
          f"cpus {os.cpu_count()}, load {os.getloadavg()[0]:.1f}")
    t0 = time.perf_counter()
    evaluate_cart(c, c.params(1), case)
    print(f"fast: first call (compilation) {time.perf_counter() - t0:.1f} s")
    for label, pop in (("hand-tuned x P (every run full length)", c.params(args.P)),
                       ("jittered variants (some breach and stop early)", params)):
        best = np.inf
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            m = evaluate_cart(c, pop, case)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            best = min(best, wall)
            print(f"fast, {label}: P={args.P}: {wall:.3f} s wall, {cpu:.3f} s cpu -> {args.P / wall:.1f} sims/s "
                  f"({np.mean(m['nfev']):.0f} rhs evaluations per run, {int(m['breach'].sum())} breached)")
        print(f"fast, {label}: projected 20 x 50 tune (1000 runs): {1000 / (args.P / best):.1f} s wall")
    m = evaluate_cart(c, params, case)
    print(f"fast: hand-tuned J {m['J'][0]:.6f}, t_f {m['t_f'][0]:.4f} s, x2(500) {m['x2_final'][0]:.6f} m")
    if args.reference_runs > 0:
        sub = type(params)(params.in_params[:args.reference_runs], params.out_params[:args.reference_runs],
                           params.cons[:args.reference_runs])
        t0, c0 = time.perf_counter(), time.process_time()
        r = evaluate_cart(c, sub, case, backend="reference")
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        rate = args.reference_runs / wall
        print(f"reference (scipy {case.sim.method.upper()} + numpy FIS): {args.reference_runs} run(s) "
              f"{wall:.1f} s wall, {cpu:.1f} s cpu -> {rate:.3f} sims/s; projected 20 x 50 tune "
              f"{1000 / rate / 3600:.1f} h")
        print(f"reference: hand-tuned J {r['J'][0]:.6f}, t_f {r['t_f'][0]:.4f} s; |fast - reference| J "
              f"{abs(r['J'][0] - m['J'][0]):.2e}")


if __name__ == "__main__":
    main()
