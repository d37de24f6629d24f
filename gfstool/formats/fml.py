"""IEEE 1855-2016 Fuzzy Markup Language (FML, XML) in the form of JFML's reference files.

Mamdani: ``<fuzzyVariable>`` with ``<fuzzyTerm>`` shapes ``triangularShape`` (tri), ``trapezoidalShape``
(trap), ``gaussianShape param1=mean param2=sigma`` (gauss); outputs carry ``accumulation``, ``defuzzifier``
and ``defaultValue``; a ``<mamdaniRuleBase activationMethod andMethod orMethod>`` with ``<rule connector
weight>``; NOT is the clause modifier ``not``. Sugeno: ``<tskVariable combination="WA">`` with ``<tskTerm
order="0|1">`` whose ``<tskValue>`` list is ``c`` (order 0) or ``c a1 .. an`` (order 1, constant first, as
in JFML's TipperTSK), and a ``<tskRuleBase>``. FML has no generalized bell or sigmoid shape in JFML's set,
so those terms are refused. Settings FML has no attribute for (resolution, exact_centroid, clip_inputs;
Sugeno's implication/aggregation) travel in a ``<!-- gfstool: ... -->`` comment.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import Any

from gfstool.errors import ExportError, ParseError
from gfstool.fis import registry as REG
from gfstool.formats._common import build_spec, export_rules, meta_items, meta_parse, num, refuse_hedges
from gfstool.formats.names import export_names
from gfstool.spec.fis import FisSpec

NAME = "fml"
SUFFIXES = (".fml", ".xml")
IMPORTABLE = True
DESCRIPTION = "IEEE 1855 Fuzzy Markup Language (XML)"
NS = "http://www.ieee1855.org"

# operator names from the one registry (gfstool.fis.registry); WA is FML's Sugeno combination, not a
# Mamdani defuzzifier
_T = REG.operator_names("fml", "tnorm")
_S = REG.operator_names("fml", "snorm")
_DEF = {k: v for k, v in REG.operator_names("fml", "defuzz").items() if k not in ("wtaver", "wtsum")}
_T_IN = {v: k for k, v in _T.items()}
_S_IN = {v: k for k, v in _S.items()}
_DEF_IN = {v: k for k, v in _DEF.items()}


def writable(name: str, path: str = "") -> bool:
    """An FML name is any printable text without outer spaces (XML escapes the rest; readers strip)."""
    return bool(name) and name == name.strip() and name.isprintable()


def _shape(v, t) -> str:
    p = [num(x) for x in t.params]
    if t.type == "tri":
        return f'<triangularShape param1="{p[0]}" param2="{p[1]}" param3="{p[2]}"/>'
    if t.type == "trap":
        return f'<trapezoidalShape param1="{p[0]}" param2="{p[1]}" param3="{p[2]}" param4="{p[3]}"/>'
    if t.type == "gauss":
        return f'<gaussianShape param1="{p[1]}" param2="{p[0]}"/>'
    raise ExportError(f"fml: term {v.name}.{t.name} ({t.type}) has no IEEE 1855 shape; FML writes tri, trap, gauss")


def to_string(spec: FisSpec) -> str:
    """The spec as FML. Raises ExportError for gbell/sigmoid terms, Mamdani wtaver and Sugeno wtsum."""
    sugeno = spec.type == "sugeno"
    if not sugeno and spec.defuzzification not in _DEF:
        raise ExportError(f"fml: Mamdani defuzzification {spec.defuzzification!r} has no FML defuzzifier")
    if sugeno and spec.defuzzification != "wtaver":
        raise ExportError("fml: Sugeno defuzzification 'wtsum' has no FML combination (only WA)")
    carried = {"and", "or", "defuzzification"} | (set() if sugeno else {"implication", "aggregation"})
    meta = meta_items(spec, carried, defaults_carried=True)
    written, name_items = export_names(spec, writable)
    meta += name_items
    # imported here: xml.sax.saxutils pulls in urllib.request, http.client and ssl (~28 ms), which every
    # process that imports the formats registry (a tune writing best.fis) would pay without writing FML
    from xml.sax.saxutils import escape, quoteattr

    w = {k: quoteattr(v) for k, v in written.items()}  # attribute values, quotes included
    x = {k: escape(v) for k, v in written.items()}  # element text
    out = ['<?xml version="1.0" encoding="UTF-8"?>']
    if meta:
        out.append(f"<!-- gfstool: {' '.join(meta)} -->")
    out += [f'<fuzzySystem xmlns="{NS}" name={w[""]}>', "  <knowledgeBase>"]
    for k, v in enumerate(spec.inputs):
        out.append(f'    <fuzzyVariable name={w[f"i{k}"]} domainleft="{num(v.range[0])}" '
                   f'domainright="{num(v.range[1])}" type="input">')
        for j, t in enumerate(v.terms):
            out += [f'      <fuzzyTerm name={w[f"i{k}.{j}"]} complement="false">', f"        {_shape(v, t)}",
                    "      </fuzzyTerm>"]
        out.append("    </fuzzyVariable>")
    for k, v in enumerate(spec.outputs):
        if sugeno:
            out.append(f'    <tskVariable name={w[f"o{k}"]} domainleft="{num(v.range[0])}" domainright="{num(v.range[1])}" '
                       f'type="output" combination="WA" defaultValue="{num(v.default_value)}">')
            for j, t in enumerate(v.terms):
                if t.type not in ("constant", "linear"):
                    raise ExportError(f"fml: term {v.name}.{t.name} ({t.type}) has no FML tskTerm; only constant "
                                      "and linear Sugeno terms can be written")
                vals = [t.params[0]] if t.type == "constant" else [t.params[-1]] + list(t.params[:-1])
                order = 0 if t.type == "constant" else 1
                out.append(f'      <tskTerm name={w[f"o{k}.{j}"]} order="{order}">')
                out += [f"        <tskValue>{num(x)}</tskValue>" for x in vals]
                out.append("      </tskTerm>")
            out.append("    </tskVariable>")
        else:
            out.append(f'    <fuzzyVariable name={w[f"o{k}"]} domainleft="{num(v.range[0])}" '
                       f'domainright="{num(v.range[1])}" type="output" accumulation="{_S[spec.aggregation]}" '
                       f'defuzzifier="{_DEF[spec.defuzzification]}" defaultValue="{num(v.default_value)}">')
            for j, t in enumerate(v.terms):
                out += [f'      <fuzzyTerm name={w[f"o{k}.{j}"]} complement="false">', f"        {_shape(v, t)}",
                        "      </fuzzyTerm>"]
            out.append("    </fuzzyVariable>")
    out.append("  </knowledgeBase>")
    base, rule, cons, then, clause = (("tskRuleBase", "tskRule", "tskConsequent", "tskThen", "tskClause") if sugeno
                                      else ("mamdaniRuleBase", "rule", "consequent", "then", "clause"))
    out.append(f'  <{base} name="rules" activationMethod="{_T[spec.implication]}" andMethod="{_T[spec.and_]}" '
               f'orMethod="{_S[spec.or_]}">')
    for n, r in enumerate(export_rules(spec, NAME), 1):
        refuse_hedges(NAME, n, r, " (IEEE 1855 modifiers other than not are not fuzzylite's hedges)")
        if not r.ante:
            raise ExportError(f"{NAME}: rule {n} has no clause (it always fires); an FML antecedent needs one")
        out += [f'    <{rule} name="rule{n}" connector="{r.connective}" weight="{num(r.weight)}">', "      <antecedent>"]
        for i, j, neg in r.ante:
            mod = ' modifier="not"' if neg else ""
            out += [f"        <clause{mod}>", f"          <variable>{x[f'i{i}']}</variable>",
                    f"          <term>{x[f'i{i}.{j}']}</term>", "        </clause>"]
        out += ["      </antecedent>", f"      <{cons}>", f"        <{then}>"]
        for o, k in r.cons:
            out += [f"          <{clause}>", f"            <variable>{x[f'o{o}']}</variable>",
                    f"            <term>{x[f'o{o}.{k}']}</term>", f"          </{clause}>"]
        out += [f"        </{then}>", f"      </{cons}>", f"    </{rule}>"]
    out += [f"  </{base}>", "</fuzzySystem>"]
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------------------------- reading
def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _parse_xml(text: str, source: str) -> tuple[ET.Element, dict[int, int]]:
    """Parse XML keeping each element's line number (element id -> line)."""
    lines: dict[int, int] = {}
    parser = ET.XMLPullParser(events=("start",))
    root = None
    try:
        for n, line in enumerate(text.splitlines(keepends=True), 1):
            parser.feed(line)
            for _, elem in parser.read_events():
                lines[id(elem)] = n
                root = elem if root is None else root
        parser.close()
    except ET.ParseError as exc:
        raise ParseError(f"{source}:{exc.position[0]}: XML syntax error: {exc}") from None
    if root is None:
        raise ParseError(f"{source}:1: expected an XML document with a <fuzzySystem> root")
    return root, lines


