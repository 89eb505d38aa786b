"""Reading any serial arm from MJCF (sim/plant/chain_mjcf.py): what is accepted (the UR5e, an arm with
<include>, <default> classes, primitive geoms and motors declared out of order) and one hostile
file per refusal, each with its exact field and reason; and its plant (sim/plant/chain_plant.py)
against mj_inverse: the payload a point mass at the site, damping and armature in qfrc."""

from __future__ import annotations

import copy
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from workcycle.optimizer.arm import chain as ch
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import ASSETS
from workcycle.sim.plant.chain_mjcf import Request, Robot, driven_model, read_robot
from workcycle.sim.plant.chain_model import chain_from_model
from workcycle.sim.plant.chain_plant import PAYLOAD_BODY, build_chain_model
from workcycle.sim.plant.torque_plant import MOTOR_PREFIX

DATA = Path(__file__).resolve().parent / "data"
UR5E_SCENE = ASSETS / "ur5e_scene.xml"


# -- accepted ----------------------------------------------------------------------------------

def _applied_torque(model, actuator: int, ctrl: float) -> np.ndarray:
    """MuJoCo's joint torques (nv,) [N·m] when one actuator alone has control ctrl (clamped as
    MuJoCo clamps it)."""
    d = mujoco.MjData(model)
    d.ctrl[actuator] = ctrl
    mujoco.mj_forward(model, d)
    return d.qfrc_actuator.copy()


def test_ur5e_scene_through_its_include():
    robot = read_robot(UR5E_SCENE, "ee")
    assert isinstance(robot, Robot) and robot.n == 6 and robot.site == "ee" and robot.mjcf == UR5E_SCENE
    assert robot.joint_names == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                                 "wrist_2_joint", "wrist_3_joint")
    np.testing.assert_array_equal(robot.torque_limit, [150, 150, 150, 28, 28, 28])
    np.testing.assert_array_equal(robot.gear, np.ones(6))
    model = mujoco.MjModel.from_xml_path(str(UR5E_SCENE))
    assert [model.actuator(int(a)).name for a in robot.actuator_ids] == [
        n.removesuffix("_joint") for n in robot.joint_names]
    assert robot.chain.payload == 0.0
    # the robot file alone reads the same robot
    alone = read_robot(ASSETS / "ur5e.xml", "ee")
    np.testing.assert_array_equal(alone.chain.inertia, robot.chain.inertia)
    np.testing.assert_array_equal(alone.torque_limit, robot.torque_limit)


