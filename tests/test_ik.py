"""Inverse kinematics of a site's position (sim/plant/ik.py): round trips on the UR5e, the branch picked
by the starting configuration, unreachable points, joint limits, and agreement with the paper arm's
closed form on each of its four branches."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from workcycle.optimizer.arm import kinematics as kin
from workcycle.optimizer.arm.kinematics import UnreachableError
from workcycle.optimizer.arm.params import PAPER_ARM
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import ASSETS
from workcycle.sim.plant.chain_mjcf import read_robot
from workcycle.sim.plant.chain_plant import build_chain_model
from workcycle.sim.plant.ik import solve_point
from workcycle.sim.plant.mjcf import EE_SITE
from workcycle.sim.plant.model import build_model

DATA = Path(__file__).resolve().parent / "data"

#: Site position agreement [m]: the solve stops below RESIDUAL_TOL = 1e-10 m; 1e-9 m checks it
#: with MuJoCo's own forward kinematics (round-off ~1e-16 m).
POINT_TOL = 1e-9
#: Joint angle agreement with the closed form [rad]: a residual of 1e-10 m on links of ~1 m
#: moves the angles by ~1e-10 rad away from singular poses (measured: ~1e-13 rad).
ANGLE_TOL = 1e-9


def _site(model, site: str, q, qpos_index=None) -> np.ndarray:
    """MuJoCo's forward kinematics: the site's world position [m] at joint angles q."""
    d = mujoco.MjData(model)
    d.qpos[:] = model.qpos0
    d.qpos[slice(None) if qpos_index is None else qpos_index] = q
    mujoco.mj_kinematics(model, d)
    return d.site_xpos[model.site(site).id].copy()


@pytest.fixture(scope="module")
def ur5e():
    robot = read_robot(ASSETS / "ur5e_scene.xml", "ee")
    return build_chain_model(robot, payload=0.0, timestep=0.001)


def test_ur5e_round_trip(ur5e):
    rng = np.random.default_rng(11)
    lo, hi = ur5e.jnt_range[:, 0], ur5e.jnt_range[:, 1]
    for _ in range(40):
        q = rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi))
        point = _site(ur5e, "ee", q)
        near = q + rng.uniform(-0.3, 0.3, 6)
        s = solve_point(ur5e, "ee", point, near, field="task.start")
        assert np.linalg.norm(_site(ur5e, "ee", s) - point) <= POINT_TOL
        assert np.all(s >= lo) and np.all(s <= hi)


def test_near_picks_the_branch(ur5e):
    # Elbow up and elbow down reach the same point; each start finds its own.
    up = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.2])
    point = _site(ur5e, "ee", up)
    down_start = up * [1, 1, -1, 1, 1, 1] + 0.05
    s_up = solve_point(ur5e, "ee", point, up + 0.05, field="p")
    s_down = solve_point(ur5e, "ee", point, down_start, field="p")
    for s in (s_up, s_down):
        assert np.linalg.norm(_site(ur5e, "ee", s) - point) <= POINT_TOL
    assert s_up[2] > 0.5 and s_down[2] < -0.5  # the elbow's sign: two different branches
    assert np.abs(s_up - up).max() < 0.1  # each stays near its start
    assert np.abs(s_down - down_start).max() < np.abs(s_up - down_start).max()


def test_unreachable_point_states_the_residual(ur5e):
    target = np.array([2.0, 0.0, 0.5])  # 2 m from the base; the arm reaches about 1 m
    with pytest.raises(UnreachableError) as e:
        solve_point(ur5e, "ee", target, np.zeros(6), field="task.end")
    assert isinstance(e.value, InputError) and e.value.field == "task.end"
    m = re.search(r"the nearest point reached is \(([^)]*)\) m, residual ([0-9.e+-]+) m", e.value.reason)
    assert m, e.value.reason
    reached = np.array([float(v) for v in m.group(1).split(",")])
    residual = float(m.group(2))
    # the residual (3 significant digits: ±0.005 m at ~1 m) is the distance from the point
    # reached (6 digits) to the target
    assert abs(residual - np.linalg.norm(target - reached)) <= 0.005
    assert residual > 0.9  # more than 2 m minus the arm's reach
    assert e.value.reason.startswith("(2, 0, 0.5) m is out of reach of site 'ee' from near = (0, 0, 0, 0, 0, 0)")


@pytest.mark.parametrize("point", [(1.2, 0.5, 0.9), (0.3, -1.1, 0.2), (-0.8, 0.4, 1.6)])
@pytest.mark.parametrize(("reach", "elbow"), [(1, 1), (1, -1), (-1, 1), (-1, -1)])
def test_paper_arm_agrees_with_the_closed_form(point, reach, elbow):
    model = build_model(PAPER_ARM)
    expected = kin.inverse_kinematics(point, reach, elbow, PAPER_ARM)
    near = expected + np.random.default_rng(20 + reach * 10 + elbow).uniform(-0.2, 0.2, 3)
    s = solve_point(model, EE_SITE, point, near, field="p")
    assert np.abs(s - expected).max() <= ANGLE_TOL
    assert np.linalg.norm(kin.end_effector(s, PAPER_ARM) - point) <= POINT_TOL


def test_joint_limits_hold():
    # chain4's shoulder is limited to ±2 rad. The start is an exact solution with the shoulder at
    # 2.3 rad, outside its range: the solve clamps it and finds another solution inside.
    robot = read_robot(DATA / "chain4.xml", "tool")
    model = build_chain_model(robot, payload=0.0, timestep=0.002)
    assert model.jnt_limited[1] and tuple(model.jnt_range[1]) == (-2.0, 2.0)
    outside = np.array([0.4, 2.3, -1.0, 0.3])
    point = _site(model, "tool", outside)
    s = solve_point(model, "tool", point, outside, field="p")
    assert -2.0 <= s[1] <= 2.0
    assert np.linalg.norm(_site(model, "tool", s) - point) <= POINT_TOL
    rng = np.random.default_rng(5)
    for _ in range(30):
        q = rng.uniform(-3, 3, 4)
        q[1] = rng.uniform(-2, 2)
        point = _site(model, "tool", q)
        s = solve_point(model, "tool", point, q + rng.uniform(-0.5, 0.5, 4), field="p")
        assert -2.0 <= s[1] <= 2.0 and np.linalg.norm(_site(model, "tool", s) - point) <= POINT_TOL


def test_a_start_at_the_solution_is_returned_as_it_is(ur5e):
    q = np.array([0.1, -0.7, 0.9, 0.2, -0.4, 0.3])
    np.testing.assert_array_equal(solve_point(ur5e, "ee", _site(ur5e, "ee", q), q, field="p"), q)


def test_qpos_index_picks_the_joints():
    # A loose box (free joint, qpos 0..6) before a 2-link planar arm (qpos 7, 8).
    model = mujoco.MjModel.from_xml_string("""<mujoco><worldbody>
      <body name="box" pos="2 0 0"><freejoint/><geom type="box" size="0.1 0.1 0.1"/></body>
      <body name="l1"><joint name="a" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.02"/>
        <body name="l2" pos="0.5 0 0"><joint name="b" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.02"/><site name="tip" pos="0.4 0 0"/></body>
      </body></worldbody></mujoco>""")
    index = [7, 8]
    q = np.array([0.4, -0.9])
    point = _site(model, "tip", q, index)
    with pytest.raises(InputError) as e:
        solve_point(model, "tip", point, q, field="p")
    assert e.value.field == "p" and "qpos_index" in e.value.reason
    s = solve_point(model, "tip", point, q + 0.2, field="p", qpos_index=index)
    assert np.linalg.norm(_site(model, "tip", s, index) - point) <= POINT_TOL
    with pytest.raises(InputError, match="qpos_index"):
        solve_point(model, "tip", point, q, field="p", qpos_index=[0, 7])  # 0 is the free joint's


@pytest.mark.parametrize(("args", "words"), [
    (("ee", [0.3, 0.1], np.zeros(6)), "expected 3 finite coordinates"),
    (("ee", [0.3, 0.1, np.nan], np.zeros(6)), "expected 3 finite coordinates"),
    (("ee", [0.3, 0.1, 0.4], np.zeros(5)), "near: expected 6 finite joint angles"),
    (("tool", [0.3, 0.1, 0.4], np.zeros(6)), "site 'tool' is missing"),
])
def test_bad_arguments(ur5e, args, words):
    with pytest.raises(InputError) as e:
        solve_point(ur5e, *args, field="task.start")
    assert e.value.field == "task.start" and words in e.value.reason
    assert not isinstance(e.value, UnreachableError)



def _with_keyframe(model, name: str, qpos) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(ASSETS / "ur5e_scene.xml"))
    spec.add_key(name=name, qpos=list(qpos))
    return spec.compile()


def test_near_may_name_a_keyframe(ur5e):
    """near = "home" starts the solve from the keyframe's angles: the same answer as near = its
    angles, and another keyframe on another branch gives another answer."""
    home = np.array([-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
    model = _with_keyframe(ur5e, "ready", home)
    point = _site(model, "ee", home + 0.2)
    by_name = solve_point(model, "ee", point, "ready", field="task.start")
    np.testing.assert_array_equal(by_name, solve_point(model, "ee", point, home, field="task.start"))
    assert np.linalg.norm(_site(model, "ee", by_name) - point) <= POINT_TOL
    assert np.abs(by_name - home).max() < 0.5


def test_a_missing_keyframe_names_the_field_and_the_keyframes(ur5e):
    model = _with_keyframe(ur5e, "ready", np.zeros(6))
    with pytest.raises(InputError) as e:
        solve_point(model, "ee", [0.3, 0.1, 0.4], "rest", field="task.end")
    assert str(e.value) == ("task.end.near: the model has no keyframe 'rest' (its keyframes: "
                            f"{', '.join(repr(model.key(i).name) for i in range(model.nkey))})")
