"""The ``case: cart`` case study (thesis chapter 2) for the simulate/tune/plot commands.

Spec: ``specs/cart.yaml`` (``CartSpec`` of ``gfstool.cases.cart.spec``: ``plant``, ``sim``, ``cart``; the
hand-tuned ``fis``; the 7-gene ``genome``; the thesis's ``ga``).

- ``problem()``: the genome decoded onto the FIS, every individual simulated over the full horizon
  (``evaluate_cart``); cost J (eq 2.4 made safe, ``|L - x2(500)|``) and the breach depth as a constraint
  (the thesis's breach = +inf is ``ga.constraints: death``).
- ``simulate(fis)``: the metrics beside tables 2.2 / 2.3 (nominal masses) or table 2.4 (its mass cases).
- ``after_tune``: the tuned FIS beside the hand-tuned one and table 2.3, and the issue's target J <= 0.3231;
  with ``validation:``, both on the held-out plants (``heldout``: ``gfstool.cases.cart.heldout``), as
  ``simulate`` reports the simulated FIS there.
- ``plot``: figs 2.5-2.10 and the control surface (``gfstool.cases.cart.plots``).

best.fis carries the genes and the plant params in its header, so ``gfstool simulate --fis best.fis`` of a
run tuned with ``--set plant.params.m1=4`` simulates the plant it was tuned on (a ``--set`` still wins).
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

from gfstool.cases.base import FORMATS, Case, GenomeProblem, Report, Targets, with_failures, with_violations
from gfstool.cases.cart.heldout import heldout_note, heldout_report, heldout_table
from gfstool.cases.cart.model import CartModel, cart_trajectory, evaluate_cart, rigid_body_limit
from gfstool.cases.cart.spec import CartSpec
from gfstool.errors import SpecError
from gfstool.fis.compiled import compile_fis
from gfstool.rundir import jsonable
from gfstool.sim import kernel as kn
from gfstool.sim.settings import ST_MAX_STEPS, ST_NONFINITE, ST_SMALL_STEP, STATUS_NAMES
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec

#: thesis table 2.2 (hand-tuned) and 2.3 (GA), nominal masses m1 = 1, m2 = 2 kg
THESIS_22 = {"t_f": 32.303, "x2_final": 99.999821, "J": 0.32328}
THESIS_23 = {"t_f": 32.308, "x2_final": 99.999999, "J": 0.32311}
#: thesis table 2.4: (m1, m2) -> (theoretical limit as printed, GA FIS, hand-tuned FIS). The first limit is
#: printed 0.3191, a transposition of 0.3219 (thesis-notes erratum).
THESIS_24 = {(1.0, 2.0): (0.3191, 0.3231, 0.3233), (2.0, 4.0): (0.4553, 0.4562, 0.6125),
             (4.0, 8.0): (0.6438, 0.6579, 5.3072), (4.0, 16.0): (0.8312, 0.8434, 3.3240)}
#: the issue's target for the tuned FIS on the nominal plant (table 2.3 0.32311; hand-tuned 0.32319 here)
TARGET_J = 0.3231
METRIC_KEYS = ("J", "t_f", "x2_final", "x1_max", "x2_max", "breach", "failed", "status", "effort", "limit_J",
               "limit_t", "J_ratio", "J_eq24", "nfev")


def metrics_row(m: dict[str, np.ndarray], i: int = 0) -> dict[str, Any]:
    """One individual's metrics as a JSON-able dict (J None on a breach or failure; status by name)."""
    out = {k: jsonable(m[k][i]) for k in METRIC_KEYS if k in m}
    out["status"] = kn.STATUS_NAMES.get(int(m["status"][i]), str(int(m["status"][i])))
    return out


class CartProblem(GenomeProblem):
    """The 7-gene GA problem (picklable: only the validated spec travels; arrays are rebuilt lazily)."""

    def __init__(self, spec: CartSpec):
        if spec.genome is None or spec.genome.is_empty:
            raise SpecError("the cart spec has no genome: section to tune (see specs/cart.yaml)")
        super().__init__(spec)

    @cached_property
    def case(self) -> CartModel:
        return self.spec.cart_model()

    def metrics(self, X: np.ndarray) -> dict[str, np.ndarray]:
        X = np.asarray(X, dtype=float)
        return evaluate_cart(self.genome.compiled, self.genome.decode(X), self.case)

    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Cost J (eq 2.4 made safe; +inf only for a failed simulation) and the constraint
        ``violation.breach``: metres past ``L + breach_tolerance`` (0 = no breach). The thesis's death
        penalty (J = +inf on a breach) is the GA's ``constraints: death``; the metric ``J`` keeps it."""
        m = self.metrics(X)
        wall = self.case.wall  # the carts' largest positions as simulate prints them: mm past the wall
        out = {"cost": m["J_completed"], "t_f": m["t_f"], "x2_final": m["x2_final"],
               "x1_max_minus_L_mm": 1e3 * (m["x1_max"] - wall), "x2_max_minus_L_mm": 1e3 * (m["x2_max"] - wall),
               "breach": m["breach"].astype(float), "effort": m["effort"], "J_ratio": m["J_ratio"]}
        status = m["status"]
        reasons = {STATUS_NAMES[k]: status == k for k in (ST_SMALL_STEP, ST_NONFINITE, ST_MAX_STEPS)}
        return with_failures(with_violations(out, breach=m["breach_depth"]), **reasons)

    def fis_header(self, x: np.ndarray) -> dict[str, Any]:
        return {"case": "cart", "genes": {n: float(v) for n, v in zip(self.space.names, np.asarray(x, float))},
                "plant_params": {k: float(v) for k, v in self.spec.plant.params.items()}}


