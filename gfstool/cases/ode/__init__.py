"""The generic closed-loop case (``case: ode``): a FIS (or PID, fuzzy PID) controller on any plant written in
YAML. ``study`` (the spec, the compiled loop, the GA problem and the ``Case`` the commands call), ``control``
(the controller block's spec and wiring). docs/ode_case.md."""

from gfstool.cases.ode.study import CaseSpec, OdeCase, OdeLoop, OdeProblem, Run, load_case

__all__ = ["CaseSpec", "OdeCase", "OdeLoop", "OdeProblem", "Run", "load_case"]
