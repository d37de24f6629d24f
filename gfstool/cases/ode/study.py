"""The study of the generic closed-loop case (``case: ode``): the GA problem (``OdeProblem``) and the
``Case`` the commands call (``OdeStudy``: simulate, after-tune report, traces, figures); ``load_case``.
The spec is ``gfstool.cases.ode.spec``, the compiled loop ``gfstool.cases.ode.model`` (docs/ode_case.md).
"""

from __future__ import annotations

import math
import re
from functools import cached_property
from typing import Any

import numpy as np

from gfstool.cases.base import FORMATS, Case, GenomeProblem, Report, with_failures
from gfstool.cases.ode.model import OdeLoop, Run
from gfstool.cases.ode.spec import HEADER_KEY, OdeSpec
from gfstool.errors import SpecError
from gfstool.fis.compiled import FisParams, compile_fis
from gfstool.sim.ode_engine import OK, REASONS
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec

# ------------------------------------------------------------------------------------------- problem


class OdeProblem(GenomeProblem):
    """GA problem: genes -> FisParams + scales -> P x S closed loops -> cost (P,). Picklable (the spec only)."""

    def __init__(self, spec: OdeSpec):
        if spec.controller.type == "pid":
            raise SpecError("controller.type: a pid has no FIS to tune (its gains are not genes); tune a "
                            "fuzzy_pid, or see docs/ode_case.md for a GA-tuned fixed-gain PID")
        if spec.genome is None or spec.genome.is_empty:
            raise SpecError("genome: the spec has no genome section (what the GA tunes); see docs/ode_case.md")
        super().__init__(spec)

    @cached_property
    def loop(self) -> OdeLoop:
        return OdeLoop(self.spec)

    def run(self, X: np.ndarray, record: int = 0, needed: Any = None) -> Run:
        X = np.asarray(X, dtype=float)
        return self.loop.run(self.genome.compiled, self.genome.decode(X), self.genome.scales(X), record, needed)

    def evaluate(self, X: np.ndarray) -> dict[str, np.ndarray]:
        run = self.run(X, needed=self.spec.cost.terms)  # the exact hold computes only the cost's metrics
        out = {"cost": run.cost}
        for k in list(self.spec.cost.terms) + ["failed"]:
            out[k] = run.metrics[k].mean(axis=1)
        reason = run.loop.reason.reshape(run.trace_cost.shape)  # (P, S): a failed scenario's reason code
        return with_failures(out, **{REASONS[code]: (reason == code).any(axis=1) for code in REASONS if code != OK})

    def fis_header(self, x: np.ndarray) -> dict[str, Any]:
        sc = self.genome.scales(np.asarray(x, dtype=float)[None])
        return {"case": "ode", HEADER_KEY: {k: float(v[0]) for k, v in sc.items()}}


# ---------------------------------------------------------------------------------------------- case


