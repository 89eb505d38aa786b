"""Defaults that fit any arm (optimizer/scenario/gains.py): critically damped PD gains from the
smallest effective inertia along the task, bounded by the time step, and unit weights, for an arm
whose joint count is not the paper's; the paper's arm keeps its own."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from workcycle.optimizer.scenario.gains import OMEGA, STEP_MARGIN, task_configurations
from workcycle.optimizer.scenario.loader import ASSETS, load, loads
from workcycle.sim.plant.model import Plant
from workcycle.sim.plant.robot import READER

UR5E = ASSETS / "ur5e.toml"


def _ur5e(extra: str = "") -> str:
    """The UR5e scenario (which gives no gains) without its weights, and extra appended."""
    assert "[validation]" not in UR5E.read_text(encoding="utf-8")
    return UR5E.read_text(encoding="utf-8").replace("weights = 1.0", "") + extra


@pytest.fixture(scope="module")
def derived():
    return loads(_ur5e(), source=UR5E, reader=READER)


def _mujoco_smallest_inertia(sc) -> np.ndarray:
    """1 / max (M⁻¹)_jj over the task's configurations, from MuJoCo's mj_fullM (payload included)."""
    pr = sc.problem
    model = Plant(pr.arm, mjcf=sc.mjcf, site=sc.site).build(pr.torque_limit, sc.validation.timestep)
    d = mujoco.MjData(model)
    m = np.empty((model.nv, model.nv))
    worst = np.zeros(model.nv)
    for q in task_configurations(pr.q_start, pr.q_end):
        d.qpos[:] = q
        mujoco.mj_forward(model, d)
        mujoco.mj_fullM(model, d, m)
        worst = np.maximum(worst, np.diag(np.linalg.inv(m)))
    return 1.0 / worst


def test_a_six_joint_arm_needs_no_gains_and_gets_critically_damped_ones(derived):
    inertia = _mujoco_smallest_inertia(derived)
    kp, kd = np.array(derived.validation.kp), np.array(derived.validation.kd)
    np.testing.assert_allclose(kp, inertia * OMEGA**2, rtol=1e-9)  # ω = 40 rad/s fits h = 1 ms
    np.testing.assert_allclose(kd, 2.0 * inertia * OMEGA, rtol=1e-9)
    # The wrist's last joint is lighter than the shoulder lift, its armature (0.1 kg·m²) most of its inertia.
    assert kp[1] / kp[5] > 5 and inertia[5] > 0.1
    assert derived.problem.weights.tolist() == [1.0] * 6
    # They are the resolved values: the run folder's scenario.toml carries them.
    assert derived.resolved["validation"]["kp"] == list(derived.validation.kp)


def test_the_time_step_bounds_the_frequency(derived):
    text = _ur5e("[validation]\ntimestep = 0.005\n")
    coarse = loads(text, source=UR5E, reader=READER)
    omega = STEP_MARGIN / (0.005 * np.sqrt(6))
    assert omega < OMEGA
    np.testing.assert_allclose(np.array(coarse.validation.kp), np.array(derived.validation.kp) * (omega / OMEGA) ** 2,
                               rtol=1e-12)


def test_a_given_kp_gets_a_critically_damped_kd(derived):
    text = _ur5e("[validation]\nkp = 100.0\n")
    sc = loads(text, source=UR5E, reader=READER)
    inertia = np.array(derived.validation.kp) / OMEGA**2
    np.testing.assert_allclose(np.array(sc.validation.kd), 2.0 * np.sqrt(100.0 * inertia), rtol=1e-12)


def test_the_paper_arm_keeps_its_gains_and_the_shipped_ur5e_derives_its_own(derived):
    paper = load()
    assert paper.validation.kp == (400.0, 2500.0, 1500.0) and paper.validation.kd == (40.0, 100.0, 80.0)
    assert paper.problem.weights.tolist() == [0.1, 0.6, 0.3]
    ur5e = load(UR5E, reader=READER)
    assert ur5e.validation.kp == derived.validation.kp and ur5e.validation.kd == derived.validation.kd
