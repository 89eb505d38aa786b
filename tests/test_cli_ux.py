"""What a new user meets first (issue 25): the help, the version, the kernel's compilation said
aloud, --result with its run folder's scenario, the solved task points, the verdict's wording."""

from __future__ import annotations

import json
import math
import time
from types import SimpleNamespace

import numpy as np
import pytest

from workcycle.optimizer.scenario.loader import fingerprint, load
from workcycle.sim.analysis.regress import regress
from workcycle.sim.app.cli import build_parser, main
from workcycle.sim.app.help import COMMANDS
from workcycle.sim.jobs import commands as jobs
from workcycle.sim.jobs.warmup import ANNOUNCE_AFTER_CPU, warm_up
from workcycle.sim.outputs.text import task_lines, verdict_line
from workcycle.sim.outputs.validation_text import format_regression

# A feasible cycle of the paper's problem (tests/test_replay.py), and one of the paper's arm with a
# 1.5 kg part, which its run folder's scenario.toml describes.
X_FEASIBLE = "0.467,0.595,0.605,0.85,0.0,0.652"
CELL = "description = \"the paper's cell with a 1.5 kg part\"\n[robot]\npayload = 1.5\n"


def _help(capsys, *argv) -> str:
    with pytest.raises(SystemExit) as e:
        main([*argv, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_command_has_a_description_and_its_exit_statuses(capsys, command):
    out = _help(capsys, command)
    first = COMMANDS[command][0].split()[:4]
    assert " ".join(first) in " ".join(out.split())  # the description, wrapped
    assert "exit status:\n  0 " in out and "\n  2   bad input" in out and "130 interrupted" in out


def test_the_top_level_help_and_the_version(capsys):
    out = _help(capsys)
    assert "serial robot arm" in out and "3R work cycle" not in out and "exit status:" in out
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.startswith("workcycle 0.1.0 (numpy ")


def test_search_flags_give_their_defaults_and_units(capsys):
    out = " ".join(_help(capsys, "optimize").split())
    assert "search.particles, 500" in out and "search.iterations, 75" in out and "(default 20" in out
    assert "'paper': the paper's PSO exactly" in out
    assert "[rad/s]" in " ".join(_help(capsys, "validate").split())


def test_every_flag_has_help():
    for action in build_parser()._subparsers._group_actions[0].choices.values():
        for a in action._actions:
            assert a.help, f"{action.prog} {a.option_strings or a.dest}: no help"


def _fake_problem(seconds: float):
    """A problem whose evaluation burns `seconds` of CPU, as a compilation does."""
    arm = load().problem.arm

    def evaluate(x, refine="near-limit"):
        end = time.process_time() + seconds
        while time.process_time() < end:
            pass

    return SimpleNamespace(bounds=lambda: (np.zeros(6), np.ones(6)), n=3, arm=arm, evaluate=evaluate)


def test_a_compilation_is_said_aloud_and_a_cache_load_is_not():
    said: list[str] = []
    warm_up(_fake_problem(ANNOUNCE_AFTER_CPU + 0.8), said.append)
    assert said[0] == ("compiling the kernel, once, about 30 s on a free core (numba caches it; later runs "
                       "start at once)")
    assert said[1].startswith("compiled in ") and len(said) == 2
    said.clear()
    warm_up(_fake_problem(0.05), said.append)
    assert said == []


def _run_folder(tmp_path, x=X_FEASIBLE):
    """A run folder as `workcycle run my_cell.toml` leaves it: scenario.toml and result.json."""
    folder = tmp_path / "20260101T000000Z-my_cell-s1"
    folder.mkdir()
    (folder / "scenario.toml").write_text(CELL, encoding="utf-8")
    sc = jobs.load_scenario(folder / "scenario.toml")
    (folder / "result.json").write_text(json.dumps({"x": [float(v) for v in x.split(",")],
                                                    "fingerprint": fingerprint(sc)}), encoding="utf-8")
    return folder


def test_validate_result_takes_the_run_folders_scenario(cli, tmp_path):
    folder = _run_folder(tmp_path)
    code, out, err = cli("validate", "--result", folder / "result.json")
    assert code == 0, err
    assert err == f"workcycle: scenario: {folder / 'scenario.toml'} (the result's run folder)\n"
    assert "verdict: passed" in out and f"({folder / 'scenario.toml'})" in out
    # naming the paper's scenario instead: its fingerprint differs, and the message says so
    code, _, err = cli("validate", "paper", "--result", folder / "result.json")
    assert code == 2 and "was made for another scenario" in err and "--force" in err


def test_regress_result_checks_that_cycle(cli, tmp_path):
    folder = _run_folder(tmp_path)
    code, out, err = cli("regress", "--result", folder / "result.json", "--samples", "4", "--json")
    assert code == 0, err
    doc = json.loads(out)
    np.testing.assert_array_equal(doc["x"], [float(v) for v in X_FEASIBLE.split(",")])


def test_a_result_for_an_arm_of_other_size_names_the_count(cli, tmp_path):
    p = tmp_path / "result.json"
    p.write_text(json.dumps({"x": [3.14159, 1.0, 2.0, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}), encoding="utf-8")
    code, _, err = cli("validate", "--result", p)
    assert code == 2
    assert err == (f"workcycle: error: --result: x in '{p}' has 12 numbers, this scenario's x has 6: the file was "
                   "made for another scenario (name it, e.g. the run folder's scenario.toml)\n")


def test_regress_gives_no_relative_difference_where_the_reference_is_zero():
    """Joint 1's axis is vertical: its gravity torque is 0 on both sides, and no relative
    difference is claimed (it once printed 1.00e+00, which reads as a 100 % error)."""
    r = regress(load(), samples=8)
    g = r.random["gravity"]
    assert math.isnan(g.max_rel[0]) and np.all(np.isfinite(g.max_rel[1:]))
    text = format_regression(r)
    assert "1.00e+00" not in text and "(–: MuJoCo's value is within the absolute tolerance of 0" in text
    assert r.passed


def test_cartesian_points_show_their_solved_joints():
    sc = jobs.load_scenario("ur5e")
    task = jobs.task_points(sc)
    for k in ("start", "end"):
        row = task[k]
        np.testing.assert_array_equal(row["joints"], sc.problem.q_start if k == "start" else sc.problem.q_end)
        assert row["error"] < 1e-6 and row["moved"].shape == (6,)
    (a, b) = task_lines(task)
    assert a.startswith("task.start: point (0.05, 0.9, 0.07) m from near [-0.2000, -0.1500, 0.3000, -1.7000, "
                        "-1.5700, 0.0000] -> joints [")
    assert "largest change from near: joint" in a and b.startswith("task.end: point (0.2, -0.33, 0.86) m")
    assert task_lines(jobs.task_points(load())) == []  # the paper gives joints


def test_the_verdict_says_what_a_violated_constraint_breaks():
    line = verdict_line({"feasible": False, "violations": {"|M2| <= M_max": 0.01092, "t3 <= t_max": 0.5}})
    assert line == "verdict: infeasible: it breaks |M2| <= M_max by 0.01092 N·m, t3 <= t_max by 0.5 s"


def test_help_loads_no_compiler_simulator_or_viewer():
    """`workcycle --help` and the parser load neither numba, MuJoCo, Rerun nor matplotlib: they
    load with the commands that use them (issue 23's start-up budget)."""
    import subprocess
    import sys

    probe = ("import sys\nimport workcycle.sim.app.cli as cli\ncli.build_parser()\n"
             "print(sorted(m for m in ('numba', 'mujoco', 'rerun', 'matplotlib', 'tqdm') if m in sys.modules))\n")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert (r.returncode, r.stdout) == (0, "[]\n"), r.stderr


@pytest.mark.parametrize("chain", ["cause", "context", "none"])
def test_an_import_an_interrupt_cut_short_is_an_interrupt(capsys, monkeypatch, chain):
    """A compiled module whose initialisation an interrupt cuts short raises
    ``ImportError: initialization failed`` from the KeyboardInterrupt (seen with MuJoCo)."""
    def scenarios(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as interrupt:
            if chain == "cause":
                raise ImportError("initialization failed") from interrupt
            if chain == "context":
                raise ImportError("initialization failed")  # noqa: B904
        raise ImportError("initialization failed")

    monkeypatch.setattr("workcycle.sim.app.cli.cmd_scenarios", scenarios)
    code = main(["scenarios"])
    err = capsys.readouterr().err
    if chain == "none":  # an import that simply fails is a bug, with its traceback
        assert code == 70 and "Traceback" in err
    else:
        assert (code, err) == (130, "workcycle: interrupted\n")
