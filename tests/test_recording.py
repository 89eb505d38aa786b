"""The Rerun recording, read back from the .rrd file with rerun.chunk.RrdReader."""

import re

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
from rerun.chunk import RrdReader

from workcycle.optimizer.arm.kinematics import end_effector, joint_positions
from workcycle.optimizer.scenario.loader import load
from workcycle.optimizer.search.optimize import optimize
from workcycle.optimizer.search.swarm import IterLog
from workcycle.sim.recording.helpers import run_application_id, time_nanos
from workcycle.sim.recording.palette import GREEN, RED
from workcycle.sim.recording.run import ARM_FRAME_PERIOD, GUTTER, arm_frame_indices, write_recording
from workcycle.sim.validate.checks import validate

# A feasible cycle of the paper's scenario near the optimum (`workcycle evaluate` says feasible;
# v3 = 0.60907 would exceed joint 3's limit by 0.4 mN·m), and one that overloads joint 3.
X_FEASIBLE = np.array([0.2146, 0.19316, 0.6090, 0.0, 0.0, 0.0])
X_OVERLOADED = np.array([0.2146, 0.19316, 0.66, 0.0, 0.0, 0.0])
RECORDING_ID = "test-recording"

# Rerun stores a duration timeline in integer nanoseconds: a time read back differs from the
# replay's float seconds by at most half a nanosecond of rounding (plus float round-off).
TIME_RESOLUTION = 0.5e-9 + 1e-15
# 3D positions are stored as float32: relative round-off 2^-24 of coordinates up to ~2.4 m.
POSITION_TOLERANCE = 2.4 * 2.0 ** -24 * 2
# The 3D frames are the first samples at or after each multiple of the period; a gap between
# frames can exceed the period by at most one step.
STEP_SLACK = 1

# The recording's small quantities are in µrad, µm and mN·m (exact multiples of the replay's).
MICRO, MILLI = 1e6, 1e3

