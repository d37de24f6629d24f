"""Regenerate thesis table 2.4: the GA-tuned and hand-tuned FIS on four mass cases beside the rigid-body limit.

    python scripts/table_2_4.py [--spec specs/cart.yaml] [--seed N] [--out runs/table_2_4] [--json FILE]
                                [--gen0 scaled-hand|scaled-previous|previous|hand]
                                [--ranges thesis|scaled] [--workers N]
                                [--generations N] [--population N] [--set PATH=VALUE ...] [--case M1,M2 ...]

For each (m1, m2) of (1, 2), (2, 4), (4, 8), (4, 16) kg: the rigid-body limit (thesis 2.2.1; the first is
0.3219, printed 0.3191 in the thesis), the hand-tuned FIS's J (a breach is reported as such: the table's
failure, not a number), and a full GA tune (``gfstool tune SPEC --set plant.params.m1=.. --set
plant.params.m2=..``, one run directory per case under ``--out``) with the thesis's GA (20 x 50 unless
``--generations`` / ``--population``). Cost J, breach rule, limit and plant are the spec's, unchanged.

What is tuned per case (the defaults; docs/cart.md "Table 2.4" has the measurements behind them):
- ``--gen0 scaled-hand`` (default): generation 0 is seeded with the hand-tuned genes (made for M = 3 kg) with
  their velocity breakpoints iTrap2 and iTriBase2 multiplied by sqrt(3 / M): with force and path fixed,
  speeds scale as 1/sqrt(M). The seed alone is within 1.62 % of the limit in every case (1.62 / 1.24 / 0.98 /
  0.65 %), and the 3 elites keep it, so the criterion holds for every GA seed. ``scaled-previous``: the best genes of the previous (lighter)
  case, scaled by sqrt(M_prev / M) (better on some GA seeds, but on seeds 3 and 4 the scaled 4/8 solution is a
  poor seed for 4/16: 12.0 and 8.7 %); ``previous``: the same unscaled; ``hand``: the hand-tuned genes unscaled (the spec's
  ``genome.initial: true``; the previous behaviour: they breach on the heavier plants). The seed is written
  into the tune's FIS, so each run directory's run.json records it.
- ``--ranges thesis``: the thesis's gene ranges in every case; ``scaled``: the ranges of iTrap2 and iTriBase2
  ([0.05, 2] m/s, set for 1/2 kg) multiplied by sqrt(3 / M) (measured: not needed once the seed is scaled).
Prints the table with the thesis's values alongside, the configuration used per case, the errors against the
true limit and the 3 % criterion (exit status 1 when it is not met); ``--json`` also writes the numbers.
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

from gfstool.cases.cart.study import THESIS_24  # noqa: E402
from gfstool.experiment import load_experiment  # noqa: E402
from gfstool.expr import compile_expr  # noqa: E402
from gfstool.tune import run_tune  # noqa: E402

MASSES = [(1.0, 2.0), (2.0, 4.0), (4.0, 8.0), (4.0, 16.0)]
CRITERION = 0.03  # "within 3 % of the theoretical rigid body limit in all four cases"
HAND_M = 3.0  # the plant the hand-tuned FIS (and the thesis's gene ranges) were made for: 1 kg + 2 kg
VELOCITY_GENES = ("iTrap2", "iTriBase2")


def _seed_fis(data: dict, genes: dict[str, float]) -> None:
    """Make ``data["fis"]`` the FIS the genome template gives for ``genes``, so that generation 0 (the spec's
    ``genome.initial: true``) is seeded with exactly these genes."""
    out = {}
    for key, pts in data["genome"]["terms"].items():
        out[key] = [float(compile_expr(str(p), genes)(genes)) for p in pts]
    for side in ("inputs", "outputs"):
        for var in data["fis"][side]:
            for i, term in enumerate(var["terms"]):
                pts = out.get(f"{var['name']}.{term['name']}")
                if pts is not None:
                    var["terms"][i] = {"name": term["name"], ("tri" if len(pts) == 3 else "trap"): pts}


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
    ap.add_argument("--gen0", choices=["scaled-hand", "scaled-previous", "previous", "hand"],
                    default="scaled-hand",
                    help="seed of generation 0 (default: the hand-tuned genes, velocities scaled by sqrt(3 kg / M))")
    ap.add_argument("--ranges", choices=["thesis", "scaled"], default="thesis",
                    help="ranges of iTrap2 / iTriBase2 (default: the thesis's; scaled: times sqrt(3 kg / M))")
    ap.add_argument("--workers", type=int, default=None, help="evaluation workers per tune (results do not "
                    "depend on it)")
    ap.add_argument("--case", dest="cases", action="append", default=[],
                    help="only this mass case, M1,M2 (repeatable; default: the four of table 2.4)")
    args = ap.parse_args(argv)
    masses = [tuple(float(v) for v in c.split(",")) for c in args.cases] or MASSES
    for mm in masses:
        if mm not in THESIS_24:
            ap.error(f"--case {mm}: table 2.4 has {', '.join(f'{a:g},{b:g}' for a, b in MASSES)}")
    rows = []
    prev_genes, prev_m = None, HAND_M
    for m1, m2 in masses:
        mass = m1 + m2
        # the thesis's GA (the spec ships the valley polish); a --set ga.thesis=false gives the spec's optimizer
        sets = ["ga.thesis=true"] + args.sets + [f"plant.params.m1={m1:g}", f"plant.params.m2={m2:g}"]
        hand_exp = load_experiment(args.spec, sets)
        study = hand_exp.load_case()
        hand = study.run(None)
        base = hand_exp.data["genome"]["genes"]
        if args.ranges == "scaled":
            k = math.sqrt(HAND_M / mass)
            sets += [f"genome.genes.{g}=[{float(base[g][0]) * k:.6g},{float(base[g][1]) * k:.6g}]"
                     for g in VELOCITY_GENES]
        exp = load_experiment(args.spec, sets)
        ranges = {g: [float(v) for v in exp.data["genome"]["genes"][g]] for g in VELOCITY_GENES}
        if args.gen0 == "hand":
            gen0 = "hand-tuned"
        else:
            if prev_genes is None or args.gen0 == "scaled-hand":  # the hand-tuned genes, made for 1 kg + 2 kg
                hp = hand_exp.load_case().problem()
                seed_genes, src = dict(zip(hp.space.names, hp.initial()[0].tolist())), "hand-tuned"
            else:
                seed_genes, src = dict(prev_genes), f"{prev_m[0]:g}/{prev_m[1]:g} kg best"
            from_hand = prev_genes is None or args.gen0 == "scaled-hand"
            scale = math.sqrt((HAND_M if from_hand else sum(prev_m)) / mass)
            if args.gen0 != "previous" and abs(scale - 1.0) > 1e-12:
                for g in VELOCITY_GENES:
                    seed_genes[g] *= scale
                src += f", v x {scale:.3f}"
            if not (from_hand and abs(scale - 1.0) <= 1e-12):  # else: the spec's own FIS already is the seed
                _seed_fis(exp.data, seed_genes)
            gen0 = src
        t0 = time.perf_counter()
        res = run_tune(exp, str(Path(args.out) / f"m{m1:g}_{m2:g}"), seed=args.seed, generations=args.generations,
                       population=args.population, workers=args.workers, force=True, after_tune=False)
        wall = time.perf_counter() - t0
        tuned = study.run(res.problem.to_fis_spec(res.ga.best_x))
        limit = hand["limit_J"]
        th = THESIS_24[(m1, m2)]
        ga = res.ga.spec
        row = {"m1": m1, "m2": m2, "limit_J": limit, "ga_J": tuned["J"], "hand_J": hand["J"],
               "ga_error": None if tuned["J"] is None else tuned["J"] / limit - 1.0,
               "hand_error": None if hand["J"] is None else hand["J"] / limit - 1.0,
               "hand_breach": hand["breach"],
               "ga_t_f": tuned["t_f"], "ga_x2_final": tuned["x2_final"], "tune_wall_s": wall,
               "run_dir": res.out, "genes": dict(zip(res.problem.space.names, [float(v) for v in res.ga.best_x])),
               "gen0": gen0, "gen0_genes": [float(v) for v in res.problem.initial()[0]],
               "velocity_ranges": ranges, "seed": ga.seed,
               "population": ga.population, "generations": ga.termination.generations,
               "thesis": {"limit_J": th[0], "ga_J": th[1], "hand_J": th[2]}}
        rows.append(row)
        prev_genes, prev_m = row["genes"], (m1, m2)
        print(f"m1 = {m1:g}, m2 = {m2:g}: limit {limit:.4f}, GA {_fmt(tuned['J'])}, hand {_fmt(hand['J'])}"
              f" (gen 0: {gen0}; tune {wall:.1f} s)", file=sys.stderr, flush=True)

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
    line("GA: population x generations, seed", [f"{r['population']} x {r['generations']}, {r['seed']}" for r in rows])
    line("GA: generation 0 seeded with", [r["gen0"] for r in rows])
    line("GA: iTrap2 / iTriBase2 range", [" / ".join(f"[{a:.4g}, {b:.4g}]" for a, b in r["velocity_ranges"].values())
                                          for r in rows])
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
