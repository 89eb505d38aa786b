"""The UR5e's MJCF (assets/ur5e.xml, assets/ur5e_scene.xml) against the published data of
shared/robots/ur5e.md, written out below, and against forward kinematics and statics computed here
with NumPy from that table, not by MuJoCo."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

ASSETS = Path(__file__).resolve().parent.parent / "assets"
ROBOT_XML = ASSETS / "ur5e.xml"
SCENE_XML = ASSETS / "ur5e_scene.xml"

# shared/robots/ur5e.md, "Kinematic tree": body, parent, pos [m], quat (w x y z, as published,
# not normalised), joint, joint axis in the body frame.
TREE = (
    ("base", "world", (0, 0, 0), (0, 0, 0, -1), None, None),
    ("shoulder_link", "base", (0, 0, 0.163), (1, 0, 0, 0), "shoulder_pan_joint", (0, 0, 1)),
    ("upper_arm_link", "shoulder_link", (0, 0.138, 0), (1, 0, 1, 0), "shoulder_lift_joint", (0, 1, 0)),
    ("forearm_link", "upper_arm_link", (0, -0.131, 0.425), (1, 0, 0, 0), "elbow_joint", (0, 1, 0)),
    ("wrist_1_link", "forearm_link", (0, 0, 0.392), (1, 0, 1, 0), "wrist_1_joint", (0, 1, 0)),
    ("wrist_2_link", "wrist_1_link", (0, 0.127, 0), (1, 0, 0, 0), "wrist_2_joint", (0, 0, 1)),
    ("wrist_3_link", "wrist_2_link", (0, 0, 0.1), (1, 0, 0, 0), "wrist_3_joint", (0, 1, 0)),
)
# "the current menagerie file ... gives every joint armature 0.1 kg·m² and no damping" [kg·m²].
ARMATURE = 0.1
# Tool flange, on wrist_3_link [m].
FLANGE = (0, 0.1, 0)
# "Inertials": body -> mass [kg], COM [m], diaginertia [kg·m²], inertial quat.
INERTIALS = {
    "base": (4.0, (0, 0, 0), (0.00443333156, 0.00443333156, 0.0072), (1, 0, 0, 0)),
    "shoulder_link": (3.7, (0, 0, 0), (0.0102675, 0.0102675, 0.00666), (1, 0, 0, 0)),
    "upper_arm_link": (8.393, (0, 0, 0.2125), (0.133886, 0.133886, 0.0151074), (1, 0, 0, 0)),
    "forearm_link": (2.275, (0, 0, 0.196), (0.0311796, 0.0311796, 0.004095), (1, 0, 0, 0)),
    "wrist_1_link": (1.219, (0, 0.127, 0), (0.0025599, 0.0025599, 0.0021942), (1, 0, 0, 0)),
    "wrist_2_link": (1.219, (0, 0, 0.1), (0.0025599, 0.0025599, 0.0021942), (1, 0, 0, 0)),
    "wrist_3_link": (0.1889, (0, 0.0771683, 0), (0.000132134, 9.90863e-05, 9.90863e-05), (1, 0, 0, 1)),
}
# "Limits": joint -> torque limit [N·m], range [rad]. The motor is the joint's name without "_joint".
LIMITS = {
    "shoulder_pan_joint": (150.0, 2 * np.pi),
    "shoulder_lift_joint": (150.0, 2 * np.pi),
    "elbow_joint": (150.0, np.pi),
    "wrist_1_joint": (28.0, 2 * np.pi),
    "wrist_2_joint": (28.0, 2 * np.pi),
    "wrist_3_joint": (28.0, 2 * np.pi),
}
HOME = (-np.pi / 2, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0)
GRAVITY = 9.81

# MuJoCo's kinematics and the NumPy chain below agree to round-off [m], [N·m].
_ROUNDOFF = 1e-12


@pytest.fixture(scope="module")
def scene() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SCENE_XML))


def _rotation(quat) -> np.ndarray:
    """The rotation matrix of a quaternion (w, x, y, z), normalised first."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _about(axis, angle: float) -> np.ndarray:
    """Rodrigues: the rotation by angle about a unit axis."""
    k = np.asarray(axis, dtype=float)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def _frames(q) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each body's world orientation and origin at joint angles q, from TREE alone."""
    frames = {"world": (np.eye(3), np.zeros(3))}
    joints = iter(q)
    for body, parent, pos, quat, joint, axis in TREE:
        r_parent, p_parent = frames[parent]
        r = r_parent @ _rotation(quat)
        if joint is not None:
            r = r @ _about(axis, next(joints))
        frames[body] = (r, p_parent + r_parent @ np.asarray(pos, dtype=float))
    return frames


