"""The building blocks shared by the Rerun recordings: helpers, static charts, palette."""

import re

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from workcycle.sim.recording import helpers as rerun_helpers
from workcycle.sim.recording.chart import HEIGHT, WIDTH, Trace, chart_view, log_chart, log_ticks, nice_ticks, tick_label
from workcycle.sim.recording.helpers import (
    FRONT_APPLICATION_ID,
    duration_column,
    log_series,
    panels,
    rrd_file,
    run_application_id,
    time_nanos,
)
from workcycle.sim.recording.palette import BLUE, LIGHTEN, lighter

# A tick label is rounded to the digits its step needs: it agrees with the position it sits at
# to a small share of the step (and 2D positions are float32).
TICK_AGREEMENT = 1e-3


def test_time_nanos_rounds_to_the_nearest():
    below = np.nextafter(0.003, 0.0)  # a step time a hair under 3 ms, as round-off of j·dt gives
    assert int(below * 1e9) == 2_999_999, "truncation would lose a nanosecond"
    np.testing.assert_array_equal(time_nanos([0.0, below, 0.003, 1.5, 6.1167928234]),
                                  [0, 3_000_000, 3_000_000, 1_500_000_000, 6_116_792_823])
    assert time_nanos([0.003]).dtype == np.int64


def test_lighter():
    assert lighter((0, 0, 0), 0.0) == (0, 0, 0)
    assert lighter((10, 20, 30), 1.0) == (255, 255, 255)
    assert LIGHTEN == 0.55 and lighter(BLUE) == (154, 194, 221)  # 31 + 224·0.55 = 154.2, ...
    assert lighter((0, 100, 255), 0.5) == (128, 178, 255)


def test_application_ids_are_one_per_kind_of_layout():
    # the viewer keys a blueprint by application id: a run of 3 joints, of 6, and a front each
    # need their own
    ids = {run_application_id(3), run_application_id(6), FRONT_APPLICATION_ID}
    assert ids == {"workcycle-run-3-joints", "workcycle-run-6-joints", "workcycle-pareto"}
    for bad in (0, -1, 2.5, "3"):
        with pytest.raises(ValueError, match="n: expected a number of joints"):
            run_application_id(bad)


def test_log_series_needs_one_style(tmp_path):
    with rrd_file(tmp_path / "r.rrd", rrb.Blueprint(), "style", "test") as rec:
        t = [duration_column("time", [0.0, 1.0])]
        for kw in ({}, {"width": 1.0, "marker_size": 2.0}):
            with pytest.raises(TypeError, match="exactly one"):
                log_series(rec, "s", t, [1.0, 2.0], "s", (0, 0, 0), **kw)


def _blueprint_batches(path):
    reader = RrdReader(path)
    (store,) = reader.blueprints()
    return {chunk.entity_path: chunk.to_record_batch() for chunk in reader.stream(store=store).to_chunks()}


def test_rrd_file_round_trip(tmp_path):
    path = tmp_path / "r.rrd"
    blueprint = rrb.Blueprint(rerun_helpers.time_series_view("a", "A"), *panels("step"))
    with rrd_file(path, blueprint, "round trip", "test-app", recording_id="helpers") as rec:
        log_series(rec, "a/line", [duration_column("time", [0.0, 0.003, 0.5])], [1.0, 2.0, 3.0], "line",
                   (1, 2, 3), width=1.5)
        log_series(rec, "a/points", [rr.TimeColumn("step", sequence=[4, 5])], [7.0, 8.0], "points",
                   (4, 5, 6), marker_size=4.0)
    reader = RrdReader(path)
    (recording,) = reader.recordings()
    assert (recording.application_id, recording.recording_id) == ("test-app", "helpers")
    assert len(reader.blueprints()) == 1
    batches = {}
    for chunk in reader.stream().to_chunks():
        batches.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    (line,) = [b for b in batches["/a/line"] if "time" in b.schema.names]
    np.testing.assert_array_equal(line.column("time").cast(pa.int64()).to_numpy(), [0, 3_000_000, 500_000_000])
    np.testing.assert_array_equal(pc.list_flatten(line.column("Scalars:scalars")).to_numpy(), [1.0, 2.0, 3.0])
    styles = [b for b in batches["/a/line"] if "SeriesLines:widths" in b.schema.names]
    assert styles[0].column("SeriesLines:widths")[0].as_py() == [1.5]
    (points,) = [b for b in batches["/a/points"] if "step" in b.schema.names]
    np.testing.assert_array_equal(points.column("step").to_numpy(), [4, 5])
    styles = [b for b in batches["/a/points"] if "SeriesPoints:marker_sizes" in b.schema.names]
    assert styles[0].column("SeriesPoints:marker_sizes")[0].as_py() == [4.0]