def _num(elem: ET.Element, attr: str, source: str, line: int) -> float:
    v = elem.get(attr)
    if v is None:
        raise ParseError(f"{source}:{line}: <{_local(elem.tag)}> lacks the attribute {attr}=")
    try:
        return float(v)
    except ValueError:
        raise ParseError(f"{source}:{line}: expected a number for {attr}, got {v!r}") from None


def _comment_meta(text: str, source: str, data: dict[str, Any]) -> None:
    """The ``<!-- gfstool: ... -->`` comments' settings into ``data`` (``_common.meta_parse``)."""
    pos, last, line = 0, 0, 1  # comments by str.find: the regex <!--(.*?)--> was quadratic on unclosed ones
    while (start := text.find("<!--", pos)) >= 0 and (end := text.find("-->", start + 4)) >= 0:
        line += text.count("\n", last, start)
        last = start
        meta_parse(text[start + 4:end], source, line, data)
        pos = end + 3


def _tsk_terms(var: ET.Element, v: dict[str, Any], where: tuple, source: str, ln, line_of: dict) -> None:
    """A ``<tskVariable>``'s ``<tskTerm>``s (order 0: a constant; order 1: ``c a1 .. an``) into ``v["terms"]``;
    ``where`` is the variable's ``(field, index)``."""
    if var.get("combination", "WA") != "WA":
        raise ParseError(f"{source}:{ln(var)}: combination {var.get('combination')!r} is not supported; expected WA")
    for t in var:
        vals = []
        for x in t:
            if _local(x.tag) == "tskValue":
                try:
                    vals.append(float((x.text or "").strip()))
                except ValueError:  # found by fuzzing: '- - -' as a value was a traceback
                    raise ParseError(f"{source}:{ln(x)}: expected a number in <tskValue>, got "
                                     f"{(x.text or '').strip()[:40]!r}") from None
        order = t.get("order", "0")
        if order == "0" and len(vals) == 1:
            term = {"name": t.get("name"), "type": "constant", "params": vals}
        elif order == "1":
            term = {"name": t.get("name"), "type": "linear", "params": vals[1:] + vals[:1]}
        else:
            raise ParseError(f"{source}:{ln(t)}: tskTerm order {order!r} with {len(vals)} values is not supported")
        line_of[where + ("terms", len(v["terms"]))] = ln(t)
        v["terms"].append(term)


