"""The FCL grammar below the block level (``gfstool.formats.fcl.from_string`` reads the blocks): a TERM (points,
singletons, MF classes of IEC and fuzzylite, fuzzylite's Linear and Function), a RULE (hedges, chained outputs,
weights), the METHOD / ACCU / AND / OR / ACT choices, and the FIS type from the outputs' terms."""

from __future__ import annotations

import re
from typing import Any

from gfstool.errors import ParseError
from gfstool.fis import registry as REG
from gfstool.formats._fcl_tokens import _Tokens

_CLASSES = {"TRIAN": ("tri", 3, (0, 1, 2)), "TRIANGLE": ("tri", 3, (0, 1, 2)), "TRAPE": ("trap", 4, (0, 1, 2, 3)),
            "TRAPEZOID": ("trap", 4, (0, 1, 2, 3)), "GAUSS": ("gauss", 2, (1, 0)), "GAUSSIAN": ("gauss", 2, (1, 0)),
            "GBELL": ("gbell", 3, (0, 1, 2)), "BELL": ("gbell", 3, (1, 2, 0)), "SIGM": ("sigmoid", 2, (0, 1)),
            "SIGMOID": ("sigmoid", 2, (1, 0))}


#: fuzzylite's FCL exporter writes its other terms by class name (upper-cased here), in FLL's parameter order
_FLL_CLASS = {v.upper(): v for v in REG.format_mf_names("fll").values()}


def _from_points(pts: list[tuple[float, float]], where: str, source: str, line: int) -> tuple[str, list[float]]:
    xs = [x for x, _ in pts]
    mus = tuple(m for _, m in pts)
    if any(a > b for a, b in zip(xs, xs[1:])):
        raise ParseError(f"{source}:{line}: points of term {where} must have increasing x")
    patterns = {(0, 1, 0): lambda: ("tri", xs), (0, 1, 1, 0): lambda: ("trap", xs),
                (1, 1, 0): lambda: ("trap", [xs[0]] + xs), (0, 1, 1): lambda: ("trap", xs + [xs[-1]]),
                (1, 0): lambda: ("tri", [xs[0]] + xs), (0, 1): lambda: ("tri", xs + [xs[-1]]),
                (1, 1): lambda: ("trap", [xs[0], xs[0], xs[1], xs[1]])}
    if mus not in patterns:  # any other point list is fuzzylite's Discrete term
        return "discrete", [v for pt in pts for v in pt]
    return patterns[mus]()


def _term(tk: _Tokens, var: str) -> dict[str, Any]:
    line = tk.kw("TERM")
    name = tk.ident("a term name")
    tk.sym(":=")
    where = f"{var}.{name}"
    if tk.peek()[0] == "num":
        value = tk.number("a singleton value")
        tk.opt_sym(";")
        return {"name": name, "type": "constant", "params": [value], "_line": line}
    if tk.peek()[0] == "id":
        cls = tk.ident("a membership function").upper()
        if cls == "LINEAR":  # fuzzylite's Sugeno ``Linear a1 .. an c`` (its FCL exporter writes it)
            args = []
            while tk.peek()[0] == "num":
                args.append(tk.number("a Linear coefficient"))
            tk.opt_sym(";")
            return {"name": name, "type": "linear", "params": args, "_line": line}
        if cls == "FUNCTION":  # fuzzylite's Function term: the rest of the term, up to ';'
            parts = []
            while tk.peek()[1] != ";" and tk.peek()[2] == line and tk.peek()[0] != "eof":
                parts.append(tk.next()[1])
            tk.opt_sym(";")
            formula = re.sub(r"\bfabs\s*\(", "abs(", "".join(parts))  # fuzzylite's fabs is abs
            return {"name": name, "type": "function", "params": [], "formula": formula, "_line": line}
        if cls in _CLASSES:
            kind, k, order = _CLASSES[cls]
            args = [tk.number(f"a {cls} parameter") for _ in range(k)]
            tk.opt_sym(";")
            return {"name": name, "type": kind, "params": [args[j] for j in order], "_line": line}
        args = []
        while tk.peek()[0] == "num":
            args.append(tk.number(f"a {cls} parameter"))
        tk.opt_sym(";")
        got = REG.from_format("fcl", cls, args) or _FLL_CLASS.get(cls) and REG.from_format("fll", _FLL_CLASS[cls], args)
        if not got:
            raise ParseError(f"{tk.source}:{line}: membership function {cls!r} of {where} is not supported; expected "
                             f"points, a singleton or one of {sorted(set(_CLASSES) | set(_FLL_CLASS))}")
        kind, params = got
        n = REG.BY_NAME[kind].n_params
        if n is not None and len(params) != n:
            raise ParseError(f"{tk.source}:{line}: {cls} of {where} takes {n} parameters, got {len(args)}")
        return {"name": name, "type": kind, "params": params, "_line": line}
    pts = []
    while tk.opt_sym("("):
        x = tk.number("a point's x")
        tk.sym(",")
        mu = tk.number("a point's membership")
        tk.sym(")")
        pts.append((x, mu))
    if not pts:
        raise tk.fail(f"points '(x, mu) ...', a singleton or a membership function for {where}")
    tk.opt_sym(";")
    kind, params = _from_points(pts, where, tk.source, line)
    return {"name": name, "type": kind, "params": params, "_line": line}


