"""The run report as one self-contained HTML file: plotly.js and every figure's data inline, no request leaves
the file. Figures are built with plotly's Python package (which ships the JavaScript); the time slider is a
few lines of inline script that redraw a rule table and move a marker on the trajectory."""

from __future__ import annotations

import html
import json
from typing import Any

from gfstool.errors import MissingExtraError
from gfstool.optional import require


def _plotly():
    """``(plotly.graph_objects, make_subplots)``, or MissingExtraError naming the ``report`` extra."""
    go = require("plotly.graph_objects", "report", "gfstool report")
    return go, require("plotly.subplots", "report", "gfstool report").make_subplots


COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"]


def _layout(fig, height: int, title: str | None = None) -> None:
    fig.update_layout(height=height, margin=dict(l=60, r=20, t=40 if title else 20, b=40), template="plotly_white",
                      title=title, legend=dict(orientation="h", y=-0.18))


def history_fig(d: dict[str, Any]):
    go, _ = _plotly()
    h = d["history"]
    fig = go.Figure()
    for k, dash in (("best", None), ("mean", "dot"), ("median", "dash")):
        fig.add_trace(go.Scatter(x=h["generation"], y=h[k], name=k, mode="lines+markers", line=dict(dash=dash)))
    fig.update_yaxes(type="log", title="cost")
    fig.update_xaxes(title="generation", dtick=max(1, len(h["generation"]) // 10))
    _layout(fig, 320)
    return fig


def partitions_fig(d: dict[str, Any]):
    go, make_subplots = _plotly()
    best = d["best"]["mfs"]
    hand = (d.get("hand") or {}).get("mfs") or {}
    names = list(best)
    fig = make_subplots(rows=len(names), cols=1, subplot_titles=[f"{n} ({best[n]['kind']})" for n in names],
                        vertical_spacing=0.35 / max(len(names), 1))
    for i, n in enumerate(names, start=1):
        for k, (term, mu) in enumerate(best[n]["terms"].items()):
            col = COLORS[k % len(COLORS)]
            fig.add_trace(go.Scatter(x=best[n]["x"], y=mu, name=f"{term} tuned", line=dict(color=col),
                                     legendgroup=n, showlegend=True), row=i, col=1)
            if n in hand and term in hand[n]["terms"]:
                fig.add_trace(go.Scatter(x=hand[n]["x"], y=hand[n]["terms"][term], name=f"{term} before",
                                         line=dict(color=col, dash="dot"), legendgroup=n), row=i, col=1)
    _layout(fig, 230 * len(names))
    fig.update_layout(legend=dict(orientation="v", y=1, x=1.02))
    return fig


def surface_fig(d: dict[str, Any]):
    go, _ = _plotly()
    s = d["best"]["surface"]
    if s is None:
        return None
    if s["kind"] == "curve":
        fig = go.Figure(go.Scatter(x=s["x"], y=s["y"], mode="lines"))
        fig.update_xaxes(title=s["xname"])
        fig.update_yaxes(title=s["zname"])
    else:
        fig = go.Figure(go.Heatmap(x=s["x"], y=s["y"], z=s["z"], colorscale="RdBu", reversescale=True,
                                   colorbar=dict(title=s["zname"])))
        fig.update_xaxes(title=s["xname"])
        fig.update_yaxes(title=s["yname"])
    _layout(fig, 380)
    return fig


def responses_fig(d: dict[str, Any]):
    go, make_subplots = _plotly()
    tuned = d["traces"].get("tuned")
    if not tuned:
        return None
    hand = d["traces"].get("hand")
    cols = list(tuned["columns"])
    fig = make_subplots(rows=len(cols), cols=1, shared_xaxes=True, subplot_titles=cols,
                        vertical_spacing=0.25 / max(len(cols), 1))
    for i, c in enumerate(cols, start=1):
        fig.add_trace(go.Scatter(x=tuned["t"], y=tuned["columns"][c], name="tuned", line=dict(color=COLORS[0]),
                                 showlegend=i == 1, legendgroup="tuned"), row=i, col=1)
        if hand and c in hand["columns"]:
            fig.add_trace(go.Scatter(x=hand["t"], y=hand["columns"][c], name="before (spec's FIS)",
                                     line=dict(color=COLORS[1], dash="dot"), showlegend=i == 1,
                                     legendgroup="hand"), row=i, col=1)
    fig.update_xaxes(title="t (s)", row=len(cols), col=1)
    _layout(fig, 160 * len(cols) + 80)
    return fig


def slider_fig(d: dict[str, Any]):
    """The tuned trajectory (control and FIS inputs) over the rule-strength heatmap; the slider's marker is the
    layout's first shape."""
    go, make_subplots = _plotly()
    tr = d["traces"].get("tuned")
    if not tr:
        return None
    rules = d["best"]["rules"]
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, row_heights=[0.4, 0.6], vertical_spacing=0.06)
    for q, y in enumerate(tr["control"]):
        fig.add_trace(go.Scatter(x=tr["t"], y=y, name=f"control {q + 1}", line=dict(color=COLORS[q])), row=1, col=1)
    fig.add_trace(go.Heatmap(x=tr["t"], y=[f"{r + 1}" for r in range(len(rules))],
                             z=[list(col) for col in zip(*tr["strength"])], colorscale="Viridis", zmin=0, zmax=1,
                             colorbar=dict(title="strength", len=0.6, y=0.3),
                             hovertemplate="t %{x}<br>rule %{y}<br>strength %{z}<extra></extra>"), row=2, col=1)
    fig.update_yaxes(autorange="reversed", title="rule", row=2, col=1)
    fig.update_xaxes(title="t (s)", row=2, col=1)
    t0 = tr["t"][0] if tr["t"] else 0
    fig.update_layout(shapes=[dict(type="line", xref="x", yref="paper", x0=t0, x1=t0, y0=0, y1=1,
                                   line=dict(color="red", width=2))])
    _layout(fig, 460)
    return fig


def _table(title: str, columns: list[str], rows: list[list[Any]], attrs: str = "") -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(v))}</td>" for v in r) + "</tr>" for r in rows)
    cap = f"<caption>{html.escape(title)}</caption>" if title else ""
    return f"<table {attrs}>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return "-" if v is None else str(v)


CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0 auto;max-width:1100px;padding:16px;color:#222}
h1{font-size:1.5em;margin:0 0 .3em} h2{font-size:1.15em;border-bottom:1px solid #ddd;padding-bottom:3px;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0;font-size:.88em} td,th{border:1px solid #ddd;padding:3px 7px;text-align:left}
caption{text-align:left;font-weight:600;padding:3px 0} code,pre{background:#f5f5f5;padding:2px 4px;white-space:pre-wrap;word-break:break-all}
.grid{display:grid;grid-template-columns:1fr 1fr;gap:12px} .note{color:#666;font-size:.88em}
#slider-box{position:sticky;top:0;background:#fff;padding:6px 0;z-index:5;border-bottom:1px solid #eee}
#t-slider{width:100%} tr.rule td{color:#999} tr.rule.fired td{color:#111;background:#fff6d6}
.bar{display:inline-block;height:10px;background:#f39c12;vertical-align:middle}
"""

JS = """
(function(){
  const D = JSON.parse(document.getElementById('gfs-data').textContent);
  const cfg = {displaylogo:false, responsive:true, modeBarButtonsToRemove:['toImage']};
  for (const el of document.querySelectorAll('div.plot')) {
    const f = D.figures[el.id];
    if (f) Plotly.newPlot(el, f.data, f.layout, cfg);
  }
  const tr = D.trace;
  const slider = document.getElementById('t-slider');
  if (tr && slider) {
    const rows = Array.from(document.querySelectorAll('#rules-now tr.rule'));
    const label = document.getElementById('t-now');
    const show = function(k) {
      const s = tr.strength[k], ws = tr.weight_share[k], vs = tr.value_share[k];
      rows.forEach(function(row, r) {
        const fired = s[r] > 0;
        row.classList.toggle('fired', fired);
        row.dataset.strength = s[r];
        row.querySelector('.strength').textContent = s[r].toFixed(4);
        row.querySelector('.bar').style.width = (100 * s[r]).toFixed(1) + 'px';
        const w = ws[r][0], v = vs[r][0];
        row.querySelector('.wshare').textContent = (w === null ? '-' : (100 * w).toFixed(1) + ' %');
        row.querySelector('.vshare').textContent = (v === null ? '-' : v.toPrecision(4));
      });
      label.textContent = 't = ' + tr.t[k].toPrecision(6) + ' s, ' + tr.outputs[0] + ' = ' + tr.control[0][k].toPrecision(6)
        + ' (' + rows.filter(function(r){return r.classList.contains('fired');}).length + ' rules fired)';
      const el = document.getElementById('slider-plot');
      if (el && el.layout) Plotly.relayout(el, {'shapes[0].x0': tr.t[k], 'shapes[0].x1': tr.t[k]});
    };
    slider.addEventListener('input', function(){ show(parseInt(slider.value, 10)); });
    show(0);
  }
  document.body.dataset.ready = '1';
})();
"""


def _json_script(obj: Any) -> str:
    text = json.dumps(obj, separators=(",", ":"), allow_nan=False)
    return text.replace("</", "<\\/")


def render(d: dict[str, Any]) -> str:
    """The HTML document of collected report data ``d`` (``gfstool.report.data.collect``)."""
    go, _ = _plotly()
    import plotly.io as pio
    from plotly.offline import get_plotlyjs

    figs = {"history": history_fig(d) if d.get("history") else None, "partitions": partitions_fig(d),
            "surface": surface_fig(d), "responses": responses_fig(d), "slider-plot": slider_fig(d)}
    fig_json = {k: json.loads(pio.to_json(f, validate=False)) for k, f in figs.items() if f is not None}
    s = d["summary"]
    esc = html.escape
    parts = [f"<h1>gfstool run report: {esc(d['name'])} ({esc(d['case'])})</h1>",
             f"<p class='note'>{esc(d['run_dir'])}; gfstool {esc(str(s.get('gfstool_version')))}</p>",
             "<h2 id='sec-spec'>Spec</h2>",
             _table("", ["quantity", "value"],
                    [[k, _fmt(v)] for k, v in s.items()] + [["overrides", ", ".join(d["overrides"]) or "-"]]
                    + [[f"ga.{k}", json.dumps(v)] for k, v in (d.get("ga") or {}).items()], "id='spec-table'"),
             "<h2 id='sec-history'>GA history</h2>",
             "<div class='plot' id='history'></div>" if "history" in fig_json else "<p>no history.csv</p>",
             "<h2 id='sec-best'>Best FIS</h2>"]
    if d["genes"]:
        ranges = d.get("gene_ranges") or {}
        table = _table("", ["gene", "value", "range"],
                       [[k, _fmt(v), " .. ".join(map(_fmt, ranges.get(k) or [])) or "-"] for k, v in d["genes"].items()])
        parts.append(f"<details{' open' if len(d['genes']) <= 20 else ''}><summary>{len(d['genes'])} genes of the "
                     f"best individual</summary>{table}</details>")
    if d["best"]["thesis"]:
        parts.append(f"<p>Thesis notation:</p><pre id='thesis'>{esc(d['best']['thesis'])}</pre>")
    parts.append("<ol id='rules-words'>" + "".join(f"<li>{esc(r)}</li>" for r in d["best"]["rules"]) + "</ol>")
    parts += ["<h2 id='sec-partitions'>Partitions before (dotted) and after tuning</h2>",
              "<div class='plot' id='partitions'></div>"]
    if "surface" in fig_json:
        parts += ["<h2 id='sec-surface'>Control surface (tuned)</h2>", "<div class='plot' id='surface'></div>"]
    parts.append("<h2 id='sec-responses'>Closed-loop responses</h2>")
    at = d.get("after_tune")
    if at:
        for t in at["tables"]:
            parts.append(_table(t["title"], t["columns"], t["rows"], "class='after-tune'"))
        parts += [f"<p class='note'>{esc(n)}</p>" for n in at["notes"]]
    if "responses" in fig_json:
        parts.append("<div class='plot' id='responses'></div>")
    cov = d.get("coverage")
    trace = None
    if cov:
        sc = next(iter(cov["scenarios"]))
        rows = [[r["index"], r["rule"], f"{100 * r['time_fired']:.1f} %",
                 ", ".join(f"{100 * v:.1f} %" for v in r["mean_weight_share"].values()), f"{r['max_strength']:.3g}"]
                for r in cov["scenarios"][sc]["rules"]]
        parts += ["<h2 id='sec-coverage'>Rule coverage (tuned FIS)</h2>",
                  _table(f"scenario {sc}: share of time each rule fires above {cov['threshold']:g}",
                         ["#", "rule", "time fired", "mean weight share", "max strength"], rows, "id='coverage-table'")]
        never = d.get("prune_candidates") if d.get("prune_candidates") is not None else cov["never_fired"]
        parts.append("<p id='prune'>Rules that fire in no training scenario (prune candidates): "
                     + (esc("; ".join(f"{r['index']}: {r['rule']}" for r in never)) or "none") + "</p>")
        tr = d["traces"]["tuned"]
        trace = {"t": tr["t"], "strength": tr["strength"], "weight_share": tr["weight_share"],
                 "value_share": tr["value_share"], "control": tr["control"],
                 "outputs": [r for r in d["best"].get("outputs", [])] or ["u"]}
        rule_rows = "".join(
            f"<tr class='rule' data-rule='{i + 1}'><td>{i + 1}</td><td>{esc(text)}</td><td class='strength'></td>"
            f"<td><span class='bar'></span></td><td class='wshare'></td><td class='vshare'></td></tr>"
            for i, text in enumerate(d["best"]["rules"]))
        parts += ["<h2 id='sec-instant'>Which rules acted, instant by instant</h2>",
                  "<div id='slider-box'><input type='range' id='t-slider' min='0' "
                  f"max='{len(tr['t']) - 1}' value='0' step='1'><div id='t-now'></div></div>",
                  "<div class='plot' id='slider-plot'></div>",
                  "<table id='rules-now'><thead><tr><th>#</th><th>rule</th><th>strength</th><th></th>"
                  "<th>weight share</th><th>share of the control</th></tr></thead><tbody>" + rule_rows
                  + "</tbody></table>",
                  f"<p class='note'>{tr['steps']} control steps recorded"
                  + (f", {len(tr['t'])} shown" if tr["downsampled"] else "")
                  + f"; the control recomputed from the rules matches the simulated one to "
                  f"{_fmt(tr['control_error'])}. Weight share: the rule's fraction of the aggregated area (centroid) "
                  "or of the total weight; share of the control: its part of the defuzzified value "
                  "(see docs/explain.md).</p>"]
    payload = {"figures": fig_json, "trace": trace}
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<meta name='viewport' content='width=device-width'><title>gfstool report {esc(d['name'])}</title>"
            f"<style>{CSS}</style><script>{get_plotlyjs()}</script></head><body>"
            + "\n".join(parts)
            + f"<script type='application/json' id='gfs-data'>{_json_script(payload)}</script>"
            + f"<script>{JS}</script></body></html>\n")


__all__ = ["MissingExtraError", "render"]
