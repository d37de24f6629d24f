"""What a run report shows, gathered from a run directory into plain JSON-able data (no plotting here).

``collect(run_dir)`` reads run.json, history.csv and best.fis, rebuilds the experiment, and simulates the
best and the spec's own FIS once each with rule traces (cases that record them).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from gfstool.cases.base import Case
from gfstool.errors import RunDirError
from gfstool.files import read_text
from gfstool.spec.fis import FisSpec

MAX_SLIDER_POINTS = 2000


def finite(v: Any) -> Any:
    """JSON-able: numpy -> python, non-finite -> None, recursively."""
    if isinstance(v, dict):
        return {str(k): finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [finite(x) for x in v]
    if isinstance(v, np.ndarray):
        return finite(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(float(v)) else None
    return v


def history(run_dir: Path) -> dict[str, list[float | None]]:
    from gfstool.rundir import RunDir

    rows = list(csv.DictReader(io.StringIO(read_text(RunDir(run_dir).history))))
    out: dict[str, list] = {k: [] for k in ("generation", "best", "mean", "median", "worst")}
    for r in rows:
        for k in out:
            try:
                out[k].append(float(r[k]))
            except (KeyError, ValueError):
                out[k].append(None)
    return finite(out)


def mf_curves(spec: FisSpec, n: int = 401) -> dict[str, Any]:
    """Per variable: x grid and each term's membership (the engine's kernel)."""
    from gfstool.fis.membership import CODES, membership

    out = {}
    for kind, variables in (("input", spec.inputs), ("output", spec.outputs if spec.type != "sugeno" else [])):
        for v in variables:
            x = np.linspace(v.range[0], v.range[1], n)
            terms = {}
            for t in v.terms:
                p = np.zeros(4)
                p[:len(t.params)] = t.params
                terms[t.name] = membership(CODES[t.type], p, x)
            out[v.name] = {"kind": kind, "x": x, "terms": terms}
    return out


def surface(spec: FisSpec, n: int = 81) -> dict[str, Any] | None:
    from gfstool.fis import compile_fis, evaluate

    c = compile_fis(spec)
    if c.n_in == 1:
        x = np.linspace(*spec.inputs[0].range, 401)
        return {"kind": "curve", "x": x, "y": evaluate(c, None, x[:, None])[:, 0],
                "xname": spec.inputs[0].name, "zname": spec.outputs[0].name}
    if c.n_in != 2:
        return None
    a, b = spec.inputs
    xa, xb = np.linspace(*a.range, n), np.linspace(*b.range, n)
    A, Bm = np.meshgrid(xa, xb, indexing="xy")
    z = evaluate(c, None, np.stack([A.ravel(), Bm.ravel()], axis=-1))[:, 0].reshape(A.shape)
    return {"kind": "surface", "x": xa, "y": xb, "z": z, "xname": a.name, "yname": b.name,
            "zname": spec.outputs[0].name}


def rules_in_words(spec: FisSpec) -> list[str]:
    from gfstool.fis.compiled import compile_fis
    from gfstool.fis.explain import rule_text

    c = compile_fis(spec)
    return [rule_text(c, r) for r in range(c.n_rules)]


def thesis_string(spec: FisSpec) -> str | None:
    from gfstool.formats import notation
    from gfstool.errors import ExportError

    try:
        return notation.to_string(spec)
    except ExportError:
        return None


def _trace_data(tr) -> dict[str, Any]:
    T = tr.t.size
    idx = np.unique(np.linspace(0, T - 1, min(T, MAX_SLIDER_POINTS)).round().astype(int)) if T else np.zeros(0, int)
    return {
        "scenario": tr.scenario, "t": tr.t[idx], "columns": {k: v[idx] for k, v in tr.columns.items() if k != "t"},
        "control": tr.control[idx].T, "strength": tr.strengths[idx], "weight_share": tr.weight_share[idx],
        "value_share": tr.value_share[idx], "control_error": tr.control_error, "steps": T,
        "downsampled": bool(idx.size < T),
    }


def _gene_ranges(case: Case) -> dict[str, list[float]]:
    """Gene name -> [lo, hi] of the case's genome (empty when the spec has nothing to tune)."""
    from gfstool.errors import GfsError

    try:
        space = case.problem().space
    except GfsError:  # e.g. a spec without a genome: no ranges
        return {}
    return {n: [float(a), float(b)] for n, a, b in zip(space.names, space.lower, space.upper)}


def collect(run_dir: str | Path) -> dict[str, Any]:
    """Everything the report shows, as JSON-able data."""
    from gfstool import coverage as cov
    from gfstool.io import load_fis
    from gfstool.rundir import RunDir

    d = Path(run_dir)
    rd = RunDir(d)
    info = rd.read_info()
    if not rd.best_fis.exists():
        raise RunDirError(f"{d}: no best.fis yet (the run has not finished a generation)")
    exp = rd.experiment(info)
    case = exp.load_case()
    loaded = load_fis(rd.best_fis)
    best, header = loaded.spec, loaded.header
    hand = exp.fis()
    x = np.asarray(info.get("best_genes") or [], dtype=float)
    data: dict[str, Any] = {
        "run_dir": str(d), "name": exp.name, "case": exp.case,
        "summary": {k: info.get(k) for k in ("spec_path", "spec_hash", "seed", "status", "generation",
                                             "evaluations", "best_cost", "wall_s", "gfstool_version")},
        "overrides": info.get("overrides", []),
        "ga": (info.get("spec") or {}).get("ga"),
        "genes": dict(zip(info.get("genes") or [], x.tolist())),
        "gene_ranges": _gene_ranges(case),
        "best_metrics": info.get("best_metrics"),
        "prune_candidates": info.get("prune_candidates"),
        "history": history(d) if rd.history.exists() else None,
        "best": {"name": best.name, "outputs": [o.name for o in best.outputs], "thesis": thesis_string(best), "rules": rules_in_words(best),
                 "mfs": mf_curves(best), "surface": surface(best)},
        "hand": None if hand is None else {"name": hand.name, "thesis": thesis_string(hand),
                                           "mfs": mf_curves(hand)},
        "after_tune": None, "traces": {}, "coverage": None,
    }
    if x.size:
        rep = case.after_tune(best, x)
        if rep is not None:
            data["after_tune"] = {"tables": [{"title": t, "columns": c, "rows": r} for t, c, r in rep.tables],
                                  "notes": rep.notes}
    if case.supports_traces():
        trs = cov.traces(case, best, header, all_scenarios=True)
        data["coverage"] = cov.coverage_doc(trs)
        data["traces"]["tuned"] = _trace_data(trs[0])
        if hand is not None:
            data["traces"]["hand"] = _trace_data(cov.traces(case, hand, None)[0])
    return finite(data)


__all__ = ["collect", "finite"]
