"""Regenerate thesis table 2.4: the GA-tuned and hand-tuned FIS on four mass cases beside the rigid-body limit.

    python scripts/table_2_4.py [--spec specs/cart.yaml] [--seed 1] [--out runs/table_2_4] [--json FILE]
                                [--generations N] [--population N] [--set PATH=VALUE ...]

For each (m1, m2) of (1, 2), (2, 4), (4, 8), (4, 16) kg: the rigid-body limit (thesis 2.2.1; the first is
0.3219, printed 0.3191 in the thesis), the hand-tuned FIS's J (a breach is reported as such: the table's
failure, not a number), and a full GA tune (``gfstool tune SPEC --set plant.params.m1=.. --set
plant.params.m2=..``, one run directory per case under ``--out``). Prints the table with the thesis's values
alongside, the errors against the true limit and the 3 % criterion; ``--json`` also writes the numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gfstool.cases.cart_case import THESIS_24  # noqa: E402
from gfstool.experiment import load_experiment  # noqa: E402
from gfstool.tune import run_tune  # noqa: E402

MASSES = [(1.0, 2.0), (2.0, 4.0), (4.0, 8.0), (4.0, 16.0)]
CRITERION = 0.03  # "within 3 % of the theoretical rigid body limit in all four cases"


def _fmt(v, spec=".4f"):
    return "breach" if v is None else format(v, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", default=str(REPO / "specs" / "cart.yaml"))
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--out", default="runs/table_2_4")
    ap.add_argument("--json", dest="json_out", default=None)
    ap.add_argument("--generations", type=int, default=None)
    ap.add_argument("--population", type=int, default=None)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--case", dest="cases", action="append", default=[],
                    help="only this mass case, M1,M2 (repeatable; default: the four of table 2.4)")
    args = ap.parse_args(argv)
    masses = [tuple(float(v) for v in c.split(",")) for c in args.cases] or MASSES
    for mm in masses:
        if mm not in THESIS_24:
            ap.error(f"--case {mm}: table 2.4 has {', '.join(f'{a:g},{b:g}' for a, b in MASSES)}")
    rows = []
    for m1, m2 in masses:
        sets = args.sets + [f"plant.params.m1={m1:g}", f"plant.params.m2={m2:g}"]
        exp = load_experiment(args.spec, sets)
        study = exp.load_case()
        hand = study.run(None)
        t0 = time.perf_counter()
        res = run_tune(exp, str(Path(args.out) / f"m{m1:g}_{m2:g}"), seed=args.seed, generations=args.generations,
                       population=args.population, force=True)
        wall = time.perf_counter() - t0
        tuned = study.run(res.problem.to_fis_spec(res.ga.best_x))
        limit = hand["limit_J"]
        th = THESIS_24[(m1, m2)]
        row = {"m1": m1, "m2": m2, "limit_J": limit, "ga_J": tuned["J"], "hand_J": hand["J"],
               "ga_error": None if tuned["J"] is None else tuned["J"] / limit - 1.0,
               "hand_error": None if hand["J"] is None else hand["J"] / limit - 1.0,
               "hand_breach": hand["breach"],
               "ga_t_f": tuned["t_f"], "ga_x2_final": tuned["x2_final"], "tune_wall_s": wall,
               "run_dir": res.out, "genes": [float(v) for v in res.ga.best_x],
               "thesis": {"limit_J": th[0], "ga_J": th[1], "hand_J": th[2]}}
        rows.append(row)
        print(f"m1 = {m1:g}, m2 = {m2:g}: limit {limit:.4f}, GA {_fmt(tuned['J'])}, hand {_fmt(hand['J'])}"
              f" (tune {wall:.1f} s)", file=sys.stderr, flush=True)

    cols = [f"{r['m1']:g} kg, {r['m2']:g} kg" for r in rows]
    lines = ["| | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]

    def line(label, values):
        lines.append(f"| {label} | " + " | ".join(values) + " |")

    line("Theoretical limit", [f"{r['limit_J']:.4f}" for r in rows])
    line("  thesis", [f"{r['thesis']['limit_J']:.4f}" + (" (sic)" if i == 0 else "") for i, r in enumerate(rows)])
    line("GA FIS", [_fmt(r["ga_J"]) for r in rows])
    line("  thesis", [f"{r['thesis']['ga_J']:.4f}" for r in rows])
    line("Hand-tuned FIS", [_fmt(r["hand_J"]) for r in rows])
    line("  thesis", [f"{r['thesis']['hand_J']:.4f}" for r in rows])
    line("GA error", ["-" if r["ga_error"] is None else f"{100 * r['ga_error']:.2f} %" for r in rows])
    line("  thesis (vs its limits)", [f"{100 * (r['thesis']['ga_J'] / r['thesis']['limit_J'] - 1):.1f} %"
                                      for r in rows])
    line("Hand-tuned error", ["breach" if r["hand_error"] is None else f"{100 * r['hand_error']:.2f} %"
                              for r in rows])
    line("  thesis", [f"{100 * (r['thesis']['hand_J'] / r['thesis']['limit_J'] - 1):.1f} %" for r in rows])
    ok = all(r["ga_error"] is not None and r["ga_error"] <= CRITERION for r in rows)
    print("\n".join(lines))
    print(f"\nGA within {100 * CRITERION:g} % of the rigid-body limit in every case: {'yes' if ok else 'NO'}"
          f" (seed {args.seed if args.seed is not None else 'of the spec'})")
    print("limit: 2 sqrt(100 M) - sqrt(2 M) over 100 (M = m1 + m2); the thesis prints 0.3191 for 0.3219. "
          "breach: a cart went more than cart.breach_tolerance past the wall (J = inf).")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps({"rows": rows, "within_3_percent": ok}, indent=2,
                                                  default=lambda v: None if isinstance(v, float)
                                                  and not math.isfinite(v) else v) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
