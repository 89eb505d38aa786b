"""The install: requirements.lock agrees with pyproject.toml, and the wheel carries the assets.

CI installs through the lock (README, .ci/run), so a bound changed in pyproject.toml without a
new lock would install something other than what the bounds say. These tests read both files;
they need no network.
"""

import re
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from workcycle.optimizer.scenario.loader import ASSETS, load, shipped_scenarios

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
LOCK_TEXT = (ROOT / "requirements.lock").read_text()

# A pinned line of the lock: "name==version \" (uv pip compile --generate-hashes).
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)", re.MULTILINE)
LOCK = {canonicalize_name(n): v for n, v in _PIN.findall(LOCK_TEXT)}


def _declared() -> list[Requirement]:
    project = PYPROJECT["project"]
    reqs = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        reqs += extra
    reqs += PYPROJECT["build-system"]["requires"]
    return [Requirement(r) for r in reqs]


@pytest.mark.parametrize("req", _declared(), ids=str)
def test_the_lock_pins_every_declared_requirement_within_its_bounds(req):
    name = canonicalize_name(req.name)
    assert name in LOCK, f"{req.name} is declared in pyproject.toml but not pinned in requirements.lock"
    assert req.specifier.contains(LOCK[name], prereleases=True), \
        f"requirements.lock pins {req.name}=={LOCK[name]}, outside pyproject.toml's {req.specifier}"


def test_every_declared_dependency_has_an_upper_bound():
    for req in _declared():
        assert any(s.operator in ("<", "<=", "==", "~=") for s in req.specifier), \
            f"{req} has no upper bound"


def test_the_lock_was_made_with_every_extra():
    header = LOCK_TEXT.split("\n", 3)[:3]
    command = next(line for line in header if "uv pip compile" in line)
    for extra in PYPROJECT["project"]["optional-dependencies"]:
        assert f"--extra {extra}" in command, f"requirements.lock was compiled without --extra {extra}"
    assert "--generate-hashes" in command


def test_every_pin_has_a_hash():
    blocks = re.split(r"\n(?=[A-Za-z0-9])", LOCK_TEXT)
    for b in blocks:
        if _PIN.match(b):
            assert "--hash=sha256:" in b, f"no hash for {b.splitlines()[0]}"


def test_package_data_covers_every_shipped_asset():
    globs = PYPROJECT["tool"]["setuptools"]["package-data"]["workcycle.assets"]
    for f in ASSETS.iterdir():
        if f.is_file():
            assert any(f.match(g) for g in globs), f"assets/{f.name} would be missing from the wheel"


def test_shipped_scenarios_load_by_name():
    names = shipped_scenarios()
    assert {"paper", "free_shape", "trapezoid", "cycloidal", "quintic"} <= set(names)
    assert load("paper").source == names["paper"].resolve()
    assert load("free_shape").name == "free_shape"


def test_a_file_wins_over_a_shipped_name(tmp_path, monkeypatch):
    (tmp_path / "paper").write_text('name = "mine"\n')
    monkeypatch.chdir(tmp_path)
    assert load("paper").name == "mine"
