"""docs/internals.md matches the code: every module, class, function, file and directory it names in backticks
exists (issue 11). A renamed or deleted name fails here with the stale token and what was looked for.

What is checked, per backticked span (the leading code reference of the span):
- ``gfstool.a.b.C``: the longest importable module prefix, then attributes;
- a path (``gfstool/...``, ``tests/...``, ``docs/...``, ``mf_linear.py``, ``plants/templates/*.tmpl``): the file or
  directory exists (a relative one under ``gfstool/`` or anywhere in the package by its tail);
- ``Class.member`` / ``module.member`` (module = the tail of a gfstool module's dotted name): the class or
  module is defined in gfstool (or the tests' shared helpers) and has the member;
- a CamelCase or UPPER_CASE name and a called ``name(...)``: defined somewhere in gfstool or the tests' shared
  helpers (a def, class or assignment), or a builtin.
Words of the documented formats (run.json keys, YAML fields, CLI flags) are not code and are not checked.
"""

from __future__ import annotations

import ast
import builtins
import importlib
import re
from functools import lru_cache
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "internals.md"
NOT_CODE = {"NaN", "Infinity", "FIS", "DIR", "STATE", "SIGKILL"}  # JSON words and placeholders of the prose
REF = re.compile(r"[A-Za-z_][\w.]*")


def spans(text: str) -> list[str]:
    """The inline code spans of a markdown text (they may cross a line break; ``\\|`` is a table's pipe)."""
    return [s.replace("\\|", "|").strip() for s in re.findall(r"`([^`]+)`", text.replace("``", ""))]


