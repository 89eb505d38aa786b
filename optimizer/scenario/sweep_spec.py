"""A sweep's spec: a base scenario and its axes, expanded into the scenarios of its points.

A spec is a TOML file::

    name = "placement"          # default: the file's name
    scenario = "ur5e"           # the base scenario: a path (relative to the spec) or a shipped name
    seed = 1                    # the sweep's seed; point i runs with point_seed(seed, i)
    sample = 16                 # optional: a seeded sample of 16 points instead of the grid
    files = ["a.toml", ...]     # optional: a list of scenario files instead of axes

    [set]                       # fields set on every point
    "search.max_evaluations" = 4000

    [[axis]]                    # a grid axis: its values, or range = [lo, hi, count]
    field = "robot.base[0]"     # any scenario field, "section.key", an entry "...[i]", or a
    values = [-0.2, 0.0, 0.2]   # point's part "task.end.point[2]"
    [[axis]]
    field = "robot.payload"
    range = [1.0, 3.0, 5]       # 1.0, 1.5, ..., 3.0 (with sample: the range [lo, hi] drawn from)

Without ``sample`` or ``files`` the points are the grid of every combination of the axes' values,
the last axis varying fastest. With ``sample = N`` each point draws every axis uniformly from its
range, from numpy.random.default_rng(seed). Every value is checked against the scenario schema
before anything runs, so that a bad spec fails at once, naming the field.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import tomllib
from pathlib import Path

import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.files import MAX_SCENARIO_BYTES, read_text
from workcycle.optimizer.config.schema import FIELDS, SEED_MAX, check_tables, default
from workcycle.optimizer.scenario.loader import ASSETS, resolve_path, to_toml

__all__ = ["MAX_POINTS", "SweepPoint", "SweepSpec", "load_spec", "point_seed"]

#: Most points one sweep may have (a grid's product of axis lengths, a sample's N, the files).
MAX_POINTS = 100_000
#: The keys of a spec's top level, and of an [[axis]] table.
_SPEC_KEYS = ("name", "description", "scenario", "seed", "sample", "files", "set", "axis")
_AXIS_KEYS = ("field", "values", "range")
#: A field path: section.key, an optional point part (.point, .near, .joints), an optional [index].
_FIELD = re.compile(r"^([a-z_]+)\.([a-z_]+)(?:\.([a-z_]+))?(?:\[(\d{1,3})\])?$")


def point_seed(seed: int, index: int) -> int:
    """The seed of a sweep's point ``index``: numpy's SeedSequence of (seed, index), 63 bits, so
    that it is a scenario seed (<= SEED_MAX) and independent of every other point's."""
    state = np.random.SeedSequence(entropy=seed, spawn_key=(index,)).generate_state(1, np.uint64)[0]
    return int(state) & SEED_MAX


@dataclasses.dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep: index, the axes' values (field -> value; for a list of files,
    "scenario" -> the file), the TOML text of its scenario, the file relative paths in it are
    taken from, and its seed."""

    index: int
    values: dict
    text: str
    source: Path
    seed: int


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A checked spec: name, seed, the axes' fields (in order) and every point."""

    name: str
    description: str
    seed: int
    fields: tuple[str, ...]
    points: tuple[SweepPoint, ...]
    source: Path


def _field_path(name) -> tuple[str, str, str | None, int | None]:
    """(section, key, point part, index) of an axis's field; InputError names it when the
    schema has no such field or it has no such part."""
    where = f"axis.{name}"
    m = _FIELD.match(name) if isinstance(name, str) else None
    if m is None:
        raise InputError("axis.field", f"expected a scenario field such as robot.payload or robot.base[0], "
                         f"got {str(name)[:60]!r}")
    section, key, part, index = m.group(1), m.group(2), m.group(3), m.group(4)
    if section not in FIELDS or section == "" or key not in FIELDS[section]:
        raise InputError(where, "unknown scenario field")
    kind = FIELDS[section][key].kind
    if kind == "str" and key in ("mjcf", "site"):
        raise InputError(where, "not a field a sweep can vary")
    if (part is not None) != (kind == "point") or part not in (None, "point", "near", "joints"):
        raise InputError(where, "unknown scenario field" if part else "a task point: sweep its point, "
                         "near or joints (task.end.point or task.end.point[0])")
    if index is not None and kind not in ("joints", "vec3s", "pose", "point"):
        raise InputError(where, f"{section}.{key} is not a list")
    return section, key, part, None if index is None else int(index)


