"""fuzzylite's FuzzyLite Language (``.fll``), read by fuzzylite 6 and pyfuzzylite 8.

Mapping: ``clip_inputs`` -> ``lock-range`` of every input; output ``default`` -> ``default``; ``resolution``
-> ``Centroid <resolution>`` (and the other integral defuzzifiers); operators -> ``conjunction``,
``disjunction``, ``implication``, ``aggregation`` (``sum`` is fuzzylite's ``UnboundedSum``, ``probor`` its
``AlgebraicSum``). Sugeno outputs use ``Constant``/``Linear`` terms with ``WeightedAverage``/``WeightedSum``
``TakagiSugeno``, ``aggregation: none`` and ``implication: none`` (each rule contributes w*z, as in
gfstool). Consequents are joined with ``and``. Settings FLL has no key for (``exact_centroid``; Sugeno's
unused implication/aggregation) go into a ``# gfstool: ...`` comment that ``from_string`` applies.

Note: fuzzylite integrates the centroid with the midpoint rule on ``resolution`` cells while gfstool sums
``resolution`` samples including both ends, so values agree to O((hi - lo) / resolution), not exactly.
"""

from __future__ import annotations

import math
import re
import warnings
from typing import Any

from gfstool.errors import ExportError, ParseError
from gfstool.fis import registry as REG
from gfstool.formats._common import build_spec, export_rules, meta_items, meta_parse, num, parse_num, split_repeated
from gfstool.formats.names import FormatWarning, export_names
from gfstool.spec.fis import FisSpec

NAME = "fll"
SUFFIXES = (".fll",)
IMPORTABLE = True
DESCRIPTION = "fuzzylite FuzzyLite Language"

# operator names from the one registry (gfstool.fis.registry)
_TNORM = REG.operator_names("fll", "tnorm")
_SNORM = REG.operator_names("fll", "snorm")
_DEFUZZ = REG.operator_names("fll", "defuzz")
_TNORM_IN = {v: k for k, v in _TNORM.items()}
_SNORM_IN = {v: k for k, v in _SNORM.items()}
_DEFUZZ_IN = {v: k for k, v in _DEFUZZ.items()}


#: words of fuzzylite's rule grammar (keywords and hedges): no variable or term may be called so
_RULE_WORDS = {"if", "is", "then", "and", "or", "with", "not", "very", "somewhat", "extremely", "seldom", "any"}
_VALID = re.compile(r"^[A-Za-z0-9_.]+$")


def writable(name: str, path: str = "") -> bool:
    """FLL names are fuzzylite ``Op::validName`` names (``_ . A-Za-z0-9``) that are no rule word; the engine
    name is the rest of its line (no ``#``, no line break, no outer spaces)."""
    if path == "":
        return bool(name) and name == name.strip() and "#" not in name and name.isprintable()
    return bool(_VALID.match(name)) and name not in _RULE_WORDS


def _term(t, n_in: int, name: str) -> str:
    p = [num(x) for x in t.params]
    if t.type in REG.FORMULA_SHAPES:
        body = f"Function {t.formula}"
    elif t.type == "tri":
        body = f"Triangle {' '.join(p)}"
    elif t.type == "trap":
        body = f"Trapezoid {' '.join(p)}"
    elif t.type == "gauss":
        body = f"Gaussian {p[1]} {p[0]}"
    elif t.type == "gbell":
        body = f"Bell {p[2]} {p[0]} {p[1]}"
    elif t.type == "sigmoid":
        body = f"Sigmoid {p[1]} {p[0]}"
    elif t.type == "constant":
        body = f"Constant {p[0]}"
    elif t.type == "linear":
        body = f"Linear {' '.join(p)}"
    else:  # the registry's further types, in fuzzylite's parameter order
        mf = REG.to_format("fll", t.type, list(t.params))
        if mf is None:
            raise ExportError(f"fll: term {t.name} ({t.type}) has no fuzzylite term")
        body = f"{mf[0]} {' '.join(num(x) for x in mf[1])}"
    return f"  term: {name} {body}"


