"""Issue 16 item 9: the suite runs on the numpy a user gets; the pyfuzzylite cross-checks (which need numpy < 2)
are an extra of their own, selected by ``-m peers`` (``.ci/run`` runs both), and are never skipped silently."""

from __future__ import annotations

import ast
import importlib.util
import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _extras() -> dict[str, list[str]]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]


def test_the_test_extra_leaves_numpy_to_the_user_and_peers_has_pyfuzzylite():
    extras = _extras()
    assert not any(r.lower().startswith(("pyfuzzylite", "fuzzylite")) for r in extras["test"])
    assert any(r.lower().startswith("pyfuzzylite") for r in extras["peers"])
    assert "-m 'not slow and not peers'" in (ROOT / "pyproject.toml").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    assert "-e '.[test]' && pytest" in ci and "-e '.[test,peers]'" in ci and "pytest -m peers" in ci


def _marked_peers(node: ast.FunctionDef) -> bool:
    return any("peers" in ast.unparse(d) for d in node.decorator_list)


def test_every_test_that_drives_pyfuzzylite_is_marked_peers_and_none_skips_it():
    """A test that imports pyfuzzylite (or builds its engines through tests/fis_peers.py) is marked ``peers``,
    so the default run does not reach it and the peers run selects it; none hides a missing pyfuzzylite
    behind ``importorskip``."""
    uses = ("import fuzzylite", "fuzzylite_eval(", "to_fuzzylite(", "to_fuzzylite_hedged(")
    unmarked = []
    for f in sorted((ROOT / "tests").rglob("test_*.py")):
        if f == Path(__file__).resolve():  # names the markers it looks for
            continue
        text = f.read_text()
        assert not re.search(r"importorskip\(\s*['\"](py)?fuzzylite", text), f
        tree = ast.parse(text)
        module_marked = any(isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "pytestmark" for t in n.targets)
                            and "peers" in ast.unparse(n.value) for n in tree.body)
        for node in tree.body:
            if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
                src = ast.get_source_segment(text, node) or ""
                if any(u in src for u in uses) and not (module_marked or _marked_peers(node)):
                    unmarked.append(f"{f.relative_to(ROOT)}::{node.name}")
    assert not unmarked, unmarked


def test_a_peers_test_without_pyfuzzylite_fails_rather_than_skips():
    """Selected with ``-m peers``: where pyfuzzylite is installed it passes, where it is not it fails (the
    environment is wrong, which must not read as a green run)."""
    test = "tests/fis/test_fis_peers.py::test_thesis_fiss_match_pyfuzzylite"
    out = subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "peers", "-p", "no:cacheprovider", test],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    tail = out.stdout.strip().splitlines()[-1]
    if importlib.util.find_spec("fuzzylite") is None:
        assert out.returncode != 0 and "1 failed" in tail and "skipped" not in tail, out.stdout[-2000:]
    else:
        assert out.returncode == 0 and "1 passed" in tail, out.stdout[-2000:]
