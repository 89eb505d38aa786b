"""The run folder: assembled under a hidden temporary name, published whole or not at all.

Every command that writes results (``workcycle run``, ``workcycle pareto``) does so through
:class:`RunFolder`::

    with RunFolder(out, run_stem(name, seed, kind)) as rf:
        (rf.path / "result.json").write_text(...)
        folder = rf.publish()

The folder is created in ``out`` as ``.tmp-<stem>-p<pid>-<random>`` before any work is spent, so
an unusable ``out`` fails at once; staging folders left by runs that were killed (their process
is gone) are removed then (:func:`remove_orphans`), never a live run's.
:meth:`RunFolder.publish` renames it to ``<stem>`` (or ``<stem>-1``, ... when a run of the same
second holds the name), never overwriting. Before the
rename every file is read back (:func:`verify_folder`): a file cut short by a full disk or a
file-size limit is never published. Leaving the ``with`` block without publishing, by an
exception or Ctrl-C, removes it; a termination signal removes it through :func:`remove_staging`.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import re
import secrets
import shutil
import tomllib
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

from workcycle.optimizer.base.errors import InputError

__all__ = ["RunFolder", "OutputError", "verify_folder", "run_stem", "versions", "remove_staging",
           "remove_orphans", "STAGING"]

#: The first and last bytes of every complete PNG file (its signature and IEND chunk).
_PNG_HEAD, _PNG_TAIL = b"\x89PNG\r\n\x1a\n", b"IEND\xaeB`\x82"


class OutputError(Exception):
    """A file of a run folder did not read back whole: ``path`` and ``reason``."""

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = Path(path)
        self.reason = reason


def _verify_rrd(path: Path) -> None:
    import rerun as rr

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            reader = rr.chunk.RrdReader(str(path))
            stores = reader.recordings()
            chunks = sum(1 for _ in reader.stream().to_chunks()) if stores else 0
        except Exception as e:  # the reader's own errors: anything unreadable
            raise OutputError(path, f"the recording does not read back: {e}") from None
    if any("footer" in str(w.message) for w in caught):
        raise OutputError(path, "the recording is cut short (it has no footer)")
    if not chunks:
        raise OutputError(path, "the recording holds no data")


def verify_folder(folder: Path) -> None:
    """Read back every file of a run folder before it is published.

    JSON, TOML and XML files must parse, recordings (.rrd) must have their footer and data, PNG
    files must end with their IEND chunk, and no file may be empty.

    Raises:
      OutputError: naming the first file that does not read back.
    """
    for path in sorted(Path(folder).rglob("*")):
        if not path.is_file():
            continue
        if path.stat().st_size == 0:
            raise OutputError(path, "the file is empty")
        try:
            if path.suffix == ".json":
                json.loads(path.read_text(encoding="utf-8"))
            elif path.suffix == ".toml":
                tomllib.loads(path.read_text(encoding="utf-8"))
            elif path.suffix == ".xml":
                ET.parse(path)
        except (ValueError, UnicodeDecodeError, ET.ParseError) as e:
            raise OutputError(path, f"the file does not read back: {e}") from None
        if path.suffix == ".rrd":
            _verify_rrd(path)
        elif path.suffix == ".png":
            data = path.read_bytes()
            if not (data.startswith(_PNG_HEAD) and data.endswith(_PNG_TAIL)):
                raise OutputError(path, "the figure is cut short")

#: The packages whose versions every result records.
_PACKAGES = ("numpy", "mujoco", "rerun-sdk", "numba", "workcycle")

#: Staging folders (and files) of this process not yet published; a termination signal removes them.
STAGING: set[Path] = set()


def versions() -> dict:
    """The versions of python and of the packages a result depends on (None if missing)."""
    from importlib import metadata  # only a run reads the versions (the import takes a while)

    out = {"python": platform.python_version()}
    for pkg in _PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-") or "scenario"


def run_stem(name: str, seed: int, kind: str = "") -> str:
    """A run folder's name, ``<UTC timestamp>-<name>[-<kind>]-s<seed>``."""
    tag = f"-{kind}" if kind else ""
    return f"{_dt.datetime.now(_dt.timezone.utc):%Y%m%dT%H%M%SZ}-{_slug(name)}{tag}-s{seed}"


#: A staging folder's name: ``.tmp-<stem>-p<owner's pid>-<8 hex digits>``.
_STAGING_NAME = re.compile(r"^\.tmp-.+-p(\d+)-[0-9a-f]{8}$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_orphans(out: Path) -> list[Path]:
    """Remove the staging folders in ``out`` whose owner process is gone (a run killed by
    SIGKILL or a power cut leaves one); never a live run's. Returns what was removed."""
    removed = []
    try:
        entries = list(Path(out).iterdir())
    except OSError:
        return removed
    for p in entries:
        m = _STAGING_NAME.match(p.name)
        if m and p.is_dir() and int(m.group(1)) != os.getpid() and not _alive(int(m.group(1))):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


def remove_staging() -> None:
    """Remove every staging folder (or file: a trajectory being written) of this process (on a
    termination signal)."""
    for tmp in list(STAGING):
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)
        STAGING.discard(tmp)


class RunFolder:
    """One run folder being assembled; see the module docstring.

    Args:
      out: the parent folder of run folders; created if missing.
      stem: the folder's name (:func:`run_stem`).

    Raises (on entering):
      InputError: field "out", when ``out`` cannot be created or written.
    """

    def __init__(self, out, stem: str) -> None:
        self.parent = Path(out)
        self.stem = stem
        self.path: Path | None = None  # the staging folder, while assembling
        self.folder: Path | None = None  # the published folder

    def __enter__(self) -> "RunFolder":
        out = self.parent
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputError("out", f"cannot create {str(out)!r}: {e.strerror}") from None
        if not os.access(out, os.W_OK):
            raise InputError("out", f"{str(out)!r} is not writable")
        remove_orphans(out)
        tmp = out / f".tmp-{self.stem}-p{os.getpid()}-{secrets.token_hex(4)}"
        try:
            tmp.mkdir()
        except OSError as e:
            raise InputError("out", f"cannot write a run folder in {str(out)!r}: {e.strerror}") from None
        STAGING.add(tmp)
        self.path = tmp
        return self

    def publish(self) -> Path:
        """Verify the finished folder (:func:`verify_folder`) and rename it to a name no earlier
        run holds; returns its path.

        Raises:
          OutputError: a file did not read back; the folder is then removed on leaving.
        """
        try:
            verify_folder(self.path)
        except OutputError as e:  # named as the user would have found it
            raise OutputError(self.parent / self.stem / e.path.relative_to(self.path), e.reason) from None
        for i in range(1000):
            final = self.parent / (self.stem if i == 0 else f"{self.stem}-{i}")
            if final.exists():
                continue
            try:
                os.rename(self.path, final)  # fails if another run took the name meanwhile
            except OSError:
                if final.exists():
                    continue
                raise
            STAGING.discard(self.path)
            self.folder = final
            return final
        raise RuntimeError(f"no free run folder name for {self.stem}")  # pragma: no cover

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.folder is None and self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            STAGING.discard(self.path)
        if isinstance(exc, OSError) and exc.errno is not None and self.path is not None:
            # name the file as the user would have found it: in the run folder, not the staging one
            where = self.parent / self.stem
            if exc.filename is not None:
                p = Path(exc.filename)
                where = where / p.relative_to(self.path) if p.is_relative_to(self.path) else p
            raise OSError(exc.errno, exc.strerror, str(where)) from None
