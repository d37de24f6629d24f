"""``gfstool.optional.require``: every optional dependency is checked in one place, and a missing one is a one-line
MissingExtraError naming the extra to install (in the library) and one line with a non-zero exit (in the CLI)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.errors import GfsError, MissingExtraError
from gfstool.experiment import CASES
from gfstool.optional import install_hint, require

TESTS = Path(__file__).resolve().parent
runner = CliRunner()


def hide(monkeypatch, package: str) -> None:
    """Make ``import package`` (and its submodules) raise ImportError, as if it were not installed."""
    for name in [m for m in sys.modules if m == package or m.startswith(package + ".")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, package, None)


def test_present_module_is_returned():
    assert require("json.decoder", "report", "x") is sys.modules["json.decoder"]
    assert require("json", "report", "x") is json


def test_missing_module_is_one_line_naming_the_extra(monkeypatch):
    hide(monkeypatch, "json")
    with pytest.raises(MissingExtraError) as err:
        require("json.decoder", "moo", "the feature")
    assert str(err.value) == "the feature needs the 'moo' extra (json is not installed): pip install 'gfstool[moo]'"
    assert isinstance(err.value, GfsError) and isinstance(err.value.__cause__, ImportError)
    assert install_hint("dask") == "pip install 'gfstool[dask]'"


def _dask():
    from gfstool.ga.dask_executor import _distributed
    return _distributed()


def _moo():
    from gfstool.ga.nsga2 import _pymoo
    return _pymoo()


def _report():
    from gfstool.report.html import _plotly
    return _plotly()


def _landing():
    from gfstool.cases.landing.rotorpy_bridge import import_rotorpy
    return import_rotorpy()


@pytest.mark.parametrize("site, package, extra", [(_dask, "distributed", "dask"), (_moo, "pymoo", "moo"),
                                                  (_report, "plotly", "report"), (_landing, "rotorpy", "landing")])
def test_every_site_raises_the_same_error(monkeypatch, site, package, extra):
    site()  # the test extras install every optional package: present, the site imports it
    hide(monkeypatch, package)
    with pytest.raises(MissingExtraError, match=rf"needs the '{extra}' extra \({package} is not installed\): "
                                                rf"pip install 'gfstool\[{extra}\]'$"):
        site()


def _one_line_error(r, extra: str, package: str) -> None:
    assert r.exit_code == 1, r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1
    assert r.output.strip().endswith(f"needs the '{extra}' extra ({package} is not installed): "
                                     f"pip install 'gfstool[{extra}]'")


def test_cli_missing_pymoo_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setitem(CASES, "ptoy", "pareto_toycase")
    monkeypatch.syspath_prepend(str(TESTS))
    spec = tmp_path / "ptoy.yaml"
    spec.write_text("case: ptoy\nname: ptoy\nga:\n  seed: 3\n  termination: {generations: 2}\n")
    hide(monkeypatch, "pymoo")
    _one_line_error(runner.invoke(app, ["tune", str(spec), "--out", str(tmp_path / "run")]), "moo", "pymoo")


def test_cli_missing_distributed_is_one_line(monkeypatch, tmp_path, toy_case):
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nga:\n  seed: 7\n  termination: {generations: 2}\n")
    hide(monkeypatch, "distributed")
    r = runner.invoke(app, ["tune", str(spec), "--out", str(tmp_path / "run"), "--executor", "dask-local",
                            "--workers", "2"])
    _one_line_error(r, "dask", "distributed")