def test_include_defaults_primitive_geoms_and_motors_out_of_order():
    path = DATA / "chain4.xml"
    robot = read_robot(path, "tool")
    assert robot.n == 4 and robot.joint_names == ("yaw", "shoulder", "elbow", "roll")
    file_model = mujoco.MjModel.from_xml_path(str(path))
    assert file_model.nmesh == 0 and [file_model.actuator(i).name for i in range(4)] == [
        "m_elbow", "m_roll", "m_yaw", "m_shoulder"]
    # the file's motors, out of order and geared, become the harness's: one per joint, in chain order
    model, _ = driven_model(path, Request(site="tool"))
    assert [model.actuator(int(a)).name for a in robot.actuator_ids] == [
        MOTOR_PREFIX + j for j in ("yaw", "shoulder", "elbow", "roll")]
    np.testing.assert_array_equal(robot.gear, [1.0, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(robot.torque_limit, [40.0, 75.0, 40.0, 12.0])  # by hand: chain4_robot.xml
    # MuJoCo's own answer: each motor at a large command moves its joint alone, by its limit
    for i, a in enumerate(robot.actuator_ids):
        for sign in (1.0, -1.0):
            tau = _applied_torque(model, int(a), sign * 1e6)
            expected = np.zeros(4)
            expected[i] = sign * np.sign(robot.gear[i]) * robot.torque_limit[i]
            np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-12)
        small = _applied_torque(model, int(a), 0.1)  # within every bound: gear·ctrl
        assert small[i] == pytest.approx(robot.gear[i] * 0.1, abs=1e-12)
    np.testing.assert_array_equal(robot.chain.mass, chain_from_model(file_model, "tool").mass)


def test_the_paper_arm_is_a_chain_too():
    robot = read_robot(ASSETS / "arm.xml", "ee")
    assert robot.joint_names == ("j1", "j2", "j3")
    np.testing.assert_array_equal(robot.torque_limit, [10.0, 50.0, 30.0])


def test_robot_arrays_are_read_only():
    robot = read_robot(DATA / "chain4.xml", "tool")
    for a in (robot.torque_limit, robot.actuator_ids, robot.gear):
        with pytest.raises(ValueError):
            a[0] = 0


# -- refused -----------------------------------------------------------------------------------

#: A 2-joint arm that read_robot accepts; each case below changes one placeholder.
ARM = """<mujoco>
  <compiler autolimits="true"/>
  <option{option}>{flags}</option>
  <worldbody>
    <body name="link1">
      <joint name="shoulder" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.03"/>
      {in_link1}
      <body name="link2" pos="0.5 0 0"{link2}>
        <joint name="elbow" axis="0 1 0"{elbow}/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03"/>
        <site name="ee" pos="0.4 0 0"/>
        {in_link2}
      </body>
    </body>
    {world}
  </worldbody>
  <actuator>
    <motor name="m1" joint="shoulder" ctrlrange="-10 10"/>
    {m2}
  </actuator>
  {extra}
</mujoco>
"""
M2 = '<motor name="m2" joint="elbow" ctrlrange="-5 5"/>'
_PLACES = dict(option="", flags="", in_link1="", link2="", elbow="", in_link2="", world="", m2=M2, extra="")
F = "robot.mjcf"


def _arm(tmp_path, **places):
    path = tmp_path / "arm.xml"
    path.write_text(ARM.format(**{**_PLACES, **places}), encoding="utf-8")
    return path


def test_the_template_arm_is_accepted(tmp_path):
    robot = read_robot(_arm(tmp_path), "ee")
    assert robot.joint_names == ("shoulder", "elbow")
    np.testing.assert_array_equal(robot.torque_limit, [10.0, 5.0])


REQUIRED = ("required: robot.mjcf gives joint 'elbow' no torque limit (no forcerange on its actuator, no "
            "actuatorfrcrange); give limits.torque, 2 values [N·m] in chain order")
SERVO = '<position name="m2" joint="elbow" kp="10" ctrlrange="-1 1"/>'

#: Files refused, each with its one line: (places, field, reason).
CASES = {
    "free joint": (dict(world='<body name="box" pos="1 0 0"><freejoint name="box_free"/>'
                              '<geom type="box" size="0.05 0.05 0.05"/></body>'),
                   f"{F}: joint 'box_free'", "a floating base is not supported: the arm must be fixed to the world "
                   "(use the robot's file without its free joint)"),
    "ball joint": (dict(elbow=' type="ball"', m2=""), f"{F}: joint 'elbow'", "ball joints are not supported: a chain "
                   "joint must be a hinge (and a joint off the chain a hinge or a slide, to be locked)"),
    "slide joint": (dict(elbow=' type="slide"'), f"{F}: joint 'elbow'",
                    "is a slide on the chain to the end effector, which must be of hinges: name an end effector "
                    "before it"),
    "two joints in one body": (dict(in_link2='<joint name="twist" axis="1 0 0"/>'), f"{F}: body 'link2'",
                               "must have exactly one hinge joint on the chain to the end effector, has 'elbow', "
                               "'twist'"),
    # where the file gives a chain joint no torque limit, limits.torque must
    "joint without a motor": (dict(m2=""), "limits.torque", REQUIRED),
    "position servo without a forcerange": (dict(m2=SERVO), "limits.torque", REQUIRED),
    "activation dynamics": (dict(m2='<general name="m2" joint="elbow" dyntype="filter" dynprm="0.1" '
                                    'ctrlrange="-5 5"/>'), "limits.torque", REQUIRED),
    "affine gain": (dict(m2='<general name="m2" joint="elbow" gaintype="affine" ctrlrange="-5 5"/>'),
                    "limits.torque", REQUIRED),
    "zero gear": (dict(m2='<motor name="m2" joint="elbow" gear="0" ctrlrange="-5 5"/>'), "limits.torque", REQUIRED),
    "no torque limit": (dict(m2='<motor name="m2" joint="elbow"/>'), "limits.torque", REQUIRED),
    "actuator damping": (dict(m2='<motor name="m2" joint="elbow" ctrlrange="-5 5" damping="0.1"/>'),
                         f"{F}: actuator 'm2'",
                         "damping 0.1 of its own is not supported: give it to the joint instead"),
    "actuator armature": (dict(m2='<motor name="m2" joint="elbow" ctrlrange="-5 5" armature="0.1"/>'),
                          f"{F}: actuator 'm2'",
                          "armature 0.1 of its own is not supported: give it to the joint instead"),
    "one-sided range": (dict(m2='<motor name="m2" joint="elbow" ctrlrange="0 5"/>'),
                        f"{F}: actuator 'm2' ctrlrange", "must be > 0, got -0.0"),
    "torque limit out of range": (dict(m2='<motor name="m2" joint="elbow" ctrlrange="-2e9 2e9"/>'),
                                  f"{F}: actuator 'm2' ctrlrange", "must be <= 1e+09, got 2000000000.0"),
    "asymmetric actuatorfrcrange": (dict(elbow=' actuatorfrcrange="-1 2"'), f"{F}: joint 'elbow'",
                                    "actuatorfrcrange must be symmetric about 0, [-M, M] with M > 0 (the torque "
                                    "limit), got [-1, 2]"),
    "tendon": (dict(extra='<tendon><fixed name="coupling"><joint joint="shoulder" coef="1"/>'
                          '<joint joint="elbow" coef="-1"/></fixed></tendon>'),
               f"{F}: tendon 'coupling'", "spans a chain joint or a path in space: only tendons among the joints off "
               "the chain (a gripper's) are supported"),
    "equality constraint": (dict(extra='<equality><joint name="lock" joint1="elbow"/></equality>'),
                            f"{F}: equality 'lock'", "couples a chain joint: each chain joint must move on its own "
                            "drive"),
    "flex": (dict(extra='<deformable><flex name="rope" dim="1" body="link1 link2" vertex="0 0 0 0 0 0" '
                        'element="0 1"><edge stiffness="10"/></flex></deformable>'),
             f"{F}: flex 'rope'", "flexes (deformable bodies) are not supported"),
    "joint stiffness": (dict(elbow=' stiffness="2"'), f"{F}: joint 'elbow'",
                        "stiffness must be 0 in the MJCF (the analytic model has no springs), got 2"),
    "gravity compensation": (dict(link2=' gravcomp="1"'), f"{F}: body 'link2'",
                             "gravcomp 1 is a force that bypasses the drives, which the analytic model cannot have: "
                             "use a file without gravcomp"),
    "actuation disabled": (dict(flags='<flag actuation="disable"/>'), f"{F}: option",
                           "flag actuation must stay enabled (the motors and their torque limits need it)"),
    "control clamping disabled": (dict(flags='<flag clampctrl="disable"/>'), f"{F}: option",
                                  "flag clampctrl must stay enabled (the motors and their torque limits need it)"),
    "fluid forces": (dict(option=' density="1.2"'), f"{F}: option",
                     "fluid forces must be off (density and viscosity 0), got density 1.2, viscosity 0"),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_refuses(tmp_path, case):
    places, field, reason = CASES[case]
    with pytest.raises(InputError) as e:
        read_robot(_arm(tmp_path, **places), "ee")
    assert (e.value.field, e.value.reason) == (field, reason)


#: Files taken as they come (the harness drives each chain joint with its own motor): (places,
#: torque limits [N·m], (damping, armature, frictionloss) of the elbow).
ACCEPTED = {
    "a branch, locked": (dict(in_link1='<body name="side_link" pos="0 0.2 0"><joint name="side" axis="0 0 1"/>'
                                       '<geom size="0.05"/></body>'), [10.0, 5.0], (0.0, 0.0, 0.0)),
    "a joint below the site, locked": (dict(in_link2='<body name="finger" pos="0.4 0 0"><joint name="grip" '
                                                     'axis="0 0 1"/><geom size="0.01"/></body>'),
                                       [10.0, 5.0], (0.0, 0.0, 0.0)),
    "a position servo with a forcerange": (dict(m2=SERVO.replace("/>", ' forcerange="-4 4"/>')), [10.0, 4.0],
                                           (0.0, 0.0, 0.0)),
    "a gain of 2": (dict(m2='<general name="m2" joint="elbow" gainprm="2" ctrlrange="-5 5"/>'), [10.0, 10.0],
                    (0.0, 0.0, 0.0)),
    "two motors on one joint: the smaller limit": (dict(m2=M2 + '<motor name="m2b" joint="elbow" ctrlrange="-3 3"/>'),
                                                   [10.0, 3.0], (0.0, 0.0, 0.0)),
    "an actuator on a site, removed": (dict(m2=M2 + '<general name="push" site="ee" ctrlrange="-1 1"/>'),
                                       [10.0, 5.0], (0.0, 0.0, 0.0)),
    "an asymmetric range: its smaller side": (dict(m2='<motor name="m2" joint="elbow" ctrlrange="-5 8"/>'),
                                              [10.0, 5.0], (0.0, 0.0, 0.0)),
    "joint damping, armature and friction": (dict(elbow=' damping="0.5" armature="0.01" frictionloss="0.2"'),
                                             [10.0, 5.0], (0.5, 0.01, 0.2)),
}


@pytest.mark.parametrize("case", list(ACCEPTED), ids=list(ACCEPTED))
def test_takes_a_file_as_it_comes(tmp_path, case):
    places, limits, (damping, armature, friction) = ACCEPTED[case]
    robot = read_robot(_arm(tmp_path, **places), "ee")
    assert robot.joint_names == ("shoulder", "elbow")
    assert robot.torque_limit.tolist() == limits
    assert (robot.chain.damping[1], robot.chain.armature[1], robot.chain.frictionloss[1]) == (damping, armature,
                                                                                            friction)


def test_refuses_a_missing_site(tmp_path):
    with pytest.raises(InputError) as e:
        read_robot(_arm(tmp_path), "tool")
    assert (e.value.field, e.value.reason) == ("robot.site", "robot.mjcf has no site or body 'tool'")


def test_refuses_an_unnamed_chain_joint(tmp_path):
    path = _arm(tmp_path, m2="", elbow=' actuatorfrcrange="-5 5"')
    path.write_text(path.read_text().replace('<joint name="elbow"', '<joint'), encoding="utf-8")
    with pytest.raises(InputError) as e:
        read_robot(path, "ee")
    assert (e.value.field, e.value.reason) == ("robot.mjcf: joint #1", "needs a name (the outputs name each joint)")


@pytest.mark.parametrize(("places", "start"), [
    (dict(world="<bogus/>"), "MuJoCo cannot compile it: XML Error: Schema violation: unrecognized element"),
    (dict(world='<body name="empty"><joint name="loose"/></body>'),
     "MuJoCo cannot compile it: Error: mass and inertia of moving bodies must be larger than mjMINVAL"),
], ids=["parse", "compile"])
def test_what_mujoco_refuses_is_one_line(tmp_path, places, start):
    with pytest.raises(InputError) as e:
        read_robot(_arm(tmp_path, **places), "ee", source="robot.mjcf")
    assert e.value.field == "robot.mjcf" and e.value.reason.startswith(start) and "\n" not in e.value.reason


def test_every_file_passes_the_guard(tmp_path):
    with pytest.raises(InputError) as e:
        read_robot(tmp_path / "nope.xml", "ee")
    assert e.value.field == "robot.mjcf" and e.value.reason.startswith("no such file")
    (tmp_path / "parts").mkdir()
    main = tmp_path / "main.xml"
    main.write_text('<mujoco><include file="parts"/></mujoco>', encoding="utf-8")
    with pytest.raises(InputError) as e:  # an include that is a folder never reaches MuJoCo
        read_robot(main, "ee")
    assert e.value.field == "robot.mjcf: include 'parts'" and "a folder" in e.value.reason


def test_source_names_the_field(tmp_path):
    with pytest.raises(InputError) as e:
        read_robot(_arm(tmp_path, elbow=' type="slide"'), "ee", source="task.robot")
    assert e.value.field == "task.robot: joint 'elbow'"


# -- the plant (sim/plant/chain_plant.py) ------------------------------------------------------------

#: Torque agreement [N·m] (issue 12): both sides are exact recursions in float64 (measured ~3e-13).
TAU_TOL = 1e-9


def _mj_inverse(model, q, qd, qdd) -> np.ndarray:
    """mj_inverse's qfrc_inverse at each (m, n) state, contacts and constraints off (free motion:
    random states may go through the floor or past a limit)."""
    m = copy.copy(model)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    d = mujoco.MjData(m)
    out = np.empty_like(q)
    for k in range(q.shape[0]):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(m, d)
        out[k] = d.qfrc_inverse
    return out


def _states(seed: int, m: int, n: int):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-s, s, (m, n)) for s in (3.0, 2.0, 5.0))


