"""Cold kernel compilation of a reference tree beside this tree's, measured side by side in one run, and where
this tree's compile goes (``--breakdown``).

    python bench/bench_compile.py [--ref db13dc1] [--repeat 3] [--command simulate|tune] [--no-ref]
    python bench/bench_compile.py --breakdown [--command tune] [--top 40]
    (either with --tree DIR: measure DIR, e.g. a ``git archive`` of a commit, instead of this checkout)

For each repetition and each tree it runs ``python -m gfstool <command> specs/cart.yaml`` twice in a fresh
process: cold (empty ``GFSTOOL_CACHE_DIR`` and ``NUMBA_CACHE_DIR``, so nothing of numba's cache survives, the
FIS kernels' included) and warm (the same caches, now filled). Compile = cold - warm, in wall seconds and in
CPU seconds (user + sys of the process: compilation is single-threaded, and CPU time is the figure that a
shared, loaded machine disturbs least; wall time includes waiting for a core). The reference tree is
``git archive``d from ``--ref`` into a temporary directory. The summary gives, per tree, the compile CPU seconds
(min / median / max over the repetitions) and the warm run's CPU seconds (the run itself, kernel from the cache),
and the ratios of this tree to the reference (median to median).

``--breakdown`` runs one cold process of this tree with a listener on numba's compile events and prints, per
compiled function (its specialisation), the CPU seconds of its compile without the functions it compiled on
the way (exclusive) and with them (inclusive), nested calls indented: which dispatchers compile, how long each;
then the CPU seconds by compile stage (numba's typing, IR inlining and lowering; LLVM's passes and machine code),
timed by wrapping numba's stage methods in that child process only.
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
import collections, json, sys, time
from numba.core import codegen, event, inline_closurecall, lowering, typed_passes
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
# exclusive CPU per compile stage: numba's Python (typing, IR inlining, lowering) and LLVM's (function passes
# on each function, module passes on each library with everything it links, machine code of each library)
stages, open_stage = collections.Counter(), []
def _timed(owner, name, stage):
    f = getattr(owner, name)
    def w(*a, **k):
        t = time.process_time()
        if open_stage:
            stages[open_stage[-1][0]] += t - open_stage[-1][1]
        open_stage.append([stage, t])
        try:
            return f(*a, **k)
        finally:
            t2 = time.process_time()
            s, t1 = open_stage.pop()
            stages[s] += t2 - t1
            if open_stage:
                open_stage[-1][1] = t2
    setattr(owner, name, w)
from numba.core.dispatcher import Dispatcher
_timed(Dispatcher, "compile", "numba: other (bytecode, untyped passes, pipeline)")
_timed(inline_closurecall.InlineWorker, "inline_ir", "numba: IR inlining (copies)")
_timed(inline_closurecall.InlineWorker, "run_untyped_passes", "numba: IR inlining (callee passes)")
_timed(typed_passes.BaseTypeInference, "run_pass", "numba: typing")
_timed(lowering.Lower, "lower", "numba: lowering to LLVM IR")
_timed(codegen.CPUCodeLibrary, "add_ir_module", "llvm: parse IR")
_timed(codegen.CPUCodeLibrary, "_optimize_functions", "llvm: function passes")
_timed(codegen.CPUCodeLibrary, "_optimize_final_module", "llvm: module passes (linked library)")
_timed(codegen.JITCodeLibrary, "_finalize_specific", "llvm: machine code (linked library)")
sys.argv = ["gfstool"] + sys.argv[1:]
from gfstool.cli.main import run
try:
    run()
except SystemExit:
    pass
finally:
    print("BREAKDOWN " + json.dumps(rows), file=sys.stderr)
    print("STAGES " + json.dumps(stages.most_common()), file=sys.stderr)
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
    stages = next((ln for ln in proc.stderr.splitlines() if ln.startswith("STAGES ")), None)
    if stages is not None:
        print("by stage (exclusive cpu s):")
        for name, sec in json.loads(stages[len("STAGES "):]):
            print(f"{sec:7.2f}  {name}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref", default="db13dc1", help="commit of the reference tree")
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
        rows: dict[str, list[tuple[float, float, float]]] = {name: [] for name in trees}
        for rep in range(args.repeat):
            for name, tree in trees.items():  # interleaved, so both see the same machine load
                cache = Path(tmp) / f"cache-{rep}-{name.replace(' ', '_')}"
                cw, cc, result = _run(tree, args.command, cache)
                ww, wc, _ = _run(tree, args.command, cache)
                rows[name].append((cw - ww, cc - wc, wc))
                print(f"{name:>16} {rep + 1:>3} {cw:10.1f} {cc:9.1f} {ww:10.1f} {wc:9.1f} {cw - ww:13.1f} "
                      f"{cc - wc:12.1f}  {result}", flush=True)
        _summary(rows)


def _median(v: list[float]) -> float:
    v = sorted(v)
    k = len(v) // 2
    return v[k] if len(v) % 2 else 0.5 * (v[k - 1] + v[k])


def _summary(rows: dict[str, list[tuple[float, float, float]]]) -> None:
    """Per tree: compile CPU min / median / max, compile wall median, warm CPU min / median / max; then this
    tree's medians over the reference's."""
    print(f"compile = cold - warm, over {len(next(iter(rows.values())))} repetitions; load average now "
          f"{os.getloadavg()[0]:.1f}")
    print(f"{'tree':>16} {'compile cpu min/median/max':>27} {'compile wall median':>20} "
          f"{'warm cpu min/median/max':>24}")
    med = {}
    for name, vals in rows.items():
        walls, cpus, warms = ([v[i] for v in vals] for i in range(3))
        med[name] = (_median(cpus), _median(warms))
        print(f"{name:>16} {min(cpus):8.1f} {_median(cpus):8.1f} {max(cpus):8.1f} {_median(walls):20.1f} "
              f"{min(warms):7.1f} {_median(warms):7.1f} {max(warms):7.1f}")
    if len(med) == 2:
        (ref, (rc, rw)), (this, (tc, tw)) = med.items()
        print(f"ratio {this} / {ref} (medians): compile cpu {tc / rc:.2f}, warm cpu {tw / rw:.2f}")


if __name__ == "__main__":
    main()
