"""The one JSON policy of every file and every ``--json`` output.

Arrays become lists, NumPy scalars Python numbers, paths strings, and a non-finite number (a
diverged replay, an unbounded limit) becomes null: the output is strict JSON that any reader
accepts, never ``NaN`` or ``Infinity``.
"""

from __future__ import annotations

import enum
import json
import math
from pathlib import Path

import numpy as np

__all__ = ["jsonable", "dumps"]


def jsonable(obj):
    """obj with every value turned into what strict JSON holds (see the module docstring)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, enum.Enum):
        return jsonable(obj.value)
    if obj is None or isinstance(obj, str):
        return obj
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


def dumps(obj) -> str:
    """obj as indented strict JSON."""
    return json.dumps(jsonable(obj), indent=2, allow_nan=False)
