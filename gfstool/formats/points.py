"""CSV point files of ``gfstool eval --csv``: read the rows of inputs, write them back with the outputs.

Reading (``read_points``) is one numba pass over the file's bytes: lines end in ``\\n``, ``\\r\\n`` or ``\\r``;
a line of blanks and commas only, or whose first non-blank character is ``#``, is skipped; the first other
line is a header when one of its cells is not a number (it must then name the inputs, by identifier or
display name); cells are split at ``,``, blanks (space, tab) around them and one pair of ``"`` quotes are
dropped; a number is ``[+-]digits[.digits][e[+-]digits]`` (or ``inf``/``nan``, then refused as not finite),
converted exactly (``gfstool.formats.floats``: equal to Python's ``float``). A leading UTF-8 byte-order mark
is ignored. Errors are one line naming ``file:line`` and, for a cell, its column.

Writing (``csv_bytes``, ``json_bytes``) assembles the whole text in numba: each data line as the file wrote
it (without its surrounding blanks when the file had skipped lines, as gfstool always did), then every
output as Python's ``repr`` of the float64 (shortest text that reads back to the same number), the same
bytes the former ``",".join(..., repr(y))`` loop wrote.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numba as nb
import numpy as np

from gfstool.errors import SpecError
from gfstool.fis._jit import jit
from gfstool.formats.floats import BAD, SLOW, parse_cell, write_repr

SP, TAB, CR, LF, COMMA, QUOTE, HASH = 32, 9, 13, 10, 44, 34, 35
BOM = b"\xef\xbb\xbf"


@dataclass(frozen=True)
class Points:
    """Rows read from a point file: ``x (B, n_in)`` and where each row's text is in ``buf`` (for the echo):
    ``spans (B, 2)`` byte ranges, ``lines (B,)`` 1-based line numbers."""
    x: np.ndarray
    buf: np.ndarray
    spans: np.ndarray
    lines: np.ndarray

    def __len__(self) -> int:
        return len(self.x)

    def texts(self) -> list[str]:
        """Each row's text as it is echoed (for tests and small outputs)."""
        raw = self.buf.tobytes()
        return [raw[a:b].decode() for a, b in self.spans.tolist()]

    @classmethod
    def from_values(cls, x: np.ndarray) -> "Points":
        """Rows typed on the command line: their text is the numbers' ``repr``."""
        x = np.asarray(x, dtype=float)
        texts = [",".join(map(repr, row)) for row in x.tolist()]
        buf = np.frombuffer("\n".join(texts).encode(), dtype=np.uint8)
        ends = np.cumsum([len(t) + 1 for t in texts], dtype=np.int64) - 1
        spans = np.c_[ends - [len(t) for t in texts], ends]
        return cls(x, buf, spans, np.arange(1, len(x) + 1))


# ------------------------------------------------------------------------------------------------- scan
@jit
def _line_end(buf, i):
    """``(end of the line starting at i (its terminator excluded), start of the next line)``."""
    n = buf.shape[0]
    j = i
    while j < n and buf[j] != LF and buf[j] != CR:
        j += 1
    if j >= n:
        return j, n
    if buf[j] == CR and j + 1 < n and buf[j + 1] == LF:
        return j, j + 2
    return j, j + 1


@jit
def _strip(buf, a, b):
    while a < b and (buf[a] == SP or buf[a] == TAB):
        a += 1
    while b > a and (buf[b - 1] == SP or buf[b - 1] == TAB):
        b -= 1
    return a, b


@jit
def _trim(buf, a, b):
    """``buf[a:b]`` without surrounding blanks and one pair of quotes (then blanks inside them)."""
    a, b = _strip(buf, a, b)
    if b - a >= 2 and buf[a] == QUOTE and buf[b - 1] == QUOTE:
        a, b = _strip(buf, a + 1, b - 1)
    return a, b


@jit
def _skipped(buf, a, b):
    """Whether the line ``buf[a:b]`` is blank (blanks and commas only) or a ``#`` comment."""
    a, b = _strip(buf, a, b)
    if a < b and buf[a] == HASH:
        return True
    for j in range(a, b):
        if buf[j] != SP and buf[j] != TAB and buf[j] != COMMA:
            return False
    return True


@jit
def _first_line(buf, i, line):
    """The first line from byte ``i`` (number ``line``) that is not skipped: ``(start, end, next, its number,
    whether a line was skipped)``; start = -1 when there is none."""
    n = buf.shape[0]
    skipped = False
    while i < n:
        e, nxt = _line_end(buf, i)
        if not _skipped(buf, i, e):
            return i, e, nxt, line, skipped
        skipped = True
        i, line = nxt, line + 1
    return -1, -1, n, line, skipped


@jit
def _all_numbers(buf, a, b):
    """Whether every cell of the line ``buf[a:b]`` is a number (else it is a header)."""
    i = a
    while True:
        j = i
        while j < b and buf[j] != COMMA:
            j += 1
        ca, cb = _trim(buf, i, j)
        if parse_cell(buf, ca, cb)[1] == BAD:
            return False
        if j >= b:
            return True
        i = j + 1


