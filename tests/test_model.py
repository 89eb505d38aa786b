"""The MJCF of the arm against spec §1 / Tab. 2, the parameter round trip, and rejection of
models that are not this chain."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from workcycle.optimizer.arm.dynamics import inverse_dynamics
from workcycle.optimizer.arm.kinematics import end_effector, joint_positions
from workcycle.optimizer.arm.params import PAPER_ARM, ArmParams
from workcycle.optimizer.base.errors import InputError
from workcycle.sim.plant.chain_model import chain_from_model
from workcycle.sim.plant.chain_plant import PAYLOAD_BODY
from workcycle.sim.plant.mjcf import (
    ARM_XML,
    compile_file,
    paper_arm,
    paper_spec,
    params_from_model,
    torque_limits_from_model,
)
from workcycle.sim.plant.model import Plant, build_model, mujoco_inverse

# Geometry computed by MuJoCo and by the closed-form kinematics agree to round-off [m].
_POSITION_ROUNDOFF = 1e-12
# MuJoCo's inverse dynamics and the closed form agree to round-off, relative to the largest torque.
_TORQUE_ROUNDOFF = 1e-9


def _params_of_file(path) -> ArmParams:
    return params_from_model(compile_file(path))


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(ARM_XML))


def test_compiled_model_equals_spec_field_by_field(model):
    p = params_from_model(model)
    # spec §1 / Tab. 2, written out here rather than taken from PAPER_ARM.
    assert p.lengths == (0.4, 1.0, 1.0)
    assert p.masses == (0.9, 1.2, 1.0)
    assert p.com == (0.2, 0.5, 0.5)
    assert p.inertia == ((0.05, 0.03, 0.05), (0.1, 0.1, 0.002), (0.1, 0.1, 0.002))
    assert p.payload == 2.0
    assert p.gravity == 9.81
    assert p == PAPER_ARM
    np.testing.assert_array_equal(torque_limits_from_model(model), [10.0, 50.0, 30.0])


def test_model_has_no_unmodelled_effects_and_a_home_key(model):
    for name in ("j1", "j2", "j3"):
        j = model.joint(name)
        assert model.dof_damping[j.dofadr[0]] == 0
        assert model.dof_armature[j.dofadr[0]] == 0
        assert model.dof_frictionloss[j.dofadr[0]] == 0
    home = model.key("home")
    np.testing.assert_array_equal(home.qpos, [-0.266, -0.607, -1.928])
    assert model.geom("floor").type[0] == mujoco.mjtGeom.mjGEOM_PLANE


def test_kinematic_convention_matches_the_analytic_model(model):
    """Site ee and the joint bodies sit where spec §1's formulas put them, on both branches."""
    rng = np.random.default_rng(3)
    d = mujoco.MjData(model)
    for q in rng.uniform(-np.pi, np.pi, size=(50, 3)):
        d.qpos[:] = q
        mujoco.mj_kinematics(model, d)
        pts = joint_positions(q, PAPER_ARM)
        np.testing.assert_allclose(d.site("ee").xpos, end_effector(q, PAPER_ARM), atol=_POSITION_ROUNDOFF, rtol=0)
        np.testing.assert_allclose(d.body("link2").xpos, pts[1], atol=_POSITION_ROUNDOFF, rtol=0)
        np.testing.assert_allclose(d.body("link3").xpos, pts[2], atol=_POSITION_ROUNDOFF, rtol=0)


def test_smoke_steps_one_second_under_random_torques_without_warnings(model):
    rng = np.random.default_rng(0)
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    steps = round(1.0 / model.opt.timestep)
    for _ in range(steps):
        d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, d)
    assert d.time == pytest.approx(1.0)
    assert all(w.number == 0 for w in d.warning)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    # The drives really clamp: a command beyond the limit applies exactly the limit.
    d.ctrl[:] = [100.0, -100.0, 100.0]
    mujoco.mj_forward(model, d)
    np.testing.assert_array_equal(d.actuator_force, [10.0, -50.0, 30.0])


