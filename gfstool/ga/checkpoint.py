"""Atomic, checksummed JSON checkpoints of GA state with exact float round trip.

The file is strict JSON (no NaN/Infinity literals) of the form ``{"checksum":"sha256:<64 hex>","state":STATE}``,
where the checksum is that of the exact bytes of STATE as written, so a checkpoint truncated or altered on disk
(a crash of the machine, a bad sector) is detected instead of resumed from. Encoding of what JSON lacks in STATE:
``{"__ndarray__": dtype, "shape": [...], "data": [...]}`` for numpy arrays and
``{"__float__": "nan" | "inf" | "-inf"}`` for non-finite floats (also inside array data): the GA's private state
must come back bit for bit, so it keeps this tagged form rather than the null rule of the documents users read
(``gfstool.rundir.jsonable``). Finite floats are written with ``repr`` precision, which round-trips every float64
exactly. Files without the checksum wrapper (written before it existed) still load.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from gfstool.errors import CheckpointWriteError, RunDirError, WriteError
from gfstool.files import atomic_target

_HEAD = '{"checksum":"sha256:'
_MID = '","state":'
_DIGITS = 64

_NONFINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


def _float(v: float) -> Any:
    if math.isfinite(v):
        return v
    return {"__float__": "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")}


#: types that ``to_jsonable`` returns unchanged (a float only when finite)
_PLAIN = frozenset((int, float, str, bool, type(None)))


def to_jsonable(obj: Any) -> Any:
    """Plain JSON data for ``obj`` (nested dicts/lists/tuples of scalars, numpy arrays and scalars)."""
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "biuf":
            raise TypeError(f"cannot checkpoint arrays of dtype {obj.dtype}")
        data = obj.ravel().tolist()
        if obj.dtype.kind == "f" and not np.isfinite(obj).all():  # finite floats stay as they are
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
        if all(type(v) in _PLAIN for v in obj):  # a row of plain scalars (history rows): no call per value
            return [v if type(v) is not float or math.isfinite(v) else _float(v) for v in obj]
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


def _digest(payload: str) -> str:
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()


def checkpoint_text(state: dict[str, Any]) -> str:
    """The file text of ``state``: the checksum wrapper around its strict-JSON encoding."""
    payload = json.dumps(to_jsonable(state), allow_nan=False, separators=(",", ":"))
    return f"{_HEAD}{_digest(payload)}{_MID}{payload}}}"


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any], previous: str | os.PathLike | None = None) -> Path:
    """Write ``state`` to ``path`` atomically: temp file in the same directory, fsync, ``os.replace``.
    A reader sees either the old file or the new one, never a partial write. ``previous``: first move the file
    being replaced there (once the new one is whole on disk), so it survives as the previous checkpoint."""
    path = Path(path)
    try:
        text = checkpoint_text(state)
    except (TypeError, ValueError) as exc:
        raise RunDirError(f"{path}: cannot serialize checkpoint: {exc}") from None
    try:
        with atomic_target(path, make_parents=False) as tmp:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            if previous is not None and path.exists():
                os.replace(path, previous)  # a kill from here to the rename: the loader takes ``previous``
    except WriteError as exc:
        raise CheckpointWriteError(str(exc).replace(": cannot write:", ": cannot write checkpoint:", 1)) from None
    return path


def _payload(text: str) -> str:
    """STATE's text of a checksummed file, checked; the whole text of a file without the wrapper."""
    if not text.startswith(_HEAD):
        return text
    start = len(_HEAD) + _DIGITS + len(_MID)
    digest = text[len(_HEAD):len(_HEAD) + _DIGITS]
    if text[len(_HEAD) + _DIGITS:start] != _MID or not text.endswith("}"):
        raise ValueError("truncated (the checksum wrapper is incomplete)")
    payload = text[start:-1]
    if _digest(payload) != digest:
        raise ValueError("checksum mismatch (the file was truncated or altered on disk)")
    return payload


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """State written by ``save_checkpoint``; RunDirError naming the path if missing, corrupt or failing its
    checksum."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise RunDirError(f"{path}: checkpoint not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{path}: cannot read checkpoint: {exc}") from None
    try:
        data = from_jsonable(json.loads(_payload(text)))
    except (ValueError, KeyError, TypeError) as exc:
        raise RunDirError(f"{path}: corrupt checkpoint: {exc}") from None
    if not isinstance(data, dict):
        raise RunDirError(f"{path}: corrupt checkpoint: top level is not an object")
    if not text.startswith(_HEAD) and ("checksum" in data or "state" in data):
        raise RunDirError(f"{path}: corrupt checkpoint: the checksum wrapper is damaged")
    return data