def _flange(q) -> np.ndarray:
    r, p = _frames(q)["wrist_3_link"]
    return p + r @ np.asarray(FLANGE, dtype=float)


def _gravity_torque(q) -> np.ndarray:
    """Statics: the torque each joint needs to hold the arm still, Σ over the bodies it carries of
    axis · (COM − anchor) × m·g, from TREE and INERTIALS alone."""
    frames = _frames(q)
    bodies = [row[0] for row in TREE]
    tau = []
    for i, (body, _, _, _, joint, axis) in enumerate(TREE):
        if joint is None:
            continue
        r, anchor = frames[body]
        world_axis = r @ np.asarray(axis, dtype=float)
        total = 0.0
        for carried in bodies[i:]:
            mass, com, _, _ = INERTIALS[carried]
            rc, pc = frames[carried]
            weight = np.array([0.0, 0.0, -mass * GRAVITY])
            total -= world_axis @ np.cross(pc + rc @ np.asarray(com, dtype=float) - anchor, weight)
        tau.append(total)
    return np.array(tau)


def test_the_robot_file_is_the_scene_without_floor_and_light(scene):
    robot = mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    assert robot.ngeom + 1 == scene.ngeom and robot.nlight + 1 == scene.nlight
    assert scene.geom("floor").type[0] == mujoco.mjtGeom.mjGEOM_PLANE
    with pytest.raises(KeyError):
        robot.geom("floor")
    for field in ("body_pos", "body_quat", "body_mass", "body_inertia", "body_ipos", "body_iquat",
                  "jnt_axis", "jnt_range", "actuator_forcerange", "actuator_ctrlrange", "key_qpos"):
        np.testing.assert_array_equal(getattr(robot, field), getattr(scene, field), err_msg=field)
    assert robot.opt.timestep == scene.opt.timestep == 0.001
    assert robot.opt.integrator == scene.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    np.testing.assert_array_equal(scene.opt.gravity, [0.0, 0.0, -GRAVITY])


def test_compiles_and_holds_home_under_gravity_compensation_without_warnings(scene):
    d = mujoco.MjData(scene)
    mujoco.mj_resetDataKeyframe(scene, d, scene.key("home").id)
    mujoco.mj_forward(scene, d)
    assert all(w.number == 0 for w in d.warning)
    assert d.ncon == 0
    for _ in range(1000):
        d.ctrl[:] = d.qfrc_bias
        mujoco.mj_step(scene, d)
    assert d.time == pytest.approx(1.0)
    assert all(w.number == 0 for w in d.warning)
    assert d.ncon == 0
    np.testing.assert_allclose(d.qpos, HOME, atol=1e-9, rtol=0)
    np.testing.assert_allclose(d.qvel, 0.0, atol=1e-9)


def test_six_hinges_each_driven_by_one_torque_motor_at_the_published_limit(scene):
    assert scene.njnt == scene.nv == scene.nu == 6
    assert [scene.joint(j).name for j in range(scene.njnt)] == list(LIMITS)
    for j, (name, (limit, half_range)) in enumerate(LIMITS.items()):
        joint = scene.joint(name)
        assert joint.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert scene.jnt_limited[j] and tuple(joint.range) == (-half_range, half_range)
        dof = joint.dofadr[0]
        assert scene.dof_damping[dof] == scene.dof_frictionloss[dof] == 0
        assert scene.dof_armature[dof] == ARMATURE
        a = scene.actuator(name.removesuffix("_joint"))
        assert a.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT and a.trnid[0] == j
        assert a.dyntype[0] == mujoco.mjtDyn.mjDYN_NONE and a.biastype[0] == mujoco.mjtBias.mjBIAS_NONE
        assert a.gainprm[0] == 1 and list(a.gear) == [1, 0, 0, 0, 0, 0]
        assert scene.actuator_ctrllimited[a.id] and scene.actuator_forcelimited[a.id]
        assert tuple(a.forcerange) == tuple(a.ctrlrange) == (-limit, limit)
    # One motor per joint, none left over.
    assert sorted(scene.actuator_trnid[:, 0]) == list(range(6))
    # The drives clamp: a command beyond every limit applies exactly the limit.
    d = mujoco.MjData(scene)
    limits = np.array([v[0] for v in LIMITS.values()])
    d.ctrl[:] = 10 * limits * np.array([1, -1, 1, -1, 1, -1])
    mujoco.mj_forward(scene, d)
    np.testing.assert_array_equal(d.actuator_force, limits * np.array([1, -1, 1, -1, 1, -1]))


