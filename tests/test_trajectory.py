"""Trajectories in and out: ``workcycle validate --trajectory FILE`` and ``workcycle export``.

* The interpolants against their references: SciPy's own quintic Hermite (BPoly.from_derivatives)
  and closed-form polynomials, whose derivatives a cubic spline must reproduce exactly.
* The round trip: a run's cycle exported at 500 Hz (CSV) and 1 kHz (Parquet), then validated as a
  trajectory, gives the run's verdict, and the torque the plant needs at the samples
  (mj_inverse) equals the exported analytic torque to 1e-6 N·m.
* An outside planner's trajectory: Ruckig's jerk-limited point-to-point move of the paper's arm
  from A to B passes; the same move with ten times the acceleration fails on torque (exit 1).
* Bad files and bad export arguments: one line each, exit 2, nothing written (exact messages).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import interpolate

from workcycle.optimizer.base.errors import InputError
from workcycle.sim.validate.bounds import MAX_GAP
from workcycle.sim.validate.reference import quintic_hermite, reference

ruckig = pytest.importorskip("ruckig")

#: The paper's A and B [rad] (Tab. 1) and its velocity limit [rad/s].
A, B, V_MAX = (-0.266, -0.607, -1.928), (1.004, 0.507, 1.676), 1.15
#: The largest difference allowed between the torque validate finds at the samples and the one
#: export wrote (the issue's bound); MuJoCo's inverse and the analytic model agree to ~1e-12.
ROUND_TRIP = 1e-6


def _listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _csv(path: Path, columns: dict) -> Path:
    names = list(columns)
    rows = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
    path.write_text(",".join(names) + "\n" + "".join(",".join(map(repr, r)) + "\n" for r in rows.tolist()),
                    encoding="utf-8")
    return path


def _ruckig_move(acceleration: float, jerk: float, rate: float = 500.0):
    """Ruckig's time-optimal jerk-limited move of the paper's arm from A to B at rest, sampled at
    rate [Hz] (and at its end): t (m,), q, qd, qdd (m, 3)."""
    inp = ruckig.InputParameter(3)
    inp.current_position, inp.target_position = list(A), list(B)
    inp.current_velocity = inp.current_acceleration = [0.0] * 3
    inp.target_velocity = inp.target_acceleration = [0.0] * 3
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [V_MAX] * 3, [acceleration] * 3, [jerk] * 3
    traj = ruckig.Trajectory(3)
    assert ruckig.Ruckig(3).calculate(inp, traj) in (ruckig.Result.Working, ruckig.Result.Finished)
    t = np.append(np.arange(0.0, traj.duration, 1.0 / rate), traj.duration)
    state = np.array([np.concatenate(traj.at_time(s)) for s in t])
    return t, state[:, :3], state[:, 3:6], state[:, 6:]


# -- the interpolants ---------------------------------------------------------------------------
def test_the_quintic_hermite_is_scipys():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.001, 0.1, 30))
    q, qd, qdd = rng.normal(size=(3, 30, 2))
    ours = interpolate.PPoly(quintic_hermite(t, q, qd, qdd), t)
    s = np.linspace(t[0], t[-1], 2000)
    for j in range(2):
        bp = interpolate.BPoly.from_derivatives(t, np.stack([q[:, j], qd[:, j], qdd[:, j]], axis=1))
        for d in range(3):
            expected = bp.derivative(d)(s) if d else bp(s)
            got = ours.derivative(d)(s)[:, j] if d else ours(s)[:, j]
            scale = np.abs(expected).max()
            assert np.abs(got - expected).max() <= 1e-9 * scale, (j, d)


def test_q_alone_is_a_cubic_spline_whose_derivatives_are_exact_on_a_cubic(paper_scenario):
    """A not-a-knot cubic spline reproduces a cubic exactly, so its q̇ and q̈ are the cubic's."""
    t = np.linspace(0.0, 1.0, 41)
    c = np.array([[0.1, -0.2, 0.3], [0.5, 0.1, -0.4], [-0.3, 0.2, 0.1]])  # q = A + c0 t + c1 t² + c2 t³
    q = np.array(A) + t[:, None] * c[0] + t[:, None] ** 2 * c[1] + t[:, None] ** 3 * c[2]
    ref = reference(paper_scenario, t + 7.0, q)  # from any start
    s = np.linspace(0.0, 1.0, 333)
    qs, qds, qdds = ref.at(s)
    assert np.allclose(qds, c[0] + 2 * s[:, None] * c[1] + 3 * s[:, None] ** 2 * c[2], atol=1e-12, rtol=0)
    assert np.allclose(qdds, 2 * c[1] + 6 * s[:, None] * c[2], atol=1e-11, rtol=0)
    assert ref.start == 7.0 and ref.duration == pytest.approx(1.0, abs=1e-15) and ref.given == ("q",)
    # after the last sample: its q, at rest
    q_after, qd_after, qdd_after = ref.at(np.array([1.5]))
    assert np.array_equal(q_after[0], q[-1]) and not qd_after.any() and not qdd_after.any()


