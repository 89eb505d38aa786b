"""The one guard for every file the tool reads: the scenario, a result file, an MJCF and every
file it names.

A file is read only if it is a regular file no larger than its cap. It is opened with
``O_NONBLOCK`` (so a FIFO without a writer or a device cannot block the open), the descriptor
is checked with ``fstat`` (so what is read is what was checked, even if the path changed in
between), and at most cap + 1 bytes are read (so a file that grows while being read cannot
exhaust memory). Any problem raises :class:`~workcycle.optimizer.errors.InputError` naming the
field the path came from (``scenario``, ``result``, ``robot.mjcf``) and the path, on one line.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import InputError

__all__ = [
    "MAX_MESH_BYTES",
    "MAX_MJCF_BYTES",
    "MAX_RESULT_BYTES",
    "MAX_SCENARIO_BYTES",
    "check_file",
    "read_bytes",
    "read_text",
]

#: Largest scenario file [bytes]: a scenario is a few KiB of TOML.
MAX_SCENARIO_BYTES = 1 << 20
#: Largest result file [bytes]: a run's result.json is about 1 MB (every candidate's report).
MAX_RESULT_BYTES = 64 << 20
#: Largest MJCF file, the model or one it includes [bytes]: the arm's is 5 KB; a generous cap
#: that still keeps a mistaken path (a log, an image) from being parsed.
MAX_MJCF_BYTES = 4 << 20
#: Largest mesh, texture or other asset file an MJCF names [bytes]: a detailed binary STL is a
#: few tens of MB.
MAX_MESH_BYTES = 256 << 20

#: Flags of every open: read only, never blocking (a FIFO or a device), never adopting a
#: terminal as the controlling one, and not inherited by child processes.
_OPEN_FLAGS = os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | getattr(os, "O_CLOEXEC", 0)


def _kind(mode: int) -> str:
    """What a file that is not regular is, in words."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _check_stat(field: str, p: Path, st: os.stat_result, limit: int) -> None:
    if not stat.S_ISREG(st.st_mode):
        kind = _kind(st.st_mode)
        what = kind if kind.startswith("not") else f"{kind}, not a regular file"
        raise InputError(field, f"{str(p)!r} is {what}")
    if st.st_size > limit:
        raise InputError(field, f"{str(p)!r} is larger than {_size(limit)}")


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n >= 1 << 20 else f"{n >> 10} KiB"


def _os_error(field: str, p: Path, e: OSError) -> InputError:
    if isinstance(e, FileNotFoundError):
        return InputError(field, f"no such file {str(p)!r}")
    return InputError(field, f"cannot read {str(p)!r}: {e.strerror or e}")


def check_file(path: str | Path, field: str, limit: int) -> Path:
    """path checked, without opening it, to be a regular file of at most ``limit`` bytes.

    Symbolic links are followed. Returns the path as a Path.

    Raises:
      InputError: ``field``, when the path is missing, unusable, not a regular file or too large.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except ValueError:  # an embedded NUL
        raise InputError(field, f"not a usable path {str(p)!r}") from None
    except OSError as e:
        raise _os_error(field, p, e) from None
    _check_stat(field, p, st, limit)
    return p


def read_bytes(path: str | Path, field: str, limit: int) -> bytes:
    """The contents of a regular file of at most ``limit`` bytes (see the module docstring).

    Raises:
      InputError: ``field``, when the path is missing, unusable, not a regular file, too large
        or cannot be read.
    """
    p = check_file(path, field, limit)  # a device is never even opened
    try:
        fd = os.open(p, _OPEN_FLAGS)
    except OSError as e:
        raise _os_error(field, p, e) from None
    try:
        _check_stat(field, p, os.fstat(fd), limit)  # what is read is what was checked
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as e:
        raise _os_error(field, p, e) from None
    finally:
        os.close(fd)
    if size > limit:  # it grew while being read
        raise InputError(field, f"{str(p)!r} is larger than {_size(limit)}")
    return b"".join(chunks)


def read_text(path: str | Path, field: str, limit: int) -> str:
    """The contents of a regular UTF-8 text file of at most ``limit`` bytes (:func:`read_bytes`).

    Raises:
      InputError: as :func:`read_bytes`, and when the file is not UTF-8 text.
    """
    data = read_bytes(path, field, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(field, f"{str(Path(path))!r} is not UTF-8 text") from None
