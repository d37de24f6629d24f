"""gfstool: genetic fuzzy systems for control.

Data flows one way: YAML spec (pydantic) -> compiled numpy arrays -> pure vectorized kernels.
"""

__version__ = "0.1.0"
