"""The landing case study (thesis chapter 4) as the commands see it: ``LandingStudy``, the ``Case`` of
``case: landing``: Monte Carlo reports (``gfstool simulate``), the GA / NSGA-II problem (``gfstool tune``), the
after-tune held-out comparison and the figures (``gfstool plot``).

Spec (specs/landing.yaml, ``spec.LandingSpec``): ``case: landing``, ``name``, ``landing:`` (the simulation),
``evaluation:`` (scenario kinds and seeds of ``gfstool simulate``), ``tuning:`` (genome groups, training and
held-out seeds, cost tail term, constraints), ``objectives:`` (several: NSGA-II) and ``ga:``.

best.fis: the x/y axis FLC in physical units, the header (``fis_header``) the complete tuned controller as
``landing_theta`` (192 values, layout ``controllers.THETA_NAMES``) plus per-axis scales (``controllers.theta_to_fis``).
``simulate(fis, fis_header=...)`` flies the full controller from the header; with the FIS alone, x and y fly the FIS
and z and yaw the hand-tuned FLC (a report note says so).

Held-out report (``heldout``, the after-tune report): the tuned FLC, the hand-tuned FLC and the PID on
``tuning.heldout_seeds`` (disjoint from the training seeds) per kind, and over the whole held-out set the mean,
the worst case and the CVaR (``tuning.cvar_alpha``, the mean of the worst 20 %) of the per-run cost
(``sim.run_cost``) and of the touchdown miss (m; a run that never touched down counts ``fail * radius``), by
``gfstool.metrics.aggregate.summarize``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gfstool.cases.base import FORMATS, Case, Report
from gfstool.cases.landing.controllers import N_AXIS, N_THETA, fis_to_axis
from gfstool.cases.landing.model import LandingModel
from gfstool.cases.landing.montecarlo import STATS, scalar_stats, scenario_list
from gfstool.cases.landing.sim import run_cost
from gfstool.cases.landing.spec import LandingSpec
from gfstool.cases.landing.tuning import LandingGenome, LandingProblem, miss_distance
from gfstool.errors import SpecError
from gfstool.metrics.aggregate import summarize
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec

#: thesis section 4.3.1 / 4.3.3 reference values
THESIS = {
    "static": {"pid": "offset < 0.05 m (landed)", "fuzzy": "landed"},
    "moving": {"pid": "offset 0.07 m (nearly off the pad)", "fuzzy": "landed"},
    "uncertain": {"pid": "-", "fuzzy": "- (not in the thesis)"},
}
#: the held-out report's per-run quantities (larger is worse) aggregated by mean / worst / CVaR
AGGREGATED = ("run_cost", "miss")


class LandingStudy(Case):
    """``case: landing``: the study of a validated ``LandingSpec`` on its compiled ``LandingModel``."""

    name = "landing"

    def __init__(self, spec: LandingSpec):
        self.spec = spec
        self.model = LandingModel.from_spec(spec)

    @property
    def cfg(self):
        """The simulator's ``LandingConfig``."""
        return self.model.cfg

    @property
    def eval_kinds(self) -> list[str]:
        return list(self.model.eval_kinds)

    # -- GA
    def genome(self) -> LandingGenome:
        groups = {k: (g.axes, g.genome) for k, g in self.spec.tuning.groups.items()}
        if not groups:
            raise SpecError("tuning.groups: the spec names no genome group to tune (see specs/landing.yaml)")
        return LandingGenome(groups, self.cfg.fuzzy.theta)

    def problem(self) -> LandingProblem:
        ts, obj = self.spec.tuning, self.spec.objectives
        return LandingProblem(self.cfg, self.genome(), self.model.train_scenarios(), ts.tail_weight,
                              ts.tail_quantile, objectives=tuple(obj.names) if obj is not None else (),
                              constraints=tuple(ts.constraints), pick=obj.pick if obj is not None else None)

    # -- theta from a FIS (+ header)
    def theta_from(self, fis: FisSpec | None, header: dict | None = None) -> tuple[np.ndarray, list[str]]:
        notes: list[str] = []
        if header and "landing_theta" in header:
            th = np.asarray(header["landing_theta"], dtype=float)
            if th.shape != (N_THETA,) or not np.all(np.isfinite(th)):
                raise SpecError(f"fis header: landing_theta must hold {N_THETA} finite numbers, got {th.size}")
            return th, notes
        th = self.cfg.fuzzy.theta.copy()
        if fis is not None:
            block = fis_to_axis(fis)
            th4 = th.reshape(4, N_AXIS)
            th4[0] = th4[1] = block
            th = th4.ravel()
            notes.append(f"FLC: x and y axes from FIS {fis.name!r}; z and yaw hand-tuned (no landing_theta header)")
        return th, notes

    # -- reports
    def simulate(self, fis: FisSpec | None = None, controller: str | None = None, *,
                 fis_header: dict[str, Any] | None = None) -> Report:
        ctls = ["fuzzy", "pid"] if controller is None else [controller]
        for c in ctls:
            if c not in ("fuzzy", "pid"):
                raise SpecError(f"--controller {c!r}: the landing case has fuzzy and pid")
        theta, notes = self.theta_from(fis, fis_header)
        seeds = list(self.model.eval_seeds)
        res = {c: self.model.monte_carlo(c, seeds, theta=theta if c == "fuzzy" else None) for c in ctls}
        data = {"scenarios": {k: {c: res[c][k] for c in ctls} for k in self.eval_kinds},
                "seeds": {"start": seeds[0], "count": len(seeds)}}
        tables = [_table(f"{k}: {len(seeds)} seeded runs", {c: res[c][k] for c in ctls},
                         {c: THESIS.get(k, {}).get(c, "-") for c in ctls}) for k in self.eval_kinds]
        notes.append("success: the vehicle centre touched down within the pad radius; landed: it touched down "
                     "(on or off the pad); offset: vehicle centre to pad centre at touchdown, over runs that "
                     "touched down; thesis: PID within 5 cm (static) and 7 cm (moving)")
        return Report(data, tables, notes)

    def heldout(self, theta: np.ndarray) -> Report:
        """Tuned FLC vs hand-tuned FLC vs PID on the held-out seeds: per kind the Monte Carlo statistics, over
        the whole set the mean / worst / CVaR of the per-run cost and miss (module docstring)."""
        seeds = list(self.model.heldout_seeds)
        kinds = self.eval_kinds
        scen = scenario_list(kinds, seeds)
        alpha = self.spec.tuning.cvar_alpha
        res, agg = {}, {}
        for label, ctl, th in (("tuned", "fuzzy", theta), ("hand", "fuzzy", None), ("pid", "pid", None)):
            m = self.model.fly(ctl, scen, theta=th).metrics
            res[label] = scalar_stats(m, scen)
            per_run = {"run_cost": run_cost(self.cfg, m)[0], "miss": miss_distance(self.cfg, m)[0]}
            agg[label] = {q: {a: float(v) for a, v in summarize(per_run[q], alpha).items()} for q in AGGREGATED}
        beats = {}
        for k in kinds:
            t, h, p = res["tuned"][k], res["hand"][k], res["pid"][k]
            beats[k] = {"success_rate": _verdict(t["success_rate"], [h["success_rate"], p["success_rate"]], True),
                        "offset_p95": _verdict(t["offset_p95"], [h["offset_p95"], p["offset_p95"]], False)}
        data = {"heldout": {k: {c: res[c][k] for c in res} for k in kinds}, "beats": beats,
                "aggregates": {"cvar_alpha": alpha, "runs": len(scen), **agg},
                "seeds": {"start": seeds[0], "count": len(seeds)}}
        tables = [_table(f"held-out {k}: {len(seeds)} seeds (tuned vs best of hand/PID: success "
                         f"{beats[k]['success_rate']}, p95 {beats[k]['offset_p95']})",
                         {c: res[c][k] for c in res}, None) for k in kinds]
        tables.append(_aggregate_table(f"held-out set: {len(scen)} runs ({', '.join(kinds)}), mean / worst / "
                                       f"CVaR {alpha:g} (mean of the worst {alpha:.0%})", agg))
        notes = ["held-out seeds are disjoint from the training seeds (tuning.train_seeds)",
                 "run_cost: the per-run cost (offset/radius on the pad, else fail; + time and effort terms); miss: "
                 "touchdown offset (m), a run that never touched down counting fail * radius"]
        return Report(data, tables, notes)

    def after_tune(self, best: FisSpec, x: np.ndarray) -> Report:
        return self.heldout(self.problem().theta(x))

    def plot(self, out_dir: str, fis: FisSpec | None = None, run_dir: str | None = None,
             formats: tuple[str, ...] = FORMATS) -> list[str]:
        """Figures 4.7-4.9/4.12-4.13, top view and mode timeline for PID and the FLC (a run's tuned FLC when
        ``run_dir`` or ``fis`` is given), on the first evaluation seed of every evaluation scenario."""
        from gfstool.cases.landing import plots as landing_plots

        header = None
        if run_dir is not None:
            from gfstool.formats.notation import read_header
            from gfstool.rundir import RunDir

            best = RunDir(run_dir).best_fis
            if best.exists():
                header = read_header(best.read_text())
        theta, _ = self.theta_from(fis, header)
        scen = scenario_list(self.eval_kinds, self.model.eval_seeds[:1])
        results = {"pid": self.model.fly("pid", scen, record=True),
                   "fuzzy": self.model.fly("fuzzy", scen, theta=theta[None, :], record=True)}
        return landing_plots.landing_figures(results, out_dir, formats)


