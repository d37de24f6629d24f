"""The F-4 pitch-attitude-hold case study (thesis chapter 3).

``spec`` (the pydantic ``F4Spec`` and its sections), ``model`` (the compiled plants, the closed loop and its two
simulators, controllers, costs), ``stability`` (the fixed-gain loop's spectral radius), ``pid_ga`` (the PID tuned
by the spec's optimizer), ``study`` (``F4Study``, the ``case: f4`` Case), ``sweep`` (the degradation sweep),
``plots`` (the figures). This package re-exports the spec, model, stability and pid_ga names.
"""

from gfstool.cases.f4.model import *  # noqa: F401,F403
from gfstool.cases.f4.model import __all__ as _model_all
from gfstool.cases.f4.pid_ga import *  # noqa: F401,F403
from gfstool.cases.f4.pid_ga import __all__ as _pid_ga_all
from gfstool.cases.f4.spec import *  # noqa: F401,F403
from gfstool.cases.f4.spec import __all__ as _spec_all
from gfstool.cases.f4.stability import *  # noqa: F401,F403
from gfstool.cases.f4.stability import __all__ as _stability_all

__all__ = sorted({*_model_all, *_pid_ga_all, *_spec_all, *_stability_all})