def _output_methods(var: ET.Element, data: dict[str, Any], source: str, ln) -> None:
    """A Mamdani output's ``accumulation`` and ``defuzzifier`` into ``data`` (FIS-wide in gfstool)."""
    for attr, table, key in (("accumulation", _S_IN, "aggregation"), ("defuzzifier", _DEF_IN, "defuzzification")):
        val = var.get(attr)
        if val is not None:
            if val.upper() not in table:
                raise ParseError(f"{source}:{ln(var)}: {attr} {val!r} is not supported; expected one of {sorted(table)}")
            if key in data and data[key] != table[val.upper()]:
                raise ParseError(f"{source}:{ln(var)}: outputs with different {attr} are not supported")
            data[key] = table[val.upper()]


def _fuzzy_terms(var: ET.Element, v: dict[str, Any], where: tuple, source: str, ln, line_of: dict) -> None:
    """A ``<fuzzyVariable>``'s ``<fuzzyTerm>``s (one shape element each) into ``v["terms"]``."""
    for t in var:
        if _local(t.tag) != "fuzzyTerm":
            raise ParseError(f"{source}:{ln(t)}: expected <fuzzyTerm>, got <{_local(t.tag)}>")
        if t.get("complement", "false") != "false":
            raise ParseError(f"{source}:{ln(t)}: complemented terms are not supported")
        shapes = list(t)
        if len(shapes) != 1:
            raise ParseError(f"{source}:{ln(t)}: a fuzzyTerm needs exactly one shape element")
        s = shapes[0]
        st = _local(s.tag)
        P = lambda k: _num(s, f"param{k}", source, ln(s))  # noqa: E731
        if st == "triangularShape":
            term = {"type": "tri", "params": [P(1), P(2), P(3)]}
        elif st == "trapezoidalShape":
            term = {"type": "trap", "params": [P(1), P(2), P(3), P(4)]}
        elif st == "gaussianShape":
            term = {"type": "gauss", "params": [P(2), P(1)]}
        elif st == "rightLinearShape":
            term = {"type": "trap", "params": [P(1), P(2), v["range"][1], v["range"][1]]}
        elif st == "leftLinearShape":
            term = {"type": "trap", "params": [v["range"][0], v["range"][0], P(1), P(2)]}
        else:
            raise ParseError(f"{source}:{ln(s)}: shape <{st}> is not supported; expected triangularShape, "
                             "trapezoidalShape, gaussianShape, leftLinearShape or rightLinearShape")
        term["name"] = t.get("name")
        line_of[where + ("terms", len(v["terms"]))] = ln(t)
        v["terms"].append(term)