def _verdict(t, others, higher_better: bool) -> str:
    """'better' / 'tie' / 'worse' of the tuned value against the best of the others (None = no value)."""
    vals = [o for o in others if o is not None]
    if t is None:
        return "worse"
    if not vals:
        return "better"
    best = max(vals) if higher_better else min(vals)
    if t == best:
        return "tie"
    return "better" if (t > best) == higher_better else "worse"


def _fmt(v) -> Any:
    if v is None:
        return "-"
    if isinstance(v, float):
        return round(v, 4)
    return v


#: the row labels of the Monte Carlo tables, with units (effort: integral of |v_sp|^2 over APPROACH and LAND)
STAT_LABELS = {"success_rate": "success_rate (fraction)", "offset_mean": "offset_mean (m)",
               "offset_p95": "offset_p95 (m)", "time_to_land": "time_to_land (s)", "effort": "effort (m^2/s)",
               "track_losses": "track_losses (per run)", "aborts": "aborts (per run)", "runs": "runs",
               "landed": "landed (runs)"}


def _table(title: str, cols: dict[str, dict], ref: dict[str, str] | None):
    names = list(cols)
    rows = [[STAT_LABELS.get(s, s)] + [_fmt(cols[c][s]) for c in names] for s in STATS]
    if ref is not None:
        rows.append(["thesis"] + [ref[c] for c in names])
    return (title, ["metric"] + names, rows)


def _aggregate_table(title: str, agg: dict[str, dict[str, dict[str, float]]]):
    names = list(agg)
    rows = [[f"{q} {a}"] + [_fmt(agg[c][q][a]) for c in names] for q in AGGREGATED for a in ("mean", "worst", "cvar")]
    return (title, ["aggregate"] + names, rows)


def load_case(exp) -> LandingStudy:
    return LandingStudy(validate(LandingSpec, exp.data, exp.lines))


__all__ = ["LandingStudy", "load_case"]
