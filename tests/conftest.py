from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def repo() -> Path:
    return REPO


@pytest.fixture
def toy_case(monkeypatch):
    """The runner tests' toy problem (tests/toycase.py) registered as ``case: toy``."""
    from gfstool.experiment import CASES

    monkeypatch.setitem(CASES, "toy", "toycase")
