"""The F-4 robustness sweep (``gfstool simulate specs/f4.yaml --sweep degradation=LO:HI:N``): plants with the
coefficients ``base + d (toward - base)``, Ts and stability of each controller over ``d``, and the figure."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from gfstool.cases.base import Report
from gfstool.cases.f4.model import compile_plants, simulate
from gfstool.cases.f4.spec import F4Spec
from gfstool.cases.f4.stability import closed_loop_radius
from gfstool.errors import SpecError
from gfstool.spec.fis import FisSpec

if TYPE_CHECKING:
    from gfstool.cases.f4.study import F4Study


def _num(v: float) -> float | None:
    """JSON-able metric: non-finite (diverged, never settled) -> None."""
    v = float(v)
    return v if math.isfinite(v) else None


SWEEP_PARAMS = ("degradation",)


def parse_sweep(text: str) -> tuple[str, np.ndarray]:
    """``'degradation=0:1.5:31'`` -> ``('degradation', linspace(0, 1.5, 31))``; one-line SpecError otherwise."""
    usage = "expected PARAM=LO:HI:N, e.g. degradation=0:1.5:31"
    if "=" not in text:
        raise SpecError(f"--sweep {text!r}: {usage}")
    name, rng = (p.strip() for p in text.split("=", 1))
    if name not in SWEEP_PARAMS:
        raise SpecError(f"--sweep {text!r}: unknown parameter {name!r}; known: {', '.join(SWEEP_PARAMS)}")
    parts = rng.split(":")
    if len(parts) != 3:
        raise SpecError(f"--sweep {text!r}: {usage}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise SpecError(f"--sweep {text!r}: LO and HI must be numbers and N an integer; {usage}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or n < 1 or n > 2001:
        raise SpecError(f"--sweep {text!r}: LO, HI finite and 1 <= N <= 2001; {usage}")
    if n == 1 and lo != hi:
        raise SpecError(f"--sweep {text!r}: N = 1 needs LO == HI")
    return name, np.linspace(lo, hi, n)


def sweep_plants(spec: F4Spec, values: np.ndarray) -> dict[str, Any]:
    """Plants ``base + d (toward - base)`` for each ``d`` (see ``gfstool.plants.linear.interpolate_tf``)."""
    from gfstool.plants.linear import interpolate_tf

    base, toward = spec.conditions[spec.sweep.base], spec.conditions[spec.sweep.toward]
    if base.tf is None or toward.tf is None:
        raise SpecError(f"sweep: {spec.sweep.base} and {spec.sweep.toward} must be tf plants to interpolate")
    return {f"d={d:.6g}": interpolate_tf(base, toward, float(d)) for d in values}


def region_end(values: np.ndarray, ok: np.ndarray) -> float | None:
    """The last value of the run of ``ok`` starting at the first value (None if the first fails)."""
    if not ok.size or not ok[0]:
        return None
    bad = np.flatnonzero(~ok)
    return float(values[-1] if bad.size == 0 else values[bad[0] - 1])


def sweep_controller(study: "F4Study", name: str, values: np.ndarray, fis: FisSpec | None = None
                     ) -> dict[str, Any]:
    """Ts and stability of controller ``name`` over the plant family. Stable: for fixed gains the sampled
    loop's spectral radius is < 1 (exact); for the fuzzy PID (time-varying gains), not diverged and settled
    (2 % band) within the horizon, a proxy."""
    from gfstool.controllers.base import GainController, PidController
    from gfstool.controllers.pid import PidConfig

    spec = study.spec
    case = compile_plants(spec, sweep_plants(spec, values), horizon=study.horizon(name))
    ctrl = study.build(name, case, fis)
    res = simulate(case, ctrl, 1, engine=spec.settings.engine)
    m = res.metrics()
    ts = np.asarray(m.Ts[0], dtype=float)
    settled = ~res.diverged[0] & np.isfinite(ts)
    if isinstance(ctrl, (GainController, PidController)) and not case.plant.limited:
        if isinstance(ctrl, GainController):
            kp, ki, kd, cfg = ctrl.k, 0.0, 0.0, PidConfig(case.dt, None, "none")
        else:
            kp, ki, kd, cfg = ctrl.kp, ctrl.ki, ctrl.kd, ctrl.cfg
        rad = closed_loop_radius(case, np.atleast_1d(kp), np.atleast_1d(ki), np.atleast_1d(kd), cfg)[0]
        stable = (rad < 1.0 + 1e-12) & ~res.diverged[0]
        how = "spectral radius < 1"
    else:
        rad = np.full(values.shape, np.nan)
        stable = settled
        how = "settled within the horizon"
    return {"Ts": ts, "FV": np.asarray(m.FV[0], dtype=float), "Mp": np.asarray(m.Mp[0], dtype=float),
            "stable": stable, "settled": settled, "radius": rad, "criterion": how,
            "region_end": region_end(values, stable), "horizon": study.horizon(name)}


def run_sweep(study: "F4Study", text: str, controller: str | None, fis: FisSpec | None, out: str | None,
              formats: tuple[str, ...] = ("png", "svg")) -> Report:
    param, values = parse_sweep(text)
    names = [controller] if controller else list(study.spec.controllers)
    for n in names:
        study.check_controller(n)
    results = {n: sweep_controller(study, n, values, fis if n == "fuzzy_pid" else None) for n in names}
    from gfstool.cases.f4.plots import sweep_figure
    from gfstool.plotting.style import save

    fig = sweep_figure(values, results, param)
    paths = save(fig, out or "figures", f"sweep_{param}", formats)
    rows = []
    for i, d in enumerate(values):
        row: list[Any] = [float(d)]
        for n in names:
            r = results[n]
            row += [float(r["Ts"][i]), "yes" if r["stable"][i] else "NO"]
        rows.append(row)
    cols = [param] + [f"{n} {k}" for n in names for k in ("Ts", "stable")]
    data = {"sweep": {"param": param, "values": [float(v) for v in values], "base": study.spec.sweep.base,
                      "toward": study.spec.sweep.toward,
                      "controllers": {n: {"Ts": [_num(v) for v in r["Ts"]], "stable": [bool(v) for v in r["stable"]],
                                          "region_end": r["region_end"], "criterion": r["criterion"],
                                          "horizon": r["horizon"]}
                                      for n, r in results.items()}},
            "figures": paths}
    notes = [f"{param} d: coefficients {study.spec.sweep.base} + d ({study.spec.sweep.toward} - "
             f"{study.spec.sweep.base}); d = 1 is 50 % less C_m_alpha and C_m_q, d = 2 is 100 % less"]
    for n, r in results.items():
        end = r["region_end"]
        notes.append(f"{n}: stable ({r['criterion']}, {r['horizon']:g} s) from d = {values[0]:g} up to "
                     + ("(unstable at the first value)" if end is None else f"d = {end:g}"))
    notes.append("figure: " + ", ".join(paths))
    return Report(data, [(f"F-4 sweep of {param}", cols, rows)], notes)



__all__ = ["SWEEP_PARAMS", "parse_sweep", "region_end", "run_sweep", "sweep_controller", "sweep_plants"]
