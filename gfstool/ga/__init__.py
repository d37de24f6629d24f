"""Genetic algorithm: gene space, operators, ask/tell engine, checkpoints, executors. Never imports fis."""

from gfstool.ga.checkpoint import load_checkpoint, save_checkpoint
from gfstool.ga.engine import GeneticAlgorithm, HistoryRow
from gfstool.ga.executor import ProcessExecutor, SerialExecutor, make_executor
from gfstool.ga.space import GeneSpace, concat, from_bounds

__all__ = [
    "GeneSpace",
    "GeneticAlgorithm",
    "HistoryRow",
    "ProcessExecutor",
    "SerialExecutor",
    "concat",
    "from_bounds",
    "load_checkpoint",
    "make_executor",
    "save_checkpoint",
]
