"""Evaluations per second of gfstool's FIS evaluator vs scikit-fuzzy, pyfuzzylite and simpful, side by side.

Run by hand (not part of the test suite)::

    python bench/bench_fis.py            # ~2-4 minutes on 2 cores
    python bench/bench_fis.py --quick    # smaller time budgets
    python bench/bench_fis.py --gfstool-only   # gfstool's evaluators only
    python bench/bench_fis.py --ref 9177fb9 --repeat 5   # evaluate_fast side by side with a commit

``--ref``: the compiled evaluator (``evaluate_fast``) only, on this tree and on a ``git archive`` of the commit,
in fresh processes interleaved per repetition (``bench/reftree.py``); each figure is process CPU time per
evaluation in microseconds (all threads' time for the parallel P = 1 x B = 1e5 shape), quick budgets.

Two FISs: the thesis's two-cart FIS (``specs/cart_fis.yaml``: 2 inputs, 9 rules, tri/trap) and a 3-input
FIS with 5 triangles per variable and the full 125-rule grid. Two shapes: P = 20 individuals x B = 1 point
(a GA generation evaluating one step) and P = 1 x B = 100 000 points (one controller over a long batch).

Every tool evaluates the same FIS with centroid defuzzification over a 201-point output grid (gfstool
``resolution: 201``; scikit-fuzzy output universes of 201 points (inputs 1011, so that the cart's narrow
MFs' corners lie on its grid); pyfuzzylite ``Centroid(200)`` midpoints; simpful
``subdivisions=200``). gfstool is also timed with its exact centroid (no grid). For P = 20 the peers get 20
prebuilt engines (their per-individual rebuild cost is not counted, which favours them). Scalar peer loops
are timed for a fixed wall-clock budget and reported as evaluations per second; the table states how many
evaluations each figure is based on. Numba's JIT compile time is excluded (one warm-up call) and reported.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if "--child" not in sys.argv:  # a --ref child imports the gfstool of its PYTHONPATH (this tree or the reference)
    sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from fis_peers import fuzzylite_eval, rules_of, to_fuzzylite, to_skfuzzy  # noqa: E402

from gfstool.fis import compile_fis, evaluate  # noqa: E402
from gfstool.spec.base import validate  # noqa: E402
from gfstool.spec.fis import FisSpec  # noqa: E402
from gfstool.spec.yamlload import load_yaml  # noqa: E402

RES = 201


def cart_spec() -> FisSpec:
    data, lines = load_yaml(ROOT / "specs" / "cart_fis.yaml")
    return validate(FisSpec, data["fis"], lines, ("fis",)).model_copy(update={"exact_centroid": False,
                                                                               "resolution": RES})


def big_spec() -> FisSpec:
    terms = [{"name": f"T{j}", "tri": [-1 + 0.5 * (j - 1), -1 + 0.5 * j, -1 + 0.5 * (j + 1)]} for j in range(5)]
    return FisSpec.model_validate({
        "name": "three", "resolution": RES,
        "inputs": [{"name": f"x{i}", "range": [-1, 1], "terms": terms} for i in range(3)],
        "outputs": [{"name": "u", "range": [-1, 1], "terms": terms}],
        "rules": {"grid": [(i + j + k) % 5 for i in range(5) for j in range(5) for k in range(5)]}})


def inputs(spec: FisSpec, n: int, seed: int = 0) -> np.ndarray:
    """Uniform over the part of each range that the MFs cover (the cart's x2 universe [0, 101] extends past
    VeryClose's foot at 100.1, where no rule fires and scikit-fuzzy raises)."""
    rng = np.random.default_rng(seed)
    lo = np.array([max(v.range[0], min(t.params[0] for t in v.terms)) for v in spec.inputs])
    hi = np.array([min(v.range[1], max(t.params[-1] for t in v.terms)) for v in spec.inputs])
    return lo + (hi - lo) * rng.random((n, len(lo)))


#: the clock of ``timed``: wall time; process CPU time in a ``--ref`` child (a loaded machine's waits are not counted)
CLOCK = [time.perf_counter]


def timed(fn, budget: float, min_calls: int = 1) -> tuple[float, int]:
    """(seconds per call, calls) running fn repeatedly for about ``budget`` seconds (at least min_calls)."""
    calls = 0
    clock = CLOCK[0]
    t0 = clock()
    while True:
        fn()
        calls += 1
        dt = clock() - t0
        if calls >= min_calls and dt >= budget:
            return dt / calls, calls


# ---------------------------------------------------------------- peers, scalar loops
def simpful_system(spec: FisSpec):
    import simpful as sf

    fs = sf.FuzzySystem(show_banner=False, verbose=False)
    for v in spec.inputs + spec.outputs:
        sets = []
        for t in v.terms:
            mf = sf.Triangular_MF(*t.params) if t.type == "tri" else sf.Trapezoidal_MF(*t.params)
            sets.append(sf.FuzzySet(function=mf, term=t.name))
        fs.add_linguistic_variable(v.name, sf.LinguisticVariable(sets, universe_of_discourse=list(v.range)))
    text = []
    for ante, conn, _w, cons in rules_of(spec):
        lhs = f" {conn.upper()} ".join(f"({var} IS {t})" for var, (t, _neg) in ante.items())
        (out, term), = cons.items()
        text.append(f"IF {lhs} THEN ({out} IS {term})")
    fs.add_rules(text)
    return fs


def bench_peer_scalar(name, make, call, spec, x, budget):
    """Scalar loop over the rows of x (cycled) on one engine, and the P = 20 variant (20 engines, 1 point)."""
    engine = make()
    i = [0]

    def one():
        call(engine, x[i[0] % len(x)])
        i[0] += 1

    one()  # warm-up
    per, n = timed(one, budget)
    return 1.0 / per, n


def run(quick: bool, gfstool_only: bool = False, fast_only: bool = False) -> list[dict]:
    """The table's rows; ``fast_only``: the compiled evaluator's rows only (the ``--ref`` child)."""
    budget = 0.5 if quick else 2.0
    warnings.simplefilter("ignore")
    try:
        from gfstool.fis.fast import evaluate_fast
    except Exception:  # noqa: BLE001 - optional kernel
        evaluate_fast = None
    if not gfstool_only:
        import skfuzzy.control as ctrl

    rows = []
    for label, spec in (("cart (2 in, 9 rules)", cart_spec()), ("3 in, 125 rules", big_spec())):
        c = compile_fis(spec)
        c_exact = compile_fis(spec.model_copy(update={"exact_centroid": True}))
        P = 20
        x20 = inputs(spec, P, 1)[:, None, :]  # (20, 1, n_in)
        xb = inputs(spec, 100_000, 2)
        params20 = c.params(P)
        # perturb: every individual its own output centres (a realistic GA population)
        params20.out_params[:, :, :3] += np.linspace(-0.05, 0.05, P)[:, None, None]
        params20_e = c_exact.params(P)
        params20_e.out_params[:, :, :3] += np.linspace(-0.05, 0.05, P)[:, None, None]

        def add(tool, shape, evals_per_s, n_evals, note=""):
            rows.append({"fis": label, "tool": tool, "shape": shape, "evals_s": evals_per_s, "n": n_evals,
                         "note": note})

        if not fast_only:  # gfstool numpy
            per, n = timed(lambda: evaluate(c, params20, x20), budget, 3)
            add("gfstool evaluate (numpy, grid 201)", "P=20 x B=1", P / per, n * P)
            per, n = timed(lambda: evaluate(c_exact, params20_e, x20), budget, 3)
            add("gfstool evaluate (numpy, exact centroid)", "P=20 x B=1", P / per, n * P)
            per, n = timed(lambda: evaluate(c, None, xb), budget, 1)
            add("gfstool evaluate (numpy, grid 201)", "P=1 x B=1e5", len(xb) / per, n * len(xb))
            per, n = timed(lambda: evaluate(c_exact, None, xb), budget, 1)
            add("gfstool evaluate (numpy, exact centroid)", "P=1 x B=1e5", len(xb) / per, n * len(xb))
        if evaluate_fast is not None:
            for cc, pp, tag in ((c, params20, "grid 201"), (c_exact, params20_e, "exact centroid")):
                t0 = time.perf_counter()
                evaluate_fast(cc, pp, x20)
                evaluate_fast(cc, None, xb[:5000])
                jit = time.perf_counter() - t0
                per, n = timed(lambda: evaluate_fast(cc, pp, x20), budget, 3)
                add(f"gfstool evaluate_fast (numba, {tag})", "P=20 x B=1", P / per, n * P,
                    f"first calls incl. JIT {jit:.1f} s")
                per, n = timed(lambda: evaluate_fast(cc, None, xb), budget, 1)
                add(f"gfstool evaluate_fast (numba, {tag})", "P=1 x B=1e5", len(xb) / per, n * len(xb),
                    f"{os.cpu_count()} threads")

        if gfstool_only or fast_only:
            continue
        # scikit-fuzzy
        # input universes with step 0.1 on the cart's x2 (1011 points on [0, 101]) so that its corners 49.8,
        # 50.1, 99.9, 100, 100.1 lie on scikit-fuzzy's grid
        system = to_skfuzzy(spec, RES, 1011)
        sims = [ctrl.ControlSystemSimulation(system, cache=False) for _ in range(P)]
        names = [v.name for v in spec.inputs]

        def sk_one(sim, row):
            for name_, val in zip(names, row):
                sim.input[name_] = float(val)
            sim.compute()
            return sim.output[spec.outputs[0].name]

        per, n = timed(lambda: [sk_one(sims[p], x20[p, 0]) for p in range(P)], budget, 1)
        add("scikit-fuzzy ControlSystemSimulation (scalar)", "P=20 x B=1", P / per, n * P, "20 prebuilt simulations")
        k = [0]

        def sk_scalar():
            sk_one(sims[0], xb[k[0] % len(xb)])
            k[0] += 1

        per, n = timed(sk_scalar, budget, 1)
        add("scikit-fuzzy ControlSystemSimulation (scalar)", "P=1 x B=1e5", 1 / per, n,
            f"scalar loop, {n} points timed")
        nb_arr = 2000

        def sk_array():
            sim = sims[1]
            for name_, col in zip(names, xb[:nb_arr].T):
                sim.input[name_] = col
            sim.compute()

        per, n = timed(sk_array, budget, 1)
        add("scikit-fuzzy ControlSystemSimulation (array input)", "P=1 x B=1e5", nb_arr / per, n * nb_arr,
            f"array of {nb_arr} points timed")

        # pyfuzzylite
        import fuzzylite as fl

        engines = [to_fuzzylite(spec, RES - 1) for _ in range(P)]

        def fl_one(eng, row):
            for name_, val in zip(names, row):
                eng.input_variable(name_).value = float(val)
            eng.process()
            return eng.output_variable(spec.outputs[0].name).value

        per, n = timed(lambda: [fl_one(engines[p], x20[p, 0]) for p in range(P)], budget, 1)
        add("pyfuzzylite Engine.process (scalar)", "P=20 x B=1", P / per, n * P, "20 prebuilt engines")
        k2 = [0]

        def fl_scalar():
            fl_one(engines[0], xb[k2[0] % len(xb)])
            k2[0] += 1

        per, n = timed(fl_scalar, budget, 1)
        add("pyfuzzylite Engine.process (scalar)", "P=1 x B=1e5", 1 / per, n, f"scalar loop, {n} points timed")
        per, n = timed(lambda: fuzzylite_eval(engines[1], spec, xb), budget, 1)
        add("pyfuzzylite Engine.process (numpy array input)", "P=1 x B=1e5", len(xb) / per, n * len(xb),
            f"fuzzylite {fl.__version__}")

        # simpful
        try:
            import simpful  # noqa: F401

            systems = [simpful_system(spec) for _ in range(P)]
            out_name = spec.outputs[0].name

            def sf_one(fs, row):
                for name_, val in zip(names, row):
                    fs.set_variable(name_, float(val))
                return fs.Mamdani_inference([out_name], subdivisions=RES - 1)[out_name]

            per, n = timed(lambda: [sf_one(systems[p], x20[p, 0]) for p in range(P)], budget, 1)
            add("simpful Mamdani_inference (scalar)", "P=20 x B=1", P / per, n * P, "20 prebuilt systems")
            k3 = [0]

            def sf_scalar():
                sf_one(systems[0], xb[k3[0] % len(xb)])
                k3[0] += 1

            per, n = timed(sf_scalar, budget, 1)
            add("simpful Mamdani_inference (scalar)", "P=1 x B=1e5", 1 / per, n, f"scalar loop, {n} points timed")
            # sanity: simpful agrees with gfstool on a few points (same grid size, different sampling)
            ys = np.array([sf_one(systems[0], r) for r in xb[:20]])
            yg = evaluate(c_exact, None, xb[:20])[:, 0]
            rows.append({"fis": label, "check": f"simpful vs gfstool exact: max |dy| = {np.abs(ys - yg).max():.2e}"})
        except ImportError:
            rows.append({"fis": label, "check": "simpful not installed"})

        # sanity: the peers agree with gfstool on the timed FIS
        yg = evaluate(c_exact, None, xb[:50])[:, 0]
        yf = fuzzylite_eval(engines[2], spec, xb[:50])[:, 0]
        ysk = np.array([sk_one(sims[2], r) for r in xb[:50]])
        rows.append({"fis": label, "check": f"pyfuzzylite vs gfstool exact: max |dy| = {np.abs(yf - yg).max():.2e}; "
                                            f"scikit-fuzzy: {np.abs(ysk - yg).max():.2e}"})
    return rows


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import fuzzylite
    import numpy
    import skfuzzy

    try:
        import numba
        nbv = numba.__version__
    except ImportError:
        nbv = "-"
    try:
        import simpful
        sfv = getattr(simpful, "__version__", "installed")
    except ImportError:
        sfv = "-"
    return (f"{cpu}, {os.cpu_count()} cores; Python {platform.python_version()}, numpy {numpy.__version__}, "
            f"numba {nbv}, scikit-fuzzy {skfuzzy.__version__}, pyfuzzylite {fuzzylite.__version__}, simpful {sfv}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--gfstool-only", action="store_true", help="time gfstool's evaluators only (no peers)")
    ap.add_argument("--ref", help="evaluate_fast only, side by side with this commit (interleaved processes)")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions per tree with --ref")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:  # one JSON line: microseconds of process CPU time per evaluation
        CLOCK[0] = time.process_time
        rows = run(True, fast_only=True)
        print(json.dumps({f"{r['fis'].split(' (')[0]} {r['tool'].split('(numba, ')[1][:-1]} {r['shape']} us":
                          1e6 / r["evals_s"] for r in rows if "evals_s" in r}))
        return
    if args.ref:
        sys.path.insert(0, str(ROOT / "bench"))
        from reftree import side_by_side

        side_by_side(__file__, args.ref, [], args.repeat)
        return
    rows = run(args.quick, args.gfstool_only)
    print(machine())
    for fis in dict.fromkeys(r["fis"] for r in rows):
        print(f"\n## {fis}")
        for shape in ("P=20 x B=1", "P=1 x B=1e5"):
            sel = [r for r in rows if r["fis"] == fis and r.get("shape") == shape]
            if not sel:
                continue
            base = max(r["evals_s"] for r in sel if r["tool"].startswith("gfstool evaluate (numpy, grid"))
            print(f"\n{shape}\n| tool | evaluations/s | vs gfstool numpy grid | note |\n|---|---:|---:|---|")
            for r in sel:
                print(f"| {r['tool']} | {r['evals_s']:,.0f} | {r['evals_s'] / base:.3g}x | "
                      f"{r['note'] or ''} ({r['n']:,} evaluations timed) |")
        for r in rows:
            if r["fis"] == fis and "check" in r:
                print(f"\n{r['check']}")


if __name__ == "__main__":
    main()
