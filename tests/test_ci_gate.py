"""The README's CI-gate block, run as written in a fresh folder (issue 25): every command in it
exits 0, and what it says the run leaves there is there."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from workcycle.optimizer.base.names import entry_text

README = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")


def _ci_block() -> str:
    section = README.split("## As a CI gate", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```sh\n(.*?)```", section, re.S)
    return block


@pytest.mark.slow
def test_the_readme_ci_gate_block_runs_as_written(tmp_path):
    block = _ci_block()
    assert block.startswith("set -e\n")  # a failing command fails the block
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    r = subprocess.run(["bash", "-c", block], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    (folder,) = (tmp_path / "artifacts").iterdir()
    assert re.fullmatch(r"\d{8}T\d{6}Z-my_cell-s1", folder.name)
    verdict = json.loads((tmp_path / "verdict.json").read_text(encoding="utf-8"))
    assert verdict["passed"] and verdict["folder"] == str(Path("artifacts") / folder.name)
    on_disk = json.loads((folder / "result.json").read_text(encoding="utf-8"))
    assert on_disk["x"] == verdict["x"] and on_disk["cycle_time"] == verdict["cycle_time"]
    # validate and regress took the run folder's scenario, and said so
    assert r.stderr.count(f"scenario: {folder / 'scenario.toml'}".replace(str(tmp_path) + "/", "")) == 2
    assert "verdict: passed" in r.stdout
    shown = ", ".join(entry_text(v, "g") for v in verdict["x"])
    assert f"analytic model against MuJoCo: x = {shown};" in r.stdout  # regress checked that cycle
