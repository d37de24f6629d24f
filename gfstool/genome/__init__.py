"""Genome templates: how GA genes map onto a FIS (named genes with expressions, free points, rule
genes, scaling factors). See docs/genome.md."""

from gfstool.genome.repair import MIN_WIDTH_FRACTION, repair_params, repair_points
from gfstool.genome.template import Genome, build_genome

__all__ = ["MIN_WIDTH_FRACTION", "Genome", "build_genome", "repair_params", "repair_points"]
