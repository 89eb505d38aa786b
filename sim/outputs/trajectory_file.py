"""Joint trajectory files, CSV or Parquet: read one for ``workcycle validate --trajectory``, write
one for ``workcycle export``.

**Columns** (:func:`column_names`), for an arm of n joints, by name in any order:

* ``t``: time [s];
* ``q1``..``qn``: joint angles [rad];
* optional ``qd1``..``qdn``: joint velocities [rad/s], and with them optional ``qdd1``..``qddn``:
  accelerations [rad/s²];
* optional ``tau1``..``taun``: joint torques [N·m] (``workcycle export`` writes the analytic ones);
* optional ``payload``: the mass the arm carries from each sample until the next [kg] (a cell's
  part; ``workcycle export`` writes it for a cycle of moves).

A group is given whole or not at all. CSV: one header line of these names, then one line of
numbers per sample, comma-separated (a UTF-8 byte-order mark is allowed). Parquet: one numeric
column per name (each field's metadata ``unit`` gives its unit in files written here).

:func:`read` checks the file itself (a regular file, UTF-8 text or Parquet, a header of these
names for the scenario's n, a finite number in every cell) and returns its columns; what the
values must satisfy (times, ranges, limits) is the replay's to check
(:func:`workcycle.sim.validate.reference.reference`). Every error is one line naming the file and,
for a cell, its line (CSV, counting the header as line 1) or row (Parquet, counting from 1) and
column. :func:`write` writes a file atomically and never over an existing one.
"""

from __future__ import annotations

import csv
import dataclasses
import errno
import io
import math
import os
import re
import secrets
from pathlib import Path

import numpy as np

from workcycle.optimizer.base import files
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import one_line
from workcycle.sim.outputs.rundir import STAGING

__all__ = ["FORMATS", "GROUPS", "MAX_TRAJECTORY_BYTES", "UNITS", "Table", "column_names", "read", "write"]

#: The file formats, by the suffix of their files.
FORMATS = {"csv": ".csv", "parquet": ".parquet"}
#: The column groups in file order; each but t and payload has one column per joint (q1..qn).
GROUPS = ("t", "q", "qd", "qdd", "tau", "payload")
#: The groups of a single column, named as the group.
_SINGLE = ("t", "payload")
#: The unit of each group's columns.
UNITS = {"t": "s", "q": "rad", "qd": "rad/s", "qdd": "rad/s²", "tau": "N·m", "payload": "kg"}
#: Largest trajectory file read [bytes]: a minute of a 7-joint arm at 1 kHz with every column is
#: about 15 MB of CSV.
MAX_TRAJECTORY_BYTES = 256 << 20

_JOINT_COLUMN = re.compile(r"(q|qd|qdd|tau)([1-9][0-9]{0,3})")


@dataclasses.dataclass(frozen=True, eq=False)
class Table:
    """The columns of a trajectory file, m samples of n joints.

    Attributes:
      path: the file.
      t: (m,) times [s].
      q: (m, n) joint angles [rad].
      qd, qdd: (m, n) velocities [rad/s] and accelerations [rad/s²], or None where not given.
      tau: (m, n) torques [N·m], or None.
      payload: (m,) what the arm carries from each sample on [kg], or None.
      lines: (m,) where each sample is in the file: its line (CSV) or row (Parquet) number.
      unit: "line" or "row", what lines count.
    """

    path: Path
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None
    qdd: np.ndarray | None
    tau: np.ndarray | None
    payload: np.ndarray | None
    lines: np.ndarray
    unit: str

    def where(self, i: int) -> str:
        """Sample i's place in the file, as an error names it: ``'f.csv' line 7``."""
        return f"{str(self.path)!r} {self.unit} {int(self.lines[i])}"

    def columns(self) -> dict[str, np.ndarray]:
        """The columns given, name -> (m,) values, in file order."""
        return _named(self.t, {g: getattr(self, g) for g in GROUPS[1:]})


def column_names(n: int, groups=GROUPS) -> list[str]:
    """The names of the columns of ``groups`` for n joints, in file order: t, q1..qn, ..."""
    return [g if g in _SINGLE else f"{g}{j + 1}" for g in groups for j in range(1 if g in _SINGLE else n)]


def _named(t, arrays: dict) -> dict[str, np.ndarray]:
    out = {"t": np.asarray(t, dtype=float)}
    for g, a in arrays.items():
        if a is not None and g in _SINGLE:
            out[g] = np.asarray(a, dtype=float)
        elif a is not None:
            out.update({f"{g}{j + 1}": a[:, j] for j in range(a.shape[1])})
    return out


