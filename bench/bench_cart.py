"""Two-cart closed loop: numpy/scipy reference vs the numba fast path (full horizon and linearised tail), and
the wall time of a full ``gfstool tune specs/cart.yaml`` (20 x 50, compile or cache load included).

    python bench/bench_cart.py [--P 20] [--reference-runs 1] [--repeat 3] [--tail-check 200] [--no-tune]
    python bench/bench_cart.py --ref 9177fb9 [--repeat 5] [--best 3] [--P 20]

- closed-loop runs/s for P copies of the hand-tuned FIS (every run full length) and P random genomes of the
  7-gene template (many breach and stop early, as in a GA population), for the reference (scipy DOP853 +
  numpy FIS), the fast path as plain DOP853 over the whole horizon, with the exact hold, and with the exact
  hold and the linearised tail (the spec's setting);
- the check: J of the spec's setting (exact hold + linear tail) and of plain DOP853 over the whole horizon for
  ``--tail-check`` random genomes and the seed: largest difference, breach decisions equal (against DOP853
  at rtol 1e-12 see tests/cases/cart/test_cart.py and docs/cart.md);
- the tune: ``gfstool tune specs/cart.yaml`` in a fresh process (so import, kernel load or compilation,
  and the run itself), wall time and best J.
Wall times on a shared machine include waiting for a core; process CPU time is printed beside them.

With ``--ref COMMIT``: the fast path's closed loop on this tree and on the commit side by side, a fresh process
per tree and repetition, the trees interleaved (``bench/reftree.py``), one numba thread, kernels compiled or
loaded before the clock: process CPU of one evaluation of the P random genomes and of the P seed genomes with
the spec's setting and with plain DOP853 (best of ``--best``); per key the min / median / max over the
repetitions of the ratio this / ref (each repetition's pair ran back to back).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

REPO = Path(__file__).resolve().parents[1]
#: a --child process runs on the tree its PYTHONPATH names (this one or the reference)
if "--child" not in sys.argv:
    sys.path.insert(0, str(REPO))
sys.path.insert(1, str(Path(__file__).resolve().parent))

from gfstool.cases.cart import evaluate_cart  # noqa: E402
from gfstool.experiment import load_experiment  # noqa: E402
from gfstool.fis.compiled import FisParams  # noqa: E402

SPEC = REPO / "specs" / "cart.yaml"


def _timed(fn, repeat):
    best_wall, best_cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best_wall = min(best_wall, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best_wall, best_cpu, out


def _child(args) -> None:
    """One process of --ref: best-of-``--best`` process CPU of the fast path's evaluations (one JSON line)."""
    problem = load_experiment(str(SPEC)).load_case().problem()
    g = problem.genome
    case_tail = problem.case
    case_full = case_tail.with_sim(tail="none", exact_hold=False)
    X_hand = np.repeat(problem.initial(), args.P, axis=0)
    X_rand = problem.repair(problem.space.sample(np.random.default_rng(0), args.P))
    out = {}
    for label, X in (("random", X_rand), ("seed", X_hand)):
        params = g.decode(X)
        for path, case in (("spec", case_tail), ("plain", case_full)):
            evaluate_cart(g.compiled, params, case)  # compile or load the kernel
            _, cpu, m = _timed(lambda: evaluate_cart(g.compiled, params, case), args.best)
            out[f"{label} {path} cpu s"] = cpu
            out[f"{label} {path} J sum"] = float(np.nansum(m["J"]))
    print(json.dumps(out))


