"""Loading a FIS from any file the CLI accepts: a spec YAML (with a ``fis:`` section or a bare FIS), a thesis
``.fis`` file (with or without header), or an interchange format; ``gfstool.formats`` decides which reader
reads it. ``fis_from_yaml`` / ``fis_to_yaml`` are the YAML format's reader and writer."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gfstool.errors import SpecError
from gfstool.files import read_text
from gfstool.formats import thesis
from gfstool.formats.yamlspec import fis_to_yaml  # noqa: F401 - the YAML writer, used by tune and import
from gfstool.formats.yamlspec import from_string as fis_from_yaml  # noqa: F401
from gfstool.spec.fis import FisSpec


@dataclass
class LoadedFis:
    spec: FisSpec
    path: str
    fmt: str
    header: dict[str, Any] = field(default_factory=dict)

    @property
    def source_spec(self) -> str | None:
        """The experiment spec this FIS came from (``.fis`` header ``spec:``), resolved against the file."""
        s = self.header.get("spec")
        if not s:
            return None
        p = Path(s)
        if not p.is_absolute() and not p.exists():
            cand = Path(self.path).parent / p
            if cand.exists():
                return str(cand)
        return str(p)


def load_fis(path: str | os.PathLike[str]) -> LoadedFis:
    """Load a FIS from a file of any supported kind (``gfstool.formats.detect`` picks the reader)."""
    from gfstool import formats

    p = Path(path)
    text = read_text(p)
    if not text.strip():
        raise SpecError(f"{p}: file is empty")
    spec, fmt = formats.read(text, p.suffix.lower(), str(p))
    head = thesis.read_header(text) if fmt == "thesis" else {}
    return LoadedFis(spec, str(p), fmt, head)