@pytest.mark.parametrize(("path", "site"), [(UR5E_SCENE, "ee"), (DATA / "chain4.xml", "tool")], ids=["ur5e", "chain4"])
def test_plant_payload_is_a_point_mass_at_the_site(path, site):
    robot = read_robot(path, site)
    payload = 3.0
    model = build_chain_model(robot, payload=payload, timestep=0.001)
    expected = robot.chain.replace(payload=payload)
    q, qd, qdd = _states(21, 500, robot.n)
    tau = _mj_inverse(model, q, qd, qdd)
    assert np.abs(ch.inverse_dynamics(q, qd, qdd, expected) - tau).max() <= TAU_TOL
    read_back = chain_from_model(model, site)  # the payload body folds into the last link
    assert np.abs(ch.inverse_dynamics(q, qd, qdd, read_back) - tau).max() <= TAU_TOL
    # not the chain without the payload (the test can fail)
    assert np.abs(ch.inverse_dynamics(q, qd, qdd, robot.chain) - tau).max() > 1.0
    # the payload's body sits at the site, whatever the pose
    d = mujoco.MjData(model)
    body = model.body(PAYLOAD_BODY)
    assert body.mass[0] == payload and not np.any(body.inertia)
    for k in range(5):
        d.qpos[:] = q[k]
        mujoco.mj_kinematics(model, d)
        np.testing.assert_allclose(d.xpos[body.id], d.site_xpos[model.site(site).id], rtol=0, atol=1e-12)


