"""The ``case: f4`` case study (thesis chapter 3) for the tune/simulate/plot commands.

- ``problem()``: the fuzzy PID's genome (``genome:`` over the ``fis:`` template) evaluated on the training
  conditions (``train.conditions``, the approach condition by default) with the selected named cost.
- ``simulate(fis, controller, sweep=...)``: metrics per condition beside the thesis's numbers, or a
  degradation sweep (``gfstool.cases.f4_sweep``).
- ``after_tune(best, x)``: the tuned fuzzy PID, a GA-tuned fixed PID (same cost, same seed), Bossert & Cohen's
  PID and the root-locus gain on all four conditions, in the form of tables 3.2-3.4, and the issue's targets.
- ``plot(...)``: step responses per controller, the fuzzy PID's gains over time, MF partitions, GA history.
"""

from __future__ import annotations

import math
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from gfstool.cases.base import FORMATS, Case, GenomeProblem, Report, Targets, with_failures, with_violations
from gfstool.cases.f4.model import (
    F4Case,
    F4Spec,
    FuzzyPidControllerSpec,
    GainControllerSpec,
    PidGaSpec,
    SimResult,
    compile_f4,
    costs_of,
    fuzzy_pid_controller,
    named_controller,
    simulate,
    simulate_gains,
    tune_pid_ga,
)
from gfstool.errors import SimulationError, SpecError
from gfstool.spec.wording import did_you_mean
from gfstool.fis.compiled import compile_fis
from gfstool.metrics.cost import weighted_cost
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
        return compile_f4(self.spec, conditions=self.spec.train.conditions)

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
        band = self.spec.train.fv_band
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
        return ("fv",) if self.spec.train.fv_band is not None else ()

    @property
    def objectives_pick(self) -> str | None:
        return self.spec.objectives.pick if self.spec.objectives is not None else None

    def fis_header(self, x: np.ndarray) -> dict[str, Any]:
        fz = self.spec.fuzzy_pid
        return {"case": "f4", "cost": self.cost_name, "arrangement": fz.arrangement,  # type: ignore[union-attr]
                "scaling": {"inputs": f"(v + {fz.in_offset:g}) / {fz.in_scale:g}",  # type: ignore[union-attr]
                            "outputs": {"Kp": fz.out_scale[0], "Ki": fz.out_scale[1], "Kd": fz.out_scale[2]}}}  # type: ignore[union-attr]


class F4StudyCase(Case):
    name = "f4"

    def __init__(self, spec: F4Spec, path: str = "<spec>"):
        self.spec = spec
        self.path = path
        self._pid_ga: dict[str, np.ndarray] = {}

    # -------------------------------------------------------------------------------- building blocks

    def problem(self) -> F4Problem:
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
        title = f"F-4 step metrics, tuned with cost {cost!r} on {', '.join(self.spec.train.conditions)} " \
                "(tables 3.2-3.4)"
        return Report(data, [(title, ["condition", "controller", "Ts (s)", "Tr (s)", "Tp (s)", "Mp (deg)", "FV (deg)"],
                              rows)], notes)

    def study_targets(self, best: FisSpec, x: np.ndarray) -> Targets:
        """The after-tune targets of the tuned fuzzy PID alone (no pid_ga tune): for seed studies."""
        return self.targets(self.metrics("fuzzy_pid", best), self.spec.selected_cost)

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


# ---------------------------------------------------------------------------------------------- sweep

SWEEP_PARAMS = ("degradation",)


