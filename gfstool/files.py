"""Reading and writing files the way every gfstool command does: errors as SpecError naming the path, and
writes that are never half done (a temporary file in the same directory, fsync, then an atomic rename), whose
files get the mode the user's umask gives, and whose failures (full disk, read-only directory) are one WriteError
naming the file, with the old file left as it was."""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
from pathlib import Path
from typing import Iterator

from gfstool.errors import GfsError, SpecError, WriteError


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


def _new_temp(directory: Path, name: str, suffix: str) -> str:
    """Create an empty file ``.<name>.<random><suffix>`` in ``directory``. It is created with mode 0o666 so that
    the kernel applies the user's umask (``tempfile.mkstemp`` would give 0600, which the rename then keeps)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        tmp = directory / f".{name}.{secrets.token_hex(6)}{suffix}"
        try:
            fd = os.open(tmp, flags, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return str(tmp)
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(directory))


def write_error(path: str | os.PathLike[str], exc: OSError) -> WriteError:
    """The one-line error for a failed write of ``path`` (the file itself is unchanged); keeps ``exc.errno``."""
    err = WriteError(f"{path}: cannot write: {exc.strerror or exc} (the file is unchanged)")
    err.errno = exc.errno
    return err


@contextlib.contextmanager
def atomic_target(path: str | os.PathLike[str], suffix: str = "", make_parents: bool = True) -> Iterator[str]:
    """Yield a temporary path beside ``path``; when the block succeeds it replaces ``path`` atomically, when it
    fails the temporary file is removed and ``path`` is untouched. ``make_parents`` creates missing directories.
    The new file gets the mode the umask gives. An OSError (full disk, read-only directory...) in here or in the
    block becomes a WriteError naming ``path``."""
    p = Path(path)
    tmp = ""
    try:
        if make_parents:
            p.parent.mkdir(parents=True, exist_ok=True)
        tmp = _new_temp(p.parent, p.name, suffix or ".tmp")
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, p)
        tmp = ""
        _fsync_dir(p.parent)
    except GfsError:
        raise
    except OSError as exc:
        raise write_error(p, exc) from None
    finally:
        if tmp:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def atomic_write_text(path: str | os.PathLike[str], text: str, make_parents: bool = True) -> None:
    """Write ``text`` to ``path`` atomically (readers see the old file or the new one, never a partial one)."""
    with atomic_target(path, make_parents=make_parents) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
