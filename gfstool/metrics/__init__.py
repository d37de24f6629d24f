"""Batched metrics of closed-loop responses and the weighted costs built from them."""

from gfstool.metrics.cost import WeightedCost, weighted_cost
from gfstool.metrics.step import METRIC_NAMES, StepMetrics, step_metrics

__all__ = ["METRIC_NAMES", "StepMetrics", "WeightedCost", "step_metrics", "weighted_cost"]