def _random_arm(rng) -> ArmParams:
    lengths = rng.uniform(0.2, 1.5, 3)
    masses = rng.uniform(0.2, 3.0, 3)
    com = lengths * rng.uniform(0.0, 1.0, 3)
    # Physical inertia diagonals: a >= b and the triangle inequality b + c >= a holds.
    inertia = []
    for _ in range(3):
        ixx = rng.uniform(0.01, 0.5)
        iyy = rng.uniform(0.01, 0.5)
        izz = rng.uniform(abs(ixx - iyy), ixx + iyy)
        inertia.append((ixx, iyy, izz))
    return ArmParams(lengths=lengths, masses=masses, com=com, inertia=inertia,
                     payload=rng.uniform(0.0, 5.0), gravity=rng.uniform(0.0, 12.0))


def test_round_trip_of_random_arms():
    """The paper's file with an arm's numbers written in reads back as that arm, to the bit; the
    plant built from it has the arm's dynamics (the analytic model's to round-off) and limits."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        p = _random_arm(rng)
        limits = rng.uniform(1.0, 100.0, 3)
        written = paper_spec(ARM_XML, p, limits).compile()
        assert params_from_model(written) == p.replace(payload=0.0)
        np.testing.assert_array_equal(torque_limits_from_model(written), limits)
        m = build_model(p, limits, timestep=0.002)
        np.testing.assert_array_equal(m.actuator_ctrlrange, np.column_stack([-limits, limits]))
        assert m.opt.timestep == 0.002
        q, qd, qdd = (rng.uniform(-2.0, 2.0, (8, 3)) for _ in range(3))
        tau = inverse_dynamics(q, qd, qdd, p)
        np.testing.assert_allclose(mujoco_inverse(m, q, qd, qdd), tau, rtol=_TORQUE_ROUNDOFF,
                                   atol=_TORQUE_ROUNDOFF * np.abs(tau).max())


def test_build_model_applies_plant_effects_and_moves_the_geometry():
    arm = PAPER_ARM.replace(lengths=(0.5, 1.2, 0.8), payload=3.0)
    plant = Plant(arm, damping=(0.1, 0.2, 0.3), frictionloss=0.05, armature=(0.0, 0.01, 0.02))
    m = plant.build((10.0, 50.0, 30.0), 0.001)
    np.testing.assert_array_equal(m.dof_damping, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(m.dof_frictionloss, [0.05, 0.05, 0.05])
    np.testing.assert_array_equal(m.dof_armature, [0.0, 0.01, 0.02])
    # The payload is a point mass at the end effector, as on any robot's plant.
    assert m.body(PAYLOAD_BODY).mass[0] == 3.0 and m.body("payload").mass[0] == 0.0
    np.testing.assert_array_equal(m.body(PAYLOAD_BODY).pos, [0.0, 0.0, 0.0])
    # The capsules follow the new lengths: link 3's runs from its joint to the payload.
    g = m.geom("link3_visual")
    assert g.size[1] == pytest.approx(0.4)  # half-length of a 0.8 m capsule
    np.testing.assert_allclose(g.pos, [0.0, 0.0, 0.4])
    # Such a plant is no longer the analytic model: its chain carries the effects.
    np.testing.assert_array_equal(chain_from_model(m, "ee").damping, [0.1, 0.2, 0.3])


def test_an_inertia_mujoco_would_refuse_is_rejected_first():
    """MuJoCo refuses an inertia that breaks A + B >= C; ArmParams says so before, by field."""
    with pytest.raises(ValueError, match=re.escape("inertia: link 2's diagonal (1, 0.1, 0.1) is not a rigid body's")):
        PAPER_ARM.replace(inertia=((0.05, 0.03, 0.05), (1.0, 0.1, 0.1), (0.1, 0.1, 0.002)))
    with pytest.raises(ValueError, match=re.escape("torque_limit: expected positive values, got (10, 0, 30)")):
        build_model(PAPER_ARM, (10.0, 0.0, 30.0))


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    text = ARM_XML.read_text(encoding="utf-8")
    assert text.count(old) == 1, old
    p = tmp_path / "arm.xml"
    p.write_text(text.replace(old, new), encoding="utf-8")
    return p


@pytest.mark.parametrize(
    "old, new, message",
    [
        ('<joint name="j2" axis="0 1 0"/>', '<joint name="j2" axis="1 0 0"/>',
         "joint 'j2': axis must be (0, 1, 0) in 'link2', got (1, 0, 0)"),
        ('<joint name="j3" axis="0 1 0"/>', '<joint name="j3" type="slide" axis="0 1 0"/>',
         "joint 'j3': must be a hinge, got mjJNT_SLIDE"),
        ('<joint name="j3" axis="0 1 0"/>', '<joint name="j3" axis="0 1 0"/><joint name="j4" axis="1 0 0"/>',
         "model: expected 3 hinge joints, got 4 joints with 4 degrees of freedom"),
        ('<inertial pos="0 0 0.5" mass="1.2" diaginertia="0.1 0.1 0.002"/>',
         '<inertial pos="0.1 0 0.5" mass="1.2" diaginertia="0.1 0.1 0.002"/>',
         "body 'link2': the centre of mass must lie on the link's z axis, got (0.1, 0, 0.5) m"),
        ('<inertial pos="0 0 0.5" mass="1.0" diaginertia="0.1 0.1 0.002"/>',
         '<inertial pos="0 0 0.5" mass="1.0" diaginertia="0.1 0.1 0.002" euler="0 0.3 0"/>',
         ("body 'link3': inertia tensor must be diagonal in the link frame (z along the link, y along "
         "the joint axis); its principal axes are rotated by quaternion (0.988771, 0, 0.149438, 0)")),
        ('<body name="link3" pos="0 0 1">', '<body name="link3" pos="0 0 1" euler="0 0 0.5">',
         "body 'link3': must not be rotated relative to its parent, got quaternion (0.968912, 0, 0, 0.247404)"),
        ('<body name="payload" pos="0 0 1">', '<body name="payload" pos="0 0.1 1">',
         "body 'payload': its origin must lie on the link's z axis, got (0, 0.1, 1) m"),
        ('<inertial pos="0 0 0" mass="2" diaginertia="0 0 0"/>',
         '<inertial pos="0 0 0" mass="2" diaginertia="0.01 0.01 0.01"/>',
         ("body 'payload': must be a point mass at its origin (zero inertia), got centre (0, 0, 0) m "
         "and inertia (0.01, 0.01, 0.01) kg·m²")),
        ('<motor name="m2" joint="j2" gear="1" ctrlrange="-50 50" forcerange="-50 50"/>',
         '<motor name="m2" joint="j3" gear="1" ctrlrange="-50 50" forcerange="-50 50"/>',
         "actuator 'm2': must drive joint 'j2'"),
        ('<motor name="m3" joint="j3" gear="1" ctrlrange="-30 30" forcerange="-30 30"/>',
         '<motor name="m3" joint="j3" gear="1" ctrlrange="-30 30"/>',
         "actuator 'm3': needs a symmetric forcerange, the torque limit of 'j3'; got none"),
        ('<motor name="m1" joint="j1" gear="1" ctrlrange="-10 10" forcerange="-10 10"/>',
         '<motor name="m1" joint="j1" gear="2" ctrlrange="-10 10" forcerange="-10 10"/>',
         "actuator 'm1': must be a <motor> with gear 1 (torque equals control)"),
        ('<joint type="hinge" damping="0" armature="0" frictionloss="0"/>',
         '<joint type="hinge" damping="0" armature="0.01" frictionloss="0"/>',
         "joint 'j1': armature must be 0 (the analytic model has none), got 0.01"),
        ('<option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>',
         '<option timestep="0.001" integrator="RK4" gravity="0 1 -9.81"/>',
         "option: gravity must point along -z, got (0, 1, -9.81) m/s²"),
        ('<site name="ee" size="0.01" rgba="0.9 0.2 0.2 1"/>', "",
         "site 'ee': missing from the model"),
    ],
)
def test_bad_mjcf_is_rejected_with_an_exact_message(tmp_path, old, new, message):
    path = _edited(tmp_path, old, new)
    with pytest.raises(InputError) as err:
        _params_of_file(path)
    assert str(err.value) == message
    # The field is the MJCF element the message names, the reason the rest.
    assert message == f"{err.value.field}: {err.value.reason}"
    assert err.value.field == message.split(": ")[0]


def test_build_model_names_the_bad_argument_and_the_bad_element(tmp_path):
    with pytest.raises(InputError) as err:
        build_model(PAPER_ARM, timestep=0.0)
    assert (err.value.field, str(err.value)) == ("timestep", "timestep: expected a positive number of seconds, got 0.0")
    with pytest.raises(InputError) as err:
        build_model(PAPER_ARM, damping=(0.0, -1.0, 0.0))
    assert (err.value.field, str(err.value)) == ("damping", "damping: expected finite values >= 0, got (0, -1, 0)")
    path = _edited(tmp_path, '<motor name="m2" joint="j2" gear="1" ctrlrange="-50 50" forcerange="-50 50"/>',
                   '<motor name="m2" joint="j3" gear="1" ctrlrange="-50 50" forcerange="-50 50"/>')
    with pytest.raises(InputError) as err:
        build_model(PAPER_ARM, mjcf=path)
    assert (err.value.field, err.value.reason) == ("actuator 'm2'", "must drive joint 'j2'")


def _model_bytes(m: mujoco.MjModel) -> bytes:
    buf = np.zeros(mujoco.mj_sizeModel(m), dtype=np.uint8)
    mujoco.mj_saveModel(m, None, buf)
    return buf.tobytes()


def test_build_model_hands_out_copies_that_a_caller_may_change(tmp_path):
    """Models are compiled once per set of parameters; changing one never shows in the next."""
    first = build_model(PAPER_ARM, damping=0.1)
    pristine = _model_bytes(first)
    first.body_mass[1] = 99.0
    first.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    again = build_model(PAPER_ARM, damping=0.1)
    assert again is not first
    assert _model_bytes(again) == pristine
    # A cached model is the one MuJoCo compiles from the XML with the same parameters set.
    spec = mujoco.MjSpec.from_file(str(ARM_XML))
    for name in ("j1", "j2", "j3"):
        spec.joint(name).damping = [0.1, 0.0, 0.0]
    direct = spec.compile()
    np.testing.assert_array_equal(again.dof_damping, direct.dof_damping)
    np.testing.assert_array_equal(again.body_subtreemass[:4], direct.body_subtreemass[:4])
    # An edited MJCF is read again, not served from the cache.
    path = _edited(tmp_path, '<inertial pos="0 0 0" mass="2" diaginertia="0 0 0"/>',
                   '<inertial pos="0 0 0" mass="2" diaginertia="0 0 0"/>')
    build_model(PAPER_ARM, mjcf=path)
    path.write_text(path.read_text(encoding="utf-8").replace('<joint name="j2" axis="0 1 0"/>',
                                                             '<joint name="j2" axis="1 0 0"/>'), encoding="utf-8")
    with pytest.raises(InputError, match=re.escape("joint 'j2': axis must be (0, 1, 0) in 'link2', got (1, 0, 0)")):
        build_model(PAPER_ARM, mjcf=path)


def test_unreadable_mjcf_is_rejected_on_one_line(tmp_path):
    with pytest.raises(InputError, match=r"^path: no such file '.*nothere\.xml'$") as err:
        _params_of_file(tmp_path / "nothere.xml")
    assert err.value.field == "path"
    p = tmp_path / "broken.xml"
    p.write_text("<mujoco><worldbody><body></worldbody></mujoco>", encoding="utf-8")
    with pytest.raises(ValueError) as err:
        _params_of_file(p)
    assert str(err.value).startswith("broken.xml: not a valid MuJoCo model: XML parse error")
    assert "\n" not in str(err.value)


def test_scenario_can_name_the_mjcf(tmp_path):
    from workcycle.sim.jobs.commands import load_scenario

    heavy = _edited(tmp_path, '<inertial pos="0 0 0" mass="2" diaginertia="0 0 0"/>',
                    '<inertial pos="0 0 0" mass="2.5" diaginertia="0 0 0"/>')
    sc_file = tmp_path / "s.toml"
    sc_file.write_text(f'[robot]\nmjcf = "{heavy.name}"\n', encoding="utf-8")
    sc = load_scenario(str(sc_file))
    assert sc.problem.arm == PAPER_ARM.replace(payload=2.5)
    assert sc.mjcf == heavy.resolve()


def test_scenario_takes_the_torque_limits_of_its_mjcf(tmp_path):
    from workcycle.optimizer.scenario.loader import ScenarioError
    from workcycle.sim.jobs.commands import load_scenario

    weak = _edited(tmp_path, 'ctrlrange="-30 30" forcerange="-30 30"', 'ctrlrange="-25 25" forcerange="-25 25"')
    sc_file = tmp_path / "s.toml"
    sc_file.write_text(f'[robot]\nmjcf = "{weak.name}"\n', encoding="utf-8")
    np.testing.assert_array_equal(load_scenario(str(sc_file)).problem.torque_limit, [10, 50, 25])
    sc_file.write_text(f'[robot]\nmjcf = "{weak.name}"\n[limits]\ntorque = [10, 50, 30]\n', encoding="utf-8")
    with pytest.raises(ScenarioError) as e:
        load_scenario(str(sc_file))
    assert str(e.value) == ("limits.torque: [10.0, 50.0, 30.0] differs from the motor ranges "
                            "[10.0, 50.0, 25.0] of robot.mjcf")


def test_dm_control_loads_the_same_arm():
    """Users of dm_control get the same robot: its PyMJCF loader and Physics read assets/arm.xml."""
    from dm_control import mjcf

    physics = mjcf.Physics.from_mjcf_model(mjcf.from_path(str(ARM_XML)))
    assert params_from_model(physics.model.ptr) == PAPER_ARM
    physics.step()
    assert physics.data.ptr.warning.number.sum() == 0


def test_the_arm_read_from_mjcf_satisfies_the_scenario_fields():
    """What an MJCF gives passes the same checks as the scenario fields it becomes."""
    from workcycle.optimizer.config.schema import FIELDS, check_value

    arm, limits = paper_arm(ARM_XML)
    for key, value in (("lengths", list(arm.lengths)), ("masses", list(arm.masses)), ("com", list(arm.com)),
                       ("inertia", [list(r) for r in arm.inertia]), ("payload", arm.payload),
                       ("gravity", arm.gravity)):
        check_value(f"robot.{key}", value, FIELDS["robot"][key])
    check_value("limits.torque", [float(a) for a in limits], FIELDS["limits"]["torque"])


@pytest.mark.parametrize("old, new, field", [
    ('ctrlrange="-50 50" forcerange="-50 50"', 'ctrlrange="-2e9 2e9" forcerange="-2e9 2e9"',
     "actuator 'm2' forcerange"),
    ('<inertial pos="0 0 0.5" mass="1.2"', '<inertial pos="0 0 0.5" mass="2e6"', "body 'link2' mass"),
    ('<body name="link3" pos="0 0 1">', '<body name="link3" pos="0 0 101">', "body 'link3' pos"),
])
def test_mjcf_values_beyond_the_scenario_bounds_name_their_element(tmp_path, old, new, field):
    text = ARM_XML.read_text(encoding="utf-8")
    assert text.count(old) == 1, old
    p = tmp_path / "arm.xml"
    p.write_text(text.replace(old, new), encoding="utf-8")
    with pytest.raises(InputError) as e:
        paper_arm(p)
    assert e.value.field == field and e.value.reason.startswith("must be <=")


def test_the_paper_plant_steps_as_the_files_own_model_to_the_bit():
    """The one builder's plant of the 3R arm (payload a body of its own at ee, the harness's
    motors) moves exactly as arm.xml compiled with the same numbers set in place (payload in
    its payload body, the file's motors), contacts and clamped drives included."""
    arm = PAPER_ARM.replace(payload=2.7, masses=(0.9, 1.3, 0.8))
    limits = (10.0, 50.0, 30.0)
    built = build_model(arm, limits, 0.001)
    spec = mujoco.MjSpec.from_file(str(ARM_XML))
    for name, mass in zip(("link1", "link2", "link3", "payload"), (*arm.masses, arm.payload), strict=True):
        spec.body(name).mass = mass
    direct = spec.compile()
    rng = np.random.default_rng(5)
    d0, d1 = mujoco.MjData(direct), mujoco.MjData(built)
    mujoco.mj_resetDataKeyframe(direct, d0, direct.key("home").id)
    mujoco.mj_resetDataKeyframe(built, d1, built.key("home").id)
    contacts = 0
    for _ in range(2000):
        d0.ctrl[:] = d1.ctrl[:] = rng.uniform(-1.2, 1.2, 3) * np.array(limits)  # beyond the limits too
        mujoco.mj_step(direct, d0)
        mujoco.mj_step(built, d1)
        contacts = max(contacts, d0.ncon)
    assert contacts > 0  # the arm did touch the floor or itself
    np.testing.assert_array_equal(d1.qpos, d0.qpos)
    np.testing.assert_array_equal(d1.qvel, d0.qvel)
    np.testing.assert_array_equal(d1.actuator_force, d0.actuator_force)
