"""Cost of one ``gfstool.fis.fast.fis_eval`` call (the FIS kernel every closed-loop engine calls), per FIS.

    python bench/bench_fis_call.py                 # this tree
    python bench/bench_fis_call.py --ref 8005d28   # side by side with a commit (interleaved processes)

A numba loop calls the kernel ``--calls`` times at points cycling through 64 random inputs in the FIS's input
ranges (one individual, single thread), on the F-4 gains FIS (``specs/f4.yaml``: 3 inputs, 27 rules, wtaver),
the two-cart FIS (``specs/cart_fis.yaml``: exact centroid), the landing axis FIS
(``gfstool.cases.landing.controllers``: 25 rules, 201-point centroid) through both ``fis_eval`` and
``fis_eval_table``, and the dc_motor example's FIS (``examples/dc_motor.yaml``: 9 rules,
201-point centroid). The figure is process CPU time per call (best of --best loops), in microseconds.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _kernels():
    import numba as nb

    from gfstool.fis.fast import fis_eval, fis_eval_table

    @nb.njit
    def loop(s, ip, op, cons, xs, n, work):
        y = np.empty(s.ints[1])
        acc = 0.0
        for c in range(n):
            fis_eval(s, ip, op, cons, xs[c & 63], y, work)
            acc += y[0]
        return acc

    @nb.njit
    def loop_table(s, ip, cons, tab, xs, n, work):
        y = np.empty(s.ints[1])
        acc = 0.0
        for c in range(n):
            fis_eval_table(s, ip, cons, tab, xs[c & 63], y, work)
            acc += y[0]
        return acc

    return loop, loop_table


def _fises():
    from gfstool.fis import compile_fis
    from gfstool.io import load_fis
    try:
        from gfstool.cases.landing.controllers import axis_fis_spec
    except ImportError:  # a --ref tree from before the landing package moved under gfstool/cases/
        from gfstool.landing.controllers import axis_fis_spec  # type: ignore[no-redef]

    root = Path.cwd()
    out = {k: compile_fis(load_fis(root / "specs" / f).spec) for k, f in (("f4", "f4.yaml"), ("cart", "cart_fis.yaml"))}
    out["landing"] = compile_fis(axis_fis_spec())
    # the dc_motor example's FIS (examples/dc_motor.yaml: 9 rules, min/max, 201-point centroid)
    import yaml

    from gfstool.spec.fis import FisSpec

    fis = yaml.safe_load((root / "examples" / "dc_motor.yaml").read_text())["fis"]
    out["dc_motor"] = compile_fis(FisSpec.model_validate(fis))
    return out


def _child(a) -> None:
    from gfstool.fis.fast import WORK, fast_params, fast_structure, output_table

    loop, loop_table = _kernels()
    rng = np.random.default_rng(0)
    res = {}
    for name, c in _fises().items():
        s = fast_structure(c)
        ip, op, cons = (v[0] for v in fast_params(c.params(1)))
        lo, hi = c.in_range[:, 0], c.in_range[:, 1]
        xs = np.ascontiguousarray(lo + (hi - lo) * rng.random((64, c.n_in)))
        work = np.zeros(s.ints[WORK])
        runs = [("fis_eval", lambda n: loop(s, ip, op, cons, xs, n, work))]
        if name == "landing":
            tab = np.empty((op.shape[0], int(s.ints[8])))
            output_table(s, op, tab)
            runs.append(("fis_eval_table", lambda n: loop_table(s, ip, cons, tab, xs, n, work)))
        for kname, f in runs:
            f(10)
            best = np.inf
            for _ in range(a.best):
                t0 = time.process_time()
                f(a.calls)
                best = min(best, time.process_time() - t0)
            res[f"{name} {kname} us"] = best / a.calls * 1e6
    print(json.dumps(res))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=200_000)
    ap.add_argument("--best", type=int, default=5)
    ap.add_argument("--ref", help="also measure on this commit, side by side")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        return _child(a)
    if a.ref:
        from reftree import side_by_side

        return side_by_side(__file__, a.ref, ["--calls", str(a.calls), "--best", str(a.best)], a.repeat)
    _child(a)


if __name__ == "__main__":
    main()