def _variables(kb: ET.Element, data: dict[str, Any], source: str, ln, line_of: dict) -> bool:
    """The knowledge base's variables into ``data["inputs"]`` / ``data["outputs"]``; True when one is a
    ``<tskVariable>`` (a Sugeno FIS)."""
    data["inputs"], data["outputs"] = [], []
    sugeno = False
    for var in kb:
        tag = _local(var.tag)
        if tag not in ("fuzzyVariable", "tskVariable"):
            raise ParseError(f"{source}:{ln(var)}: <{tag}> is not supported; expected fuzzyVariable or tskVariable")
        kind = var.get("type", "input")
        field = "inputs" if kind == "input" else "outputs"
        v: dict[str, Any] = {"name": var.get("name"), "terms": [],
                             "range": [_num(var, "domainleft", source, ln(var)), _num(var, "domainright", source, ln(var))]}
        if field == "outputs" and var.get("defaultValue") is not None:
            v["default"] = _num(var, "defaultValue", source, ln(var))
        where = (field, len(data[field]))
        line_of[where] = ln(var)
        if tag == "tskVariable":
            sugeno = True
            _tsk_terms(var, v, where, source, ln, line_of)
        else:
            if field == "outputs":
                _output_methods(var, data, source, ln)
            _fuzzy_terms(var, v, where, source, ln, line_of)
        data[field].append(v)
    return sugeno


