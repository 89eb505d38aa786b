"""`workcycle run` end to end: the run folder, its atomicity, exit codes and bad input."""

import json
import signal
import time

import numpy as np
import pytest
from conftest import run_cli, start_cli

from workcycle.optimizer.config.paper import PAPER_F
from workcycle.optimizer.scenario.loader import load, loads
from workcycle.sim.jobs import pipeline

_TARGET_F = 4515.0  # issue 5: the chosen cycle has f <= 4515 (the paper published 4765.15)
# Longest wait for a run to reach its search (imports, scenario, staging folder) [s].
_START_TIMEOUT = 120


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    code, stdout, stderr = run_cli("run", "--out", out)
    return code, stdout, stderr, out


@pytest.mark.slow
def test_default_run_exits_0_and_writes_a_complete_folder(default_run):
    code, stdout, stderr, out = default_run
    assert code == 0, stderr
    (folder,) = list(out.iterdir())
    assert folder.name.endswith("-paper-s1")
    assert sorted(p.name for p in folder.iterdir()) == ["recording.rrd", "result.json", "scenario.toml"]
    doc = json.loads((folder / "result.json").read_text())
    assert doc["passed"] and doc["validation"]["passed"]
    assert doc["f"] <= _TARGET_F
    assert doc["seed"] == 1
    for key in ("x", "cycle_time", "candidates", "timings_s", "versions", "history", "paper"):
        assert key in doc
    assert set(doc["versions"]) >= {"python", "numpy", "mujoco", "rerun-sdk"}
    assert doc["paper"]["f"] == PAPER_F and not doc["paper"]["validation"]["passed"]
    assert any(c["passed"] for c in doc["candidates"])
    # the resolved scenario reloads to the same problem
    again = loads((folder / "scenario.toml").read_text())
    assert pipeline.is_paper_problem(again.problem)
    assert f"run folder: {folder}" in stdout and "verdict: passed" in stdout
    assert f"paper (published): f = {PAPER_F:.2f}" in stdout


@pytest.mark.parametrize("where, error", [("recording", KeyboardInterrupt), ("result", OSError)])
def test_a_failure_while_writing_leaves_no_folder(tmp_path, monkeypatch, where, error):
    sc = load()

    def boom(*a, **k):
        raise error("disk full") if error is OSError else error

    monkeypatch.setattr(pipeline, "write_recording" if where == "recording" else "versions", boom)
    monkeypatch.setattr(pipeline, "TOP_K", 1)
    with pytest.raises(error) as e:  # the failure itself, not another raised on the way out
        pipeline.run(sc, 5, tmp_path)
    assert type(e.value) is error
    assert list(tmp_path.iterdir()) == []


def _signal_once_staged(out, sig) -> tuple[int, str]:
    """Start `workcycle run --out out`, send sig once its staging folder exists (the run is
    then past start-up, in its search), and return (exit status, stderr)."""
    p = start_cli("run", "--out", out)
    deadline = time.monotonic() + _START_TIMEOUT
    while not any(out.iterdir()):
        assert p.poll() is None and time.monotonic() < deadline, "the run never reached its search"
        time.sleep(0.01)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    return p.returncode, err


@pytest.mark.slow
def test_interrupt_leaves_no_folder(tmp_path):
    code, err = _signal_once_staged(tmp_path, signal.SIGINT)
    assert (code, err) == (130, "workcycle: interrupted\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_sigterm_leaves_no_folder(tmp_path):
    code, err = _signal_once_staged(tmp_path, signal.SIGTERM)
    assert (code, err) == (128 + signal.SIGTERM, "workcycle: terminated\n")
    assert list(tmp_path.iterdir()) == []


def test_no_passing_candidate_exits_1_with_reasons(tmp_path):
    f = tmp_path / "strict.toml"
    f.write_text('name = "strict"\n[search]\nmax_evaluations = 2000\n[validation]\nmax_tracking_error = 0.0\n')
    out = tmp_path / "runs"
    code, stdout, _ = run_cli("run", f, "--out", out, "--json")
    assert code == 1
    doc = json.loads(stdout)
    assert not doc["passed"] and doc["reasons"]
    assert all("tracking" in reason for reason in doc["reasons"])
    (folder,) = list(out.iterdir())  # a failing verdict is still a complete run
    assert (folder / "recording.rrd").is_file()


@pytest.mark.parametrize("text,message", [
    ("[robot]\npayload = -1", "robot.payload: must be >= 0, got -1"),
    ("[limits]\ntorque = [10, nan, 30]", "limits.torque[1]: must be finite, got nan"),
    ("[task]\nend = { point = [5, 0, 0], reach = 1, elbow = 1 }",
     "task.end: (5, 0, 0) m is out of reach: its distance 5.016 m from joint 2 is outside [0, 2] m"),
])
def test_bad_scenario_exit_2_and_no_folder(tmp_path, text, message):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "runs"
    assert run_cli("run", f, "--out", out) == (2, "", f"workcycle: error: {message}\n")
    assert not out.exists()


def test_missing_scenario_file_exit_2(tmp_path):
    code, stdout, stderr = run_cli("run", tmp_path / "nope.toml", "--out", tmp_path / "runs")
    assert (code, stdout) == (2, "")
    assert stderr == f"workcycle: error: scenario: no such file {str(tmp_path / 'nope.toml')!r}\n"
    assert not (tmp_path / "runs").exists()


def test_candidates_are_distinct_and_sorted():
    sc = load()
    from workcycle.optimizer.search.optimize import optimize

    res = optimize(sc.problem, np.random.default_rng(0), "default", max_evaluations=6000)
    xs = pipeline.candidates_from_history(sc.problem, res.history)
    assert 1 <= len(xs) <= pipeline.TOP_K
    fs = sc.problem.evaluate(np.array(xs)).f
    assert np.all(np.diff(fs) >= 0) and np.all(sc.problem.evaluate(np.array(xs)).feasible)
    lo, hi = sc.problem.bounds()
    for i in range(len(xs)):
        for j in range(i):
            assert np.max(np.abs(xs[i] - xs[j]) / (hi - lo)) > pipeline.DISTINCT


def test_no_feasible_cycle_exits_1_with_a_complete_folder(tmp_path):
    """Joint 2 cannot hold the arm with 20 N·m: the search finds nothing feasible."""
    f = tmp_path / "weak.toml"
    f.write_text('name = "weak"\n[limits]\ntorque = [10.0, 20.0, 30.0]\n[search]\nmax_evaluations = 500\n')
    out = tmp_path / "runs"
    code, stdout, stderr = run_cli("run", f, "--out", out, "--json")
    assert code == 1, stderr
    doc = json.loads(stdout)
    assert doc["reasons"][0] == "the search found no feasible cycle"
    assert not doc["passed"] and not doc["candidates"][0]["feasible"]
    (folder,) = list(out.iterdir())
    assert sorted(p.name for p in folder.iterdir()) == ["recording.rrd", "result.json", "scenario.toml"]
