"""Loading a FIS from any file the CLI accepts: a spec YAML (with a ``fis:`` section or a bare FIS), a thesis
``.fis`` file (with or without header), or an interchange format detected by content or suffix."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gfstool.errors import SpecError
from gfstool import notation as thesis
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import loads_yaml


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


def detect_format(text: str, suffix: str) -> str:
    stripped = text.lstrip()
    if stripped.startswith("[System]") or stripped.startswith("%"):
        return "matlab"
    if stripped.startswith("(") or stripped.startswith("#"):
        first = next((ln for ln in stripped.splitlines() if not ln.lstrip().startswith("#") and ln.strip()), "")
        if first.lstrip().startswith("("):
            return "thesis"
    try:
        from gfstool import formats

        detected = formats.detect(text, suffix)  # type: ignore[attr-defined]
        if detected:
            return detected
    except (ImportError, AttributeError):
        pass
    if suffix in (".yaml", ".yml"):
        return "yaml"
    if stripped.startswith("{"):
        return "json"
    return "yaml"


def fis_from_yaml(text: str, source: str) -> FisSpec:
    data, lines = loads_yaml(text, source)
    if isinstance(data, dict) and "fis" in data:
        return validate(FisSpec, data["fis"], lines, ("fis",))
    if isinstance(data, dict) and "inputs" in data:
        return validate(FisSpec, data, lines)
    raise SpecError(f"{source}: no FIS here: expected a 'fis:' section or a FIS with 'inputs:'")


def load_fis(path: str | os.PathLike[str]) -> LoadedFis:
    """Load a FIS from a file of any supported kind."""
    from gfstool.cli.common import read_text

    p = Path(path)
    text = read_text(p)
    if not text.strip():
        raise SpecError(f"{p}: file is empty")
    fmt = detect_format(text, p.suffix.lower())
    if fmt == "thesis":
        return LoadedFis(thesis.from_string(text, str(p)), str(p), fmt, thesis.read_header(text))
    if fmt == "yaml":
        return LoadedFis(fis_from_yaml(text, str(p)), str(p), fmt)
    try:
        from gfstool import formats
    except ImportError:
        raise SpecError(f"{p}: looks like {fmt} format, which this build cannot read") from None
    import_text = getattr(formats, "import_text", None)
    if import_text is None:
        raise SpecError(f"{p}: looks like {fmt} format, which this build cannot read yet")
    return LoadedFis(import_text(text, fmt, str(p)), str(p), fmt)