def _groups(names: list[str], n: int, where: str, field: str) -> dict[str, list[int]]:
    """The index of each column of each group given: group -> [column of t] or [column of g1..gn]."""
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in seen:
            raise InputError(field, f"{where}: column {name!r} appears twice")
        seen[name] = i
    expected = f"t, q1..q{n}, optionally qd1..qd{n}, qdd1..qdd{n}, tau1..tau{n}, payload"
    for name in names:
        m = _JOINT_COLUMN.fullmatch(name)
        if name not in _SINGLE and m is None:
            raise InputError(field, f"{where}: column {name[:40]!r} is not one of {expected}")
        if m is not None and not 1 <= int(m.group(2)) <= n:
            raise InputError(field, f"{where}: column {name!r}: the scenario's arm has {n} joints "
                             f"({m.group(1)}1..{m.group(1)}{n}), so {len(names)} columns are too many or misnamed")
    if "t" not in seen:
        raise InputError(field, f"{where}: no column 't' (expected {expected})")
    out = {g: [seen[g]] for g in _SINGLE if g in seen}
    for g in GROUPS[1:]:
        if g in _SINGLE:
            continue
        have = [f"{g}{j + 1}" for j in range(n) if f"{g}{j + 1}" in seen]
        if not have and g != "q":
            continue
        missing = [f"{g}{j + 1}" for j in range(n) if f"{g}{j + 1}" not in seen]
        if missing:
            raise InputError(field, f"{where}: no column {missing[0]!r}: the scenario's arm has {n} joints, so "
                             f"{g}1..{g}{n} are all needed ({len(names)} columns given, expected {expected})")
        out[g] = [seen[f"{g}{j + 1}"] for j in range(n)]
    if "qdd" in out and "qd" not in out:
        raise InputError(field, f"{where}: columns qdd1..qdd{n} need qd1..qd{n} too")
    return out


def _table(path: Path, names, values: np.ndarray, lines: np.ndarray, unit: str, n: int, field: str) -> Table:
    """A Table of values (m, columns) under names, checked: at least two samples."""
    groups = _groups(names, n, repr(str(path)), field)
    if values.shape[0] < 2:
        raise InputError(field, f"{str(path)!r} holds {values.shape[0]} sample(s): a trajectory needs at least 2")
    part = {g: values[:, cols] for g, cols in groups.items()}
    return Table(path=path, t=part["t"][:, 0], q=part["q"], qd=part.get("qd"), qdd=part.get("qdd"),
                 tau=part.get("tau"), payload=part["payload"][:, 0] if "payload" in part else None, lines=lines,
                 unit=unit)


def _read_csv(path: Path, n: int, field: str) -> Table:
    text = files.read_text(path, field, MAX_TRAJECTORY_BYTES).removeprefix("\ufeff")
    if not text.strip():
        raise InputError(field, f"{str(path)!r} is empty")
    if "\0" in text:
        raise InputError(field, f"{str(path)!r} is not a CSV text file (it holds NUL bytes)")
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        rows = [(reader.line_num, row) for row in reader if any(cell.strip() for cell in row)]
    except csv.Error as e:
        raise InputError(field, f"{str(path)!r} line {reader.line_num}: not CSV: {one_line(e)}") from None
    (_, header), body = rows[0], rows[1:]
    names = [cell.strip() for cell in header]
    if all(_number(cell) is not None for cell in names):
        raise InputError(field, f"{str(path)!r} has no header: its first line must name the columns "
                         f"(t, q1..q{n}, ...), got {','.join(names)[:60]!r}")
    values = np.empty((len(body), len(names)))
    for k, (line, row) in enumerate(body):
        if len(row) != len(names):
            raise InputError(field, f"{str(path)!r} line {line}: {len(row)} values, the header names "
                             f"{len(names)} columns")
        for c, cell in enumerate(row):
            v = _number(cell)
            if v is None:
                raise InputError(field, f"{str(path)!r} line {line}, column {names[c][:40]}: "
                                 f"{cell.strip()[:40]!r} is not a number")
            if not math.isfinite(v):
                raise InputError(field, f"{str(path)!r} line {line}, column {names[c][:40]}: {v} is not finite")
            values[k, c] = v
    return _table(path, names, values, np.array([line for line, _ in body], dtype=int), "line", n, field)


def _number(cell: str) -> float | None:
    try:
        return float(cell)
    except ValueError:
        return None


def _read_parquet(path: Path, n: int, field: str) -> Table:
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = files.read_bytes(path, field, MAX_TRAJECTORY_BYTES)
    if not data:
        raise InputError(field, f"{str(path)!r} is empty")
    try:
        table = pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, ValueError, OSError) as e:
        raise InputError(field, f"{str(path)!r} is not a Parquet file this tool can read: "
                         f"{one_line(e)[:120]}") from None
    names = list(table.column_names)
    values = np.empty((table.num_rows, len(names)))
    for c, name in enumerate(names):
        col = table.column(c)
        if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)):
            raise InputError(field, f"{str(path)!r} column {name[:40]}: holds {col.type}, not numbers")
        if col.null_count:
            row = int(np.flatnonzero(col.is_null().to_numpy(zero_copy_only=False))[0]) + 1
            raise InputError(field, f"{str(path)!r} row {row}, column {name[:40]}: empty (null)")
        values[:, c] = col.to_numpy().astype(float)
        bad = np.flatnonzero(~np.isfinite(values[:, c]))
        if bad.size:
            raise InputError(field, f"{str(path)!r} row {bad[0] + 1}, column {name[:40]}: "
                             f"{values[bad[0], c]} is not finite")
    return _table(path, names, values, np.arange(1, table.num_rows + 1), "row", n, field)


