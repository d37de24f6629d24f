"""Landings per second: the numpy lockstep reference vs the fused numba kernel, side by side.

    python bench/bench_landing.py [--sizes 1,9,90] [--controllers pid,fuzzy]
    python bench/bench_landing.py --ref 3065a9a [--repeat 3] [--sizes 9,90]
    python bench/bench_landing.py --ref 9177fb9 --compile [--repeat 2]
    python bench/bench_landing.py --ref e73cb5e --inprocess [--rounds 15] [--sizes 30] [--kernels a.py,b.py]

N runs = (kind, seed) scenarios over static / moving / uncertain; the kernel's compile time (first call, or
numba's on-disk cache) is excluded by a warm-up call and reported separately. With ``--ref COMMIT`` the fused
kernel's times (best of ``--best`` calls per size and controller, in a fresh process per tree and repetition)
are measured on this tree and on that commit side by side (``bench/reftree.py``), with the ratio this / ref;
those figures are process CPU time (the machine is shared) with ``--threads`` numba threads (default 1).
With ``--compile`` it measures instead the cold compile of ``gfstool simulate specs/landing.yaml --json`` on
both trees: per repetition and tree a cold process (empty ``GFSTOOL_CACHE_DIR`` and ``NUMBA_CACHE_DIR``) and a
warm one (the same caches, filled), process CPU (user + sys) each; compile = cold - warm.
With ``--inprocess`` the kernels are compared inside one process instead: ``kernel.py`` of the reference commit
(``git show``), of this tree and of any ``--kernels`` files are loaded as separate modules, fed the same
``run_batch`` inputs (captured from this tree's ``simulate``), checked to give byte-identical outputs, and timed
in ``--rounds`` interleaved rounds (process CPU, one numba thread; the order alternates per round). The ratio
per round (this / ref, same round) is the figure: between processes the shared machine moves a median by up to
25 %, inside one process the reference against itself stays within 1 %. It needs a reference kernel with this
tree's ``run_batch`` signature and ``kernel_types``.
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


def _load_kernel(path, name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def _capture_inputs(cfg, ctl: str, n: int) -> tuple:
    """The arguments this tree's ``simulate`` passes to ``kernel.run_batch`` for n scenarios."""
    from gfstool.cases.landing import kernel

    got = []
    orig = kernel.run_batch
    kernel.run_batch = lambda *a: (got.append(a), orig(*a))[1]
    try:
        simulate(cfg, ctl, scen(n), backend="fast")
    finally:
        kernel.run_batch = orig
    return got[0]


def _call(mod, args) -> tuple[float, tuple]:
    """One ``mod.run_batch`` on fresh outputs shaped like ``args``'s -> (process CPU s, outputs)."""
    *head, out = args
    fresh = type(out)(*(np.zeros_like(a) for a in out))
    t0 = time.process_time()
    mod.run_batch(*head, fresh)
    return time.process_time() - t0, fresh


def inprocess(cfg, ref: str, rounds: int, sizes: list[int], controllers: list[str], extra: list[str]) -> None:
    """Kernels of ``ref``, this tree and ``extra`` files in one process, interleaved rounds (``--inprocess``)."""
    import hashlib
    import statistics
    import subprocess
    import tempfile
    from pathlib import Path

    import numba

    repo = Path(__file__).resolve().parents[1]
    rel = "gfstool/cases/landing/kernel.py"
    tmp = Path(tempfile.gettempdir()) / "gfs-bench-inproc"  # a fixed path: numba's cache of the ref kernel is reused
    tmp.mkdir(exist_ok=True)
    ref_file = tmp / f"kernel_{ref}.py"
    text = subprocess.run(["git", "-C", str(repo), "show", f"{ref}:{rel}"], capture_output=True, text=True,
                          check=True).stdout
    if not ref_file.exists() or ref_file.read_text() != text:  # an unchanged file keeps its stamp (numba's cache)
        ref_file.write_text(text)
    files = [ref_file, repo / rel, *(Path(f).resolve() for f in extra)]
    names = [f"ref {ref}", "this tree", *(Path(f).name for f in extra)]
    # a module name fixed by the file's path: numba's cache rebuilds a function's environment by module name
    mods = [_load_kernel(f, "_bench_kernel_" + hashlib.sha1(str(f).encode()).hexdigest()[:12]) for f in files]
    cases = {f"{c} N={n}": _capture_inputs(cfg, c, n) for c in controllers for n in sizes}
    t0 = time.perf_counter()
    for key, args in cases.items():  # compile (or load the cache) and check the outputs against the reference
        base = _call(mods[0], args)[1]
        for name, mod in zip(names[1:], mods[1:]):
            out = _call(mod, args)[1]
            if any(a.tobytes() != b.tobytes() for a, b in zip(out, base)):
                raise SystemExit(f"{name}: outputs differ from ref {ref} at {key}")
    print(f"{len(mods)} kernels, outputs byte-identical; warm-up {time.perf_counter() - t0:.0f} s; "
          f"{rounds} rounds, {numba.get_num_threads()} numba thread(s), load average {os.getloadavg()[0]:.1f}",
          flush=True)
    times = {(i, k): [] for i in range(len(mods)) for k in cases}
    for r in range(rounds):
        for key, args in cases.items():
            order = range(len(mods)) if r % 2 == 0 else reversed(range(len(mods)))
            for i in order:
                times[(i, key)].append(_call(mods[i], args)[0])
    for key in cases:
        ref_t = times[(0, key)]
        print(f"{key}: ref {ref} CPU ms min / median / max {1e3 * min(ref_t):.2f} / "
              f"{1e3 * statistics.median(ref_t):.2f} / {1e3 * max(ref_t):.2f}")
        for i, name in enumerate(names[1:], 1):
            ratio = [a / b for a, b in zip(times[(i, key)], ref_t)]
            print(f"  {name:>24}: CPU ms median {1e3 * statistics.median(times[(i, key)]):.2f}; this / ref per "
                  f"round min {min(ratio):.3f} median {statistics.median(ratio):.3f} max {max(ratio):.3f}")
    print(f"load average now {os.getloadavg()[0]:.1f}")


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
    ap.add_argument("--inprocess", action="store_true", help="with --ref: both kernels in one process, interleaved")
    ap.add_argument("--rounds", type=int, default=15, help="with --inprocess: interleaved rounds")
    ap.add_argument("--kernels", default="", help="with --inprocess: more kernel.py files to compare, comma-separated")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.ref and args.inprocess:
        import numba  # (not NUMBA_NUM_THREADS: numba refuses a changed value once its threads run)

        numba.set_num_threads(args.threads)
        inprocess(LandingConfig(), args.ref, args.rounds, [int(s) for s in args.sizes.split(",")],
                  args.controllers.split(","), [f for f in args.kernels.split(",") if f])
        return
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
