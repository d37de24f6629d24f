"""Hedges: functions [0, 1] -> [0, 1] applied to a clause's degree, with fuzzylite's definitions.

A clause ``x is not very Good`` applies its hedges from the term outwards (``very`` first, then ``not``), as
fuzzylite's ``Antecedent::activationDegree`` does (reverse order of the written hedges). A consequent's
hedges (``then u is very Low``) apply to the rule's (weighted) strength for that output.

Definitions (fuzzylite 6.0, ``fuzzylite/src/hedge/*.cpp``; unchanged in fuzzylite 7 and pyfuzzylite 8):

==========  =====================================================  ==========================
hedge       h(x)                                                   source
==========  =====================================================  ==========================
not         1 - x                                                  ``Not.cpp``
somewhat    sqrt(x)                                                ``Somewhat.cpp``
very        x^2                                                    ``Very.cpp``
extremely   2 x^2 if x <= 0.5 else 1 - 2 (1 - x)^2                 ``Extremely.cpp``
seldom      sqrt(x / 2) if x <= 0.5 else 1 - sqrt((1 - x) / 2)     ``Seldom.cpp``
any         1                                                      ``Any.cpp``
==========  =====================================================  ==========================

Compiled chains are int arrays of codes (``CODE``), innermost hedge first, padded with 0 (identity).
"""

from __future__ import annotations

import math

import numpy as np

from gfstool.fis._jit import jit as _jit

#: hedge names in the order of their codes 1..6 (0: no hedge)
HEDGES = ("not", "somewhat", "very", "extremely", "seldom", "any")
CODE = {h: k + 1 for k, h in enumerate(HEDGES)}
NOT, SOMEWHAT, VERY, EXTREMELY, SELDOM, ANY = (CODE[h] for h in HEDGES)


def split_value(value: str) -> tuple[tuple[str, ...], str | None]:
    """A clause value ``'not very Good'`` -> ``(('not', 'very'), 'Good')`` (hedges lower case, as written, outer
    first); a value ending in ``any`` has no term: ``'not any'`` -> ``(('not', 'any'), None)``. The last word is
    the term, so a term may itself be called ``very``. ValueError naming an unknown hedge."""
    from gfstool.spec.wording import did_you_mean

    words = value.split()
    if not words:
        raise ValueError("empty clause value")
    if words[-1].lower() == "any":
        head, term = words, None
    else:
        head, term = words[:-1], words[-1]
    hedges = tuple(w.lower() for w in head)
    for w in hedges:
        if w not in CODE:
            raise ValueError(f"unknown hedge {w!r}{did_you_mean(w, HEDGES)}; hedges are {', '.join(HEDGES)}")
    if "any" in hedges[:-1] or (term is not None and "any" in hedges):
        raise ValueError(f"'any' ends a clause (it takes no term), got {value!r}")
    return hedges, term


def chain_codes(hedges: tuple[str, ...]) -> list[int]:
    """Codes of a written hedge chain, innermost (nearest the term) first."""
    return [CODE[h] for h in reversed(hedges)]


def words(codes: np.ndarray, negated: bool = False) -> str:
    """A compiled chain (innermost first, 0-padded) as the words written before the term (``'not very '``);
    ``negated``: a lone ``not`` held in ``neg``."""
    ws = [HEDGES[int(k) - 1] for k in np.asarray(codes)[::-1] if k]
    return " ".join((["not"] if negated else []) + ws) + (" " if negated or ws else "")


def clause_text(var: str, codes: np.ndarray, negated: bool, term: str) -> str:
    """``'x is not very Good'``; a chain ending in ``any`` takes no term (``'x is not any'``)."""
    w = words(codes, negated)
    return f"{var} is {w.rstrip()}" if w.rstrip().endswith("any") else f"{var} is {w}{term}"


def np_hedge(code: int, m: np.ndarray) -> np.ndarray:
    """Hedge ``code`` applied to degrees ``m`` (any shape)."""
    if code == NOT:
        return 1.0 - m
    if code == SOMEWHAT:
        return np.sqrt(m)
    if code == VERY:
        return m * m
    if code == EXTREMELY:
        return np.where(m <= 0.5, 2.0 * m * m, 1.0 - 2.0 * (1.0 - m) * (1.0 - m))
    if code == SELDOM:
        with np.errstate(invalid="ignore"):
            return np.where(m <= 0.5, np.sqrt(0.5 * m), 1.0 - np.sqrt(0.5 * (1.0 - m)))
    if code == ANY:
        return np.ones_like(m)
    return m


def np_chain(codes: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Degrees ``m (..., J)`` with chain ``codes (J, H)`` applied per column (innermost first)."""
    m = np.array(m, dtype=float, copy=True)
    for j in range(codes.shape[0]):
        for h in range(codes.shape[1]):
            if codes[j, h]:
                m[..., j] = np_hedge(int(codes[j, h]), m[..., j])
    return m


@_jit
def nb_hedge(code, m):
    """One hedge at one degree (numba)."""
    if code == NOT:
        return 1.0 - m
    if code == SOMEWHAT:
        return math.sqrt(m)
    if code == VERY:
        return m * m
    if code == EXTREMELY:
        return 2.0 * m * m if m <= 0.5 else 1.0 - 2.0 * (1.0 - m) * (1.0 - m)
    if code == SELDOM:
        return math.sqrt(0.5 * m) if m <= 0.5 else 1.0 - math.sqrt(0.5 * (1.0 - m))
    if code == ANY:
        return 1.0
    return m


@_jit
def nb_chain(codes, r, i, m):
    """Chain ``codes[r, i, :]`` (innermost first, 0-padded) applied to degree m (numba)."""
    for h in range(codes.shape[2]):
        k = codes[r, i, h]
        if k == 0:
            break
        m = nb_hedge(k, m)
    return m
