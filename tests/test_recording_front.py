"""The Rerun recording of the cost-time front, read back from the .rrd file."""

from itertools import pairwise
from types import SimpleNamespace

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
from rerun.chunk import RrdReader

from workcycle.sim.recording.front import write_front_recording
from workcycle.sim.recording.helpers import FRONT_APPLICATION_ID, time_nanos
from workcycle.sim.recording.palette import GREEN, RED

T_FAST = 4.2  # [s]
LIMIT = np.array([10.0, 50.0, 30.0])  # [N·m]


def _point(index, cap, f, tk, passed, reasons=()):
    peak = LIMIT * (0.9 + 0.01 * index)
    return SimpleNamespace(index=index, cap=cap, f=f, cycle_time=tk, peak_torque=peak, torque_limit=LIMIT,
                           rms_torque=np.sqrt(f / tk), passed=passed, reasons=tuple(reasons))


# Three front points in increasing t_k; the middle one fails its replay (a reason with a "|").
FRONT = [_point(0, 4.5, 6000.0, 4.45, True), _point(1, 5.0, 5000.0, 4.9, False, ["required torque |M3| 30.1"]),
         _point(2, 6.0, 4600.0, 5.8, True)]
SLOPES = [{"cycle_time": [a.cycle_time, b.cycle_time], "df_dt": (b.f - a.f) / (b.cycle_time - a.cycle_time)}
          for a, b in pairwise(FRONT)]


def _found(f, tk, feasible=True):
    return SimpleNamespace(f=f, cycle_time=tk, feasible=feasible)


# Caps in increasing order: skipped, no feasible cycle, and three searches that found a front point.
ROWS = [SimpleNamespace(cap=4.3, found=None, best=None, best_f=None),
        SimpleNamespace(cap=4.4, found=_found(7000.0, 4.4, feasible=False), best=None, best_f=None),
        SimpleNamespace(cap=4.5, found=_found(6000.0, 4.45), best=0, best_f=6000.0),
        SimpleNamespace(cap=5.0, found=_found(5100.0, 4.95), best=1, best_f=5000.0),
        SimpleNamespace(cap=6.0, found=_found(4600.0, 5.8), best=2, best_f=4600.0)]
SC = SimpleNamespace(name="stub")


def _read(path):
    """entity path -> {timeline (or "static") -> [record batches]}."""
    out = {}
    for chunk in RrdReader(path).stream().to_chunks():
        names = sorted(chunk.timeline_names)
        out.setdefault(chunk.entity_path, {}).setdefault(",".join(names) or "static", []).append(
            chunk.to_record_batch())
    return out


def _scalars(rec, entity, timelines):
    (batch,) = rec[entity][timelines]
    return {name: (batch.column(name).cast(pa.int64()) if pa.types.is_duration(batch.column(name).type)
                   else batch.column(name)).to_numpy() for name in timelines.split(",")}, \
        pc.list_flatten(batch.column("Scalars:scalars")).to_numpy()


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    path = write_front_recording(tmp_path_factory.mktemp("front") / "recording.rrd", SC, FRONT, ROWS, SLOPES,
                                 T_FAST, recording_id="test-front")
    reader = RrdReader(path)
    (recording,) = reader.recordings()
    assert (recording.application_id, recording.recording_id) == (FRONT_APPLICATION_ID, "test-front")
    assert FRONT_APPLICATION_ID == "workcycle-pareto"
    assert len(reader.blueprints()) == 1, "the default blueprint must ship in the file"
    return _read(path)