def _side_by_side(args) -> None:
    """--ref: the trees interleaved, ratios per repetition (see the module docstring)."""
    from reftree import _child as run_child

    os.environ["NUMBA_NUM_THREADS"] = "1"
    with tempfile.TemporaryDirectory(prefix="gfs-bench-ref-") as tmp:
        ref_tree = Path(tmp) / "ref"
        ref_tree.mkdir()
        archive = subprocess.run(["git", "-C", str(REPO), "archive", args.ref], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(ref_tree)], input=archive.stdout, check=True)
        print(f"bench_cart.py --ref {args.ref}: {args.repeat} repetitions per tree, interleaved, P {args.P}, best of "
              f"{args.best}; load average {os.getloadavg()[0]:.1f}", flush=True)
        rows = []
        for rep in range(args.repeat):
            got = {}
            for name, tree in (("ref", ref_tree), ("this", REPO)):
                got[name] = run_child(Path(__file__).resolve(), tree, ["--P", str(args.P), "--best", str(args.best)],
                                      Path(tmp) / f"cache-{name}")
                print(f"  {rep + 1} {name}: " + ", ".join(f"{k} {v:.4g}" for k, v in got[name].items()
                                                         if k.endswith("cpu s")), flush=True)
            rows.append(got)
    print(f"process CPU s, median over {args.repeat}; ratio this / ref {args.ref}: min / median / max")
    for key in rows[0]["this"]:
        if not key.endswith("cpu s"):
            continue
        ref = [r["ref"][key] for r in rows]
        this = [r["this"][key] for r in rows]
        ratio = sorted(t / r for t, r in zip(this, ref))
        same = all(r["ref"][key.replace("cpu s", "J sum")] == r["this"][key.replace("cpu s", "J sum")]
                   for r in rows)
        print(f"  {key:22s} ref {statistics.median(ref):8.4f}  this {statistics.median(this):8.4f}   ratio "
              f"{ratio[0]:.3f} / {statistics.median(ratio):.3f} / {ratio[-1]:.3f}   sum of J equal: {same}")
    print(f"load average now {os.getloadavg()[0]:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--P", type=int, default=20)
    ap.add_argument("--reference-runs", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3, help="timings per path (with --ref: processes per tree)")
    ap.add_argument("--tail-check", type=int, default=200)
    ap.add_argument("--no-tune", action="store_true")
    ap.add_argument("--ref", help="time the fast path on this commit too, side by side (process CPU)")
    ap.add_argument("--best", type=int, default=3, help="with --ref: evaluations timed per path, the fastest counts")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args)
        return
    if args.ref:
        _side_by_side(args)
        return
    study = load_experiment(str(SPEC)).load_case()
    problem = study.problem()
    g = problem.genome
    case_tail = problem.case  # the spec's setting: exact hold + linear tail
    case_full = case_tail.with_sim(tail="none", exact_hold=False)  # plain DOP853 over the whole horizon
    case_hold = case_tail.with_sim(tail="none")
    print(f"two-cart closed loop, {case_tail.sim.method} rtol {case_tail.sim.rtol:g} atol {case_tail.sim.atol:g}, "
          f"horizon {case_tail.sim.horizon(case_tail.plant):g} s; numba threads {numba.get_num_threads()}, "
          f"cpus {os.cpu_count()}, load {os.getloadavg()[0]:.1f}")
    t0 = time.perf_counter()
    evaluate_cart(g.compiled, g.decode(problem.initial()), case_tail)
    print(f"fast: first call (kernel from the disk cache, or compiled) {time.perf_counter() - t0:.1f} s")
    rng = np.random.default_rng(0)
    X_hand = np.repeat(problem.initial(), args.P, axis=0)
    X_rand = problem.repair(problem.space.sample(rng, args.P))
    pops = (("seed genome x P (full length)", X_hand), ("random genomes (GA-like, many breach)", X_rand))
    print(f"{'population':40s} {'path':24s} {'wall s':>8s} {'cpu s':>7s} {'runs/s':>8s} {'rhs evals/run':>14s} "
          f"{'1000 runs':>10s}")
    for label, X in pops:
        params = g.decode(X)
        for path, case in (("fast, plain DOP853", case_full), ("fast, exact hold", case_hold),
                           ("fast, hold + tail (spec)", case_tail)):
            wall, cpu, m = _timed(lambda: evaluate_cart(g.compiled, params, case), args.repeat)
            print(f"{label:40s} {path:24s} {wall:8.3f} {cpu:7.3f} {args.P / wall:8.1f} {np.mean(m['nfev']):14.0f} "
                  f"{1000 * wall / args.P:9.1f}s")
        if args.reference_runs > 0:
            k = args.reference_runs
            sub = FisParams(params.in_params[:k], params.out_params[:k], params.cons[:k])
            wall, cpu, r = _timed(lambda: evaluate_cart(g.compiled, sub, case_full, backend="reference"), 1)
            mf = evaluate_cart(g.compiled, sub, case_tail)
            print(f"{label:40s} {'reference (scipy)':24s} {wall:8.3f} {cpu:7.3f} {k / wall:8.3f} {'':14s} "
                  f"{1000 * wall / k / 3600:8.1f} h   |J fast(tail) - J ref| = "
                  f"{np.nanmax(np.abs(np.where(np.isfinite(r['J']), r['J'] - mf['J'], 0.0))):.1e}")
    if args.tail_check > 0:
        X = np.vstack([problem.initial(), problem.repair(problem.space.sample(rng, args.tail_check))])
        params = g.decode(X)
        a = evaluate_cart(g.compiled, params, case_full)
        b = evaluate_cart(g.compiled, params, case_tail)
        ok = np.isfinite(a["J"])
        dj = np.abs(a["J"][ok] - b["J"][ok])
        print(f"check, {len(X)} genomes ({ok.sum()} finite J): max |J_spec - J_plain| {dj.max():.2e}, "
              f"median {np.median(dj):.1e}; breach decisions equal: {bool((a['breach'] == b['breach']).all())}; "
              f"max |t_f| diff {np.max(np.abs(a['t_f'][ok] - b['t_f'][ok])):.1e} s; rhs evaluations "
              f"{b['nfev'].sum() / a['nfev'].sum():.2f} of full")
    if not args.no_tune:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            p = subprocess.run([sys.executable, "-m", "gfstool", "tune", str(SPEC), "-o", f"{tmp}/run", "--json"],
                               capture_output=True, text=True, cwd=tmp)
            wall = time.perf_counter() - t0
            if p.returncode != 0:
                print("tune failed:", p.stderr.strip().splitlines()[-1:])
                return
            d = json.loads(p.stdout)
            print(f"tune: gfstool tune specs/cart.yaml (20 x 50, {d['evaluations']} evaluations) in a fresh process: "
                  f"{wall:.1f} s wall (run itself {d['wall_s']:.1f} s); best J {d['best_cost']:.7f}; "
                  f"load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
