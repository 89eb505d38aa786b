"""A real arm's file made a torque-driven plant in memory (sim/plant/torque_plant.py): the same
dynamics on the chain as the file's own model with the joints off it locked, one motor per chain
joint with the file's torque limit, and a one-line refusal of what cannot be driven."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from workcycle.optimizer.base.errors import InputError
from workcycle.sim.plant.chain_mjcf import load_spec
from workcycle.sim.plant.torque_plant import EE_SITE, torque_driven

DATA = Path(__file__).resolve().parents[1] / "assets"
#: MuJoCo Menagerie's arms, unchanged: ../shared/menagerie from the repository's root (in CI), or
#: from a folder above it (a git worktree of it).
_ROOT = Path(__file__).resolve().parents[1]
MENAGERIE = next((p / "shared" / "menagerie" for p in _ROOT.parents if (p / "shared" / "menagerie").is_dir()),
                 _ROOT.parent / "shared" / "menagerie")
#: Round-off of the same rigid-body sums in two models of one arm [N·m, kg·m²].
_ROUNDOFF = 1e-10

ARMS = {  # name: (file, robot.site, limits.torque)
    "arm6": (DATA / "arm6_scene.xml", "flange", None),
    "ur5e": (MENAGERIE / "universal_robots_ur5e/ur5e.xml", "", None),
    "panda": (MENAGERIE / "franka_emika_panda/panda.xml", "hand", None),
    "iiwa14": (MENAGERIE / "kuka_iiwa_14/iiwa14.xml", "", [320, 320, 176, 176, 110, 40, 40]),
    "vx300s": (MENAGERIE / "trossen_vx300s/vx300s.xml", "", None),
}


def _arm(name):
    path, site, limits = ARMS[name]
    if not path.exists():
        pytest.skip(f"{path} is not here (CI has MuJoCo Menagerie's arms at ../shared/menagerie)")
    return path, site, limits


def _free_motion(model: mujoco.MjModel) -> mujoco.MjModel:
    """model with contacts, joint limits and equalities off: free motion of the chain."""
    model.opt.disableflags |= (mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
                               | mujoco.mjtDisableBit.mjDSBL_EQUALITY)
    return model


@pytest.mark.parametrize("name", sorted(ARMS))
def test_the_chain_has_the_files_dynamics_with_the_rest_locked(name):
    """mj_fullM and mj_inverse of the torque-driven model equal the file's own on the chain
    joints, at random states, the locked joints at rest at their values."""
    path, site, limits = _arm(name)
    tp = torque_driven(load_spec(path), site=site, torque_limit=limits)
    new = _free_motion(tp.spec.compile())
    old = _free_motion(mujoco.MjModel.from_xml_path(str(path)))
    chain_q = np.array([old.jnt_qposadr[old.joint(j).id] for j in tp.joints])
    chain_v = np.array([old.jnt_dofadr[old.joint(j).id] for j in tp.joints])
    assert new.nu == new.nv == len(tp.joints) and new.neq == 0 and new.ntendon == 0
    assert all(new.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE)
    np.testing.assert_array_equal(new.actuator_ctrlrange[:, 1], tp.torque_limit)
    d0, d1 = mujoco.MjData(old), mujoco.MjData(new)
    rng = np.random.default_rng(7)
    m0, m1 = np.empty((old.nv, old.nv)), np.empty((new.nv, new.nv))
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, new.nq)
        qd, qdd = rng.uniform(-2, 2, new.nv), rng.uniform(-5, 5, new.nv)
        d0.qpos[:] = old.qpos0
        for j, v in tp.locked.items():
            d0.qpos[old.jnt_qposadr[old.joint(j).id]] = v
        d0.qpos[chain_q], d0.qvel[:], d0.qacc[:] = q, 0.0, 0.0
        d0.qvel[chain_v], d0.qacc[chain_v] = qd, qdd
        d1.qpos[:], d1.qvel[:], d1.qacc[:] = q, qd, qdd
        mujoco.mj_inverse(old, d0)
        mujoco.mj_inverse(new, d1)
        assert np.abs(d0.qfrc_inverse[chain_v] - d1.qfrc_inverse).max() <= _ROUNDOFF
        mujoco.mj_fullM(old, d0, m0)
        mujoco.mj_fullM(new, d1, m1)
        assert np.abs(m0[np.ix_(chain_v, chain_v)] - m1).max() <= _ROUNDOFF
    # armature, damping and frictionloss are the file's
    np.testing.assert_array_equal(new.dof_armature, old.dof_armature[chain_v])
    np.testing.assert_array_equal(new.dof_frictionloss, old.dof_frictionloss[chain_v])


def test_what_the_project_arm_gets():
    tp = torque_driven(load_spec(DATA / "arm6_scene.xml"), site="flange", offset=(0.0, 0.0, 0.1))
    assert tp.joints == ("yaw", "shoulder", "elbow", "wrist_roll", "wrist_pitch", "flange_roll")
    assert tp.torque_limit.tolist() == [150, 150, 100, 28, 28, 12]
    assert tp.limit_source[2] == "actuator 'elbow' forcerange"
    assert tp.locked == {"left_finger": 0.02, "right_finger": 0.02}  # the home keyframe's
    model = tp.spec.compile()
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    flange = model.body("flange").id
    rot = d.xmat[flange].reshape(3, 3)
    np.testing.assert_allclose(d.site(EE_SITE).xpos, d.xpos[flange] + rot @ [0, 0, 0.1], atol=1e-15)


def test_lock_values_are_given_or_refused():
    tp = torque_driven(load_spec(DATA / "arm6_scene.xml"), site="flange", lock={"left_finger": 0.03})
    assert tp.locked == {"left_finger": 0.03, "right_finger": 0.02}
    with pytest.raises(InputError) as e:
        torque_driven(load_spec(DATA / "arm6_scene.xml"), site="flange", lock={"left_finger": 0.3})
    assert str(e.value) == "robot.lock.left_finger: must lie in the joint's range [0, 0.04], got 0.3"
    with pytest.raises(InputError) as e:
        torque_driven(load_spec(DATA / "arm6_scene.xml"), site="flange", lock={"elbow": 0.3})
    assert str(e.value).startswith("robot.lock.elbow: is not a joint off the chain")


def _refusal(edit, **kwargs) -> str:
    spec = load_spec(DATA / "arm6_scene.xml")
    edit(spec)
    with pytest.raises(InputError) as e:
        torque_driven(spec, **{"site": "flange", **kwargs})
    return str(e.value)


def test_refusals_say_what_to_do():
    def gravcomp(s):
        s.body("forearm").gravcomp = 1.0

    def floating(s):
        s.body("base").add_freejoint()

    def loop(s):
        s.add_equality(type=mujoco.mjtEq.mjEQ_CONNECT, name1="forearm", name2="base",
                       objtype=mujoco.mjtObj.mjOBJ_BODY)

    def no_limits(s):
        for a in s.actuators:
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    assert _refusal(gravcomp).startswith("robot.mjcf: body 'forearm': gravcomp 1 is a force that bypasses the drives")
    assert "a floating base is not supported" in _refusal(floating)
    assert "constraint closes a loop" in _refusal(loop)
    assert _refusal(no_limits) == ("limits.torque: required: robot.mjcf gives joint 'yaw' no torque limit (no "
                                   "forcerange on its actuator, no actuatorfrcrange); give limits.torque, 6 values "
                                   "[N·m] in chain order")
    assert _refusal(lambda s: None, site="left_finger").startswith(
        "robot.mjcf: joint 'left_finger': is a slide on the chain to the end effector")
    msg = _refusal(lambda s: None, site="")
    assert msg.startswith("robot.site: robot.mjcf has no site at the chain's end; name the end effector's site or body")
    assert "bodies at the ends of chains: 'flange', 'left_finger', 'right_finger'" in msg


def test_limits_torque_fills_in_where_the_file_has_none():
    spec = load_spec(DATA / "arm6_scene.xml")
    for a in spec.actuators:
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    tp = torque_driven(spec, site="flange", torque_limit=[100, 100, 80, 20, 20, 10])
    assert tp.torque_limit.tolist() == [100, 100, 80, 20, 20, 10]
    assert set(tp.limit_source) == {"limits.torque"}


@pytest.mark.parametrize("name", sorted(ARMS))
def test_the_chain_and_its_joint_terms_are_the_whole_plant(name):
    """On the torque-driven plant, MuJoCo's inverse (limits and contacts off) is the chain's RNEA
    plus armature·q̈ + damping·q̇, and its dry friction the soft law regress compares: the joint
    terms an analytic model of the real arm needs, to round-off (random states in the ranges)."""
    from workcycle.optimizer.arm import backend as arms
    from workcycle.sim.analysis.regress import joint_ranges, mujoco_friction_law, mujoco_terms, random_states
    from workcycle.sim.plant.chain_model import chain_from_model
    path, site, limits = _arm(name)
    tp = torque_driven(load_spec(path), site=site, torque_limit=limits)
    model = tp.spec.compile()
    chain = chain_from_model(model, tp.site)
    lo, hi = joint_ranges(model)
    q, qd, qdd = random_states(200, 1, model.nv, lo, hi)
    mj = mujoco_terms(model, q, qd, qdd)
    # the chain read carries the file's armature, damping and frictionloss
    assert np.array_equal(chain.armature, model.dof_armature) and np.array_equal(chain.damping, model.dof_damping)
    assert np.array_equal(chain.frictionloss, model.dof_frictionloss)
    tau = arms.inverse_dynamics(q, qd, qdd, chain.replace(frictionloss=np.zeros(chain.n)))
    assert np.abs(tau - mj["torque"]).max() <= 1e-9  # N·m, round-off (RELATIVE: ~1e-14)
    friction = mujoco_friction_law(model, chain.frictionloss, qd, qdd)
    assert np.abs(friction - mj["friction"]).max() <= 1e-9
    # the terms matter: without them the comparison fails wherever the file has them
    if np.any(model.dof_armature):
        assert np.abs(arms.inverse_dynamics(q, qd, qdd, chain.rigid()) - mj["torque"]).max() > 1e-3


@pytest.mark.parametrize("edit, message", [
    (lambda s: setattr(s.body("forearm"), "mass", 1e7), "robot.mjcf: body 'forearm' mass: must be <= 1e+06"),
    (lambda s: setattr(s.body("forearm"), "inertia", [2e6, 2e6, 2e6]), "robot.mjcf: body 'forearm' inertia"),
    (lambda s: setattr(s.option, "gravity", [0.0, 0.0, -1000.0]), "robot.mjcf: option gravity (its magnitude)"),
    (lambda s: setattr(s.joint("elbow"), "armature", 1e7), "robot.mjcf: joint 'elbow' armature: must be <= 1e+06"),
])
def test_values_read_from_the_file_go_through_the_schemas_ranges(edit, message):
    assert _refusal(edit).startswith(message)
