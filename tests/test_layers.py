"""The architecture's contracts: one-way layers, no private names across modules, small modules.

The layers are declared in pyproject.toml ([tool.importlinter]); lint-imports checks every
import, direct or indirect, against them.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("optimizer", "sim")
# "A module stays under about 400 lines" (the developers' guide): a little slack for a
# docstring, none for a second responsibility.
MAX_MODULE_LINES = 420


def _modules():
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).glob("*.py"))


def test_the_layer_contracts_hold():
    lint = Path(sys.executable).with_name("lint-imports")
    r = subprocess.run([str(lint)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "broken" not in r.stdout.lower().replace("0 broken", "")


def _private_imports(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and (
                node.module.startswith("workcycle") or node.level > 0):
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    yield f"{path.relative_to(ROOT)}:{node.lineno} imports {alias.name} from {node.module}"


@pytest.mark.parametrize("path", _modules() + sorted((ROOT / "tests").glob("*.py")) +
                         sorted((ROOT / "benchmarks").glob("*.py")), ids=lambda p: p.name)
def test_no_private_name_crosses_a_module_boundary(path):
    assert list(_private_imports(path)) == []


@pytest.mark.parametrize("path", _modules(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_modules_stay_small(path):
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_MODULE_LINES, f"{path.relative_to(ROOT)} has {n} lines"

