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


@pytest.mark.parametrize("spec, setting, words", [
    ("specs/cart.yaml", "plant.saturation.F=[2, F_max]", "plant.saturation.F: lower bound 2 above upper bound 1"),
    ("examples/dc_motor.yaml", "plant.saturation.V=[2, -2]", "plant.saturation.V: lower bound 2 above upper bound -2"),
])
def test_reversed_saturation_bounds_name_the_field(repo, spec, setting, words):
    """Found by tests/fuzz (the cart spec with `F: [2, F_max]`): the bounds are expressions, checked once the
    params are known; the error names the field, as every spec error does."""
    from typer.testing import CliRunner

    from gfstool.cli.main import app

    r = CliRunner().invoke(app, ["simulate", str(repo / spec), "--set", setting])
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert r.output.strip().splitlines() == [f"error: {words} (give them as [lower, upper])"]