def _set(raw: dict, name: str, value) -> None:
    """Set field ``name`` of a parsed scenario document to value, in place."""
    section, key, part, index = _field_path(name)
    table = raw.setdefault(section, {})
    if not isinstance(table, dict):
        raise InputError(section, f"expected a table [{section}] in the base scenario")
    if part is not None:
        point = table.setdefault(key, copy.deepcopy(default(section, key)))
        if not isinstance(point, dict) or (index is not None and part not in point):
            raise InputError(f"axis.{name}", f"the base scenario's {section}.{key} has no {part}")
        table, key = point, part
    if index is None:
        table[key] = value
        return
    current = table.get(key, default(section, key) if part is None else None)
    if not isinstance(current, list) or index >= len(current):
        raise InputError(f"axis.{name}", f"the base scenario's value {current!r} has no entry {index}")
    table[key] = [*current[:index], value, *current[index + 1:]]


def _checked(raw: dict, name: str) -> None:
    """Check a document with one more field set (the schema's checks), naming the axis."""
    try:
        check_tables(raw)
    except InputError as e:
        raise InputError(f"axis.{name}" if name else e.field, e.reason) from None


def _axis(i: int, ax, sampled: bool) -> tuple[str, list]:
    """An [[axis]] table: its field and its values (for a sample: [lo, hi])."""
    if not isinstance(ax, dict):
        raise InputError(f"axis[{i}]", "expected a table with field and values or range")
    unknown = sorted(set(ax) - set(_AXIS_KEYS))
    if unknown:
        raise InputError(f"axis[{i}].{unknown[0]}", "unknown key")
    if "field" not in ax:
        raise InputError(f"axis[{i}]", "has no field")
    name = ax["field"]
    _field_path(name)
    where = f"axis.{name}"
    if ("values" in ax) == ("range" in ax):
        raise InputError(where, "give either values or range")
    if "values" in ax:
        if sampled:
            raise InputError(f"{where}.values", "a sample draws from range = [lo, hi]")
        values = ax["values"]
        if not isinstance(values, list):
            raise InputError(f"{where}.values", f"expected a list, got {str(values)[:40]!r}")
        if not values:
            raise InputError(f"{where}.values", "is empty")
        return name, values
    r = ax["range"]
    need = 2 if sampled else 3
    if (not isinstance(r, list) or len(r) != need
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)
            or not all(math.isfinite(v) for v in r[:2])):
        form = "[lo, hi]" if sampled else "[lo, hi, count]"
        raise InputError(f"{where}.range", f"expected {form} with finite numbers, got {str(r)[:60]}")
    if not sampled:
        if not isinstance(r[2], int) or r[2] < 1:
            raise InputError(f"{where}.range", f"count must be a whole number >= 1, got {r[2]!r}")
        if r[2] > MAX_POINTS:
            raise InputError(f"{where}.range", f"count {r[2]:,} is more than {MAX_POINTS:,} points")
        # rounded to 12 digits of the range's scale: steps of 0.1 give 0.1 and 0, not
        # 0.09999999999999999 and 2.8e-17
        scale = max(abs(r[0]), abs(r[1]))
        digits = 12 - int(math.floor(math.log10(scale))) if scale > 0 else 0
        return name, [round(float(v), digits) + 0.0 for v in np.linspace(r[0], r[1], r[2])]
    if r[1] < r[0]:
        raise InputError(f"{where}.range", f"lo must be <= hi, got {r}")
    return name, [float(r[0]), float(r[1])]


def _document(path: Path, field: str) -> dict:
    text = read_text(path, field, MAX_SCENARIO_BYTES)
    try:
        return tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as e:
        raise InputError(field, f"{str(path)!r} is not valid TOML: {str(e).splitlines()[0][:100]}") from None


