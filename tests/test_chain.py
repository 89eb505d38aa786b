"""The general serial-chain dynamics (optimizer/arm/chain.py, read by sim/plant/chain_model.py) against the
3R closed form and against MuJoCo, on the paper's arm and on a random 6-joint chain."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import pytest

from workcycle.optimizer.arm import chain as ch
from workcycle.optimizer.arm import chain_rnea, dynamics
from workcycle.optimizer.arm.params import PAPER_ARM
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import ASSETS
from workcycle.sim.plant.chain_model import chain_from_model
from workcycle.sim.plant.mjcf import EE_SITE
from workcycle.sim.plant.model import build_model

#: Torque agreement [N·m] (issue 12, item 6): both sides are exact recursions in float64, so they
#: differ by round-off, ~1e-13 N·m for torques of ~100 N·m.
TAU_TOL = 1e-9
#: Relative torque agreement where torques are large (issue 12): |Δτ| <= TAU_REL · max|τ|.
TAU_REL = 1e-12
#: Mass-matrix agreement [kg·m²]: entries of ~1-10 kg·m², round-off ~1e-15.
MASS_TOL = 1e-12

UR5E_XML = ASSETS / "ur5e.xml"


def _mj_inverse(model, q, qd, qdd) -> np.ndarray:
    """mj_inverse's qfrc_inverse at each (m, n) state, contacts and joint limits off (free
    motion: random states may go through the floor or past a limit)."""
    m = copy.copy(model)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    d = mujoco.MjData(m)
    out = np.empty_like(q)
    for k in range(q.shape[0]):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(m, d)
        out[k] = d.qfrc_inverse
    return out


def _mj_mass(model, q) -> np.ndarray:
    d = mujoco.MjData(model)
    out = np.empty((q.shape[0], model.nv, model.nv))
    for k in range(q.shape[0]):
        d.qpos[:] = q[k]
        mujoco.mj_forward(model, d)
        mujoco.mj_fullM(model, d, out[k])
    return out


def _states(rng, m, n, scale=(3.0, 2.0, 5.0)):
    return (rng.uniform(-s, s, (m, n)) for s in scale)


def _assert_torques(actual, expected):
    err = np.abs(actual - expected)
    limit = np.maximum(TAU_TOL, TAU_REL * np.abs(expected).max())
    assert err.max() <= limit, f"largest torque error {err.max():.3g} N·m > {limit:.3g}"


# -- a random 6-joint chain ------------------------------------------------------------------

def _unit_quat(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _inertial(rng) -> str:
    # principal moments of some mass distribution: Ixx = s_y + s_z etc. satisfy the triangle
    # inequality; iquat is a random rotation, so the tensor in the body frame is full.
    s = rng.uniform(0.005, 0.08, 3)
    diag = (s[1] + s[2], s[0] + s[2], s[0] + s[1])
    return (f'<inertial pos="{_v(rng.uniform(-0.15, 0.15, 3))}" mass="{rng.uniform(0.5, 5.0):.17g}" '
            f'diaginertia="{_v(diag)}" quat="{_v(_unit_quat(rng))}"/>')


def _v(a) -> str:
    return " ".join(f"{float(x):.17g}" for x in a)


def random_chain_xml(seed: int, n: int = 6) -> str:
    """An MJCF chain of n hinges: a fixed, offset and rotated base body; random body offsets,
    orientations, joint anchors, axes among ±x/±y/±z and reference angles; random masses and full
    inertias; a fixed flange body between joints 3 and 4; a fixed tool body holding the site."""
    rng = np.random.default_rng(seed)
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    xml = [f'<body name="base" pos="{_v(rng.uniform(-0.2, 0.2, 3))}" quat="{_v(_unit_quat(rng))}">',
           _inertial(rng)]
    for i in range(n):
        xml.append(f'<body name="b{i}" pos="{_v(rng.uniform(-0.3, 0.3, 3))}" quat="{_v(_unit_quat(rng))}">')
        xml.append(f'<joint name="j{i}" type="hinge" axis="{_v(axes[rng.integers(6)])}" '
                   f'pos="{_v(rng.uniform(-0.1, 0.1, 3))}" ref="{rng.uniform(-1, 1):.17g}"/>')
        xml.append(_inertial(rng))
        if i == 2:
            xml.append(f'<body name="flange" pos="{_v(rng.uniform(-0.2, 0.2, 3))}" quat="{_v(_unit_quat(rng))}">')
            xml.append(_inertial(rng))
    xml.append(f'<body name="tool" pos="{_v(rng.uniform(-0.1, 0.1, 3))}" quat="{_v(_unit_quat(rng))}">')
    xml.append(_inertial(rng))
    xml.append(f'<site name="tip" pos="{_v(rng.uniform(-0.1, 0.1, 3))}"/>')
    xml.append("</body>" * (n + 3))  # tool, flange, the n links, base
    return ('<mujoco><compiler angle="radian"/><option gravity="0.4 -0.7 -9.81"/><worldbody>' + "".join(xml)
            + "</worldbody></mujoco>")


@pytest.fixture(scope="module")
def random_model():
    return mujoco.MjModel.from_xml_string(random_chain_xml(12))


@pytest.fixture(scope="module")
def random_chain(random_model):
    return chain_from_model(random_model, "tip")


@pytest.fixture(scope="module")
def paper_model():
    return build_model(PAPER_ARM)


# -- the paper's arm -------------------------------------------------------------------------

def test_paper_arm_matches_closed_form_and_mujoco(paper_model):
    # The paper arm's payload is a body welded to link3, which chain_from_model folds into the
    # last link: the chain's own payload stays 0 and is not added again.
    chain = chain_from_model(paper_model, EE_SITE)
    assert chain.n == 3 and chain.payload == 0.0
    np.testing.assert_array_equal(chain.mass, [0.9, 1.2, 1.0 + PAPER_ARM.payload])
    q, qd, qdd = _states(np.random.default_rng(1), 1000, 3)
    tau = ch.inverse_dynamics(q, qd, qdd, chain)
    assert np.abs(tau - dynamics.inverse_dynamics(q, qd, qdd, PAPER_ARM)).max() <= TAU_TOL
    assert np.abs(tau - _mj_inverse(paper_model, q, qd, qdd)).max() <= TAU_TOL
    assert np.abs(ch.mass_matrix(q, chain) - _mj_mass(paper_model, q)).max() <= MASS_TOL
    assert np.abs(ch.mass_matrix(q, chain) - dynamics.mass_matrix(q, PAPER_ARM)).max() <= MASS_TOL
    assert np.abs(ch.gravity_torque(q, chain) - dynamics.gravity_torque(q, PAPER_ARM)).max() <= TAU_TOL


def test_paper_arm_payload_added_by_the_caller():
    # Without the payload body's mass, the same 2 kg given as the chain's payload at the site.
    empty = build_model(dataclasses.replace(PAPER_ARM, payload=0.0))
    chain = chain_from_model(empty, EE_SITE).replace(payload=PAPER_ARM.payload)
    np.testing.assert_array_equal(chain.site, [0.0, 0.0, PAPER_ARM.lengths[2]])
    q, qd, qdd = _states(np.random.default_rng(2), 200, 3)
    expected = dynamics.inverse_dynamics(q, qd, qdd, PAPER_ARM)
    assert np.abs(ch.inverse_dynamics(q, qd, qdd, chain) - expected).max() <= TAU_TOL


# -- the random 6-joint chain ----------------------------------------------------------------

def test_random_chain_matches_mujoco(random_model, random_chain):
    assert random_chain.n == 6
    off_diagonal = random_chain.inertia - np.eye(3) * np.diagonal(random_chain.inertia, axis1=1, axis2=2)[:, None]
    assert np.all(np.abs(off_diagonal).max(axis=(1, 2)) > 1e-4)  # the tensors really are full
    q, qd, qdd = _states(np.random.default_rng(3), 1000, 6)
    _assert_torques(ch.inverse_dynamics(q, qd, qdd, random_chain), _mj_inverse(random_model, q, qd, qdd))
    assert np.abs(ch.mass_matrix(q, random_chain) - _mj_mass(random_model, q)).max() <= MASS_TOL


def test_random_chain_site_position(random_model, random_chain):
    q = np.random.default_rng(4).uniform(-3, 3, (50, 6))
    d = mujoco.MjData(random_model)
    expected = np.empty((50, 3))
    for k in range(50):
        d.qpos[:] = q[k]
        mujoco.mj_kinematics(random_model, d)
        expected[k] = d.site_xpos[random_model.site("tip").id]
    # positions of ~1 m, round-off ~1e-16 m
    assert np.abs(ch.positions(q, random_chain)[1] - expected).max() <= 1e-12


def _xpos(model, q, bodies):
    """MuJoCo's body origins (m, len(bodies), 3) at each q (m, n)."""
    d = mujoco.MjData(model)
    out = np.empty((q.shape[0], len(bodies), 3))
    for k in range(q.shape[0]):
        d.qpos[:] = q[k]
        mujoco.mj_kinematics(model, d)
        out[k] = d.xpos[bodies]
    return out


