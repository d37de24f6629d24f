"""Conformance corpus: every FIS example Debian's fuzzylite and Octave fuzzy-logic-toolkit packages install is
imported and evaluated by gfstool and compared with fuzzylite's .fld table and Octave's evalfis (goldens made
by tests/corpus/make_conformance.py; see tests/corpus/conformance.py for the references and tolerances).

No silent skips: a file gfstool refuses fails unless it is on EXPECTED_REFUSALS with its reason, and a listed
file that gfstool now reads fails too (shrink the list). A file whose error exceeds 1e-3 of its output range
fails unless it is on WIDER with the bound derived from the two tools' discretisations.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "corpus"))
import conformance as C  # noqa: E402

_RAMP = "needs the Ramp MF (in progress)"
_ZMF = "needs zmf / ZShape (in progress)"
_DISCRETE = "needs the Discrete (points) MF (in progress)"
_COSINE = "needs the Cosine MF (in progress)"
_FUNCTION = "needs the Function term (in progress)"
_EINSTEIN = "needs the einstein_product / einstein_sum operators (in progress)"
_HYBRID = "needs hybrid engines, outputs of different types (in progress)"
_TSUKAMOTO = "needs Tsukamoto engines (in progress)"

#: key -> (reason, a fragment the one-line refusal must contain)
EXPECTED_REFUSALS: dict[str, tuple[str, str]] = {
    "fuzzylite/hybrid/ObstacleAvoidance.fcl": (f"{_HYBRID}; {_RAMP}", "'RAMP'"),
    "fuzzylite/hybrid/ObstacleAvoidance.fis": (f"{_HYBRID}; {_RAMP}", "Type='hybrid'"),
    "fuzzylite/hybrid/ObstacleAvoidance.fll": (f"{_HYBRID}; {_RAMP}", "'Ramp'"),
    "fuzzylite/hybrid/tipper.fcl": (_HYBRID, "different defuzzification"),
    "fuzzylite/hybrid/tipper.fis": (_HYBRID, "Type='hybrid'"),
    "fuzzylite/hybrid/tipper.fll": (f"{_HYBRID} (two rule blocks, one per output type)", "second RuleBlock"),
    "fuzzylite/mamdani/AllTerms.fcl": ("needs every fuzzylite term (in progress)", "'ZSHAPE'"),
    "fuzzylite/mamdani/AllTerms.fis": ("needs every fuzzylite term (in progress)", "'zmf'"),
    "fuzzylite/mamdani/AllTerms.fll": ("needs every fuzzylite term (in progress)", "'ZShape'"),
    "fuzzylite/mamdani/Laundry.fcl": (_DISCRETE, "points of term Load.small"),
    "fuzzylite/mamdani/Laundry.fis": (_DISCRETE, "'discretemf'"),
    "fuzzylite/mamdani/Laundry.fll": (_DISCRETE, "'Discrete'"),
    "fuzzylite/mamdani/ObstacleAvoidance.fcl": (_RAMP, "'RAMP'"),
    "fuzzylite/mamdani/ObstacleAvoidance.fis": (_RAMP, "'rampmf'"),
    "fuzzylite/mamdani/ObstacleAvoidance.fll": (_RAMP, "'Ramp'"),
    "fuzzylite/mamdani/SimpleDimmerChained.fcl": (f"{_COSINE}; needs chained outputs (in progress)", "'COSINE'"),
    "fuzzylite/mamdani/SimpleDimmerChained.fis": (f"{_COSINE}; needs chained outputs (in progress)", "'cosinemf'"),
    "fuzzylite/mamdani/SimpleDimmerChained.fll": (f"{_COSINE}; needs chained outputs (in progress)", "'Cosine'"),
    "fuzzylite/mamdani/SimpleDimmerInverse.fcl": (_COSINE, "'COSINE'"),
    "fuzzylite/mamdani/SimpleDimmerInverse.fis": (_COSINE, "'cosinemf'"),
    "fuzzylite/mamdani/SimpleDimmerInverse.fll": (_COSINE, "'Cosine'"),
    "fuzzylite/mamdani/octave/investment_portfolio.fcl": (f"{_ZMF}; {_EINSTEIN}", "'ZSHAPE'"),
    "fuzzylite/mamdani/octave/investment_portfolio.fis": (f"{_ZMF}; {_EINSTEIN}", "'einstein_product'"),
    "fuzzylite/mamdani/octave/investment_portfolio.fll": (f"{_ZMF}; {_EINSTEIN}", "'ZShape'"),
    "fuzzylite/original/mamdani/AllTerms.fis": ("needs every MATLAB MF (in progress)", "'zmf'"),
    "fuzzylite/original/mamdani/AllTerms.fll": ("needs every fuzzylite term (in progress)", "'ZShape'"),
    "fuzzylite/original/mamdani/Laundry.fll": (_DISCRETE, "'Discrete'"),
    "fuzzylite/original/mamdani/SimpleDimmerInverse.fll": (_COSINE, "'Cosine'"),
    "fuzzylite/original/mamdani/octave/investment_portfolio.fis": (f"{_ZMF}; {_EINSTEIN}", "'einstein_product'"),
    "fuzzylite/original/mamdani/octave/investment_portfolio.fll": (f"{_ZMF}; {_EINSTEIN}", "'ZShape'"),
    "fuzzylite/original/takagi-sugeno/approximation.fis": (_FUNCTION, "'function'"),
    "fuzzylite/original/takagi-sugeno/approximation.fll": (_FUNCTION, "'Function'"),
    "fuzzylite/original/takagi-sugeno/octave/sugeno_tip_calculator.fis": (_EINSTEIN, "'einstein_product'"),
    "fuzzylite/original/takagi-sugeno/octave/sugeno_tip_calculator.fll": (_EINSTEIN, "'EinsteinProduct'"),
    "fuzzylite/original/tsukamoto/tsukamoto.fis": (f"{_TSUKAMOTO}; {_RAMP}", "'rampmf'"),
    "fuzzylite/original/tsukamoto/tsukamoto.fll": (f"{_TSUKAMOTO}; {_RAMP}", "'Ramp'"),
    "fuzzylite/takagi-sugeno/ObstacleAvoidance.fcl": (_RAMP, "'RAMP'"),
    "fuzzylite/takagi-sugeno/ObstacleAvoidance.fis": (_RAMP, "'rampmf'"),
    "fuzzylite/takagi-sugeno/ObstacleAvoidance.fll": (_RAMP, "'Ramp'"),
    "fuzzylite/takagi-sugeno/approximation.fcl": (f"{_FUNCTION} (fuzzylite writes DEFAULT := nan | NC)", "'|'"),
    "fuzzylite/takagi-sugeno/approximation.fis": (_FUNCTION, "'function'"),
    "fuzzylite/takagi-sugeno/approximation.fll": (_FUNCTION, "'Function'"),
    "fuzzylite/takagi-sugeno/octave/sugeno_tip_calculator.fcl": (_EINSTEIN, "'EPROD'"),
    "fuzzylite/takagi-sugeno/octave/sugeno_tip_calculator.fis": (_EINSTEIN, "'einstein_product'"),
    "fuzzylite/takagi-sugeno/octave/sugeno_tip_calculator.fll": (_EINSTEIN, "'EinsteinProduct'"),
    "fuzzylite/tsukamoto/tsukamoto.fcl": (f"{_TSUKAMOTO}; {_RAMP}", "'RAMP'"),
    "fuzzylite/tsukamoto/tsukamoto.fis": (_TSUKAMOTO, "Type='tsukamoto'"),
    "fuzzylite/tsukamoto/tsukamoto.fll": (f"{_TSUKAMOTO}; {_RAMP}", "'Ramp'"),
    "octave/investment_portfolio.fis": (f"{_ZMF}; {_EINSTEIN}", "'einstein_product'"),
    "octave/sugeno_tip_calculator.fis": (_EINSTEIN, "'einstein_product'"),
}

_QUADRATURE = ("gfstool samples the aggregated set at N = {n} nodes including both ends, fuzzylite takes the "
               "midpoint rule on N cells; the two rules' centroids differ by at most one node spacing "
               "1/(N-1) of the range; on gfstool's own set fuzzylite's rule gives the table to 1e-9")
_OCTAVE_SUGENO = ("Octave's evalfis aggregates the firing strengths of rules that share a Sugeno consequent "
                  "with AggMethod (max) before the weighted average; MATLAB, fuzzylite and gfstool weight "
                  "each rule. With Octave's rule on gfstool's firing strengths the golden is reproduced "
                  "exactly ('same rule' column)")
#: key -> (bound relative to the output range, why); every other file is held to conformance.TOL
WIDER: dict[str, tuple[float, str]] = {
    "fuzzylite/mamdani/SimpleDimmer.fll": (1 / 199, _QUADRATURE.format(n=200)),
    "fuzzylite/original/mamdani/SimpleDimmer.fll": (1 / 199, _QUADRATURE.format(n=200)),
    "fuzzylite/takagi-sugeno/octave/linear_tip_calculator.fis": (0.05, _OCTAVE_SUGENO),
    "octave/linear_tip_calculator.fis": (0.05, _OCTAVE_SUGENO),
}

FILES = C.corpus_files()


def test_corpus_is_complete():
    """18 fuzzylite systems x (.fis .fll .fcl) with their tables, fuzzylite's originals, Octave's 6."""
    keys = {C.key(p) for p in FILES}
    assert len(keys) == 84, len(keys)
    assert sum(k.startswith("octave/") for k in keys) == 6
    assert set(EXPECTED_REFUSALS) <= keys and set(WIDER) <= keys


@pytest.mark.parametrize("path", FILES, ids=C.key)
def test_corpus_file(path):
    k = C.key(path)
    r = C.check_file(path)
    if k in EXPECTED_REFUSALS:
        reason, fragment = EXPECTED_REFUSALS[k]
        assert r.status == "refused", f"{k} is read now: remove it from EXPECTED_REFUSALS ({reason})"
        assert fragment in r.reason and path.name in r.reason, r.reason  # one line naming file:line and feature
        assert "\n" not in r.reason
        return
    assert r.status == "ok", f"{k}: {r.status}: {r.reason}"
    if path.suffix == ".fis":
        assert C.octave_golden(path).exists() or C.octave_golden(path).with_suffix(".err").exists(), \
            "no Octave golden: run tests/corpus/make_conformance.py"
    bound = WIDER.get(k, (C.TOL, ""))[0]
    for ref, err in r.errors.items():
        if err != err:  # Octave refuses the file: the .fld comparison carries it
            assert "fuzzylite" in r.errors, f"{k}: Octave refuses it and there is no fuzzylite table"
            continue
        limit = C.TIGHT if "same" in ref else bound
        assert err <= limit, f"{k}: {ref}: max error {err:.3g} of the range > {limit:.3g}"
