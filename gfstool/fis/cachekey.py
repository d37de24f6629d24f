"""Numba's disk cache keyed by the FIS kernel's sources too, not only by each function's own file.

Numba stamps a cached function with its own source file's mtime and size. A compiled loop that inlines
``gfstool.fis.fast`` code (the F-4 loop, the landing kernel, the ode kernels, the closed-loop batch kernel)
keeps that code in its own cache file, so after an edit of ``fis/fast.py`` (or of any ``fis/fast_*.py`` module
of the kernel) numba would load the old machine code. ``install()`` puts
locators in front of numba's own (one per kind numba has, each its subclass) that add a hash of the contents
of the dependency files to the stamp of every function that depends on them: a file inside the dependency
package, or a file that imports from it (a property of the file, the same in every process whatever the
import order; for a function whose code was renamed into another file, the file of its globals too). Any other
function keeps numba's own stamp.

``DEPENDENCIES`` maps a package name to its source directory (every ``*.py`` in it is hashed once per
process). gfstool's entries: ``gfstool.fis`` and ``gfstool.sim`` (the closed-loop kernels inline the shared
steppers, controller block and monitors of ``sim/stepping.py``, ``ode_control.py``, ``ode_monitors.py`` ...: an
edit of one, or a ``git pull`` in an editable install, must not load the old machine code of another) and
``gfstool.cases.landing`` (its kernel inlines the steps of ``kernel_sensing``). If numba's cache internals are not where this expects them, it
does nothing (numba's behaviour: delete ``*.nbi`` / ``*.nbc`` by hand after an edit).
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

#: package name -> its source directory; a function depending on a package is stamped with its files' hash
DEPENDENCIES: dict[str, Path] = {"gfstool.fis": Path(__file__).resolve().parent,
                                  "gfstool.sim": Path(__file__).resolve().parent.parent / "sim",
                                  "gfstool.cases.landing": Path(__file__).resolve().parent.parent / "cases" / "landing"}
_HASHES: dict[str, str] = {}


def sources_hash(package: str) -> str:
    """A hash of the contents of every ``*.py`` file of ``package``'s directory (computed once per process)."""
    got = _HASHES.get(package)
    if got is None:
        h = hashlib.blake2b(digest_size=16)
        for f in sorted(DEPENDENCIES[package].glob("*.py")):
            h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
        got = _HASHES[package] = h.hexdigest()
    return got


_IMPORTS: dict[tuple[str, str], bool] = {}


def _imports(path: Path, package: str) -> bool:
    """Whether the source file imports from ``package`` at module level (an unindented ``import`` / ``from``
    line: an import inside a function may come after the module's kernels are decorated, in some processes
    only, and a stamp that differs between processes would make them overwrite each other's cache)."""
    key = (str(path), package)
    got = _IMPORTS.get(key)
    if got is None:
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            text = ""
        parent, _, leaf = package.rpartition(".")
        pats = [rf"^(from|import)\s+{re.escape(package)}(\.|\s|$)"]
        if parent:
            pats.append(rf"^from\s+{re.escape(parent)}\s+import\s+\(?([\w\s,]*,\s*)?{re.escape(leaf)}\b")
        got = _IMPORTS[key] = any(re.search(p, text, flags=re.MULTILINE) for p in pats)
    return got


def depends_on(py_file: str) -> tuple[str, ...]:
    """The packages of ``DEPENDENCIES`` that a function defined in ``py_file`` may inline code or constants
    of: the file is in the package's directory, or imports from the package."""
    path = Path(py_file).resolve()
    return tuple(p for p, root in DEPENDENCIES.items() if root in path.parents or _imports(path, p))


def function_depends_on(py_func, py_file: str) -> tuple[str, ...]:
    """``depends_on`` of a function: of its source file and, when its code was pointed at another file, of the
    file of its module globals (the closed-loop batch kernel's entry, ``gfstool.sim.phases.entry_for``, is
    ``gfstool/sim/driver.py``'s code renamed into a generated file that imports nothing of ``gfstool.fis``)."""
    deps = depends_on(py_file)
    home = getattr(py_func, "__globals__", {}).get("__file__")
    if home and Path(home).resolve() != Path(py_file).resolve():
        deps += tuple(p for p in depends_on(home) if p not in deps)
    return deps


def _keyed(base: type) -> type:
    """A subclass of numba's locator ``base`` that applies to dependent functions only and adds the hash of
    their dependencies to numba's stamp."""

    class Keyed(base):
        @classmethod
        def from_function(cls, py_func, py_file):
            deps = function_depends_on(py_func, py_file)
            if not deps:
                return None
            self = super().from_function(py_func, py_file)
            if self is not None:
                self._gfs_deps = deps
            return self

        def get_source_stamp(self):
            return (super().get_source_stamp(), tuple((p, sources_hash(p)) for p in self._gfs_deps))

    Keyed.__name__ = Keyed.__qualname__ = f"DependencyKeyed{base.__name__}"
    return Keyed


_INSTALLED: list[type] = []


def install() -> bool:
    """Put the dependency-keyed locators first in numba's list (once). False when numba's cache internals
    are not found (nothing changed)."""
    if _INSTALLED:
        return True
    try:
        from numba.core import caching
    except ImportError:
        return False
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    classes = getattr(impl, "_locator_classes", None)
    if not isinstance(classes, list) or not classes:
        return False
    _INSTALLED.extend(_keyed(base) for base in classes)
    classes[:0] = _INSTALLED
    return True
