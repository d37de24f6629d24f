"""The thesis's FIS string: ``(a, b, c, d) (a, b, c) ... | (...) ... [r0, r1, ...]`` (section 1.3).

Grammar (our extension of the thesis's one-input, one-output example, which stays a special case)::

    fis      := inputs "|" outputs rules+
    inputs   := variable (";" variable)*       # variables separated by ";", in declaration order
    outputs  := variable (";" variable)*
    variable := mf+
    mf       := "(" number ("," number)* ")"   # 3 numbers: triangle, 4: trapezoid; points sorted
    rules    := "[" int ("," int)* "]"          # one list per output, in output order

Each rule list holds one output-MF index (0-based) per cell of the full input grid, cells in row-major order
over the inputs (the first input varies slowest, as ``itertools.product``); ``-1`` marks a cell with no rule.
For the two-cart FIS (x2: Far, Close, VeryClose; v2: Negative, Zero, Positive) cell 3*i + j is
(x2 term i, v2 term j).

A ``.fis`` file in this notation may start with ``#`` header lines holding a YAML mapping (names, ranges, labels,
operators, the spec it came from); without it, names default to ``in1..``, ``out1..``, ``mf1..`` and ranges to the
MF extents.
"""

from __future__ import annotations

import math
import re
from typing import Any

import yaml

from gfstool.errors import ExportError, ParseError, SpecError
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec, RuleGrid, term_index
from gfstool.spec.yamlload import LineMap, loads_yaml

HEADER_MAGIC = "gfstool-fis"
_OPERATOR_KEYS = ("type", "and", "or", "implication", "aggregation", "defuzzification", "resolution",
                  "exact_centroid", "clip_inputs")


def format_number(v: float) -> str:
    """Shortest text that reads back to the same float; integral values without a decimal point."""
    v = float(v)
    if v == 0:
        return "0"
    if v.is_integer() and abs(v) < 1e16:
        return str(int(v))
    return repr(v)


# --------------------------------------------------------------------------------------------- format

def _check_expressible(spec: FisSpec) -> None:
    if spec.type != "mamdani":
        raise ExportError("the thesis notation holds Mamdani FISs only (Sugeno consequents have no tuple form)")
    for kind, variables in (("input", spec.inputs), ("output", spec.outputs)):
        for v in variables:
            for t in v.terms:
                if t.type not in ("tri", "trap"):
                    raise ExportError(f"the thesis notation holds triangles and trapezoids only; "
                                      f"{kind} {v.name}.{t.name} is {t.type}")
    if not isinstance(spec.rules, RuleGrid):
        raise ExportError("the thesis notation holds a full rule grid only; this FIS has explicit rules "
                          "(NOT, 'any', OR or weights cannot be written)")


def grid_indices(spec: FisSpec) -> list[list[int]]:
    """Rule grid as 0-based indices, one list per output."""
    assert isinstance(spec.rules, RuleGrid)
    grid = spec.rules.grid if isinstance(spec.rules.grid, dict) else {spec.outputs[0].name: spec.rules.grid}
    return [[-1 if (isinstance(c, str) and c.lower() == "none") or c == -1 else term_index(o, c)
             for c in grid[o.name]] for o in spec.outputs]


def to_string(spec: FisSpec) -> str:
    """The bare thesis string of a Mamdani tri/trap FIS with grid rules."""
    _check_expressible(spec)

    def var(v) -> str:
        return " ".join("(" + ", ".join(format_number(p) for p in t.params) + ")" for t in v.terms)

    ins = " ; ".join(var(v) for v in spec.inputs)
    outs = " ; ".join(var(v) for v in spec.outputs)
    rules = " ".join("[" + ", ".join(str(i) for i in idx) + "]" for idx in grid_indices(spec))
    return f"{ins} | {outs} {rules}"


