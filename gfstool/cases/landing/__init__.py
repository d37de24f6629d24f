"""Precision landing of a multirotor on a (moving) pad: thesis chapter 4, simulated with numpy and numba.

The case's shape (as every case's): ``spec`` (``LandingSpec`` and its sections), ``model`` (``LandingModel``, the
compiled spec; ``compile_landing``), ``study`` (``LandingStudy``, the ``Case``), ``plots`` (figures drawn from
recorded results). The mission's own modules: ``frames`` (rotations), ``vehicle`` (velocity-setpoint
multirotor), ``platform`` (pad on a rover), ``camera`` (pinhole camera, disc rendering, moments, eqs 4.1-4.9,
AprilTag, IMU), ``kalman`` (relative-state filter), ``mission`` (state machine), ``controllers`` (PID baseline,
four FLCs, FIS <-> theta), ``sim`` (batched landings, the numpy reference path), ``kernel`` (the fused numba
path), ``montecarlo`` (statistics), ``tuning`` (genome, cost, objectives, the GA problem), ``rotorpy_bridge``
(RotorPy dynamics). Every state array has leading axis N = P * S (population-major) inside the simulation.
See docs/landing.md.
"""

from gfstool.cases.landing.model import LandingModel, compile_landing, load_landing
from gfstool.cases.landing.spec import OBJECTIVE_UNITS, LandingSpec
from gfstool.cases.landing.study import LandingStudy, load_case

#: the registry's name for the case's spec model (``gfstool.experiment.CASES``, ``json_schema``)
CaseSpec = LandingSpec

__all__ = ["CaseSpec", "OBJECTIVE_UNITS", "LandingModel", "LandingSpec", "LandingStudy", "compile_landing", "load_case",
           "load_landing"]
