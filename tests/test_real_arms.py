"""Real arms as they come: MuJoCo Menagerie's files, unchanged (../shared/menagerie, see its
README), pass `workcycle regress` and a short `workcycle run` from a scenario that names only the
file, the end effector, the payload, the points and the speed limits (and, for the iiwa, whose
file has no force limits, KUKA's torque limits). Where the files are not here, the tests skip,
saying why."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from workcycle.optimizer.scenario.loader import loads
from workcycle.sim.plant.robot import READER

_ROOT = Path(__file__).resolve().parents[1]
MENAGERIE = next((p / "shared" / "menagerie" for p in _ROOT.parents if (p / "shared" / "menagerie").is_dir()),
                 _ROOT.parent / "shared" / "menagerie")

#: name: (file, robot.site, payload [kg], A (the file's home keyframe) [rad], B − A [rad], speed
#: limits [rad/s], torque limits [N·m] or None (the file's)). Speed limits: the makers' data
#: sheets (UR: π on every joint; Franka: 2.175 and 2.61; KUKA: 85, 85, 100, 75, 130, 135, 135
#: °/s); the ViperX's π is a round figure below its servos' no-load speed.
ARMS = {
    "ur5e": ("universal_robots_ur5e/ur5e.xml", "attachment_site", 2.0,
             [-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0], [1.2, 0.5, -0.6, 0.4, 0.8, 1.0], [np.pi] * 6, None),
    "panda": ("franka_emika_panda/panda.xml", "hand", 1.0, [0.0, 0.0, 0.0, -1.57079, 0.0, 1.57079, -0.7853],
              [1.0, 0.4, -0.5, 0.5, 0.6, -0.5, 0.8], [2.175] * 4 + [2.61] * 3, None),
    "iiwa14": ("kuka_iiwa_14/iiwa14.xml", "attachment_site", 3.0, [0.0, 0.785398, 0.0, -1.5708, 0.0, 0.0, 0.0],
               [1.0, -0.4, 0.5, 0.5, 0.6, 0.5, 0.8], [float(v) for v in np.radians([85, 85, 100, 75, 130, 135, 135])],
               [320, 320, 176, 176, 110, 40, 40]),
    "vx300s": ("trossen_vx300s/vx300s.xml", "pinch", 0.3, [0.0, -0.96, 1.16, 0.0, -0.3, 0.0],
               [1.0, 0.3, -0.3, 0.5, 0.4, 0.8], [np.pi] * 6, None),
}


def _scenario(tmp_path, name: str, *, search: str = "") -> Path:
    file, site, payload, a, move, speed, torque = ARMS[name]
    path = MENAGERIE / file
    if not path.exists():
        pytest.skip(f"{path} is not here (MuJoCo Menagerie's arms, unchanged, at ../shared/menagerie)")
    b = [round(x + d, 6) for x, d in zip(a, move, strict=True)]
    text = (f'name = "menagerie_{name}"\n[robot]\nmjcf = "{path}"\nsite = "{site}"\npayload = {payload}\n'
            f"[task]\nstart = {{ joints = {a} }}\nend = {{ joints = {b} }}\n[limits]\nvelocity = {speed}\n")
    if torque:
        text += f"torque = {torque}\n"
    out = tmp_path / f"{name}.toml"
    out.write_text(text + search, encoding="utf-8")
    return out


@pytest.mark.parametrize("name", sorted(ARMS))
def test_regress_agrees_with_mujoco_on_the_file_as_it_comes(tmp_path, cli, name):
    code, out, err = cli("regress", _scenario(tmp_path, name), "--json")
    assert (code, err) == (0, ""), err
    doc = json.loads(out)
    assert doc["passed"] and doc["max_abs_error"] <= 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ARMS))
def test_a_short_run_passes_on_the_file_as_it_comes(tmp_path, cli, name):
    scenario = _scenario(tmp_path, name, search="[search]\nmax_evaluations = 3000\n")
    code, out, err = cli("run", scenario, "--out", tmp_path / "runs", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["passed"] and doc["f"] > 0
    (folder,) = (tmp_path / "runs").iterdir()
    # the run folder reproduces its verdict: its scenario, with a copy of the file, validates again
    code, out, err = cli("validate", "--result", folder / "result.json", "--json")
    assert code == 0, err


def test_the_file_carries_its_armature_and_a_keyframe_starts_a_point(tmp_path):
    path = _scenario(tmp_path, "ur5e")
    text = path.read_text().replace("end = { joints", "end = { point = [0.3, 0.4, 0.5], near = \"home\" }\n#")
    sc = loads(text, source=path, reader=READER)
    assert sc.problem.arm.armature.tolist() == [0.1] * 6  # the file's, on every joint
    from workcycle.optimizer.arm.backend import end_effector
    assert np.linalg.norm(end_effector(sc.problem.q_end, sc.problem.arm) - [0.3, 0.4, 0.5]) < 1e-9


@pytest.mark.slow
def test_an_arm_optimised_without_its_armature_fails_its_own_plant():
    """The shipped UR5e carries the current menagerie file's armature (0.1 kg·m² on every joint).
    Its cycle, optimised with it, passes its plant. A model that leaves the armature out (as one
    that zeroes it in the file would) optimises another cycle, derives its gains from lighter
    joints and feeds forward torques without armature·q̈: replayed on the real file's plant, that
    cycle fails."""
    import dataclasses

    from workcycle.optimizer.scenario.gains import derive_gains
    from workcycle.optimizer.scenario.loader import ASSETS, load
    from workcycle.optimizer.search.optimize import optimize
    from workcycle.sim.validate.checks import validate

    sc = load(ASSETS / "ur5e.toml", reader=READER)
    assert sc.problem.arm.armature.tolist() == [0.1] * 6
    pr = dataclasses.replace(sc.problem, arm=sc.problem.arm.rigid())
    kp, kd = derive_gains(pr.arm, pr.q_start, pr.q_end, sc.validation.timestep)
    without = dataclasses.replace(sc, problem=pr, validation=dataclasses.replace(sc.validation, kp=tuple(kp),
                                                                                kd=tuple(kd)))
    assert validate(sc, optimize(sc.problem, np.random.default_rng(1), max_evaluations=4000).x).passed
    report = validate(without, optimize(pr, np.random.default_rng(1), max_evaluations=4000).x)  # the file's plant
    assert not report.passed
    assert "tracking" in {c.check.label for c in report.checks if not c.passed}
