"""fuzzylite's ``lock-previous: true`` (an output keeps its previous value where no rule fires) is state across
evaluations, which gfstool's stateless evaluators do not have: the reader says so in a warning naming the line,
instead of dropping it silently."""

from __future__ import annotations

import pytest

from gfstool.formats import import_text
from gfstool.formats.names import FormatWarning

FLL = """Engine: e
InputVariable: x
  enabled: true
  range: 0.000 1.000
  lock-range: false
  term: A Triangle 0.000 0.500 1.000
OutputVariable: y
  enabled: true
  range: 0.000 1.000
  lock-range: false
  aggregation: Maximum
  defuzzifier: Centroid 101
  default: nan
  lock-previous: {lock}
  term: B Triangle 0.000 0.500 1.000
RuleBlock: r
  enabled: true
  conjunction: none
  disjunction: none
  implication: Minimum
  activation: General
  rule: if x is A then y is B
"""


def test_lock_previous_true_warns_with_its_line():
    with pytest.warns(FormatWarning, match=r"f\.fll:14: lock-previous: true is not supported"):
        import_text(FLL.format(lock="true"), "fll", "f.fll")


def test_lock_previous_false_is_silent(recwarn):
    import_text(FLL.format(lock="false"), "fll", "f.fll")
    assert not [w for w in recwarn if issubclass(w.category, FormatWarning)]
