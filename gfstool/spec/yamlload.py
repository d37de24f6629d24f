"""YAML loading that remembers where every value came from.

``load_yaml(path)`` returns plain Python data plus a ``LineMap`` from field paths (tuples of keys and
indices) to 1-based line numbers, so that pydantic errors can be reported as ``file:line: a.b[2].c: msg``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from gfstool.errors import SpecError

PathKey = tuple[Any, ...]


@dataclass
class LineMap:
    """Field path -> line number (1-based) in ``source``.

    ``origins``: paths whose value came from a ``--set`` item (the set path, and the first key the item
    created) -> the item, so that errors there name ``--set ...`` rather than a line of the file;
    ``created``: the keys a ``--set`` item added to the file's data -> the item (see ``spec.overrides``)."""

    source: str
    lines: dict[PathKey, int] = field(default_factory=dict)
    origins: dict[PathKey, str] = field(default_factory=dict)
    created: dict[PathKey, str] = field(default_factory=dict)

    def origin_of(self, path: PathKey) -> tuple[PathKey, str] | None:
        """(path, ``--set`` item) of the longest prefix of ``path`` that a ``--set`` item gave, or None."""
        path = tuple(path)
        for n in range(len(path), 0, -1):
            if path[:n] in self.origins:
                return path[:n], self.origins[path[:n]]
        return None

    def line_of(self, path: PathKey) -> int | None:
        """Line of ``path`` or of its closest ancestor that has one."""
        path = tuple(path)
        while True:
            if path in self.lines:
                return self.lines[path]
            if not path:
                return None
            path = path[:-1]

    def where(self, path: PathKey) -> str:
        """``file:line`` of ``path`` (or the ``--set`` item that gave it)."""
        origin = self.origin_of(path)
        if origin is not None:
            return origin[1]
        line = self.line_of(path)
        return f"{self.source}:{line}" if line is not None else self.source


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 booleans: only true/false are booleans, so a term named Off, On, Yes or
    No stays a string (YAML 1.1 would turn the fan's ``Off`` into False)."""


_Loader.yaml_implicit_resolvers = {
    ch: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:bool"]
    for ch, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)


def _construct(loader: _Loader, node: yaml.Node, path: PathKey, lines: dict[PathKey, int]) -> Any:
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        loader.flatten_mapping(node)
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node, deep=True)
            if not isinstance(key, (str, int, float, bool)) or key is None:
                raise SpecError(f"{loader.name}:{key_node.start_mark.line + 1}: mapping keys must be scalars")
            if key in out:
                raise SpecError(f"{loader.name}:{key_node.start_mark.line + 1}: duplicate key {key!r}")
            lines[path + (key,)] = key_node.start_mark.line + 1
            out[key] = _construct(loader, value_node, path + (key,), lines)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_construct(loader, item, path + (i,), lines) for i, item in enumerate(node.value)]
    try:
        return loader.construct_object(node, deep=True)
    except (ValueError, OverflowError) as exc:  # e.g. 2001-13-45 read as a date, !!float x
        raise SpecError(f"{loader.name}:{node.start_mark.line + 1}: YAML error: {exc}") from None


def loads_yaml(text: str, source: str = "<string>") -> tuple[Any, LineMap]:
    """Parse YAML text. Returns (data, line map). Syntax errors become SpecError naming source:line."""
    try:
        loader = _Loader(text)  # checks every character at once
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1 if isinstance(exc.position, int) else "?"
        char = f"#x{exc.character:04x}" if isinstance(exc.character, int) else repr(exc.character)
        raise SpecError(f"{source}:{line}: YAML error: unacceptable character {char} (control characters "
                        "other than tab and newline are not allowed)") from None
    loader.name = source
    lines: dict[PathKey, int] = {}
    try:
        node = loader.get_single_node()
        data = None if node is None else _construct(loader, node, (), lines)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = f":{mark.line + 1}" if mark is not None else ""
        raise SpecError(f"{source}{line}: YAML syntax error: {exc.problem or exc}") from None
    except yaml.YAMLError as exc:
        raise SpecError(f"{source}: YAML error: {exc}") from None
    except SpecError:
        raise
    except (ValueError, OverflowError) as exc:  # PyYAML's own: "\U11000000" (chr), 2001-13-45 (date), !!float x
        raise SpecError(f"{source}:{loader.get_mark().line + 1}: YAML error: {exc}") from None
    except RecursionError:  # e.g. 20000 nested '[': the recursive composer / constructor run out of stack
        raise SpecError(f"{source}: YAML error: nested too deeply (more levels than the parser's recursion "
                        "limit allows)") from None
    finally:
        loader.dispose()
    return data, LineMap(source, lines)


def load_yaml(path: str | os.PathLike[str]) -> tuple[Any, LineMap]:
    """Read and parse a YAML file; a missing or unreadable file is a SpecError."""
    from gfstool.files import read_text

    p = Path(path)
    text = read_text(p, "YAML file")
    return loads_yaml(text, str(p))