def _int(data: dict, key: str, lo: int, hi: int, default_value: int | None) -> int | None:
    v = data.get(key, default_value)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise InputError(key, f"must be a whole number in [{lo}, {hi:,}], got {str(v)[:40]}")
    return v


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep spec (module docstring; a bare name such as ``sweep_base`` is a
    shipped one, ``assets/sweep_base.toml``) and expand its points.

    Raises:
      InputError: naming the spec's key or the axis's field, for anything that cannot run: an
        unknown key or field, an empty axis, a value the scenario schema refuses, more than
        MAX_POINTS points.
    """
    p = Path(path)
    if not p.exists() and p.name == str(path) and not p.suffix and (ASSETS / f"{path}.toml").is_file():
        p = ASSETS / f"{path}.toml"  # a shipped spec by name
    data = _document(p, "spec")
    unknown = sorted(set(data) - set(_SPEC_KEYS))
    if unknown:
        raise InputError(unknown[0], "unknown key")
    seed = _int(data, "seed", 0, SEED_MAX, 1)
    sample = _int(data, "sample", 1, MAX_POINTS, None)
    name = data.get("name", p.stem)
    description = data.get("description", "")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]{1,64}", name):
        raise InputError("name", f"expected 1 to 64 letters, digits, '_', '.' or '-', got {str(name)[:40]!r}")
    if not isinstance(description, str):
        raise InputError("description", "expected a string")
    fixed = data.get("set", {})
    if not isinstance(fixed, dict):
        raise InputError("set", "expected a table of scenario fields")
    axes = data.get("axis", [])
    if not isinstance(axes, list):
        raise InputError("axis", "expected [[axis]] tables")
    files = data.get("files")
    if files is not None:
        if axes or sample is not None:
            raise InputError("files", "a list of scenario files takes no axis and no sample")
        if not isinstance(files, list) or not files or not all(isinstance(f, str) for f in files):
            raise InputError("files", "expected a non-empty list of scenario files")
        if len(files) > MAX_POINTS:
            raise InputError("files", f"{len(files):,} files is more than {MAX_POINTS:,} points")
        bases = [(f, resolve_path(f) if not (p.parent / f).exists() else p.parent / f) for f in files]
        pts = []
        for i, (f, path_i) in enumerate(bases):
            raw = _document(path_i, "files")
            for k, v in fixed.items():
                _set(raw, k, v)
            _checked(raw, "")
            pts.append(SweepPoint(i, {"scenario": f}, to_toml(raw), path_i.resolve(), point_seed(seed, i)))
        return SweepSpec(name, description, seed, ("scenario",), tuple(pts), p.resolve())
    if "scenario" not in data or not isinstance(data["scenario"], str):
        raise InputError("scenario", "name the base scenario: a file or a shipped scenario's name")
    base_path = p.parent / data["scenario"]
    base_path = base_path if base_path.exists() else resolve_path(data["scenario"])
    base = _document(base_path, "scenario")
    for k, v in fixed.items():
        _set(base, k, v)
        _checked(base, k)
    if not axes:
        raise InputError("axis", "the spec has no axis: give at least one [[axis]] (or files)")
    parsed = [_axis(i, ax, sample is not None) for i, ax in enumerate(axes)]
    names = [n for n, _ in parsed]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InputError(f"axis.{dup}", "appears twice")
    for n, values in parsed:  # each value alone on the base: the schema names a bad one
        for v in values:
            raw = copy.deepcopy(base)
            _set(raw, n, v)
            _checked(raw, n)
    if sample is None:
        count = math.prod(len(v) for _, v in parsed)
        if count > MAX_POINTS:
            raise InputError("axis", f"the grid has {count:,} points, more than {MAX_POINTS:,}")
        grid = np.array(np.meshgrid(*[np.arange(len(v)) for _, v in parsed], indexing="ij")).reshape(len(parsed), -1).T
        combos = [[parsed[a][1][j] for a, j in enumerate(row)] for row in grid]
    else:
        rng = np.random.default_rng(seed)
        draws = [rng.uniform(lo, hi, sample) for _, (lo, hi) in parsed]
        combos = [[float(d[i]) for d in draws] for i in range(sample)]
    pts = []
    for i, combo in enumerate(combos):
        raw = copy.deepcopy(base)
        for n, v in zip(names, combo, strict=True):
            _set(raw, n, v)
        pts.append(SweepPoint(i, dict(zip(names, combo, strict=True)), to_toml(raw), base_path.resolve(),
                              point_seed(seed, i)))
    return SweepSpec(name, description, seed, tuple(names), tuple(pts), p.resolve())