def test_front_on_its_two_timelines(rec):
    idx, f = _scalars(rec, "/front/f", "cycle_time,front_point")
    np.testing.assert_array_equal(idx["front_point"], [0, 1, 2])
    np.testing.assert_array_equal(idx["cycle_time"], time_nanos([p.cycle_time for p in FRONT]))
    np.testing.assert_array_equal(f, [p.f for p in FRONT])
    for entity, expected in (("front/cap", [p.cap for p in FRONT]), ("front/passed_flag", [1.0, 0.0, 1.0]),
                             ("front/peak_torque/j3", [p.peak_torque[2] for p in FRONT]),
                             ("front/torque_limit/j2", [50.0] * 3),
                             ("front/rms_torque", [p.rms_torque for p in FRONT])):
        np.testing.assert_array_equal(_scalars(rec, "/" + entity, "cycle_time,front_point")[1], expected,
                                      err_msg=entity)


def test_points_by_verdict(rec):
    idx, f = _scalars(rec, "/front/passed/f", "cycle_time,front_point")
    np.testing.assert_array_equal(idx["front_point"], [0, 2])
    np.testing.assert_array_equal(f, [6000.0, 4600.0])
    idx, f = _scalars(rec, "/front/failed/f", "cycle_time,front_point")
    np.testing.assert_array_equal(idx["front_point"], [1])
    np.testing.assert_array_equal(f, [5000.0])


def test_slope_at_the_longer_point_of_each_pair(rec):
    idx, v = _scalars(rec, "/front/slope", "cycle_time,front_point")
    np.testing.assert_array_equal(idx["front_point"], [1, 2])
    np.testing.assert_array_equal(v, [s["df_dt"] for s in SLOPES])


def test_sweep_on_the_cap_timeline(rec):
    idx, best = _scalars(rec, "/sweep/best_f", "cap")
    np.testing.assert_array_equal(idx["cap"], time_nanos([4.5, 5.0, 6.0]))
    np.testing.assert_array_equal(best, [6000.0, 5000.0, 4600.0])
    idx, tk = _scalars(rec, "/sweep/search_cycle_time", "cap")
    np.testing.assert_array_equal(idx["cap"], time_nanos([4.5, 5.0, 6.0]))  # the infeasible cap is left out
    np.testing.assert_array_equal(tk, [4.45, 4.95, 5.8])


def _static(rec, entity, component):
    (batch,) = rec[entity]["static"][-1:]
    return batch.column(component)[0].as_py()


def _rgb(color):
    return tuple(int(color) >> s & 0xFF for s in (24, 16, 8))


def test_the_front_chart(rec):
    # the front points as markers by verdict, labelled with their index: t_k to the right, f upwards
    by_color = {}
    for k in range(6):
        entity = f"/front/chart/trace/{k}/markers"
        if entity in rec:
            (color,) = _static(rec, entity, "Points2D:colors")
            labels = f"/front/chart/trace/{k}/labels"
            by_color[_rgb(color)] = (np.array(_static(rec, entity, "Points2D:positions")),
                                     _static(rec, labels, "Points2D:labels") if labels in rec else None)
    passed, labels_passed = by_color[GREEN]
    failed, labels_failed = by_color[RED]
    assert (labels_passed, labels_failed) == (["#0", "#2"], ["#1"])
    xy = np.array([passed[0], failed[0], passed[1]])  # front order 0, 1, 2
    assert np.all(np.diff(xy[:, 0]) > 0), "t_k increases to the right"
    assert np.all(np.diff(xy[:, 1]) < 0), "f decreases: the cheaper point is lower"
    # x is an affine image of t_k, y of f
    tk, f = [p.cycle_time for p in FRONT], [p.f for p in FRONT]
    np.testing.assert_allclose(np.polyval(np.polyfit(tk, xy[:, 0], 1), tk), xy[:, 0], atol=1e-5)
    np.testing.assert_allclose(np.polyval(np.polyfit(f, xy[:, 1], 1), f), xy[:, 1], atol=1e-5)
    names = _static(rec, "/front/chart/names", "Points2D:labels")
    assert names[0] == f"shortest cycle the velocity limits allow: {T_FAST:.3f} s"
    assert "front: cheapest cycle with t_k ≤ x" in names and "each cap's search" in names


