"""Precision landing case study (thesis chapter 4): Monte Carlo simulation reports and GA tuning of the FLC.

Spec (specs/landing.yaml): ``case: landing``, ``name``, ``landing:`` (the simulation, ``gfstool.cases.landing.spec``),
``evaluation:`` (scenario kinds and seeds of ``gfstool simulate``), ``tuning:`` (genome groups, training and
held-out seeds, cost tail term) and ``ga:``.

best.fis: the four FLCs share one structure (table 4.1 on (error, rate) -> u); the thesis notation holds one
FIS, so best.fis is the x/y axis FLC in physical units (the scaling factors folded into the universes: error in
[-1/k_e, 1/k_e] m, rate in [-1/k_de, 1/k_de] m/s, u in [-k_u, k_u] m/s -- the same controller exactly), and
the header (``fis_header``) holds the complete tuned controller as ``landing_theta`` (192 values, layout
``controllers.THETA_NAMES``) plus per-axis scales. ``simulate(fis, fis_header=...)`` flies the full controller
from the header; with the FIS alone, x and y fly the FIS and z and yaw the hand-tuned FLC (a report note says so).
"""

from __future__ import annotations

from typing import Any, Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from gfstool.cases.base import FORMATS, Case, Report
from gfstool.errors import GfsError, SpecError
from gfstool.cases.landing.controllers import AXES, LABELS, N_AXIS, N_THETA, axis_fis_spec, decode_theta
from gfstool.cases.landing.montecarlo import STATS, monte_carlo
from gfstool.cases.landing.spec import LandingSpec, compile_landing
from gfstool.cases.landing.tuning import LandingGenome, LandingProblem
from gfstool.spec.base import StrictModel, validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.genome import GenomeSpec

#: thesis section 4.3.1 / 4.3.3 reference values
THESIS = {
    "static": {"pid": "offset < 0.05 m (landed)", "fuzzy": "landed"},
    "moving": {"pid": "offset 0.07 m (nearly off the pad)", "fuzzy": "landed"},
    "uncertain": {"pid": "-", "fuzzy": "- (not in the thesis)"},
}


class SeedRange(StrictModel):
    """Seeds ``start, start + 1, ..., start + count - 1``."""

    start: int = 1
    count: int = Field(default=30, ge=1)

    def seeds(self) -> list[int]:
        return list(range(self.start, self.start + self.count))


class EvaluationSpec(StrictModel):
    """``gfstool simulate``: N seeded runs per scenario kind (default: every kind of ``landing.scenarios``)."""

    kinds: Optional[list[str]] = None
    seeds: SeedRange = Field(default_factory=SeedRange)


class GroupSpec(StrictModel):
    """Axes sharing one genome template on the one-axis FIS (inputs error, rate; output u)."""

    axes: list[Literal["x", "y", "z", "yaw"]] = Field(min_length=1)
    genome: GenomeSpec


class TuningSpec(StrictModel):
    """GA tuning: training seeds (fixed for the whole run), held-out seeds (after the tune), cost tail term."""

    kinds: Optional[list[str]] = None
    train_seeds: SeedRange = Field(default_factory=lambda: SeedRange(start=100001, count=16))
    heldout_seeds: SeedRange = Field(default_factory=lambda: SeedRange(start=1, count=50))
    tail_weight: float = Field(default=0.5, ge=0)
    tail_quantile: float = Field(default=0.95, gt=0, le=1)
    groups: dict[str, GroupSpec] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _disjoint(self) -> "TuningSpec":
        both = set(self.train_seeds.seeds()) & set(self.heldout_seeds.seeds())
        if both:
            raise ValueError(f"train_seeds and heldout_seeds overlap (e.g. seed {min(both)}): held-out seeds must "
                             "not be trained on")
        return self


class CaseSpec(StrictModel):
    """Top level of a landing experiment spec."""

    case: Literal["landing"]
    name: str = "landing"
    landing: LandingSpec
    evaluation: EvaluationSpec = Field(default_factory=EvaluationSpec)
    tuning: TuningSpec = Field(default_factory=TuningSpec)
    ga: Optional[dict[str, Any]] = None


