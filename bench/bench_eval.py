"""``gfstool eval`` end to end: rows per second from a CSV file to stdout, beside scikit-fuzzy and pyfuzzylite.

Run by hand (not part of the test suite)::

    python bench/bench_eval.py                 # 2*10^5 rows of the two-cart FIS, best of 3 runs
    python bench/bench_eval.py --rows 20000    # smaller

What is timed: ``python -m gfstool eval specs/cart_fis.yaml --csv points.csv --format F > out`` as a fresh
process (CSV parsing, the numba kernel with its on-disk cache warm, writing csv / json / npy). Start-up is
the same command on a 1-row CSV (Python, imports, numba's cache load, reading the FIS); *net* = total -
start-up, and rows/s = rows / net, by wall clock and by the process's CPU time (user + system, which a
loaded machine inflates far less). On a loaded machine the start-up of two processes differs by seconds,
so the command's own pipeline (``read_points``, ``evaluate_rows``, the writer building the output's bytes,
the write to a file) is also timed inside one process, stage by stage: that is the end-to-end time net of
start-up by construction. The peers evaluate the same FIS in-process (no start-up, no I/O, which
favours them): scikit-fuzzy's ``ControlSystemSimulation`` row by row (its API is scalar) and pyfuzzylite's
vectorized ``Engine.process`` on numpy arrays, both with a 201-point centroid as gfstool's. pyfuzzylite
pins numpy<2; where it is not importable, the output says so.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

SPEC = ROOT / "specs" / "cart_fis.yaml"


def points(n: int, seed: int = 0) -> np.ndarray:
    """``n`` cart inputs (x2 in [0, 100], v2 in [-1, 1]) from a fixed seed."""
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(0, 100, n), rng.uniform(-1, 1, n)]


def write_csv(path: Path, x: np.ndarray) -> None:
    path.write_text("x2,v2\n" + "\n".join(f"{a!r},{b!r}" for a, b in x.tolist()) + "\n")


def run_eval(csv: Path, fmt: str, out: Path, root: Path = ROOT) -> tuple[float, float]:
    """(wall-clock s, CPU s: user + system) of one ``gfstool eval`` process of the checkout at ``root``."""
    env = dict(os.environ, PYTHONPATH=str(root))
    args = [sys.executable, "-m", "gfstool", "eval", str(SPEC), "--csv", str(csv)]
    if fmt != "csv":
        args += ["--format", fmt]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with out.open("wb") as fh:
        p = subprocess.run(args, stdout=fh, stderr=subprocess.PIPE, env=env, cwd=root)
    dt = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"gfstool eval failed: {p.stderr.decode()}")
    return dt, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def best(fn, repeat: int) -> tuple[float, float]:
    """The fastest of ``repeat`` runs by wall clock and, separately, by CPU time."""
    runs = [fn() for _ in range(repeat)]
    return min(r[0] for r in runs), min(r[1] for r in runs)


def bench_gfstool(n: int, repeat: int, tmp: Path, root: Path = ROOT,
                  formats=("csv", "npy", "json")) -> list[tuple[str, float, float, float, float, float, float]]:
    """(format, total s, start-up s, rows/s net of start-up) by wall clock, then the same by CPU time."""
    big, one = tmp / "points.csv", tmp / "one.csv"
    write_csv(big, points(n))
    write_csv(one, points(1))
    run_eval(one, "csv", tmp / "warm.out", root)  # numba compiles (or loads its cache) once
    start = best(lambda: run_eval(one, "csv", tmp / "one.out", root), repeat)
    rows = []
    for fmt in formats:
        total = best(lambda: run_eval(big, fmt, tmp / f"out.{fmt}", root), repeat)
        rows.append((fmt, total[0], start[0], _rate(n, total[0] - start[0]),
                     total[1], start[1], _rate(n, total[1] - start[1])))
    return rows


def _rate(n: int, net: float) -> float:
    """rows / net s; NaN when the run took no longer than the start-up (it varies by more at high load)."""
    return n / net if net > 0 else float("nan")


def bench_in_process(n: int, repeat: int, tmp: Path) -> list[tuple]:
    """The command's own pipeline timed inside one process (no interpreter start-up by construction):
    (format, read s, kernel s, format s, write s, rows/s, the same four in CPU s, rows/s of CPU) for each
    output, the run of least wall time of ``repeat``. read = the file's bytes to ``x`` (``read_points``),
    format = the output's bytes in memory, write = those bytes to a file. CPU = the process's CPU time (all
    threads: the kernel's two threads count twice)."""
    import io

    from gfstool.cli.eval_cmd import read_points
    from gfstool.fis import compile_fis
    from gfstool.fis.rows import evaluate_rows
    from gfstool.formats.points import csv_bytes, json_bytes
    from gfstool.io import load_fis

    path = tmp / "points.csv"
    write_csv(path, points(n))
    spec = load_fis(SPEC).spec
    c = compile_fis(spec)
    evaluate_rows(c, points(4))  # JIT / cache load
    read_points(str(path), 2, ["x2", "v2"])
    out = []
    for fmt in ("csv", "npy", "json"):
        runs = []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            x, pts = read_points(str(path), 2, ["x2", "v2"])
            t1, c1 = time.perf_counter(), time.process_time()
            y, n_empty = evaluate_rows(c, x)
            t2, c2 = time.perf_counter(), time.process_time()
            if fmt == "csv":
                data = csv_bytes(["x2", "v2"], ["F"], pts, y)
            elif fmt == "json":
                data = json_bytes(["x2", "v2"], ["F"], x, y, n_empty)
            else:
                buf = io.BytesIO()
                np.save(buf, np.hstack([x, y]))
                data = buf.getbuffer()
            t3, c3 = time.perf_counter(), time.process_time()
            with open(tmp / f"out.{fmt}", "wb") as fh:
                fh.write(data)
            t4, c4 = time.perf_counter(), time.process_time()
            runs.append(((t1 - t0, t2 - t1, t3 - t2, t4 - t3), (c1 - c0, c2 - c1, c3 - c2, c4 - c3)))
        wall = min((r[0] for r in runs), key=sum)
        cpu = min((r[1] for r in runs), key=sum)
        out.append((fmt, *wall, n / sum(wall), *cpu, n / sum(cpu)))
    return out


_OLD_STAGES = """
import json, sys, time
import numpy as np
from gfstool.cli.eval_cmd import _csv, read_points
from gfstool.fis import compile_fis
from gfstool.fis.rows import evaluate_rows
from gfstool.io import load_fis
c = compile_fis(load_fis(sys.argv[2]).spec)
read_points(sys.argv[1], 2, ["x2", "v2"])
runs = []
for _ in range(int(sys.argv[3])):
    t0, c0 = time.perf_counter(), time.process_time()
    x, lines = read_points(sys.argv[1], 2, ["x2", "v2"])
    t1, c1 = time.perf_counter(), time.process_time()
    y, _ = evaluate_rows(c, x)
    t2, c2 = time.perf_counter(), time.process_time()
    _csv(["x2", "v2"], ["F"], lines, y)
    t3, c3 = time.perf_counter(), time.process_time()
    runs.append(((t1 - t0, t2 - t1, t3 - t2), (c1 - c0, c2 - c1, c3 - c2)))
print(json.dumps([min((r[0] for r in runs), key=sum), min((r[1] for r in runs), key=sum)]))
"""


def bench_old_stages(n: int, repeat: int, tmp: Path, root: Path) -> tuple[list[float], list[float]]:
    """The csv pipeline of a checkout before gfstool.formats.points (``read_points`` returning the lines,
    ``_csv``), timed inside its own process: ((read, kernel, format+write to memory) wall s, the same CPU s)."""
    path = tmp / "points.csv"
    write_csv(path, points(n))
    env = dict(os.environ, PYTHONPATH=str(root))
    p = subprocess.run([sys.executable, "-c", _OLD_STAGES, str(path), str(SPEC), str(repeat)], env=env, cwd=root,
                       capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"the pipeline of {root} failed: {p.stderr[-2000:]}")
    import json

    wall, cpu = json.loads(p.stdout.splitlines()[-1])
    return wall, cpu


def bench_peers(n_sk: int, n_fl: int) -> list[tuple[str, str]]:
    from gfstool.io import load_fis

    spec = load_fis(SPEC).spec.model_copy(update={"exact_centroid": False, "resolution": 201})
    out = []
    try:
        from fis_peers import skfuzzy_eval, to_skfuzzy

        system = to_skfuzzy(spec, 201, 1011)
        x = points(n_sk, 1)
        t0 = time.perf_counter()
        skfuzzy_eval(system, spec, x)
        out.append(("scikit-fuzzy (ControlSystemSimulation, row by row)", f"{n_sk / (time.perf_counter() - t0):,.0f}"))
    except ImportError as exc:
        out.append(("scikit-fuzzy", f"not available in this environment ({exc})"))
    try:
        from fis_peers import fuzzylite_eval, to_fuzzylite

        engine = to_fuzzylite(spec, 200)
        x = points(n_fl, 2)
        fuzzylite_eval(engine, spec, x[:10])
        t0 = time.perf_counter()
        fuzzylite_eval(engine, spec, x)
        out.append(("pyfuzzylite (Engine.process on arrays)", f"{n_fl / (time.perf_counter() - t0):,.0f}"))
    except ImportError as exc:
        out.append(("pyfuzzylite", f"not available in this environment ({exc}; it pins numpy<2: "
                                   "install it in its own venv)"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--against", type=Path, help="another checkout (e.g. the commit before) timed beside, csv")
    args = ap.parse_args()
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    print(f"# gfstool eval, two-cart FIS, {args.rows} rows; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, load average {load:.1f}, numpy {np.__version__}")
    with tempfile.TemporaryDirectory() as tmp:
        rows = bench_gfstool(args.rows, args.repeat, Path(tmp))
    print("| output | total s | start-up s | rows/s net of start-up | total CPU s | start-up CPU s | rows/s of CPU |")
    print("|---|---|---|---|---|---|---|")
    if args.against:
        with tempfile.TemporaryDirectory() as tmp:
            rows += [(f"{args.against}: csv", *r[1:])
                     for r in bench_gfstool(args.rows, args.repeat, Path(tmp), args.against, ("csv",))]
    for fmt, total, start, rate, ctot, cstart, crate in rows:
        label = f"`--format {fmt}`" if fmt in ("csv", "npy", "json") else fmt
        rate_s = f"{rate:,.0f}" if rate == rate else "- (below the start-up's spread)"
        crate_s = f"{crate:,.0f}" if crate == crate else "- (below the start-up's spread)"
        print(f"| {label} | {total:.2f} | {start:.2f} | {rate_s} | {ctot:.2f} | {cstart:.2f} | {crate_s} |")
    print()
    print("| in-process, same pipeline | read s | kernel s | format s | write s | rows/s |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        stages = bench_in_process(args.rows, args.repeat, Path(tmp))
    for fmt, r, k, f, w, rate, *_ in stages:
        print(f"| `--format {fmt}`, wall | {r:.3f} | {k:.3f} | {f:.3f} | {w:.3f} | {rate:,.0f} |")
    for fmt, *_, r, k, f, w, rate in stages:
        print(f"| `--format {fmt}`, CPU | {r:.3f} | {k:.3f} | {f:.3f} | {w:.3f} | {rate:,.0f} |")
    if args.against:
        with tempfile.TemporaryDirectory() as tmp:
            wall, cpu = bench_old_stages(args.rows, args.repeat, Path(tmp), args.against)
        for label, (r, k, f) in (("wall", wall), ("CPU", cpu)):
            print(f"| {args.against}: csv, {label} | {r:.3f} | {k:.3f} | {f:.3f} (format + join) | - | "
                  f"{args.rows / (r + k + f):,.0f} |")
    try:
        print(f"\nload average after the run: {os.getloadavg()[0]:.1f}")
    except OSError:
        pass
    print()
    print("| peer (in-process, no start-up or I/O) | rows/s |")
    print("|---|---|")
    for name, rate in bench_peers(2000, args.rows):
        print(f"| {name} | {rate} |")


if __name__ == "__main__":
    main()
