"""Fuzzy gain scheduling: a ``gains_fn(e, e_int, e_der) -> (Kp, Ki, Kd)`` backed by ``gfstool.fis.evaluate``.

The author's scaling (C code ``f4_control.c``): each signal ``v`` in ``(e, e_int, e_der)`` enters a FIS as
``(v + 2.5) / 5`` (so [-2.5, 2.5] maps onto [0, 1]; the FIS clips beyond its range when ``clip_inputs``), and
each FIS output ``y`` in [0, 1] becomes a gain ``Kp = 20 y``, ``Ki = 5 y``, ``Kd = 10 y``. The error is the
signed error ``r - y`` (the C code's ``ep``), although the thesis text says "absolute error".

Arrangements, each a tuple of ``FisBlock``:
- ``mimo_arrangement``: one FIS, inputs ``(e, e_int, e_der)``, outputs ``(Kp, Ki, Kd)`` (the thesis text);
- ``three_fis_arrangement``: ``e -> Kp``, ``(e, e_int) -> Ki``, ``(e, e_der) -> Kd`` (thesis-notes' reading
  of the C implementation).
Any other wiring is a tuple of blocks naming which signals feed a FIS and which gains it drives.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gfstool.errors import SimulationError
from gfstool.fis import CompiledFis, FisParams, evaluate

SIGNALS = ("e", "e_int", "e_der")
GAINS = ("Kp", "Ki", "Kd")
THESIS_IN_OFFSET = 2.5
THESIS_IN_SCALE = 5.0
THESIS_OUT_SCALE = (20.0, 5.0, 10.0)


@dataclass(frozen=True, eq=False)
class FisBlock:
    """One FIS in an arrangement: ``inputs`` are indices into ``SIGNALS``, ``outputs`` into ``GAINS``.

    ``params`` holds the individuals (``P`` of them, or 1 to share); None uses the spec's own parameters.
    """

    fis: CompiledFis
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]
    params: FisParams | None = None

    def __post_init__(self) -> None:
        if len(self.inputs) != self.fis.n_in:
            raise SimulationError(f"FIS has {self.fis.n_in} inputs but the block wires {len(self.inputs)}")
        if len(self.outputs) != self.fis.n_out:
            raise SimulationError(f"FIS has {self.fis.n_out} outputs but the block wires {len(self.outputs)}")
        if any(i not in range(3) for i in self.inputs + self.outputs):
            raise SimulationError("block inputs/outputs must be indices 0..2 into (e, e_int, e_der) / (Kp, Ki, Kd)")


def _params_for(block: FisBlock, P: int) -> FisParams:
    p = block.fis.params(1) if block.params is None else block.params
    if p.size == P:
        return p
    if p.size == 1:
        return FisParams(*(np.broadcast_to(a, (P,) + a.shape[1:]) for a in p))
    raise SimulationError(f"FIS params hold {p.size} individuals but the loop runs {P}")


@dataclass(frozen=True, eq=False)
class FuzzyGains:
    """``gains_fn`` over blocks; every gain must be driven by exactly one block output.

    ``in_offset``/``in_scale``: scalars (F-4) or arrays broadcasting against the signals ``(P, S, 3)`` (one
    per signal, or per simulation); ``out_scale``: three scalars or arrays broadcasting against ``(P, S)``.
    """

    blocks: tuple[FisBlock, ...]
    in_offset: float | np.ndarray = THESIS_IN_OFFSET
    in_scale: float | np.ndarray = THESIS_IN_SCALE
    out_scale: tuple[float, float, float] | tuple[np.ndarray, ...] = THESIS_OUT_SCALE

    def __post_init__(self) -> None:
        driven = [o for b in self.blocks for o in b.outputs]
        if sorted(driven) != [0, 1, 2]:
            names = [GAINS[o] for o in driven]
            raise SimulationError(f"each of Kp, Ki, Kd must be driven by exactly one FIS output, got {names}")
        if not np.all(np.asarray(self.in_scale) > 0):
            raise SimulationError("in_scale must be positive")

    def __call__(self, e: np.ndarray, e_int: np.ndarray, e_der: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signals ``(P, S)`` -> gains ``(P, S)`` each."""
        P, S = np.shape(e)
        sig = (np.stack([e, e_int, e_der], axis=-1) + self.in_offset) / self.in_scale  # (P, S, 3)
        gains: list[np.ndarray | None] = [None, None, None]
        for b in self.blocks:
            y = evaluate(b.fis, _params_for(b, P), sig[..., list(b.inputs)])  # (P, S, n_out)
            for j, o in enumerate(b.outputs):
                gains[o] = self.out_scale[o] * y[..., j]
        return gains[0], gains[1], gains[2]  # type: ignore[return-value]


def mimo_arrangement(fis: CompiledFis, params: FisParams | None = None) -> tuple[FisBlock, ...]:
    """One FIS: ``(e, e_int, e_der) -> (Kp, Ki, Kd)``."""
    return (FisBlock(fis, (0, 1, 2), (0, 1, 2), params),)


def three_fis_arrangement(fis_kp: CompiledFis, fis_ki: CompiledFis, fis_kd: CompiledFis,
                          params: Sequence[FisParams | None] = (None, None, None)) -> tuple[FisBlock, ...]:
    """Three FISs: ``e -> Kp``, ``(e, e_int) -> Ki``, ``(e, e_der) -> Kd``."""
    p = tuple(params)
    if len(p) != 3:
        raise SimulationError("three_fis_arrangement needs three params entries")
    return (FisBlock(fis_kp, (0,), (0,), p[0]), FisBlock(fis_ki, (0, 1), (1,), p[1]),
            FisBlock(fis_kd, (0, 2), (2,), p[2]))