@pytest.mark.parametrize("which", ["random", "ur5e"])
def test_frame_origins_match_mujoco(which, random_model, random_chain):
    if which == "random":  # offset and rotated base, joint anchors off the origins, ref angles
        model, arm, site = random_model, random_chain, "tip"
    else:
        model = mujoco.MjModel.from_xml_path(str(UR5E_XML))
        arm, site = chain_from_model(model, "ee"), "ee"
    q = np.random.default_rng(9).uniform(-3, 3, (40, arm.n))
    bodies = [int(model.jnt_bodyid[j]) for j in range(model.njnt)]  # the body holding joint i
    d = mujoco.MjData(model)
    sites = np.empty((40, 3))
    for k in range(40):
        d.qpos[:] = q[k]
        mujoco.mj_kinematics(model, d)
        sites[k] = d.site_xpos[model.site(site).id]
    got = ch.frame_origins(q, arm)
    assert got.shape == (40, arm.n + 2, 3)
    np.testing.assert_array_equal(got[:, 0], 0.0)
    # positions of ~1 m, round-off ~1e-16 m
    assert np.abs(got[:, 1:-1] - _xpos(model, q, bodies)).max() <= 1e-12
    assert np.abs(got[:, -1] - sites).max() <= 1e-12
    np.testing.assert_array_equal(got[:, -1], ch.positions(q, arm)[1])