def to_string(spec: FisSpec) -> str:
    """The spec as FLL. Raises ExportError for Mamdani ``wtaver`` (fuzzylite's WeightedAverage of Mamdani
    terms is Tsukamoto-style, not gfstool's average of MF centres)."""
    sugeno = spec.type == "sugeno"
    kinds = [spec.output_kind(v) for v in spec.outputs]
    if any(kd == "mamdani" and spec.output_defuzz(v) == "wtaver" for kd, v in zip(kinds, spec.outputs)):
        raise ExportError("fll: Mamdani defuzzification 'wtaver' (weighted average of MF centres) has no fuzzylite "
                          "equivalent (fuzzylite's WeightedAverage needs Takagi-Sugeno or Tsukamoto terms)")
    carried = {"and", "or", "defuzzification", "clip_inputs"}
    if not sugeno:
        carried |= {"implication", "aggregation", "resolution"}
    meta = meta_items(spec, carried, defaults_carried=True)
    w, name_items = export_names(spec, writable)
    meta += name_items
    lines = []
    if meta:
        lines.append("# gfstool: " + " ".join(meta))
    lines.append(f"Engine: {w['']}")
    n_in = len(spec.inputs)
    for k, v in enumerate(spec.inputs):
        lines += [f"InputVariable: {w[f'i{k}']}", "  enabled: true", f"  range: {num(v.range[0])} {num(v.range[1])}",
                  f"  lock-range: {'true' if spec.clip_inputs else 'false'}"]
        lines += [_term(t, n_in, w[f"i{k}.{j}"]) for j, t in enumerate(v.terms)]
    for k, v in enumerate(spec.outputs):
        d, weighted = spec.output_defuzz(v), kinds[k] != "mamdani"  # each output's own kind (hybrid)
        defuzz = (f"{_DEFUZZ[d]} {'TakagiSugeno' if kinds[k] == 'sugeno' else 'Tsukamoto'}" if weighted
                  else f"{_DEFUZZ[d]} {spec.output_resolution(v)}")
        agg = "none" if weighted else _SNORM[v.aggregation or spec.aggregation]
        lines += [f"OutputVariable: {w[f'o{k}']}", "  enabled: true", f"  range: {num(v.range[0])} {num(v.range[1])}",
                  "  lock-range: false", f"  aggregation: {agg}",
                  f"  defuzzifier: {defuzz}", f"  default: {num(v.default_value)}", "  lock-previous: false"]
        lines += [_term(t, n_in, w[f"o{k}.{j}"]) for j, t in enumerate(v.terms)]
    lines += ["RuleBlock: rules", "  enabled: true", f"  conjunction: {_TNORM[spec.and_]}",
              f"  disjunction: {_SNORM[spec.or_]}",
              f"  implication: {'none' if sugeno else _TNORM[spec.implication]}", "  activation: General"]
    for r in export_rules(spec, NAME):
        ante = f" {r.connective} ".join(
            f"{w[f'i{i}']} is {_value(r.ante_hedges(q), w[f'i{i}.{j}'])}" for q, (i, j, neg) in enumerate(r.ante)) \
            or f"{w['i0']} is any"  # a rule without clauses always fires: fuzzylite's degree 1 of 'any'
        for group in _conclusion_groups(r):
            cons = " and ".join(f"{w[f'o{o}']} is {_value(h, w[f'o{o}.{k}'])}" for o, k, h in group)
            text = f"  rule: if {ante} then {cons}"
            if r.weight != 1.0:
                text += f" with {num(r.weight)}"
            lines.append(text)
    return "\n".join(lines) + "\n"


def _value(hedges: tuple[str, ...], term: str) -> str:
    return " ".join(hedges if hedges[-1:] == ("any",) else hedges + (term,))