EXPECTED_ENTITIES = (
    [f"/joints/{k}/{w}/j{i}" for k in ("q", "qd") for w in ("planned", "simulated", "hold") for i in (1, 2, 3)]
    + [f"/torque/j{i}/{k}" for i in (1, 2, 3)
       for k in ("analytic", "commanded", "applied", "required", "limit/upper", "limit/lower")]
    + [f"/torque_margin/j{i}" for i in (1, 2, 3)] + [f"/torque_difference/j{i}" for i in (1, 2, 3)]
    + ["/torque_margin/zero", "/torque_difference/zero"]
    + [f"/tracking/q_error/j{i}" for i in (1, 2, 3)] + ["/tracking/q_error/zero", "/tracking/ee_error"]
    + ["/world/arm/links", "/world/arm/joints", "/world/path/planned", "/world/path/simulated",
       "/world/path/joint3", "/world/points/A", "/world/points/B", "/world/poses/A", "/world/poses/B",
       "/world/labels", "/world/scale", "/world/axes", "/world/margin"]
    + [f"/search/{k}" for k in ("best_f", "best_penalty", "best_violation", "spread", "best_feasible",
                                "evaluations", "phase", "summary")]
    + [f"/search/best_x/{k}" for k in ("v1", "v2", "v3", "t1", "t2", "t3")]
    + [f"/search/chart/{k}/frame" for k in ("f_gap", "violation", "spread", "velocities", "times")]
    + ["/candidates/table", "/candidates/chart/f/frame", "/candidates/chart/cycle_time/frame", "/candidates/f",
       "/candidates/cycle_time", "/candidates/feasible", "/candidates/passed", "/summary"]
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    sc = load()
    history = optimize(sc.problem, np.random.default_rng(3), "paper", particles=30, iterations=6,
                       search=sc.search).history
    candidates, replay = [], None
    for k, x in enumerate((X_FEASIBLE, X_OVERLOADED)):
        report = validate(sc, x)
        ev = sc.problem.evaluate(x)
        candidates.append(dict(index=k + 1, x=x, f=float(ev.f[0]), cycle_time=float(ev.cycle_time[0]),
                               feasible=bool(ev.feasible[0]), passed=report.passed, reasons=list(report.reasons)))
        replay = report.replay if replay is None else replay
    path = write_recording(tmp_path_factory.mktemp("rec") / "recording.rrd", sc, replay, history, candidates,
                           recording_id=RECORDING_ID)
    return sc, replay, history, candidates, path, _read(path)


def _read(path):
    """entity path -> {"static": [record batches], timeline name -> [record batches]}."""
    out = {}
    for chunk in RrdReader(path).stream().to_chunks():
        entry = out.setdefault(chunk.entity_path, {})
        names = chunk.timeline_names
        assert len(names) <= 1, f"{chunk.entity_path}: one timeline per chunk expected, got {names}"
        entry.setdefault(names[0] if names else "static", []).append(chunk.to_record_batch())
    return out


def _temporal(rec, entity, timeline, component):
    """(index values, list of per-row values) of a component on a timeline, sorted by index."""
    batches = rec[entity][timeline]
    idx = pa.concat_arrays([b.column(timeline) for b in batches])
    if pa.types.is_duration(idx.type):
        idx = idx.cast(pa.int64())
    vals = pa.concat_arrays([b.column(component) for b in batches])
    order = np.argsort(idx.to_numpy(), kind="stable")
    return idx.to_numpy()[order], [vals[int(k)] for k in order]


def _scalars(rec, entity, timeline="time"):
    batches = rec[entity][timeline]
    idx = pa.concat_arrays([b.column(timeline) for b in batches])
    if pa.types.is_duration(idx.type):
        idx = idx.cast(pa.int64())
    col = pa.concat_arrays([b.column("Scalars:scalars") for b in batches])
    assert np.all(pc.list_value_length(col).to_numpy() == 1), f"{entity}: one scalar per row expected"
    order = np.argsort(idx.to_numpy(), kind="stable")
    return idx.to_numpy()[order], pc.list_flatten(col).to_numpy()[order]


def _static(rec, entity, component):
    (batch,) = rec[entity]["static"][-1:]
    return batch.column(component)[0].as_py()


def test_stores(run):
    *_, path, _ = run
    reader = RrdReader(path)
    (recording,) = reader.recordings()
    assert recording.application_id == run_application_id(3) == "workcycle-run-3-joints"
    assert recording.recording_id == RECORDING_ID
    assert len(reader.blueprints()) == 1, "the default blueprint must ship in the file"


def test_expected_entities_exist(run):
    rec = run[-1]
    missing = [e for e in EXPECTED_ENTITIES if e not in rec]
    assert not missing, f"missing entities: {missing}"


def test_series_equal_the_replay(run):
    _, replay, *_, rec = run
    expected_ns = time_nanos(replay.time)
    for entity, array, col in (("/joints/q/simulated/j2", replay.q_sim, 1),
                               ("/torque/j3/applied", replay.tau_applied, 2),
                               ("/joints/qd/planned/j1", replay.qd_plan, 0), ("/torque/j2/analytic", replay.tau_ff, 1),
                               ("/torque/j1/commanded", replay.tau_cmd, 0),
                               ("/torque/j3/required", replay.tau_required, 2)):
        t, v = _scalars(rec, entity)
        np.testing.assert_array_equal(t, expected_ns, err_msg=entity)
        assert np.max(np.abs(t * 1e-9 - replay.time)) <= TIME_RESOLUTION, entity
        np.testing.assert_array_equal(v, array[:, col], err_msg=entity)
    _, err = _scalars(rec, "/tracking/q_error/j3")
    np.testing.assert_array_equal(err, (replay.q_sim[:, 2] - replay.q_plan[:, 2]) * MICRO)
    _, ee = _scalars(rec, "/tracking/ee_error")
    np.testing.assert_array_equal(ee, np.linalg.norm(replay.ee_sim - replay.ee_plan, axis=1) * MICRO)


def _gutter_end(time):
    return time[-1] + GUTTER * (time[-1] - time[0])


def test_limits_are_lines_over_the_replay_and_its_gutter(run):
    _, replay, *_, rec = run
    ends = time_nanos([replay.time[0], _gutter_end(replay.time)])
    assert ends[1] > time_nanos(replay.time[-1:])[0], "the limit runs on past the last step"
    for i in range(3):
        for side, sign in (("upper", 1.0), ("lower", -1.0)):
            t, v = _scalars(rec, f"/torque/j{i + 1}/limit/{side}")
            np.testing.assert_array_equal(t, ends)
            np.testing.assert_array_equal(v, [sign * replay.torque_limit[i]] * 2)
    for entity in ("/torque_margin/zero", "/torque_difference/zero", "/tracking/q_error/zero"):
        t, v = _scalars(rec, entity)
        np.testing.assert_array_equal(t, ends)
        np.testing.assert_array_equal(v, [0.0, 0.0])


def test_the_plan_holds_its_last_value_over_the_gutter(run):
    _, replay, *_, rec = run
    for kind, plan in (("q", replay.q_plan), ("qd", replay.qd_plan)):
        for i in range(3):
            t, v = _scalars(rec, f"/joints/{kind}/hold/j{i + 1}")
            np.testing.assert_array_equal(t, time_nanos([replay.time[-1], _gutter_end(replay.time)]))
            np.testing.assert_array_equal(v, [plan[-1, i]] * 2)
            # one legend entry per joint: the hold, the plan and the simulation share a name
            names = {_static(rec, f"/joints/{kind}/{w}/j{i + 1}", "SeriesLines:names")[0]
                     for w in ("planned", "simulated", "hold")}
            assert len(names) == 1, names


def _name(rec, entity):
    (name,) = _static(rec, entity, "SeriesLines:names")
    return name


def test_margin_and_difference_series_and_their_numbers(run):
    _, replay, *_, rec = run
    for i in range(3):
        _, margin = _scalars(rec, f"/torque_margin/j{i + 1}")
        expected = replay.torque_limit[i] - np.abs(replay.tau_required[:, i])
        np.testing.assert_array_equal(margin, expected)
        k = int(np.argmin(expected))
        # the legend names the smallest margin and when
        m = re.fullmatch(r"M\d: min (\S+) at (\S+) s", _name(rec, f"/torque_margin/j{i + 1}"))
        assert m, _name(rec, f"/torque_margin/j{i + 1}")
        np.testing.assert_allclose(float(m.group(1)), expected[k], rtol=1e-3)
        np.testing.assert_allclose(float(m.group(2)), replay.time[k], atol=5e-4)
        _, diff = _scalars(rec, f"/torque_difference/j{i + 1}")
        np.testing.assert_array_equal(diff, (replay.tau_applied[:, i] - replay.tau_ff[:, i]) * MILLI)
        name = _name(rec, f"/torque/j{i + 1}/required")
        peak = float(re.search(r"peak ([^;\s]+)", name).group(1))
        np.testing.assert_allclose(peak, np.max(np.abs(replay.tau_required[:, i])), rtol=1e-3)
        # where the thin required line lies on the wide analytic one, the legend says so
        gap = np.max(np.abs(replay.tau_required[:, i] - replay.tau_ff[:, i]))
        assert ("on the analytic line" in name) == (gap < 0.01 * replay.torque_limit[i]), (name, gap)


def test_arm_frames_follow_the_simulated_joints(run):
    sc, replay, *_, rec = run
    t, strips = _temporal(rec, "/world/arm/links", "time", "LineStrips3D:strips")
    idx = arm_frame_indices(replay.time)
    np.testing.assert_array_equal(t, time_nanos(replay.time[idx]))
    assert t[-1] == time_nanos(replay.time[-1:])[0], "the last step must be a frame"
    gaps = np.diff(t) * 1e-9
    assert gaps.max() <= ARM_FRAME_PERIOD + STEP_SLACK * replay.timestep + TIME_RESOLUTION
    expected = joint_positions(replay.q_sim[idx], sc.problem.arm)
    got = np.array([row.as_py() for row in strips])  # (frames, 1 strip, 4 points, 3)
    assert got.shape == (len(idx), 1, 4, 3)
    np.testing.assert_allclose(got[:, 0], expected, rtol=0, atol=POSITION_TOLERANCE)
    t, joints = _temporal(rec, "/world/arm/joints", "time", "Points3D:positions")
    np.testing.assert_allclose(np.array([row.as_py() for row in joints]), expected, rtol=0, atol=POSITION_TOLERANCE)


def test_paths_and_task_points(run):
    sc, replay, *_, rec = run
    for entity, path in (("/world/path/planned", replay.ee_plan), ("/world/path/simulated", replay.ee_sim),
                         ("/world/path/joint3", joint_positions(replay.q_sim, sc.problem.arm)[:, 2])):
        (strip,) = _static(rec, entity, "LineStrips3D:strips")
        np.testing.assert_allclose(np.array(strip), path, rtol=0, atol=POSITION_TOLERANCE, err_msg=entity)
    for name, q, text in (("A", sc.problem.q_start, "A (start)"), ("B", sc.problem.q_end, "B (end)")):
        (p,) = _static(rec, f"/world/points/{name}", "Points3D:positions")
        np.testing.assert_allclose(p, end_effector(q, sc.problem.arm), rtol=0, atol=POSITION_TOLERANCE)
        assert _static(rec, f"/world/points/{name}", "Points3D:labels") == [text]
        (pose,) = _static(rec, f"/world/poses/{name}", "LineStrips3D:strips")
        np.testing.assert_allclose(pose, joint_positions(q, sc.problem.arm), rtol=0, atol=POSITION_TOLERANCE)


def test_the_paths_labels_sit_on_the_paths(run):
    sc, replay, *_, rec = run
    labels = _static(rec, "/world/labels", "Points3D:labels")
    at = np.array(_static(rec, "/world/labels", "Points3D:positions"))
    assert labels == ["end-effector path: planned (grey), simulated (blue)", "path of joint 3, simulated"]
    for p, path in zip(at, (replay.ee_plan, joint_positions(replay.q_sim, sc.problem.arm)[:, 2]), strict=True):
        assert np.min(np.linalg.norm(path - p, axis=1)) <= POSITION_TOLERANCE


def test_the_scale_bar_is_as_long_as_its_label(run):
    *_, rec = run
    strips = _static(rec, "/world/scale", "LineStrips3D:strips")
    (label, *_) = _static(rec, "/world/scale", "LineStrips3D:labels")
    length = float(re.fullmatch(r"(\S+) m", label).group(1))
    a, b = np.array(strips[0])
    np.testing.assert_allclose(np.linalg.norm(b - a), length, rtol=1e-6)
    assert a[2] == b[2] == 0.0, "on the floor"
    assert length in (0.1, 0.2, 0.5, 1.0, 2.0), "a round length, about a quarter of the arm's reach"


def test_convergence_on_the_iteration_timeline(run):
    _, _, history, *_, rec = run
    iterations = [h.iteration for h in history]
    for entity, values in (("best_f", [h.best_f for h in history]), ("best_penalty", [h.best_penalty for h in history]),
                           ("spread", [h.spread for h in history]),
                           ("best_violation", [h.best_violation for h in history]),
                           ("best_x/t3", [h.best_x[5] for h in history])):
        it, v = _scalars(rec, f"/search/{entity}", "iteration")
        np.testing.assert_array_equal(it, iterations)
        np.testing.assert_array_equal(v, values, err_msg=entity)
    assert "time" not in rec["/search/best_f"], "convergence must not be on the time timeline"
    assert any(h.best_penalty > 0 for h in history), "the paper's search should report a penalty here"


def _chart_points(rec, entity):
    """All points of a chart's traces' line strips (scene units)."""
    pts = [p for k in range(10) if f"{entity}/trace/{k}" in rec
           for strip in _static(rec, f"{entity}/trace/{k}", "LineStrips2D:strips") for p in strip]
    return np.array(pts)


def _history(f, feasible, phases, violation):
    x = np.array([0.2, 0.2, 0.6, 0.0, 0.0, 0.0])
    return [IterLog(iteration=k + 1, evaluations=20 * (k + 1), best_f=float(fk), best_x=x * (1 + 0.01 * k),
                    best_feasible=bool(ok), best_violation=float(v), best_penalty=0.0, spread=0.3 / (k + 1), phase=p)
            for k, (fk, ok, p, v) in enumerate(zip(f, feasible, phases, violation, strict=True))]


def test_the_convergence_charts_of_an_infeasible_search(run):
    _, _, history, *_, rec = run
    f = np.array([h.best_f for h in history])
    assert not any(h.best_feasible for h in history), "the fixture's short paper search stays infeasible"
    # no feasible best: f_best is the cheapest best, and the infeasible iterations are red markers
    (markers,) = [k for k in range(3) if f"/search/chart/f_gap/trace/{k}/markers" in rec]
    drawn = _static(rec, f"/search/chart/f_gap/trace/{markers}/markers", "Points2D:positions")
    assert len(drawn) == np.sum(f > f.min())
    assert len(_chart_points(rec, "/search/chart/violation")) > 0, "the paper's penalty is drawn"
    assert "/search/chart/violation/note" not in rec
    (summary,) = _static(rec, "/search/summary", "TextDocument:text")
    assert "the best point was never feasible" in summary


def test_the_convergence_charts_show_the_whole_search(run, tmp_path):
    sc, replay, *_, candidates, _, _ = run
    f = [5000.0, 4800.0, 4600.0, 4600.0, 4560.0, 4550.0]
    history = _history(f, [False, True, True, True, True, True], ["swarm"] * 3 + ["polish"] * 3,
                       [0.5, 0, 0, 0, 0, 0])
    rec = _read(write_recording(tmp_path / "r.rrd", sc, replay, history, candidates))
    # f − f_best (f_best 4550, the cheapest feasible) is drawn where it is positive (a log scale): one
    # line per phase at the feasible iterations (2, 3 and 4, 5), the infeasible iteration 1 a marker
    (swarm,) = _static(rec, "/search/chart/f_gap/trace/0", "LineStrips2D:strips")
    (polish,) = _static(rec, "/search/chart/f_gap/trace/1", "LineStrips2D:strips")
    infeasible = _static(rec, "/search/chart/f_gap/trace/2/markers", "Points2D:positions")
    assert (len(swarm), len(polish), len(infeasible)) == (2, 2, 1)
    heights = np.array([p[1] for p in swarm + polish])  # log10 of 250, 50, 50, 10: an affine map of them
    gap = np.log10([250.0, 50.0, 50.0, 10.0])
    np.testing.assert_allclose(np.polyval(np.polyfit(gap, heights, 1), gap), heights, atol=1e-6)
    assert _static(rec, "/search/chart/f_gap/names", "Points2D:labels") == [
        "swarm", "polish", "best infeasible"]
    # one velocity curve per joint, across every iteration
    for k in range(3):
        (strip,) = _static(rec, f"/search/chart/velocities/trace/{k}", "LineStrips2D:strips")
        assert len(strip) == len(history)
    assert _static(rec, "/search/chart/velocities/names", "Points2D:labels") == ["v1", "v2", "v3"]
    (summary,) = _static(rec, "/search/summary", "TextDocument:text")
    assert "6 iterations, 120 evaluations" in summary
    assert "f = 4550 N²·m²·s, reached at iteration 6 (120 evaluations)" in summary
    assert "first feasible best at iteration 2" in summary
    assert "1 × swarm, 1 × polish; swarm 1–3, polish 4–6" in summary


def test_no_violation_is_a_note_not_an_empty_plot(run, tmp_path):
    sc, replay, *_, candidates, _, _ = run
    history = _history([5.0, 4.0, 3.0], [True] * 3, ["swarm"] * 3, [0.0] * 3)
    rec = _read(write_recording(tmp_path / "r.rrd", sc, replay, history, candidates))
    assert len(_chart_points(rec, "/search/chart/violation")) == 0
    assert _static(rec, "/search/chart/violation/note", "Points2D:labels") == [
        "0 at every iteration: the best point was always feasible"]


def test_candidates_verdicts(run):
    *_, candidates, _, rec = run
    assert [c["passed"] for c in candidates] == [True, False], "the fixture needs one pass and one failure"
    idx, passed = _scalars(rec, "/candidates/passed", "candidate")
    np.testing.assert_array_equal(idx, [c["index"] for c in candidates])
    np.testing.assert_array_equal(passed, [float(c["passed"]) for c in candidates])
    _, f = _scalars(rec, "/candidates/f", "candidate")
    np.testing.assert_array_equal(f, [c["f"] for c in candidates])
    (table,) = _static(rec, "/candidates/table", "TextDocument:text")
    rows = [line for line in table.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == len(candidates)
    assert "★" in rows[0] and "passed" in rows[0]
    assert "FAILED" in rows[1] and "required torque" in rows[1]
    # the charts: one green marker (passed) and one red (failed), the failed one the dearer
    for key, values in (("f", [c["f"] for c in candidates]), ("cycle_time", [c["cycle_time"] for c in candidates])):
        markers = {}
        for k in range(2):
            entity = f"/candidates/chart/{key}/trace/{k}/markers"
            (color,) = _static(rec, entity, "Points2D:colors")
            markers[color] = np.array(_static(rec, entity, "Points2D:positions"))
        rgb = {tuple(int(c) >> s & 0xFF for s in (24, 16, 8)): p for c, p in markers.items()}
        assert set(rgb) == {GREEN, RED}
        assert (rgb[RED][0, 1] > rgb[GREEN][0, 1]) == (values[1] > values[0]), key
        assert rgb[GREEN][0, 0] < rgb[RED][0, 0], "candidates in index order"


def test_bad_input_leaves_no_file(run, tmp_path):
    sc, replay, history, candidates, *_ = run
    with pytest.raises(FileNotFoundError):
        write_recording(tmp_path / "missing" / "r.rrd", sc, replay, history, candidates)
    bad = [dict(candidates[0], x=[1.0, 2.0])]
    with pytest.raises(ValueError, match=r"candidates\[0\]\.x"):
        write_recording(tmp_path / "r.rrd", sc, replay, history, bad)
    assert not (tmp_path / "r.rrd").exists()


def test_failure_while_logging_removes_the_file(run, tmp_path, monkeypatch):
    import workcycle.sim.recording.run

    sc, replay, history, candidates, *_ = run
    seen = []

    def boom(rec, history, *_):
        seen.append((tmp_path / "r.rrd").exists())  # the file is open by now
        raise RuntimeError("boom")

    monkeypatch.setattr(workcycle.sim.recording.run, "log_search", boom)
    with pytest.raises(RuntimeError, match="boom"):
        write_recording(tmp_path / "r.rrd", sc, replay, history, candidates)
    assert seen == [True]
    assert not (tmp_path / "r.rrd").exists()


def test_empty_history_and_candidates(run, tmp_path):
    sc, replay, *_ = run
    rec = _read(write_recording(tmp_path / "r.rrd", sc, replay, [], []))
    assert "/joints/q/simulated/j2" in rec and "/search/best_f" not in rec
    (table,) = _static(rec, "/candidates/table", "TextDocument:text")
    assert "No candidates" in table
    (summary,) = _static(rec, "/search/summary", "TextDocument:text")
    assert "No search history" in summary


def test_frame_indices():
    dt = 0.001
    t = np.arange(26) * dt  # 0 .. 25 ms
    idx = arm_frame_indices(t, period=0.010)
    np.testing.assert_array_equal(idx, [0, 10, 20, 25])
    np.testing.assert_array_equal(arm_frame_indices(t[:21], period=0.010), [0, 10, 20])