def read(path: str | Path, n: int, field: str = "trajectory") -> Table:
    """The trajectory of an arm of n joints in a CSV (``.csv``) or Parquet (``.parquet``) file,
    by its suffix (see the module docstring).

    Raises:
      InputError: ``field``, naming the file (and the line or row and column): a missing file, a
        folder or special file, an empty file, another suffix, text that is not UTF-8 CSV or a
        file that is not Parquet, a header that is not the columns for n joints, a cell that is
        not a finite number, fewer than 2 samples.
    """
    p = Path(path)
    if p.suffix.lower() == FORMATS["parquet"]:
        return _read_parquet(p, n, field)
    if p.suffix.lower() == FORMATS["csv"]:
        return _read_csv(p, n, field)
    files.check_file(p, field, MAX_TRAJECTORY_BYTES)  # a missing file or a folder is said as such first
    raise InputError(field, f"{str(p)!r}: expected a .csv or .parquet file, got suffix {p.suffix[:20]!r}")


def _write_csv(tmp: Path, columns: dict[str, np.ndarray]) -> None:
    rows = np.column_stack(list(columns.values())).tolist()
    with open(tmp, "x", encoding="utf-8", newline="") as f:
        f.write(",".join(columns) + "\n")
        # repr gives the shortest text that reads back as the same float
        f.writelines(",".join(map(repr, row)) + "\n" for row in rows)


def _write_parquet(tmp: Path, columns: dict[str, np.ndarray]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    group = {name: (name if name in _SINGLE else _JOINT_COLUMN.fullmatch(name).group(1)) for name in columns}
    schema = pa.schema([pa.field(name, pa.float64(), metadata={"unit": UNITS[group[name]]}) for name in columns])
    pq.write_table(pa.table({k: np.asarray(v, dtype=float) for k, v in columns.items()}, schema=schema), tmp)


def write(path: str | Path, table: Table, fmt: str, field: str = "out") -> Path:
    """Write a trajectory to ``path`` as ``fmt`` ("csv" or "parquet"): to a hidden temporary file
    beside it, read back and compared value for value, then linked to its name, which must not
    exist (so an existing file is never overwritten, and the file is whole or absent).

    Args:
      path: the file to write.  table: the columns (its path and lines are not used).
      fmt: one of FORMATS.
    Raises:
      InputError: ``field``: the path exists, or its folder does not, or fmt is unknown.
      OSError: the file could not be written (disk full, permission).
    """
    p = Path(path)
    if fmt not in FORMATS:
        raise InputError("format", f"expected one of {', '.join(FORMATS)}, got {fmt!r}")
    check_target(p, field)
    columns = table.columns()
    tmp = p.parent / f".tmp-{p.name}-p{os.getpid()}-{secrets.token_hex(4)}"
    STAGING.add(tmp)  # a termination signal removes it
    try:
        (_write_csv if fmt == "csv" else _write_parquet)(tmp, columns)
        back = (_read_csv if fmt == "csv" else _read_parquet)(tmp, table.q.shape[1], field).columns()
        if list(back) != list(columns) or not all(np.array_equal(back[k], columns[k]) for k in columns):
            raise OSError(errno.EIO, "the file did not read back as written", str(p))
        _publish(tmp, p, field)
    finally:
        tmp.unlink(missing_ok=True)
        STAGING.discard(tmp)
    return p


def check_target(p: Path, field: str = "out") -> None:
    """Raise unless a new file can be written at p: its folder exists and p does not."""
    if not str(p).strip():
        raise InputError(field, "must name a file")
    if p.exists() or p.is_symlink():
        raise InputError(field, f"{str(p)!r} exists; an existing file is never overwritten")
    if not p.parent.is_dir():
        raise InputError(field, f"no such folder {str(p.parent)!r}")


def _publish(tmp: Path, p: Path, field: str) -> None:
    """Give tmp the name p, failing if p exists meanwhile."""
    try:
        os.link(tmp, p)
    except FileExistsError:
        raise InputError(field, f"{str(p)!r} exists; an existing file is never overwritten") from None
    except OSError as e:
        if e.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP):
            raise
        check_target(p, field)  # a file system without hard links: the name is checked, then taken
        os.rename(tmp, p)