_STOP = {"RULE", "END_RULEBLOCK", "AND", "OR", "ACT", "ACCU"}


_HEDGES = ("NOT", "VERY", "SOMEWHAT", "EXTREMELY", "SELDOM", "ANY")


def _value(tk: _Tokens, what: str) -> tuple[list[str], str | None]:
    """fuzzylite's ``[hedge]* term`` after IS (``NOT extremely Old``; gfstool.fis.hedges): (hedges lower case,
    term), term None after ``ANY``. A hedge word is a hedge only when a name follows it (a term may be
    called ``very``)."""
    hedges: list[str] = []
    while tk.peek()[0] == "id" and tk.peek()[1].upper() in _HEDGES and (
            tk.peek(1)[0] == "id" and tk.peek(1)[1].upper() not in _STOP | {"THEN", "WITH"} or tk.peek()[1].upper() == "ANY"):
        hedges.append(tk.next()[1].lower())
        if hedges[-1] == "any":
            return hedges, None
    return hedges, tk.ident(what)


def _rule(tk: _Tokens, inputs: dict, outputs: dict) -> tuple[dict[str, Any], int]:
    line = tk.kw("RULE")
    if tk.peek()[0] == "num":
        tk.next()
    tk.sym(":")
    tk.kw("IF")
    ante: dict[str, str] = {}
    clause_list: list[tuple[str, str]] = []  # a variable twice: split_repeated decides
    conns = set()
    while True:
        if tk.peek()[1] == "(":
            raise ParseError(f"{tk.source}:{tk.line()}: parenthesised conditions are not supported")
        var = tk.ident("an input variable")
        if var not in inputs and var not in outputs:  # an output here: fuzzylite's chained outputs
            raise ParseError(f"{tk.source}:{tk.line()}: unknown variable {var!r}; inputs are {list(inputs)}, "
                             f"outputs {list(outputs)}")
        tk.kw("IS")
        hedges, term = _value(tk, "a term name")
        clause_list.append((var, " ".join(hedges + ([term] if term is not None else []))))
        ante[var] = clause_list[-1][1]
        if tk.is_kw("AND") or tk.is_kw("OR"):
            conns.add(tk.next()[1].lower())
            continue
        break
    if len(conns) > 1:
        raise ParseError(f"{tk.source}:{line}: a rule mixing AND and OR is not supported")
    if conns == {"or"} and "any" in ante.values():
        raise ParseError(f"{tk.source}:{line}: 'is any' in an OR rule is fuzzylite's degree 1 (the rule always "
                         "fires fully); gfstool's 'any' means the variable is not used")
    tk.kw("THEN")
    cons: dict[str, str] = {}
    carried: list[str] = []
    while True:
        var = tk.ident("an output variable")
        if var not in outputs:
            raise ParseError(f"{tk.source}:{tk.line()}: unknown output variable {var!r}; outputs are {list(outputs)}")
        tk.kw("IS")
        hedges, term = _value(tk, "a term name")
        if term is None:
            raise ParseError(f"{tk.source}:{line}: a conclusion names a term, got '{var} is any'")
        carried = hedges + carried  # fuzzylite carries a conclusion's hedged degree on to the next
        cons[var] = " ".join(carried + [term])
        if tk.opt_sym(",") or (tk.is_kw("AND") and tk.peek(1)[0] == "id" and tk.peek(1)[1] in outputs):
            if tk.is_kw("AND"):
                tk.next()
            continue
        break
    weight = 1.0
    if tk.is_kw("WITH"):
        tk.next()
        weight = tk.number("the rule weight")
    if not tk.opt_sym(";") and not any(tk.is_kw(w) for w in _STOP):
        raise tk.fail("';' or the next rule")
    rule = {"if": ante, "then": cons, "connective": conns.pop() if conns else "and", "weight": weight}
    if len(clause_list) > len(ante):
        rule["_clauses"] = clause_list
    return rule, line


