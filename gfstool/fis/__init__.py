"""FIS engine: compile a FisSpec to arrays, evaluate many parameter sets on many inputs at once."""

from gfstool.fis import cachekey

cachekey.install()  # before any kernel is decorated: caches of code that inlines gfstool.fis are keyed by it

from gfstool.fis.compiled import CompiledFis, FisParams, compile_fis  # noqa: E402
from gfstool.fis.evaluate import evaluate, evaluate_with_info  # noqa: E402

__all__ = ["CompiledFis", "FisParams", "compile_fis", "evaluate", "evaluate_with_info"]
