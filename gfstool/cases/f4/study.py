"""The ``case: f4`` case study (thesis chapter 3) for the tune/simulate/plot commands (``F4Study``).

- ``problem()``: the fuzzy PID's genome (``genome:`` over the ``fis:`` template) evaluated on the training set
  (``train.conditions`` and the ``train.family`` plants; ``F4Spec.training_conditions``) with the selected
  named cost and the FV band as a constraint; or, with ``train.controller``, a pid_ga controller's gains.
- ``simulate(fis, controller)``: metrics per condition beside the thesis's numbers; ``sweep(...)``: the
  degradation sweep (``gfstool.cases.f4.sweep``).
- ``after_tune(best, x)``: the tuned fuzzy PID, a tuned fixed PID (same cost, same seed), Bossert & Cohen's
  PID and the root-locus gain on all four conditions, in the form of tables 3.2-3.4, the issue's targets, and
  the held-out report (``validation``: the validation conditions and their mean / worst / CVaR).
- ``plot(...)``: step responses per controller, the fuzzy PID's gains over time, MF partitions, GA history.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np

from gfstool.cases.base import FORMATS, Case, GenomeProblem, Report, Targets, with_failures, with_violations
from gfstool.cases.f4.model import (
    F4Case,
    SimResult,
    compile_f4,
    compile_plants,
    costs_of,
    fuzzy_pid_controller,
    named_controller,
    simulate,
    simulate_gains,
)
from gfstool.cases.f4.pid_ga import PidGaProblem, tune_pid_ga
from gfstool.cases.f4.spec import F4Spec, FuzzyPidControllerSpec, PidGaSpec, training_plants
from gfstool.cases.f4.sweep import (  # noqa: F401 - re-exported
    parse_sweep,
    region_end,
    run_sweep,
    sweep_controller,
    sweep_plants,
)
from gfstool.errors import SpecError
from gfstool.spec.wording import did_you_mean
from gfstool.fis.compiled import compile_fis
from gfstool.metrics.aggregate import summarize
from gfstool.metrics.cost import trace_cost, weighted_cost
from gfstool.metrics.objectives import objective_values, with_objectives
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec

CaseSpec = F4Spec
METRICS = ("Ts", "Tr", "Tp", "Mp", "FV")

#: The thesis's numbers (Ts, Tr, Tp, Mp, FV): tables 3.2-3.4 (fuzzy PID by cost; Bossert & Cohen's rows).
THESIS: dict[str, dict[str, tuple[float, ...]]] = {
    "fuzzy_pid/original": {"approach": (1.86, 0.26, 0.66, 1.396, 1.00), "degraded": (1.87, 0.25, 0.66, 1.428, 1.00),
                           "subsonic": (0.93, 0.38, 3.91, 1.022, 1.00), "supersonic": (3.84, 0.73, 11.10, 1.018, 1.01)},
    "fuzzy_pid/modified": {"approach": (4.96, 0.34, 1.43, 1.031, 1.00), "degraded": (4.47, 0.33, 0.66, 1.043, 1.00),
                           "subsonic": (7.97, 0.59, 4.09, 1.026, 1.00), "supersonic": (15.53, 0.73, 11.74, 1.020, 1.00)},
    "pid_bossert": {"approach": (7.08, 1.27, 4.98, 1.023, 1.00), "degraded": (8.0, 1.03, 1.35, 1.045, 1.01)},
    "root_locus": {"approach": (23.6, 1.09, 3.14, 1.09, 0.62), "degraded": (25.8, 1.16, 3.57, 1.42, 0.77)},
    "bossert_fuzzy": {"approach": (1.65, 1.68, 1.74, 1.013, 1.00), "degraded": (1.66, 1.69, 1.75, 1.014, 1.00)},
}
REPORT_ORDER = ("fuzzy_pid", "pid_ga", "pid_bossert", "root_locus")


def thesis_row(controller: str, cost: str, condition: str) -> tuple[float, ...] | None:
    key = f"{controller}/{cost}" if controller == "fuzzy_pid" else controller
    return THESIS.get(key, {}).get(condition)


def _r4(v: float) -> float:
    """4 significant digits for tables (inf stays inf)."""
    v = float(v)
    return float(f"{v:.4g}") if math.isfinite(v) else v


def _num(v: float) -> float | None:
    """JSON-able metric: non-finite (diverged, never settled) -> None."""
    v = float(v)
    return v if math.isfinite(v) else None


class F4Problem(GenomeProblem):
    """The fuzzy-PID GA problem (picklable: only the validated spec travels; arrays are rebuilt lazily)."""

    _state_keys = ("spec", "cost_name")

    def __init__(self, spec: F4Spec):
        if spec.genome is None or spec.genome.is_empty:
            raise SpecError("the F-4 spec has no genome: section to tune (see specs/f4.yaml)")
        if spec.genome.scales:
            raise SpecError("genome.scales: the F-4 case takes its scaling from fuzzy_pid: (in_scale, out_scale)")
        self.cost_name = spec.selected_cost
        super().__init__(spec)

    def fis_template(self) -> FisSpec:
        fis = self.spec.fuzzy_fis()
        if fis is None:  # F4Spec guarantees a mimo fuzzy_pid with a FIS when genome: is present
            raise SpecError("the genome needs the mimo fuzzy_pid arrangement and a fis: template")
        return fis

    @cached_property
    def case(self) -> F4Case:
        """The training set (``train.conditions`` and the ``train.family`` plants) compiled."""
        return compile_plants(self.spec, training_plants(self.spec))

    @cached_property
    def cost(self):
        return costs_of(self.spec)[self.cost_name]

    def simulate(self, X: np.ndarray, case: F4Case | None = None) -> SimResult:
        X = np.asarray(X, dtype=float)
        case = case or self.case
        params = self.genome.decode(X)
        ctrl = fuzzy_pid_controller(self.spec.fuzzy_pid, case, params, fis=self.genome.compiled)  # type: ignore[arg-type]
        return simulate(case, ctrl, X.shape[0], engine=self.spec.settings.engine)

    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        res = self.simulate(X)
        m = res.metrics()
        out = {"cost": weighted_cost(self.cost, m, {"sat_frac": res.sat_frac})}
        for k in METRICS + ("overshoot",):  # the first training condition's metrics
            out[k] = np.asarray(m.get(k)[:, 0], dtype=float)
        diverged = np.asarray(m.diverged, dtype=bool).reshape(out["cost"].size, -1).any(axis=1)
        with_failures(out, diverged=diverged)  # a condition went past the divergence bound (or non-finite)
        if self.spec.objectives is not None:
            names = self.objective_names
            with_objectives(out, names, objective_values(names, m, self.cost.aggregate, {"sat_frac": res.sat_frac}))
        band = self.spec.fv_band
        if band is None:
            return out
        fv = np.asarray(m.get("FV"), dtype=float).reshape(out["cost"].size, -1)
        return with_violations(out, fv=np.maximum(np.abs(fv - 1.0) - band, 0.0).max(axis=1))

    @property
    def objective_names(self) -> tuple[str, ...]:
        """The spec's ``objectives:`` (several: NSGA-II; ``evaluate`` adds ``objective.<name>`` (n,))."""
        return tuple(self.spec.objectives.names) if self.spec.objectives is not None else ()

    @property
    def violation_names(self) -> tuple[str, ...]:
        return ("fv",) if self.spec.fv_band is not None else ()

    @property
    def objectives_pick(self) -> str | None:
        return self.spec.objectives.pick if self.spec.objectives is not None else None

    def fis_header(self, x: np.ndarray) -> dict[str, Any]:
        fz = self.spec.fuzzy_pid
        return {"case": "f4", "cost": self.cost_name, "arrangement": fz.arrangement,  # type: ignore[union-attr]
                "scaling": {"inputs": f"(v + {fz.in_offset:g}) / {fz.in_scale:g}",  # type: ignore[union-attr]
                            "outputs": {"Kp": fz.out_scale[0], "Ki": fz.out_scale[1], "Kd": fz.out_scale[2]}}}  # type: ignore[union-attr]


