"""Scaling of one cart generation with the population size and with the rule count (issue 8, item 1(c)).

    python bench/bench_scaling.py [--sizes 20,100,1000,10000] [--long-max 1000] [--short 50] [--repeat 3]
                                  [--grids 3,5,7] [--grid-P 40] [--quick]

Population: the wall time of evaluating one generation of the cart problem (the genome of specs/cart_genome.yaml
on specs/cart_fis.yaml, J of docs/cart.md, DOP853 1e-10, numba fast path) for P = 20 ... 10 000, for two
distributions of individuals, each drawn the same way at every size:
  * random: genomes sampled uniformly from the gene space and repaired (a generation 0; many breach the wall and
    stop early, so they are cheaper than converged ones);
  * converged: the hand-tuned genome plus 0.3 % (of each gene's range) Gaussian jitter, repaired (a late
    generation: nearly every run integrates the whole horizon).
At the full 500 s horizon up to --long-max individuals; the larger sizes at a --short horizon (default 20 s),
and the sizes both cover are timed at both, so the per individual cost at the two horizons can be compared.
Also reported: the GA's own ask/tell cost at each size (a trivial cost function), and the evaluation's peak RSS.

Rules: random jitters of an N x N grid cart FIS (N = 3, 5, 7: N terms per input and output, the full N^2 rule
grid), each run over the whole horizon (stop_on_breach off so that runs are comparable), reported per
individual and per right-hand-side evaluation (the FIS is evaluated once per rhs evaluation).

Repeats are interleaved (size by size inside each repeat) and the median is printed.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numba
import numpy as np

from gfstool.cases.cart import evaluate_cart, load_cart_case
from gfstool.fis import compile_fis
from gfstool.ga.executor import measured_call
from gfstool.genome.template import build_genome
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.genome import GenomeSpec
from gfstool.spec.yamlload import load_yaml

REPO = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------------------------- the cart problem
class CartProblem:
    """X (n, 7) -> {"cost": J, "nfev": ...}: the thesis's 7-gene cart genome, J of docs/cart.md (+inf on a breach).
    Built from specs/cart_fis.yaml + cart_plant.yaml + cart_genome.yaml, as tests/cases/cart/test_cart.py does (the
    committed case module, when there is one, is used instead: see ``cart_problem``)."""

    def __init__(self, horizon: float | None = None):
        data, lines = load_yaml(REPO / "specs" / "cart_fis.yaml")
        self.fis_spec = validate(FisSpec, data["fis"], lines, ("fis",))
        gdata, glines = load_yaml(REPO / "specs" / "cart_genome.yaml")
        self.genome = build_genome(validate(GenomeSpec, gdata["genome"], glines, ("genome",)), self.fis_spec,
                                   lines=glines)
        self.space = self.genome.space
        case = load_cart_case(REPO / "specs" / "cart_plant.yaml")
        self.case = case if horizon is None else case.with_sim(t_end=float(horizon))

    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        m = evaluate_cart(self.genome.compiled, self.genome.decode(X), self.case)
        return {"cost": m["J"], "nfev": m["nfev"].astype(float), "breach": m["breach"].astype(float)}

    def repair(self, X: np.ndarray) -> np.ndarray:
        return self.genome.repair(X)

    def initial(self) -> np.ndarray | None:
        return self.genome.initial_genes()

    def to_fis_spec(self, x: np.ndarray) -> FisSpec:
        return self.genome.to_fis_spec(x)


def cart_problem(horizon: float | None = None):
    """The committed cart case's Problem (specs/cart.yaml, case module registered) when it loads, else
    ``CartProblem``. Returns (problem, label)."""
    spec = REPO / "specs" / "cart.yaml"
    if spec.exists():
        try:
            from gfstool.experiment import load_experiment

            over = [] if horizon is None else [f"sim.t_end={float(horizon)}"]
            prob = load_experiment(str(spec), over).load_case().problem()
            return prob, f"specs/cart.yaml case Problem{'' if horizon is None else f' (--set sim.t_end={horizon:g})'}"
        except Exception as exc:  # noqa: BLE001 - not committed/finished yet: build it from the parts
            print(f"  (specs/cart.yaml does not load as a case: {type(exc).__name__}: {exc}; using the parts)")
    return CartProblem(horizon), "cart_fis + cart_plant + cart_genome (as tests/cases/cart/test_cart.py)"


def random_genomes(problem, P: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return problem.repair(problem.space.sample(rng, P))


def converged_genomes(problem, P: int, seed: int, spread: float = 0.003) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x0 = problem.initial()[0]
    width = problem.space.upper - problem.space.lower
    return problem.repair(x0[None] + rng.normal(0.0, spread, (P, len(x0))) * width[None])


def machine() -> str:
    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    la = os.getloadavg()
    return (f"nproc {os.cpu_count()}, CPU {cpu}, numba threads {numba.get_num_threads()}, "
            f"load {la[0]:.1f}/{la[1]:.1f}/{la[2]:.1f}, Python {platform.python_version()}, numpy {np.__version__}")


def metrics_fn(problem):
    """What a generation's evaluation runs, with nfev and breach in its result: the case Problem's ``metrics``
    (its ``evaluate`` is ``metrics`` plus picking keys) or ``CartProblem.evaluate``."""
    return getattr(problem, "metrics", problem.evaluate)


def timed(problem, X):
    """(wall s, cpu s, result, peak RSS MiB) of one evaluation."""
    t0, c0 = time.perf_counter(), time.process_time()
    res, peak, _ = measured_call(metrics_fn(problem), X)
    return time.perf_counter() - t0, time.process_time() - c0, res, peak / 2 ** 20


# ------------------------------------------------------------------------------------------ N x N grid cart FIS
def grid_fis(N: int) -> FisSpec:
    """An N x N refinement of the hand-tuned cart FIS (N odd): x2 = Far, the Close trapezoid split into N - 2
    overlapping pieces, VeryClose; v2 = Negative split into (N-1)/2 pieces, Zero, Positive split likewise;
    F = N triangles centred on linspace(-1, 1, N). Every rule keeps the consequent of its parent cell of the
    hand-tuned grid (Far: push; else push/hold/brake on the sign of v2), so the control surface, and with it
    the trajectory and the number of rhs evaluations, stays close to the 3 x 3 one: what grows is the rule
    count. N = 3 is specs/cart_fis.yaml."""
    if N < 3 or N % 2 == 0:
        raise ValueError("N must be odd and >= 3")
    z, mid, half = 0.2792, (N - 1) // 2, (N - 1) // 2
    b = np.linspace(50.1, 99.9, N - 1)  # Close pieces: plateaus between these, 0.3 m ramps
    x2 = [{"name": "Far", "trap": [0, 0, 49.8, 50.1]}]
    for k in range(N - 2):
        lo = [49.8, 50.1] if k == 0 else [b[k] - 0.3, b[k]]
        hi = [99.9, 100.0] if k == N - 3 else [b[k + 1] - 0.3, b[k + 1]]
        x2.append({"name": f"Close{k}", "trap": lo + hi})
    x2.append({"name": "VeryClose", "tri": [99.9, 100, 100.1]})
    c = np.linspace(0.8, 3.0, half - 1) if half > 1 else np.array([])
    pos = []
    for k in range(half):
        lo = [0.0, z] if k == 0 else [float(c[k - 1]), float(c[k - 1]) + 0.3]
        hi = [6.0, 6.0] if k == half - 1 else [float(c[k]), float(c[k]) + 0.3]
        pos.append(lo + hi)
    neg = [[-p[3], -p[2], -p[1], -p[0]] for p in reversed(pos)]
    v2 = ([{"name": f"Neg{k}", "trap": p} for k, p in enumerate(neg)] + [{"name": "Zero", "tri": [-z, 0, z]}]
          + [{"name": f"Pos{k}", "trap": p} for k, p in enumerate(pos)])
    w = 2.0 / (N - 1)
    out = [{"name": f"F{k}", "tri": [float(ck) - w, float(ck), float(ck) + w]}
           for k, ck in enumerate(np.linspace(-1, 1, N))]
    rules = []
    for i in range(N):
        for j in range(N):
            rules.append(N - 1 if (i == 0 or j < mid) else (mid if j == mid else 0))
    spec = {"name": f"cart{N}x{N}", "exact_centroid": True,
            "inputs": [{"name": "x2", "range": [0, 101], "terms": x2},
                       {"name": "v2", "range": [-6, 6], "terms": v2}],
            "outputs": [{"name": "F", "range": [-2, 2], "default": 0, "terms": out}],
            "rules": {"grid": rules}}
    return FisSpec.model_validate(spec)


def grid_params(c, P: int, seed: int):
    """P variants (the first unchanged): the Far/Close boundary moved by up to +-0.5 m and the Zero velocity
    base scaled by 0.7 ... 1.5 (its neighbours' adjacent corners follow), as bench/bench_cart.py does."""
    p = c.params(P)
    rng = np.random.default_rng(seed)
    ip = p.in_params
    N = int(c.in_start[1])
    s = rng.uniform(-0.5, 0.5, (P - 1, 1))
    ip[1:, 0, 2:4] += s
    ip[1:, 1, 0:2] += s
    k = rng.uniform(0.7, 1.5, (P - 1, 1))
    zero = N + (N - 1) // 2
    ip[1:, zero, [0, 2]] *= k
    ip[1:, zero - 1, 2] = ip[1:, zero, 0]
    ip[1:, zero + 1, 1] = ip[1:, zero, 2]
    return p


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="20,100,1000,10000")
    ap.add_argument("--long-max", type=int, default=1000, help="largest P timed at the full horizon")
    ap.add_argument("--short", type=float, default=20.0, help="shorter horizon (s) for the large sizes")
    ap.add_argument("--short-min", type=int, default=100, help="smallest P also timed at the short horizon")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--converged-max", type=int, default=1000, help="largest P of the converged population")
    ap.add_argument("--grids", default="3,5,7")
    ap.add_argument("--grid-P", type=int, default=40)
    ap.add_argument("--quick", action="store_true", help="smoke run: small sizes, one repeat")
    args = ap.parse_args()
    if args.quick:
        args.sizes, args.long_max, args.repeat, args.grid_P, args.short_min = "20,100", 20, 1, 8, 20
    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"machine: {machine()}")
    full, label = cart_problem()
    short, _ = cart_problem(args.short)
    T = full.case.sim.horizon(full.case.plant) if hasattr(full, "case") else 500.0
    print(f"problem: {label}; horizon {T:g} s (short: {args.short:g} s); sizes {sizes}; "
          f"repeats {args.repeat} (median)")
    t0 = time.perf_counter()
    full.evaluate(random_genomes(full, 2, 0))
    short.evaluate(random_genomes(short, 2, 0))
    print(f"warm-up (numba compilation): {time.perf_counter() - t0:.1f} s")

    # ---------------------------------------------------------------- population scaling
    plan = []  # (dist, horizon label, problem, P)
    for dist in ("random", "converged"):
        for P in sizes:
            if dist == "converged" and P > args.converged_max:
                continue
            if P <= args.long_max:
                plan.append((dist, "full", full, P))
            if P >= args.short_min or P > args.long_max:
                plan.append((dist, "short", short, P))
    pops = {(d, P): (random_genomes if d == "random" else converged_genomes)(full, P, seed=P)
            for d in ("random", "converged") for P in sizes}
    rows: dict[tuple, list] = {k[:2] + (k[3],): [] for k in plan}
    for rep in range(args.repeat):
        for dist, hz, prob, P in plan:
            if P >= 5000 and rep > 0 and not args.quick:  # 10 000 at 50 s: one run is enough (minutes)
                continue
            wall, cpu, res, peak = timed(prob, pops[(dist, P)])
            rows[(dist, hz, P)].append((wall, cpu, float(np.mean(res["nfev"])), float(np.mean(res["breach"])),
                                        peak))
        print(f"  repeat {rep + 1}/{args.repeat} done, load {os.getloadavg()[0]:.1f}")

    print("\n### One generation vs population size (wall = median; per individual = wall / P)")
    print("| individuals | horizon | P | wall s | cpu s | per individual ms | ratio to P=20 | mean nfev | breached "
          "| peak RSS MiB | runs |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    base: dict[tuple, float] = {}
    for dist in ("random", "converged"):
        for hz in ("full", "short"):
            for P in sizes:
                r = rows.get((dist, hz, P))
                if not r:
                    continue
                wall = statistics.median(x[0] for x in r)
                cpu = statistics.median(x[1] for x in r)
                base.setdefault((dist, hz), wall if P == min(p for (d, h, p) in rows if d == dist and h == hz)
                                else None)
                b = base[(dist, hz)]
                hzs = f"{T:g} s" if hz == "full" else f"{args.short:g} s"
                ratio = f"{wall / b:.1f}" if b else "-"
                print(f"| {dist} | {hzs} | {P} | {wall:.2f} | {cpu:.2f} | {1000 * wall / P:.2f} | {ratio} | "
                      f"{statistics.median(x[2] for x in r):.0f} | {100 * statistics.median(x[3] for x in r):.0f} % "
                      f"| {max(x[4] for x in r):.0f} | {len(r)} |")
    for dist in ("random", "converged"):
        r20, r1k = rows.get((dist, "full", 20)), rows.get((dist, "full", 1000))
        if r20 and r1k:
            ratio = statistics.median(x[0] for x in r1k) / statistics.median(x[0] for x in r20)
            print(f"target (P=1000 generation <= 5 x P=20), {dist}, {T:g} s: ratio {ratio:.1f} -> "
                  f"{'MET' if ratio <= 5 else 'MISSED'} (1000/20 = 50 x the work)")

    # ---------------------------------------------------------------- GA overhead alone
    from gfstool.ga.engine import GeneticAlgorithm
    from gfstool.spec.ga import GaSpec

    print("\n### GA ask/tell alone (trivial cost), one generation")
    print("| P | ms per generation | us per individual |")
    print("|---:|---:|---:|")
    for P in sizes:
        ga = GeneticAlgorithm(full.space, GaSpec(population=P), repair=full.repair, seed=1)
        X = ga.ask()
        ga.tell(X.sum(axis=1))
        t0 = time.perf_counter()
        n = 0
        while n < 5:
            X = ga.ask()
            ga.tell(X.sum(axis=1))
            n += 1
        dt = (time.perf_counter() - t0) / n
        print(f"| {P} | {1000 * dt:.2f} | {1e6 * dt / P:.1f} |")

    # ---------------------------------------------------------------- rules scaling
    print(f"\n### Rules: N x N grid cart FIS, P = {args.grid_P} jittered individuals, {T:g} s, every run full "
          f"length (stop_on_breach off), sim {full.case.sim.model_dump(exclude_defaults=True)}")
    case = full.case  # the problem's own plant, integrator and cost settings
    case = type(case)(case.spec, case.plant, case.sim, case.cost.model_copy(update={"stop_on_breach": False}))
    case = case.with_sim(max_steps=1_000_000)  # a chattering variant fails instead of running for minutes
    grids = [int(g) for g in args.grids.split(",")]
    comp = {N: compile_fis(grid_fis(N)) for N in grids}
    prm = {N: grid_params(comp[N], args.grid_P, seed=N) for N in grids}
    for N in grids:  # warm-up (a new FIS structure may mean a new specialisation)
        evaluate_cart(comp[N], comp[N].params(1), case.with_sim(t_end=1.0))
    gr: dict[int, list] = {N: [] for N in grids}
    for _ in range(args.repeat):
        for N in grids:
            t0, c0 = time.perf_counter(), time.process_time()
            m = evaluate_cart(comp[N], prm[N], case)
            gr[N].append((time.perf_counter() - t0, time.process_time() - c0, float(m["nfev"].sum()),
                          float(np.mean(m["breach"])), int(np.sum(m["failed"]))))
    print("| grid | rules | wall s | per individual ms | mean nfev | ns per rhs evaluation (cpu) | breached "
          "| failed |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for N in grids:
        wall = statistics.median(x[0] for x in gr[N])
        cpu = statistics.median(x[1] for x in gr[N])
        nfev = gr[N][0][2]
        print(f"| {N}x{N} | {N * N} | {wall:.2f} | {1000 * wall / args.grid_P:.1f} | {nfev / args.grid_P:.0f} | "
              f"{1e9 * cpu / nfev:.0f} | {100 * gr[N][0][3]:.0f} % | {gr[N][0][4]} |")
    print(f"\nmachine at the end: {machine()}")


if __name__ == "__main__":
    main()
