"""The pymoo ``Problem`` NSGA-II is set up with: only the box and the numbers of objectives and constraints
(gfstool evaluates the population itself, ask/tell). A module of its own so that pymoo is imported only when
several objectives are tuned, and pickles of the algorithm name a stable class."""

from __future__ import annotations

import numpy as np
from pymoo.core.problem import Problem


class BoxProblem(Problem):
    """``n_var`` genes in ``[xl, xu]``, ``n_obj`` objectives, ``n_ieq_constr`` constraints G <= 0."""

    def __init__(self, n_var: int, n_obj: int, n_ieq_constr: int, xl: np.ndarray, xu: np.ndarray) -> None:
        super().__init__(n_var=n_var, n_obj=n_obj, n_ieq_constr=n_ieq_constr, xl=xl, xu=xu)

    def _evaluate(self, x, out, *args, **kwargs):  # pragma: no cover - never called: ask/tell
        raise RuntimeError("BoxProblem is evaluated by gfstool (ask/tell), not by pymoo")
