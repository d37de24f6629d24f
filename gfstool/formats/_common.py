"""Helpers shared by the interchange formats: a flat rule list, number formatting, the ``gfstool:``
metadata comment, and turning parsed pieces into a validated ``FisSpec`` (errors name ``source:line``).

Every format writes rules one by one, so a ``RuleGrid`` is expanded here into explicit rules in grid-cell
order (cells whose outputs are all ``none`` are dropped). ``normalize`` gives the spec a reader gets back.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

from gfstool.errors import ExportError, ParseError
from gfstool.spec.base import format_loc
from gfstool.spec.fis import FisSpec, RuleGrid, clause, term_index


@dataclass(frozen=True)
class FlatRule:
    """One rule with positional indices: ``ante`` (input index, term index, negated), ``cons`` (output
    index, term index); connective ``and``/``or``; weight. ``hedges`` / ``cons_hedges`` (parallel to ``ante``
    / ``cons``, empty when the rule has none): each clause's written hedges, outer first (a lone ``not`` is
    ``("not",)`` with ``negated`` set; a chain ending in ``any`` has no term, its term index is 0)."""

    ante: tuple[tuple[int, int, bool], ...]
    cons: tuple[tuple[int, int], ...]
    connective: str
    weight: float
    hedges: tuple[tuple[str, ...], ...] = ()
    cons_hedges: tuple[tuple[str, ...], ...] = ()

    @property
    def hedged(self) -> bool:
        """A clause carries a hedge other than a lone ``not``, or a conclusion carries any hedge."""
        return any(h not in ((), ("not",)) for h in self.hedges) or any(self.cons_hedges)

    def ante_hedges(self, k: int) -> tuple[str, ...]:
        return self.hedges[k] if self.hedges else (("not",) if self.ante[k][2] else ())

    def cons_hedge(self, k: int) -> tuple[str, ...]:
        return self.cons_hedges[k] if self.cons_hedges else ()


def refuse_hedges(fmt: str, number: int, rule: FlatRule, what: str = "") -> None:
    """ExportError naming the rule when it carries hedges the format cannot write (a lone ``not`` it can)."""
    if rule.hedged:
        words = sorted({w for h in rule.hedges + rule.cons_hedges for w in h if w != "not" or len(h) > 1})
        raise ExportError(f"{fmt}: rule {number} uses hedges ({', '.join(words) or 'not on a conclusion'}), "
                          f"which the format cannot express{what}; export it as FLL")


def flat_rules(spec: FisSpec) -> list[FlatRule]:
    """The rules of ``spec`` as ``FlatRule``s (grid cells in row-major order, empty cells dropped)."""
    out: list[FlatRule] = []
    if isinstance(spec.rules, RuleGrid):
        grid = spec.rules.grid if isinstance(spec.rules.grid, dict) else {spec.outputs[0].name: spec.rules.grid}
        sizes = [len(v.terms) for v in spec.inputs]
        for cell in range(math.prod(sizes)):
            idx, rem = [], cell
            for s in reversed(sizes):
                idx.append(rem % s)
                rem //= s
            idx.reverse()
            cons = []
            for o, var in enumerate(spec.outputs):
                c = grid[var.name][cell]
                k = -1 if (c == -1 or (isinstance(c, str) and c.lower() == "none")) else term_index(var, c)
                if k >= 0:
                    cons.append((o, k))
            if cons:
                out.append(FlatRule(tuple((i, j, False) for i, j in enumerate(idx)), tuple(cons), "and", 1.0))
        return out
    in_pos = {v.name: i for i, v in enumerate(spec.inputs)}
    out_pos = {v.name: i for i, v in enumerate(spec.outputs)}
    for k, rule in enumerate(spec.rules):
        ante = []
        for var, term in rule.if_.items():
            if var in out_pos and var not in in_pos:
                raise ExportError(f"rule {k + 1} reads output {var!r} (a chained output): the format's rules "
                                  "index inputs only")
            if term.strip().lower() == "any":
                continue
            hedges, t = clause(term)
            i = in_pos[var]
            ante.append((i, 0 if t is None else term_index(spec.inputs[i], t), hedges == ("not",), hedges))
        ante.sort()
        cons = []
        for var, term in rule.then.items():
            hedges, t = clause(term)
            cons.append((out_pos[var], term_index(spec.outputs[out_pos[var]], t), hedges))
        cons.sort()
        conn = rule.connective if len(ante) > 1 else "and"
        hedged = any(a[3] for a in ante) or any(c[2] for c in cons)
        out.append(FlatRule(tuple(a[:3] for a in ante), tuple(c[:2] for c in cons), conn, float(rule.weight),
                            tuple(a[3] for a in ante) if hedged else (), tuple(c[2] for c in cons) if hedged else ()))
    return out


def export_rules(spec: FisSpec, fmt: str) -> list[FlatRule]:
    """``flat_rules`` for an exporter; a rule grid whose cells are all ``none`` leaves no rule to write."""
    rules = flat_rules(spec)
    if not rules:
        raise ExportError(f"{fmt}: the rule grid has only empty (none) cells; the format needs at least one rule")
    return rules


def rule_dict(spec_inputs: list[dict], spec_outputs: list[dict], rule: FlatRule) -> dict[str, Any]:
    """A FlatRule as the mapping form of ``RuleSpec`` (variables given as plain dicts with names/terms)."""
    def value(hedges: tuple[str, ...], term: str) -> str:
        return " ".join(hedges if hedges[-1:] == ("any",) else hedges + (term,))

    ante = {spec_inputs[i]["name"]: value(rule.ante_hedges(k), spec_inputs[i]["terms"][j]["name"])
            for k, (i, j, neg) in enumerate(rule.ante)}
    cons = {spec_outputs[o]["name"]: value(rule.cons_hedge(q), spec_outputs[o]["terms"][k]["name"])
            for q, (o, k) in enumerate(rule.cons)}
    return {"if": ante, "then": cons, "connective": rule.connective, "weight": rule.weight}


def normalize(spec: FisSpec) -> FisSpec:
    """The spec as any rule-by-rule format gives it back: explicit rules (grid expanded, ``any`` clauses
    and single-clause connectives dropped, clauses in input order), every output ``default`` explicit."""
    data = spec.model_dump(by_alias=True)
    for v, var in zip(data["outputs"], spec.outputs):
        v["default"] = var.default_value
    data["rules"] = [rule_dict(data["inputs"], data["outputs"], r) for r in flat_rules(spec)]
    return FisSpec.model_validate(data)


def num(x: float) -> str:
    """Shortest text that reads back as the same float: ``1``, ``-0.5``, ``0.1``, ``1e-07``."""
    x = float(x)
    if not math.isfinite(x):
        raise ExportError(f"cannot write the non-finite number {x}")
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def parse_num(text: str, source: str, line: int, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ParseError(f"{source}:{line}: expected a number for {what}, got {text!r}") from None
    return v


# ---- gfstool metadata comment: settings a format cannot carry, e.g. "gfstool: resolution=201 default.u=0"
META_FIELDS = ("and", "or", "implication", "aggregation", "defuzzification", "resolution", "exact_centroid",
               "clip_inputs")
_META_RE = re.compile(r"gfstool:\s*(.*)$")


def meta_items(spec: FisSpec, carried: set[str], defaults_carried: bool) -> list[str]:
    """``key=value`` items for the FIS-level settings (and explicit output defaults) a format does not carry,
    only where they differ from the FisSpec defaults."""
    data = spec.model_dump(by_alias=True)
    fresh = FisSpec.model_fields
    items = []
    for key in META_FIELDS:
        if key in carried:
            continue
        field = "and_" if key == "and" else "or_" if key == "or" else key
        if data[key] != fresh[field].default:
            v = data[key]
            items.append(f"{key}={str(v).lower() if isinstance(v, bool) else v}")
    if not defaults_carried:
        for var in spec.outputs:
            if var.default is not None:
                items.append(f"default.{var.name}={num(var.default)}")
    if "resolution" not in carried:
        items += [f"resolution.{var.name}={var.resolution}" for var in spec.outputs if var.resolution is not None]
    return items


def meta_parse(text: str, source: str, line: int, data: dict[str, Any]) -> bool:
    """Apply a metadata comment body (``gfstool: k=v ...``) to spec data; False if it is no such comment."""
    m = _META_RE.search(text)
    if not m:
        return False
    for item in m.group(1).split():
        key, sep, value = item.partition("=")
        if not sep:
            raise ParseError(f"{source}:{line}: expected key=value in the gfstool comment, got {item!r}")
        if key in ("names", "labels"):  # identifiers / display names by position (gfstool.formats.names)
            from gfstool.formats.names import decode

            data.setdefault("_overrides", {}).setdefault(key, {}).update(decode(value, source, line, key))
        elif key == "shoulders":  # matlab: terms whose outer foot the writer moved outside the range
            for entry in value.split(","):
                term, _, sides = entry.partition(":")
                data.setdefault("_shoulders", {})[term] = sides
        elif key.startswith("default."):
            name = key[len("default."):]
            data.setdefault("_defaults", {})[name] = parse_num(value, source, line, key)
        elif key.startswith("resolution."):  # an output's own resolution
            v = parse_num(value, source, line, key)
            if not math.isfinite(v) or v != int(v):
                raise ParseError(f"{source}:{line}: expected an integer for {key}, got {value!r}")
            data.setdefault("_resolutions", {})[key[len("resolution."):]] = int(v)
        elif key in ("resolution",):
            v = parse_num(value, source, line, key)
            if not math.isfinite(v) or v != int(v):
                raise ParseError(f"{source}:{line}: expected an integer for {key}, got {value!r}")
            data[key] = int(v)
        elif key in ("exact_centroid", "clip_inputs"):
            if value not in ("true", "false"):
                raise ParseError(f"{source}:{line}: expected true or false for {key}, got {value!r}")
            data[key] = value == "true"
        elif key in META_FIELDS:
            data[key] = value
        else:
            raise ParseError(f"{source}:{line}: unknown gfstool setting {key!r}; known: {', '.join(META_FIELDS)}, "
                             "default.<output>, resolution.<output>")
    return True


def split_repeated(rules: list[tuple[dict[str, Any], int]], data: dict[str, Any], source: str,
                   line_of: dict[tuple, int]) -> list[dict[str, Any]]:
    """Rules as (rule, line) -> the rule list, with ``line_of[("rules", k)]`` set. A rule whose clauses name one
    variable twice (``if x is A or x is B then ...``; the readers keep its clauses in ``_clauses``) becomes one
    rule per clause with its conclusions and weight: the same system when it is an ``or`` rule, the
    disjunction is max and every output it concludes is Mamdani with max aggregation (S = max:
    max_k imp(w_k, mu) = imp(max_k w_k, mu) for every t-norm imp, and a chained output's term activation
    max_k w_k is the rule's w). Otherwise a ParseError naming the line."""
    out: list[dict[str, Any]] = []
    outputs = {v["name"]: v for v in data.get("outputs", [])}
    for rule, n in rules:
        clauses = rule.pop("_clauses", None)
        if clauses is not None:
            twice = next(v for k, (v, _) in enumerate(clauses) if v in [c[0] for c in clauses[:k]])
            why = None
            if rule["connective"] != "or":
                why = "an 'and' rule"
            elif data.get("or", "max") != "max":
                why = f"disjunction {data.get('or')} (splitting the rule is exact for max only)"
            for name in rule["then"]:
                v = outputs[name]
                agg = v.get("aggregation") or data.get("aggregation", "max")
                d = v.get("defuzzification") or data.get("defuzzification", "centroid")
                fuzzy = all(t["type"] not in ("constant", "linear", "function") for t in v["terms"])
                if why is None and not (fuzzy and d not in ("wtaver", "wtsum") and agg == "max"):
                    why = f"output {name!r} is not Mamdani with max aggregation (splitting the rule is exact then only)"
            if why is not None:
                raise ParseError(f"{source}:{n}: input {twice!r} appears twice in one rule, which gfstool reads as one "
                                 f"rule per clause only in an 'or' rule with max disjunction and aggregation: {why}")
            for var, value in clauses:
                line_of[("rules", len(out))] = n
                out.append({"if": {var: value}, "then": dict(rule["then"]), "connective": "and",
                            "weight": rule["weight"]})
            continue
        line_of[("rules", len(out))] = n
        out.append(rule)
    return out


def build_spec(data: dict[str, Any], source: str, line_of: dict[tuple, int] | None = None) -> FisSpec:
    """Validate parsed data into a FisSpec: names as written become identifiers and labels
    (``names.assign``, unless the reader did it: ``_assigned``); metadata defaults (``_defaults``, keyed by
    output identifier) are applied to outputs.
    Validation errors become one ParseError naming ``source:line`` of the offending part when known."""
    from gfstool.formats.names import assign

    data = dict(data)
    overrides = data.pop("_overrides", {})
    if not data.pop("_assigned", False):
        assign(data, source, overrides)
    defaults = data.pop("_defaults", {})
    resolutions = data.pop("_resolutions", {})
    data.pop("_shoulders", None)
    for var in data.get("outputs", []):
        if var["name"] in defaults:
            var["default"] = defaults.pop(var["name"])
        if var["name"] in resolutions:
            var["resolution"] = resolutions.pop(var["name"])
    if resolutions:
        raise ParseError(f"{source}: gfstool comment sets a resolution for unknown output(s) {sorted(resolutions)}")
    if defaults:
        raise ParseError(f"{source}: gfstool comment sets a default for unknown output(s) {sorted(defaults)}")
    try:
        return FisSpec.model_validate(data)
    except ValidationError as exc:
        msgs = []
        for err in exc.errors(include_url=False):
            loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and ("[" in p or p.startswith("function-"))))
            msg = err["msg"].removeprefix("Value error, ")
            mark = re.match(r"^@@(.*?)@@ ?", msg)
            if mark:
                import json

                loc = loc + tuple(json.loads(mark.group(1)))
                msg = msg[mark.end():]
            line = None
            if line_of:
                probe = loc
                while probe and probe not in line_of:
                    probe = probe[:-1]
                line = line_of.get(probe)
            where = f"{source}:{line}" if line else source
            msgs.append(f"{where}: {format_loc(loc)}: {msg}")
        raise ParseError("\n".join(msgs)) from None


def ident(name: str, source: str, line: int, what: str) -> str:
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
        raise ParseError(f"{source}:{line}: expected an identifier for {what}, got {name!r}")
    return name