@nb.njit(cache=True, error_model="numpy")
def _scan(buf, i, line, x, spans, lines, slow, err):
    """Rows from byte ``i`` (line number ``line``) into ``x (cap, n_in)``, ``spans (cap, 4)`` (raw and trimmed
    byte ranges), ``lines``, ``slow`` (1: a cell for ``float``). Stops at the first bad line: ``err`` =
    (line, kind 1 count / 2 not a number, cells or cell index, the line's first byte). Returns ``(rows, a line
    was skipped)``."""
    n = buf.shape[0]
    n_in = x.shape[1]
    r = 0
    skipped = False
    while i < n:
        e, nxt = _line_end(buf, i)
        if _skipped(buf, i, e):
            skipped = True
            i, line = nxt, line + 1
            continue
        k = 0
        bad = -1
        a = i
        while True:
            j = a
            while j < e and buf[j] != COMMA:
                j += 1
            if k < n_in and bad < 0:
                ca, cb = _trim(buf, a, j)
                v, st = parse_cell(buf, ca, cb)
                if st == BAD:
                    bad = k
                x[r, k] = v
                if st == SLOW:
                    slow[r] = 1
            k += 1
            if j >= e:
                break
            a = j + 1
        if k != n_in or bad >= 0:  # a wrong count is named before a bad cell, as before
            err[0], err[1], err[2], err[3] = line, 1 if k != n_in else 2, k if k != n_in else bad, i
            return r, skipped
        ta, tb = _trim(buf, i, e)
        spans[r, 0], spans[r, 1], spans[r, 2], spans[r, 3] = i, e, ta, tb
        lines[r] = line
        r += 1
        i, line = nxt, line + 1
    return r, skipped


# ------------------------------------------------------------------------------------------------- read
def _cells(text: str) -> list[tuple[int, str]]:
    """``(1-based column, cell text)`` of a line, cells trimmed and unquoted as ``_scan`` does."""
    out, col = [], 1
    for raw in text.split(","):
        cell = raw.strip(" \t")
        lead = len(raw) - len(raw.lstrip(" \t"))
        if len(cell) >= 2 and cell[0] == cell[-1] == '"':
            inner = cell[1:-1]
            lead += 1 + len(inner) - len(inner.lstrip(" \t"))
            cell = inner.strip(" \t")
        out.append((col + lead, cell))
        col += len(raw) + 1
    return out


def _show(cell: str) -> str:
    return repr(cell if len(cell) <= 40 else cell[:40] + "...")


def _read_bytes(path: str) -> bytes:
    p = Path(path)
    try:
        data = p.read_bytes()
        data.decode("utf-8")  # a file that is not UTF-8 text is refused as before
    except FileNotFoundError:
        raise SpecError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise SpecError(f"{p}: is a directory, expected a file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{p}: cannot read: {exc}") from None
    return data


def read_points(path: str, n_in: int, names: list[str], labels: list[str] | None = None) -> Points:
    """The rows of a CSV point file (module docstring). Errors name ``path:line`` (and the cell's column)."""
    data = _read_bytes(path)
    start = len(BOM) if data.startswith(BOM) else 0
    buf = np.frombuffer(data, dtype=np.uint8)
    a, b, nxt, line, skipped = _first_line(buf, start, 1)
    header = False
    if a >= 0 and not _all_numbers(buf, a, b):
        cells = [c for _, c in _cells(data[a:b].decode())]
        if cells != names and cells != (labels or names):
            raise SpecError(f"{path}:{line}: header {cells} does not match the FIS inputs {names}")
        header, start, line = True, nxt, line + 1
    cap = int(np.count_nonzero(buf == LF) + np.count_nonzero(buf == CR)) + 1
    x = np.empty((cap, n_in))
    spans = np.empty((cap, 4), dtype=np.int64)
    lines = np.empty(cap, dtype=np.int64)
    slow = np.zeros(cap, dtype=np.uint8)
    err = np.zeros(4, dtype=np.int64)
    r, skipped_rows = _scan(buf, start, line, x, spans, lines, slow, err)
    if err[0]:
        _raise_bad_line(path, data, *map(int, err), n_in, names)
    if r == 0:
        raise SpecError(f"{path}: no rows" + (" after the header" if header else ""))
    x, spans, lines = x[:r], spans[:r], lines[:r]
    for k in np.flatnonzero(slow[:r]).tolist():  # inf/nan, > 19 digits, subnormal: Python's float
        text = data[spans[k, 0]:spans[k, 1]].decode()
        x[k] = [float(c) for _, c in _cells(text)]
    bad = ~np.isfinite(x).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        cells = _cells(data[spans[k, 0]:spans[k, 1]].decode())
        j = int(np.argmax(~np.isfinite(x[k])))
        raise SpecError(f"{path}:{lines[k]}: inputs must be finite numbers: column {cells[j][0]} "
                        f"(input {names[j]}) is {_show(cells[j][1])}")
    strip = skipped or skipped_rows  # as before: a file with blank lines has its rows echoed trimmed
    return Points(x, buf, np.ascontiguousarray(spans[:, 2:] if strip else spans[:, :2]), lines)