def test_the_peak_chart_is_a_share_of_the_limit(rec):
    heights = []
    for i in range(3):
        (strip,) = _static(rec, f"/front/chart_peaks/trace/{i + 1}", "LineStrips2D:strips")
        heights.append([p[1] for p in strip])
    (limit,) = _static(rec, "/front/chart_peaks/trace/0", "LineStrips2D:strips")
    # peak_torque = LIMIT·(0.9 + 0.01·index): 90, 91, 92 % for every joint, below the 100 % line
    np.testing.assert_allclose(heights[0], heights[1], atol=1e-6)
    np.testing.assert_allclose(heights[0], heights[2], atol=1e-6)
    steps = np.diff(heights[0])
    np.testing.assert_allclose(steps, steps[0], rtol=1e-4)
    gap = (limit[0][1] - heights[0][-1]) / steps[0]  # 100 % is 8 steps of 1 % above 92 %
    np.testing.assert_allclose(gap, 8.0, rtol=1e-4)


def test_the_sweep_charts(rec):
    (diagonal,) = _static(rec, "/sweep/chart_cycle_time/trace/0", "LineStrips2D:strips")
    searches = np.array(_static(rec, "/sweep/chart_cycle_time/trace/1/markers", "Points2D:positions"))
    assert len(searches) == 3  # the infeasible and the skipped caps have no point
    # each search's t_k is at most its cap: every marker on or below the diagonal t_k = cap
    (a, b) = np.array(diagonal)
    line = a[1] + (searches[:, 0] - a[0]) * (b[1] - a[1]) / (b[0] - a[0])
    assert np.all(searches[:, 1] <= line + 1e-6)
    assert _static(rec, "/sweep/chart_f/note", "Points2D:labels") == [
        "no cycle found is admissible under caps ≤ 4.400 s, 1 cap(s) whose own search found none"]


def test_table(rec):
    (batch,) = rec["/front/table"]["static"][-1:]
    (text,) = batch.column("TextDocument:text")[0].as_py()
    front_rows = [line for line in text.split("## Sweep")[0].splitlines()
                  if line.startswith("| ") and line[2].isdigit()]
    assert len(front_rows) == 3
    assert front_rows[1].split("|")[-2].strip() == "FAILED"
    assert "- #1: required torque |M3| 30.1" in text  # the reasons below the table, not in a cell
    assert front_rows[0].split("|")[5].strip() == "–" and front_rows[1].split("|")[5].strip() == "-2222.2"
    sweep = text.split("## Sweep")[1]
    assert "| 4.3000 | skipped | – |" in sweep and "| 4.4000 | no feasible cycle | – |" in sweep
    assert "| 5.0000 | f 5100.00, t_k 4.9500 s | #1 |" in sweep


def test_empty_front(tmp_path):
    rows = ROWS[:2]
    rec = _read(write_front_recording(tmp_path / "r.rrd", SC, [], rows, [], T_FAST))
    assert "/front/table" in rec
    assert _static(rec, "/front/chart/note", "Points2D:labels") == ["no search found a feasible cycle"]
    # no series, and no chart of the front points
    assert {e for e in rec if e.startswith("/front/") and not e.startswith("/front/chart/")} == {
        "/front/table", "/front/chart"}
    assert not any(e.startswith("/sweep/") and not e.startswith("/sweep/chart") for e in rec)


def test_errors_leave_no_file(tmp_path, monkeypatch):
    import workcycle.sim.recording.front

    with pytest.raises(FileNotFoundError):
        write_front_recording(tmp_path / "missing" / "r.rrd", SC, FRONT, ROWS, SLOPES, T_FAST)

    def boom(rec, rows):
        raise RuntimeError("boom")

    monkeypatch.setattr(workcycle.sim.recording.front, "_log_sweep", boom)
    with pytest.raises(RuntimeError, match="boom"):
        write_front_recording(tmp_path / "r.rrd", SC, FRONT, ROWS, SLOPES, T_FAST)
    assert list(tmp_path.iterdir()) == []
