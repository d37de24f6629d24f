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
import warnings
from collections import Counter
from typing import Any

from gfstool.errors import ExportError, ParseError
from gfstool.fis import registry as REG
from gfstool.formats._common import build_spec, export_rules, meta_items, meta_parse, num, parse_num, refuse_hedges
from gfstool.formats.names import FormatWarning, assign, export_names
from gfstool.spec.fis import N_PARAMS, FisSpec

NAME = "matlab"
SUFFIXES = (".fis",)
IMPORTABLE = True
DESCRIPTION = "MATLAB/Octave Fuzzy Logic Toolbox .fis"

# MF names from the one registry (gfstool.fis.registry); ramp has two MATLAB names by direction
# (linsmf / linzmf, registry.to_format / from_format), the others MATLAB's parameter order
_MF_OUT = {k: v for k, v in REG.format_mf_names("matlab").items() if k != "ramp"}
_MF_IN = {v: k for k, v in _MF_OUT.items()} | {"linsmf": "ramp", "linzmf": "ramp"}
#: the names (and the registry's fuzzylite parameter order) fuzzylite's FisExporter writes for its own terms
_FUZZYLITE_MF = {"rampmf": "Ramp", "cosinemf": "Cosine", "concavemf": "Concave", "discretemf": "Discrete",
                 "rectmf": "Rectangle", "spikemf": "Spike", "binarymf": "Binary", "function": "Function"}
_CARRIED = {"and", "or", "implication", "aggregation", "defuzzification"}
_PLAIN = re.compile(r"^[A-Za-z0-9_]+$")


def writable(name: str, path: str = "") -> bool:
    """Whether a name can stand between the quotes of ``Name='...'`` / ``MFi='...'``: MATLAB has no escape
    for ``'``, fuzzylite splits on ``:`` and ``,`` and strips spaces, and a line holds no line break."""
    return bool(name) and name == name.strip() and not any(c in name for c in "'\":,[]%#") \
        and name.isprintable()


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
    if t.type not in ("tri", "trap"):  # a function term has no parameters at all
        return ""
    new = _outward(t, lo, hi, move)
    return ("L" if new[0] != t.params[0] else "") + ("R" if new[-1] != t.params[-1] else "")