def parse_sweep(text: str) -> tuple[str, np.ndarray]:
    """``'degradation=0:1.5:31'`` -> ``('degradation', linspace(0, 1.5, 31))``; one-line SpecError otherwise."""
    usage = "expected PARAM=LO:HI:N, e.g. degradation=0:1.5:31"
    if "=" not in text:
        raise SpecError(f"--sweep {text!r}: {usage}")
    name, rng = (p.strip() for p in text.split("=", 1))
    if name not in SWEEP_PARAMS:
        raise SpecError(f"--sweep {text!r}: unknown parameter {name!r}; known: {', '.join(SWEEP_PARAMS)}")
    parts = rng.split(":")
    if len(parts) != 3:
        raise SpecError(f"--sweep {text!r}: {usage}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise SpecError(f"--sweep {text!r}: LO and HI must be numbers and N an integer; {usage}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or n < 1 or n > 2001:
        raise SpecError(f"--sweep {text!r}: LO, HI finite and 1 <= N <= 2001; {usage}")
    if n == 1 and lo != hi:
        raise SpecError(f"--sweep {text!r}: N = 1 needs LO == HI")
    return name, np.linspace(lo, hi, n)


def sweep_plants(spec: F4Spec, values: np.ndarray) -> dict[str, Any]:
    """Plants ``base + d (toward - base)`` for each ``d`` (see ``gfstool.plants.linear.interpolate_tf``)."""
    from gfstool.plants.linear import interpolate_tf

    base, toward = spec.conditions[spec.sweep.base], spec.conditions[spec.sweep.toward]
    if base.tf is None or toward.tf is None:
        raise SpecError(f"sweep: {spec.sweep.base} and {spec.sweep.toward} must be tf plants to interpolate")
    return {f"d={d:.6g}": interpolate_tf(base, toward, float(d)) for d in values}


def region_end(values: np.ndarray, ok: np.ndarray) -> float | None:
    """The last value of the run of ``ok`` starting at the first value (None if the first fails)."""
    if not ok.size or not ok[0]:
        return None
    bad = np.flatnonzero(~ok)
    return float(values[-1] if bad.size == 0 else values[bad[0] - 1])


def sweep_controller(study: "F4StudyCase", name: str, values: np.ndarray, fis: FisSpec | None = None
                     ) -> dict[str, Any]:
    """Ts and stability of controller ``name`` over the plant family. Stable: for fixed gains the sampled
    loop's spectral radius is < 1 (exact); for the fuzzy PID (time-varying gains), not diverged and settled
    (2 % band) within the horizon, a proxy."""
    from gfstool.cases.f4.model import closed_loop_radius, compile_plants
    from gfstool.controllers.base import GainController, PidController
    from gfstool.controllers.pid import PidConfig

    spec = study.spec
    case = compile_plants(spec, sweep_plants(spec, values), horizon=study.horizon(name))
    ctrl = study.build(name, case, fis)
    res = simulate(case, ctrl, 1, engine=spec.settings.engine)
    m = res.metrics()
    ts = np.asarray(m.Ts[0], dtype=float)
    settled = ~res.diverged[0] & np.isfinite(ts)
    if isinstance(ctrl, (GainController, PidController)) and not case.plant.limited:
        if isinstance(ctrl, GainController):
            kp, ki, kd, cfg = ctrl.k, 0.0, 0.0, PidConfig(case.dt, None, "none")
        else:
            kp, ki, kd, cfg = ctrl.kp, ctrl.ki, ctrl.kd, ctrl.cfg
        rad = closed_loop_radius(case, np.atleast_1d(kp), np.atleast_1d(ki), np.atleast_1d(kd), cfg)[0]
        stable = (rad < 1.0 + 1e-12) & ~res.diverged[0]
        how = "spectral radius < 1"
    else:
        rad = np.full(values.shape, np.nan)
        stable = settled
        how = "settled within the horizon"
    return {"Ts": ts, "FV": np.asarray(m.FV[0], dtype=float), "Mp": np.asarray(m.Mp[0], dtype=float),
            "stable": stable, "settled": settled, "radius": rad, "criterion": how,
            "region_end": region_end(values, stable), "horizon": study.horizon(name)}


def run_sweep(study: "F4StudyCase", text: str, controller: str | None, fis: FisSpec | None, out: str | None,
              formats: tuple[str, ...] = ("png", "svg")) -> Report:
    param, values = parse_sweep(text)
    names = [controller] if controller else list(study.spec.controllers)
    for n in names:
        study.check_controller(n)
    results = {n: sweep_controller(study, n, values, fis if n == "fuzzy_pid" else None) for n in names}
    from gfstool.cases.f4.plots import sweep_figure
    from gfstool.plotting.style import save

    fig = sweep_figure(values, results, param)
    paths = save(fig, out or "figures", f"sweep_{param}", formats)
    rows = []
    for i, d in enumerate(values):
        row: list[Any] = [float(d)]
        for n in names:
            r = results[n]
            row += [float(r["Ts"][i]), "yes" if r["stable"][i] else "NO"]
        rows.append(row)
    cols = [param] + [f"{n} {k}" for n in names for k in ("Ts", "stable")]
    data = {"sweep": {"param": param, "values": [float(v) for v in values], "base": study.spec.sweep.base,
                      "toward": study.spec.sweep.toward,
                      "controllers": {n: {"Ts": [_num(v) for v in r["Ts"]], "stable": [bool(v) for v in r["stable"]],
                                          "region_end": r["region_end"], "criterion": r["criterion"],
                                          "horizon": r["horizon"]}
                                      for n, r in results.items()}},
            "figures": paths}
    notes = [f"{param} d: coefficients {study.spec.sweep.base} + d ({study.spec.sweep.toward} - "
             f"{study.spec.sweep.base}); d = 1 is 50 % less C_m_alpha and C_m_q, d = 2 is 100 % less"]
    for n, r in results.items():
        end = r["region_end"]
        notes.append(f"{n}: stable ({r['criterion']}, {r['horizon']:g} s) from d = {values[0]:g} up to "
                     + ("(unstable at the first value)" if end is None else f"d = {end:g}"))
    notes.append("figure: " + ", ".join(paths))
    return Report(data, [(f"F-4 sweep of {param}", cols, rows)], notes)


def load_case(exp) -> F4StudyCase:
    spec = validate(F4Spec, exp.data, exp.lines)
    return F4StudyCase(spec, exp.path)


__all__ = ["CaseSpec", "F4Problem", "F4StudyCase", "THESIS", "load_case", "parse_sweep", "region_end", "run_sweep",
           "sweep_controller", "sweep_plants", "thesis_row"]