def test_frame_origins_of_a_planar_arm():
    """Two links of 0.4 and 0.3 m turning about z on a 0.2 m column: the elbow at
    0.4·(cos q1, sin q1) and the tip at that plus 0.3·(cos(q1 + q2), sin(q1 + q2)), at 0.2 m."""
    arm = ch.Chain(pos=[[0, 0, 0.2], [0.4, 0, 0]], quat=[[1, 0, 0, 0]] * 2, axis=[[0, 0, 1]] * 2,
                   anchor=np.zeros((2, 3)), mass=[1.0, 1.0], com=np.zeros((2, 3)),
                   inertia=[np.eye(3)] * 2, gravity=[0, 0, -9.81], site=[0.3, 0, 0])
    q = np.random.default_rng(10).uniform(-3, 3, (5, 7, 2))
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    elbow = np.stack([0.4 * np.cos(q1), 0.4 * np.sin(q1), np.full_like(q1, 0.2)], axis=-1)
    tip = elbow + np.stack([0.3 * np.cos(q12), 0.3 * np.sin(q12), np.zeros_like(q1)], axis=-1)
    expected = np.stack([np.zeros_like(elbow), np.broadcast_to([0, 0, 0.2], elbow.shape), elbow, tip], axis=-2)
    got = ch.frame_origins(q, arm)
    assert got.shape == (5, 7, 4, 3)
    assert np.abs(got - expected).max() <= 1e-15  # round-off of ~1 m