def header(spec: FisSpec, source_spec: str | None = None, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Header mapping for a ``.fis`` file: everything the bare string cannot carry."""
    dumped = spec.model_dump(by_alias=True)
    h: dict[str, Any] = {HEADER_MAGIC: 1, "name": spec.name}
    if source_spec:
        h["spec"] = source_spec
    h["inputs"] = [{"name": v.name, "range": list(v.range), "terms": v.labels} for v in spec.inputs]
    h["outputs"] = [{"name": v.name, "range": list(v.range), "terms": v.labels,
                     **({"default": v.default} if v.default is not None else {})} for v in spec.outputs]
    h["operators"] = {k: dumped[k] for k in _OPERATOR_KEYS}
    if extra:
        h.update(extra)
    return h


def to_file_text(spec: FisSpec, source_spec: str | None = None, extra: dict[str, Any] | None = None) -> str:
    """A ``.fis`` file: ``#`` header lines (YAML) then the thesis string."""
    _check_expressible(spec)
    text = yaml.safe_dump(header(spec, source_spec, extra), sort_keys=False, default_flow_style=None, width=1000)
    lines = ["# " + line for line in text.rstrip("\n").splitlines()]
    return "\n".join(lines) + "\n" + to_string(spec) + "\n"


# ---------------------------------------------------------------------------------------------- parse

_TOKEN = re.compile(r"\s*(?:(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)|(?P<sym>[()\[\],;|]))")


class _Lexer:
    def __init__(self, text: str, source: str, line_offset: int):
        self.text, self.source, self.line_offset = text, source, line_offset
        self.tokens: list[tuple[str, str, int]] = []
        pos = 0
        while True:
            m = _TOKEN.match(text, pos)
            if not m or m.end() == pos:
                rest = text[pos:]
                if rest.strip() == "":
                    break
                col = pos + (len(rest) - len(rest.lstrip()))
                self._fail(col, f"unexpected character {text[col]!r}")
            kind = "num" if m.group("num") is not None else "sym"
            self.tokens.append((kind, m.group(kind), m.start(kind)))
            pos = m.end()
        self.i = 0

    def _fail(self, col: int, msg: str) -> None:
        line = self.text.count("\n", 0, col) + 1 + self.line_offset
        line_start = self.text.rfind("\n", 0, col) + 1
        raise ParseError(f"{self.source}:{line}: column {col - line_start + 1}: {msg}")

    def peek(self) -> tuple[str, str, int] | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def expect(self, what: str, value: str | None = None) -> tuple[str, str, int]:
        tok = self.peek()
        if tok is None or tok[0] != what or (value is not None and tok[1] != value):
            wanted = repr(value) if value else "a number"
            found = "end of input" if tok is None else repr(tok[1])
            self._fail(tok[2] if tok else len(self.text.rstrip()), f"expected {wanted}, found {found}")
        self.i += 1
        return tok  # type: ignore[return-value]

    def at(self, value: str) -> bool:
        tok = self.peek()
        return tok is not None and tok[0] == "sym" and tok[1] == value


def _parse_variables(lx: _Lexer) -> list[list[tuple[list[float], int]]]:
    variables: list[list[tuple[list[float], int]]] = [[]]
    while True:
        if lx.at("("):
            start = lx.expect("sym", "(")[2]
            nums = [float(lx.expect("num")[1])]
            while lx.at(","):
                lx.expect("sym", ",")
                nums.append(float(lx.expect("num")[1]))
            lx.expect("sym", ")")
            if len(nums) not in (3, 4):
                lx._fail(start, f"a membership function has 3 (triangle) or 4 (trapezoid) points, got {len(nums)}")
            if any(a > b for a, b in zip(nums, nums[1:])):
                lx._fail(start, f"membership function points must be sorted, got {nums}")
            variables[-1].append((nums, start))
        elif lx.at(";"):
            tok = lx.expect("sym", ";")
            if not variables[-1]:
                lx._fail(tok[2], "expected '(' before ';' (a variable needs at least one MF)")
            variables.append([])
        else:
            break
    if not variables[-1]:
        tok = lx.peek()
        lx._fail(tok[2] if tok else len(lx.text.rstrip()),
                 f"expected '(', found {'end of input' if tok is None else repr(tok[1])}")
    return variables


def _parse_rules(lx: _Lexer) -> list[tuple[list[int], int]]:
    lists = []
    while lx.at("["):
        start = lx.expect("sym", "[")[2]
        idx: list[int] = []
        if not lx.at("]"):
            while True:
                tok = lx.expect("num")
                v = float(tok[1])
                if not v.is_integer():
                    lx._fail(tok[2], f"rule entries are integer MF indices, got {tok[1]}")
                idx.append(int(v))
                if lx.at(","):
                    lx.expect("sym", ",")
                    continue
                break
        lx.expect("sym", "]")
        lists.append((idx, start))
    if not lists:
        tok = lx.peek()
        lx._fail(tok[2] if tok else len(lx.text.rstrip()),
                 f"expected '[' (the rule base), found {'end of input' if tok is None else repr(tok[1])}")
    return lists


def _split_header(text: str) -> tuple[str, str, int]:
    lines = text.splitlines(keepends=True)
    n = 0
    while n < len(lines) and (lines[n].lstrip().startswith("#") or not lines[n].strip()):
        n += 1
    head = "".join(ln.lstrip()[1:].removeprefix(" ") if ln.strip() else "\n" for ln in lines[:n])
    return head, "".join(lines[n:]), n


def from_string(text: str, source: str = "<string>") -> FisSpec:
    """Parse a thesis string, optionally preceded by a ``#`` YAML header, into a validated FisSpec."""
    if text.lstrip().startswith("[System]"):
        raise ParseError(f"{source}: this is a MATLAB/Octave .fis file ([System] section), not the thesis notation")
    head_text, body, offset = _split_header(text)
    head: dict[str, Any] = {}
    if head_text.strip():
        data, _ = loads_yaml(head_text, source)
        if not isinstance(data, dict):
            raise ParseError(f"{source}:1: the '#' header must be a YAML mapping")
        head = data
    lx = _Lexer(body, source, offset)
    ins = _parse_variables(lx)
    lx.expect("sym", "|")
    outs = _parse_variables(lx)
    rules = _parse_rules(lx)
    extra = lx.peek()
    if extra is not None:
        lx._fail(extra[2], f"unexpected {extra[1]!r} after the rule base")
    if len(rules) != len(outs):
        lx._fail(rules[-1][1], f"expected one rule list per output ({len(outs)}), got {len(rules)}")
    n_cells = math.prod(len(v) for v in ins)
    for idx, pos in rules:
        if len(idx) != n_cells:
            lx._fail(pos, f"rule list needs {n_cells} entries (one per input-grid cell), got {len(idx)}")
    for (idx, pos), out in zip(rules, outs):
        for v in idx:
            if not -1 <= v < len(out):
                lx._fail(pos, f"rule index {v} out of range: this output has {len(out)} MFs (0..{len(out) - 1}, -1 = none)")
    return _build_spec(head, ins, outs, [r for r, _ in rules], source)


def _build_spec(head: dict[str, Any], ins, outs, rules, source: str) -> FisSpec:
    def variables(parsed, meta, prefix):
        meta = meta or []
        key = f"{prefix}puts"
        if not isinstance(meta, list) or not all(isinstance(m, dict) for m in meta):
            raise SpecError(f"{source}: header {key}: expected a list of {{name, range, terms}} mappings, "
                            f"got {str(meta)[:80]}")
        for i, m in enumerate(meta):
            terms = m.get("terms")
            if terms is not None and not (isinstance(terms, list) and all(isinstance(t, str) for t in terms)):
                raise SpecError(f"{source}: header {key}[{i}].terms: expected a list of term names, "
                                f"got {str(terms)[:80]}")
        if meta and len(meta) != len(parsed):
            raise SpecError(f"{source}: header lists {len(meta)} {prefix}puts, the string has {len(parsed)}")
        out = []
        for i, mfs in enumerate(parsed):
            m = meta[i] if meta else {}
            labels = m.get("terms") or [f"mf{j + 1}" for j in range(len(mfs))]
            if len(labels) != len(mfs):
                raise SpecError(f"{source}: header names {len(labels)} terms for {prefix}put {i + 1}, the string has {len(mfs)}")
            lo = min(p[0] for p, _ in mfs)
            hi = max(p[-1] for p, _ in mfs)
            var = {"name": m.get("name", f"{prefix}{i + 1}"), "range": m.get("range", [lo, hi]),
                   "terms": [{"name": lab, "type": "tri" if len(p) == 3 else "trap", "params": p}
                             for lab, (p, _) in zip(labels, mfs)]}
            if "default" in m:
                var["default"] = m["default"]
            out.append(var)
        return out

    inputs = variables(ins, head.get("inputs"), "in")
    outputs = variables(outs, head.get("outputs"), "out")
    data: dict[str, Any] = {"name": head.get("name", "fis"), **(head.get("operators") or {}),
                            "inputs": inputs, "outputs": outputs,
                            "rules": {"grid": {o["name"]: r for o, r in zip(outputs, rules)}}}
    return validate(FisSpec, data, LineMap(source))


def read_header(text: str) -> dict[str, Any]:
    """The ``#`` header mapping of a ``.fis`` file ({} when there is none)."""
    head_text, _, _ = _split_header(text)
    if not head_text.strip():
        return {}
    data, _ = loads_yaml(head_text, "<header>")
    return data if isinstance(data, dict) else {}