def _conclusion_groups(r) -> list[list[tuple[int, int, tuple[str, ...]]]]:
    """The conclusions of a rule as fuzzylite must read them: fuzzylite's ``Consequent::modify`` carries the
    degree a conclusion's hedges made on to the next conclusions (``u is very L and v is H``: v gets very(w)
    too), so each conclusion is written with the hedges it adds to the previous one's, in an order where every
    chain extends the one before; conclusions that cannot follow each other go to another rule with the same
    antecedent and weight (the same contributions to every output). Returns [[(output, term, written hedges)]]."""
    items = sorted(((o, k, r.cons_hedge(q)) for q, (o, k) in enumerate(r.cons)), key=lambda c: (len(c[2]), c[0]))
    groups: list[list[tuple[int, int, tuple[str, ...]]]] = []
    last: list[tuple[str, ...]] = []
    for o, k, h in items:
        for g, prev in enumerate(last):
            if h[len(h) - len(prev):] == prev:  # h applies prev first, then its own outer hedges
                groups[g].append((o, k, h[:len(h) - len(prev)]))
                last[g] = h
                break
        else:
            groups.append([(o, k, h)])
            last.append(h)
    return groups


# ------------------------------------------------------------------------------------------- reading
_INPUT_KEYS = {"enabled", "range", "lock-range", "term", "description"}
_OUTPUT_KEYS = _INPUT_KEYS | {"aggregation", "accumulation", "defuzzifier", "default", "lock-previous",
                              "lock-valid"}
_BLOCK_KEYS = {"enabled", "conjunction", "disjunction", "implication", "activation", "rule", "description"}


def _parse_term(value: str, source: str, n: int, n_in: int) -> dict[str, Any]:
    """One ``term: <name> <Class> <parameters...> [height]``, mapped through the registry (fuzzylite's
    parameter order -> the spec's); a ``Function`` term keeps the rest of the line as its formula."""
    tok = value.split()
    if len(tok) < 2:
        raise ParseError(f"{source}:{n}: expected 'term: <name> <Class> <parameters...>', got {value!r}")
    name, cls = tok[0], tok[1]
    known = REG.format_mf_names("fll")
    inverse = {v: k for k, v in known.items()}
    if cls not in inverse:
        raise ParseError(f"{source}:{n}: term class {cls!r} is not supported; expected one of {sorted(inverse)}")
    kind = inverse[cls]
    if kind in REG.FORMULA_SHAPES:
        formula = value.split(None, 2)[2].strip() if len(tok) > 2 else ""
        if not formula:
            raise ParseError(f"{source}:{n}: Function term {name!r} has no formula")
        formula = re.sub(r"\bfabs\s*\(", "abs(", formula)  # fuzzylite's fabs is abs
        return {"name": name, "type": kind, "params": [], "formula": formula}
    args = [parse_num(x, source, n, f"a {cls} parameter") for x in tok[2:]]
    if kind == "linear":
        if len(args) != n_in + 1:
            raise ParseError(f"{source}:{n}: Linear takes n_inputs + 1 = {n_in + 1} coefficients, got {len(args)}")
        return {"name": name, "type": "linear", "params": args}
    k = REG.BY_NAME[kind].n_params
    if kind == "discrete":  # x y pairs, an odd count ends with the height
        k = len(args) - len(args) % 2
    if len(args) == k + 1 and kind != "constant":
        if args[-1] != 1.0:
            raise ParseError(f"{source}:{n}: term height {num(args[-1])} is not supported (only 1)")
        args = args[:-1]
    if len(args) != k:
        raise ParseError(f"{source}:{n}: {cls} takes {k} parameters, got {len(args)}")
    kind, params = REG.from_format("fll", cls, args)
    return {"name": name, "type": kind, "params": params}


_WORD = re.compile(r"\S+")