def _rule_base(root: ET.Element, data: dict[str, Any], sugeno: bool, source: str, ln) -> ET.Element:
    """The one ``<mamdaniRuleBase>`` / ``<tskRuleBase>``, its operators into ``data``."""
    bases = [e for e in root if _local(e.tag) in ("mamdaniRuleBase", "tskRuleBase")]
    if len(bases) != 1:
        raise ParseError(f"{source}:{ln(root)}: expected one <mamdaniRuleBase> or <tskRuleBase>, found {len(bases)}")
    base = bases[0]
    for attr, table, key in (("andMethod", _T_IN, "and"), ("orMethod", _S_IN, "or"), ("activationMethod", _T_IN, "implication")):
        val = base.get(attr)
        if val is not None and not (sugeno and key == "implication"):
            if val.upper() not in table:
                raise ParseError(f"{source}:{ln(base)}: {attr} {val!r} is not supported; expected one of {sorted(table)}")
            data[key] = table[val.upper()]
    return base


def _rules(base: ET.Element, data: dict[str, Any], source: str, ln, line_of: dict) -> None:
    """The rule base's rules into ``data["rules"]`` (clauses on inputs are the antecedent, the rest consequents)."""
    in_names = {v["name"] for v in data["inputs"]}
    data["rules"] = []
    for r in base:
        conn = r.get("connector", "and").lower()
        if conn not in ("and", "or"):
            raise ParseError(f"{source}:{ln(r)}: connector {conn!r}: expected and or or")
        ante, cons = {}, {}
        for part in r.iter():
            if _local(part.tag) not in ("clause", "tskClause"):
                continue
            var_e = [x for x in part if _local(x.tag) == "variable"]
            term_e = [x for x in part if _local(x.tag) == "term"]
            if len(var_e) != 1 or len(term_e) != 1:
                raise ParseError(f"{source}:{ln(part)}: a clause needs one <variable> and one <term>")
            var, term = (var_e[0].text or "").strip(), (term_e[0].text or "").strip()
            mod = part.get("modifier")
            if var in in_names:
                if mod not in (None, "not"):
                    raise ParseError(f"{source}:{ln(part)}: modifier {mod!r} is not supported (only not)")
                ante[var] = ("not " if mod == "not" else "") + term
            else:
                if mod is not None:
                    raise ParseError(f"{source}:{ln(part)}: modifiers in consequents are not supported")
                cons[var] = term
        line_of[("rules", len(data["rules"]))] = ln(r)
        data["rules"].append({"if": ante, "then": cons, "connective": conn if len(ante) > 1 else "and",
                              "weight": _num(r, "weight", source, ln(r)) if r.get("weight") else 1.0})


def from_string(text: str, source: str = "<string>") -> FisSpec:
    """Read FML (JFML layout, namespace optional). Errors name ``source:line``."""
    data: dict[str, Any] = {}
    _comment_meta(text, source, data)
    root, lines = _parse_xml(text, source)
    ln = lambda e: lines.get(id(e), 1)  # noqa: E731
    if _local(root.tag) != "fuzzySystem":
        raise ParseError(f"{source}:{ln(root)}: expected root element <fuzzySystem>, got <{_local(root.tag)}>")
    data["name"] = root.get("name") or "fis"
    kb = [e for e in root if _local(e.tag) == "knowledgeBase"]
    if len(kb) != 1:
        raise ParseError(f"{source}:{ln(root)}: expected one <knowledgeBase>")
    line_of: dict[tuple, int] = {}
    sugeno = _variables(kb[0], data, source, ln, line_of)
    data["type"] = "sugeno" if sugeno else "mamdani"
    if sugeno:
        data["defuzzification"] = "wtaver"
    base = _rule_base(root, data, sugeno, source, ln)
    _rules(base, data, source, ln, line_of)
    return build_spec(data, source, line_of)


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "to_string", "from_string"]
