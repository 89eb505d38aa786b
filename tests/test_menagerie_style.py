"""The project's own Menagerie-style test arm (assets/arm6.xml): it is what
it claims to be, a real arm's file as users have them, and it simulates cleanly as it is."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1] / "assets"


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(DATA / "arm6_scene.xml"))


def test_it_has_what_a_menagerie_arm_has(model):
    text = (DATA / "arm6.xml").read_text(encoding="utf-8")
    assert "<default class=" in text and "<inertial" in text
    # servos: every actuator has a bias (position or velocity feedback), and a force limit
    assert np.all(model.actuator_biastype == mujoco.mjtBias.mjBIAS_AFFINE)
    assert np.all(model.actuator_forcelimited == 1)
    hinges = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    assert hinges.sum() == 6
    assert np.all(model.dof_armature[hinges] > 0) and np.all(model.dof_damping[hinges] > 0)
    assert np.all(model.dof_frictionloss[hinges] > 0)
    # a two-finger gripper: two slides coupled by an equality
    assert (model.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE).sum() == 2
    assert model.neq == 1 and model.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert model.nsite == 0  # the end effector is a body
    assert model.key("home").qpos.size == model.nq


def test_it_holds_its_home_pose_without_warnings(model):
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    for _ in range(2000):
        mujoco.mj_step(model, d)
    assert d.warning.number.sum() == 0
    assert np.all(np.isfinite(d.qpos))
    # the fingers move together (the equality), and nothing touches
    assert abs(d.qpos[6] - d.qpos[7]) < 1e-3 and d.ncon == 0
