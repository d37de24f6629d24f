"""The tune progress line: a generation with no feasible finite cost shows its mean as '-', not 'nan'."""

import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app

pytestmark = pytest.mark.usefixtures("toy_case")  # tests/conftest.py: case: toy


def test_polish_generation_without_a_feasible_point_prints_no_nan(tmp_path):
    spec = tmp_path / "toy.yaml"
    spec.write_text("case: toy\nname: toy\nlimit: 69.5\nga:\n  seed: 3\n  termination: {generations: 8}\n"
                    "  constraints: feasibility\n  polish: {method: valley, fraction: 0.5}\n")
    r = CliRunner().invoke(app, ["tune", str(spec), "--out", str(tmp_path / "run")])
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.output.splitlines() if ln.startswith("gen ")]
    assert lines and not any("nan" in ln for ln in lines)
    assert any("mean -" in ln for ln in lines)  # the polish tried points past the limit (infeasible)