_T_IN = {n: o.name for o in REG.TNORMS for n in o.formats.get("fcl", ())}
_S_IN = {n: o.name for o in REG.SNORMS for n in o.formats.get("fcl", ()) if n not in ("PROBOR", "SUM")}
_ACCU_IN = {n: o.name for o in REG.SNORMS for n in o.formats.get("fcl", ())} | {"UNBOUNDEDSUM": "sum"}
_METHOD_IN = {"COG": "centroid", "COA": "bisector", "LM": "som", "RM": "lom", "MM": "mom", "COGS": "wtaver",
              "COGSS": "wtsum"}


def _choice(tk: _Tokens, table: dict[str, str], what: str, data: dict, field: str, line_of: dict) -> None:
    line = tk.line()
    tk.opt_sym(":")
    word = tk.ident(what).upper()
    if word not in table:
        raise ParseError(f"{tk.source}:{line}: {what} {word!r} is not supported; expected one of {sorted(table)}")
    if field in data and data[field] != table[word] and field in ("aggregation", "defuzzification"):
        raise ParseError(f"{tk.source}:{line}: outputs with different {field} are not supported (FIS-wide in gfstool)")
    data[field] = table[word]
    line_of[(field,)] = line
    tk.opt_sym(";")


def _output_kinds(outputs: list[dict], data: dict, line_of: dict) -> None:
    """The FIS type from each output's terms and METHOD (sugeno: constant/linear/function terms; tsukamoto:
    monotonic terms with COGS/COGSS; else mamdani; mixed: hybrid), and per-output METHOD/ACCU where they
    differ from the FIS-wide one (the first output's)."""
    kinds = []
    for v in outputs:
        terms, d = v["terms"], v.get("_defuzzification")
        if terms and all(t["type"] in REG.SUGENO_SHAPES or t["type"] in REG.FORMULA_SHAPES for t in terms):
            kinds.append("sugeno")
        elif d in ("wtaver", "wtsum") and terms and all(t["type"] in REG.MONOTONIC for t in terms):
            kinds.append("tsukamoto")
        else:
            kinds.append("mamdani")
        for k in ("defuzzification", "aggregation"):
            if f"_{k}" in v:
                data.setdefault(k, v[f"_{k}"])
    data["type"] = kinds[0] if len(set(kinds)) == 1 else "hybrid"
    for v in outputs:
        for k in ("defuzzification", "aggregation"):
            own = v.pop(f"_{k}", None)
            if own is not None and (data["type"] == "hybrid" or own != data.get(k)):
                v[k] = own
