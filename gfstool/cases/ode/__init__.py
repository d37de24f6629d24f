"""The generic closed-loop case (``case: ode``): a FIS (or PID, fuzzy PID) controller on any plant written in
YAML. ``spec`` (``CaseSpec`` and its sections), ``model`` (``OdeLoop``: the compiled P x S closed loops, their
metrics and cost), ``study`` (``OdeProblem``, the GA problem, and ``OdeCase``, the ``Case`` the commands call),
``control`` (the controller block's spec and wiring). docs/ode_case.md."""

from gfstool.cases.ode.model import OdeLoop, Run
from gfstool.cases.ode.spec import CaseSpec
from gfstool.cases.ode.study import OdeCase, OdeProblem, load_case

__all__ = ["CaseSpec", "OdeCase", "OdeLoop", "OdeProblem", "Run", "load_case"]
