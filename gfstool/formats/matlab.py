"""MATLAB / Octave ``.fis`` files (Fuzzy Logic Toolbox text format).

Writing: ``Version=2.0``, only the standard ``[System]`` keys in MATLAB's order (the Octave toolkit's
``readfis`` reads them positionally; fuzzylite rejects unknown keys), the compact form ``Key=value``.
Settings the format has no key for (resolution, exact_centroid, clip_inputs, explicit output defaults)
go into a leading ``% gfstool: ...`` comment, which every reader skips and ``from_string`` applies.

Shoulders: a vertical edge at the range end (``trap [lo lo c d]``, ``tri [lo lo c]``) is written with its
outer foot moved outside the range (``[lo-(d-c) lo c d]``) because Octave demands A < B <= C < D; on the
range the two are identical. The writer lists the terms it changed, with the side, in the comment
(``% gfstool: shoulders=temperature.Cool:L,...``) and ``from_string`` moves exactly those feet back, so
round trips are exact; a file without that comment is read as written.
Input MFs keep their vertical edges when ``clip_inputs`` is false (the moved foot would
change mu outside the range). A vertical edge inside the range is written as is (MATLAB and fuzzylite read
it; Octave rejects it).

Reading tolerates MATLAB's own variants: spaces around ``=``, parameter vectors padded with zeros, no
Version line, ``%``/``#`` comments, fuzzylite's ``1.000 , 2.000 (1.000) : 1`` rule style.
"""

from __future__ import annotations

import math
import re
from typing import Any

from gfstool.errors import ExportError, ParseError
from gfstool.formats._common import build_spec, export_rules, ident, meta_items, meta_parse, num, parse_num
from gfstool.spec.fis import N_PARAMS, FisSpec

NAME = "matlab"
SUFFIXES = (".fis",)
IMPORTABLE = True
DESCRIPTION = "MATLAB/Octave Fuzzy Logic Toolbox .fis"

_MF_OUT = {"tri": "trimf", "trap": "trapmf", "gauss": "gaussmf", "gbell": "gbellmf", "sigmoid": "sigmf",
           "constant": "constant", "linear": "linear"}
_MF_IN = {v: k for k, v in _MF_OUT.items()}
_CARRIED = {"and", "or", "implication", "aggregation", "defuzzification"}


def _outward(t, lo: float, hi: float, move: bool) -> list[float]:
    """MF parameters with a vertical edge at/beyond a range end given a foot outside the range."""
    p = list(t.params)
    if not move or t.type not in ("tri", "trap"):
        return p
    if t.type == "tri":
        a, b, c = p
        if a == b and b <= lo:
            p[0] = b - (c - b)
        if b == c and b >= hi:
            p[2] = b + (b - a)
        return p
    a, b, c, d = p
    if a == b and b <= lo:
        p[0] = b - ((d - c) if d > c else (hi - lo))
    if c == d and c >= hi:
        p[3] = c + ((b - a) if b > a else (hi - lo))
    return p


def _inward(kind: str, p: list[float], sides: str) -> list[float]:
    """Undo ``_outward`` on the sides (``L``, ``R``) it moved: the foot returns onto its vertex."""
    q = list(p)
    if "L" in sides:
        q[0] = q[1]
    if "R" in sides:
        q[-1] = q[-2]
    return q


def _moved_sides(t, lo: float, hi: float, move: bool) -> str:
    new = _outward(t, lo, hi, move)
    return ("L" if new[0] != t.params[0] else "") + ("R" if new[-1] != t.params[-1] else "")