def to_string(spec: FisSpec) -> str:
    """The spec as a ``.fis`` file. Raises ExportError for Mamdani ``wtaver`` (MATLAB's is Sugeno-only)."""
    if spec.type == "mamdani" and spec.defuzzification == "wtaver":
        raise ExportError("matlab: Mamdani defuzzification 'wtaver' (weighted average of MF centres) has no "
                          ".fis equivalent: MATLAB's wtaver is defined for Sugeno systems only")
    rules = export_rules(spec, NAME)
    written, name_items = export_names(spec, writable, unique=False)
    lines = []
    meta = meta_items(spec, _CARRIED, defaults_carried=False)
    moved = []
    pairs = Counter((written[p.split(".")[0]], w) for p, w in written.items() if "." in p)
    for kind, variables in (("i", spec.inputs), ("o", spec.outputs)):
        for k, v in enumerate(variables):
            for j, t in enumerate(v.terms):
                sides = _moved_sides(t, *v.range, kind == "o" or spec.clip_inputs)
                if sides:
                    vw, tw = written[f"{kind}{k}"], written[f"{kind}{k}.{j}"]
                    plain = _PLAIN.match(vw) and _PLAIN.match(tw) and pairs[(vw, tw)] == 1
                    key = f"{vw}.{tw}" if plain else f"@{kind}{k}.{j}"  # by position if names are ambiguous
                    moved.append(f"{key}:{sides}")
    if moved:
        meta.append("shoulders=" + ",".join(moved))
    meta += name_items
    if meta:
        lines.append("% gfstool: " + " ".join(meta))
    lines += [
        "[System]",
        f"Name='{written['']}'",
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
            vpath = f"{kind[0].lower()}{i - 1}"
            lines += ["", f"[{kind}{i}]", f"Name='{written[vpath]}'", f"Range=[{num(lo)} {num(hi)}]",
                      f"NumMFs={len(v.terms)}"]
            for j, t in enumerate(v.terms, 1):
                mf = REG.to_format("matlab", t.type, _outward(t, lo, hi, move))
                if mf is None:
                    raise ExportError(f"matlab: term {v.name}.{t.name} ({t.type}) has no MATLAB membership function")
                lines.append(f"MF{j}='{written[f'{vpath}.{j - 1}']}':'{mf[0]}',[{' '.join(num(x) for x in mf[1])}]")
    lines += ["", "[Rules]"]
    n_in, n_out = len(spec.inputs), len(spec.outputs)
    for q, r in enumerate(rules, 1):
        refuse_hedges(NAME, q, r, " (MATLAB has no hedges; Octave's toolkit reads fractional indices as powers)")
        if not r.ante:
            raise ExportError(f"{NAME}: rule {q} has no clause (it always fires); MATLAB skips a rule of zeros")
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
_MF = re.compile(r"^MF(\d+)\s*=\s*'(.*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]\s*(.*)$")
_RULE = re.compile(r"^([^,]*),([^(]*)\(([^)]*)\)\s*:\s*(\S+)\s*$")
#: [System] key -> (FisSpec field, {value in the file: gfstool name}); one table per key so that new
#: operators are one entry each
_OPS: dict[str, tuple[str, str]] = {"AndMethod": ("and", "tnorm"), "OrMethod": ("or", "snorm"),
                                    "ImpMethod": ("implication", "tnorm"), "AggMethod": ("aggregation", "snorm"),
                                    "DefuzzMethod": ("defuzzification", "defuzz")}
#: [System] keys that recent MATLAB writes and that change nothing gfstool evaluates
_IGNORED_KEYS = {"Version", "DisableStructuralChecks"}
#: keys and values that mark a feature gfstool does not have: refused with the line and the feature
_TYPE2_KEYS = {"TypeReductionMethod": "type-2 type reduction"}
_UNSUPPORTED_TYPES = {"mamdanitype2": "a type-2 Mamdani FIS", "sugenotype2": "a type-2 Sugeno FIS",
                      "larsen": "a Larsen FIS"}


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
    if v > 100_000:
        raise ParseError(f"{source}:{line}: {key}={value.strip()} is too large (at most 100000)")
    return int(v)


#: fuzzylite's FisExporter adds a hedge to an MF index as a fraction, and its FisImporter reads it back as
#: these hedges (fuzzylite v6.0 src/imex/FisImporter.cpp ``translateProposition``; gfstool.fis.hedges has
#: fuzzylite's definitions). Octave's toolkit reads the same codes as powers mu^(10 f) (``.3``: mu^3, where
#: fuzzylite's extremely is 2 mu^2 / 1 - 2 (1 - mu)^2), private/get_mf_index_and_hedge.m.
_HEDGE_CODES = {0.3: ("extremely",), 0.2: ("very",), 0.05: ("somewhat",), 0.01: ("seldom",), 0.4: ("very", "very")}


def _index(text: str, source: str, line: int, what: str) -> tuple[int, tuple[str, ...]]:
    """(MF index, hedges written before the term, outer first; a negative index's NOT not included)."""
    v = parse_num(text, source, line, what)
    if not math.isfinite(v):
        raise ParseError(f"{source}:{line}: expected an integer for the {what}, got {text!r}")
    if v != int(v):
        frac = round(abs(v) - int(abs(v)), 6)
        if frac == 0.99 and int(v) == 0:
            return 0, ("any",)  # fuzzylite's 'x is any' (0 + .99): degree 1, the input's value unused
        hedges = _HEDGE_CODES.get(frac)
        if hedges is None:
            raise ParseError(f"{source}:{line}: {what} {text!r} has the fraction .{str(frac)[2:]}, which is no "
                             "hedge code; expected an MF index with .01 (seldom), .05 (somewhat), .2 (very), "
                             ".3 (extremely) or .4 (very very), fuzzylite's codes")
        return int(v), hedges
    return int(v), ()


def _scan(text: str, source: str, data: dict[str, Any]):
    """Lines -> ([System] keys, sections by name, rule lines). MF lines are kept in file order."""
    system: dict[str, tuple[str, int]] = {}
    sections: dict[str, dict[str, Any]] = {}
    rules: list[tuple[str, int]] = []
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
                sections[current] = {"line": n, "mfs": []}
            continue
        if current is None:
            raise ParseError(f"{source}:{n}: expected [System] before {s!r}")
        if current == "Rules":
            rules.append((s, n))
            continue
        mm = _MF.match(s)
        if mm and current != "System":
            if mm.group(5).strip():
                raise ParseError(f"{source}:{n}: {mm.group(5).strip()!r} after the MF parameters: a type-2 MF "
                                 "(lower MF scale and lag) is not supported")
            sections[current]["mfs"].append((int(mm.group(1)), mm.group(2), mm.group(3), mm.group(4), n))
            continue
        km = _KEY.match(s)
        if not km:
            raise ParseError(f"{source}:{n}: expected Key=value or MFi='label':'type',[params], got {s!r}")
        key, value = km.group(1), km.group(2)
        if current == "System":
            if key in _TYPE2_KEYS:
                raise ParseError(f"{source}:{n}: {key}=: {_TYPE2_KEYS[key]} (a type-2 FIS) is not supported")
            system[key] = (value, n)
        else:
            sections[current][key] = (value, n)
    if not system:
        raise ParseError(f"{source}:1: expected a [System] section")
    return system, sections, rules


def _system(system: dict, source: str, data: dict[str, Any], line_of: dict) -> tuple[int, int]:
    known = {"Name", "Type", "NumInputs", "NumOutputs", "NumRules", *_OPS, *_IGNORED_KEYS}
    for key, (value, n) in system.items():
        if key not in known:
            raise ParseError(f"{source}:{n}: unknown [System] key {key!r}; expected one of {sorted(known)}")
    for key in ("Name", "Type", "NumInputs", "NumOutputs"):
        if key not in system:
            raise ParseError(f"{source}: [System] lacks {key}=")
    data["name"] = _unquote(system["Name"], source, "Name")
    kind = _unquote(system["Type"], source, "Type").lower()
    if kind in _UNSUPPORTED_TYPES:
        raise ParseError(f"{source}:{system['Type'][1]}: Type='{kind}': {_UNSUPPORTED_TYPES[kind]} is not supported; "
                         "expected 'mamdani' or 'sugeno'")
    if kind not in ("mamdani", "sugeno", "tsukamoto", "hybrid"):
        raise ParseError(f"{source}:{system['Type'][1]}: expected Type='mamdani', 'sugeno', 'tsukamoto' or "
                         f"'hybrid', got {kind!r}")
    data["type"] = kind
    for key, (field, op) in _OPS.items():
        if key in system:
            v = _unquote(system[key], source, key).lower()
            if v == "":
                continue  # fuzzylite writes '' for an operator the system does not use
            name = REG.operator_from("octave", op, v)
            if name is None:
                known = sorted(set(REG.operator_names("octave", op).values()))
                raise ParseError(f"{source}:{system[key][1]}: {key} {v!r} is not supported; expected one of {known}")
            data[field] = name
            line_of[(field,)] = system[key][1]
    return _int(system["NumInputs"], source, "NumInputs"), _int(system["NumOutputs"], source, "NumOutputs")


def _mfs(sec: dict, name: str, n_mfs: int, source: str) -> list[tuple]:
    """The NumMFs MF lines of a section, taken in file order whatever their ``MFk`` numbers (as MATLAB's
    readfis does: it reads the next NumMFs lines); a FormatWarning when the numbers are not 1..NumMFs."""
    mfs = sec["mfs"]
    if len(mfs) < n_mfs:
        raise ParseError(f"{source}:{sec['NumMFs'][1]}: NumMFs={n_mfs} but [{name}] has {len(mfs)} MF lines")
    if len(mfs) > n_mfs:
        raise ParseError(f"{source}:{mfs[n_mfs][4]}: MF line {n_mfs + 1} of [{name}] is beyond NumMFs={n_mfs}")
    numbers = [m[0] for m in mfs]
    if numbers != list(range(1, n_mfs + 1)):
        warnings.warn(f"{source}:{mfs[0][4]}: [{name}] numbers its MF lines {numbers}; read in file order as "
                      f"MF1..MF{n_mfs} (as MATLAB's readfis does)", FormatWarning, stacklevel=3)
    return mfs


def _variables(sections: dict, kind_name: str, count: int, field: str, n_in: int, sugeno: bool, source: str,
               data: dict[str, Any], line_of: dict) -> list[dict[str, Any]]:
    variables = []
    shoulders = data.get("_shoulders", {})
    for i in range(1, count + 1):
        sec = sections.get(f"{kind_name}{i}")
        if sec is None:
            raise ParseError(f"{source}: Num{kind_name}s={count} but there is no [{kind_name}{i}] section")
        vpath = (field, i - 1)
        line_of[vpath] = sec["line"]
        for key in ("Name", "Range", "NumMFs"):
            if key not in sec:
                raise ParseError(f"{source}:{sec['line']}: [{kind_name}{i}] lacks {key}=")
        vname = _unquote(sec["Name"], source, "Name")
        rv, rn = sec["Range"]
        inner = rv.strip()[1:-1] if rv.strip()[:1] == "[" and rv.strip()[-1:] == "]" else None
        parts = inner.replace(",", " ").split() if inner is not None else []  # no regex: linear in the line
        if len(parts) != 2:
            raise ParseError(f"{source}:{rn}: expected Range=[lo hi], got {rv!r}")
        lo, hi = parse_num(parts[0], source, rn, "range"), parse_num(parts[1], source, rn, "range")
        line_of[vpath + ("range",)] = rn
        n_mfs = _int(sec["NumMFs"], source, "NumMFs")
        terms = []
        for j, (_, label, mtype, ptext, mn) in enumerate(_mfs(sec, f"{kind_name}{i}", n_mfs, source)):
            if mtype not in _MF_IN and mtype not in _FUZZYLITE_MF:
                raise ParseError(f"{source}:{mn}: MF type {mtype!r} is not supported; expected one of "
                                 f"{sorted(_MF_IN) + sorted(_FUZZYLITE_MF)}")
            line_of[vpath + ("terms", j)] = mn
            if mtype == "function":  # fuzzylite writes a Function term's formula between the brackets
                formula = re.sub(r"\bfabs\s*\(", "abs(", ptext.strip())  # fuzzylite's fabs is abs
                terms.append({"name": label, "type": "function", "params": [], "formula": formula})
                continue
            vals = [parse_num(x, source, mn, "an MF parameter") for x in ptext.replace(",", " ").split()]
            if mtype in _FUZZYLITE_MF:
                t, vals = REG.from_format("fll", _FUZZYLITE_MF[mtype], vals)
            else:  # MATLAB's order (linzmf [a b] is ramp(b, a))
                t, vals = REG.from_format("matlab", mtype, vals)
            k = n_in + 1 if t == "linear" else N_PARAMS.get(t, len(vals))
            if t == "constant" and len(vals) == n_in + 1 and n_in > 0 and not any(vals[:-1]):
                vals = vals[-1:]  # MATLAB may write a constant as [0 .. 0 c]
            if len(vals) < k or any(x != 0 for x in vals[k:]):
                raise ParseError(f"{source}:{mn}: {mtype} takes {k} parameters, got [{ptext.strip()}]")
            vals = vals[:k]
            sides = shoulders.get(f"@{field[0]}{i - 1}.{j}") or shoulders.get(f"{vname}.{label}", "")
            if sides and t in ("tri", "trap"):
                vals = _inward(t, vals, sides)
            line_of[vpath + ("terms", j)] = mn
            terms.append({"name": label, "type": t, "params": vals})
        var = {"name": vname, "range": [lo, hi], "terms": terms}
        if field == "outputs":
            var["default"] = 0.5 * (lo + hi)  # MATLAB's no-rule-fired value: mid-range
            if sugeno and lo == hi:
                var["range"] = [lo, hi]  # a Sugeno output's range is not used; MATLAB writes [0 0] too
        variables.append(var)
    return variables


def _rules(rules: list[tuple[str, int]], data: dict[str, Any], n_in: int, n_out: int, source: str,
           line_of: dict) -> list[dict[str, Any]]:
    flat = []
    for s, n in rules:
        m = _RULE.match(s)
        if not m:
            raise ParseError(f"{source}:{n}: expected a rule 'i1 .. iN, o1 .. oM (weight) : connective', got {s!r}")
        ante_t, cons_t = m.group(1).split(), m.group(2).split()
        if len(ante_t) != n_in or len(cons_t) != n_out:
            raise ParseError(f"{source}:{n}: expected {n_in} antecedent and {n_out} consequent indices, got "
                             f"{len(ante_t)} and {len(cons_t)}")
        ante = {}
        any_seen = False
        for i, tok in enumerate(ante_t):
            k, hedges = _index(tok, source, n, "antecedent index")
            if k == 0:
                any_seen |= hedges == ("any",)
                continue
            terms = data["inputs"][i]["terms"]
            if abs(k) > len(terms):
                raise ParseError(f"{source}:{n}: MF index {k} out of range for input {i + 1} (1..{len(terms)})")
            ante[data["inputs"][i]["name"]] = " ".join((("not",) if k < 0 else ()) + hedges
                                                       + (terms[abs(k) - 1]["name"],))
        cons = {}
        carried: tuple[str, ...] = ()
        for o, tok in enumerate(cons_t):
            k, hedges = _index(tok, source, n, "consequent index")
            if k == 0:
                continue
            terms = data["outputs"][o]["terms"]
            if k < 0 or k > len(terms):
                raise ParseError(f"{source}:{n}: consequent index {k} for output {o + 1}: expected 0..{len(terms)}"
                                 + (" (negated consequents are not supported)" if k < 0 else ""))
            carried = hedges + carried  # as fuzzylite reads the rule: a conclusion's hedged degree carries on
            cons[data["outputs"][o]["name"]] = " ".join(carried + (terms[k - 1]["name"],))
        weight = parse_num(m.group(3), source, n, "the rule weight")
        conn = m.group(4).strip()
        if conn not in ("1", "2"):
            raise ParseError(f"{source}:{n}: expected connective 1 (and) or 2 (or), got {conn!r}")
        if not ante and any_seen and conn == "1":
            ante = {data["inputs"][0]["name"]: "any"}  # fuzzylite's 'if x is any then ...': always fires
        if not cons or not ante:
            continue  # a rule that sets no output, or has no antecedent, has no effect (MATLAB skips both)
        line_of[("rules", len(flat))] = n
        flat.append({"if": ante, "then": cons, "connective": "or" if conn == "2" and len(ante) > 1 else "and",
                     "weight": weight})
    return flat


def from_string(text: str, source: str = "<string>") -> FisSpec:
    """Read a ``.fis`` file. Names are kept as written (``label``); errors name ``source:line``."""
    data: dict[str, Any] = {}
    line_of: dict[tuple, int] = {}
    system, sections, rules = _scan(text, source, data)
    n_in, n_out = _system(system, source, data, line_of)
    sugeno = data["type"] == "sugeno"
    data["inputs"] = _variables(sections, "Input", n_in, "inputs", n_in, sugeno, source, data, line_of)
    data["outputs"] = _variables(sections, "Output", n_out, "outputs", n_in, sugeno, source, data, line_of)
    if data["type"] == "hybrid":  # .fis has one DefuzzMethod: fuzzylite's Sugeno outputs take wtaver
        for v in data["outputs"]:
            if v["terms"] and all(t["type"] in REG.SUGENO_SHAPES or t["type"] in REG.FORMULA_SHAPES
                                  for t in v["terms"]):
                v["defuzzification"] = "wtaver"
    assign(data, source, data.pop("_overrides", {}))  # identifiers before rules refer to terms by index
    data["_assigned"] = True
    data["rules"] = _rules(rules, data, n_in, n_out, source, line_of)
    if "NumRules" in system and _int(system["NumRules"], source, "NumRules") != len(rules):
        raise ParseError(f"{source}:{system['NumRules'][1]}: NumRules={system['NumRules'][0].strip()} but "
                         f"[Rules] has {len(rules)} rule lines")
    return build_spec(data, source, line_of)


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "to_string", "from_string"]