def _kinds(cfg, kinds: Optional[list[str]], where: str) -> list[str]:
    if kinds is None:
        return list(cfg.scenarios)
    for k in kinds:
        if k not in cfg.scenarios:
            raise SpecError(f"{where}: unknown scenario {k!r}; landing.scenarios has {', '.join(cfg.scenarios)}")
    return list(kinds)


# ------------------------------------------------------------------------------------- FIS <-> theta


def theta_to_fis(theta: np.ndarray, axis: str = "x", name: str = "landing_xy") -> FisSpec:
    """One axis of an FLC theta as a FIS in physical units (scales folded into the universes and points)."""
    p = decode_theta(np.asarray(theta, dtype=float)[None])
    a = AXES.index(axis)
    k_e, k_de, k_u = (float(v) for v in p.scales[0, a])
    data = axis_fis_spec().model_dump(by_alias=True)
    data["name"] = name
    for var, mf, k in ((data["inputs"][0], p.e_mf[0, a], 1.0 / k_e), (data["inputs"][1], p.de_mf[0, a], 1.0 / k_de),
                       (data["outputs"][0], p.u_mf[0, a], k_u)):
        var["range"] = [-k, k]
        for t, pts in zip(var["terms"], mf):
            t["type"], t["params"] = "tri", [float(v) * k for v in pts]
    return validate(FisSpec, data)


def fis_to_axis(fis: FisSpec) -> np.ndarray:
    """Inverse of ``theta_to_fis``: a 2-input (error, rate), 1-output FIS with 5 triangles per variable and
    symmetric universes -> one axis block (N_AXIS,) = k_e, k_de, k_u, 45 normalised points."""
    if len(fis.inputs) != 2 or len(fis.outputs) != 1:
        raise SpecError(f"FIS {fis.name!r}: a landing FLC axis has 2 inputs (error, rate) and 1 output, got "
                        f"{len(fis.inputs)} and {len(fis.outputs)}")
    out = [0.0, 0.0, 0.0]
    pts = []
    for j, var in enumerate(list(fis.inputs) + list(fis.outputs)):
        lo, hi = var.range
        if not np.isclose(lo, -hi) or hi <= 0:
            raise SpecError(f"FIS {fis.name!r}: variable {var.name!r} needs a symmetric range [-a, a], got {[lo, hi]}")
        if len(var.terms) != 5 or any(t.type != "tri" for t in var.terms):
            raise SpecError(f"FIS {fis.name!r}: variable {var.name!r} needs 5 triangles ({', '.join(LABELS)})")
        out[j] = 1.0 / hi if j < 2 else hi
        pts += [float(v) / hi for t in var.terms for v in t.params]
    return np.array(out + pts)


def theta_header(theta: np.ndarray) -> dict[str, Any]:
    th = np.asarray(theta, dtype=float).reshape(4, N_AXIS)
    return {"landing_theta": [float(v) for v in th.ravel()],
            "landing_scales": {ax: {"k_e": float(th[i, 0]), "k_de": float(th[i, 1]), "k_u": float(th[i, 2])}
                               for i, ax in enumerate(AXES)},
            "landing_note": "best.fis is the x/y axis FLC in physical units; landing_theta is the full 4-axis FLC"}


# ---------------------------------------------------------------------------------------------- case