def to_string(spec: FisSpec) -> str:
    """The spec as a ``.fis`` file. Raises ExportError for Mamdani ``wtaver`` (MATLAB's is Sugeno-only)."""
    if spec.type == "mamdani" and spec.defuzzification == "wtaver":
        raise ExportError("matlab: Mamdani defuzzification 'wtaver' (weighted average of MF centres) has no "
                          ".fis equivalent: MATLAB's wtaver is defined for Sugeno systems only")
    rules = export_rules(spec, NAME)
    lines = []
    meta = meta_items(spec, _CARRIED, defaults_carried=False)
    moved = [f"{v.name}.{t.name}:{sides}" for kind, variables in (("in", spec.inputs), ("out", spec.outputs))
             for v in variables for t in v.terms
             if (sides := _moved_sides(t, *v.range, kind == "out" or spec.clip_inputs))]
    if moved:
        meta.append("shoulders=" + ",".join(moved))
    if meta:
        lines.append("% gfstool: " + " ".join(meta))
    lines += [
        "[System]",
        f"Name='{spec.name}'",
        f"Type='{spec.type}'",
        "Version=2.0",
        f"NumInputs={len(spec.inputs)}",
        f"NumOutputs={len(spec.outputs)}",
        f"NumRules={len(rules)}",
        f"AndMethod='{spec.and_}'",
        f"OrMethod='{spec.or_}'",
        f"ImpMethod='{spec.implication}'",
        f"AggMethod='{spec.aggregation}'",
        f"DefuzzMethod='{spec.defuzzification}'",
    ]
    for kind, variables in (("Input", spec.inputs), ("Output", spec.outputs)):
        for i, v in enumerate(variables, 1):
            lo, hi = v.range
            move = kind == "Output" or spec.clip_inputs
            lines += ["", f"[{kind}{i}]", f"Name='{v.name}'", f"Range=[{num(lo)} {num(hi)}]", f"NumMFs={len(v.terms)}"]
            for j, t in enumerate(v.terms, 1):
                params = " ".join(num(x) for x in _outward(t, lo, hi, move))
                lines.append(f"MF{j}='{t.name}':'{_MF_OUT[t.type]}',[{params}]")
    lines += ["", "[Rules]"]
    n_in, n_out = len(spec.inputs), len(spec.outputs)
    for r in rules:
        a = [0] * n_in
        for i, j, neg in r.ante:
            a[i] = -(j + 1) if neg else j + 1
        c = [0] * n_out
        for o, k in r.cons:
            c[o] = k + 1
        conn = 2 if r.connective == "or" else 1
        lines.append(f"{' '.join(map(str, a))}, {' '.join(map(str, c))} ({num(r.weight)}) : {conn}")
    return "\n".join(lines) + "\n"


_SECTION = re.compile(r"^\[(\w+)\]$")
_KEY = re.compile(r"^(\w+)\s*=\s*(.*)$")
_MF = re.compile(r"^MF(\d+)\s*=\s*'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]\s*$")
_RULE = re.compile(r"^([^,]*),([^(]*)\(([^)]*)\)\s*:\s*(\S+)\s*$")
_OPS = {"AndMethod": ("and", ("min", "prod")), "OrMethod": ("or", ("max", "probor")),
        "ImpMethod": ("implication", ("min", "prod")), "AggMethod": ("aggregation", ("max", "sum", "probor")),
        "DefuzzMethod": ("defuzzification", ("centroid", "bisector", "mom", "som", "lom", "wtaver", "wtsum"))}


def _unquote(vl: tuple[str, int], source: str, key: str) -> str:
    value, line = vl
    v = value.strip()
    if len(v) >= 2 and v[0] == v[-1] == "'":
        return v[1:-1]
    raise ParseError(f"{source}:{line}: expected a quoted string for {key}, e.g. {key}='...', got {value!r}")


def _int(vl: tuple[str, int], source: str, key: str) -> int:
    value, line = vl
    v = parse_num(value, source, line, key)
    if not math.isfinite(v) or v != int(v) or v < 0:
        raise ParseError(f"{source}:{line}: expected a non-negative integer for {key}, got {value!r}")
    return int(v)


def _index(text: str, source: str, line: int, what: str) -> int:
    v = parse_num(text, source, line, what)
    if not math.isfinite(v):
        raise ParseError(f"{source}:{line}: expected an integer for the {what}, got {text!r}")
    if v != int(v):
        raise ParseError(f"{source}:{line}: {what} {text!r} has a hedge (fractional MF index), which gfstool "
                         "does not support; expected an integer MF index")
    return int(v)


