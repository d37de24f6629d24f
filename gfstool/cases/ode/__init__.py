"""The generic closed-loop case (``case: ode``): a FIS (or PID, fuzzy PID) controller on any plant written in
YAML. ``spec`` (``OdeSpec`` and its sections), ``model`` (``OdeLoop``: the compiled P x S closed loops, their
metrics and cost), ``study`` (``OdeProblem``, the GA problem, and ``OdeStudy``, the ``Case`` the commands call),
``control`` (the controller block's spec and wiring). docs/ode_case.md."""

from gfstool.cases.ode.model import OdeLoop, Run
from gfstool.cases.ode.spec import OdeSpec
from gfstool.cases.ode.study import OdeProblem, OdeStudy, load_case

CaseSpec = OdeSpec  # the name the case registry reads

__all__ = ["CaseSpec", "OdeSpec", "OdeStudy", "OdeLoop", "OdeProblem", "Run", "load_case"]