@lru_cache(maxsize=None)
def index() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(name -> modules defining it at any level, "module:Class" -> its members, instance attributes included),
    over gfstool/ and the tests' shared helpers."""
    names: dict[str, set[str]] = {}
    members: dict[str, set[str]] = {}
    files = [*REPO.joinpath("gfstool").rglob("*.py"), *REPO.joinpath("tests").rglob("*.py")]
    for f in files:
        mod = ".".join(f.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__")
        for node in ast.walk(ast.parse(f.read_text())):
            found: list[str] = []
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                found = [node.name]
            elif isinstance(node, ast.Assign):
                found = [t.id for t in node.targets if isinstance(t, ast.Name)]
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                found = [node.target.id]
            for n in found:
                names.setdefault(n, set()).add(mod)
            if isinstance(node, ast.ClassDef):
                own = members.setdefault(f"{mod}:{node.name}", set())
                for sub in ast.walk(node):
                    if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                        own.add(sub.name)
                    elif isinstance(sub, ast.AnnAssign) and isinstance(sub.target, ast.Name):
                        own.add(sub.target.id)
                    elif isinstance(sub, ast.Assign):
                        own.update(t.id for t in sub.targets if isinstance(t, ast.Name))
                    elif isinstance(sub, ast.Attribute) and isinstance(sub.value, ast.Name) \
                            and sub.value.id == "self" and isinstance(sub.ctx, ast.Store):
                        own.add(sub.attr)
    return names, members


def resolve_dotted(ref: str) -> str | None:
    """None if ``gfstool.x.y.Z`` resolves, else what is missing."""
    parts = ref.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ModuleNotFoundError:
            continue
        for i, p in enumerate(parts[k:], k):
            if not hasattr(obj, p):
                return f"{'.'.join(parts[:i])} has no {p!r}"
            obj = getattr(obj, p)
        return None
    return f"no module {parts[0]!r}"


def resolve_path(ref: str) -> str | None:
    roots = ("gfstool/", "tests/", "docs/", "bench/", "specs/", "examples/", "scripts/")
    cands = [REPO] if ref.startswith(roots) else [REPO / "gfstool", *REPO.joinpath("gfstool").rglob("*/")]
    for base in cands:
        if any(base.glob(ref.rstrip("/"))):
            return None
    return f"no file or directory {ref!r}"


def resolve_member(head: str, member: str) -> str | None:
    names, members = index()
    classes = [k for k in members if k.endswith(f":{head}")]
    if classes:
        if any(member in members[k] for k in classes):
            return None
        for k in classes:  # inherited members (a base class elsewhere): ask the class itself
            mod, cls = k.split(":")
            obj = getattr(importlib.import_module(mod), cls, None)
            fields = getattr(obj, "model_fields", {}) or getattr(obj, "__dataclass_fields__", {})
            if obj is not None and (hasattr(obj, member) or member in fields):
                return None
        return f"class {head} has no member {member!r}"
    mods = [m for m in {m for ms in names.values() for m in ms} if m == head or m.endswith("." + head)]
    if not mods:
        return f"{head!r} is neither a class nor a module of gfstool"
    if any(member in names and m in names[member] for m in mods):
        return None
    return f"module {head} ({', '.join(sorted(mods))}) has no {member!r}"


def check(span: str) -> str | None:
    """None when the code reference ``span`` names something that exists, else why not."""
    if "<" in span or " = " in span or span.startswith(("-", "{", "[", '"')):
        return None  # placeholders (``violation.<name>``), formulas, flags and literals
    if re.match(r"^[\w./*-]+$", span) and ("/" in span or span.endswith((".py", ".tmpl"))):
        top = span.split("/")[0]
        package_dir = REPO.joinpath("gfstool", top).is_dir() or top == "gfstool"
        roots = ("tests", "docs", "bench", "specs", "examples", "scripts")
        if package_dir or top in roots or span.endswith((".py", ".tmpl")):
            return resolve_path(span)
        return None  # a file of the run directory (``figures/``, ``pareto/member-NN.fis``)
    m = REF.match(span)
    if m is None:
        return None
    ref, rest = m.group(0).rstrip("."), span[m.end():]
    names, _ = index()
    if ref.startswith("gfstool."):
        return resolve_dotted(ref)
    if "." in ref:
        head, *tail = ref.split(".")
        if "/" in span or re.fullmatch(r"[\w.-]+\.(json|csv|fis|yaml|md|lock)", span) or not head:
            return None  # a file name of the run directory, a dotted YAML or CLI path
        if head[0].isupper() or any(m == head or m.endswith("." + head) for ms in names.values() for m in ms):
            return resolve_member(".".join([head, *tail[:-1]]) if len(tail) > 1 else head, tail[-1])
        return None  # a YAML path (``controller.type``, ``sim.method``)
    called = rest.lstrip().startswith("(")
    if ref in NOT_CODE or len(ref) < 2 or not (ref[0].isupper() or called):
        return None
    if ref in names or hasattr(builtins, ref):
        return None
    return f"{ref!r} is not defined in gfstool (nor the tests' helpers)"


def test_every_code_reference_of_internals_md_exists():
    bad = [f"`{s}`: {why}" for s in dict.fromkeys(spans(DOC.read_text())) if (why := check(s))]
    assert not bad, "docs/internals.md names what the code does not have:\n" + "\n".join(bad)


@pytest.mark.parametrize("span, stale", [
    ("gfstool.problem", True), ("gfstool.cases.base.EvalResult", True), ("decode_fis(x)", True),
    ("gfstool/cases/nowhere.py", True), ("Genome.decode_fis(X)", True), ("registry.NO_SUCH", True),
    ("gfstool.cases.base.Case", False), ("Genome.decode(X (P, G)) -> FisParams", False), ("mf_linear.py", False),
    ("registry.CODES", False), ("plants/templates/*.tmpl", False), ("run.json", False), ("violation.<name>", False),
    ("figures/", False), ("genome.compiled", True), ("Genome.compiled", False), ("sim/nowhere.py", True),
])
def test_the_checker_catches_the_stale_names_issue_11_found(span, stale):
    """The three names issue 11 found stale (``gfstool.problem``, ``EvalResult``, ``decode_fis``) and their
    kinds fail; live names of each kind pass."""
    assert (check(span) is not None) == stale, check(span)
