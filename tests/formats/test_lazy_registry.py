"""The formats registry imports a format's module on first use only: its entries agree with the modules'
declarations, and detection, reading and writing one format import no other format's module."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gfstool import formats
from gfstool.errors import SpecError

REPO = Path(__file__).resolve().parents[2]

_MODULES = {f"gfstool.formats.{e.module}" for e in formats.ENTRIES}


def test_entries_match_the_modules_declarations():
    assert [e.name for e in formats.ENTRIES] == list(formats.FORMATS)
    for e in formats.ENTRIES:
        mod = formats.FORMATS[e.name]
        assert (mod.NAME, mod.SUFFIXES, mod.IMPORTABLE, mod.DESCRIPTION) == (
            e.name, e.suffixes, e.importable, e.description)


def test_unknown_format_names_the_closest():
    with pytest.raises(SpecError, match=r"unknown format 'matlb' \(did you mean 'matlab'\?\); known formats: "):
        formats.export(None, "matlb")
    with pytest.raises(SpecError, match="unknown format 'zzz'; known formats: matlab, fll"):
        formats.import_text("", "zzz")


def _loaded_after(code: str) -> set[str]:
    """The format modules a fresh interpreter has imported after running ``code``."""
    probe = (f"import sys, json\n{code}\n"
             "print(json.dumps(sorted(m for m in sys.modules if m.startswith('gfstool.formats.'))))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=REPO,
                         env=env).stdout
    return set(json.loads(out.splitlines()[-1])) & _MODULES


def test_importing_the_registry_imports_no_format():
    assert _loaded_after("from gfstool.formats import FORMATS, IMPORTABLE, detect, suffix_of; "
                         "list(FORMATS); suffix_of('fml'); "
                         "assert detect('[System]\\nName=1', '.fis') == 'matlab'; "
                         "assert detect('(1, 2, 3) | (0, 1, 2) [0]', '.fis') == 'thesis'") == set()


def test_one_format_imports_only_its_own_modules():
    fan = "from gfstool.io import load_fis; spec = load_fis('specs/fan.yaml').spec\n"
    # the YAML reader and the thesis writer (gfstool.io imports both): nothing else
    assert _loaded_after(fan + "from gfstool import formats; formats.export(spec, 'thesis')") == {
        "gfstool.formats.thesis", "gfstool.formats.yamlspec"}
    assert _loaded_after(fan + "from gfstool import formats; formats.export(spec, 'fll')") == {
        "gfstool.formats.thesis", "gfstool.formats.yamlspec", "gfstool.formats.fll"}