def _raise_bad_line(path: str, data: bytes, line: int, kind: int, k: int, start: int, n_in: int,
                    names: list[str]) -> None:
    """The error for the bad line ``line`` that starts at byte ``start`` (``_scan``'s ``err``)."""
    if kind == 1:
        raise SpecError(f"{path}:{line}: expected {n_in} values (inputs {', '.join(names)}), got {k}")
    text = data[start:_line_end(np.frombuffer(data, dtype=np.uint8), start)[0]].decode()
    col, cell = _cells(text)[k]
    raise SpecError(f"{path}:{line}: not a number at column {col} (input {names[k]}): {_show(cell)}")


# ------------------------------------------------------------------------------------------------ write
@nb.njit(cache=True)
def _csv_rows(buf, spans, ybits, out, pos):
    """Each row's text, then ``,repr(y)`` per output and a newline, into ``out`` from ``pos``."""
    for r in range(spans.shape[0]):
        a, b = spans[r, 0], spans[r, 1]
        out[pos:pos + b - a] = buf[a:b]
        pos += b - a
        for o in range(ybits.shape[1]):
            out[pos] = COMMA
            pos = write_repr(ybits[r, o], out, pos + 1)
        out[pos] = LF
        pos += 1
    return pos


def csv_bytes(names: list[str], outs: list[str], pts: Points, y: np.ndarray) -> memoryview:
    """The CSV ``gfstool eval`` prints: a header of the inputs and outputs, then every row."""
    head = (",".join(names + outs) + "\n").encode()
    ybits = np.ascontiguousarray(y, dtype=float).view(np.uint64)
    size = len(head) + int((pts.spans[:, 1] - pts.spans[:, 0]).sum()) + len(pts) * (25 * y.shape[1] + 1)
    out = np.empty(size, dtype=np.uint8)
    out[:len(head)] = np.frombuffer(head, dtype=np.uint8)
    end = _csv_rows(pts.buf, pts.spans, ybits, out, len(head))
    return memoryview(out[:end])


@nb.njit(cache=True)
def _json_rows(keys, key_ends, vbits, out, pos):
    """The ``rows`` objects of ``json_bytes`` (indent 2, the layout of ``json.dumps``), comma-separated."""
    for r in range(vbits.shape[0]):
        if r:
            out[pos] = COMMA
            out[pos + 1] = LF
            pos += 2
        for ch in (32, 32, 32, 32, 123, 10):  # "    {\n"
            out[pos] = ch
            pos += 1
        a = 0
        for c in range(vbits.shape[1]):
            for _ in range(6):
                out[pos] = SP
                pos += 1
            out[pos:pos + key_ends[c] - a] = keys[a:key_ends[c]]
            pos += key_ends[c] - a
            a = key_ends[c]
            pos = write_repr(vbits[r, c], out, pos)
            if c + 1 < vbits.shape[1]:
                out[pos] = COMMA
                pos += 1
            out[pos] = LF
            pos += 1
        for ch in (32, 32, 32, 32, 125):  # "    }"
            out[pos] = ch
            pos += 1
    return pos


def json_bytes(names: list[str], outs: list[str], x: np.ndarray, y: np.ndarray,
               n_empty: int) -> bytes | memoryview:
    """``json_text({"inputs", "outputs", "rows": [{name: value}], "no_rule_fired"})`` as ``gfstool eval`` printed
    it, assembled in numba; a non-finite value or a name shared by an input and an output (one key in the
    row object) takes the ``json_text`` path itself."""
    from gfstool.rundir import json_text

    if len(set(names + outs)) < len(names + outs) or not np.isfinite(y).all() or not np.isfinite(x).all():
        rows = [{**dict(zip(names, xi)), **dict(zip(outs, yi))} for xi, yi in zip(x.tolist(), y.tolist())]
        return json_text({"inputs": names, "outputs": outs, "rows": rows, "no_rule_fired": n_empty}).encode()
    empty = json_text({"inputs": names, "outputs": outs, "rows": [], "no_rule_fired": n_empty})
    head, tail = empty.split('"rows": []', 1)
    head = (head + '"rows": [\n').encode()
    tail = ("\n  ]" + tail).encode()
    keys = [(json.dumps(k) + ": ").encode() for k in names + outs]
    vbits = np.ascontiguousarray(np.hstack([x, y]), dtype=float).view(np.uint64)
    size = len(head) + len(tail) + len(x) * (12 + sum(len(k) + 32 for k in keys))
    out = np.empty(size, dtype=np.uint8)
    out[:len(head)] = np.frombuffer(head, dtype=np.uint8)
    key_buf = np.frombuffer(b"".join(keys), dtype=np.uint8)
    key_ends = np.cumsum([len(k) for k in keys]).astype(np.int64)
    end = _json_rows(key_buf, key_ends, vbits, out, len(head))
    out[end:end + len(tail)] = np.frombuffer(tail, dtype=np.uint8)
    return memoryview(out[:end + len(tail)])


__all__ = ["Points", "read_points", "csv_bytes", "json_bytes"]