class F4Study(Case):
    """The ``case: f4`` study: tune the fuzzy PID, simulate and compare the controllers, the sweep, figures."""

    name = "f4"

    def __init__(self, spec: F4Spec, path: str = "<spec>"):
        self.spec = spec
        self.path = path
        self._pid_ga: dict[str, np.ndarray] = {}

    # -------------------------------------------------------------------------------- building blocks

    def problem(self) -> F4Problem | PidGaProblem:
        """The fuzzy PID's genome problem, or (``train.controller``) the named pid_ga controller's three gains."""
        if self.spec.train.controller is not None:
            return PidGaProblem(self.spec, self.spec.train.controller)
        return F4Problem(self.spec)

    def controller_names(self) -> list[str]:
        return list(self.spec.controllers)

    def check_controller(self, name: str) -> None:
        if name not in self.spec.controllers:
            raise SpecError(f"unknown controller {name!r}{did_you_mean(name, self.spec.controllers)}; "
                            f"known: {', '.join(self.spec.controllers)}")

    def pid_ga_gains(self, name: str = "pid_ga") -> np.ndarray:
        """The ``pid_ga`` controller's gains: tuned once per case object (same cost and seed as the spec)."""
        if name not in self._pid_ga:
            gains, _, _ = tune_pid_ga(self.spec, name)
            self._pid_ga[name] = gains
        return self._pid_ga[name]

    def horizon(self, name: str) -> float:
        c = self.spec.controllers[name]
        return float(c.horizon) if c.horizon is not None else float(self.spec.settings.horizon)

    def fuzzy_structure(self, fis: FisSpec | None):
        """(compiled FIS, FisSpec) the fuzzy_pid controller runs: ``fis`` (e.g. a tuned one) or the spec's."""
        f = fis if fis is not None else self.spec.fuzzy_fis()
        if self.spec.fuzzy_pid is None:
            raise SpecError("the spec has no fuzzy_pid: section")
        if self.spec.fuzzy_pid.arrangement != "mimo":
            if fis is not None:
                raise SpecError("--fis needs fuzzy_pid.arrangement: mimo (one FIS e, e_int, e_der -> Kp, Ki, Kd)")
            return None, None
        if f is None or (len(f.inputs), len(f.outputs)) != (3, 3):
            n = (len(f.inputs), len(f.outputs)) if f is not None else (0, 0)
            raise SpecError(f"the fuzzy PID needs a FIS with 3 inputs (e, e_int, e_der) and 3 outputs (Kp, Ki, Kd), "
                            f"got {n[0]} and {n[1]}")
        return compile_fis(f), f

    def build(self, name: str, case: F4Case, fis: FisSpec | None = None):
        """The named controller on ``case`` (pid_ga tuned on demand, fuzzy_pid with ``fis`` if given)."""
        self.check_controller(name)
        c = self.spec.controllers[name]
        if isinstance(c, PidGaSpec):
            return named_controller(self.spec, name, case, gains=self.pid_ga_gains(name))
        if isinstance(c, FuzzyPidControllerSpec):
            compiled, _ = self.fuzzy_structure(fis)
            if compiled is None:  # three-FIS arrangement: the spec's own FISs
                return named_controller(self.spec, name, case)
            return fuzzy_pid_controller(self.spec.fuzzy_pid, case, None, fis=compiled)  # type: ignore[arg-type]
        return named_controller(self.spec, name, case)

    def run(self, name: str, fis: FisSpec | None = None, conditions=None, horizon: float | None = None,
            gains: bool = False):
        """Simulate controller ``name`` on ``conditions`` (default all): SimResult (and gains if asked)."""
        case = compile_f4(self.spec, conditions=conditions, horizon=horizon or self.horizon(name))
        ctrl = self.build(name, case, fis)
        if gains:
            return simulate_gains(case, ctrl, 1, engine=self.spec.settings.engine)
        return simulate(case, ctrl, 1, engine=self.spec.settings.engine)

    def metrics(self, name: str, fis: FisSpec | None = None) -> dict[str, dict[str, float]]:
        res = self.run(name, fis)
        m = res.metrics()
        return {cond: {k: float(m.get(k)[0, s]) for k in METRICS} for s, cond in enumerate(res.names)}

    # ------------------------------------------------------------------------------------- commands

    def simulate(self, fis: FisSpec | None = None, controller: str | None = None, *,
                 fis_header: dict[str, Any] | None = None) -> Report:
        """Metrics per condition beside the thesis's (``fis_header`` is not needed: the scaling is the spec's)."""
        if controller is None:
            controller = "fuzzy_pid" if (fis is not None or self.spec.fuzzy_pid is not None) \
                and "fuzzy_pid" in self.spec.controllers else next(iter(self.spec.controllers), None)
            if controller is None:
                raise SpecError("the spec names no controllers")
        self.check_controller(controller)
        if fis is not None and not isinstance(self.spec.controllers[controller], FuzzyPidControllerSpec):
            raise SpecError(f"--fis applies to the fuzzy_pid controller, not {controller!r}")
        table = self.metrics(controller, fis)
        data = {"controller": controller,
                "conditions": {c: {k: _num(v) for k, v in row.items()} for c, row in table.items()}}
        cost = self.spec.selected_cost
        rows = []
        for c, row in table.items():
            rows.append([c, "gfstool"] + [_r4(row[k]) for k in METRICS])
            th = thesis_row(controller, cost, c)
            if th is not None:
                rows.append(["", "thesis"] + list(th))
        notes = [f"horizon {self.horizon(controller):g} s, dt {self.spec.settings.dt:g} s; inf = diverged or "
                 "not settled within the horizon (null in --json)"]
        if controller == "fuzzy_pid" and fis is None:
            notes.append("fuzzy_pid: the spec's own FIS (untuned); `gfstool tune` tunes it, `--fis RUN/best.fis` "
                         "simulates a tuned one")
        horizon = self.horizon(controller)
        late = [c for c, row in table.items() if horizon - self.spec.settings.dt <= row["Tp"] < float("inf")]
        if late:
            notes.append(f"Tp = the horizon ({', '.join(late)}): the largest value is the last sample, the "
                         "response was still rising")
        if controller == "pid_ga":
            g = self.pid_ga_gains(controller)
            notes.append(f"pid_ga gains (GA, cost {cost}, seed {self._seed()}): kp {g[0]:.4g}, ki {g[1]:.4g}, "
                         f"kd {g[2]:.4g}")
        cols = ["condition", "source", "Ts (s)", "Tr (s)", "Tp (s)", "Mp (deg)", "FV (deg)"]
        return Report(data, [(f"F-4 {controller}" + (f" (thesis: cost {cost})" if controller == "fuzzy_pid" else ""),
                              cols, rows)], notes)

    def sweep(self, sweep: str, controller: str | None = None, fis: FisSpec | None = None, *,
              out: str | None = None, formats: tuple[str, ...] = FORMATS) -> Report:
        """The degradation sweep (``run_sweep``); its figure goes to ``out`` (default ``figures``)."""
        return run_sweep(self, sweep, controller, fis, out, tuple(formats))

    def _seed(self) -> int:
        return self.spec.ga.seed if self.spec.ga is not None else 1

    def after_tune(self, best: FisSpec, x: np.ndarray) -> Report:
        if self.spec.train.controller is not None:  # a pid_ga tune: best is that PID as a FIS
            self._pid_ga[self.spec.train.controller] = np.asarray(x, dtype=float)
        cost = self.spec.selected_cost
        names = [n for n in REPORT_ORDER if n in self.spec.controllers]
        results = {n: self.metrics(n, best if n == "fuzzy_pid" else None) for n in names}
        conds = list(self.spec.conditions)
        rows = []
        for c in conds:
            for n in names:
                r = results[n][c]
                rows.append([c, n] + [_r4(r[k]) for k in METRICS])
                th = thesis_row(n, cost, c)
                if th is not None:
                    rows.append(["", "  thesis"] + list(th))
            bf = thesis_row("bossert_fuzzy", cost, c)
            if bf is not None:
                rows.append(["", "B&C fuzzy"] + list(bf))
        targets = self.targets(results.get("fuzzy_pid", {}), cost)
        data: dict[str, Any] = {"cost": cost,
                                "controllers": {n: {c: {k: _num(v) for k, v in r.items()} for c, r in res.items()}
                                                for n, res in results.items()},
                                "targets": targets}
        notes = ["thesis: the thesis's row for the line above; B&C fuzzy: Bossert & Cohen's fuzzy controller "
                 "(thesis table 3.2, for comparison); inf = diverged or not settled in the horizon"]
        if "pid_ga" in results:
            g = self.pid_ga_gains()
            data["pid_ga_gains"] = [float(v) for v in g]
            notes.append(f"pid_ga: GA on {', '.join(self.spec.controllers['pid_ga'].conditions)} "  # type: ignore[union-attr]
                         f"with cost {cost}, seed {self._seed()}: kp {g[0]:.4g}, ki {g[1]:.4g}, kd {g[2]:.4g}")
        for t in targets.get("checks", []):
            notes.append(f"target {t['what']}: {'met' if t['met'] else 'NOT met'} ({t['value']})")
        title = f"F-4 step metrics, tuned with cost {cost!r} on {', '.join(self.spec.training_conditions())} " \
                "(tables 3.2-3.4)"
        tables = [(title, ["condition", "controller", "Ts (s)", "Tr (s)", "Tp (s)", "Mp (deg)", "FV (deg)"], rows)]
        val = self.validation(best)
        if val is not None:
            data["heldout"] = val
            tables.append(validation_table(val))
            notes.append(validation_note(val))
        return Report(data, tables, notes)

    def validation(self, best: FisSpec) -> dict[str, Any] | None:
        """The tuned fuzzy PID on the held-out conditions (``F4Spec.validation_conditions``): per condition its
        cost, metrics and the thesis's Ts, and the mean / worst / CVaR of the cost and of Ts over the set
        (``gfstool.metrics.aggregate.summarize``). None without a fuzzy_pid controller or held-out conditions."""
        names = self.spec.validation_conditions()
        if not names or "fuzzy_pid" not in self.spec.controllers:
            return None
        cost, alpha = self.spec.selected_cost, self.spec.train.cvar_alpha
        res = self.run("fuzzy_pid", best, conditions=names)
        m = res.metrics()
        per_cond = trace_cost(costs_of(self.spec)[cost], m, {"sat_frac": res.sat_frac})[0]  # (S,)
        per: dict[str, Any] = {}
        for s, n in enumerate(names):
            th = thesis_row("fuzzy_pid", cost, n)
            ts = float(m.Ts[0, s])
            per[n] = {"cost": _num(per_cond[s]), **{k: _num(m.get(k)[0, s]) for k in METRICS},
                      "thesis_Ts": None if th is None else th[0],
                      "beats_thesis": None if th is None else bool(ts < th[0])}
        agg = {what: {k: _num(v) for k, v in summarize(vals, alpha).items()}
               for what, vals in (("cost", per_cond), ("Ts", np.asarray(m.Ts[0], dtype=float)))}
        return {"conditions": names, "training": self.spec.training_conditions(), "cost_name": cost,
                "cvar_alpha": alpha, "per_condition": per, "aggregates": agg}

    def study_targets(self, best: FisSpec, x: np.ndarray) -> Targets:
        """The after-tune targets of the tuned fuzzy PID alone (no pid_ga tune): for seed studies. The checks
        also list, as ``kind: held-out`` entries that do not count toward ``met``, each held-out condition's Ts
        beside the thesis's and the validation aggregates (the seed table of docs/f4.md)."""
        t = self.targets(self.metrics("fuzzy_pid", best), self.spec.selected_cost)
        val = self.validation(best)
        if val is None:
            return t
        checks = list(t["checks"])
        for n, r in val["per_condition"].items():
            ts = math.inf if r["Ts"] is None else r["Ts"]
            checks.append({"what": f"held-out {n} Ts < thesis {r['thesis_Ts']} s", "kind": "held-out",
                           "value": f"{ts:.3f}", "Ts": r["Ts"], "FV": r["FV"], "met": r["beats_thesis"]})
        a = val["aggregates"]["cost"]
        checks.append({"what": f"held-out cost {val['cost_name']} mean / worst / CVaR{val['cvar_alpha']:g}",
                       "kind": "held-out", "value": " / ".join("inf" if a[k] is None else f"{a[k]:.4f}"
                                                             for k in ("mean", "worst", "cvar")),
                       **a, "met": None})
        return {"met": t["met"], "checks": checks}

    @staticmethod
    def targets(fz: dict[str, dict[str, float]], cost: str) -> Targets:
        """The issue's targets for the tuned fuzzy PID (see docs/f4.md)."""
        if not fz or "approach" not in fz:
            return {"met": None, "checks": []}
        a = fz["approach"]
        checks = []
        if cost == "original":
            checks.append({"what": "approach Ts <= 1.86 s", "value": f"{a['Ts']:.3f}", "met": a["Ts"] <= 1.86})
            stable = all(math.isfinite(r["Ts"]) for r in fz.values())
            checks.append({"what": "all conditions stable (settled in the horizon)", "met": stable,
                           "value": ", ".join(f"{c}: {'yes' if math.isfinite(r['Ts']) else 'no'}" for c, r in fz.items())})
            fv = max(abs(r["FV"] - 1.0) for r in fz.values())
            checks.append({"what": "FV within 2 % of 1 on all conditions", "value": f"max |FV - 1| = {fv:.4f}",
                           "met": fv <= 0.02})
        elif cost == "modified":
            checks.append({"what": "approach Mp <= 1.05", "value": f"{a['Mp']:.4f}", "met": a["Mp"] <= 1.05})
            checks.append({"what": "approach Ts <= 5 s", "value": f"{a['Ts']:.3f}", "met": a["Ts"] <= 5.0})
        return {"met": all(c["met"] for c in checks) if checks else None, "checks": checks}

    def figure_runs(self, fis: FisSpec | None = None) -> tuple[dict[str, SimResult], tuple | None, list]:
        """What the figures draw: controller name -> SimResult on every condition (the fuzzy PID with ``fis``
        if given), the fuzzy PID's (SimResult, gains) (None without one), and its [template, ``fis``]."""
        steps = {n: self.run(n, fis if n == "fuzzy_pid" else None) for n in self.controller_names()}
        if "fuzzy_pid" not in self.spec.controllers:
            return steps, None, []
        gains = self.run("fuzzy_pid", fis, gains=True)
        return steps, gains, [self.fuzzy_structure(None)[1], fis]

    def plot(self, out_dir: str, fis: FisSpec | None = None, run_dir: str | None = None,
             formats: tuple[str, ...] = FORMATS) -> list[str]:
        from gfstool.cases.f4 import plots as f4_plots

        steps, gains, specs = self.figure_runs(fis)
        return f4_plots.case_figures(steps, gains, specs, float(self.spec.settings.reference),
                                     self.spec.selected_cost, out_dir, run_dir, formats)


