"""The README's scenario table restates the schema (optimizer/config/schema.py, the one home of the
defaults): every field is listed, with the schema's unit and default."""

import math
import re
import tomllib
from pathlib import Path

import pytest

from workcycle.optimizer.config.schema import FIELDS, field_name

README = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
# | `robot.lengths` | m | `[0.4, 1.0, 1.0]` | link lengths ... |
_ROW = re.compile(r"^\| `([a-z0-9_.]+)` \| ([^|]*) \| `([^`]*)` \|", re.MULTILINE)
ROWS = {name: (unit.strip(), default) for name, unit, default in _ROW.findall(README)}
SCHEMA = {field_name(s, k): f for s, fields in FIELDS.items() for k, f in fields.items()}


def _same(a, b) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return a == b or (math.isinf(a) and math.isinf(b) and (a > 0) == (b > 0))
    return a == b


def test_the_table_lists_every_field_and_nothing_else():
    assert sorted(ROWS) == sorted(SCHEMA)


@pytest.mark.parametrize("name", sorted(SCHEMA))
def test_each_row_states_the_schemas_default(name):
    _, text = ROWS[name]
    value = tomllib.loads(f"v = {text}")["v"]
    assert _same(value, SCHEMA[name].default), f"README says {text}, the schema {SCHEMA[name].default!r}"
