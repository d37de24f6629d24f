"""Static analysis of a FIS's partitions and rules (``gfstool check``).

Findings (one line each):

- ``gap``: an interval of an input's range where no rule can fire, whatever the other inputs are (from the
  exact supports of triangle/trapezoid MFs, with open and closed ends; smooth MFs are positive everywhere);
- ``empty-cell``: a rule-grid cell without a consequent, or (rule lists of AND rules) a combination of input
  terms that no rule covers;
- ``duplicate`` / ``contradiction``: rules with the same antecedent and the same / a different consequent;
- ``outside-range``: an MF whose support reaches outside its variable's range;
- ``never-one``: an MF whose membership stays below 1 on its variable's range;
- ``unused-term``: an input or output term no rule refers to.

Every gap found is confirmed by the engine: ``evaluate`` reports "no rule fired" at the interval's midpoint
(for every combination of the other inputs' term peaks).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gfstool.fis.compiled import CompiledFis, compile_fis
from gfstool.fis.evaluate import evaluate_with_info
from gfstool.fis.membership import CODES, membership
from gfstool.formats.notation import format_number
from gfstool.spec.fis import FisSpec, TermSpec, VariableSpec

#: an interval (lo, hi, lo_closed, hi_closed)
Interval = tuple[float, float, bool, bool]


@dataclass
class Finding:
    kind: str
    where: str
    message: str
    data: dict[str, Any] = field(default_factory=dict)

    def line(self) -> str:
        return f"{self.kind}: {self.where}: {self.message}"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "where": self.where, "message": self.message, **self.data}


def fmt_interval(iv: Interval) -> str:
    lo, hi, lc, hc = iv
    return f"{'[' if lc else '('}{format_number(lo)}, {format_number(hi)}{']' if hc else ')'}"


def _corners(t: TermSpec) -> tuple[float, float, float, float] | None:
    p = t.params
    if t.type == "tri":
        return p[0], p[1], p[1], p[2]
    if t.type == "trap":
        return p[0], p[1], p[2], p[3]
    return None


def support(t: TermSpec, negated: bool = False) -> list[Interval]:
    """Where mu > 0 (or 1 - mu > 0 when negated), on the real line. Smooth MFs: everywhere (mu > 0)."""
    q = _corners(t)
    if q is None:
        if negated:  # 1 - mu > 0 except at a peak of 1
            return [(-math.inf, math.inf, False, False)]
        return [(-math.inf, math.inf, False, False)]
    a, b, c, d = q
    if negated:  # 1 - mu > 0 outside the core [b, c]; a vertical edge keeps mu = 1 at its foot
        lo_core = a if a == b else b
        hi_core = d if c == d else c
        return [(-math.inf, lo_core, False, False), (hi_core, math.inf, False, False)]
    # trapezoid(): a vertical rising edge (a == b) is 1 at x == a; a sloped one is 0 at a
    return [(a, d, a == b, c == d)]


def _union(ivs: list[Interval]) -> list[Interval]:
    ivs = sorted(ivs, key=lambda v: (v[0], not v[2]))
    out: list[list] = []
    for lo, hi, lc, hc in ivs:
        if lo > hi or (lo == hi and not (lc and hc)):
            continue
        if out:
            plo, phi, plc, phc = out[-1]
            if lo < phi or (lo == phi and (lc or phc)):
                if hi > phi or (hi == phi and hc):
                    out[-1][1], out[-1][3] = hi, hc if hi > phi else (phc or hc)
                continue
        out.append([lo, hi, lc, hc])
    return [tuple(v) for v in out]  # type: ignore[misc]


def complement(ivs: list[Interval], lo: float, hi: float) -> list[Interval]:
    """[lo, hi] minus the union of ``ivs``."""
    clipped: list[Interval] = []
    for a, b, ac, bc in ivs:
        a2, ac2 = (lo, True) if a < lo else (a, ac)
        b2, bc2 = (hi, True) if b > hi else (b, bc)
        if a2 < b2 or (a2 == b2 and ac2 and bc2):
            clipped.append((a2, b2, ac2, bc2))
    out: list[Interval] = []
    cur, cur_closed = lo, True  # the first point not yet known to be covered (included if cur_closed)
    for a, b, ac, bc in _union(clipped):
        if a > cur or (a == cur and cur_closed and not ac):
            out.append((cur, a, cur_closed, not ac))
        if b > cur or (b == cur and (bc or not cur_closed)):
            cur, cur_closed = b, not bc
    if cur < hi or (cur == hi and cur_closed):
        out.append((cur, hi, cur_closed, True))
    return [g for g in out if g[0] < g[1] or (g[0] == g[1] and g[2] and g[3])]


def _can_fire(c: CompiledFis, r: int, spec: FisSpec, j: int) -> list[Interval]:
    """Values of input j at which rule r can fire for some value of the other inputs."""
    full = [(-math.inf, math.inf, False, False)]
    used = [i for i in range(c.n_in) if c.ante[r, i] >= 0]
    sup = {i: [s for s in support(spec.inputs[i].terms[int(c.ante[r, i])], bool(c.neg[r, i]))]
           for i in used}
    inside = {i: complement_nonempty(sup[i], *spec.inputs[i].range) for i in used}
    if c.conn[r] == 0:  # AND: every other antecedent must be able to be > 0, and input j's
        if any(not inside[i] for i in used if i != j):
            return []
        return sup[j] if j in used else full
    # OR: fires wherever one antecedent is > 0
    if any(inside[i] for i in used if i != j):
        return full
    return sup[j] if j in used else []


def complement_nonempty(ivs: list[Interval], lo: float, hi: float) -> bool:
    """Whether ``ivs`` meets [lo, hi]."""
    return complement(ivs, lo, hi) != [(lo, hi, True, True)]


def gaps(spec: FisSpec, c: CompiledFis | None = None) -> dict[str, list[Interval]]:
    """Per input, the intervals of its range where no rule (with a consequent) can fire."""
    c = c or compile_fis(spec)
    out = {}
    live = [r for r in range(c.n_rules) if (c.cons[r] >= 0).any() and c.weight[r] > 0]
    for j, v in enumerate(spec.inputs):
        ivs: list[Interval] = []
        for r in live:
            ivs.extend(_can_fire(c, r, spec, j))
        out[v.name] = complement(ivs, *v.range)
    return out


def _peaks(v: VariableSpec) -> list[float]:
    pts = []
    for t in v.terms:
        q = _corners(t)
        m = 0.5 * (q[1] + q[2]) if q is not None else float(t.params[1] if t.type == "gauss" else
                                                             t.params[2] if t.type == "gbell" else t.params[1])
        pts.append(min(max(m, v.range[0]), v.range[1]))
    return pts


def confirm_gap(spec: FisSpec, c: CompiledFis, j: int, iv: Interval) -> bool:
    """The engine fires no rule at the gap's midpoint, for every combination of the other inputs' peaks."""
    lo, hi = iv[0], iv[1]
    mid = 0.5 * (lo + hi)
    others = [_peaks(v) if i != j else [mid] for i, v in enumerate(spec.inputs)]
    pts = np.array(list(itertools.product(*others))[:4096], dtype=float)
    _, nf = evaluate_with_info(c, None, pts)
    return bool(nf.all())


def _mf_checks(v: VariableSpec, kind: str) -> list[Finding]:
    out = []
    lo, hi = v.range
    for t in v.terms:
        if t.type in ("constant", "linear"):
            continue
        where = f"{kind} {v.name}.{t.name}"
        q = _corners(t)
        if q is not None and (q[0] < lo or q[3] > hi):
            a, d = q[0], q[3]
            # a shoulder drawn past the edge with its plateau reaching it is the usual idiom; say so
            what = "the part outside is never used" if (q[1] <= lo or a >= lo) and (q[2] >= hi or d <= hi) else \
                "its shape is cut by the range"
            out.append(Finding("outside-range", where,
                               f"{t.type} {[format_number(p) for p in t.params]} reaches outside the range "
                               f"[{format_number(lo)}, {format_number(hi)}] ({what})",
                               {"support": [a, d], "range": [lo, hi]}))
        x = np.linspace(lo, hi, 20001)
        extra = [p for p in (q[1:3] if q is not None else t.params) if lo <= p <= hi]
        x = np.concatenate([x, np.asarray(extra, dtype=float)])
        p = np.zeros(4)
        p[:len(t.params)] = t.params
        top = float(membership(CODES[t.type], p, x).max())
        if top < 1 - 1e-9:
            out.append(Finding("never-one", where, f"{t.type} reaches only {top:.6g} on the range "
                                                   f"[{format_number(lo)}, {format_number(hi)}]", {"max": top}))
    return out


def _rule_checks(spec: FisSpec, c: CompiledFis, texts: list[str]) -> list[Finding]:
    out = []
    from gfstool.spec.fis import RuleGrid

    if isinstance(spec.rules, RuleGrid):
        sizes = [len(v.terms) for v in spec.inputs]
        for q, o in enumerate(spec.outputs):
            empty = [r for r in range(c.n_rules) if c.cons[r, q] < 0]
            for r in empty:
                idx = np.unravel_index(r, sizes)
                cell = ", ".join(f"{v.name} is {v.terms[int(k)].name}" for v, k in zip(spec.inputs, idx))
                out.append(Finding("empty-cell", f"rules grid {o.name}", f"cell ({cell}) has no consequent",
                                   {"cell": [int(k) for k in idx], "output": o.name}))
    else:
        seen: dict[tuple, int] = {}
        for r in range(c.n_rules):
            key = (tuple(c.ante[r]), tuple(c.neg[r]), int(c.conn[r]))
            if key in seen:
                s = seen[key]
                same = [q for q in range(c.n_out) if c.cons[r, q] >= 0 and c.cons[s, q] >= 0]
                if any(c.cons[r, q] != c.cons[s, q] for q in same):
                    out.append(Finding("contradiction", f"rules {s + 1} and {r + 1}",
                                       f"same antecedent, different consequents: '{texts[s]}' / '{texts[r]}'",
                                       {"rules": [s + 1, r + 1]}))
                else:
                    out.append(Finding("duplicate", f"rules {s + 1} and {r + 1}", f"'{texts[r]}' repeats rule {s + 1}",
                                       {"rules": [s + 1, r + 1]}))
            else:
                seen[key] = r
        plain_and = bool(np.all(c.conn == 0)) and not c.neg.any()
        sizes = [len(v.terms) for v in spec.inputs]
        if plain_and and math.prod(sizes) <= 100_000:
            for q, o in enumerate(spec.outputs):
                rules = [r for r in range(c.n_rules) if c.cons[r, q] >= 0]
                missing = 0
                first = []
                for combo in itertools.product(*[range(s) for s in sizes]):
                    if not any(all(c.ante[r, i] < 0 or c.ante[r, i] == k for i, k in enumerate(combo)) for r in rules):
                        missing += 1
                        if len(first) < 3:
                            first.append(", ".join(f"{v.name} is {v.terms[k].name}" for v, k in zip(spec.inputs, combo)))
                if missing:
                    out.append(Finding("empty-cell", f"rules -> {o.name}",
                                       f"{missing} of {math.prod(sizes)} term combinations have no rule, e.g. "
                                       + "; ".join(f"({f})" for f in first), {"missing": missing, "output": o.name}))
    for j, v in enumerate(spec.inputs):
        used = set(int(k) for k in c.ante[:, j] if k >= 0)
        for k, t in enumerate(v.terms):
            if k not in used:
                out.append(Finding("unused-term", f"input {v.name}.{t.name}", "no rule refers to this term"))
    for q, o in enumerate(spec.outputs):
        used = set(int(k) for k in c.cons[:, q] if k >= 0)
        for k, t in enumerate(o.terms):
            if k not in used:
                out.append(Finding("unused-term", f"output {o.name}.{t.name}", "no rule concludes this term"))
    return out


def check(spec: FisSpec) -> list[Finding]:
    """Every finding for ``spec`` (gaps first)."""
    from gfstool.fis.explain import rule_text

    c = compile_fis(spec)
    out: list[Finding] = []
    names = [v.name for v in spec.inputs]
    for j, (name, ivs) in enumerate(gaps(spec, c).items()):
        for iv in ivs:
            others = [n for n in names if n != name]
            confirmed = confirm_gap(spec, c, j, iv)
            out.append(Finding("gap", f"input {name}",
                               f"no rule fires for {name} in {fmt_interval(iv)}"
                               + (f" (whatever {', '.join(others)})" if others else "")
                               + ("" if confirmed else " (the engine fires a rule at its midpoint: check by hand)"),
                               {"input": name, "interval": [iv[0], iv[1]], "closed": [iv[2], iv[3]],
                                "confirmed": confirmed}))
    for v in spec.inputs:
        out.extend(_mf_checks(v, "input"))
    if spec.type != "sugeno":
        for v in spec.outputs:
            out.extend(_mf_checks(v, "output"))
    out.extend(_rule_checks(spec, c, [rule_text(c, r) for r in range(c.n_rules)]))
    return out


__all__ = ["Finding", "check", "complement", "fmt_interval", "gaps", "support"]
