"""Start-up cost: the CLI and the modules every command loads import no heavy package a command does not need
(``gfstool --help`` went from about 1.3 s to 0.25 s of imports when the numba kernels, pydantic, numpy and
python-control with scipy and matplotlib stopped being imported by it; docs/benchmarks.md)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: what neither the command table nor ``--help`` needs
HEAVY = ("numba", "numpy", "pydantic", "scipy", "matplotlib", "control", "gfstool.cases", "gfstool.ga",
         "gfstool.fis", "gfstool.sim", "rich.progress", "rich.table")


def _loaded_after(code: str) -> set[str]:
    """The top-level packages and gfstool packages a fresh interpreter has imported after ``code``."""
    probe = (f"import sys, json\n{code}\n"
             "print(json.dumps(sorted(sys.modules)))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    p = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=REPO, env=env)
    assert p.returncode == 0, p.stderr
    return set(json.loads(p.stdout.splitlines()[-1]))


def _heavy(loaded: set[str], heavy: tuple[str, ...] = HEAVY) -> list[str]:
    return sorted(m for m in loaded if any(m == h or m.startswith(h + ".") for h in heavy))


def test_the_command_table_imports_nothing_heavy():
    loaded = _loaded_after("import gfstool.cli.main as m; assert len(m.COMMANDS) == 12")
    assert _heavy(loaded) == []


def test_help_imports_nothing_heavy():
    code = ("import contextlib, io\nfrom gfstool.cli.main import app\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            "    try:\n        app(['--help'])\n    except SystemExit as e:\n        assert e.code == 0, e.code\n"
            "assert 'simulate' in out.getvalue() and 'tune' in out.getvalue()")
    # typer draws its help with rich's tables
    assert _heavy(_loaded_after(code), tuple(h for h in HEAVY if not h.startswith("rich."))) == []


def test_an_ode_plant_does_not_import_python_control():
    # python-control pulls in scipy.signal, scipy.stats and matplotlib: only a linear plant's build needs it
    loaded = _loaded_after("import gfstool.plants, gfstool.plants.ode")
    assert not {"control", "matplotlib", "scipy.signal"} & loaded
    loaded = _loaded_after("from gfstool.plants import LinearPlantSpec, compile_linear\n"
                           "compile_linear({'a': LinearPlantSpec.model_validate({'tf': {'num': [1], "
                           "'den': [1, 1]}})}, 0.01)")
    assert "control" in loaded