def _parse_rule(text: str, source: str, n: int, inputs: dict, outputs: dict) -> dict[str, Any]:
    tok = text.split()
    if not tok or tok[0] != "if":
        raise ParseError(f"{source}:{n}: expected a rule starting with lower-case 'if', got {text!r}")
    if "(" in text or ")" in text:
        raise ParseError(f"{source}:{n}: parenthesised antecedents are not supported: {text!r}")
    try:
        then = tok.index("then")
    except ValueError:
        raise ParseError(f"{source}:{n}: expected 'then' in rule {text!r}") from None
    weight = 1.0
    cons_tok = tok[then + 1:]
    if "with" in cons_tok:
        w = cons_tok.index("with")
        if w != len(cons_tok) - 2:
            raise ParseError(f"{source}:{n}: expected 'with <weight>' at the end of rule {text!r}")
        weight = parse_num(cons_tok[-1], source, n, "the rule weight")
        cons_tok = cons_tok[:w]

    def clauses(words: list[str], joiners: tuple[str, ...], what: str) -> tuple[list[list[str]], set[str]]:
        parts, cur, seen = [], [], set()
        for word in words:
            if word in joiners:
                parts.append(cur)
                cur = []
                seen.add(word)
            else:
                cur.append(word)
        parts.append(cur)
        for p in parts:
            if len(p) < 3 or p[1] != "is":
                raise ParseError(f"{source}:{n}: expected '<variable> is [hedges] <term>' in the {what}, got "
                                 f"{' '.join(p)!r}")
        return parts, seen

    ante_parts, conns = clauses(tok[1:then], ("and", "or"), "antecedent")
    if len(conns) > 1:
        raise ParseError(f"{source}:{n}: a rule mixing 'and' and 'or' is not supported: {text!r}")
    ante: dict[str, str] = {}
    clause_list: list[tuple[str, str]] = []  # a variable twice: split_repeated decides
    for p in ante_parts:
        var, hedges, term = p[0], p[2:-1], p[-1]
        if var not in inputs and var not in outputs:  # an output here: fuzzylite's chained outputs
            raise ParseError(f"{source}:{n}: unknown variable {var!r}; inputs are {list(inputs)}, outputs "
                             f"{list(outputs)}")
        _check_hedges(hedges, source, n)
        if term == "any" and not hedges and conns == {"or"}:
            raise ParseError(f"{source}:{n}: '{var} is any' in an 'or' rule is fuzzylite's degree 1 (the rule always "
                             "fires fully); gfstool's 'any' means the variable is not used")
        clause_list.append((var, " ".join(p[2:])))
        ante[var] = " ".join(p[2:])
    cons_parts, _ = clauses(cons_tok, ("and",), "consequent")
    cons: dict[str, str] = {}
    carried: list[str] = []  # fuzzylite carries a conclusion's hedged degree on to the next (_conclusion_groups)
    for p in cons_parts:
        if p[0] not in outputs:
            raise ParseError(f"{source}:{n}: unknown output variable {p[0]!r}; outputs are {list(outputs)}")
        _check_hedges(p[2:-1], source, n)
        if "any" in p[2:]:
            raise ParseError(f"{source}:{n}: a conclusion names a term, got {' '.join(p)!r}")
        carried = p[2:-1] + carried
        cons[p[0]] = " ".join(carried + [p[-1]])
    rule = {"if": ante, "then": cons, "connective": conns.pop() if conns else "and", "weight": weight}
    if len(clause_list) > len(ante):
        rule["_clauses"] = clause_list
    return rule


def _check_hedges(words: list[str], source: str, n: int) -> None:
    from gfstool.fis.hedges import HEDGES

    for h in words:
        if h not in HEDGES:
            raise ParseError(f"{source}:{n}: unknown hedge {h!r}; fuzzylite's hedges are {', '.join(HEDGES)}")


