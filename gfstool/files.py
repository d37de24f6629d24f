"""Reading and writing files the way every gfstool command does: errors as SpecError naming the path, and
writes that are never half done (a temporary file in the same directory, fsync, then an atomic rename)."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator

from gfstool.errors import SpecError


def read_text(path: str | os.PathLike[str], what: str = "file") -> str:
    """UTF-8 text of ``path``; a missing, unreadable or non-text file is a SpecError naming it."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise SpecError(f"{p}: is a directory, expected a {what}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{p}: cannot read: {exc}") from None


def _fsync_dir(directory: Path) -> None:
    try:  # make the rename itself durable
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass


@contextlib.contextmanager
def atomic_target(path: str | os.PathLike[str], suffix: str = "", make_parents: bool = True) -> Iterator[str]:
    """Yield a temporary path beside ``path``; when the block succeeds it replaces ``path`` atomically, when it
    fails the temporary file is removed and ``path`` is untouched. ``make_parents`` creates missing directories."""
    p = Path(path)
    if make_parents:
        p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=suffix or ".tmp", dir=p.parent)
    os.close(fd)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, p)
        tmp = ""
        _fsync_dir(p.parent)
    finally:
        if tmp and os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path: str | os.PathLike[str], text: str, make_parents: bool = True) -> None:
    """Write ``text`` to ``path`` atomically (readers see the old file or the new one, never a partial one)."""
    with atomic_target(path, make_parents=make_parents) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
