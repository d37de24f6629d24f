"""Batched plants: linear SISO systems from transfer functions or state space (``gfstool.plants.linear``)."""

from gfstool.plants.linear import LinearPlant, LinearPlantSpec, compile_linear, continuous_poles, interpolate_tf

__all__ = ["LinearPlant", "LinearPlantSpec", "compile_linear", "continuous_poles", "interpolate_tf"]
