"""`workcycle run` end to end: the run folder, its atomicity, exit codes and bad input."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from workcycle.optimizer.scenario import load, loads
from workcycle.sim import pipeline

_TARGET_F = 4515.0  # issue 5: the chosen cycle has f <= 4515 (the paper published 4765.15)


def _cli(*args, cwd=None):
    env = dict(os.environ, MUJOCO_GL="egl")
    return subprocess.run([sys.executable, "-m", "workcycle.sim.cli", *args], capture_output=True, text=True,
                          cwd=cwd, env=env)


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    r = _cli("run", "--out", str(out))
    return r, out


def test_default_run_exits_0_and_writes_a_complete_folder(default_run):
    r, out = default_run
    assert r.returncode == 0, r.stderr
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
    assert doc["paper"]["f"] == 4765.15 and not doc["paper"]["validation"]["passed"]
    assert any(c["passed"] for c in doc["candidates"])
    # the resolved scenario reloads to the same problem
    again = loads((folder / "scenario.toml").read_text())
    assert pipeline.is_paper_problem(again.problem)
    assert f"run folder: {folder}" in r.stdout and "verdict: passed" in r.stdout
    assert "paper (published): f = 4765.15" in r.stdout


@pytest.mark.parametrize("where", ["recording", "result"])
def test_a_failure_while_writing_leaves_no_folder(tmp_path, monkeypatch, where):
    sc = load()
    if where == "recording":
        def boom(*a, **k):
            raise KeyboardInterrupt
        monkeypatch.setattr(pipeline, "write_recording", boom)
    else:
        def boom(*a, **k):
            raise OSError("disk full")
        monkeypatch.setattr(pipeline, "versions", boom)
    monkeypatch.setattr(pipeline, "TOP_K", 1)
    with pytest.raises((KeyboardInterrupt, OSError)):
        pipeline.run(sc, 5, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_interrupt_leaves_no_folder(tmp_path):
    import signal
    import time

    env = dict(os.environ, MUJOCO_GL="egl")
    p = subprocess.Popen([sys.executable, "-m", "workcycle.sim.cli", "run", "--out", str(tmp_path)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(2.5)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    if p.returncode == 0:  # the run finished before the signal: it must then be complete
        (folder,) = list(tmp_path.iterdir())
        assert (folder / "result.json").is_file() and (folder / "recording.rrd").is_file()
    else:
        # 130 from the CLI's handler; -SIGINT if the signal came while Python was still
        # importing, before the CLI runs (a loaded machine starts slowly)
        assert p.returncode in (130, -signal.SIGINT), (p.returncode, err)
        if p.returncode == 130:
            assert err.strip().endswith("workcycle: interrupted")
        assert list(tmp_path.iterdir()) == []


def test_no_passing_candidate_exits_1_with_reasons(tmp_path):
    f = tmp_path / "strict.toml"
    f.write_text('name = "strict"\n[search]\nmax_evaluations = 2000\n[validation]\nmax_tracking_error = 0.0\n')
    out = tmp_path / "runs"
    r = _cli("run", str(f), "--out", str(out), "--json")
    assert r.returncode == 1
    doc = json.loads(r.stdout)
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
    r = _cli("run", str(f), "--out", str(out))
    assert (r.returncode, r.stderr, r.stdout) == (2, f"workcycle: error: {message}\n", "")
    assert not out.exists()


def test_missing_scenario_file_exit_2(tmp_path):
    r = _cli("run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "runs"))
    assert r.returncode == 2 and r.stderr.startswith("workcycle: error: scenario: no such file")
    assert not (tmp_path / "runs").exists()


def test_candidates_are_distinct_and_sorted():
    sc = load()
    from workcycle.optimizer.search import optimize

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
    r = _cli("run", str(f), "--out", str(out), "--json")
    assert r.returncode == 1, r.stderr
    doc = json.loads(r.stdout)
    assert doc["reasons"][0] == "the search found no feasible cycle"
    assert not doc["passed"] and not doc["candidates"][0]["feasible"]
    (folder,) = list(out.iterdir())
    assert sorted(p.name for p in folder.iterdir()) == ["recording.rrd", "result.json", "scenario.toml"]


def test_sigterm_leaves_no_folder(tmp_path):
    import signal
    import time

    env = dict(os.environ, MUJOCO_GL="egl")
    p = subprocess.Popen([sys.executable, "-m", "workcycle.sim.cli", "run", "--out", str(tmp_path)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 60
    while not any(tmp_path.iterdir()) and time.monotonic() < deadline:  # the staging folder
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signal.SIGTERM, err
    assert err.endswith("workcycle: terminated\n")
    assert list(tmp_path.iterdir()) == []
