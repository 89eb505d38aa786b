"""Scenarios of arms of any number of joints: the UR5e's (assets/ur5e.toml), its vectors fitted
to 6 joints, task points solved from near, and bad input naming the field."""

import numpy as np
import pytest

from workcycle.optimizer.arm import backend as arms
from workcycle.optimizer.arm.chain import Chain
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import ASSETS, fingerprint, load, loads, to_toml
from workcycle.sim.plant.robot import READER

UR5E = ASSETS / "ur5e.toml"
#: How close a solved task point puts the site [m]: the IK's residual tolerance is 1e-10 m.
_POINT_TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def ur5e():
    return load(UR5E, reader=READER)


def _ur5e_text(**sections) -> str:
    """The UR5e scenario with some sections' lines replaced (section -> TOML lines)."""
    text = UR5E.read_text(encoding="utf-8")
    for section, lines in sections.items():
        head = f"[{section}]\n"
        if head not in text:
            text += "\n" + head
        start = text.index(head) + len(head)
        end = text.find("\n[", start)
        text = text[:start] + lines + "\n" + (text[end:] if end >= 0 else "")
    return text


def _load(text: str):
    return loads(text, source=UR5E, reader=READER)


def test_the_ur5e_scenario_is_a_six_joint_chain(ur5e):
    pr = ur5e.problem
    assert isinstance(pr.arm, Chain) and pr.n == 6 and pr.dim == 12
    assert pr.arm.payload == 3.0
    assert pr.torque_limit.tolist() == [150.0] * 3 + [28.0] * 3
    assert np.allclose(pr.v_max, np.pi, rtol=0, atol=0)
    assert pr.x_names == ("v1", "v2", "v3", "v4", "v5", "v6", "t1", "t2", "t3", "t4", "t5", "t6")
    assert len(pr.constraint_names) == 36 and "|M6| <= M_max" in pr.constraint_names
    assert np.all(np.abs(pr.path) > 0.05), "every joint moves"
    assert ur5e.site == "ee" and ur5e.mjcf == (ASSETS / "ur5e.xml").resolve()


def test_task_points_are_solved_at_the_site(ur5e):
    pr = ur5e.problem
    assert np.max(np.abs(arms.end_effector(pr.q_start, pr.arm) - [0.05, 0.9, 0.07])) < _POINT_TOLERANCE
    assert np.max(np.abs(arms.end_effector(pr.q_end, pr.arm) - [0.2, -0.33, 0.86])) < _POINT_TOLERANCE


def test_the_resolved_table_reloads_to_the_same_problem(ur5e, tmp_path):
    """The resolved copy names the MJCF and carries the solved joints: the same fingerprint."""
    table = dict(ur5e.resolved)
    again = loads(to_toml(table), source=UR5E, reader=READER)
    assert again.resolved == ur5e.resolved and fingerprint(again) == fingerprint(ur5e)
    assert np.array_equal(again.problem.q_start, ur5e.problem.q_start)


def test_the_fingerprint_covers_the_chain_numbers(ur5e, tmp_path):
    """A chain read from a file whose inertia differs has another fingerprint."""
    xml = (ASSETS / "ur5e.xml").read_text(encoding="utf-8").replace('mass="2.275"', 'mass="2.3"')
    assert xml != (ASSETS / "ur5e.xml").read_text(encoding="utf-8")
    (tmp_path / "ur5e.xml").write_text(xml, encoding="utf-8")
    sc = loads(UR5E.read_text(encoding="utf-8"), source=tmp_path / "s.toml", reader=READER)
    assert sc.resolved["robot"] == {**ur5e.resolved["robot"], "mjcf": str((tmp_path / "ur5e.xml").resolve())}
    assert fingerprint(sc) != fingerprint(ur5e)


