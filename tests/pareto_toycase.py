"""A tiny two-objective case for the NSGA-II runner tests: the fan FIS's Warm peak and spread as genes,
objectives f1 = (peak - 70)^2 and f2 = (peak - 60)^2 + (spread - 5)^2 (a front between peak 60 and 70), an
optional constraint peak >= ``min_peak``."""

from __future__ import annotations

import time

import numpy as np

from toycase import ToyCase, ToyProblem


class ParetoToyProblem(ToyProblem):
    def __init__(self, sleep: float = 0.0, min_peak: float | None = None):
        super().__init__(sleep)
        self.min_peak = min_peak

    @property
    def objective_names(self) -> tuple[str, ...]:
        return ("f1", "f2")

    @property
    def violation_names(self) -> tuple[str, ...]:
        return ("peak",) if self.min_peak is not None else ()

    def evaluate(self, X):
        if self.sleep:
            time.sleep(self.sleep)
        f1 = (X[:, 0] - 70.0) ** 2
        f2 = (X[:, 0] - 60.0) ** 2 + (X[:, 1] - 5.0) ** 2
        out = {"cost": f1 + f2, "objective.f1": f1, "objective.f2": f2}
        if self.min_peak is not None:
            out["violation.peak"] = out["violation"] = np.maximum(self.min_peak - X[:, 0], 0.0)
        return out


class ParetoToyCase(ToyCase):
    name = "ptoy"

    def problem(self):
        mp = self.exp.data.get("min_peak")
        return ParetoToyProblem(float(self.exp.data.get("sleep", 0.0)), None if mp is None else float(mp))


def load_case(exp):
    unknown = set(exp.data) - {"case", "name", "ga", "sleep", "min_peak"}
    if unknown:
        from gfstool.errors import SpecError

        raise SpecError(f"{exp.path}: unknown keys {sorted(unknown)}")
    return ParetoToyCase(exp)
