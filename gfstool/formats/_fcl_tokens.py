"""The FCL token reader (``gfstool.formats.fcl``'s lexer): comments cut out (a ``gfstool:`` comment's settings
parsed into ``data``), then ``:=``, ``..``, numbers, identifiers and single symbols, each with its line number;
``_Tokens`` is the cursor the grammar (``gfstool.formats._fcl_read``) reads them with."""

from __future__ import annotations

import re
from typing import Any

from gfstool.errors import ParseError
from gfstool.formats._common import meta_parse

_TOKEN = re.compile(r"\s*(?:(:=)|(\.\.)|([-+]?(?:\d+(?:\.(?!\.)\d*)?|\.\d+)(?:[eE][-+]?\d+)?)|([A-Za-z_][A-Za-z0-9_]*)|(.))")
_COMMENT = re.compile(r"\(\*.*?\*\)|/\*.*?\*/|//[^\n]*|#[^\n]*", re.S)


_OPENER = re.compile(r"\(\*|/\*|//|#")


def _comment_spans(text: str):
    """The (start, end) spans ``_COMMENT.finditer`` finds, in linear time: the regex rescans to the end of
    the text for every unclosed ``(*`` (quadratic: 8000 of them took 1.5 s); once no closer is found, no
    later opener of that kind can close either."""
    closers = {"(*": "*)", "/*": "*/"}
    can_close = {"(*": True, "/*": True}
    pos = 0
    while (m := _OPENER.search(text, pos)) is not None:
        tok, start = m.group(), m.start()
        if tok in closers:
            end = text.find(closers[tok], start + 2) if can_close[tok] else -1
            if end < 0:
                can_close[tok] = False
                pos = start + 1
                continue
            yield start, end + 2
            pos = end + 2
        else:
            end = text.find("\n", start)
            end = len(text) if end < 0 else end
            yield start, end
            pos = end


class _Tokens:
    def __init__(self, text: str, source: str, data: dict[str, Any]):
        self.source = source
        toks: list[tuple[str, str, int]] = []

        pieces, last, line = [], 0, 1
        for start, end in _comment_spans(text):
            body = text[start:end]
            line += text.count("\n", last, start)
            pieces += [text[last:start], re.sub(r"[^\n]", " ", body)]
            inner = body[2:-2] if body.startswith(("(*", "/*")) else body.lstrip("/#")
            meta_parse(inner, source, line, data)
            line += body.count("\n")
            last = end
        clean = "".join(pieces) + text[last:]
        for n, line in enumerate(clean.split("\n"), 1):
            pos = 0
            while pos < len(line):
                m = _TOKEN.match(line, pos)
                if not m or m.end() == pos:
                    break
                pos = m.end()
                kind = ("sym" if m.group(1) or m.group(2) or m.group(5) else "num" if m.group(3) else "id")
                value = m.group(1) or m.group(2) or m.group(3) or m.group(4) or m.group(5)
                if value.strip():
                    toks.append((kind, value, n))
        self.toks = toks
        self.i = 0

    def peek(self, k: int = 0) -> tuple[str, str, int]:
        j = self.i + k
        return self.toks[j] if j < len(self.toks) else ("eof", "<end of file>", self.toks[-1][2] if self.toks else 1)

    def line(self) -> int:
        return self.peek()[2]

    def is_kw(self, word: str, k: int = 0) -> bool:
        kind, value, _ = self.peek(k)
        return kind == "id" and value.upper() == word

    def next(self) -> tuple[str, str, int]:
        t = self.peek()
        self.i += 1
        return t

    def fail(self, expected: str) -> ParseError:
        kind, value, line = self.peek()
        return ParseError(f"{self.source}:{line}: expected {expected}, got {value!r}")

    def kw(self, word: str) -> int:
        if not self.is_kw(word):
            raise self.fail(word)
        return self.next()[2]

    def sym(self, s: str) -> None:
        if self.peek()[1] != s:
            raise self.fail(repr(s))
        self.next()

    def opt_sym(self, s: str) -> bool:
        if self.peek()[1] == s:
            self.next()
            return True
        return False

    def ident(self, what: str) -> str:
        kind, value, _ = self.peek()
        if kind != "id":
            raise self.fail(what)
        self.next()
        return value

    def number(self, what: str) -> float:
        kind, value, _ = self.peek()
        if kind != "num":
            raise self.fail(what)
        self.next()
        return float(value)

    def range(self) -> list[float]:
        self.kw("RANGE")
        self.sym(":=")
        self.sym("(")
        lo = self.number("the range minimum")
        self.sym("..")
        hi = self.number("the range maximum")
        self.sym(")")
        self.opt_sym(";")
        return [lo, hi]
