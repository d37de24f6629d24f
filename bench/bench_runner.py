"""The tune runner's own CPU per generation, apart from the evaluations, for the dc_motor and the F-4 tunes.

    python bench/bench_runner.py [--repeat 3]
    python bench/bench_runner.py --ref 9177fb9 [--repeat 3]

Each tune is ``run_tune`` without the after-tune report (``examples/dc_motor.yaml`` as shipped: 20 x 20, seed
1; ``specs/f4.yaml --set ga.thesis=true``: 20 x 50, seed 3), run once to warm the kernels and first-use
imports, then timed: its process CPU splits into **evaluations** (the executor's ``map_chunks``,
``bench_f4._time_evaluations``) and the **runner** (ask/tell and breeding, checkpoint, history.csv, best.fis,
run.json, the last best's metrics and prune candidates, the Tune's set-up). With ``--ref COMMIT`` this tree
and that commit side by side, a fresh process per tree and repetition (``bench/reftree.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

TUNES = {
    "dc_motor": ("examples/dc_motor.yaml", [], {}),
    "f4": ("specs/f4.yaml", ["settings.engine=fast", "ga.thesis=true"], {"seed": 3, "generations": 50,
                                                                         "population": 20}),
}


def _child(a) -> None:
    from bench_f4 import _time_evaluations
    from gfstool.experiment import load_experiment
    from gfstool.tune import run_tune

    spent = _time_evaluations()
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for name in a.only:
            path, sets, kw = TUNES[name]
            run_tune(load_experiment(path, sets), f"{d}/{name}-warm", after_tune=False, **kw)
            exp = load_experiment(path, sets)
            spent[0] = 0.0
            t = time.process_time()
            r = run_tune(exp, f"{d}/{name}", after_tune=False, **kw)
            cpu = time.process_time() - t
            gens = len(r.ga.history)
            out |= {f"{name} tune cpu s": cpu, f"{name} evaluations cpu s": spent[0],
                    f"{name} runner cpu s": cpu - spent[0], f"{name} runner ms/gen": (cpu - spent[0]) / gens * 1e3}
    print(json.dumps(out))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref", help="also measure on this commit, side by side")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", nargs="*", default=list(TUNES), choices=list(TUNES))
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _child(a)
        return
    if a.ref:
        from reftree import side_by_side

        side_by_side(__file__, a.ref, ["--only", *a.only], a.repeat)
        return
    _child(a)


if __name__ == "__main__":
    main()
