"""Cold kernel compilation of a reference tree beside this tree's, measured side by side in one run, and where
this tree's compile goes (``--breakdown``).

    python bench/bench_compile.py [--ref 2503543] [--repeat 3] [--command simulate|tune] [--no-ref]
    python bench/bench_compile.py --breakdown [--command tune] [--top 40]
    (either with --tree DIR: measure DIR, e.g. a ``git archive`` of a commit, instead of this checkout)

For each repetition and each tree it runs ``python -m gfstool <command> specs/cart.yaml`` twice in a fresh
process: cold (empty ``GFSTOOL_CACHE_DIR`` and ``NUMBA_CACHE_DIR``, so nothing of numba's cache survives, the
FIS kernels' included) and warm (the same caches, now filled). Compile = cold - warm, in wall seconds and in
CPU seconds (user + sys of the process: compilation is single-threaded, and CPU time is the figure that a
shared, loaded machine disturbs least; wall time includes waiting for a core). The reference tree is
``git archive``d from ``--ref`` into a temporary directory.

``--breakdown`` runs one cold process of this tree with a listener on numba's compile events and prints, per
compiled function (its specialisation), the CPU seconds of its compile without the functions it compiled on
the way (exclusive) and with them (inclusive), nested calls indented: which dispatchers compile, how long each.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: run in the child process of ``--breakdown``: the CLI under a numba compile-event listener
_LISTENER = r"""
import json, sys, time
from numba.core import event
stack, rows = [], []
class Listener(event.Listener):
    def on_start(self, ev):
        stack.append([time.process_time(), 0.0])
    def on_end(self, ev):
        t0, inner = stack.pop()
        total = time.process_time() - t0
        if stack:
            stack[-1][1] += total
        d = ev.data["dispatcher"]
        rows.append((len(stack), f"{d.py_func.__module__}.{d.py_func.__qualname__}", total - inner, total))
event.register("numba:compile", Listener())
sys.argv = ["gfstool"] + sys.argv[1:]
from gfstool.cli.main import run
try:
    run()
except SystemExit:
    pass
finally:
    print("BREAKDOWN " + json.dumps(rows), file=sys.stderr)
"""


def _run(tree: Path, command: str, cache: Path) -> tuple[float, float, str]:
    """(wall s, cpu s, last stdout line) of one ``gfstool <command> specs/cart.yaml`` in ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree), GFSTOOL_CACHE_DIR=str(cache / "gfstool"),
               NUMBA_CACHE_DIR=str(cache / "numba"))
    args = [sys.executable, "-m", "gfstool", *_args(command, cache)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=tree, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: gfstool {command} failed:\n{proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    key = '"best_cost"' if command == "tune" else '"J"'
    line = next((ln.strip() for ln in proc.stdout.splitlines() if ln.strip().startswith(key)), "")
    return wall, cpu, line


def _args(command: str, cache: Path) -> list[str]:
    if command == "tune":
        return ["tune", "specs/cart.yaml", "-o", str(cache / "run"), "--force", "--json"]
    return [command, "specs/cart.yaml", "--json"]


def breakdown(command: str, top: int, tree: Path = REPO) -> None:
    """One cold process of ``tree`` under the compile-event listener: the dispatchers by exclusive CPU."""
    import json

    with tempfile.TemporaryDirectory(prefix="gfs-bench-compile-") as tmp:
        cache = Path(tmp)
        env = dict(os.environ, PYTHONPATH=str(tree), GFSTOOL_CACHE_DIR=str(cache / "gfstool"),
                   NUMBA_CACHE_DIR=str(cache / "numba"))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run([sys.executable, "-c", _LISTENER, *_args(command, cache)], cwd=tree, env=env,
                              capture_output=True, text=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    line = next((ln for ln in proc.stderr.splitlines() if ln.startswith("BREAKDOWN ")), None)
    if proc.returncode != 0 or line is None:
        raise SystemExit(f"gfstool {command} failed:\n{proc.stderr[-2000:]}")
    rows = json.loads(line[len("BREAKDOWN "):])
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    top_level = sum(r[3] for r in rows if r[0] == 0)
    print(f"cold gfstool {command} specs/cart.yaml: process cpu {cpu:.1f} s, {len(rows)} compiled "
          f"specialisations, {top_level:.1f} s cpu in top-level compiles; load average {os.getloadavg()[0]:.1f}")
    print(f"{'excl s':>7} {'incl s':>7}  function (indent: compiled while compiling the one above)")
    for depth, name, excl, incl in sorted(rows, key=lambda r: -r[2])[:top]:
        print(f"{excl:7.2f} {incl:7.2f}  {'  ' * depth}{name}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref", default="2503543", help="commit of the reference tree")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--command", choices=("simulate", "tune"), default="simulate")
    ap.add_argument("--no-ref", action="store_true", help="measure this tree only")
    ap.add_argument("--breakdown", action="store_true", help="per-function compile times of this tree, cold")
    ap.add_argument("--top", type=int, default=40, help="rows of --breakdown")
    ap.add_argument("--tree", type=Path, default=REPO,
                    help="the tree to measure as 'this tree' (default this checkout; e.g. a git archive of a commit, "
                         "so that editing the checkout during a long run changes nothing)")
    args = ap.parse_args()
    if args.breakdown:
        breakdown(args.command, args.top, args.tree.resolve())
        return
    with tempfile.TemporaryDirectory(prefix="gfs-bench-compile-") as tmp:
        trees = {"this tree": args.tree.resolve()}
        if not args.no_ref:
            ref = Path(tmp) / "ref"
            ref.mkdir()
            archive = subprocess.run(["git", "-C", str(REPO), "archive", args.ref], capture_output=True, check=True)
            subprocess.run(["tar", "-x", "-C", str(ref)], input=archive.stdout, check=True)
            trees = {f"main {args.ref}": ref, **trees}
        print(f"gfstool {args.command} specs/cart.yaml, cold (empty caches) and warm, {args.repeat} repetitions; "
              f"load average {os.getloadavg()[0]:.1f}")
        print(f"{'tree':>16} {'rep':>3} {'cold wall':>10} {'cold cpu':>9} {'warm wall':>10} {'warm cpu':>9} "
              f"{'compile wall':>13} {'compile cpu':>12}  result")
        rows: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
        for rep in range(args.repeat):
            for name, tree in trees.items():  # interleaved, so both see the same machine load
                cache = Path(tmp) / f"cache-{rep}-{name.replace(' ', '_')}"
                cw, cc, result = _run(tree, args.command, cache)
                ww, wc, _ = _run(tree, args.command, cache)
                rows[name].append((cw - ww, cc - wc))
                print(f"{name:>16} {rep + 1:>3} {cw:10.1f} {cc:9.1f} {ww:10.1f} {wc:9.1f} {cw - ww:13.1f} "
                      f"{cc - wc:12.1f}  {result}", flush=True)
        print("compile seconds (cold - warm), median over repetitions:")
        for name, vals in rows.items():
            walls = sorted(v[0] for v in vals)
            cpus = sorted(v[1] for v in vals)
            print(f"{name:>16}: wall {walls[len(walls) // 2]:.1f} s, cpu {cpus[len(cpus) // 2]:.1f} s "
                  f"(cpu min {cpus[0]:.1f}, max {cpus[-1]:.1f}); load average now {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