def test_panels_open_collapsed(tmp_path):
    path = tmp_path / "r.rrd"
    with rrd_file(path, rrb.Blueprint(rrb.TextDocumentView(origin="a"), *panels("cap")), "panels", "test"):
        pass
    bp = _blueprint_batches(path)
    collapsed = int(rrb.PanelState.Collapsed.value)
    for panel in ("/blueprint_panel", "/selection_panel"):
        assert bp[panel].column("PanelBlueprint:state").to_pylist() == [[collapsed]], panel
    assert bp["/time_panel"].column("TimePanelBlueprint:state").to_pylist() == [[collapsed]]
    assert bp["/time_panel"].column("TimePanelBlueprint:timeline").to_pylist() == [["cap"]]


def test_rrd_file_removes_a_partial_file(tmp_path):
    path = tmp_path / "r.rrd"
    with pytest.raises(RuntimeError, match="boom"), rrd_file(path, rrb.Blueprint(), "partial", "test"):
        assert path.exists()  # the file is open by now
        raise RuntimeError("boom")
    assert not path.exists()


# -- static charts -------------------------------------------------------------------------------
@pytest.mark.parametrize("lo, hi", [(0.0, 1.0), (4480.0, 5650.0), (-0.31, 0.27), (2e-7, 9e-7), (3.61, 4.39)])
def test_nice_ticks(lo, hi):
    ticks = nice_ticks(lo, hi)
    step = np.diff(ticks)
    assert 3 <= len(ticks) <= 11 and np.all(ticks >= lo - 1e-12) and np.all(ticks <= hi + 1e-12)
    np.testing.assert_allclose(step, step[0], rtol=1e-9)
    mantissa = step[0] / 10.0 ** np.floor(np.log10(step[0]))
    assert min(abs(mantissa - m) for m in (1, 2, 5, 10)) < 1e-9, step[0]
    np.testing.assert_allclose(ticks / step[0], np.round(ticks / step[0]), atol=1e-9)  # multiples of the step


def test_log_ticks_are_decades_thinned_to_seven():
    np.testing.assert_array_equal(log_ticks(-3.2, 2.9), [-3, -2, -1, 0, 1, 2])
    thinned = log_ticks(-7.4, 3.1)  # 11 decades: every other one
    np.testing.assert_array_equal(thinned, [-7, -5, -3, -1, 1, 3])


@pytest.mark.parametrize("v, step, log, text", [
    (2e-7, 1e-7, False, "2e-07"),  # an exponent, not 0.0000002
    (0.25, 0.05, False, "0.25"), (4600.0, 200.0, False, "4600"), (0.0, 0.1, False, "0"),
    (0.0002, 0.0001, False, "0.0002"), (4510.16, 0.01, False, "4510.16"),  # the digits the step needs
    (4510.1600001, 1e-7, False, "4510.1600001"), (1.5e6, 5e5, False, "1.5e+06"),
    (-6.0, 1.0, True, "1e-6"), (-2.0, 1.0, True, "0.01"), (2.0, 1.0, True, "100"), (5.0, 1.0, True, "1e5")])
def test_tick_label(v, step, log, text):
    assert tick_label(v, step, log) == text


def _chart(tmp_path, traces, **kw):
    path = tmp_path / "chart.rrd"
    with rrd_file(path, rrb.Blueprint(chart_view("c", "chart")), "chart", "test") as rec:
        log_chart(rec, "c", traces, x_name="x [s]", y_name="y [m]", **kw)
    out = {}
    for chunk in RrdReader(path).stream().to_chunks():
        out.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return out


def _column(batches, component):
    for b in batches:
        if component in b.schema.names:
            return b.column(component)[0].as_py()
    raise KeyError(component)


def _ticks(rec):
    """(position, label) of every tick label, split into x ticks (below the box) and y ticks."""
    xy = np.array(_column(rec["/c/ticks"], "Points2D:positions"))
    labels = _column(rec["/c/ticks"], "Points2D:labels")
    below = xy[:, 1] < 0
    return ([(p[0], s) for p, s in zip(xy[below], np.array(labels)[below], strict=True)],
            [(p[1], s) for p, s in zip(xy[~below], np.array(labels)[~below], strict=True)])


def _label_value(text, log):
    v = float(text)
    return np.log10(v) if log else v