def test_plant_effects_timestep_and_integrator():
    robot = read_robot(UR5E_SCENE, "ee")
    damping = np.array([0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
    armature = np.array([0.1, 0.1, 0.08, 0.02, 0.02, 0.01])
    nominal = build_chain_model(robot, payload=1.0, timestep=0.001)
    model = build_chain_model(robot, payload=1.0, timestep=0.002, integrator="implicitfast", damping=damping,
                              frictionloss=0.3, armature=armature)
    assert model.opt.timestep == 0.002 and model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert nominal.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    np.testing.assert_array_equal(model.dof_damping, damping)
    np.testing.assert_array_equal(model.dof_armature, robot.chain.armature + armature)  # added to the file's 0.1
    np.testing.assert_array_equal(model.dof_frictionloss, np.full(6, 0.3))  # a scalar for every joint
    # in qfrc: damping·q̇ and armature·q̈ (dry friction acts through the constraints, off here)
    q, qd, qdd = _states(22, 200, 6)
    extra = _mj_inverse(model, q, qd, qdd) - _mj_inverse(nominal, q, qd, qdd)
    assert np.abs(extra - (damping * qd + armature * qdd)).max() <= TAU_TOL
    assert np.abs(extra).max() > 1.0


def test_plant_is_cached_and_each_call_gets_a_copy():
    robot = read_robot(UR5E_SCENE, "ee")
    a = build_chain_model(robot, payload=2.0, timestep=0.001)
    a.opt.timestep = 5.0
    a.body_mass[1] = 100.0
    b = build_chain_model(robot, payload=2.0, timestep=0.001)
    assert b is not a and b.opt.timestep == 0.001 and b.body_mass[1] != 100.0


@pytest.mark.parametrize(("kwargs", "field"), [
    (dict(payload=-1.0, timestep=0.001), "payload"),
    (dict(payload=float("nan"), timestep=0.001), "payload"),
    (dict(payload=1.0, timestep=0.0), "timestep"),
    (dict(payload=1.0, timestep=0.001, integrator="rk5"), "integrator"),
    (dict(payload=1.0, timestep=0.001, damping=[0.1, 0.2]), "damping"),
    (dict(payload=1.0, timestep=0.001, armature=-0.1), "armature"),
    (dict(payload=1.0, timestep=0.001, frictionloss=[0.1] * 5 + [np.inf]), "frictionloss"),
])
def test_plant_refuses_bad_arguments(kwargs, field):
    robot = read_robot(UR5E_SCENE, "ee")
    with pytest.raises(InputError) as e:
        build_chain_model(robot, **kwargs)
    assert e.value.field == field


def test_plant_refuses_a_file_changed_since_it_was_read(tmp_path):
    for name in ("chain4.xml", "chain4_robot.xml"):
        shutil.copy(DATA / name, tmp_path / name)
    robot = read_robot(tmp_path / "chain4.xml", "tool")
    build_chain_model(robot, payload=1.0, timestep=0.001)
    included = tmp_path / "chain4_robot.xml"  # the change is in the included file
    included.write_text(included.read_text().replace('mass="0.4"', 'mass="0.5"'), encoding="utf-8")
    with pytest.raises(InputError) as e:
        build_chain_model(robot, payload=1.0, timestep=0.001)
    assert e.value.field == "robot.mjcf" and "no longer describes the robot read from it" in e.value.reason
    build_chain_model(read_robot(tmp_path / "chain4.xml", "tool"), payload=1.0, timestep=0.001)  # read again: fine


def test_plant_payload_body_name_does_not_clash(tmp_path):
    path = _arm(tmp_path, in_link2=f'<body name="{PAYLOAD_BODY}"><geom size="0.01"/></body>')
    model = build_chain_model(read_robot(path, "ee"), payload=2.0, timestep=0.001)
    assert model.body(f"{PAYLOAD_BODY}_1").mass[0] == 2.0


def test_a_links_mass_scale_scales_every_body_it_carries():
    """A plant's link mass scales (a box's mass_scale, replayed) scale the mass and inertia of each
    link's bodies in MuJoCo as the analytic chain's are scaled: mj_inverse agrees to round-off, on
    the Menagerie-style arm whose hand and locked fingers ride on its last link."""
    robot = read_robot(ASSETS / "arm6_scene.xml", Request(site="flange"))
    scales = np.array([1.1, 0.9, 1.2, 0.8, 1.3, 0.7])
    model = build_chain_model(robot, payload=1.0, timestep=0.001, mass_scale=scales)
    chain = robot.chain.replace(payload=1.0, mass=robot.chain.mass * scales,
                                inertia=robot.chain.inertia * scales[:, None, None])
    q, qd, qdd = _states(23, 100, 6)
    frictionless = chain.replace(frictionloss=np.zeros(6))  # dry friction acts through the constraints, off here
    err = np.abs(ch.inverse_dynamics(q, qd, qdd, frictionless) - _mj_inverse(model, q, qd, qdd)).max()
    assert err <= TAU_TOL
    nominal = build_chain_model(robot, payload=1.0, timestep=0.001)
    assert np.abs(_mj_inverse(nominal, q, qd, qdd) - _mj_inverse(model, q, qd, qdd)).max() > 0.1
    with pytest.raises(InputError, match="mass_scale: must be > 0"):
        build_chain_model(robot, payload=1.0, timestep=0.001, mass_scale=0.0)