class CartStudy(Case):
    name = "cart"

    def __init__(self, spec: CartSpec, path: str = "<spec>", overrides: list[str] | None = None):
        self.spec = spec
        self.path = path
        self.overrides = list(overrides or [])

    # ------------------------------------------------------------------------------- building blocks

    def problem(self) -> CartProblem:
        return CartProblem(self.spec)

    @cached_property
    def case(self) -> CartModel:
        return self.spec.cart_model()

    def plant_case(self, fis_header: dict[str, Any] | None = None) -> tuple[CartModel, list[str]]:
        """The cart case, with the plant params a best.fis header records (unless ``--set`` gave them)."""
        notes: list[str] = []
        case = self.case
        got = (fis_header or {}).get("plant_params") or {}
        if got:
            given = {o.split("=", 1)[0].strip() for o in self.overrides}
            use = {k: float(v) for k, v in got.items()
                   if f"plant.params.{k}" not in given and k in case.plant.param_names
                   and float(v) != case.plant.param(k)}
            if use:
                case = case.with_params(**use)
                notes.append("plant params from the FIS header (the run it was tuned on): "
                             + ", ".join(f"{k} = {v:g}" for k, v in use.items()))
        return case, notes

    def masses(self, case: CartModel) -> tuple[float, ...]:
        return tuple(case.plant.param(m) for m in case.cost.masses)

    def nominal(self, case: CartModel) -> bool:
        p = {n: case.plant.param(n) for n in case.plant.param_names}
        return (p.get("m1"), p.get("m2"), p.get("K"), p.get("L"), p.get("F_max"), p.get("horizon")) == \
            (1.0, 2.0, 250.0, 100.0, 1.0, 500.0) and case.cost.band == 1.0

    def run(self, fis: FisSpec | None = None, case: CartModel | None = None) -> dict[str, Any]:
        fis = fis if fis is not None else self.spec.fis
        return metrics_row(evaluate_cart(compile_fis(fis), None, case or self.case))

    def trajectory(self, fis: FisSpec | None = None, case: CartModel | None = None) -> dict[str, np.ndarray]:
        fis = fis if fis is not None else self.spec.fis
        return cart_trajectory(compile_fis(fis), None, case or self.case)

    def supports_traces(self) -> bool:
        return True

    def trace_scenarios(self) -> list[str]:
        return ["plant"]

    def rule_traces(self, fis: FisSpec | None = None, fis_header: dict[str, Any] | None = None,
                    scenarios: list[str] | None = None) -> list:
        """Rule activity along the closed loop (``gfstool.fis.explain.trace``); one scenario, the plant."""
        from gfstool.fis.explain import trace
        from gfstool.sim.closed_loop import Wiring

        case, _ = self.plant_case(fis_header)
        spec = fis if fis is not None else self.spec.fis
        tr = self.trajectory(spec, case)
        w = Wiring.by_name(compile_fis(spec), case.plant, case.cost.inputs, case.cost.outputs)
        x_in = np.stack([tr[case.plant.states[i]] for i in w.in_idx], axis=1)
        u = np.stack([tr[case.plant.inputs[i]] for i in w.out_idx], axis=1)
        return [trace(spec, tr["t"], x_in, u, case.plant.u_lo[w.out_idx], case.plant.u_hi[w.out_idx], "plant",
                      columns=tr)]

    # -------------------------------------------------------------------------------------- commands

    def simulate(self, fis: FisSpec | None = None, controller: str | None = None, *,
                 fis_header: dict[str, Any] | None = None) -> Report:
        if controller not in (None, "fis", "hand", "hand_tuned"):
            raise SpecError(f"unknown controller {controller!r}: the cart case runs one FIS (the spec's "
                            "hand-tuned FIS, or --fis FILE)")
        case, notes = self.plant_case(fis_header)
        m = self.run(fis, case)
        which = "hand-tuned (spec)" if fis is None else f"FIS {fis.name!r}"
        data: dict[str, Any] = {"fis": which, **m,
                                "params": {n: case.plant.param(n) for n in case.plant.param_names},
                                "sim": {"method": case.sim.method, "rtol": case.sim.rtol, "atol": case.sim.atol}}
        tables, notes = [self._table(m, case, fis is None, which)], notes + self._notes(m, case)
        ho = self.heldout({"hand" if fis is None else "fis": fis if fis is not None else self.spec.fis}, case)
        if ho is not None:
            data["heldout"] = ho
            tables.append(heldout_table(ho))
            notes.append(heldout_note(ho))
        return Report(data, tables, notes)

    def heldout(self, fiss: dict[str, FisSpec], case: CartModel | None = None) -> dict[str, Any] | None:
        """The FISs ``fiss`` (label -> spec) on the held-out plants of ``validation:`` (each the plant of ``case``,
        default the trained one, with the scenario's params); None without ``validation:``."""
        v = self.spec.validation
        if v is None:
            return None
        scenarios = {s: dict(sc.params) for s, sc in v.scenarios.items()}
        return heldout_report(fiss, case or self.case, scenarios, v.alpha)

    def _table(self, m: dict[str, Any], case: CartModel, hand: bool, which: str):
        def f(v, fmt):
            return "-" if v is None else format(v, fmt)

        nominal = self.nominal(case)
        J = "breach" if m["breach"] else ("failed" if m["failed"] else f(m["J"], ".7f"))
        rows = [["t_f (s)", f(m["t_f"], ".6f")], ["x2(500) (m)", f(m["x2_final"], ".6f")], ["J", J],
                ["x1_max - L (mm)", f(1e3 * (m["x1_max"] - case.wall), ".4f")],
                ["x2_max - L (mm)", f(1e3 * (m["x2_max"] - case.wall), ".4f")],
                ["rigid-body limit J", f(m["limit_J"], ".4f")],
                ["J / limit - 1 (%)", "-" if m["J"] is None else f(100 * (m["J_ratio"] - 1), ".3f")],
                ["effort (N s)", f(m["effort"], ".4f")], ["status", m["status"]]]
        cols = ["quantity", f"gfstool ({which})"]
        if nominal:
            cols += ["thesis table 2.2 (hand)", "thesis table 2.3 (GA)"]
            th = {0: ("t_f", ".3f"), 1: ("x2_final", ".6f"), 2: ("J", ".5f")}
            for i, r in enumerate(rows):
                if i in th:
                    k, fmt = th[i]
                    r += [format(THESIS_22[k], fmt), format(THESIS_23[k], fmt)]
                elif i == 5:
                    r += ["0.3219 (printed 0.3191)", ""]
                else:
                    r += ["", ""]
        else:
            t24 = THESIS_24.get(self.masses(case)) if len(self.masses(case)) == 2 else None
            if t24 is not None:
                cols += ["thesis table 2.4 (hand)", "thesis table 2.4 (GA)"]
                for i, r in enumerate(rows):
                    r += {2: [format(t24[2], ".4f"), format(t24[1], ".4f")],
                          5: [format(t24[0], ".4f"), ""]}.get(i, ["", ""])
        masses = ", ".join(f"{n} = {case.plant.param(n):g} kg" for n in case.cost.masses)
        return (f"two-cart system ({masses}), {case.sim.method} rtol {case.sim.rtol:g}", cols, rows)

    def _notes(self, m: dict[str, Any], case: CartModel) -> list[str]:
        notes = [f"J = t_f/{case.cost.time_scale:g} + {case.cost.position_weight:g} |L - x2(t_end)|; a cart more "
                 f"than {1e3 * case.cost.breach_tolerance:g} mm past the wall is a failure (J = inf, null in --json)"]
        if m["breach"]:
            notes.append("BREACH: a cart passed the wall; the run was stopped (eq 2.4 is meaningless here)")
        if not self.nominal(case) and THESIS_24.get(self.masses(case)) is None:
            notes.append("no thesis values for these plant params")
        return notes

    def study_targets(self, best: FisSpec, x: np.ndarray) -> Targets:
        """The issue's target for a seed study: J <= 0.3231 on the nominal plant (None elsewhere)."""
        if not self.nominal(self.case):
            return {"met": None, "checks": []}
        J = self.run(best)["J"]
        met = J is not None and J <= TARGET_J
        checks: list[dict[str, Any]] = [{"what": f"J <= {TARGET_J}", "value": J, "met": met}]
        ho = self.heldout({"tuned": best})
        if ho is not None:  # listed beside the target (kind held-out), not counted in met
            for s, d in ho["scenarios"].items():
                r = d["tuned"]
                checks.append({"what": f"held-out {s} ({', '.join(f'{k} = {v:g}' for k, v in d['params'].items())}):"
                               " no breach", "kind": "held-out", "value": jsonable(r["J"]),
                               "t_f": jsonable(r["t_f"]), "past_wall_mm": jsonable(r["past_wall_mm"]),
                               "met": r["feasible"]})
            a = ho["tuned"]
            checks.append({"what": f"held-out J mean / worst / CVaR{ho['alpha']:g}", "kind": "held-out",
                           "value": " / ".join("inf" if not np.isfinite(a["J"][k]) else f"{a['J'][k]:.7f}"
                                               for k in ("mean", "worst", "cvar")),
                           **{k: jsonable(a["J"][k]) for k in ("mean", "worst", "cvar")},
                           "feasible": f"{a['feasible']} of {a['scenarios']}", "met": None})
        return {"met": met, "checks": checks}

    def after_tune(self, best: FisSpec, x: np.ndarray) -> Report:
        tuned = self.run(best)
        hand = self.run(None)
        rows = []
        for k, label, fmt in (("t_f", "t_f (s)", ".6f"), ("x2_final", "x2(500) (m)", ".6f"), ("J", "J", ".7f")):
            row = [label]
            for m in (tuned, hand):
                row.append("-" if m[k] is None else format(m[k], fmt))
            if self.nominal(self.case):
                row += [format(THESIS_23[k], fmt), format(THESIS_22[k], fmt)]
            rows.append(row)
        cols = ["quantity", "GA-tuned", "hand-tuned"]
        if self.nominal(self.case):
            cols += ["thesis table 2.3", "thesis table 2.2"]
        notes = [f"rigid-body limit J {tuned['limit_J']:.4f}; GA J / limit - 1 = "
                 + ("-" if tuned["J"] is None else f"{100 * (tuned['J_ratio'] - 1):.3f} %")]
        if self.nominal(self.case):
            met = tuned["J"] is not None and tuned["J"] <= TARGET_J
            notes.append(f"target J <= {TARGET_J}: {'met' if met else 'NOT met'} ({tuned['J']})")
        data = {"tuned": tuned, "hand": hand, "genes": [float(v) for v in x]}
        tables = [("two-cart system: GA-tuned vs hand-tuned (tables 2.2, 2.3)", cols, rows)]
        ho = self.heldout({"tuned": best, "hand": self.spec.fis})
        if ho is not None:
            data["heldout"] = ho
            tables.append(heldout_table(ho))
            notes.append(heldout_note(ho))
        return Report(data, tables, notes)

    def figure_runs(self, fis: FisSpec | None = None
                    ) -> tuple[dict[str, FisSpec], dict[str, dict[str, np.ndarray]]]:
        """The figures' FISs (label -> spec: the hand-tuned one and ``fis`` as "GA-tuned") and their trajectories
        over the whole horizon (label -> columns; the linear tail records no rows, so it is off here)."""
        specs: dict[str, FisSpec] = {"hand-tuned": self.spec.fis}
        if fis is not None:
            specs["GA-tuned"] = fis
        case = self.case
        runs = {}
        for label, s in specs.items():
            tr = self.trajectory(s, case.with_sim(tail="none"))
            past = max(tr["x1"].max(), tr["x2"].max()) > case.wall + case.cost.breach_tolerance
            runs[label + (" (breach: stopped)" if past else "")] = tr
        return specs, runs

    def plot(self, out_dir: str, fis: FisSpec | None = None, run_dir: str | None = None,
             formats: tuple[str, ...] = FORMATS) -> list[str]:
        from gfstool.cases.cart import plots as cart_plots

        specs, runs = self.figure_runs(fis)
        return cart_plots.case_figures(specs, runs, self.case, out_dir, run_dir, formats)


def mass_limit(m1: float, m2: float) -> float:
    return float(rigid_body_limit(m1 + m2)[1])


def load_case(exp) -> CartStudy:
    spec = validate(CartSpec, exp.data, exp.lines)
    if spec.genome is not None and not spec.genome.is_empty:
        from gfstool.genome.template import build_genome

        build_genome(spec.genome, spec.fis, lines=exp.lines)  # file:line errors for a bad template now
    spec.cart_model()  # SpecError naming a missing param now
    return CartStudy(spec, exp.path, exp.overrides)


__all__ = ["CartProblem", "CartStudy", "THESIS_22", "THESIS_23", "THESIS_24", "TARGET_J",
           "load_case", "mass_limit", "metrics_row"]