#: the name before the case-package layout (issue 11)
F4StudyCase = F4Study


def validation_table(val: dict[str, Any]) -> tuple[str, list[str], list[list[Any]]]:
    """The after-tune report's held-out table: one row per condition, then the aggregates."""
    rows: list[list[Any]] = []
    for n, r in val["per_condition"].items():
        rows.append([n, _r4(_inf(r["cost"]))] + [_r4(_inf(r[k])) for k in METRICS]
                    + ["-" if r["thesis_Ts"] is None else r["thesis_Ts"],
                       "-" if r["beats_thesis"] is None else ("yes" if r["beats_thesis"] else "no")])
    ts = val["aggregates"]["Ts"]
    for k, label in (("mean", "mean"), ("worst", "worst"), ("cvar", f"CVaR {val['cvar_alpha']:g}")):
        rows.append([label, _r4(_inf(val["aggregates"]["cost"][k])), _r4(_inf(ts[k])), "", "", "", "", "", ""])
    cols = ["held-out condition", f"cost ({val['cost_name']})", "Ts (s)", "Tr (s)", "Tp (s)", "Mp (deg)", "FV (deg)",
            "thesis Ts", "beats thesis"]
    return (f"F-4 fuzzy PID on the held-out conditions (trained on {', '.join(val['training'])})", cols, rows)


def validation_note(val: dict[str, Any]) -> str:
    beats = [n for n, r in val["per_condition"].items() if r["beats_thesis"]]
    known = [n for n, r in val["per_condition"].items() if r["beats_thesis"] is not None]
    return (f"held-out: {', '.join(val['conditions'])} (disjoint from the training set); the tuned fuzzy PID beats "
            f"the thesis's Ts on {len(beats)} of {len(known)}" + (f" ({', '.join(beats)})" if beats else ""))


def _inf(v: float | None) -> float:
    return math.inf if v is None else float(v)


def load_case(exp) -> F4Study:
    spec = validate(F4Spec, exp.data, exp.lines)
    return F4Study(spec, exp.path)


__all__ = ["CaseSpec", "F4Problem", "F4Study", "F4StudyCase", "THESIS", "load_case", "parse_sweep", "region_end",
           "run_sweep", "sweep_controller", "sweep_plants", "thesis_row", "validation_note", "validation_table"]
