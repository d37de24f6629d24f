"""Conformance corpus: every FIS example Debian's fuzzylite and Octave fuzzy-logic-toolkit packages install is
imported and evaluated by gfstool and compared with fuzzylite's .fld table and Octave's evalfis (goldens made
by tests/corpus/make_conformance.py; see tests/corpus/conformance.py for the references and tolerances).

No silent skips: a file gfstool refuses fails unless it is on EXPECTED_REFUSALS with its reason, and a listed
file that gfstool now reads fails too (shrink the list). A file whose error exceeds 1e-3 of its output range
fails unless it is on WIDER with the bound derived from the two tools' discretisations, or on DEFINITION (the
two tools define the result differently: the reference tool's definition applied to gfstool's firing
strengths must then reproduce its table to TIGHT). conformance.PARTIAL lists the .fis files that cannot
express some outputs of the system their table is from (fuzzylite's chained rules), compared on the rest.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "corpus"))
import conformance as C  # noqa: E402


#: key -> (reason, a fragment the one-line refusal must contain)
EXPECTED_REFUSALS: dict[str, tuple[str, str]] = {
    "fuzzylite/original/mamdani/AllTerms.fis": ("the file has 17 MF lines under NumMFs=16 in [Output1] "
                                                "(fuzzylite's original file)", "beyond NumMFs=16"),
    "fuzzylite/original/tsukamoto/tsukamoto.fis": ("fuzzylite's original .fis writes this Tsukamoto system as "
                                                   "Type='sugeno' with ramp terms (no Sugeno consequent)",
                                                   "Sugeno outputs take constant or linear terms"),
}

_QUADRATURE = ("gfstool samples the aggregated set at N = {n} nodes including both ends, fuzzylite takes the "
               "midpoint rule on N cells; the two rules' centroids differ by at most one node spacing "
               "1/(N-1) of the range; on gfstool's own set fuzzylite's rule gives the table to 1e-9")
_OCTAVE_SUGENO = ("Octave's evalfis aggregates the firing strengths of rules that share a Sugeno consequent "
                  "with AggMethod (max) before the weighted average; MATLAB, fuzzylite and gfstool weight "
                  "each rule. With Octave's rule on gfstool's firing strengths the golden is reproduced "
                  "exactly ('same rule' column)")
_QUADRATURE2 = ("gfstool samples the aggregated set at {g} nodes including both ends, fuzzylite takes the "
                "midpoint rule on {n} cells; the two rules' centroids differ by at most one node spacing of the "
                "coarser grid, 1/({n}-1) of the range; on gfstool's own set fuzzylite's rule gives the table to 1e-9 "
                "(for a chained file, whose 'same rule' column is not computed, the bound is the same argument)")
_PER_OUTPUT = ("each output samples its aggregated set at its own N nodes including both ends (N = 200 for Power, "
               "500 for InversePower, the file's per-output resolutions), fuzzylite takes the midpoint rule on N "
               "cells; the two rules' centroids differ by at most one node spacing, 1/(N-1) of the range, the "
               "coarser output's 1/199 here (a chained file: the 'same rule' column is not computed)")
#: key -> (bound relative to the output range, why); every other file is held to conformance.TOL
WIDER: dict[str, tuple[float, str]] = {
    "fuzzylite/mamdani/SimpleDimmer.fll": (1 / 199, _QUADRATURE.format(n=200)),
    "fuzzylite/original/mamdani/SimpleDimmer.fll": (1 / 199, _QUADRATURE.format(n=200)),
    "fuzzylite/mamdani/ObstacleAvoidance.fll": (1 / 99, _QUADRATURE.format(n=100)),
    "fuzzylite/hybrid/ObstacleAvoidance.fll": (1 / 99, _QUADRATURE.format(n=100)),
    "fuzzylite/mamdani/ObstacleAvoidance.fis": (1 / 99, _QUADRATURE2.format(g=201, n=100)),
    "fuzzylite/mamdani/ObstacleAvoidance.fcl": (1 / 99, _QUADRATURE2.format(g=201, n=100)),
    "fuzzylite/hybrid/ObstacleAvoidance.fis": (1 / 99, _QUADRATURE2.format(g=201, n=100)),
    "fuzzylite/hybrid/ObstacleAvoidance.fcl": (1 / 99, _QUADRATURE2.format(g=201, n=100)),
    "fuzzylite/mamdani/AllTerms.fll": (1 / 199, _QUADRATURE.format(n=200)),
    "fuzzylite/original/mamdani/AllTerms.fll": (1 / 199, _QUADRATURE.format(n=200)),
    "fuzzylite/mamdani/AllTerms.fis": (1 / 199, _QUADRATURE2.format(g=201, n=200)),
    "fuzzylite/mamdani/AllTerms.fcl": (1 / 199, _QUADRATURE2.format(g=201, n=200)),
    "fuzzylite/mamdani/SimpleDimmerChained.fcl": (1 / 199, _QUADRATURE2.format(g=201, n=200)),
    "fuzzylite/mamdani/SimpleDimmerChained.fll": (1 / 199, _PER_OUTPUT),
    "fuzzylite/mamdani/SimpleDimmerInverse.fll": (1 / 199, _PER_OUTPUT),
    "fuzzylite/original/mamdani/SimpleDimmerInverse.fll": (1 / 199, _PER_OUTPUT),
    "fuzzylite/mamdani/SimpleDimmerInverse.fcl": (1 / 199, _QUADRATURE2.format(g=201, n=200)),
    "fuzzylite/takagi-sugeno/octave/linear_tip_calculator.fis": (0.05, _OCTAVE_SUGENO),
    "octave/linear_tip_calculator.fis": (0.05, _OCTAVE_SUGENO),
}

_FL6_TSUKAMOTO = ("the table was written by fuzzylite 6.0, whose Tsukamoto inverses of SShape/ZShape (nearer of "
                  "two candidates, one past the end), Concave (the MF evaluated at the activation degree) and "
                  "Sigmoid (range ends at w = 0, 1) are not the inverses (fixed in fuzzylite 7 and pyfuzzylite 8; "
                  "gfstool uses the exact inverses); fuzzylite 6.0's inverses at gfstool's firing strengths give "
                  "the table ('same rule' column); the Ramps output agrees exactly")
_FL_MOM = ("fuzzylite's MeanOfMaximum is the middle of the first plateau at the maximum; MATLAB's and gfstool's "
           "mom average every grid point at the maximum. fuzzylite's rule on gfstool's aggregated set gives "
           "the table ('same rule' column)")
_FL_LOCK = ("fuzzylite's 'lock-previous: true' (outputFx, trueFx) keeps an output's value from the previous row of "
            "the table when no rule fires, a state across rows (at x = 10 NEAR_9 = tri(8, 9, 10) is 0: outputFx "
            "holds 0.04, and diffFx = |outputFx - trueFx| reads it); gfstool's outputs are stateless and take "
            "their default. fuzzylite's rule on gfstool's outputs, with diffFx recomputed from the held value, gives "
            "the table ('same rule' column); every other row agrees to 1e-9")
_SPLIT = ("; 'if Detergent is usual or Detergent is less_than_usual then Cycle is short' (one variable twice) is "
          "read as one rule per clause, exact for an 'or' rule with max disjunction and max aggregation")
#: key -> why: the two tools define the result differently; the raw column is reported (docs/formats.md),
#: the 'same rule' column (the reference tool's definition on gfstool's own firing strengths) is held to
#: TIGHT, and the raw error must still exceed TOL (else the entry is stale)
DEFINITION: dict[str, str] = {
    "fuzzylite/tsukamoto/tsukamoto.fcl": _FL6_TSUKAMOTO,
    "fuzzylite/tsukamoto/tsukamoto.fis": _FL6_TSUKAMOTO,
    "fuzzylite/tsukamoto/tsukamoto.fll": _FL6_TSUKAMOTO,
    "fuzzylite/original/tsukamoto/tsukamoto.fll": _FL6_TSUKAMOTO,
    "fuzzylite/mamdani/Laundry.fis": _FL_MOM,
    "fuzzylite/mamdani/Laundry.fcl": _FL_MOM + _SPLIT,
    "fuzzylite/mamdani/Laundry.fll": _FL_MOM + _SPLIT,
    "fuzzylite/original/mamdani/Laundry.fll": _FL_MOM + _SPLIT,
    "fuzzylite/original/takagi-sugeno/approximation.fis": _FL_LOCK,
    "fuzzylite/original/takagi-sugeno/approximation.fll": _FL_LOCK,
    "fuzzylite/takagi-sugeno/approximation.fcl": _FL_LOCK,
    "fuzzylite/takagi-sugeno/approximation.fis": _FL_LOCK,
    "fuzzylite/takagi-sugeno/approximation.fll": _FL_LOCK,
}

_OCT_HEDGES = ("Octave's toolkit reads a .fis hedge code k.f as mu_k^(10 f) (.3: mu^3; fuzzylite, whose codes "
               "these are and whose definitions gfstool reads them with, has 'extremely' = 2 mu^2 / 1 - 2 (1 - mu)^2) "
               "and a Sugeno conclusion's code as the height w^(1 / (10 f)) of that conclusion alone (fuzzylite "
               "hedges the degree and carries it on to the next conclusions); Octave's rule on gfstool's memberships "
               "gives the golden ('octave (same rule)' column)")
#: key -> why: as DEFINITION, for the Octave golden: its raw column is reported, 'octave (same rule)' is held
#: to TIGHT, and the raw error must still exceed TOL
OCTAVE_DEFINITION: dict[str, str] = {
    "fuzzylite/mamdani/octave/investment_portfolio.fis": _OCT_HEDGES,
    "fuzzylite/original/mamdani/octave/investment_portfolio.fis": _OCT_HEDGES,
    "octave/investment_portfolio.fis": _OCT_HEDGES,
    "fuzzylite/original/takagi-sugeno/octave/sugeno_tip_calculator.fis": _OCT_HEDGES,
    "fuzzylite/takagi-sugeno/octave/sugeno_tip_calculator.fis": _OCT_HEDGES,
    "octave/sugeno_tip_calculator.fis": _OCT_HEDGES,
}

FILES = C.corpus_files()


def test_corpus_is_complete():
    """18 fuzzylite systems x (.fis .fll .fcl) with their tables, fuzzylite's originals, Octave's 6."""
    keys = {C.key(p) for p in FILES}
    assert len(keys) == 84, len(keys)
    assert sum(k.startswith("octave/") for k in keys) == 6
    assert set(EXPECTED_REFUSALS) <= keys and set(WIDER) <= keys and set(DEFINITION) <= keys
    assert set(OCTAVE_DEFINITION) <= keys
    assert set(C.PARTIAL) <= keys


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
    if k in DEFINITION:
        assert "fuzzylite (same rule)" in r.errors, f"{k}: no same-rule column for a definitional difference"
        assert r.errors["fuzzylite"] > C.TOL, f"{k} agrees within {C.TOL:g} now: remove it from DEFINITION"
        bound = float("inf")  # raw difference reported in docs/formats.md; the same-rule column is held below
    if k in OCTAVE_DEFINITION:
        assert "octave (same rule)" in r.errors, f"{k}: no Octave same-rule column for a definitional difference"
        assert r.errors["octave"] > C.TOL, f"{k} agrees with Octave within {C.TOL:g} now: remove it from OCTAVE_DEFINITION"
    for ref, err in r.errors.items():
        if ref == "octave" and k in OCTAVE_DEFINITION:
            continue  # raw difference reported in docs/formats.md; the same-rule column is held below
        if err != err:  # Octave refuses the file: the .fld comparison carries it
            assert "fuzzylite" in r.errors, f"{k}: Octave refuses it and there is no fuzzylite table"
            continue
        limit = C.TIGHT if "same" in ref else bound
        assert err <= limit, f"{k}: {ref}: max error {err:.3g} of the range > {limit:.3g}"


_EXPORTABLE = [p for p in FILES if C.key(p) not in EXPECTED_REFUSALS]


@pytest.mark.parametrize("path", _EXPORTABLE, ids=C.key)
def test_corpus_file_exports_or_refuses_in_one_line(path):
    """Every format writes every file the other tools wrote, or refuses it with an ExportError: never an
    internal error (fuzzylite's approximation example, a Sugeno `function` output, raised IndexError in the
    MATLAB and FML writers)."""
    import warnings

    from gfstool.errors import ExportError
    from gfstool.formats import ENTRIES, export
    from gfstool.io import load_fis

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = load_fis(path).spec
    for entry in ENTRIES:
        for opts in ({"dialect": "iec"}, {"dialect": "fuzzylite"}) if entry.name == "fcl" else ({},):
            try:
                text = export(spec, entry.name, **opts)
            except ExportError as exc:
                assert "\n" not in str(exc) and str(exc).strip(), (entry.name, str(exc))
                continue
            assert isinstance(text, str) and text, entry.name
