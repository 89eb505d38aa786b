"""Scenario files: the paper's default, Cartesian points, and every kind of bad input."""


import numpy as np
import pytest

from workcycle.optimizer.arm.params import PAPER_ARM
from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.loader import (
    DEFAULT_SCENARIO,
    ScenarioError,
    load,
    loads,
    to_toml,
)

_TAB1 = 1e-3  # rad, Tab. 1 prints 3 decimals


def test_default_is_the_paper():
    sc = load()
    assert sc.source == DEFAULT_SCENARIO
    pr = sc.problem
    assert pr.arm == PAPER_ARM
    np.testing.assert_array_equal(pr.q_start, [-0.266, -0.607, -1.928])
    np.testing.assert_array_equal(pr.q_end, [1.004, 0.507, 1.676])
    np.testing.assert_array_equal(pr.torque_limit, [10, 50, 30])
    np.testing.assert_array_equal(pr.v_max, 1.15)
    np.testing.assert_array_equal(pr.weights, [0.1, 0.6, 0.3])
    assert (pr.cycle_cap, pr.dt) == (10.0, 0.005)
    s = sc.search
    assert (s.chi, s.inertia, s.c1, s.c2, s.alpha, s.particles, s.iterations) == (0.8, 0.6, 2.1, 2.0, 100.0, 500, 75)
    assert (s.step_velocity, s.step_time) == (0.1, 0.5)


def test_empty_file_gives_the_paper_defaults():
    a, b = loads(""), load()
    assert a.problem.arm == b.problem.arm
    np.testing.assert_array_equal(a.problem.q_start, b.problem.q_start)


def test_cartesian_points_with_branches():
    sc = loads("""
[task]
start = { point = [-1.1, 0.3, 0.4], reach = -1, elbow = -1 }
end = { point = [0.7, 1.1, 0.7], reach = 1, elbow = 1 }
""")
    np.testing.assert_allclose(sc.problem.q_start, [-0.266, -0.607, -1.928], atol=_TAB1)
    np.testing.assert_allclose(sc.problem.q_end, [1.004, 0.507, 1.676], atol=_TAB1)


def test_resolved_copy_reloads_to_the_same_scenario():
    sc = loads('name = "x"\n[robot]\npayload = 3.0\n[limits]\ntorque = 40.0\n')
    again = loads(to_toml(sc.resolved))
    assert again.problem.arm == sc.problem.arm
    np.testing.assert_array_equal(again.problem.torque_limit, [40, 40, 40])
    assert again.resolved == sc.resolved


BAD = [
    ("seed = 1.5", "seed: expected an integer, got 1.5"),
    ("seed = -1", "seed: must be >= 0, got -1"),
    ("colour = 1", "colour: unknown key"),
    ("[robot]\nmass = 1", "robot.mass: unknown key"),
    ("[robot]\npayload = \"heavy\"", "robot.payload: expected a number, got str 'heavy'"),
    ("[robot]\npayload = -2.0", "robot.payload: must be >= 0, got -2.0"),
    ("[robot]\npayload = nan", "robot.payload: must be finite, got nan"),
    ("[robot]\nlengths = [1, 2]", "robot.lengths: expected a list of 3 numbers, got [1, 2]"),
    ("[robot]\nlengths = [1, 0, 1]", "robot.lengths[1]: must be > 0, got 0"),
    ("[robot]\ncom = [0.2, 1.5, 0.5]", "robot.com: offset of link 2 must lie on the link, in [0, 1.0]"),
    ("[robot]\ninertia = [[1, 1, 1]]", "robot.inertia: expected 3 rows of 3 numbers, got [[1, 1, 1]]"),
    ("[limits]\ntorque = [10, inf, 30]", "limits.torque[1]: must be finite, got inf"),
    ("[limits]\ntorque = true", "limits.torque: expected a number, got bool True"),
    ("[limits]\ntorque_reserve = 1.0", "limits.torque_reserve: must be < 1, got 1.0"),
    ("[limits]\ncycle_time = 1.0", "limits.cycle_time: joint 1 needs at least 1.304 s at its velocity limit, "
                                   "more than the cap of 1 s"),
    ("[motion]\nt_accel = 0", "motion.t_accel: must be > 0, got 0"),
    ("[objective]\nweights = [0, 0, 0]", "objective.weights: at least one weight must be positive"),
    ("[search]\nalgorithm = \"cma\"", "search.algorithm: must be one of default, paper, got 'cma'"),
    ("[search]\nparticles = 1", "search.particles: must be >= 2, got 1"),
    ("search = 3", "search: expected a table [search], got 3"),
    ("[validation]\nfail_on_contact = 1", "validation.fail_on_contact: expected true or false, got 1"),
    ("[task]\nstart = { joints = [0, 0] }", "task.start.joints: expected 3 angles, one per joint of the arm, got 2"),
    ("[task]\nstart = { point = [0.5, 0, 0.4], reach = 0, elbow = 1 }", "task.start.reach: must be 1 or -1, got 0"),
    ("[task]\nend = { point = [3, 0, 0.4], reach = 1, elbow = 1 }",
     "task.end: (3, 0, 0.4) m is out of reach: its distance 3 m from joint 2 is outside [0, 2] m"),
    ("[task]\nend = { joint = [1, 2, 3] }", "task.end.joint: unknown key"),
    ("[robot]\nmjcf = \"missing.xml\"", None),
    ("[robot\n", None),
]


