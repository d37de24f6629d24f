"""The optimizers by name (``ga.optimizer``), built from a spec and restored from a checkpointed state."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from gfstool.errors import SpecError
from gfstool.ga import batch
from gfstool.ga import engine
from gfstool.ga.cma import CmaEs
from gfstool.ga.engine import GeneticAlgorithm
from gfstool.ga.optimizer import Optimizer, Repair
from gfstool.ga.pso import ParticleSwarm
from gfstool.ga.shade import Shade
from gfstool.ga.space import GeneSpace
from gfstool.spec.ga import GaSpec
from gfstool.spec.wording import did_you_mean

REGISTRY: dict[str, type[Optimizer]] = {"ga": GeneticAlgorithm, "shade": Shade, "cmaes": CmaEs,
                                        "pso": ParticleSwarm}


def optimizer_class(name: str) -> type[Optimizer]:
    """The class called ``name``; SpecError with the closest name otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise SpecError(f"ga.optimizer: unknown optimizer {name!r}{did_you_mean(name, REGISTRY)}; expected one of "
                        f"{', '.join(REGISTRY)}") from None


def make_optimizer(space: GeneSpace, spec: GaSpec | None = None, repair: Repair | None = None,
                   initial: np.ndarray | None = None, seed: int | np.random.SeedSequence | None = None) -> Optimizer:
    """The optimizer ``spec.optimizer`` names (the thesis GA by default), arguments as ``GeneticAlgorithm``'s."""
    spec = spec if spec is not None else GaSpec()
    return optimizer_class(spec.optimizer)(space, spec, repair=repair, initial=initial,  # type: ignore[call-arg]
                                           seed=seed)


def restore_optimizer(state: Mapping[str, Any], repair: Repair | None = None) -> Optimizer:
    """The optimizer a ``state_dict()`` came from, restored (GA states of every version included)."""
    if not isinstance(state, Mapping):
        raise SpecError("not an optimizer state")
    if state.get("format") == engine.STATE_FORMAT:
        return GeneticAlgorithm.from_state_dict(state, repair=repair)
    if state.get("format") == batch.STATE_FORMAT:
        return optimizer_class(str(state.get("optimizer"))).from_state_dict(state, repair=repair)
    raise SpecError(f"not an optimizer state (format {state.get('format')!r}; expected {engine.STATE_FORMAT!r} or "
                    f"{batch.STATE_FORMAT!r})")