def test_an_evaluation_of_six_joints_matches_the_analytic_torque(ur5e):
    """The swarm's P of one cycle against Simpson's rule of the chain's own inverse dynamics."""
    pr = ur5e.problem
    x = np.concatenate([np.full(6, 2.0), np.zeros(6)])
    ev = pr.evaluate(x, refine="all")
    t_k = float(ev.cycle_time[0])
    n_int = 2 * int(np.ceil(t_k / (2 * pr.dt)))
    t = np.linspace(0.0, t_k, n_int + 1)
    tau = arms.inverse_dynamics(*pr.trajectory(x, t), pr.arm)
    w = np.ones(n_int + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    p = (w[:, None] * tau**2).sum(axis=0) * (t_k / n_int) / 3.0
    assert np.allclose(ev.P[0], p, rtol=1e-12, atol=0)
    assert np.all(ev.peak_torque[0] >= np.abs(tau).max(axis=0) - 1e-12)


@pytest.mark.parametrize("sections, field, reason", [
    ({"limits": "velocity = [1.0, 1.0, 1.0]\ncycle_time = 1.072"}, "limits.velocity",
     "expected a scalar or 6 values, one per joint of the arm, got 3"),
    ({"objective": "weights = [1.0, 2.0]"}, "objective.weights",
     "expected a scalar or 6 values, one per joint of the arm, got 2"),
    ({"task": "end = { joints = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0] }"}, "task.start",
     "its default is for the paper's 3 joints; give joints = [6 angles] or point = [x, y, z] with near = [6 angles]"),
    ({"task": "start = { joints = [0.0, -1.5, 1.5] }\nend = { joints = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0] }"},
     "task.start.joints", "expected 6 angles, one per joint of the arm, got 3"),
    ({"task": "start = { point = [0.4, 0.1, 0.3], reach = 1, elbow = 1 }\n"
              "end = { joints = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0] }"}, "task.start",
     "reach and elbow choose a branch of the paper's 3R arm; for this arm give near = [6 angles], a "
     "configuration near the one wanted"),
    ({"task": "start = { point = [0.4, 0.1, 0.3], near = [0.0, -1.5, 1.5] }\n"
              "end = { joints = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0] }"}, "task.start.near",
     "expected 6 angles, one per joint of the arm, or a keyframe's name, got 3 angles"),
    ({"task": 'start = { point = [0.4, 0.1, 0.3], near = "ready" }\n'
              "end = { joints = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0] }"}, "task.start.near",
     "the model has no keyframe 'ready' (its keyframes: 'home')"),
    ({"task": 'start = { point = [0.4, 0.1, 0.3], near = "" }\n'
              "end = { joints = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0] }"}, "task.start.near",
     "a keyframe's name must be 1 to 64 printable characters, got ''"),
    ({"motion": 'model = ["scurve", "quintic"]'}, "motion.model",
     "expected one model or 6, one per joint of the arm, got 2"),
    ({"robot": 'mjcf = "ur5e.xml"\nsite = "tool"'}, "robot.site", "robot.mjcf has no site or body 'tool'"),
])
def test_vectors_that_do_not_fit_the_arm_name_the_field(sections, field, reason):
    with pytest.raises(InputError) as e:
        _load(_ur5e_text(**sections))
    assert (e.value.field, e.value.reason) == (field, reason)


def test_an_unreachable_point_states_the_residual():
    text = _ur5e_text(task="start = { point = [2.0, 0.0, 0.5], near = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0] }\n"
                           "end = { joints = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0] }")
    with pytest.raises(InputError) as e:
        _load(text)
    assert e.value.field == "task.start"
    assert "out of reach" in e.value.reason and "residual" in e.value.reason


def test_the_cli_refuses_a_mismatched_vector_with_exit_2(cli, tmp_path):
    (tmp_path / "s.toml").write_text(_ur5e_text(limits="velocity = [1.0, 1.0]"), encoding="utf-8")
    (tmp_path / "ur5e.xml").write_bytes((ASSETS / "ur5e.xml").read_bytes())
    code, out, err = cli("evaluate", tmp_path / "s.toml", "--x", ",".join(["1"] * 12))
    assert (code, out) == (2, "")
    assert err == ("workcycle: error: limits.velocity: expected a scalar or 6 values, one per joint of the arm, "
                   "got 2\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml", "ur5e.xml"]


def test_the_paper_arm_solves_a_point_from_near_as_its_closed_form(paper_scenario):
    """near on the 3R arm: MuJoCo's Jacobians land on the closed form's branch."""
    from workcycle.optimizer.arm.kinematics import inverse_kinematics

    arm = paper_scenario.problem.arm
    want = inverse_kinematics([0.8, 0.5, 1.2], 1, -1, arm)
    sc = loads(f"[task]\nstart = {{ point = [0.8, 0.5, 1.2], near = {(want + 0.2).tolist()} }}\n", reader=READER)
    assert np.max(np.abs(sc.problem.q_start - want)) < 1e-9


def test_regress_on_the_ur5e_agrees_with_mujoco(ur5e):
    """The general model against mj_inverse and mj_fullM on the planned trajectory and on random
    states: within 1e-9 N·m (or 1e-12 relative) and 1e-12 kg·m²."""
    from workcycle.sim.analysis.regress import default_x, regress

    r = regress(ur5e, default_x(ur5e), samples=300, seed=5, relative_tolerance=0.0)
    assert r.passed
    for part in (r.trajectory, r.random):
        assert part["torque"].samples > 100 and part["torque"].max_abs.shape == (6,)
        assert np.all(part["torque"].max_abs <= 1e-9) and np.all(part["mass_matrix"].max_abs <= 1e-12)


def test_the_site_position_has_mujocos_jacobian(ur5e):
    """Central differences of the analytic site position against mj_jacSite, at random poses."""
    import mujoco

    from workcycle.sim.plant.model import Plant

    pr = ur5e.problem
    model = Plant(pr.arm, mjcf=ur5e.mjcf, site=ur5e.site).build(pr.torque_limit, 0.001)
    data = mujoco.MjData(model)
    jac = np.empty((3, model.nv))
    h = 1e-6  # [rad]: central differences are then exact to ~1e-10 m/rad
    for q in np.random.default_rng(2).uniform(-np.pi, np.pi, (5, 6)):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jac, None, model.site(ur5e.site).id)
        steps = np.eye(6) * h
        fd = (arms.end_effector(q + steps, pr.arm) - arms.end_effector(q - steps, pr.arm)).T / (2 * h)
        assert np.max(np.abs(fd - jac)) < 1e-8
        assert np.max(np.abs(arms.end_effector(q, pr.arm) - data.site(ur5e.site).xpos)) < 1e-12


