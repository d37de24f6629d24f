"""Optional dependencies: one explicit check with one message naming the extra that installs the package.

Every import of a package from an extra in ``pyproject.toml`` (``dask``, ``moo``, ``report``, ``landing``) goes
through :func:`require`, so a missing package is always a ``MissingExtraError`` with the same one-line message and a
broken import elsewhere is never mistaken for one.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from gfstool.errors import MissingExtraError


def install_hint(extra: str) -> str:
    """The pip command that installs ``extra``."""
    return f"pip install 'gfstool[{extra}]'"


def require(module: str, extra: str, feature: str) -> ModuleType:
    """The imported ``module`` (dotted name), or MissingExtraError: ``<feature> needs the '<extra>' extra (<package>
    is not installed): pip install 'gfstool[<extra>]'``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        package = module.split(".")[0]
        raise MissingExtraError(f"{feature} needs the '{extra}' extra ({package} is not installed): "
                                f"{install_hint(extra)}") from exc


__all__ = ["install_hint", "require"]
