"""A tiny case study for runner tests: tune the fan FIS's Warm peak towards 70 (cost is the distance)."""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from gfstool.cases.base import FORMATS, Case, Problem, Report, Targets, with_failures
from gfstool.ga.space import GeneSpace
from gfstool.io import fis_from_yaml
from gfstool.spec.fis import FisSpec

FAN = os.path.join(os.path.dirname(__file__), "..", "specs", "fan.yaml")


class ToyProblem(Problem):
    def __init__(self, sleep: float = 0.0, limit: float | None = None, fail_above: float | None = None,
                 nan_below: float | None = None, pause_file: str | None = None):
        self.space = GeneSpace(np.array([56.0, 0.1]), np.array([74.0, 9.0]), np.array([False, False]),
                               ("peak", "spread"))
        self.sleep = sleep
        self.limit = limit  # a constraint peak <= limit (violation peak - limit), like the cart's wall
        self.fail_above = fail_above  # peak > fail_above: the evaluation fails (+inf, reason "peak past limit")
        self.nan_below = nan_below  # peak < nan_below: a NaN cost with no reason given
        self.pause_file = pause_file  # from the 4th evaluation on, wait while this file exists
        self.evaluations = 0

    def evaluate(self, X):
        if self.sleep:
            time.sleep(self.sleep)
        self.evaluations += 1
        while self.pause_file is not None and self.evaluations > 3 and os.path.exists(self.pause_file):
            time.sleep(0.05)  # a run that holds its directory for as long as a test needs, whatever the load
        cost = (X[:, 0] - 70.0) ** 2 + (X[:, 1] - 5.0) ** 2
        out = {"cost": cost, "peak": X[:, 0].copy()}
        if self.fail_above is not None:
            failed = X[:, 0] > self.fail_above
            out["cost"] = np.where(failed, np.inf, out["cost"])
            with_failures(out, **{"peak past limit": failed})
        if self.nan_below is not None:
            out["cost"] = np.where(X[:, 0] < self.nan_below, np.nan, out["cost"])
        if self.limit is not None:
            out["violation.peak"] = out["violation"] = np.maximum(X[:, 0] - self.limit, 0.0)
        return out

    def repair(self, X):
        return np.clip(X, self.space.lower, self.space.upper)

    def initial(self):
        return None

    def to_fis_spec(self, x) -> FisSpec:
        with open(FAN) as fh:
            spec = fis_from_yaml(fh.read(), FAN)
        data = spec.model_dump(by_alias=True)
        data["inputs"][0]["terms"][1]["params"] = [55.0, float(x[0]), 75.0]
        return FisSpec.model_validate(data)


class ToyCase(Case):
    name = "toy"

    def __init__(self, exp):
        self.exp = exp

    def problem(self):
        d = self.exp.data
        opt = {k: (None if d.get(k) is None else float(d[k])) for k in ("limit", "fail_above", "nan_below")}
        return ToyProblem(float(d.get("sleep", 0.0)), **opt, pause_file=d.get("pause_file"))

    def study_targets(self, best: FisSpec, x: np.ndarray) -> Targets:
        return {"met": bool(abs(x[0] - 70.0) < 1.0), "checks": []}

    def simulate(self, fis: FisSpec | None = None, controller: str | None = None, *,
                 fis_header: dict[str, Any] | None = None) -> Report:
        peak = fis.inputs[0].terms[1].params[1] if fis is not None else 65.0
        return Report({"peak": peak}, [("toy", ["quantity", "value"], [["peak", peak]])])

    def plot(self, out_dir: str, fis: FisSpec | None = None, run_dir: str | None = None,
             formats: tuple[str, ...] = FORMATS) -> list[str]:
        return []


def load_case(exp):
    unknown = set(exp.data) - {"case", "name", "ga", "sleep", "limit", "fail_above", "nan_below", "pause_file"}
    if unknown:
        from gfstool.errors import SpecError

        raise SpecError(f"{exp.path}: unknown keys {sorted(unknown)}")
    return ToyCase(exp)
