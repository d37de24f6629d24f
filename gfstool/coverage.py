"""Closed-loop rule coverage of a case's controller: traces per scenario, coverage for ``simulate --json``,
and the rules that never fire in any training scenario (prune candidates, recorded by ``tune``).

A case offers traces through ``Case.supports_traces``, ``trace_scenarios() -> [name]`` and
``rule_traces(fis, fis_header, scenarios)`` (a list of ``gfstool.fis.explain.RuleTrace``); cases without them
(the base class's defaults) have no coverage.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gfstool.cases.base import Case, Problem, Report
from gfstool.errors import SpecError
from gfstool.spec.fis import FisSpec

DEFAULT_THRESHOLD = 0.05
#: the recomputed control must equal the simulated one to this (the same FIS kernel in floating point; the
#: fused numba evaluator and the numpy one differ by rounding only)
CONTROL_TOL = 1e-9


def supports_traces(case: Case) -> bool:
    return case.supports_traces()


def scenario_name(case: Case, scenario: str | None) -> str:
    """``scenario`` checked against the case's (default: the first); SpecError naming the closest one."""
    if not case.supports_traces():
        raise SpecError(f"case {case.name!r} does not record rule traces "
                        "(available for the cart case and ode cases whose FIS gives the plant input)")
    names = case.trace_scenarios()
    if scenario is None:
        return names[0]
    if scenario not in names:
        import difflib

        close = difflib.get_close_matches(scenario, names, 1)
        raise SpecError(f"--trace-scenario {scenario!r}: no such scenario"
                        + (f"; did you mean {close[0]!r}?" if close else "") + f" (scenarios: {', '.join(names)})")
    return scenario


def traces(case: Case, fis: FisSpec | None, fis_header: dict | None = None, scenario: str | None = None,
           all_scenarios: bool = False) -> list:
    """Traces of ``scenario`` (default: the first) or of every scenario."""
    pick = case.trace_scenarios() if all_scenarios else [scenario_name(case, scenario)]
    if all_scenarios:
        scenario_name(case, None)
    trs = case.rule_traces(fis, fis_header, pick)
    for tr in trs:
        scale = max(1.0, float(np.nanmax(np.abs(tr.control)))) if tr.control.size else 1.0
        if not tr.control_error <= CONTROL_TOL * scale:
            from gfstool.errors import SimulationError

            raise SimulationError(f"rule trace of scenario {tr.scenario!r}: the control recomputed from the rules "
                                  f"differs from the simulated one by {tr.control_error:.3g} (> {CONTROL_TOL:g})")
    return trs


def coverage_doc(trs: list, threshold: float = DEFAULT_THRESHOLD) -> dict[str, Any]:
    """What ``simulate --json`` prints under ``rule_coverage``."""
    from gfstool.fis.explain import coverage, never_fired

    return {
        "threshold": threshold,
        "scenarios": {tr.scenario: {"t_span": [float(tr.t[0]), float(tr.t[-1])] if tr.t.size else None,
                                    "steps": int(tr.t.size), "control_error": tr.control_error,
                                    "rules": coverage(tr, threshold)} for tr in trs},
        "never_fired": never_fired(trs),
    }


def prune_candidates(case: Case, problem: Problem, x: np.ndarray | None) -> list[dict[str, Any]] | None:
    """The tuned FIS's rules that fire in no training scenario; None when the case records no traces."""
    if x is None or not case.supports_traces():
        return None
    from gfstool.fis.explain import never_fired

    fis = problem.to_fis_spec(np.asarray(x, dtype=float))
    header = problem.fis_header(x)
    return never_fired(traces(case, fis, header, all_scenarios=True))


def write_trace(tr, out_dir: str) -> list[str]:
    """``trace.csv`` (t, the recorded columns, FIS inputs, recomputed control, every rule's strength and
    weight share) and ``trace.json`` (rules, coverage, the control check) in ``out_dir``."""
    import csv
    import io
    from pathlib import Path

    from gfstool.files import atomic_write_text
    from gfstool.fis.explain import coverage
    from gfstool.rundir import json_text

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    spec = tr.spec
    texts = tr.rule_texts
    head = ["t"] + [k for k in tr.columns if k != "t"]
    head += [f"fis_in:{v.name}" for v in spec.inputs] + [f"fis_out:{o.name}" for o in spec.outputs]
    head += [f"strength:{r + 1}" for r in range(len(texts))]
    head += [f"share:{r + 1}:{o.name}" for o in spec.outputs for r in range(len(texts))]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for k in range(tr.t.size):
        row = [tr.t[k]] + [tr.columns[c][k] for c in head[1:1 + len(tr.columns) - ("t" in tr.columns)]]
        row += list(tr.inputs[k]) + list(tr.control[k]) + list(tr.strengths[k])
        row += [tr.weight_share[k, r, q] for q in range(len(spec.outputs)) for r in range(len(texts))]
        w.writerow([repr(float(v)) for v in row])
    atomic_write_text(out / "trace.csv", buf.getvalue())
    doc = {"fis": spec.name, "scenario": tr.scenario, "rules": [{"index": r + 1, "rule": t} for r, t in enumerate(texts)],
           "inputs": [v.name for v in spec.inputs], "outputs": [o.name for o in spec.outputs],
           "steps": int(tr.t.size), "control_error": tr.control_error, "coverage": coverage(tr),
           "fis_spec": spec.model_dump(by_alias=True, mode="json")}
    atomic_write_text(out / "trace.json", json_text(doc))
    return [str(out / "trace.csv"), str(out / "trace.json")]