def test_energy_balance(random_chain):
    """dE/dt = q̇·τ along a smooth trajectory: the torque's power is what changes kinetic plus
    potential energy."""
    rng = np.random.default_rng(5)
    a, b = rng.uniform(-1, 1, 6), rng.uniform(0.5, 1.5, 6)
    w, phi = rng.uniform(0.5, 2.0, 6), rng.uniform(0, 2 * np.pi, 6)
    t = np.linspace(0.0, 3.0, 61)
    h = 1e-3  # step of the difference quotient [s]

    def state(t):
        t = np.asarray(t)[..., None]
        return (a + b * np.sin(w * t + phi), b * w * np.cos(w * t + phi), -b * w * w * np.sin(w * t + phi))

    chain = random_chain.replace(payload=1.5)  # the payload's energy too

    def energy(t):  # kinetic ½·q̇ᵀMq̇ plus potential −Σ m g·c (payload at the site)
        q, qd, _ = state(t)
        com, site = ch.positions(q, chain)
        kinetic = 0.5 * np.einsum("ki,kij,kj->k", qd, ch.mass_matrix(q, chain), qd)
        return kinetic - (com @ chain.gravity) @ chain.mass - chain.payload * site @ chain.gravity

    # 4th-order central difference. Here E reaches ~250 J and the power ~140 W. Truncation
    # h⁴/30·|E⁽⁵⁾|, with |E⁽⁵⁾| up to ~E·(2ω)⁵, is ~1e-9 W at h = 1e-3 s (measured: 9e-10 W;
    # 7e-8 W at h = 3e-3, 9e-6 W at h = 1e-2, the h⁴ law); round-off is ~1.5·eps·E/h ~ 1e-10 W.
    # 1e-7 W is two orders above both, 1e-9 of the power, and far below a modelling error
    # (dropping the velocity terms of τ gives ~8 W).
    dedt = (-energy(t + 2 * h) + 8 * energy(t + h) - 8 * energy(t - h) + energy(t - 2 * h)) / (12 * h)
    q, qd, qdd = state(t)
    power = np.sum(qd * ch.inverse_dynamics(q, qd, qdd, chain), axis=-1)
    assert np.abs(power).max() > 1.0  # the test has something to balance
    assert np.abs(dedt - power).max() <= 1e-7


def test_batched_equals_one_at_a_time(random_chain):
    q, qd, qdd = (a.reshape(4, 5, 6) for a in _states(np.random.default_rng(6), 20, 6))
    tau = ch.inverse_dynamics(q, qd, qdd, random_chain)
    mass = ch.mass_matrix(q, random_chain)
    assert tau.shape == (4, 5, 6) and mass.shape == (4, 5, 6, 6)
    for i in range(4):
        for j in range(5):
            np.testing.assert_array_equal(ch.inverse_dynamics(q[i, j], qd[i, j], qdd[i, j], random_chain), tau[i, j])
            np.testing.assert_array_equal(ch.mass_matrix(q[i, j], random_chain), mass[i, j])
    # broadcasting: one pose, many accelerations
    np.testing.assert_array_equal(ch.inverse_dynamics(q[0, 0], qd[0, 0], qdd, random_chain)[0, 0], tau[0, 0])


def test_ur5e_matches_mujoco():
    model = mujoco.MjModel.from_xml_path(str(UR5E_XML))
    chain = chain_from_model(model, "ee")
    assert chain.n == 6
    q, qd, qdd = _states(np.random.default_rng(8), 1000, chain.n)
    # the chain carries the file's armature (0.1 kg·m² on every joint), as MuJoCo's inverse and mass matrix do
    assert chain.armature.tolist() == [0.1] * 6
    _assert_torques(ch.inverse_dynamics(q, qd, qdd, chain), _mj_inverse(model, q, qd, qdd))
    assert np.abs(ch.mass_matrix(q, chain) - _mj_mass(model, q)).max() <= MASS_TOL
    # and without it on both sides
    for j in range(model.njnt):
        model.dof_armature[j] = 0.0
    _assert_torques(ch.inverse_dynamics(q, qd, qdd, chain.rigid()), _mj_inverse(model, q, qd, qdd))
    assert np.abs(ch.mass_matrix(q, chain.rigid()) - _mj_mass(model, q)).max() <= MASS_TOL


# -- the passes' sine and cosine ---------------------------------------------------------