@pytest.mark.parametrize("log_y", [False, True])
def test_chart_points_and_tick_labels_tell_the_same_numbers(tmp_path, log_y):
    x = np.linspace(3.0, 17.0, 8)
    y = np.geomspace(1e-4, 30.0, 8) if log_y else np.linspace(-2.5, 4.0, 8) ** 2
    rec = _chart(tmp_path, [Trace(x, y, "curve", BLUE, marker=3.0)], log_y=log_y)
    (strip,) = _column(rec["/c/trace/0"], "LineStrips2D:strips")
    strip = np.array(strip)
    assert np.all((strip >= 0) & (strip <= [WIDTH, HEIGHT])), "the data stays inside the box"
    # the scene positions are an affine image of (x, y) (of log10 y on a log axis) ...
    yy = np.log10(y) if log_y else y
    ax = np.polyfit(x, strip[:, 0], 1)
    ay = np.polyfit(yy, strip[:, 1], 1)
    np.testing.assert_allclose(np.polyval(ax, x), strip[:, 0], atol=1e-5)
    np.testing.assert_allclose(np.polyval(ay, yy), strip[:, 1], atol=1e-5)
    assert ax[0] > 0 and ay[0] > 0, "x grows to the right, y upwards"
    # ... and every tick label sits where its value is on that map
    x_ticks, y_ticks = _ticks(rec)
    assert len(x_ticks) >= 3 and len(y_ticks) >= 2
    for pos, text in x_ticks:
        assert abs(np.polyval(ax, _label_value(text, False)) - pos) < TICK_AGREEMENT * WIDTH, (pos, text)
    for pos, text in y_ticks:
        assert abs(np.polyval(ay, _label_value(text, log_y)) - pos) < TICK_AGREEMENT * HEIGHT, (pos, text)
    assert _column(rec["/c/axes"], "Points2D:labels") == ["x [s]", "y [m]" + (" (log scale)" if log_y else "")]


def test_values_round_off_apart_are_one_value(tmp_path):
    # 4510.16 twice, one a round-off away: the axis spans ±10 % around it, its ticks read apart
    rec = _chart(tmp_path, [Trace([1.0, 2.0], [4510.16, 4510.16 * (1 + 1e-12)], "f", BLUE)])
    _, y_ticks = _ticks(rec)
    values = [float(s) for _, s in y_ticks]
    assert len(set(values)) == len(values) >= 2
    assert min(values) >= 4510.16 * 0.9 - 1 and max(values) <= 4510.16 * 1.1 + 1


def test_a_log_chart_leaves_out_non_positive_values_and_splits_the_line(tmp_path):
    x = np.arange(6.0)
    rec = _chart(tmp_path, [Trace(x, [1.0, 10.0, 0.0, 100.0, 1000.0, -5.0], "y", BLUE)], log_y=True)
    strips = _column(rec["/c/trace/0"], "LineStrips2D:strips")
    assert [len(s) for s in strips] == [2, 2]


def test_chart_names_stand_apart(tmp_path):
    # three curves ending at the same point: their names are spread, one text line apart at least
    x = np.arange(5.0)
    traces = [Trace(x, np.full(5, 1.0), name, BLUE) for name in ("a", "b", "c")]
    rec = _chart(tmp_path, traces + [Trace(x, x, "", BLUE)], note="a note")
    xy = np.array(_column(rec["/c/names"], "Points2D:positions"))
    assert _column(rec["/c/names"], "Points2D:labels") == ["a", "b", "c"]  # the unnamed trace has none
    gaps = np.diff(np.sort(xy[:, 1]))
    assert np.all(gaps >= 0.07), gaps
    assert _column(rec["/c/note"], "Points2D:labels") == ["a note"]


def test_chart_point_labels_under_their_markers(tmp_path):
    rec = _chart(tmp_path, [Trace([1.0, 2.0, np.nan], [5.0, 4.0, 3.0], "", BLUE, width=0.0, marker=5.0,
                                  point_labels=["#0", "#1", "#2"])])
    assert "/c/trace/0" not in rec, "no line for a markers-only trace"
    markers = np.array(_column(rec["/c/trace/0/markers"], "Points2D:positions"))
    labels = np.array(_column(rec["/c/trace/0/labels"], "Points2D:positions"))
    assert _column(rec["/c/trace/0/labels"], "Points2D:labels") == ["#0", "#1"]  # the non-finite point is left out
    np.testing.assert_allclose(labels[:, 0], markers[:, 0])
    assert np.all(labels[:, 1] < markers[:, 1])


def test_chart_views_frame_the_same_box(tmp_path):
    # a blueprint of charts holds no number taken from the data: every chart view has the same bounds
    path = tmp_path / "b.rrd"
    with rrd_file(path, rrb.Blueprint(rrb.Horizontal(chart_view("a", "A"), chart_view("b", "B"))), "b", "test"):
        pass
    bounds = [b.column(n).to_pylist() for b in _blueprint_batches(path).values() for n in b.schema.names
              if re.search("VisualBounds2D", n)]
    assert len(bounds) == 2 and bounds[0] == bounds[1]
