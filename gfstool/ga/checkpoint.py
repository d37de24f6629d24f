"""Atomic JSON checkpoints of GA state with exact float round trip.

The file is strict JSON (no NaN/Infinity literals). Encoding of what JSON lacks:
``{"__ndarray__": dtype, "shape": [...], "data": [...]}`` for numpy arrays and
``{"__float__": "nan" | "inf" | "-inf"}`` for non-finite floats (also inside array data). Finite floats are
written with ``repr`` precision, which round-trips every float64 exactly.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from gfstool.errors import RunDirError
from gfstool.files import atomic_write_text

_NONFINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


def _float(v: float) -> Any:
    if math.isfinite(v):
        return v
    return {"__float__": "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")}


def to_jsonable(obj: Any) -> Any:
    """Plain JSON data for ``obj`` (nested dicts/lists/tuples of scalars, numpy arrays and scalars)."""
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "biuf":
            raise TypeError(f"cannot checkpoint arrays of dtype {obj.dtype}")
        data = obj.ravel().tolist()
        if obj.dtype.kind == "f":
            data = [_float(v) for v in data]
        return {"__ndarray__": obj.dtype.str, "shape": list(obj.shape), "data": data}
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _float(float(obj))
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    raise TypeError(f"cannot checkpoint a value of type {type(obj).__name__}")


def from_jsonable(obj: Any) -> Any:
    """Inverse of ``to_jsonable`` (tuples come back as lists)."""
    if isinstance(obj, dict):
        if "__ndarray__" in obj:
            data = [from_jsonable(v) for v in obj["data"]]
            return np.array(data, dtype=np.dtype(obj["__ndarray__"])).reshape(obj["shape"])
        if "__float__" in obj:
            return _NONFINITE[obj["__float__"]]
        return {k: from_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [from_jsonable(v) for v in obj]
    return obj


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> Path:
    """Write ``state`` to ``path`` atomically: temp file in the same directory, fsync, ``os.replace``.
    A reader sees either the old file or the new one, never a partial write."""
    path = Path(path)
    try:
        text = json.dumps(to_jsonable(state), allow_nan=False, separators=(",", ":"))
    except (TypeError, ValueError) as exc:
        raise RunDirError(f"{path}: cannot serialize checkpoint: {exc}") from None
    try:
        atomic_write_text(path, text, make_parents=False)
    except OSError as exc:
        raise RunDirError(f"{path}: cannot write checkpoint: {exc.strerror or exc}") from None
    return path


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """State written by ``save_checkpoint``; RunDirError naming the path if missing or corrupt."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise RunDirError(f"{path}: checkpoint not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{path}: cannot read checkpoint: {exc}") from None
    try:
        data = from_jsonable(json.loads(text))
    except (ValueError, KeyError, TypeError) as exc:
        raise RunDirError(f"{path}: corrupt checkpoint: {exc}") from None
    if not isinstance(data, dict):
        raise RunDirError(f"{path}: corrupt checkpoint: top level is not an object")
    return data