def _num(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


class OdeStudy(Case):
    name = "ode"

    def __init__(self, spec: OdeSpec, path: str = "<spec>"):
        self.spec = spec
        self.path = path
        self.loop = OdeLoop(spec)

    def problem(self) -> OdeProblem:
        return OdeProblem(self.spec)

    @cached_property
    def heldout_loop(self) -> OdeLoop | None:
        """The closed loops of the held-out scenarios (``validation:``), None without them."""
        v = self.spec.validation
        if v is None:
            return None
        return OdeLoop(self.spec.model_copy(update={"scenarios": v.scenarios, "validation": None}))

    def heldout(self, x: np.ndarray) -> tuple[dict[str, Any], tuple[str, list[str], list[list[Any]]]]:
        """The held-out report of genome ``x``: per held-out scenario the cost of the hand-written controller
        (spec fis:, scales 1) and of the tuned one, and their mean / worst / CVaR (JSON data, a table)."""
        from gfstool.metrics.aggregate import summarize

        loop, v, prob = self.heldout_loop, self.spec.validation, self.problem()
        X = np.asarray(x, dtype=float)[None]
        tuned = loop.run(prob.genome.compiled, prob.genome.decode(X), prob.genome.scales(X)).trace_cost[0]
        c = compile_fis(self.spec.fis)  # a tuned spec has a fis: (OdeProblem)
        hand = loop.run(c, c.params(1), {n: np.ones(1) for n in self.spec.scale_names}).trace_cost[0]
        agg = {k: summarize(vals, v.alpha) for k, vals in (("before", hand), ("tuned", tuned))}
        data = {"alpha": v.alpha, "scenarios": {s: {"before": _num(hand[j]), "tuned": _num(tuned[j])}
                                                for j, s in enumerate(loop.scenarios)},
                **{k: {a: _num(float(val)) for a, val in d.items()} for k, d in agg.items()}}
        rows = [[s, _fmt_cost(data["scenarios"][s]["before"]), _fmt_cost(data["scenarios"][s]["tuned"])]
                for s in loop.scenarios]
        rows += [[f"{a}" + (f" (worst {100 * v.alpha:g} %)" if a == "cvar" else ""),
                  _fmt_cost(data["before"][a]), _fmt_cost(data["tuned"][a])] for a in ("mean", "worst", "cvar")]
        return data, (f"held-out scenarios ({len(loop.scenarios)}, never seen by the optimizer): cost",
                      ["scenario", "before", "tuned"], rows)

    def scales_from(self, header: dict | None) -> tuple[dict[str, float], list[str]]:
        """Scale values for a simulation: the FIS header's ``ode_scales`` (a tuned run's), else 1."""
        names = self.spec.scale_names
        got = dict((header or {}).get(HEADER_KEY) or {})
        notes = []
        if names and not got:
            notes.append(f"scales {', '.join(names)} = 1 (no {HEADER_KEY} in the FIS header)")
        out = {}
        for n in names:
            try:
                out[n] = float(got.get(n, 1.0))
            except (TypeError, ValueError):
                raise SpecError(f"fis header: {HEADER_KEY}.{n} must be a number, got {got.get(n)!r}") from None
        return out, notes

    def run_fis(self, fis: FisSpec | None, scales: dict[str, float] | None = None, record: int = 0) -> Run:
        spec = fis if fis is not None else self.spec.fis
        sc = {k: np.array([v]) for k, v in (scales or {}).items()}
        if spec is None:  # a pid controller
            return self.loop.run(None, None, sc, record)
        c = compile_fis(spec)
        return self.loop.run(c, c.params(1), sc, record)

    def summary(self, run: Run, p: int = 0) -> dict[str, Any]:
        """JSON-able metrics of individual ``p``: cost, per-scenario metrics and failures."""
        sc = {}
        reasons = run.loop.reason.reshape(run.trace_cost.shape)
        t_fail = run.loop.t_fail.reshape(run.trace_cost.shape)
        for s, name in enumerate(self.loop.scenarios):
            d = {k: _num(v[p, s]) for k, v in run.metrics.items() if k not in ("failed", "settled")}
            d["settled"] = bool(run.metrics["settled"][p, s])
            d["failed"] = bool(run.metrics["failed"][p, s])
            d["cost"] = _num(run.trace_cost[p, s])
            if d["failed"]:
                d["failure"] = f"{REASONS[int(reasons[p, s])]} at t = {t_fail[p, s]:.6g} s"
            elif not d["settled"]:
                d["settling_time"] = None  # not a time: the run ends outside the band
                d["not_settled"] = (f"|r - y| = {run.metrics['final_error'][p, s]:.4g} > band "
                                    f"{run.metrics['band'][p, s]:.4g} at the horizon {self.loop.t_end:g} s"
                                    + (f"; the cost counts settling_time = {self.loop.t_end:g} s"
                                       if self.spec.cost.terms.get("settling_time") else ""))
            sc[name] = d
        return {"cost": _num(run.cost[p]), "aggregate": self.spec.cost.aggregate,
                "terms": dict(self.spec.cost.terms), "scenarios": sc}

    def _rows(self, columns: dict[str, dict[str, Any]]) -> list[list[Any]]:
        keys = ["cost"] + list(self.spec.cost.terms) + [k for k in ("iae", "overshoot", "settling_time",
                                                                      "final_error", "effort")
                                                         if k not in self.spec.cost.terms] + ["failed"]
        rows = []
        for k in keys:
            row: list[Any] = [k]
            for col in columns.values():
                v = col.get(k)
                if k == "settling_time" and col.get("settled") is False and not col.get("failed"):
                    v = "not settled"
                row.append("-" if v is None else ("yes" if v is True else "no" if v is False else v))
            rows.append(row)
        return rows

    def simulate(self, fis: FisSpec | None = None, controller: str | None = None, *,
                 fis_header: dict[str, Any] | None = None) -> Report:
        if controller not in (None, "fis"):
            raise SpecError(f"--controller {controller!r}: the ode case runs the spec's controller (controller.type: "
                            f"{self.spec.controller.type}; change it with --set controller.type=...), its FIS "
                            "from fis: or --fis FILE")
        scales, notes = self.scales_from(fis_header)
        run = self.run_fis(fis, scales)
        data = self.summary(run)
        data.update({"case": "ode", "name": self.spec.name, "fis": getattr(fis or self.spec.fis, "name", None), "scales": scales,
                     "sim": self._sim_data()})
        cols = {s: {**d} for s, d in data["scenarios"].items()}
        data["controller"] = self.spec.controller.type
        what = {"fis": f"FIS {data['fis']!r}", "fuzzy_pid": f"fuzzy PID (FIS {data['fis']!r})",
                "pid": "PID"}[data["controller"]]
        tables = [(f"{self.spec.name}: {what}, cost {_fmt_cost(data['cost'])} "
                   f"({self.spec.cost.aggregate} over {len(cols)} scenario(s))",
                   ["metric"] + list(cols), self._rows(cols))]
        fails = [f"{s}: {d['failure']}" for s, d in cols.items() if d.get("failure")]
        if fails:
            notes.append("failed: " + "; ".join(fails))
        unsettled = [f"{s}: {d['not_settled']}" for s, d in cols.items() if d.get("not_settled")]
        if unsettled:
            notes.append("not settled: " + "; ".join(unsettled))
        sim = self.spec.sim
        how = f"dt {sim.dt:g} s" if sim.method in ("rk4", "euler") else "exact hold" if sim.method == "exact" \
            else f"rtol {sim.rtol:g}, atol {sim.atol:g}"
        period = self.loop.period
        notes.append(f"cost = {' + '.join(f'{w:g} {k}' for k, w in self.spec.cost.terms.items())} per scenario "
                     f"(+inf on failure); {sim.method}, {how}, horizon {self.loop.t_end:g} s"
                     + (f", controller sampled every {period:g} s" if period else ", continuous controller"))
        return Report(data, tables, notes)

    def _sim_data(self) -> dict[str, Any]:
        sim = self.spec.sim
        d: dict[str, Any] = {"method": sim.method, "dt": sim.dt, "horizon": self.loop.t_end,
                             "control_dt": sim.control_dt}
        if sim.method not in ("rk4", "euler", "exact"):
            d.update(rtol=sim.rtol, atol=sim.atol)
        return d

    def after_tune(self, best: FisSpec, x: np.ndarray) -> Report:
        """The hand-written controller (spec fis:, scales 1) against the tuned one, per scenario."""
        prob = self.problem()
        before = self.summary(self.run_fis(None, {n: 1.0 for n in self.spec.scale_names}))
        after = self.summary(prob.run(np.asarray(x, dtype=float)[None]))
        cols = {}
        for s in self.loop.scenarios:
            cols[f"{s} before"] = before["scenarios"][s]
            cols[f"{s} tuned"] = after["scenarios"][s]
        b, a = before["cost"], after["cost"]
        gain = None if b is None or a is None or b == 0 else 1.0 - a / b
        data = {"before": before, "tuned": after, "scales": prob.fis_header(x)[HEADER_KEY],
                "improvement": gain}
        title = (f"{self.spec.name}: hand-written cost {_fmt_cost(b)} -> tuned {_fmt_cost(a)}"
                 + (f" ({100 * gain:.1f} % lower)" if gain is not None else ""))
        tables = [(title, ["metric"] + list(cols), self._rows(cols))]
        notes = ["before: the spec's fis: with every scale = 1; tuned: the GA's best genome"]
        if self.spec.validation is not None:
            data["heldout"], table = self.heldout(x)
            tables.append(table)
            notes.append("held-out: validation.scenarios, disjoint from the training scenarios; worst = max, cvar = "
                         "mean of the worst alpha share (gfstool.metrics.aggregate)")
        return Report(data, tables, notes)

    def supports_traces(self) -> bool:
        """Rule traces exist for a FIS that gives the plant inputs (not for a pid or a gain-scheduling FIS)."""
        return self.loop.control.type == "fis" and self.spec.fis is not None

    def trace_scenarios(self) -> list[str]:
        return list(self.loop.scenarios)

    def rule_traces(self, fis: FisSpec | None = None, fis_header: dict[str, Any] | None = None,
                    scenarios: list[str] | None = None, max_points: int = 20_000) -> list:
        """Rule activity at the control steps of each scenario (``gfstool.fis.explain.trace``); the recorded
        plant inputs are checked against the FIS outputs recomputed from the recorded FIS inputs."""
        from gfstool.fis.explain import trace

        spec = fis if fis is not None else self.spec.fis
        scales, _ = self.scales_from(fis_header)
        period = self.loop.period
        if period is not None:  # one row per control sample
            K = max(1, int(math.floor(self.loop.t_end / period + 1e-9)))
        else:
            K = int(round(self.loop.t_end / self.spec.sim.dt)) if self.spec.sim.method in ("rk4", "euler") \
                else max_points
        run = self.run_fis(spec, scales, record=min(K, max_points) if period is None else K)
        names = list(self.loop.scenarios)
        out = []
        for s, name in enumerate(names):
            if scenarios is not None and name not in scenarios:
                continue
            X, U = run.loop.X[:, s], run.loop.U[:, s]  # (K, n), (K, n_u)
            cols = {x: X[:, i] for i, x in enumerate(self.loop.states)}
            cols.update({"r": run.r[:, 0, s], "y": run.y[:, 0, s]})
            cols.update({u: U[:, j] for j, u in enumerate(self.loop.inputs)})
            tr = trace(spec, run.loop.t, run.fis_in[:, 0, s], scenario=name, columns={"t": run.loop.t, **cols})
            Y = np.repeat(tr.control[:, None, :], run.loop.X.shape[1], axis=1)  # every simulation: only s is read
            t_fail = run.loop.t_fail[s]  # a failed loop is frozen with u = 0 from then on: not checked
            live = [k for k in range(U.shape[0]) if not run.loop.t[k] >= t_fail]
            err = max((float(np.abs(run.u_of(k, Y[k])[s] - U[k]).max()) for k in live), default=0.0)
            tr.control_error = err
            out.append(tr)
        return out

    def responses(self, fis: FisSpec | None, scales: dict[str, float], points: int = 1500) -> Run:
        return self.run_fis(fis, scales, record=points)

    def plot(self, out_dir: str, fis: FisSpec | None = None, run_dir: str | None = None,
             formats: tuple[str, ...] = FORMATS) -> list[str]:
        from gfstool.cases.ode import plots as ode_plots

        header = None
        if run_dir is not None:
            from gfstool.formats.notation import read_header
            from gfstool.rundir import RunDir

            best = RunDir(run_dir).best_fis
            if best.exists():
                header = read_header(best.read_text())
        runs = self.figure_runs(fis, header, "tuned" if run_dir is not None else None)
        return ode_plots.case_figures(self, runs, out_dir, fis, run_dir, formats)

    def figure_runs(self, fis: FisSpec | None, header: dict[str, Any] | None = None,
                    label: str | None = None) -> dict[str, Run]:
        """Recorded responses for the figures: the hand-written controller (scales 1) and, with ``fis``, that
        FIS with the header's scales (labelled ``label``, default "FIS <name>")."""
        runs = {"hand-written": self.responses(None, {n: 1.0 for n in self.spec.scale_names})}
        if fis is not None:
            scales, _ = self.scales_from(header)
            runs[label or f"FIS {fis.name}"] = self.responses(fis, scales)
        return runs


def _fmt_cost(v: float | None) -> str:
    return "inf" if v is None else f"{v:.6g}"


def load_case(exp) -> OdeStudy:
    try:
        spec = validate(OdeSpec, exp.data, exp.lines)
    except SpecError as exc:
        # gfstool.spec.base keeps the union tag of ``plant`` (type: ode|python) in the path of an error raised
        # by the plant's own model validator ('plant.ode.derivatives.i'); the YAML has no such key
        raise SpecError(re.sub(r"(: plant)\.(?:ode|python)(?=[.:\[])", r"\1", str(exc))) from None
    if spec.genome is not None:
        from gfstool.genome.template import build_genome

        build_genome(spec.genome, spec.fis, lines=exp.lines)  # errors name genome.<field> and the line
    if spec.ga is not None:
        from gfstool.spec.ga import GaSpec

        validate(GaSpec, spec.ga, exp.lines, ("ga",))
    try:
        return OdeStudy(spec, exp.path)
    except SpecError as exc:  # a message that starts with a field path: add the file and line
        msg = str(exc)
        m = re.match(r"([a-z_]+(?:\.[A-Za-z_]\w*)*) ", msg)
        if m is None or ":" in m.group(1):
            raise
        raise SpecError(f"{exp.lines.where(tuple(m.group(1).split('.')))}: {msg}") from None


__all__ = ["OdeSpec", "OdeStudy", "OdeProblem", "load_case"]
