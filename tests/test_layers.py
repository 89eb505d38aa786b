"""The architecture's contracts: one-way layers, no private names across modules, small modules.

The layers are declared in pyproject.toml ([tool.importlinter]); lint-imports checks every
import, direct or indirect, against them.
"""

import ast
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("optimizer", "sim")
# The one stand-alone tool, a folder outside the layers (nothing imports it; pyproject.toml).
STAND_ALONE = "workcycle.sim.screenshot"
# "A module stays under about 400 lines" (the developers' guide): a little slack for a
# docstring, none for a second responsibility.
MAX_MODULE_LINES = 420


# "A folder holds about a dozen modules at most" (the developers' guide).
MAX_FOLDER_MODULES = 12


def _modules():
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def _layer_folders():
    """The layers of every layers contract in pyproject.toml, as dotted names."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return [layer for c in config["tool"]["importlinter"]["contracts"] if c["type"] == "layers"
            for layer in c["layers"]]


def test_each_layer_is_a_folder_and_each_folder_a_layer():
    layers = _layer_folders()
    for layer in layers:
        _, pkg, *rest = layer.split(".")
        assert "|" not in layer and rest, f"layer {layer!r} is not one folder"
        assert (ROOT / pkg / Path(*rest) / "__init__.py").is_file(), f"layer {layer!r} is not a package"
    folders = {f"workcycle.{p.parent.relative_to(ROOT).as_posix().replace('/', '.')}"
               for pkg in PACKAGES for p in (ROOT / pkg).rglob("__init__.py") if p.parent != ROOT / pkg}
    assert folders == set(layers) | {STAND_ALONE}


def test_the_packages_hold_only_layer_folders():
    """Every module lives in a layer's folder or in the one stand-alone tool's, the screenshot's."""
    loose = sorted(p.name for pkg in PACKAGES for p in (ROOT / pkg).glob("*.py") if p.name != "__init__.py")
    assert loose == []


@pytest.mark.parametrize("folder", sorted({p.parent for p in _modules()}), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_folders_stay_small(folder):
    modules = [p for p in folder.glob("*.py") if p.name != "__init__.py"]
    assert len(modules) <= MAX_FOLDER_MODULES, f"{folder.relative_to(ROOT)} holds {len(modules)} modules"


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



def test_the_readme_draws_every_folder_with_its_modules():
    """The README's layout tree names each layer folder and, on its lines, each of its modules."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split("## Layout", 1)[1].split("```text", 1)[1].split("```", 1)[0]
    entries, current = {}, None
    for line in block.splitlines():
        head = line[:20].strip()
        if head.endswith("/") and line.startswith("  "):
            current = head
            entries[current] = line[20:]
        elif current and not head:
            entries[current] += " " + line
    for pkg in PACKAGES:
        for folder in sorted(p for p in (ROOT / pkg).iterdir() if (p / "__init__.py").is_file()):
            assert f"{folder.name}/" in entries, f"the README's layout lacks {pkg}/{folder.name}/"
            words = set(re.findall(r"\w+", entries[f"{folder.name}/"]))
            stems = {m.stem for m in folder.glob("*.py")} - {"__init__", "__main__"}
            missing = sorted(stems - words)
            assert not missing, f"the README's line for {pkg}/{folder.name}/ lacks {missing}"


def test_the_wheel_lists_every_folder():
    """[tool.setuptools] packages names each folder, so that the wheel ships all of them."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    folders = {"workcycle." + p.parent.relative_to(ROOT).as_posix().replace("/", ".")
               for pkg in PACKAGES for p in (ROOT / pkg).rglob("__init__.py")}
    assert set(config["tool"]["setuptools"]["packages"]) == folders | {"workcycle.assets"}
