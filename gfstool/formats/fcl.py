"""IEC 61131-7 Fuzzy Control Language (``.fcl``) in two dialects (see docs/formats.md and formats-notes):

* ``dialect="iec"`` (default): upper-case keywords, ``(* *)`` comments, input ``RANGE`` after the VAR
  declaration (jFuzzyLogic's place), ``RANGE`` last in DEFUZZIFY, ``ACCU`` in the RULEBLOCK, conclusions
  joined with ``,``, every statement ended by ``;``.
* ``dialect="fuzzylite"``: what fuzzylite 6 / pyfuzzylite read: ``//`` comments, ``RANGE`` first in
  FUZZIFY/DEFUZZIFY, ``ACCU`` in DEFUZZIFY, rules in fuzzylite's own lower-case grammar
  (``if e is N and de is Z then u is N and g is H``).

Membership functions are written in the points form: ``tri``/``trap`` as 3/4 points, a vertical edge at a
range end as a held end point (``trap [lo lo c d]`` -> ``(lo, 1) (c, 1) (d, 0)``: FCL readers hold the end
values beyond the listed points). Sugeno constants are singletons (``TERM z := 0.5;``, METHOD COGS).
Terms without a points form (gauss, gbell, sigmoid, linear, a vertical edge inside the range) are refused.
``from_string`` reads both dialects (keywords case-insensitive; also the class forms ``TRIAN``, ``TRAPE``,
``GAUSS``, ``GBELL``, ``SIGM`` and fuzzylite's ``Triangle``, ``Trapezoid``, ``Gaussian``, ``Bell``,
``Sigmoid``). Settings without an FCL keyword (resolution, exact_centroid, clip_inputs) travel in a
``gfstool:`` comment.

This module writes FCL and reads its blocks; the grammar of a term, a rule and a choice is
``gfstool.formats._fcl_read``, the token reader ``gfstool.formats._fcl_tokens``.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

from gfstool.errors import ExportError, ParseError
from gfstool.fis import registry as REG
from gfstool.formats._common import build_spec, export_rules, meta_items, num, refuse_hedges, split_repeated
from gfstool.formats._fcl_read import (  # noqa: F401 (the reader's names, re-exported)
    _ACCU_IN, _CLASSES, _FLL_CLASS, _HEDGES, _METHOD_IN, _S_IN, _STOP, _T_IN, _choice, _from_points,
    _output_kinds, _rule, _term, _value)
from gfstool.formats._fcl_tokens import _COMMENT, _OPENER, _TOKEN, _Tokens, _comment_spans  # noqa: F401
from gfstool.formats.fll import _conclusion_groups
from gfstool.formats.names import export_names, is_ident
from gfstool.spec.fis import FisSpec

NAME = "fcl"
SUFFIXES = (".fcl",)
IMPORTABLE = True
DESCRIPTION = "IEC 61131-7 Fuzzy Control Language (dialect iec | fuzzylite)"
DIALECTS = ("iec", "fuzzylite")

# operator names from the one registry (gfstool.fis.registry)
_AND = REG.operator_names("fcl", "tnorm")
_OR = REG.operator_names("fcl", "snorm")
_ACCU = {"iec": {"max": "MAX"}, "fuzzylite": {"max": "MAX", "probor": "ASUM", "sum": "UnboundedSum"}}
_METHOD = {"iec": {"centroid": "COG", "bisector": "COA", "som": "LM", "lom": "RM"},
           "fuzzylite": {"centroid": "COG", "bisector": "COA", "som": "LM", "lom": "RM", "mom": "MM"}}



#: words of the FCL grammar (and the MF class names), compared case-insensitively: never written as a name
_KEYWORDS = {"FUNCTION_BLOCK", "END_FUNCTION_BLOCK", "VAR_INPUT", "VAR_OUTPUT", "END_VAR", "FUZZIFY",
             "END_FUZZIFY", "DEFUZZIFY", "END_DEFUZZIFY", "RULEBLOCK", "END_RULEBLOCK", "OPTION", "END_OPTION",
             "TERM", "RANGE", "METHOD", "DEFAULT", "ACCU", "ACT", "AND", "OR", "NOT", "IS", "IF", "THEN", "WITH",
             "RULE", "REAL", "NC", "VERY", "SOMEWHAT", "EXTREMELY", "SELDOM", "ANY"}


def writable(name: str, path: str = "") -> bool:
    """FCL names are identifiers that are no FCL keyword nor MF class name."""
    return is_ident(name) and name.upper() not in _KEYWORDS and name.upper() not in _CLASSES

def _points(var, t, is_input: bool, clip: bool) -> str:
    lo, hi = var.range
    where = f"{var.name}.{t.name}"
    if t.type == "constant":
        return num(t.params[0])
    if t.type not in ("tri", "trap"):
        raise ExportError(f"fcl: term {where} ({t.type}) has no FCL points form; only tri, trap and (Sugeno) "
                          "constant terms can be written")
    a, b, c, d = (t.params[0], t.params[1], t.params[1], t.params[2]) if t.type == "tri" else t.params
    pts = []
    if a == b:
        if a > lo or (is_input and not clip):
            raise ExportError(f"fcl: term {where} has a vertical edge at {num(a)} inside the range (or inputs are "
                              "not clipped): a points list holds its end values, so it cannot be written")
    else:
        pts.append((a, 0))
    pts.append((b, 1))
    if t.type == "trap":
        pts.append((c, 1))
    if c == d:
        if d < hi or (is_input and not clip):
            raise ExportError(f"fcl: term {where} has a vertical edge at {num(d)} inside the range (or inputs are "
                              "not clipped): a points list holds its end values, so it cannot be written")
    else:
        pts.append((d, 0))
    return " ".join(f"({num(x)}, {m})" for x, m in pts)


def to_string(spec: FisSpec, dialect: str = "iec") -> str:
    """The spec as FCL in ``dialect`` (``iec`` or ``fuzzylite``). Raises ExportError naming what the dialect
    cannot express."""
    if dialect not in DIALECTS:
        raise ExportError(f"fcl: unknown dialect {dialect!r}; expected one of {DIALECTS}")
    iec = dialect == "iec"
    sugeno = spec.type == "sugeno"
    if spec.type in ("hybrid", "tsukamoto"):
        raise ExportError(f"fcl: a {spec.type} FIS is not written (the FCL writer gives every output one METHOD; "
                          "the reader takes fuzzylite's per-output METHOD); export it as fll")
    rules = export_rules(spec, NAME)
    for v in spec.outputs:
        for t in v.terms:
            if t.type == "linear":
                raise ExportError(f"fcl: term {v.name}.{t.name} is a Sugeno linear consequent; FCL has singletons only")
    if sugeno:
        method = {"wtaver": "COGS", "wtsum": "COGSS"}[spec.defuzzification]
        if iec and spec.defuzzification == "wtsum":
            raise ExportError("fcl: defuzzification wtsum has no IEC METHOD (COGSS is a fuzzylite extension)")
        if iec:
            hits = Counter((o, k) for r in rules for o, k in r.cons)
            shared = [f"{spec.outputs[o].name}.{spec.outputs[o].terms[k].name}" for (o, k), c in hits.items() if c > 1]
            if shared:
                raise ExportError(f"fcl: singleton(s) {', '.join(shared)} are the conclusion of several rules; IEC "
                                  "accumulates them (MAX/BSUM/NSUM) before COGS, gfstool sums rule by rule")
    else:
        if spec.defuzzification not in _METHOD[dialect]:
            raise ExportError(f"fcl: defuzzification {spec.defuzzification!r} has no {dialect} FCL METHOD")
        method = _METHOD[dialect][spec.defuzzification]
        if spec.aggregation not in _ACCU[dialect]:
            raise ExportError(f"fcl: aggregation {spec.aggregation!r} has no {dialect} FCL ACCU "
                              f"(available: {', '.join(_ACCU[dialect])})")
    carried = {"and", "or", "defuzzification"} | (set() if sugeno else {"implication", "aggregation"})
    meta = meta_items(spec, carried, defaults_carried=True)
    comment = (lambda s: f"(* {s} *)") if iec else (lambda s: f"// {s}")
    w, name_items = export_names(spec, writable)
    meta += name_items
    lines = [comment("gfstool: " + " ".join(meta))] if meta else []
    lines += [f"FUNCTION_BLOCK {w['']}", "", "VAR_INPUT"]
    for k, v in enumerate(spec.inputs):
        rng = f" RANGE := ({num(v.range[0])} .. {num(v.range[1])});" if iec else ""
        lines.append(f"    {w[f'i{k}']} : REAL;{rng}")
    lines += ["END_VAR", "", "VAR_OUTPUT"] + [f"    {w[f'o{k}']} : REAL;" for k in range(len(spec.outputs))]
    lines += ["END_VAR", ""]
    for k, v in enumerate(spec.inputs):
        lines.append(f"FUZZIFY {w[f'i{k}']}")
        if not iec:
            lines.append(f"    RANGE := ({num(v.range[0])} .. {num(v.range[1])});")
        lines += [f"    TERM {w[f'i{k}.{j}']} := {_points(v, t, True, spec.clip_inputs)};" for j, t in enumerate(v.terms)]
        lines += ["END_FUZZIFY", ""]
    for k, v in enumerate(spec.outputs):
        lines.append(f"DEFUZZIFY {w[f'o{k}']}")
        rng = f"    RANGE := ({num(v.range[0])} .. {num(v.range[1])});"
        if not iec:
            lines.append(rng)
        lines += [f"    TERM {w[f'o{k}.{j}']} := {_points(v, t, False, True)};" for j, t in enumerate(v.terms)]
        lines.append(f"    METHOD : {method};")
        if not iec and not sugeno:
            lines.append(f"    ACCU : {_ACCU[dialect][spec.aggregation]};")
        lines.append(f"    DEFAULT := {num(v.default_value)};")
        if iec:
            lines.append(rng)
        lines += ["END_DEFUZZIFY", ""]
    lines += ["RULEBLOCK rules", f"    AND : {_AND[spec.and_]};", f"    OR : {_OR[spec.or_]};"]
    if not sugeno:
        lines.append(f"    ACT : {_AND[spec.implication]};")
    if iec:
        lines.append(f"    ACCU : {'MAX' if sugeno else _ACCU[dialect][spec.aggregation]};")
    kw = (lambda w: w.upper()) if iec else (lambda w: w)
    n = 0
    for q, r in enumerate(rules, 1):
        if iec:
            refuse_hedges("fcl", q, r, " in the iec dialect (use --dialect fuzzylite)")

        def value(h: tuple[str, ...], term: str) -> str:
            return " ".join([kw(x) for x in h] + ([] if h[-1:] == ("any",) else [term]))

        ante = f" {kw(r.connective)} ".join(
            f"{w[f'i{i}']} {kw('is')} {value(r.ante_hedges(a), w[f'i{i}.{j}'])}" for a, (i, j, neg) in enumerate(r.ante))
        if not r.ante:  # a rule without clauses always fires: fuzzylite's 'x is any'
            if iec:
                raise ExportError(f"fcl: rule {q} has no clause (it always fires), which IEC FCL cannot write; "
                                  "use --dialect fuzzylite")
            ante = f"{w['i0']} is any"
        for group in _conclusion_groups(r):  # fuzzylite carries a conclusion's hedges on (fll._conclusion_groups)
            cons = (", " if iec else " and ").join(
                f"{w[f'o{o}']} {kw('is')} {value(h, w[f'o{o}.{k}'])}" for o, k, h in group)
            weight = f" {kw('with')} {num(r.weight)}" if r.weight != 1.0 else ""
            n += 1
            lines.append(f"    RULE {n} : {kw('if')} {ante} {kw('then')} {cons}{weight};")
    lines += ["END_RULEBLOCK", "", "END_FUNCTION_BLOCK"]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------- reading
def from_string(text: str, source: str = "<string>") -> FisSpec:
    """Read FCL in either dialect. Errors name ``source:line``."""
    data: dict[str, Any] = {}
    meta: dict[str, Any] = {}  # gfstool comment: settings FCL does not carry; applied last
    tk = _Tokens(text, source, meta)
    line_of: dict[tuple, int] = {}
    tk.kw("FUNCTION_BLOCK")
    data["name"] = tk.ident("the function block name") if tk.peek()[0] == "id" and not tk.is_kw("VAR_INPUT") else "fis"
    decl: dict[str, dict[str, dict[str, Any]]] = {"inputs": {}, "outputs": {}}
    rules: list[dict[str, Any]] = []
    while not tk.is_kw("END_FUNCTION_BLOCK"):
        if tk.is_kw("VAR_INPUT") or tk.is_kw("VAR_OUTPUT"):
            field = "inputs" if tk.next()[1].upper() == "VAR_INPUT" else "outputs"
            while not tk.is_kw("END_VAR"):
                line = tk.line()
                name = tk.ident("a variable declaration 'name : REAL;'")
                tk.sym(":")
                tk.ident("a data type")
                tk.opt_sym(";")
                decl[field][name] = {"name": name, "terms": [], "_line": line}
                if tk.is_kw("RANGE"):
                    decl[field][name]["range"] = tk.range()
            tk.next()
        elif tk.is_kw("FUZZIFY") or tk.is_kw("DEFUZZIFY"):
            field = "inputs" if tk.next()[1].upper() == "FUZZIFY" else "outputs"
            end = "END_FUZZIFY" if field == "inputs" else "END_DEFUZZIFY"
            line = tk.line()
            name = tk.ident("a variable name")
            if name not in decl[field]:
                raise ParseError(f"{source}:{line}: {name!r} is not declared in VAR_{field[:-1].upper()}PUT")
            var = decl[field][name]
            while not tk.is_kw(end):
                if tk.is_kw("TERM"):
                    var["terms"].append(_term(tk, name))
                elif tk.is_kw("RANGE"):
                    var["range"] = tk.range()
                elif field == "outputs" and tk.is_kw("METHOD"):
                    tk.next()
                    _choice(tk, _METHOD_IN, "METHOD", var, "_defuzzification", line_of)
                elif field == "outputs" and tk.is_kw("ACCU"):
                    tk.next()
                    _choice(tk, _ACCU_IN, "ACCU", var, "_aggregation", line_of)
                elif field == "outputs" and tk.is_kw("DEFAULT"):
                    tk.next()
                    tk.sym(":=")
                    if tk.is_kw("NC") or tk.is_kw("NAN"):
                        tk.next()
                        if tk.opt_sym("|"):  # fuzzylite writes 'nan | NC' (no default, not locked)
                            tk.kw("NC")
                    else:
                        var["default"] = tk.number("the DEFAULT value")
                    tk.opt_sym(";")
                else:
                    raise tk.fail(f"TERM, RANGE{', METHOD, ACCU, DEFAULT' if field == 'outputs' else ''} or {end}")
            tk.next()
        elif tk.is_kw("RULEBLOCK"):
            tk.next()
            if tk.peek()[0] == "id" and tk.peek()[1].upper() not in _STOP:
                tk.next()
            while not tk.is_kw("END_RULEBLOCK"):
                if tk.is_kw("AND"):
                    tk.next()
                    _choice(tk, _T_IN, "AND", data, "and", line_of)
                elif tk.is_kw("OR"):
                    tk.next()
                    _choice(tk, _S_IN, "OR", data, "or", line_of)
                elif tk.is_kw("ACT"):
                    tk.next()
                    _choice(tk, _T_IN, "ACT", data, "implication", line_of)
                elif tk.is_kw("ACCU"):
                    tk.next()
                    _choice(tk, _ACCU_IN, "ACCU", data, "aggregation", line_of)
                elif tk.is_kw("RULE"):
                    rules.append(_rule(tk, decl["inputs"], decl["outputs"]))
                else:
                    raise tk.fail("AND, OR, ACT, ACCU, RULE or END_RULEBLOCK")
            tk.next()
        else:
            raise tk.fail("VAR_INPUT, VAR_OUTPUT, FUZZIFY, DEFUZZIFY, RULEBLOCK or END_FUNCTION_BLOCK")
    _output_kinds(list(decl["outputs"].values()), data, line_of)
    for field in ("inputs", "outputs"):
        out = []
        for i, v in enumerate(decl[field].values()):
            line_of[(field, i)] = v.pop("_line")
            for j, t in enumerate(v["terms"]):
                line_of[(field, i, "terms", j)] = t.pop("_line")
            if "range" not in v:
                xs = [x for t in v["terms"] for x in t["params"] if t["type"] in ("tri", "trap", "constant")]
                if not xs:
                    raise ParseError(f"{source}:{line_of[(field, i)]}: variable {v['name']!r} has no RANGE and no "
                                     "points to infer it from")
                v["range"] = [min(xs), max(xs)]
            out.append(v)
        data[field] = out
    data.update(meta)
    data["rules"] = split_repeated(rules, data, source, line_of)
    return build_spec(data, source, line_of)


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "DIALECTS", "to_string", "from_string"]
