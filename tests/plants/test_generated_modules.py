"""Generated kernel modules in GFSTOOL_CACHE_DIR (gfstool.plants.ode.generated_module)."""

from __future__ import annotations

import os
import stat

import pytest

from gfstool.plants import ode


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_a_generated_module_gets_the_umask_mode_and_imports(tmp_path, monkeypatch, mask, mode):
    monkeypatch.setenv("GFSTOOL_CACHE_DIR", str(tmp_path / "cache"))
    source = f"VALUE = {mask}\n"   # a new source per case: a new file name (the SHA-256 of the source)
    old = os.umask(mask)
    try:
        mod = ode.generated_module("test", source)
    finally:
        os.umask(old)
    assert mod.VALUE == mask
    files = list((tmp_path / "cache").glob("gfstool_test_*.py"))
    assert len(files) == 1 and not list((tmp_path / "cache").glob(".*"))   # no temporary file left behind
    assert stat.S_IMODE(files[0].stat().st_mode) == mode
