"""The F-4 pitch-attitude-hold case study (thesis chapter 3): ``model`` (spec, compiled plants, the closed loop,
controllers, costs), ``study`` (the ``case: f4`` Case), ``plots`` (its figures). Re-exports ``model``."""

from gfstool.cases.f4.model import *  # noqa: F401,F403
from gfstool.cases.f4.model import __all__  # noqa: F401
