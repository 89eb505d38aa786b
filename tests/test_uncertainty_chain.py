"""A box of plants on a general chain (issue 18): the exact worst case from the rows' extra
Newton-Euler passes against every vertex, one plant at a time with MuJoCo's inverse dynamics and
with the chain's own; the kernel's robust peaks against that worst case along the plan; and the
shipped robust UR5e scenario."""

from __future__ import annotations

import copy
import itertools

import mujoco
import numpy as np
import pytest

from workcycle.optimizer.arm import backend as arms
from workcycle.optimizer.arm import chain
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.scenario.loader import ASSETS, load, loads
from workcycle.sim.plant.chain_mjcf import read_robot
from workcycle.sim.plant.chain_plant import build_chain_model
from workcycle.sim.plant.robot import READER

#: The worst case and a vertex's torque are both exact; they differ by round-off [N·m] (torques
#: of up to ~200 N·m, agreement ~1e-12 relative).
_ROUNDOFF = 1e-9
_DATA = __import__("pathlib").Path(__file__).parent / "data"


def _robot(which):
    if which == "ur5e":
        return read_robot(ASSETS / "ur5e.xml", "ee"), 3.0
    return read_robot(_DATA / "chain4_robot.xml", "tool"), 0.5


def _box(n, payload, *, friction=True):
    rng = np.random.default_rng(n)
    return Uncertainty(payload=0.4 * payload, mass_scale=rng.uniform(0.05, 0.2, n),
                       damping=rng.uniform(0.0, 0.3, n), friction=rng.uniform(0.0, 0.2, n) if friction else np.zeros(n),
                       armature=rng.uniform(0.0, 0.02, n))


def _states(n, m, seed):
    rng = np.random.default_rng(seed)
    q, qd, qdd = rng.uniform(-np.pi, np.pi, (m, n)), rng.uniform(-2, 2, (m, n)), rng.uniform(-8, 8, (m, n))
    qd[:4, 1] = 0.0  # at rest, the static friction bound
    return q, qd, qdd


def _scaled_chain(arm, scales):
    return arm.replace(mass=arm.mass * scales, inertia=arm.inertia * scales[:, None, None])


@pytest.mark.parametrize("which", ["chain4", "ur5e"])
def test_the_worst_case_is_the_largest_over_every_vertex(which):
    """Payload, each link's mass scale and each joint effect at either end: the chain's own
    dynamics one plant at a time. A joint's damping, friction and armature act on its own torque
    alone, so the vertices with every joint's at 0 or all at their bound hold each joint's worst."""
    robot, payload = _robot(which)
    arm = robot.chain.replace(payload=payload)
    n = arm.n
    box = _box(n, payload)
    q, qd, qdd = _states(n, 30, seed=1)
    worst = arms.worst_case(box, arms.box_rows(box, arm), q, qd, qdd, arm)
    best = np.zeros_like(worst)
    for corner in itertools.product(*([(-1, 1)] * (1 + n) + [(0, 1)] * 3)):
        p, scales, (eb, ef, ea) = corner[0], np.array(corner[1:1 + n]), corner[1 + n:]
        plant = _scaled_chain(arm, 1.0 + scales * box.mass_scale).replace(payload=payload + p * box.payload)
        tau = chain.inverse_dynamics(q, qd, qdd, plant) + eb * box.damping * qd + ea * box.armature * qdd
        f = ef * box.friction
        best = np.maximum(best, np.abs(tau + f * np.sign(qd)))
        best = np.maximum(best, np.where(qd == 0.0, np.abs(tau) + f, 0.0))
    np.testing.assert_allclose(worst, best, rtol=0, atol=_ROUNDOFF)


def _link_bodies(model, robot):
    """Each chain link's bodies: the joint's body and the bodies welded to it (the payload's aside)."""
    links = [model.joint(name).bodyid[0] for name in robot.joint_names]
    return [[b for b in range(model.nbody) if model.body_weldid[b] == link and "payload" not in model.body(b).name]
            for link in links]