def _output_settings(v: dict, source: str, data: dict, line_of: dict) -> str:
    """Read an output's ``aggregation``/``defuzzifier`` into ``v`` (``_aggregation``, ``_defuzzification``)
    and the FIS-wide fields (first output wins); return how it is inferred: mamdani, sugeno or tsukamoto."""
    sugeno = bool(v["terms"]) and all(t["type"] in REG.SUGENO_SHAPES or t["type"] in REG.FORMULA_SHAPES
                                      for t in v["terms"])
    if "_agg" in v:
        value, n = v.pop("_agg")
        if value != "none":
            if value not in _SNORM_IN:
                raise ParseError(f"{source}:{n}: aggregation {value!r} is not supported; expected one of "
                                 f"{sorted(_SNORM_IN)} or none")
            v["_aggregation"] = _SNORM_IN[value]
            data.setdefault("aggregation", _SNORM_IN[value])
    weighted = False
    if "_defuzz" in v:
        value, n = v.pop("_defuzz")
        parts = value.split()
        if not parts or parts[0] not in _DEFUZZ_IN:
            raise ParseError(f"{source}:{n}: defuzzifier {value!r} is not supported; expected one of "
                             f"{sorted(_DEFUZZ_IN)}")
        d = _DEFUZZ_IN[parts[0]]
        weighted = d in ("wtaver", "wtsum")
        v["_defuzzification"] = d
        if "defuzzification" not in data:
            data["defuzzification"] = d
            line_of[("defuzzification",)] = n
        if len(parts) > 1 and not weighted:
            rv = parse_num(parts[1], source, n, "the defuzzifier resolution")
            if not math.isfinite(rv) or rv != int(rv):  # 'Centroid inf' (fuzzing): no OverflowError
                raise ParseError(f"{source}:{n}: expected an integer resolution, got {parts[1]!r}")
            r = int(rv)
            if data.setdefault("resolution", r) != r:  # the first output's is the FIS's, others keep their own
                v["resolution"] = r
            else:
                line_of[("resolution",)] = n
        elif len(parts) > 1 and parts[1] not in ("TakagiSugeno", "Automatic", "Tsukamoto"):
            raise ParseError(f"{source}:{n}: {parts[0]} type {parts[1]!r} is not supported; expected TakagiSugeno, "
                             "Tsukamoto or Automatic")
    if sugeno:
        return "sugeno"
    if weighted and v["terms"] and all(t["type"] in REG.MONOTONIC for t in v["terms"]):
        return "tsukamoto"
    return "mamdani"


