"""The one guard for every file the tool reads: the scenario, a result file, an MJCF and every
file it names (:func:`mjcf_files`).

A file is read only if it is a regular file no larger than its cap. It is opened with
``O_NONBLOCK`` (so a FIFO without a writer or a device cannot block the open), the descriptor
is checked with ``fstat`` (so what is read is what was checked, even if the path changed in
between), and at most cap + 1 bytes are read (so a file that grows while being read cannot
exhaust memory). Any problem raises :class:`~workcycle.optimizer.base.errors.InputError` naming the
field the path came from (``scenario``, ``result``, ``robot.mjcf``) and the path, on one line.
A read that fails for a reason other than the path (permission, an I/O error, too many open
files) is the environment failing, not bad input: it raises OSError with the path as its
filename.
"""

from __future__ import annotations

import errno
import math
import os
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

from workcycle.optimizer.base.errors import InputError

__all__ = [
    "MAX_MESH_BYTES",
    "MAX_MJCF_BYTES",
    "MAX_RESULT_BYTES",
    "MAX_SCENARIO_BYTES",
    "MAX_MJCF_FILES",
    "check_file",
    "mjcf_files",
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

#: Most files one MJCF may consist of (the model, its includes and the assets they name).
MAX_MJCF_FILES = 256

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


#: The errors of a path that names nothing readable: bad input. Any other OSError (EACCES,
#: EIO, EMFILE, ...) is the environment failing, and passes through as an OSError naming the
#: path, for the command line to report as such.
_PATH_ERRNOS = frozenset({errno.ENOENT, errno.ENOTDIR, errno.ELOOP, errno.ENAMETOOLONG, errno.EISDIR})


def _os_error(field: str, p: Path, e: OSError) -> Exception:
    if isinstance(e, FileNotFoundError):
        return InputError(field, f"no such file {str(p)!r}")
    if e.errno in _PATH_ERRNOS:
        return InputError(field, f"cannot read {str(p)!r}: {e.strerror or e}")
    return OSError(e.errno, e.strerror, str(p))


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
      InputError: ``field``, when the path is missing, unusable, not a regular file or too large.
      OSError: the file cannot be read for another reason (its filename is the path).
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


#: Elements whose file is MJCF itself, scanned in turn: <include> and an asset <model>.
_MJCF_ELEMENTS = ("include", "model")
#: Attributes that hold names or keywords, never numbers (a body may be named "inf").
_TEXT_ATTRIBUTES = frozenset({
    "name", "class", "childclass", "prefix", "type", "joint", "joint1", "joint2", "body", "body1",
    "body2", "site", "geom", "geom1", "geom2", "material", "texture", "mesh", "hfield", "skin",
    "tendon", "actuator", "target", "model", "plugin", "instance", "content_type", "objtype",
    "objname", "refname", "reftype", "key", "builtin", "mark", "gridlayout", "angle", "coordinate",
    "inertiafromgeom", "integrator", "cone", "jacobian", "solver", "mode", "user", "string"})


def _element(node: ET.Element) -> str:
    """How a message names an MJCF element: its tag and, if it has one, its name."""
    name = node.get("name")
    return f"{node.tag} {name!r}" if name else node.tag


def _check_numbers(field: str, node: ET.Element) -> None:
    """Every numeric attribute of node (all its tokens numbers) must be finite."""
    for attr, value in node.attrib.items():
        if attr in _TEXT_ATTRIBUTES or attr.startswith("file"):
            continue
        try:
            numbers = [float(tok) for tok in value.split()]
        except ValueError:
            continue  # a keyword or a name
        if not all(math.isfinite(v) for v in numbers):
            raise InputError(f"{field}: {_element(node)} {attr}", f"must be finite, got {value[:60]!r}")


def _candidates(name: str, main_dir: Path, here: Path, folders: list[str]) -> list[Path]:
    """Where MuJoCo may look for a file an MJCF names: the compiler's folders (meshdir,
    texturedir, assetdir, all relative to the main file), the main file's folder, then the
    including file's (MuJoCo resolves an include relative to the main file's folder, and falls
    back to the including file's)."""
    p = Path(name)
    if p.is_absolute():
        return [p]
    out = [main_dir / f / p for f in folders] + [main_dir / p, here / p]
    return list(dict.fromkeys(out))


def _real(p: Path) -> Path:
    return Path(os.path.realpath(p))  # never raises, even on a symbolic link loop


def _existing(where: str, candidates: list[Path]) -> list[Path]:
    try:
        return [c for c in candidates if os.path.lexists(c)]
    except ValueError:  # an embedded NUL
        raise InputError(where, "not a usable path") from None


def mjcf_files(path: str | Path, field: str = "robot.mjcf") -> list[Path]:
    """Every file an MJCF model consists of, each checked by the one guard before MuJoCo opens it.

    The model is read (:func:`read_bytes`, at most MAX_MJCF_BYTES) and parsed as XML, and so is
    every ``<include file>`` and asset ``<model file>`` in it, in turn; every other file
    attribute (``<mesh file>``, ``<texture file...>``, ``<hfield file>``, ``<skin file>``) is
    checked (:func:`check_file`, at most MAX_MESH_BYTES) without being read. A name is looked up
    wherever MuJoCo may look for it (:func:`_candidates`), and every candidate that exists must
    pass; a file that exists nowhere is left to MuJoCo to report. Every numeric attribute must be
    finite. A file that is not XML is left to MuJoCo to report too.

    Returns:
      The model's path first, then every file it names that exists, each once (real paths).
    Raises:
      InputError: ``field`` for the model itself, ``field: include 'parts.xml'`` for a file it
        names, ``field: motor 'm2' forcerange`` for a value: a file that is not a regular file
        under its cap, more than MAX_MJCF_FILES files, or a value that is not finite.
    """
    main = Path(path)
    main_dir = _real(main).parent
    seen: dict[Path, None] = {}
    roots: list[tuple[Path, ET.Element]] = []
    todo = [(main, field)]
    while todo:  # the MJCF files: the model and what it includes
        here, where = todo.pop(0)
        data = read_bytes(here, where, MAX_MJCF_BYTES)
        seen[_real(here)] = None
        try:
            root = ET.fromstring(data)
        except (ET.ParseError, ValueError, RecursionError):
            continue  # not XML: MuJoCo reports it in its words
        roots.append((here, root))
        for node in root.iter():
            if node.tag in _MJCF_ELEMENTS and node.get("file"):
                where_inc = f"{field}: {node.tag} {node.get('file')!r}"
                for cand in _existing(where_inc, _candidates(node.get("file"), main_dir, _real(here).parent, [])):
                    if _real(cand) not in seen and all(_real(cand) != _real(p) for p, _ in todo):
                        if len(seen) + len(todo) >= MAX_MJCF_FILES:
                            raise InputError(field, f"names more than {MAX_MJCF_FILES} files")
                        todo.append((cand, where_inc))
    folders = [node.get(k) for _, root in roots for node in root.iter("compiler")
               for k in ("meshdir", "texturedir", "assetdir") if node.get(k)]
    for here, root in roots:  # the values, and the asset files
        for node in root.iter():
            if not isinstance(node.tag, str):
                continue
            _check_numbers(field, node)
            for attr, name in node.attrib.items():
                if not attr.startswith("file") or not name or (node.tag in _MJCF_ELEMENTS and attr == "file"):
                    continue
                where = f"{field}: {node.tag} {name!r}"
                for cand in _existing(where, _candidates(name, main_dir, _real(here).parent, folders)):
                    if _real(cand) in seen:
                        continue
                    if len(seen) >= MAX_MJCF_FILES:
                        raise InputError(field, f"names more than {MAX_MJCF_FILES} files")
                    check_file(cand, where, MAX_MESH_BYTES)
                    seen[_real(cand)] = None
    return list(seen)
