"""The search space of the GA: per-gene bounds and integer flags. Knows nothing about fuzzy logic."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from gfstool.errors import SpecError


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class GeneSpace:
    """Box of G genes.

    lower, upper: (G,) float, inclusive bounds (``lower == upper`` is a fixed gene).
    integer: (G,) bool; an integer gene takes the values ``lower, lower + 1, ..., upper`` (e.g. a rule
    consequent ``0 .. k-1``), so its bounds must be integral.
    names: (G,) unique gene names; defaults to ``g0, g1, ...``.
    Arrays are stored as read-only copies.
    """

    lower: np.ndarray
    upper: np.ndarray
    integer: np.ndarray = field(default=None)  # type: ignore[assignment]
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        try:
            lower = np.asarray(self.lower, dtype=float).reshape(-1)
            upper = np.asarray(self.upper, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise SpecError(f"gene bounds must be numbers: {exc}") from None
        n = lower.size
        if upper.size != n:
            raise SpecError(f"gene space: {n} lower bounds but {upper.size} upper bounds")
        integer = np.zeros(n, bool) if self.integer is None else np.asarray(self.integer, dtype=bool).reshape(-1)
        if integer.size != n:
            raise SpecError(f"gene space: {n} genes but {integer.size} integer flags")
        names = tuple(str(s) for s in self.names) if self.names else tuple(f"g{i}" for i in range(n))
        if len(names) != n:
            raise SpecError(f"gene space: {n} genes but {len(names)} names")
        if len(set(names)) != n:
            dup = sorted({s for s in names if names.count(s) > 1})
            raise SpecError(f"gene space: duplicate gene names {dup}")
        for i in range(n):
            lo, hi = lower[i], upper[i]
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise SpecError(f"gene {names[i]!r}: bounds [{lo}, {hi}] must be finite")
            if lo > hi:
                raise SpecError(f"gene {names[i]!r}: lower bound {lo} exceeds upper bound {hi}")
            if integer[i] and (lo != np.round(lo) or hi != np.round(hi)):
                raise SpecError(f"integer gene {names[i]!r}: bounds [{lo}, {hi}] must be whole numbers")
        object.__setattr__(self, "lower", _frozen(lower))
        object.__setattr__(self, "upper", _frozen(upper))
        object.__setattr__(self, "integer", _frozen(integer))
        object.__setattr__(self, "names", names)

    @property
    def size(self) -> int:
        """Number of genes G."""
        return int(self.lower.size)

    def __len__(self) -> int:
        return self.size

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GeneSpace):
            return NotImplemented
        return (
            self.names == other.names
            and np.array_equal(self.lower, other.lower)
            and np.array_equal(self.upper, other.upper)
            and np.array_equal(self.integer, other.integer)
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def real(self) -> np.ndarray:
        """(G,) bool, True for real-valued genes."""
        return ~self.integer

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, G) uniform random genomes: real genes U[lower, upper], integer genes uniform on lower..upper."""
        X = rng.uniform(self.lower, self.upper, size=(n, self.size))
        if self.integer.any():
            lo = self.lower[self.integer].astype(np.int64)
            hi = self.upper[self.integer].astype(np.int64)
            X[:, self.integer] = rng.integers(lo, hi + 1, size=(n, lo.size))
        return np.clip(X, self.lower, self.upper)

    def clip(self, X: np.ndarray) -> np.ndarray:
        """Copy of X (n, G) clipped into the bounds, integer genes rounded."""
        X = np.clip(np.asarray(X, dtype=float), self.lower, self.upper)
        X[..., self.integer] = np.round(X[..., self.integer])
        return X

    def check(self, X: np.ndarray, what: str = "genome") -> np.ndarray:
        """X as a float (n, G) array; SpecError naming the gene if a value is non-finite, out of bounds or
        a non-integral value of an integer gene."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.ndim != 2 or X.shape[1] != self.size:
            raise SpecError(f"{what}: expected shape (n, {self.size}), got {np.shape(X)}")
        bad = ~np.isfinite(X) | (X < self.lower) | (X > self.upper)
        bad |= self.integer & (X != np.round(X))
        if bad.any():
            r, g = map(int, np.argwhere(bad)[0])
            kind = "integer " if self.integer[g] else ""
            raise SpecError(
                f"{what} row {r}: {kind}gene {self.names[g]!r} = {float(X[r, g])!r} is not a valid value in "
                f"[{self.lower[g]}, {self.upper[g]}]"
            )
        return X

    def index(self, name: str) -> int:
        """Column of the gene called ``name``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise SpecError(f"no gene named {name!r}") from None

    def to_dict(self) -> dict:
        """Plain-data form (for checkpoints)."""
        return {
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "integer": self.integer.tolist(),
            "names": list(self.names),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "GeneSpace":
        return cls(np.asarray(d["lower"], float), np.asarray(d["upper"], float), np.asarray(d["integer"], bool),
                   tuple(d["names"]))


def concat(*spaces: GeneSpace) -> GeneSpace:
    """One space whose genes are those of ``spaces`` in order (names must stay unique)."""
    if not spaces:
        raise SpecError("concat needs at least one gene space")
    return GeneSpace(
        np.concatenate([s.lower for s in spaces]),
        np.concatenate([s.upper for s in spaces]),
        np.concatenate([s.integer for s in spaces]),
        tuple(n for s in spaces for n in s.names),
    )


def from_bounds(bounds: dict[str, Sequence[float]], integer: Sequence[str] = ()) -> GeneSpace:
    """GeneSpace from ``{name: (lower, upper)}``; genes listed in ``integer`` are integer genes."""
    names = tuple(bounds)
    unknown = set(integer) - set(names)
    if unknown:
        raise SpecError(f"integer genes {sorted(unknown)} are not in the bounds")
    try:
        lo = [float(bounds[n][0]) for n in names]
        hi = [float(bounds[n][1]) for n in names]
    except (TypeError, ValueError, IndexError):
        raise SpecError("bounds must map each gene name to a pair (lower, upper)") from None
    return GeneSpace(np.array(lo), np.array(hi), np.array([n in set(integer) for n in names], bool), names)