def from_string(text: str, source: str = "<string>") -> FisSpec:
    """Read FLL. Errors name ``source:line``."""
    data: dict[str, Any] = {"inputs": [], "outputs": []}
    line_of: dict[tuple, int] = {}
    block: dict[str, Any] | None = None
    kind = None
    locks: list[tuple[bool, int]] = []
    rule_lines: list[tuple[str, int]] = []
    block_seen = False
    for n, raw in enumerate(text.splitlines(), 1):
        body, _, comment = raw.partition("#")
        if comment:
            meta_parse(comment, source, n, data)
        s = body.strip()
        if not s:
            continue
        key, sep, value = s.partition(":")
        if not sep:
            raise ParseError(f"{source}:{n}: expected 'key: value', got {s!r}")
        key, value = key.strip(), value.strip()
        if key == "Engine":
            data["name"] = value or "fis"
            continue
        if key in ("InputVariable", "OutputVariable"):
            kind = "inputs" if key == "InputVariable" else "outputs"
            if not value:
                raise ParseError(f"{source}:{n}: expected '{key}: <name>'")
            block = {"name": value, "terms": [], "_line": n}
            line_of[(kind, len(data[kind]))] = n
            data[kind].append(block)
            continue
        if key == "RuleBlock":  # several blocks (a hybrid file's one per output type) share one rule base
            block_seen, kind, block = True, "rules", None
            continue
        if kind is None and key == "description":
            continue
        if kind is None:
            raise ParseError(f"{source}:{n}: expected Engine:, InputVariable:, OutputVariable: or RuleBlock: "
                             f"before {key!r}")
        allowed = {"inputs": _INPUT_KEYS, "outputs": _OUTPUT_KEYS, "rules": _BLOCK_KEYS}[kind]
        if key not in allowed:
            raise ParseError(f"{source}:{n}: unknown key {key!r} here; expected one of {sorted(allowed)}")
        if key in ("description", "lock-previous", "lock-valid", "activation"):
            if key == "lock-previous" and value.strip() == "true":
                warnings.warn(f"{source}:{n}: lock-previous: true is not supported: where no rule fires, the output "
                              "takes its default, not its previous value", FormatWarning, stacklevel=2)
            if key == "activation" and value.split()[:1] not in ([], ["General"]):
                raise ParseError(f"{source}:{n}: activation {value!r} is not supported; expected General")
            continue
        if key == "enabled":
            if value != "true":
                raise ParseError(f"{source}:{n}: disabled components are not supported; expected 'enabled: true'")
            continue
        if kind == "rules":
            if key == "rule":
                rule_lines.append((value, n))
            elif key in ("conjunction", "disjunction", "implication"):
                table = _SNORM_IN if key == "disjunction" else _TNORM_IN
                field = {"conjunction": "and", "disjunction": "or", "implication": "implication"}[key]
                if value in ("none", ""):
                    continue
                if value not in table:
                    raise ParseError(f"{source}:{n}: {key} {value!r} is not supported; expected one of {sorted(table)}")
                if data.get(field, table[value]) != table[value]:
                    raise ParseError(f"{source}:{n}: {key} {value!r} differs from the first RuleBlock's "
                                     f"{data[field]!r} (gfstool's operators are FIS-wide)")
                data[field] = table[value]
                line_of[(field,)] = n
            continue
        if block is None:  # pragma: no cover - keys are filtered by kind above
            raise ParseError(f"{source}:{n}: {key!r} outside a variable")
        vpath = (kind, len(data[kind]) - 1)
        if key == "range":
            parts = value.split()
            if len(parts) != 2:
                raise ParseError(f"{source}:{n}: expected 'range: <min> <max>', got {value!r}")
            block["range"] = [parse_num(x, source, n, "range") for x in parts]
            line_of[vpath + ("range",)] = n
        elif key == "lock-range":
            if value not in ("true", "false"):
                raise ParseError(f"{source}:{n}: expected true or false, got {value!r}")
            if kind == "inputs":
                locks.append((value == "true", n))
        elif key == "term":
            n_in = len(data["inputs"]) if kind == "outputs" else 0
            line_of[vpath + ("terms", len(block["terms"]))] = n
            block["terms"].append(_parse_term(value, source, n, n_in))
        elif key == "default":
            d = parse_num(value, source, n, "default")
            if not math.isnan(d):
                block["default"] = d
        elif key in ("aggregation", "accumulation"):
            block["_agg"] = (value, n)
        elif key == "defuzzifier":
            block["_defuzz"] = (value, n)
    if "name" not in data:
        raise ParseError(f"{source}:1: expected 'Engine: <name>'")
    for kind in ("inputs", "outputs"):
        for v in data[kind]:
            if "range" not in v:
                raise ParseError(f"{source}:{v['_line']}: variable {v['name']!r} has no 'range:'")
            v.pop("_line")
    if len({v for v, _ in locks}) > 1:
        raise ParseError(f"{source}:{locks[-1][1]}: inputs with different lock-range are not supported "
                         "(gfstool's clip_inputs is FIS-wide)")
    if locks:
        data["clip_inputs"] = locks[0][0]
    kinds = [_output_settings(v, source, data, line_of) for v in data["outputs"]]
    data["type"] = kinds[0] if len(set(kinds)) == 1 else "hybrid"
    for v in data["outputs"]:  # an output's own setting where it differs from the FIS-wide one
        for k in ("defuzzification", "aggregation"):
            own = v.pop("_" + k, None)
            if own is not None and (data["type"] == "hybrid" or own != data.get(k)):
                v[k] = own
    inputs = {v["name"]: v for v in data["inputs"]}
    outputs = {v["name"]: v for v in data["outputs"]}
    parsed = [(_parse_rule(value, source, n, inputs, outputs), n) for value, n in rule_lines]
    data["rules"] = split_repeated(parsed, data, source, line_of)
    return build_spec(data, source, line_of)


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "to_string", "from_string"]
