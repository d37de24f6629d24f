"""Landings per second: the numpy lockstep reference vs the fused numba kernel, side by side.

    python bench/bench_landing.py [--sizes 1,9,90] [--controllers pid,fuzzy]
    python bench/bench_landing.py --ref 3065a9a [--repeat 3] [--sizes 9,90]
    python bench/bench_landing.py --ref 9177fb9 --compile [--repeat 2]

N runs = (kind, seed) scenarios over static / moving / uncertain; the kernel's compile time (first call, or
numba's on-disk cache) is excluded by a warm-up call and reported separately. With ``--ref COMMIT`` the fused
kernel's times (best of ``--best`` calls per size and controller, in a fresh process per tree and repetition)
are measured on this tree and on that commit side by side (``bench/reftree.py``), with the ratio this / ref;
those figures are process CPU time (the machine is shared) with ``--threads`` numba threads (default 1).
With ``--compile`` it measures instead the cold compile of ``gfstool simulate specs/landing.yaml --json`` on
both trees: per repetition and tree a cold process (empty ``GFSTOOL_CACHE_DIR`` and ``NUMBA_CACHE_DIR``) and a
warm one (the same caches, filled), process CPU (user + sys) each; compile = cold - warm.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

try:
    from gfstool.cases.landing.sim import LandingConfig, simulate
except ImportError:  # a --ref tree from before the landing package moved under gfstool/cases/
    from gfstool.landing.sim import LandingConfig, simulate  # type: ignore[no-redef]


def scen(n: int) -> list[tuple[str, int]]:
    kinds = ("static", "moving", "uncertain")
    return [(kinds[i % 3], 1000 + i) for i in range(n)]


def timed(cfg, ctl, sc, backend, theta=None, clock=time.perf_counter) -> tuple[float, float]:
    t0 = clock()
    res = simulate(cfg, ctl, sc, theta=theta, backend=backend)
    dt = clock() - t0
    flight = np.nanmean(np.where(res.metrics["landed"], res.metrics["time"], 90.0))
    return dt, flight


def _child(cfg, args) -> None:
    """One process of a --ref comparison: warm up, then the best of --best fused-kernel calls per size (JSON)."""
    simulate(cfg, "fuzzy", scen(1), backend="fast")
    simulate(cfg, "pid", scen(1), backend="fast")
    out = {}
    for ctl in args.controllers.split(","):
        for n in (int(s) for s in args.sizes.split(",")):
            out[f"{ctl} N={n} fast cpu s"] = min(timed(cfg, ctl, scen(n), "fast", clock=time.process_time)[0]
                                                 for _ in range(args.best))
    print(json.dumps(out))


def _cpu_run(tree, cache) -> float:
    """CPU s (user + sys) of one ``gfstool simulate specs/landing.yaml --json`` process in ``tree``."""
    import resource
    import subprocess

    env = dict(os.environ, PYTHONPATH=str(tree), GFSTOOL_CACHE_DIR=str(cache), NUMBA_CACHE_DIR=str(cache / "numba"))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run([sys.executable, "-m", "gfstool", "simulate", "specs/landing.yaml", "--json"], cwd=tree,
                          env=env, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: gfstool simulate failed:\n{proc.stderr[-3000:]}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def compile_side_by_side(ref: str, repeat: int) -> None:
    """Cold and warm CPU s of ``gfstool simulate specs/landing.yaml`` on ``ref`` and this tree, interleaved."""
    import statistics
    import tempfile
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from reftree import archive_tree

    repo = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory(prefix="gfs-bench-landing-") as tmp:
        trees = {f"ref {ref}": archive_tree(ref, Path(tmp)), "this tree": repo}
        got: dict[str, list[tuple[float, float]]] = {k: [] for k in trees}
        print(f"cold / warm gfstool simulate specs/landing.yaml, {repeat} repetitions per tree, interleaved; "
              f"load average {os.getloadavg()[0]:.1f}", flush=True)
        for rep in range(repeat):
            for name, tree in trees.items():
                cache = Path(tmp) / f"cache-{rep}-{name.replace(' ', '_')}"
                cold = _cpu_run(tree, cache)
                warm = _cpu_run(tree, cache)
                got[name].append((cold, warm))
                print(f"  {rep + 1:>2} {name:>16}: cold {cold:.1f} CPU s, warm {warm:.1f} CPU s, compile "
                      f"{cold - warm:.1f} CPU s", flush=True)
        comp = {k: [c - w for c, w in v] for k, v in got.items()}
        for k, v in comp.items():
            print(f"{k:>16}: compile CPU s min {min(v):.1f} median {statistics.median(v):.1f} max {max(v):.1f}; "
                  f"warm median {statistics.median(w for _, w in got[k]):.1f}")
        (_, r), (_, t) = comp.items()
        print(f"this / ref (median compile): {statistics.median(t) / statistics.median(r):.3f}; load average now "
              f"{os.getloadavg()[0]:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1,9,90")
    ap.add_argument("--controllers", default="pid,fuzzy")
    ap.add_argument("--numpy-max", type=int, default=30, help="largest N run on the (slow) numpy path")
    ap.add_argument("--ref", help="also measure the fused kernel on this commit, side by side")
    ap.add_argument("--repeat", type=int, default=3, help="with --ref: processes per tree")
    ap.add_argument("--best", type=int, default=3, help="with --ref: calls per size, the fastest counts")
    ap.add_argument("--threads", type=int, default=1, help="with --ref: numba threads per process")
    ap.add_argument("--compile", action="store_true", help="with --ref: cold compile of simulate specs/landing.yaml")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.ref and args.compile:
        compile_side_by_side(args.ref, args.repeat)
        return
    if args.ref:
        os.environ["NUMBA_NUM_THREADS"] = str(args.threads)  # inherited by both trees' processes
        sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
        from reftree import side_by_side

        side_by_side(__file__, args.ref, ["--sizes", args.sizes, "--controllers", args.controllers, "--best",
                                          str(args.best)], args.repeat)
        return
    cfg = LandingConfig()
    if args.child:
        _child(cfg, args)
        return
    t0 = time.perf_counter()
    simulate(cfg, "fuzzy", scen(1), backend="fast")
    simulate(cfg, "pid", scen(1), backend="fast")
    print(f"kernel warm-up (compile or cache load): {time.perf_counter() - t0:.1f} s")
    print(f"{'controller':>10} {'N':>5} {'flight s':>9} {'numpy s':>9} {'numpy/s':>9} {'fast s':>8} {'fast/s':>9} "
          f"{'speed-up':>8}")
    for ctl in args.controllers.split(","):
        for n in (int(s) for s in args.sizes.split(",")):
            sc = scen(n)
            tf, flight = timed(cfg, ctl, sc, "fast")
            if n <= args.numpy_max:
                tn, _ = timed(cfg, ctl, sc, "numpy")
                ns, nr, su = f"{tn:9.2f}", f"{n / tn:9.2f}", f"{tn / tf:7.0f}x"
            else:
                ns = nr = su = f"{'-':>9}"
            print(f"{ctl:>10} {n:5d} {flight:9.1f} {ns} {nr} {tf:8.3f} {n / tf:9.1f} {su:>8}")


if __name__ == "__main__":
    main()
