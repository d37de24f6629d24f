"""FIS engine: compile a FisSpec to arrays, evaluate many parameter sets on many inputs at once."""

from gfstool.fis.compiled import CompiledFis, FisParams, compile_fis
from gfstool.fis.evaluate import evaluate, evaluate_with_info

__all__ = ["CompiledFis", "FisParams", "compile_fis", "evaluate", "evaluate_with_info"]
