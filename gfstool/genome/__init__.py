"""Genome templates: how GA genes map onto a FIS (named genes with expressions, free points, rule
genes, scaling factors). See docs/genome.md.

``Genome`` and ``build_genome`` load on first use (the FIS registry imports ``repair`` from here)."""

from __future__ import annotations

import importlib

from gfstool.genome.repair import MIN_WIDTH_FRACTION, repair_params, repair_points

__all__ = ["MIN_WIDTH_FRACTION", "Genome", "build_genome", "repair_params", "repair_points"]


def __getattr__(name: str):
    if name in ("Genome", "build_genome"):
        return getattr(importlib.import_module("gfstool.genome.template"), name)
    raise AttributeError(f"module 'gfstool.genome' has no attribute {name!r}")