def _trig(x) -> tuple[np.ndarray, np.ndarray]:
    """chain_rnea.trig_block on x (n, BLOCK): its SIN and COS rows."""
    b = chain_rnea.BLOCK
    w = chain_rnea.scratch(x.shape[0], np.zeros(3))
    for j in range(x.shape[0]):
        w[chain_rnea.row(j + 1, chain_rnea.Q):][:b] = x[j]
    chain_rnea.trig_block(w, x.shape[0], b)
    rows = [[w[chain_rnea.row(j + 1, r):][:b] for j in range(x.shape[0])] for r in (chain_rnea.SIN, chain_rnea.COS)]
    return np.array(rows[0]), np.array(rows[1])


def test_trig_block_against_libm():
    """Within 2^-53 of libm's, and 2 ulp where the value is not near a zero (measured: 2^-53
    and 2 ulp); exactly libm's beyond REDUCED; NaN for NaN and inf."""
    rng = np.random.default_rng(11)
    quarter = np.arange(-64, 64) * np.pi / 4  # octant boundaries, where the reduction switches
    x = np.concatenate([rng.uniform(-10, 10, 200_000), rng.uniform(-1e5, 1e5, 20_000), quarter,
                        np.nextafter(quarter, np.inf), np.nextafter(quarter, -np.inf), [0.0, -0.0, 1e-300, -1e-8]])
    x = np.concatenate([x, np.zeros(-x.size % chain_rnea.BLOCK)]).reshape(-1, chain_rnea.BLOCK)
    s, c = _trig(x)
    for got, ref in ((s, np.sin(x)), (c, np.cos(x))):
        err = np.abs(got - ref)
        assert err.max() <= 2.0**-53
        away = np.abs(ref) >= 1e-3
        assert (err[away] / np.spacing(np.abs(ref[away]))).max() <= 2.0
    big = np.array([[1.5e5, -3e7, 1e300, np.inf, -np.inf, np.nan] + [0.0] * (chain_rnea.BLOCK - 6)])
    s, c = _trig(big)
    np.testing.assert_array_equal(s[0, :3], np.sin(big[0, :3]))
    np.testing.assert_array_equal(c[0, :3], np.cos(big[0, :3]))
    assert np.all(np.isnan(s[0, 3:6])) and np.all(np.isnan(c[0, 3:6]))


# -- refusals --------------------------------------------------------------------------------

def _one_body(joints: str, extra: str = "") -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(
        f'<mujoco><worldbody><body name="a">{joints}<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
        f'<site name="s"/>{extra}</body></worldbody></mujoco>')


@pytest.mark.parametrize(("joints", "extra", "field", "words"), [
    ('<joint name="x" type="slide"/>', "", "robot.mjcf: joint 'x'", "must be a hinge"),
    ('<joint name="x"/><joint name="y"/>', "", "robot.mjcf: body 'a'", "exactly one hinge"),
    ('<joint name="x"/>', '<body name="arm2"><joint name="y"/><inertial pos="0 0 0" mass="1" '
     'diaginertia="1 1 1"/></body>', "robot.mjcf: joint 'y'", "not on the chain"),
    ('<freejoint name="x"/>', "", "robot.mjcf: joint 'x'", "must be a hinge"),
    ("", "", "robot.mjcf: site 's'", "no joint"),
])
def test_refuses_what_is_not_a_chain_of_hinges(joints, extra, field, words):
    with pytest.raises(InputError) as e:
        chain_from_model(_one_body(joints, extra), "s")
    assert e.value.field == field and words in e.value.reason


def test_refuses_a_missing_site(random_model):
    with pytest.raises(InputError, match="site 'nope': missing"):
        chain_from_model(random_model, "nope")


def test_chain_validates_its_fields(random_chain):
    with pytest.raises(InputError) as e:
        random_chain.replace(com=np.zeros((5, 3)))
    assert e.value.field == "com"
    with pytest.raises(InputError) as e:
        random_chain.replace(gravity=[0.0, 0.0, np.nan])
    assert e.value.field == "gravity"
    with pytest.raises(InputError) as e:
        random_chain.replace(axis=2 * random_chain.axis)
    assert e.value.field == "axis"
    with pytest.raises(InputError) as e:
        random_chain.replace(payload=-1.0)
    assert e.value.field == "payload"
    with pytest.raises(InputError) as e:
        ch.inverse_dynamics(np.zeros(5), np.zeros(6), np.zeros(6), random_chain)
    assert e.value.field == "q"
    assert not random_chain.mass.flags.writeable
