"""A run folder of an MJCF scenario carries its MJCF, so its verdict reproduces from the folder."""

import hashlib
import json
import shutil
import tomllib
from pathlib import Path

import pytest
from conftest import reference_verdict

from workcycle.optimizer.base.files import mjcf_files
from workcycle.sim.jobs.commands import load_scenario
from workcycle.sim.outputs.bundle import write_scenario
from workcycle.sim.plant.mjcf import ARM_XML

# A payload sphere of 0.5 m radius reaches the floor at A (the end effector is 0.4 m high):
# geometry the arm's numbers do not show, which only the MJCF's replay sees.
_BIG_PAYLOAD = ('<geom name="payload_collision" class="collision" type="sphere" size="0.04"/>',
                '<geom name="payload_collision" class="collision" type="sphere" size="0.5"/>')
_SCENARIO = '[robot]\nmjcf = "{mjcf}"\n[search]\nmax_evaluations = 2000\n[validation]\nfail_on_contact = true\n'


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.fixture
def big_payload(tmp_path):
    cell = tmp_path / "cell"
    cell.mkdir()
    text = ARM_XML.read_text(encoding="utf-8")
    assert _BIG_PAYLOAD[0] in text
    (cell / "arm.xml").write_text(text.replace(*_BIG_PAYLOAD), encoding="utf-8")
    sc = cell / "cell.toml"
    sc.write_text(_SCENARIO.format(mjcf="arm.xml"), encoding="utf-8")
    return sc


@pytest.mark.slow
def test_the_run_folder_reproduces_an_mjcf_verdict(big_payload, tmp_path, cli):
    code, stdout, stderr = cli("run", big_payload, "--out", tmp_path / "runs", "--json")
    assert code == 1, stderr
    doc = json.loads(stdout)
    assert doc["validation"]["first_failure"] == "contact"
    folder = Path(doc["folder"])
    (copy,) = doc["mjcf_files"]
    assert copy["copy"] == "robot/arm.xml" and copy["sha256"] == _sha(big_payload.parent / "arm.xml")
    assert tomllib.loads((folder / "scenario.toml").read_text())["robot"] == {
        "mjcf": "robot/arm.xml", "payload": 2.0}
    # moved away from the original MJCF, the folder alone gives the same verdict
    moved = shutil.move(folder, tmp_path / "moved")
    shutil.rmtree(big_payload.parent)
    code, stdout, stderr = cli("validate", Path(moved) / "scenario.toml", "--result", Path(moved) / "result.json",
                               "--json")
    assert code == 1, stderr  # result.json's x is null: the replayed cycle is read, and its fingerprint matches
    replay = json.loads(stdout)
    assert replay["first_failure"] == "contact" and replay["x"] == doc["validation"]["x"]


@pytest.mark.slow
def test_a_result_from_another_scenario_needs_force(tmp_path, cli):
    result = tmp_path / "result.json"
    code, stdout, _ = cli("optimize", "--json", "--seed", "2")
    assert code == 0
    result.write_text(stdout)
    other = tmp_path / "heavier.toml"
    other.write_text("[robot]\npayload = 2.2\n")
    code, stdout, stderr = cli("validate", other, "--result", result)
    assert (code, stdout) == (2, "")
    assert stderr.startswith("workcycle: error: --result: was made for another scenario (fingerprint ")
    assert stderr.endswith("; --force replays it anyway\n")
    code, stdout, _ = cli("validate", other, "--result", result, "--force", "--json")
    # The optimum of 2 kg holds joints on their limits: 10 % more payload takes them over, as
    # the analytic model, judged apart from MuJoCo's replay, says. The replay must fail there.
    assert not reference_verdict(load_scenario(other).problem, json.loads(result.read_text())["x"])
    assert code == 1 and json.loads(stdout)["first_failure"] == "required torque"
    assert cli("validate", "--result", result)[0] == 0  # its own scenario: no --force needed


def test_includes_are_copied_with_their_layout(tmp_path):
    cell = tmp_path / "cell"
    (cell / "parts").mkdir(parents=True)
    text = ARM_XML.read_text(encoding="utf-8")
    head, rest = text.split("<default>\n", 1)
    defaults, tail = rest.split("\n  </default>\n", 1)  # the outer <default> block
    (cell / "parts" / "defaults.xml").write_text(f"<mujoco><default>\n{defaults}\n</default></mujoco>",
                                                 encoding="utf-8")
    (cell / "arm.xml").write_text(f'{head}<include file="parts/defaults.xml"/>{tail}', encoding="utf-8")
    sc_file = cell / "cell.toml"
    sc_file.write_text(_SCENARIO.format(mjcf="arm.xml"), encoding="utf-8")
    assert mjcf_files(cell / "arm.xml") == [(cell / "arm.xml").resolve(), (cell / "parts/defaults.xml").resolve()]
    out = tmp_path / "run"
    out.mkdir()
    copies = write_scenario(out, load_scenario(sc_file))
    assert [c["copy"] for c in copies] == ["robot/arm.xml", "robot/parts/defaults.xml"]
    assert _sha(out / "robot/parts/defaults.xml") == _sha(cell / "parts/defaults.xml")
    shutil.rmtree(cell)
    again = load_scenario(out / "scenario.toml")
    assert again.mjcf == (out / "robot/arm.xml").resolve()