def from_string(text: str, source: str = "<string>") -> FisSpec:
    """Read a ``.fis`` file. Errors name ``source:line``."""
    system: dict[str, tuple[str, int]] = {}
    sections: dict[str, dict[str, Any]] = {}
    rules: list[tuple[str, int]] = []
    data: dict[str, Any] = {}
    current = None
    for n, raw in enumerate(text.splitlines(), 1):
        s = raw.strip()
        if not s:
            continue
        if s[0] in "%#":
            meta_parse(s[1:], source, n, data)
            continue
        m = _SECTION.match(s)
        if m:
            current = m.group(1)
            if current != "System" and current != "Rules" and not re.match(r"^(Input|Output)\d+$", current):
                raise ParseError(f"{source}:{n}: unknown section [{current}]; expected [System], [InputN], "
                                 "[OutputN] or [Rules]")
            if current in sections or (current == "System" and system):
                raise ParseError(f"{source}:{n}: duplicate section [{current}]")
            if current not in ("System", "Rules"):
                sections[current] = {"line": n, "mfs": {}}
            continue
        if current is None:
            raise ParseError(f"{source}:{n}: expected [System] before {s!r}")
        if current == "Rules":
            rules.append((s, n))
            continue
        mm = _MF.match(s)
        if mm and current != "System":
            sections[current]["mfs"][int(mm.group(1))] = (mm.group(2), mm.group(3), mm.group(4), n)
            continue
        km = _KEY.match(s)
        if not km:
            raise ParseError(f"{source}:{n}: expected Key=value or MFi='label':'type',[params], got {s!r}")
        key, value = km.group(1), km.group(2)
        if current == "System":
            system[key] = (value, n)
        else:
            sections[current][key] = (value, n)
    if not system:
        raise ParseError(f"{source}:1: expected a [System] section")
    line_of: dict[tuple, int] = {}
    known = {"Name", "Type", "Version", "NumInputs", "NumOutputs", "NumRules", *_OPS}
    for key, (value, n) in system.items():
        if key not in known:
            raise ParseError(f"{source}:{n}: unknown [System] key {key!r}; expected one of {sorted(known)}")
    for key in ("Name", "Type", "NumInputs", "NumOutputs"):
        if key not in system:
            raise ParseError(f"{source}: [System] lacks {key}=")
    name = _unquote(system["Name"], source, "Name")
    data["name"] = ident(name, source, system["Name"][1], "the FIS Name")
    kind = _unquote(system["Type"], source, "Type").lower()
    if kind not in ("mamdani", "sugeno"):
        raise ParseError(f"{source}:{system['Type'][1]}: expected Type='mamdani' or 'sugeno', got {kind!r}")
    data["type"] = kind
    for key, (field, allowed) in _OPS.items():
        if key in system:
            v = _unquote(system[key], source, key).lower()
            if v not in allowed:
                raise ParseError(f"{source}:{system[key][1]}: {key} {v!r} is not supported; expected one of {allowed}")
            data[field] = v
            line_of[(field,)] = system[key][1]
    n_in = _int(system["NumInputs"], source, "NumInputs")
    n_out = _int(system["NumOutputs"], source, "NumOutputs")
    for kind_name, count, field in (("Input", n_in, "inputs"), ("Output", n_out, "outputs")):
        variables = []
        for i in range(1, count + 1):
            sec = sections.get(f"{kind_name}{i}")
            if sec is None:
                raise ParseError(f"{source}: NumIn/Outputs says {count} but there is no [{kind_name}{i}] section")
            vpath = (field, i - 1)
            line_of[vpath] = sec["line"]
            for key in ("Name", "Range", "NumMFs"):
                if key not in sec:
                    raise ParseError(f"{source}:{sec['line']}: [{kind_name}{i}] lacks {key}=")
            vname = ident(_unquote(sec["Name"], source, "Name"), source, sec["Name"][1], "a variable Name")
            rv, rn = sec["Range"]
            inner = rv.strip()[1:-1] if rv.strip()[:1] == "[" and rv.strip()[-1:] == "]" else None
            parts = inner.replace(",", " ").split() if inner is not None else []  # no regex: linear in the line
            if len(parts) != 2:
                raise ParseError(f"{source}:{rn}: expected Range=[lo hi], got {rv!r}")
            lo, hi = parse_num(parts[0], source, rn, "range"), parse_num(parts[1], source, rn, "range")
            line_of[vpath + ("range",)] = rn
            n_mfs = _int(sec["NumMFs"], source, "NumMFs")
            terms = []
            for j in range(1, n_mfs + 1):
                if j not in sec["mfs"]:
                    raise ParseError(f"{source}:{sec['NumMFs'][1]}: NumMFs={n_mfs} but MF{j}= is missing")
                label, mtype, ptext, mn = sec["mfs"][j]
                ident(label, source, mn, "an MF label")
                if mtype not in _MF_IN:
                    raise ParseError(f"{source}:{mn}: MF type {mtype!r} is not supported; expected one of "
                                     f"{sorted(_MF_IN)}")
                t = _MF_IN[mtype]
                vals = [parse_num(x, source, mn, "an MF parameter") for x in ptext.replace(",", " ").split()]
                k = n_in + 1 if t == "linear" else N_PARAMS[t]
                if len(vals) < k or any(x != 0 for x in vals[k:]):
                    raise ParseError(f"{source}:{mn}: {mtype} takes {k} parameters, got [{ptext.strip()}]")
                vals = vals[:k]
                sides = data.get("_shoulders", {}).get(f"{vname}.{label}", "")
                if sides and t in ("tri", "trap"):
                    vals = _inward(t, vals, sides)
                line_of[vpath + ("terms", j - 1)] = mn
                terms.append({"name": label, "type": t, "params": vals})
            extra = set(sec["mfs"]) - set(range(1, n_mfs + 1))
            if extra:
                raise ParseError(f"{source}:{sec['mfs'][min(extra)][3]}: MF{min(extra)} beyond NumMFs={n_mfs}")
            var = {"name": vname, "range": [lo, hi], "terms": terms}
            if field == "outputs":
                var["default"] = 0.5 * (lo + hi)  # MATLAB's no-rule-fired value: mid-range
            variables.append(var)
        data[field] = variables
    flat = []
    for r, (s, n) in enumerate(rules):
        m = _RULE.match(s)
        if not m:
            raise ParseError(f"{source}:{n}: expected a rule 'i1 .. iN, o1 .. oM (weight) : connective', got {s!r}")
        ante_t, cons_t = m.group(1).split(), m.group(2).split()
        if len(ante_t) != n_in or len(cons_t) != n_out:
            raise ParseError(f"{source}:{n}: expected {n_in} antecedent and {n_out} consequent indices, got "
                             f"{len(ante_t)} and {len(cons_t)}")
        ante = {}
        for i, tok in enumerate(ante_t):
            k = _index(tok, source, n, "antecedent index")
            if k == 0:
                continue
            terms = data["inputs"][i]["terms"]
            if abs(k) > len(terms):
                raise ParseError(f"{source}:{n}: MF index {k} out of range for input {i + 1} (1..{len(terms)})")
            ante[data["inputs"][i]["name"]] = ("not " if k < 0 else "") + terms[abs(k) - 1]["name"]
        cons = {}
        for o, tok in enumerate(cons_t):
            k = _index(tok, source, n, "consequent index")
            if k == 0:
                continue
            terms = data["outputs"][o]["terms"]
            if k < 0 or k > len(terms):
                raise ParseError(f"{source}:{n}: consequent index {k} for output {o + 1}: expected 0..{len(terms)}"
                                 + (" (negated consequents are not supported)" if k < 0 else ""))
            cons[data["outputs"][o]["name"]] = terms[k - 1]["name"]
        weight = parse_num(m.group(3), source, n, "the rule weight")
        conn = m.group(4)
        if conn not in ("1", "2"):
            raise ParseError(f"{source}:{n}: expected connective 1 (and) or 2 (or), got {conn!r}")
        if not cons:
            continue  # a rule that sets no output has no effect
        line_of[("rules", len(flat))] = n
        flat.append({"if": ante, "then": cons, "connective": "or" if conn == "2" and len(ante) > 1 else "and",
                     "weight": weight})
    if "NumRules" in system and _int(system["NumRules"], source, "NumRules") != len(rules):
        raise ParseError(f"{source}:{system['NumRules'][1]}: NumRules={system['NumRules'][0].strip()} but "
                         f"[Rules] has {len(rules)} rule lines")
    data["rules"] = flat
    return build_spec(data, source, line_of)


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "to_string", "from_string"]
