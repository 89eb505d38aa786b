"""A feasible task or a clear error before the search (sim/validate/task.py), and contacts named
by the replay's contact check, never shown as ok (sim/validate/checks.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import load, loads
from workcycle.sim.analysis.regress import default_x
from workcycle.sim.app.cli import main
from workcycle.sim.plant.robot import READER
from workcycle.sim.validate.checks import Check, validate
from workcycle.sim.validate.task import check_task

DATA = Path(__file__).resolve().parent / "data"


def _text(mjcf: str, start, end, extra: str = "") -> str:
    return (f'[robot]\nmjcf = "{mjcf}"\nsite = "tool"\npayload = 0.5\n[task]\nstart = {{ joints = {start} }}\n'
            f"end = {{ joints = {end} }}\n[limits]\nvelocity = 1.0\n[objective]\nweights = 1.0\n"
            f"[validation]\nkp = 400\nkd = 40\n{extra}")


def _scenario(mjcf: str, start, end, extra: str = ""):
    return loads(_text(mjcf, start, end, extra), source=DATA / "s.toml", reader=READER)


@pytest.mark.parametrize("name", ["paper", "ur5e"])
def test_the_shipped_tasks_are_feasible(name):
    check_task(load(name, reader=READER))


def test_a_joint_outside_its_range_names_the_field_and_the_range():
    sc = _scenario("chain4.xml", [0.0, 0.5, 0.5, 0.0], [0.0, 2.5, 0.5, 0.0])
    with pytest.raises(InputError) as e:
        check_task(sc)
    assert str(e.value) == "task.end.joints: joint 2 ('shoulder') is at 2.5 rad, outside its range [-2, 2] rad"


def test_bodies_touching_at_a_name_the_pair_and_where():
    """The base touches the shoulder (as on a real arm whose base link reaches its shoulder)."""
    sc = _scenario("touching_base.xml", [0.0, 0.2], [1.0, -0.4])
    with pytest.raises(InputError) as e:
        check_task(sc)
    assert str(e.value) == ("task.start: bodies 'base' and 'shoulder' touch at A (depth 0.02 m), q = (0, 0.2) "
                            "rad: move the point, or check the model's collision geoms")


def test_a_contact_between_a_and_b_is_found_on_the_segment():
    """Elbow from -2 to 2.5 rad: clear at both ends, through the floor on the way."""
    sc = _scenario("chain4.xml", [0.0, 0.0, -2.0, 0.0], [0.0, 0.0, 2.5, 0.0])
    with pytest.raises(InputError) as e:
        check_task(sc)
    assert e.value.field == "task"
    assert e.value.reason.startswith("bodies 'world' and ")
    assert "% of the joint-space segment from A to B" in e.value.reason


def test_the_cli_refuses_an_infeasible_task_before_the_search(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(_text(str(DATA / "touching_base.xml"), [0.0, 0.2], [1.0, -0.4]),
                                     encoding="utf-8")
    out = tmp_path / "runs"
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("workcycle: error: task.start: bodies 'base' and 'shoulder' touch at A")
    assert err.count("\n") == 1
    assert not out.exists() or not any(out.iterdir())
    assert main(["optimize", str(tmp_path / "s.toml")]) == 2


@pytest.mark.parametrize("fail", [False, True])
def test_a_contact_in_the_replay_is_named_never_ok(fail):
    sc = _scenario("touching_base.xml", [0.0, 0.2], [1.0, -0.4],
                   "fail_on_contact = true\n" if fail else "")
    report = validate(sc, default_x(sc), keep_replay=False)
    c = report.check(Check.CONTACT)
    assert c.detail.startswith("the arm touches: base-shoulder from t = 0.000 s")
    assert c.status == ("FAIL" if fail else "warn")
    assert c.to_dict()["warning"] is (not fail)
    assert report.passed is (not fail)
