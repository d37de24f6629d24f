"""CPU of whole ``gfstool`` commands (start-up imports included), warm kernel cache.

    python bench/bench_startup.py [--repeat 5]
    python bench/bench_startup.py --ref 9177fb9 [--repeat 5]

Each command runs as ``python -m gfstool ...`` in a fresh process; its CPU time (user + system, from
``getrusage(RUSAGE_CHILDREN)``) is what is reported, the kernel cache warmed by one untimed run of each command
first. With ``--ref COMMIT`` this tree and that commit are measured side by side, interleaved, a fresh set of
processes per tree and repetition (``bench/reftree.py``), with the ratio this / ref.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

#: name -> the command's arguments (``{tmp}``: a temporary directory)
COMMANDS = {
    "help": ["--help"],
    "simulate-cart": ["simulate", "specs/cart.yaml"],
    "tune-dc_motor": ["tune", "examples/dc_motor.yaml", "-o", "{tmp}/dc", "--force"],
}


def _cpu(args: list[str]) -> float:
    """CPU seconds of one ``python -m gfstool ARGS`` process (its output discarded)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "gfstool", *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _child(a) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cmds = {k: [x.format(tmp=tmp) for x in v] for k, v in COMMANDS.items() if k in a.only}
        for args in cmds.values():  # warm the kernel cache (a first run compiles)
            _cpu(args)
        print(json.dumps({f"{k} cpu s": _cpu(args) for k, args in cmds.items()}))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref", help="also measure on this commit, side by side")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", nargs="*", default=list(COMMANDS), choices=list(COMMANDS), help="what to measure")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _child(a)
        return
    if a.ref:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from reftree import side_by_side

        side_by_side(__file__, a.ref, ["--only", *a.only], a.repeat)
        return
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    os.environ.update(env)
    rows = []
    for _ in range(a.repeat):
        out = subprocess.run([sys.executable, __file__, "--child", "--only", *a.only], capture_output=True,
                             text=True, check=True).stdout
        rows.append(json.loads(out.splitlines()[-1]))
    for k in rows[0]:
        vals = sorted(r[k] for r in rows)
        print(f"{k:>24}: median {vals[len(vals) // 2]:.3f} s, best {vals[0]:.3f} s")


if __name__ == "__main__":
    main()
