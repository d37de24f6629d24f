"""Side-by-side runs of a bench script against a reference tree (``--ref COMMIT``), for bench_f4 / bench_landing.

The reference tree is ``git archive``d from the commit into a temporary directory. Each measurement runs in a
fresh process of *this* tree's script with ``PYTHONPATH`` set to one tree (so the same measurement code drives
either tree's ``gfstool``), the trees interleaved per repetition so both see the same machine load; the child
prints one JSON line of timings, and the parent reports per-key medians and the ratio this / reference.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def archive_tree(ref: str, tmp: Path) -> Path:
    """``git archive`` of commit ``ref`` extracted into ``tmp / "ref"``; returns that directory."""
    ref_tree = Path(tmp) / "ref"
    ref_tree.mkdir()
    archive = subprocess.run(["git", "-C", str(REPO), "archive", ref], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(ref_tree)], input=archive.stdout, check=True)
    return ref_tree


def _child(script: Path, tree: Path, args: list[str], cache: Path) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(tree), GFSTOOL_CACHE_DIR=str(cache))
    proc = subprocess.run([sys.executable, str(script), "--child", *args], cwd=tree, env=env, capture_output=True,
                          text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: {script.name} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def side_by_side(script: str, ref: str, args: list[str], repeat: int) -> None:
    """Run ``script --child ARGS`` ``repeat`` times on this tree and on ``ref``; print medians and ratios."""
    script_p = Path(script).resolve()
    with tempfile.TemporaryDirectory(prefix="gfs-bench-ref-") as tmp:
        trees = {f"ref {ref}": archive_tree(ref, Path(tmp)), "this tree": REPO}
        rows: dict[str, list[dict[str, float]]] = {k: [] for k in trees}
        print(f"{script_p.name} {' '.join(args)}: {repeat} repetitions per tree, interleaved; load average "
              f"{os.getloadavg()[0]:.1f}", flush=True)
        for rep in range(repeat):
            for name, tree in trees.items():
                got = _child(script_p, tree, args, Path(tmp) / f"cache-{name.replace(' ', '_')}")
                rows[name].append(got)
                print(f"  {rep + 1:>2} {name:>16}: " + ", ".join(f"{k} {v:.4g}" for k, v in got.items()), flush=True)
    keys = list(rows["this tree"][0])
    (rname, rrows), (tname, trows) = rows.items()
    print(f"{'median':>28} {rname:>16} {tname:>16} {'this / ref':>11}   {'best: ref':>10} {'this':>10} {'this / ref':>10}")
    for k in keys:
        r = statistics.median(x[k] for x in rrows)
        t = statistics.median(x[k] for x in trows)
        rb, tb = min(x[k] for x in rrows), min(x[k] for x in trows)  # CPU time on a loaded machine: noise only adds
        print(f"{k:>28} {r:16.4g} {t:16.4g} {t / r:11.3f}   {rb:10.4g} {tb:10.4g} {tb / rb:10.3f}")
    print(f"load average now {os.getloadavg()[0]:.1f}")
