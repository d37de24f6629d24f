"""The two-cart case's held-out plants (``validation:`` of specs/cart.yaml, issue 13 item 5).

The optimizer trains on one plant, the thesis's nominal one (``plant:``); the held-out set is a list of plants
that differ from it in some params (the spring, a cart's mass). ``heldout_report(fiss, case, scenarios, alpha)``
simulates each FIS once per held-out plant, after the tune, with the training plant's integrator and cost, and
returns per scenario the metrics (J, t_f, x2(500), J / limit, how far past the wall, breach) and per FIS the mean,
worst and CVaR of the worst ``alpha`` share over the scenarios (``gfstool.metrics.aggregate.summarize``) of

- ``J``: the thesis's cost with its death penalty (+inf on a breach: a breach makes every aggregate that
  includes it +inf, null in JSON);
- ``gap_pct``: ``100 (J / limit - 1)``, J against the scenario's own rigid-body limit (masses move the limit);
- ``past_wall_mm``: the carts' largest position minus L (mm; > ``1e3 breach_tolerance`` is a breach, where the
  run was stopped).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from gfstool.cases.cart.model import CartModel, evaluate_cart
from gfstool.fis.compiled import compile_fis
from gfstool.metrics.aggregate import summarize
from gfstool.sim import kernel as kn
from gfstool.spec.fis import FisSpec

#: the aggregated quantities, in the order of the report
AGGREGATED = ("J", "gap_pct", "past_wall_mm")


def scenario_rows(fis: FisSpec, case: CartModel, scenarios: Mapping[str, Mapping[str, float]]
                  ) -> dict[str, dict[str, Any]]:
    """One FIS on each held-out plant (``case`` with the scenario's params): name -> metrics (floats; J and
    gap_pct +inf on a breach or failure, t_f and x2_final NaN where the run was stopped at the wall)."""
    compiled = compile_fis(fis)
    out = {}
    for name, params in scenarios.items():
        sc = case.with_params(**{k: float(v) for k, v in params.items()})
        m = evaluate_cart(compiled, None, sc)
        past = max(float(m[f"{p}_max"][0]) for p in sc.cost.positions) - sc.wall
        J = float(m["J"][0])
        out[name] = {"J": J, "t_f": float(m["t_f"][0]), "x2_final": float(m[f"{sc.cost.track}_final"][0]),
                     "limit_J": float(m["limit_J"][0]), "gap_pct": 100.0 * (J / float(m["limit_J"][0]) - 1.0),
                     "past_wall_mm": 1e3 * past, "breach": bool(m["breach"][0]), "failed": bool(m["failed"][0]),
                     "feasible": bool(not m["breach"][0] and not m["failed"][0]),
                     "status": kn.STATUS_NAMES.get(int(m["status"][0]), str(int(m["status"][0])))}
    return out


def aggregates(rows: Mapping[str, Mapping[str, Any]], alpha: float) -> dict[str, Any]:
    """Mean / worst / CVaR(alpha) of each ``AGGREGATED`` quantity over the scenarios, and the feasible count."""
    agg: dict[str, Any] = {}
    for k in AGGREGATED:
        vals = np.array([r[k] for r in rows.values()], dtype=float)
        agg[k] = {a: float(v) for a, v in summarize(vals, alpha).items()}
    agg["feasible"] = sum(bool(r["feasible"]) for r in rows.values())
    agg["scenarios"] = len(rows)
    return agg


def heldout_report(fiss: Mapping[str, FisSpec], case: CartModel, scenarios: Mapping[str, Mapping[str, float]],
                   alpha: float) -> dict[str, Any]:
    """The held-out report of the FISs ``fiss`` (label -> spec, e.g. tuned and hand): ``scenarios`` (name ->
    {params, label -> metrics}), per label the aggregates, ``alpha``, the trained plant's params."""
    rows = {label: scenario_rows(f, case, scenarios) for label, f in fiss.items()}
    per = {s: {"params": {k: float(v) for k, v in p.items()}, **{label: rows[label][s] for label in fiss}}
           for s, p in scenarios.items()}
    return {"alpha": alpha, "controllers": list(fiss),
            "trained_params": {n: case.plant.param(n) for n in case.plant.param_names},
            "scenarios": per, **{label: aggregates(rows[label], alpha) for label in fiss}}


def _f(v: float, fmt: str) -> str:
    """A metric cell: '-' where there is no number (NaN: a run stopped at the wall)."""
    return "-" if v is None or not math.isfinite(v) else format(v, fmt)


def _a(v: float, fmt: str) -> str:
    """An aggregate cell: 'inf' where a breach is included."""
    return "inf" if v == math.inf else _f(v, fmt)


def _j(r: Mapping[str, Any]) -> str:
    return "breach" if r["breach"] else "failed" if r["failed"] else _f(r["J"], ".7f")


def heldout_table(data: Mapping[str, Any]) -> tuple[str, list[str], list[list[Any]]]:
    """The report's table: per scenario one row per controller (J, t_f, J / limit - 1, mm past the wall), then
    the aggregates per controller (inf where a breach is included). Seven columns, so that it reads at 80."""
    labels = data["controllers"]
    cols = ["plant", "params", "FIS", "J", "t_f (s)", "J/limit-1 (%)", "past wall (mm)"]
    rows: list[list[Any]] = []
    for s, d in data["scenarios"].items():
        params = ", ".join(f"{k} = {v:g}" for k, v in d["params"].items())
        for i, label in enumerate(labels):
            r = d[label]
            rows.append([s if i == 0 else "", params if i == 0 else "", label, _j(r), _f(r["t_f"], ".4f"),
                         _f(r["gap_pct"], ".3f"), _f(r["past_wall_mm"], ".3f")])
    for a, name in (("mean", "mean"), ("worst", "worst"), ("cvar", f"CVaR {data['alpha']:g}")):
        for i, label in enumerate(labels):
            g = data[label]
            rows.append([name if i == 0 else "", "", label, _a(g["J"][a], ".7f"), "", _a(g["gap_pct"][a], ".3f"),
                         _a(g["past_wall_mm"][a], ".3f")])
    for i, label in enumerate(labels):
        rows.append(["feasible" if i == 0 else "", "", label, f"{data[label]['feasible']} of "
                     f"{data[label]['scenarios']}", "", "", ""])
    return (f"held-out plants ({len(data['scenarios'])}, never seen by the optimizer: the trained plant with these "
            "params)", cols, rows)


def heldout_note(data: Mapping[str, Any]) -> str:
    return ("held-out: validation.scenarios, each the trained plant with the params shown; feasible: no breach; "
            "J +inf on a breach (a "
            "cart more than the breach tolerance past the wall), so an aggregate that includes one is inf; worst = "
            f"max, CVaR {data['alpha']:g} = the mean of the worst {100 * data['alpha']:g} % "
            "(gfstool.metrics.aggregate)")


__all__ = ["AGGREGATED", "aggregates", "heldout_note", "heldout_report", "heldout_table", "scenario_rows"]