@pytest.mark.slow
def test_workcycle_run_ur5e_passes_within_its_torque_limits(cli, tmp_path):
    """The 6-joint scenario end to end: every joint moves, the plan's torques stay within the
    limits on the replayed plant (armature included), and the replay passes."""
    import json

    code, out, err = cli("run", "ur5e", "--out", tmp_path)
    assert code == 0, err
    assert out.rstrip().endswith("verdict: passed")
    (folder,) = tmp_path.iterdir()
    doc = json.loads((folder / "result.json").read_text(encoding="utf-8"))
    assert len(doc["x"]) == 12
    val = doc["validation"]
    peaks, limits = np.array(val["peak_required_torque"]), np.array(val["torque_limit"])
    assert np.all(peaks <= limits) and peaks[1] > 0.8 * limits[1], peaks  # the shoulder lift works hardest
    assert np.all(np.abs(np.array(doc["task"]["end"]["joints"]) - doc["task"]["start"]["joints"]) > 0.1)


def test_near_may_name_the_files_home_keyframe(ur5e):
    """near = "home": the solve starts from the file's home keyframe, as near = its angles."""
    import mujoco
    model = mujoco.MjModel.from_xml_path(str(ASSETS / "ur5e.xml"))
    home = model.key("home").qpos.tolist()
    end = "end = { joints = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0] }"
    by_name = _load(_ur5e_text(task=f'start = {{ point = [0.3, 0.3, 0.5], near = "home" }}\n{end}'))
    by_angles = _load(_ur5e_text(task=f"start = {{ point = [0.3, 0.3, 0.5], near = {home} }}\n{end}"))
    np.testing.assert_array_equal(by_name.problem.q_start, by_angles.problem.q_start)
    assert not np.array_equal(by_name.problem.q_start, home)
