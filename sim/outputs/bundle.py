"""A run folder's scenario, self-contained: its scenario.toml and a copy of any MJCF it read.

A scenario that reads its arm from an MJCF (``robot.mjcf``) is replayed on that file's model:
its geometry and contacts decide the verdict as much as the numbers do. So the run folder
carries a copy of the MJCF, and of every file it names (includes, meshes, textures:
:func:`workcycle.optimizer.base.files.mjcf_files`), under ``robot/`` with the same relative layout,
and its scenario.toml names that copy (``robot.mjcf = "robot/<name>"``).
``workcycle validate <run>/scenario.toml --result <run>/result.json`` then replays the same
model, wherever the folder is moved. :func:`write_scenario` returns each copied file with its
sha256, for result.json.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

from workcycle.optimizer.base.files import mjcf_files
from workcycle.optimizer.scenario.loader import Scenario, resolved_with_mjcf, to_toml

__all__ = ["SCENARIO_FILE", "ROBOT_FOLDER", "write_scenario"]

#: The scenario's file in a run folder.
SCENARIO_FILE = "scenario.toml"
#: The folder of the MJCF copy in a run folder.
ROBOT_FOLDER = "robot"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_scenario(folder: Path, sc: Scenario) -> list[dict]:
    """Write ``folder/scenario.toml`` for sc and, if it read an MJCF, the copy of that file and
    its includes; returns one entry per copied file: ``source`` (its path), ``copy`` (relative
    to folder) and ``sha256`` (of the copy)."""
    resolved = sc.resolved
    copies: list[dict] = []
    if sc.mjcf is not None:
        files = mjcf_files(sc.mjcf)
        root = files[0].parent
        for src in files:
            rel = src.relative_to(root) if src.is_relative_to(root) else Path(src.name)
            dst = folder / ROBOT_FOLDER / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
            copies.append({"source": str(src), "copy": str(dst.relative_to(folder)), "sha256": _sha256(dst)})
        # The copy stands for the arm: the loader takes the numbers from it again.
        resolved = resolved_with_mjcf(sc, copies[0]["copy"])
    (folder / SCENARIO_FILE).write_text(to_toml(resolved), encoding="utf-8")
    return copies