def add_to_report(case: Case, report: Report, fis: FisSpec | None, header: dict | None, trace_dir: str | None,
                  scenario: str | None, as_json: bool) -> None:
    """``simulate``: rule coverage into the report's data (``--json``, cases that record traces), and with
    ``--trace`` the trace files, a note and the coverage table of the traced scenario."""
    if trace_dir or scenario:
        scenario = scenario_name(case, scenario)  # one-line error for a case without traces / a bad name
    elif not as_json or not case.supports_traces():
        return
    trs = traces(case, fis, header, all_scenarios=True)
    report.data["rule_coverage"] = coverage_doc(trs)
    if not trace_dir:
        return
    tr = next(t for t in trs if t.scenario == scenario)
    paths = write_trace(tr, trace_dir)
    report.notes.append(f"rule trace of scenario {tr.scenario!r} ({tr.t.size} steps; recomputed control matches "
                        f"the simulated one to {tr.control_error:.2g}): " + ", ".join(paths))
    doc = report.data["rule_coverage"]
    rows = [[r["index"], r["rule"], f"{100 * r['time_fired']:.1f} %",
             ", ".join(f"{100 * v:.1f} %" for v in r["mean_weight_share"].values()), f"{r['max_strength']:.3g}"]
            for r in doc["scenarios"][tr.scenario]["rules"]]
    report.tables.append((f"rule coverage, scenario {tr.scenario!r} (time firing above {doc['threshold']:g})",
                          ["#", "rule", "time fired", "mean weight share", "max strength"], rows))


def read_trace(trace_dir: str):
    """The RuleTrace that ``write_trace`` wrote to ``trace_dir``."""
    import json
    from pathlib import Path

    from gfstool.files import read_text
    from gfstool.fis.explain import RuleTrace
    from gfstool.spec.base import validate

    d = Path(trace_dir)
    try:
        doc = json.loads(read_text(d / "trace.json"))
    except json.JSONDecodeError as exc:
        raise SpecError(f"{d / 'trace.json'}: not JSON: {exc}") from None
    spec = validate(FisSpec, doc["fis_spec"], None)
    lines = read_text(d / "trace.csv").splitlines()
    head = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:] if ln], dtype=float).reshape(-1, len(head))
    col = {h: data[:, i] for i, h in enumerate(head)}
    R = len(doc["rules"])
    outs = doc["outputs"]
    ws = np.stack([np.stack([col[f"share:{r + 1}:{o}"] for r in range(R)], axis=-1) for o in outs], axis=-1)
    ctrl = np.stack([col[f"fis_out:{o}"] for o in outs], axis=-1)
    cols = {h: col[h] for h in head if ":" not in h}
    return RuleTrace(spec, doc["scenario"], col["t"], np.stack([col[f"fis_in:{v}"] for v in doc["inputs"]], axis=-1),
                     np.stack([col[f"strength:{r + 1}"] for r in range(R)], axis=-1), ws, np.full_like(ws, np.nan),
                     ctrl, np.full_like(ctrl, np.nan), float(doc.get("control_error") or np.nan), cols)


def trace_figures(trace_dir, out_dir: str, formats: tuple[str, ...]) -> list[str]:
    """The rule-activation figure of a trace directory."""
    from gfstool.plotting.style import save
    from gfstool.plotting.trace_plots import rule_activation_figure

    return save(rule_activation_figure(read_trace(str(trace_dir))), out_dir, "rule_activation", formats)


def case_trace_figures(case: Case, fis: FisSpec | None, run_dir: str | None, out_dir: str,
                       formats: tuple[str, ...]) -> list[str]:
    """``gfstool plot``'s rule-activation heatmap of the first scenario (cases that record traces)."""
    if not case.supports_traces():
        return []
    from gfstool.plotting.style import save
    from gfstool.plotting.trace_plots import rule_activation_figure
    from gfstool.rundir import RunDir

    header = None
    best = None if run_dir is None else RunDir(run_dir).best_fis
    if best is not None and best.exists():
        from gfstool.formats.thesis import read_header

        header = read_header(best.read_text())
    tr = traces(case, fis, header)[0]
    return save(rule_activation_figure(tr), out_dir, "rule_activation", formats)


__all__ = ["add_to_report", "case_trace_figures", "coverage_doc", "trace_figures", "read_trace", "prune_candidates", "supports_traces", "traces", "write_trace"]