@pytest.mark.parametrize("text,message", BAD)
def test_bad_input_names_the_field(text, message):
    with pytest.raises(ScenarioError) as e:
        loads(text)
    if message is not None:
        assert str(e.value) == message
    assert "\n" not in str(e.value)


def test_missing_mjcf_and_bad_toml_messages(tmp_path):
    with pytest.raises(ScenarioError, match=r"^robot\.mjcf: no such file '.*missing\.xml'$"):
        loads('[robot]\nmjcf = "missing.xml"', source=tmp_path / "s.toml")
    with pytest.raises(ScenarioError, match=r"^s\.toml: not valid TOML: "):
        loads("[robot\n", source=tmp_path / "s.toml")


def test_missing_file():
    with pytest.raises(ScenarioError, match=r"^scenario: no such file 'nope\.toml'$"):
        load("nope.toml")


X_PAPER = ",".join(map(str, PAPER_X))


@pytest.mark.parametrize("text,message", [b for b in BAD if b[1] is not None][:6])
def test_cli_bad_scenario_exit_2_one_line(cli, tmp_path, monkeypatch, text, message):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    monkeypatch.chdir(tmp_path)
    assert cli("evaluate", f, "--x", X_PAPER) == (2, "", f"workcycle: error: {message}\n")
    assert list(tmp_path.iterdir()) == [f]  # nothing written