def test_a_qdd_without_qd_is_refused(paper_scenario):
    t = np.linspace(0.0, 1.0, 5)
    q = np.tile(A, (5, 1))
    with pytest.raises(InputError, match="q̈ needs q̇"):
        reference(paper_scenario, t, q, None, q)


# -- the round trip -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    from conftest import run_cli

    out = tmp_path_factory.mktemp("runs")
    code, _, err = run_cli("run", "--out", out)
    assert code == 0, err
    (folder,) = [p for p in out.iterdir() if not p.name.startswith(".")]
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("rate, fmt", [(500, "csv"), (1000, "parquet")])
def test_export_then_validate_gives_the_runs_verdict_and_its_torque(run_folder, rate, fmt, cli, tmp_path,
                                                                    monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli("export", run_folder, "--rate", rate, "--format", fmt, "--json")
    assert code == 0, err
    written = json.loads(out)
    path = tmp_path / f"{run_folder.name}-{rate}hz.{fmt}"
    assert written["file"] == str(path) and path.is_file()
    assert _listing(tmp_path) == {path.name}  # no temporary file left
    tk = written["cycle_time"]
    assert written["samples"] == math.ceil(tk * rate) + 1 and written["end"] >= tk > written["end"] - 1 / rate

    code, out, err = cli("validate", "--trajectory", path, "--json")
    report = json.loads(out)
    run = json.loads((run_folder / "result.json").read_text(encoding="utf-8"))
    assert run["passed"] and code == 0 and report["passed"], err  # the same verdict
    info = report["trajectory"]
    assert info["samples"] == written["samples"] and info["given"] == ["q", "qd", "qdd", "tau"]
    peaks_validate, peaks_export = np.array(info["peak_required_torque"]), np.array(written["peak_torque"])
    assert np.abs(peaks_validate - peaks_export).max() <= ROUND_TRIP
    assert info["max_torque_difference"] <= ROUND_TRIP
    # and the replay's own peak required torque (on the plant's 1 ms grid) is the run's
    assert np.allclose(report["peak_required_torque"], run["validation"]["peak_required_torque"], atol=1e-3)
    # the run folder is never changed, and a second export refuses to overwrite
    code, out, err = cli("export", run_folder, "--rate", rate, "--format", fmt)
    assert (code, out) == (2, "") and err == (f"workcycle: error: --out: {str(path)!r} exists; an existing file "
                                              "is never overwritten\n")


@pytest.mark.slow
def test_a_cycles_export_carries_its_part_and_validates(cli, tmp_path, monkeypatch):
    """paper_cycle: A -> B with the 2 kg part, back empty. The export's payload column is the
    cycle's schedule, and validate replays it with the part picked and placed."""
    monkeypatch.chdir(tmp_path)
    code, _, err = cli("run", "paper_cycle", "--out", "runs")
    assert code == 0, err
    (folder,) = (tmp_path / "runs").iterdir()
    code, out, err = cli("export", folder, "--rate", 500, "--out", "c.csv", "--json")
    assert code == 0, err
    written = json.loads(out)
    header = (tmp_path / "c.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header[-1] == "payload"
    payload = np.loadtxt(tmp_path / "c.csv", delimiter=",", skiprows=1)[:, -1]
    assert set(payload.tolist()) == {0.0, 2.0} and payload[0] == 2.0 and payload[-1] == 0.0
    code, out, err = cli("validate", "paper_cycle", "--trajectory", "c.csv", "--json")
    report = json.loads(out)
    assert code == 0 and report["passed"], report["reasons"]
    info = report["trajectory"]
    assert info["payload"] == [0.0, 2.0] and info["max_torque_difference"] <= ROUND_TRIP
    assert np.abs(np.array(info["peak_required_torque"]) - written["peak_torque"]).max() <= ROUND_TRIP
    # without its payload column the cycle's trajectory is refused: its part would be left out
    rows = [line.rsplit(",", 1)[0] for line in (tmp_path / "c.csv").read_text(encoding="utf-8").splitlines()]
    (tmp_path / "bare.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    code, out, err = cli("validate", "paper_cycle", "--trajectory", "bare.csv")
    assert (code, out, err) == (2, "", "workcycle: error: --trajectory: 'bare.csv': no column 'payload': the "
                                       "scenario is a cycle that picks and places a part, so give what the arm "
                                       "carries at each sample [kg]\n")


# -- an outside planner's trajectory --------------------------------------------------------------
@pytest.mark.slow
def test_a_ruckig_trajectory_validates(cli, tmp_path):
    t, q, qd, qdd = _ruckig_move(acceleration=0.5, jerk=2.0)
    assert np.abs(qd).max() <= V_MAX * (1 + 1e-12)
    path = _csv(tmp_path / "ruckig.csv", {"t": t, **{f"q{j + 1}": q[:, j] for j in range(3)},
                                          **{f"qd{j + 1}": qd[:, j] for j in range(3)},
                                          **{f"qdd{j + 1}": qdd[:, j] for j in range(3)}})
    code, out, err = cli("validate", "--trajectory", path, "--json", "--junit", tmp_path / "v.xml")
    report = json.loads(out)
    assert code == 0 and report["passed"], report["reasons"]
    junit = (tmp_path / "v.xml").read_text(encoding="utf-8")
    assert junit.count("<testcase") == len(report["checks"]) and "<failure" not in junit
    info = report["trajectory"]
    assert info["samples"] == len(t) and info["duration"] == pytest.approx(t[-1], abs=1e-12)
    assert info["replay_steps"] == math.ceil(t[-1] / 0.001 - 1e-9)
    assert report["first_failure"] is None and report["x"] == []


@pytest.mark.slow
def test_a_ruckig_trajectory_too_fast_for_the_drives_fails(cli, tmp_path):
    t, q, qd, qdd = _ruckig_move(acceleration=5.0, jerk=50.0)
    path = _csv(tmp_path / "fast.csv", {"t": t, **{f"q{j + 1}": q[:, j] for j in range(3)},
                                        **{f"qd{j + 1}": qd[:, j] for j in range(3)},
                                        **{f"qdd{j + 1}": qdd[:, j] for j in range(3)}})
    code, out, err = cli("validate", "--trajectory", path, "--json")
    assert code == 1, err
    report = json.loads(out)
    failed = {c["check"] for c in report["checks"] if not c["passed"]}
    assert not report["passed"] and {"required torque", "saturation"} <= failed
    assert max(np.array(report["peak_required_torque"]) / report["torque_limit"]) > 1.2  # far beyond, not a hair
    code, out, err = cli("validate", "--trajectory", path)
    assert code == 1 and "external trajectory" in out and "verdict: FAILED" in out


# -- bad trajectory files: one line, exit 2, nothing written ---------------------------------------
def _good(n: int = 5, step: float = 0.01) -> dict:
    t = np.arange(n) * step
    return {"t": t, **{f"q{j + 1}": np.full(n, A[j]) for j in range(3)}}


def _with(change) -> dict:
    cols = _good()
    change(cols)
    return cols


BAD_CSV = {
    "non-monotone time": (_with(lambda c: c["t"].__setitem__(3, 0.01)),
                          " line 5, column t: 0.01 s is not after the sample before it (0.02 s): times must increase "
                          "strictly"),
    "a gap": (_with(lambda c: c["t"].__setitem__(slice(3, None), c["t"][3:] + 0.2)),
              f" line 5, column t: a gap of 0.21 s after 0.02 s, more than {MAX_GAP:g} s between samples (are samples "
              "missing?)"),
    "two samples of one instant": (_with(lambda c: c["t"].__setitem__(slice(2, None), c["t"][2:] - 0.01 + 1e-9)),
                                   " line 4, column t: 0.010000001 s is 1e-09 s after the sample before it, less "
                                   "than 1e-06 s between samples"),
    "a NaN": (_with(lambda c: c["q2"].__setitem__(2, np.nan)), " line 4, column q2: nan is not finite"),
    "a column too few": ({k: v for k, v in _good().items() if k != "q3"},
                         ": no column 'q3': the scenario's arm has 3 joints, so q1..q3 are all needed (3 columns "
                         "given, expected t, q1..q3, optionally qd1..qd3, qdd1..qdd3, tau1..tau3, payload)"),
    "a column too many": ({**_good(), "q4": np.zeros(5)},
                          ": column 'q4': the scenario's arm has 3 joints (q1..q3), so 5 columns are too many or "
                          "misnamed"),
    "a velocity over the limit": ({**_good(), "qd1": np.zeros(5), "qd2": np.full(5, 1.2), "qd3": np.zeros(5)},
                                  " line 2, column qd2: 1.2 rad/s is beyond joint 2's velocity limit of 1.15 rad/s "
                                  "(limits.velocity)"),
    "part of a group": ({**_good(), "qd1": np.zeros(5)},
                        ": no column 'qd2': the scenario's arm has 3 joints, so qd1..qd3 are all needed (5 columns "
                        "given, expected t, q1..q3, optionally qd1..qd3, qdd1..qdd3, tau1..tau3, payload)"),
    "a negative payload": ({**_good(), "payload": np.array([1.0, 1.0, -1.0, 1.0, 1.0])},
                           " line 4, column payload: -1 kg is outside robot.payload's range [0, 1e+06] kg"),
    "one sample": ({k: v[:1] for k, v in _good().items()}, " holds 1 sample(s): a trajectory needs at least 2"),
}


@pytest.mark.parametrize("case", sorted(BAD_CSV))
def test_a_bad_trajectory_file_is_one_line_and_exit_2(case, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    columns, reason = BAD_CSV[case]
    path = _csv(tmp_path / "bad.csv", columns)
    code, out, err = cli("validate", "--trajectory", path.name, "--junit", "v.xml")
    assert (code, out) == (2, "")
    assert err == f"workcycle: error: --trajectory: 'bad.csv'{reason}\n", err
    assert _listing(tmp_path) == {"bad.csv"}  # nothing written, not even the --junit file


@pytest.mark.parametrize("case, make, reason", [
    ("missing", lambda d: d / "none.csv", "no such file 'none.csv'"),
    ("a folder", lambda d: (d / "dir.csv").mkdir() or d / "dir.csv", "'dir.csv' is a folder, not a regular file"),
    ("empty", lambda d: (d / "e.csv").write_text("") and d / "e.csv" or d / "e.csv", "'e.csv' is empty"),
    ("not text", lambda d: (d / "b.csv").write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe") and d / "b.csv",
     "'b.csv' is not UTF-8 text"),
    ("no header", lambda d: (d / "h.csv").write_text("0,1,2,3\n0.1,1,2,3\n") and d / "h.csv",
     "'h.csv' has no header: its first line must name the columns (t, q1..q3, ...), got '0,1,2,3'"),
    ("not CSV", lambda d: (d / "j.csv").write_text('{"t": [0, 1]}\n') and d / "j.csv",
     "'j.csv': column '{\"t\": [0' is not one of t, q1..q3, optionally qd1..qd3, qdd1..qdd3, tau1..tau3, payload"),
    ("a short line", lambda d: (d / "s.csv").write_text("t,q1,q2,q3\n0,1,2,3\n0.01,1,2\n") and d / "s.csv",
     "'s.csv' line 3: 3 values, the header names 4 columns"),
    ("not a number", lambda d: (d / "w.csv").write_text("t,q1,q2,q3\n0,1,2,3\n0.01,1,two,3\n") and d / "w.csv",
     "'w.csv' line 3, column q2: 'two' is not a number"),
    ("another suffix", lambda d: (d / "t.txt").write_text("t,q1,q2,q3\n") and d / "t.txt",
     "'t.txt': expected a .csv or .parquet file, got suffix '.txt'"),
    ("not Parquet", lambda d: (d / "p.parquet").write_bytes(b"t,q1,q2,q3\n0,1,2,3\n") and d / "p.parquet",
     "'p.parquet' is not a Parquet file this tool can read: "),
])
def test_a_file_that_is_not_a_trajectory_is_one_line_and_exit_2(case, make, reason, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = make(Path("."))
    before = _listing(tmp_path)
    code, out, err = cli("validate", "--trajectory", path)
    assert (code, out) == (2, "") and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"workcycle: error: --trajectory: {reason}"), err
    assert _listing(tmp_path) == before


def test_a_parquet_null_and_a_joint_out_of_its_range_are_named(cli, tmp_path, monkeypatch):
    import pyarrow as pa
    import pyarrow.parquet as pq

    monkeypatch.chdir(tmp_path)
    cols = {k: pa.array(v) for k, v in _good().items()}
    cols["q1"] = pa.array([A[0], None, A[0], A[0], A[0]], type=pa.float64())
    pq.write_table(pa.table(cols), "null.parquet")
    code, out, err = cli("validate", "--trajectory", "null.parquet")
    assert (code, out, err) == (2, "", "workcycle: error: --trajectory: 'null.parquet' row 2, column q1: empty "
                                       "(null)\n")
    # the UR5e's elbow has a range of ±π rad (assets/ur5e.xml)
    q = np.tile([0.0, -1.5, 1.5, -1.5, -1.5, 0.0], (5, 1))
    q[3, 2] = 3.5
    _csv(tmp_path / "ur.csv", {"t": np.arange(5) * 0.01, **{f"q{j + 1}": q[:, j] for j in range(6)}})
    code, out, err = cli("validate", "ur5e", "--trajectory", "ur.csv")
    assert (code, out, err) == (2, "", "workcycle: error: --trajectory: 'ur.csv' line 5, column q3: 3.5 rad is "
                                       "outside joint 3's range [-3.14159, 3.14159] rad\n")


@pytest.mark.parametrize("flags, message", [
    (["--perturb", "3"], "argument --perturb: not allowed with --trajectory"),
    (["--force"], "argument --force: not allowed with --trajectory"),
    (["--x", "1,1,1,0,0,0"], "argument --x: not allowed with argument --trajectory"),
])
def test_flags_about_a_cycle_x_are_refused_with_a_trajectory(flags, message, cli, tmp_path):
    path = _csv(tmp_path / "ok.csv", _good())
    code, out, err = cli("validate", "--trajectory", path, *flags)
    assert (code, out) == (2, "") and err.startswith(f"workcycle: error: {message}") and err.count("\n") == 1


# -- bad export arguments -------------------------------------------------------------------------
@pytest.mark.parametrize("argv, message", [
    (["export", "nowhere", "--rate", "500"], "run_folder: no such folder 'nowhere'"),
    (["export", ".", "--rate", "500"], "run_folder: '.' is not a run folder: it has no result.json"),
    (["export", ".", "--rate", "5"], "argument --rate: must be >= 10, got 5"),
    (["export", ".", "--rate", "500", "--out", "a.parquet", "--format", "csv"],
     "--out: 'a.parquet' must end in .csv for the csv format (validate --trajectory reads a file by its suffix)"),
    (["export", ".", "--rate", "500", "--out", "missing/a.csv"], "--out: no such folder 'missing'"),
])
def test_bad_export_arguments_are_one_line_and_exit_2(argv, message, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(*argv)
    assert (code, out, err) == (2, "", f"workcycle: error: {message}\n")
    assert _listing(tmp_path) == set()


def test_a_termination_removes_a_trajectory_file_being_written(tmp_path):
    """SIGTERM's handler (remove_staging) removes the hidden file export writes before its rename."""
    from workcycle.sim.outputs.rundir import STAGING, remove_staging

    staged, folder = tmp_path / ".tmp-a.csv-p1-00000000", tmp_path / ".tmp-run-p1-00000000"
    staged.write_text("t,q1\n", encoding="utf-8")
    folder.mkdir()
    STAGING.update({staged, folder})
    remove_staging()
    assert _listing(tmp_path) == set() and not STAGING & {staged, folder}