class LandingCase(Case):
    name = "landing"

    def __init__(self, spec: CaseSpec):
        self.spec = spec
        self.cfg = compile_landing(spec.landing)
        self.eval_kinds = _kinds(self.cfg, spec.evaluation.kinds, "evaluation.kinds")
        self.train_kinds = _kinds(self.cfg, spec.tuning.kinds, "tuning.kinds")

    # -- GA
    def genome(self) -> LandingGenome:
        groups = {k: (g.axes, g.genome) for k, g in self.spec.tuning.groups.items()}
        if not groups:
            raise SpecError("tuning.groups: the spec names no genome group to tune (see specs/landing.yaml)")
        return LandingGenome(groups, self.cfg.fuzzy.theta)

    def problem(self) -> LandingProblem:
        ts = self.spec.tuning
        scen = [(k, s) for k in self.train_kinds for s in ts.train_seeds.seeds()]
        return LandingProblem(self.cfg, self.genome(), scen, ts.tail_weight, ts.tail_quantile,
                              to_fis=theta_to_fis, header=theta_header)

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
        seeds = self.spec.evaluation.seeds.seeds()
        res = {c: monte_carlo(self.cfg, c, self.eval_kinds, seeds, theta=theta if c == "fuzzy" else None)
               for c in ctls}
        data = {"scenarios": {k: {c: res[c][k] for c in ctls} for k in self.eval_kinds},
                "seeds": {"start": seeds[0], "count": len(seeds)}}
        tables = [_table(f"{k}: {len(seeds)} seeded runs", {c: res[c][k] for c in ctls},
                         {c: THESIS.get(k, {}).get(c, "-") for c in ctls}) for k in self.eval_kinds]
        notes.append("offset: vehicle centre to pad centre at touchdown, over runs that touched down; "
                     "thesis: PID within 5 cm (static) and 7 cm (moving)")
        return Report(data, tables, notes)

    def heldout(self, theta: np.ndarray) -> Report:
        """Tuned FLC vs hand-tuned FLC vs PID on the held-out seeds."""
        seeds = self.spec.tuning.heldout_seeds.seeds()
        kinds = self.eval_kinds
        res = {"tuned": monte_carlo(self.cfg, "fuzzy", kinds, seeds, theta=theta),
               "hand": monte_carlo(self.cfg, "fuzzy", kinds, seeds),
               "pid": monte_carlo(self.cfg, "pid", kinds, seeds)}
        beats = {}
        for k in kinds:
            t, h, p = res["tuned"][k], res["hand"][k], res["pid"][k]
            beats[k] = {"success_rate": _verdict(t["success_rate"], [h["success_rate"], p["success_rate"]], True),
                        "offset_p95": _verdict(t["offset_p95"], [h["offset_p95"], p["offset_p95"]], False)}
        data = {"heldout": {k: {c: res[c][k] for c in res} for k in kinds}, "beats": beats,
                "seeds": {"start": seeds[0], "count": len(seeds)}}
        tables = [_table(f"held-out {k}: {len(seeds)} seeds (tuned vs best of hand/PID: success "
                         f"{beats[k]['success_rate']}, p95 {beats[k]['offset_p95']})",
                         {c: res[c][k] for c in res}, None) for k in kinds]
        return Report(data, tables, ["held-out seeds are disjoint from the training seeds (tuning.train_seeds)"])

    def after_tune(self, best: FisSpec, x: np.ndarray) -> Report:
        return self.heldout(self.problem().theta(x))

    def plot(self, out_dir: str, fis: FisSpec | None = None, run_dir: str | None = None,
             formats: tuple[str, ...] = FORMATS) -> list[str]:
        """Figures 4.7-4.9/4.12-4.13, top view and mode timeline for PID and the FLC (a run's tuned FLC when
        ``run_dir`` or ``fis`` is given), on the first evaluation seed of every evaluation scenario."""
        from gfstool.cases.landing.sim import simulate as simulate_landing
        from gfstool.cases.landing import plots as landing_plots

        header = None
        if run_dir is not None:
            from gfstool.notation import read_header
            from gfstool.rundir import RunDir

            best = RunDir(run_dir).best_fis
            if best.exists():
                header = read_header(best.read_text())
        theta, _ = self.theta_from(fis, header)
        seed = self.spec.evaluation.seeds.seeds()[0]
        scen = [(k, seed) for k in self.eval_kinds]
        results = {"pid": simulate_landing(self.cfg, "pid", scen, record=True),
                   "fuzzy": simulate_landing(self.cfg, "fuzzy", scen, theta=theta[None, :], record=True)}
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


def load_case(exp) -> LandingCase:
    spec = validate(CaseSpec, exp.data, exp.lines)
    return LandingCase(spec)


__all__ = ["CaseSpec", "LandingCase", "load_case", "theta_to_fis", "fis_to_axis", "theta_header"]
