"""The one JSON policy of every file and every ``--json`` output.

Arrays become lists, NumPy scalars Python numbers, paths strings, and a non-finite number (a
diverged replay, an unbounded limit, a joint that never starts) becomes null: the output is
strict JSON that any reader accepts, never ``NaN`` or ``Infinity``.

A null is never left unexplained. Where a value of key ``k`` in a dict is, or holds (in a list
or an array), a non-finite number, the dict also gets ``"k_note"``, which says what each null
stood for, e.g. ``"cycle_time_note": "null: infinite"`` or ``"duration_note": "null at [0]:
infinite"``. The producer of a report may give the reason itself: a ``"k_note"`` it puts in the
dict (e.g. ``"infinite: joint 1 never starts"``) is kept as it is. A null that the producer put
there as None (no value) gets no note. A non-finite number outside any dict (a bare list) has
nowhere for a note and is written as null only.
"""

from __future__ import annotations

import enum
import json
import math
from pathlib import Path

import numpy as np

__all__ = ["NOTE_SUFFIX", "jsonable", "dumps", "nonfinite_note"]

#: The suffix of the key that explains a key's nulls.
NOTE_SUFFIX = "_note"


def _what(v: float) -> str:
    return "not a number" if math.isnan(v) else ("infinite" if v > 0 else "minus infinite")


def _nonfinite(obj, at: str = ""):
    """(index, float) of every non-finite number of a number, list, tuple or array (not
    looking into dicts, which note their own)."""
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    if isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            if type(v) is float:  # the common case, without a nested generator
                if not math.isfinite(v):
                    yield f"{at}[{i}]", v
            else:
                yield from _nonfinite(v, f"{at}[{i}]")
    elif isinstance(obj, (float, np.floating)) and not math.isfinite(float(obj)):
        yield at, float(obj)


def nonfinite_note(value) -> str | None:
    """The note that explains value's nulls ("null: infinite", "null at [0]: infinite; null at
    [2]: not a number"), or None if value holds no non-finite number."""
    parts = [f"null{' at ' + at if at else ''}: {_what(v)}" for at, v in _nonfinite(value)]
    return "; ".join(parts) if parts else None


def jsonable(obj):
    """obj with every value turned into what strict JSON holds (see the module docstring)."""
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            out[str(k)] = jsonable(v)
        for k, v in obj.items():
            note = nonfinite_note(v)
            if note is not None and f"{k}{NOTE_SUFFIX}" not in out:
                out[f"{k}{NOTE_SUFFIX}"] = note
        return out
    if isinstance(obj, (list, tuple)):  # a finite float as is (the common case), the rest by type
        return [v if type(v) is float and math.isfinite(v) else jsonable(v) for v in obj]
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
    """obj as indented strict JSON (``allow_nan=False``: a non-finite number that escaped
    :func:`jsonable` is a bug, and raises)."""
    return json.dumps(jsonable(obj), indent=2, allow_nan=False)
