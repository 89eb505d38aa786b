"""The run folder: assembled under a hidden temporary name, published whole or not at all.

Every command that writes results (``workcycle run``, ``workcycle pareto``) does so through
:class:`RunFolder`::

    with RunFolder(out, run_stem(name, seed, kind)) as rf:
        (rf.path / "result.json").write_text(...)
        folder = rf.publish()

The folder is created in ``out`` as ``.tmp-<stem>-<random>`` before any work is spent, so an
unusable ``out`` fails at once. :meth:`RunFolder.publish` renames it to ``<stem>`` (or
``<stem>-1``, ... when a run of the same second holds the name), never overwriting. Leaving the
``with`` block without publishing, by an exception or Ctrl-C, removes it; a termination signal
removes it through :func:`remove_staging`.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import re
import secrets
import shutil
from importlib import metadata
from pathlib import Path

from workcycle.optimizer.errors import InputError

__all__ = ["RunFolder", "run_stem", "versions", "remove_staging", "STAGING"]

#: The packages whose versions every result records.
_PACKAGES = ("numpy", "mujoco", "rerun-sdk", "numba", "workcycle")

#: Staging folders of this process not yet published; a termination signal removes them.
STAGING: set[Path] = set()


def versions() -> dict:
    """The versions of python and of the packages a result depends on (None if missing)."""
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


def remove_staging() -> None:
    """Remove every staging folder of this process (on a termination signal)."""
    for tmp in list(STAGING):
        shutil.rmtree(tmp, ignore_errors=True)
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
        tmp = out / f".tmp-{self.stem}-{secrets.token_hex(4)}"
        try:
            tmp.mkdir()
        except OSError as e:
            raise InputError("out", f"cannot write a run folder in {str(out)!r}: {e.strerror}") from None
        STAGING.add(tmp)
        self.path = tmp
        return self

    def publish(self) -> Path:
        """Rename the finished folder to a name no earlier run holds; returns its path."""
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
