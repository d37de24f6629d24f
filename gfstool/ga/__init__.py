"""Optimizers (the thesis GA, SHADE, CMA-ES, PSO behind one ``Optimizer`` protocol), gene space, operators,
checkpoints, executors. Never imports fis."""

from gfstool.ga.checkpoint import load_checkpoint, save_checkpoint
from gfstool.ga.engine import GeneticAlgorithm, HistoryRow
from gfstool.ga.executor import ProcessExecutor, SerialExecutor, make_executor
from gfstool.ga.optimizer import Optimizer
from gfstool.ga.optimizers import make_optimizer, restore_optimizer
from gfstool.ga.space import GeneSpace, concat, from_bounds

__all__ = [
    "GeneSpace",
    "GeneticAlgorithm",
    "HistoryRow",
    "Optimizer",
    "ProcessExecutor",
    "SerialExecutor",
    "concat",
    "from_bounds",
    "load_checkpoint",
    "make_executor",
    "make_optimizer",
    "restore_optimizer",
    "save_checkpoint",
]