def test_masses_and_inertias_equal_the_table(scene):
    total = sum(m for m, _, _, _ in INERTIALS.values())
    assert abs(mujoco.mj_getTotalmass(scene) - total) <= 1e-12
    assert scene.nbody == len(INERTIALS) + 1  # and the world
    for body, (mass, com, diag, iquat) in INERTIALS.items():
        b = scene.body(body)
        assert b.mass[0] == mass
        assert tuple(b.ipos) == com
        assert tuple(b.inertia) == diag
        np.testing.assert_allclose(b.iquat, np.asarray(iquat) / np.linalg.norm(iquat), atol=1e-15, rtol=0)
    # Every body has an explicit <inertial> and the geoms carry no mass: the inertials are the
    # whole story.
    spec = mujoco.MjSpec.from_file(str(ROBOT_XML))
    assert [b.name for b in spec.bodies if b.explicitinertial] == list(INERTIALS)
    assert spec.geoms and all(g.density == 0 and np.isnan(g.mass) for g in spec.geoms)


def test_tree_and_flange_equal_the_table(scene):
    for body, parent, pos, quat, joint, axis in TREE:
        b = scene.body(body)
        assert scene.body(b.parentid[0]).name == parent
        assert tuple(b.pos) == pos
        np.testing.assert_allclose(b.quat, np.asarray(quat) / np.linalg.norm(quat), atol=1e-15, rtol=0)
        if joint is not None:
            j = scene.joint(joint)
            assert j.bodyid[0] == b.id and tuple(j.axis) == axis and tuple(j.pos) == (0, 0, 0)
    ee = scene.site("ee")
    assert scene.body(ee.bodyid[0]).name == "wrist_3_link" and tuple(ee.pos) == FLANGE
    np.testing.assert_array_equal(scene.key("home").qpos, HOME)


def test_ee_site_is_where_the_table_puts_the_flange(scene):
    d = mujoco.MjData(scene)
    mujoco.mj_kinematics(scene, d)
    # At q = 0 the arm is stretched out: the flange 0.817 m out along -x, 0.234 m along -y (the
    # base turned 180° about z).
    np.testing.assert_allclose(_flange(np.zeros(6)), [-0.817, -0.234, 0.063], atol=_ROUNDOFF, rtol=0)
    np.testing.assert_allclose(d.site("ee").xpos, _flange(np.zeros(6)), atol=_ROUNDOFF, rtol=0)
    rng = np.random.default_rng(5)
    for q in [np.array(HOME), *rng.uniform(-np.pi, np.pi, size=(50, 6))]:
        d.qpos[:] = q
        mujoco.mj_kinematics(scene, d)
        np.testing.assert_allclose(d.site("ee").xpos, _flange(q), atol=_ROUNDOFF, rtol=0)
        np.testing.assert_allclose(d.site("ee").xmat.reshape(3, 3), _frames(q)["wrist_3_link"][0],
                                   atol=_ROUNDOFF, rtol=0)


def test_gravity_torque_at_home_is_the_statics_and_within_every_limit(scene):
    d = mujoco.MjData(scene)
    mujoco.mj_resetDataKeyframe(scene, d, scene.key("home").id)
    d.qvel[:] = 0
    d.qacc[:] = 0
    mujoco.mj_inverse(scene, d)
    tau = d.qfrc_inverse.copy()
    np.testing.assert_allclose(tau, _gravity_torque(HOME), atol=_ROUNDOFF, rtol=0)
    limits = np.array([v[0] for v in LIMITS.values()])
    margins = limits - np.abs(tau)
    print("gravity torque at home [N·m]:", np.round(tau, 6), "margins:", np.round(margins, 6))
    assert np.all(margins > 0), f"gravity torque {tau} exceeds the limits {limits}"