@pytest.mark.parametrize("args,message", [
    (["evaluate", "--x", "1,2,3"], "--x: expected 6 comma-separated numbers v1,v2,v3,t1,t2,t3, got 3"),
    (["evaluate", "--x", "1,2,3,4,5,x"], "--x: not a number in '1,2,3,4,5,x'"),
    (["evaluate", "--x", "1,2,3,4,5,nan"], "--x: values must be finite, got '1,2,3,4,5,nan'"),
    (["evaluate", "missing.toml", "--x", X_PAPER], "scenario: no such file 'missing.toml'"),
    (["evaluate"], "the following arguments are required: --x"),
])
def test_cli_bad_arguments_exit_2(cli, tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    assert cli(*args) == (2, "", f"workcycle: error: {message}\n")


def test_paper_file_is_the_schema_defaults():
    """assets/paper.toml names the scenario; every value it resolves to is the schema's default."""
    from workcycle.optimizer.config.schema import FIELDS, defaults

    sc, empty = load(), loads("")
    assert (sc.name, sc.seed) == ("paper", 1) and sc.description
    assert empty.name == "scenario"  # a text without a name is not labelled "paper"
    assert {k: v for k, v in sc.resolved.items() if k not in ("description", "name")} == \
           {k: v for k, v in empty.resolved.items() if k not in ("description", "name")}
    for section in FIELDS:
        if section in ("", "task", "cycle"):  # the points; a single move's table has no cycle section
            continue
        # (robot.base at its default, the origin, is left out of the resolved table)
        want = {k: v for k, v in defaults(section).items() if k not in ("mjcf", "site", "base", "offset", "lock")}
        want = {k: ([v] * 3 if FIELDS[section][k].kind == "joints" and not isinstance(v, list) else v)
                for k, v in want.items()}
        if section == "motion":
            want["model"] = [want["model"]] * 3
            # (the spline's own fields are left out of every other model's table, as robot.base)
            want = {k: v for k, v in want.items() if k not in ("knots", "margin")}
        assert sc.resolved[section] == want, section


def test_settings_and_arm_defaults_come_from_the_schema():
    import dataclasses

    from workcycle.optimizer.config.schema import FIELDS, default
    from workcycle.optimizer.config.settings import SearchSettings, ValidationSettings
    from workcycle.optimizer.search.paper_swarm import PaperSettings
    from workcycle.optimizer.search.restart_search import DefaultSettings

    assert [f.name for f in dataclasses.fields(SearchSettings)] == list(FIELDS["search"])
    assert [f.name for f in dataclasses.fields(ValidationSettings)] == list(FIELDS["validation"])
    p, d = PaperSettings(), DefaultSettings()
    for key in ("particles", "iterations", "chi", "inertia", "c1", "c2", "topology", "alpha"):
        assert getattr(p, key) == default("search", key), key
    for key in ("max_evaluations", "chi", "inertia", "c1", "c2"):
        assert getattr(d, key) == default("search", key), key
    arm = {k: v for k, v in dataclasses.asdict(PAPER_ARM).items()}
    assert arm["lengths"] == tuple(default("robot", "lengths"))
    assert [list(r) for r in arm["inertia"]] == default("robot", "inertia")
    assert (arm["payload"], arm["gravity"]) == (default("robot", "payload"), default("robot", "gravity"))


@pytest.mark.parametrize("text,field,reason", [
    ("[robot]\ncom = [0.2, 1.5, 0.5]", "robot.com", "offset of link 2 must lie on the link, in [0, 1.0]"),
    ("[task]\nend = { point = [3, 0, 0.4], reach = 1, elbow = 1 }", "task.end",
     "(3, 0, 0.4) m is out of reach: its distance 3 m from joint 2 is outside [0, 2] m"),
    ("[limits]\ntorque_reserve = 1.0", "limits.torque_reserve", "must be < 1, got 1.0"),
    ("colour = 1", "colour", "unknown key"),
])
def test_scenario_errors_are_input_errors_with_their_field(text, field, reason):
    from workcycle.optimizer.base.errors import InputError

    with pytest.raises(ScenarioError) as e:
        loads(text)
    assert isinstance(e.value, InputError)
    assert (e.value.field, e.value.reason, str(e.value)) == (field, reason, f"{field}: {reason}")


def test_an_unusable_mjcf_is_a_scenario_error_and_a_loader_bug_is_not(tmp_path):
    from workcycle.optimizer.base.errors import InputError

    (tmp_path / "arm.xml").write_text("<mujoco/>")
    text = '[robot]\nmjcf = "arm.xml"\n'

    class Unusable:
        def read(self, path, site, **options):
            raise InputError("motor m2", "must be a <motor> with gear 1 (torque equals control)")

    with pytest.raises(ScenarioError) as e:
        loads(text, source=tmp_path / "s.toml", reader=Unusable())
    assert e.value.field == "robot.mjcf"
    assert str(e.value) == "robot.mjcf: motor m2: must be a <motor> with gear 1 (torque equals control)"

    class Buggy:
        def read(self, path, site, **options):
            raise ValueError("an unexpected failure")

    with pytest.raises(ValueError, match="^an unexpected failure$") as e:
        loads(text, source=tmp_path / "s.toml", reader=Buggy())
    assert not isinstance(e.value, InputError)


def test_a_scenario_without_a_name_is_called_by_its_file(tmp_path):
    """Issue 25: a file that gives no name is not labelled "paper"; it takes its file's name."""
    p = tmp_path / "my_cell.toml"
    p.write_text("seed = 2\n", encoding="utf-8")
    sc = load(p)
    assert sc.name == "my_cell" and sc.resolved["name"] == "my_cell"
    named = tmp_path / "other.toml"
    named.write_text('name = "line 4"\n', encoding="utf-8")
    assert load(named).name == "line 4"


def test_shipped_scenarios_are_named_as_run_takes_them():
    """`workcycle run NAME` takes the file's name, and the run is labelled with the same one."""
    from workcycle.optimizer.scenario.loader import shipped_scenarios
    from workcycle.sim.jobs.commands import load_scenario

    for name in shipped_scenarios():
        assert load_scenario(name).name == name