@pytest.mark.parametrize("which", ["chain4", "ur5e"])
def test_the_worst_case_is_mujocos_largest_over_the_vertices(which):
    """The same against mj_inverse of each vertex plant: payload, link masses and inertias scaled
    in the compiled model, damping and armature (MuJoCo's dry friction is a soft constraint, not
    f·sign(q̇), so it is left out)."""
    robot, payload = _robot(which)
    arm = robot.chain.replace(payload=payload)
    n = arm.n
    box = _box(n, payload, friction=False)
    q, qd, qdd = _states(n, 12, seed=2)
    worst = arms.worst_case(box, arms.box_rows(box, arm), q, qd, qdd, arm)
    best = np.zeros_like(worst)
    for p, eb, ea in itertools.product((-1, 1), (0, 1), (0, 1)):
        base = build_chain_model(robot, payload=payload + p * box.payload, timestep=0.001,
                                 damping=eb * box.damping, armature=ea * box.armature)
        base.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        bodies = _link_bodies(base, robot)
        for scales in itertools.product((-1, 1), repeat=n):
            model = copy.copy(base)
            for i, s in enumerate(scales):
                for b in bodies[i]:
                    model.body_mass[b] *= 1.0 + s * box.mass_scale[i]
                    model.body_inertia[b] *= 1.0 + s * box.mass_scale[i]
            data = mujoco.MjData(model)
            for k in range(len(q)):
                data.qpos[:], data.qvel[:], data.qacc[:] = q[k], qd[k], qdd[k]
                mujoco.mj_inverse(model, data)
                best[k] = np.maximum(best[k], np.abs(data.qfrc_inverse))
    np.testing.assert_allclose(worst, best, rtol=0, atol=_ROUNDOFF)


@pytest.fixture(scope="module")
def ur5e_robust():
    return load(ASSETS / "ur5e_robust.toml", reader=READER)


def test_the_kernels_robust_peak_is_the_worst_case_along_the_plan(ur5e_robust):
    """The swarm's continuous peak over the box bounds the worst case at 1 ms samples and comes
    within what 1 ms can miss; it exceeds the nominal peak."""
    pr = ur5e_robust.problem
    lo, hi = pr.bounds()
    x = lo + (hi - lo) * np.random.default_rng(3).random((3, pr.dim))
    ev = pr.evaluate(x, refine="all")
    text = (ASSETS / "ur5e_robust.toml").read_text(encoding="utf-8")
    nominal = loads(text[:text.index("[uncertainty]")], source=ASSETS / "ur5e_robust.toml",
                    reader=READER).problem.evaluate(x, refine="all")  # the box's centre alone
    for i in range(len(x)):
        t = np.arange(0.0, float(pr.timing(x[i:i + 1]).cycle_time[0]), 1e-3)
        q, qd, qdd = pr.trajectory(x[i], t)
        worst = arms.worst_case(pr.uncertainty, pr.box_rows, q, qd, qdd, pr.arm).max(axis=0)
        assert np.all(ev.peak_torque[i] >= worst - 1e-9)
        assert np.all(ev.peak_torque[i] <= worst + 0.01 * np.maximum(worst, 1.0))
        assert np.all(ev.peak_torque[i] > nominal.peak_torque[i])
    np.testing.assert_array_equal(ev.P, nominal.P)  # the cost is the nominal plant's


def test_an_empty_box_on_a_chain_is_todays_problem_bit_for_bit():
    text = (ASSETS / "ur5e.toml").read_text(encoding="utf-8")
    a = loads(text, source=ASSETS / "ur5e.toml", reader=READER).problem
    b = loads(text + "\n[uncertainty]\npayload = 0.0\n", source=ASSETS / "ur5e.toml", reader=READER).problem
    lo, hi = a.bounds()
    x = lo + (hi - lo) * np.random.default_rng(4).random((20, a.dim))
    ea, eb = a.evaluate(x, refine="all"), b.evaluate(x, refine="all")
    for name in ("f", "P", "sigma", "peak_torque", "peak_time", "sampled_peak"):
        np.testing.assert_array_equal(getattr(ea, name), getattr(eb, name))


def test_the_rows_are_computed_once_per_problem(ur5e_robust):
    pr = ur5e_robust.problem
    assert pr.box_rows is pr.box_rows and len(pr.box_rows) == 1  # the payload's row
    row = pr.box_rows[0]
    assert row.payload == pr.uncertainty.payload and not row.mass.any() and not row.inertia.any()
