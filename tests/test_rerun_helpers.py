"""The building blocks shared by the Rerun recordings, and their palette."""

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from workcycle.sim import rerun_helpers
from workcycle.sim.palette import BLUE, LIGHTEN, lighter
from workcycle.sim.rerun_helpers import APPLICATION_ID, duration_column, log_series, rrd_file, time_nanos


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


def test_log_series_needs_one_style(tmp_path):
    with rrd_file(tmp_path / "r.rrd", rrb.Blueprint(), "style") as rec:
        t = [duration_column("time", [0.0, 1.0])]
        for kw in ({}, {"width": 1.0, "marker_size": 2.0}):
            with pytest.raises(TypeError, match="exactly one"):
                log_series(rec, "s", t, [1.0, 2.0], "s", (0, 0, 0), **kw)


def test_rrd_file_round_trip(tmp_path):
    path = tmp_path / "r.rrd"
    blueprint = rrb.Blueprint(rerun_helpers.time_series_view("a", "A"))
    with rrd_file(path, blueprint, "round trip", recording_id="helpers") as rec:
        log_series(rec, "a/line", [duration_column("time", [0.0, 0.003, 0.5])], [1.0, 2.0, 3.0], "line",
                   (1, 2, 3), width=1.5)
        log_series(rec, "a/points", [rr.TimeColumn("step", sequence=[4, 5])], [7.0, 8.0], "points",
                   (4, 5, 6), marker_size=4.0)
    reader = RrdReader(path)
    (recording,) = reader.recordings()
    assert (recording.application_id, recording.recording_id) == (APPLICATION_ID, "helpers")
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


def test_rrd_file_removes_a_partial_file(tmp_path):
    path = tmp_path / "r.rrd"
    with pytest.raises(RuntimeError, match="boom"), rrd_file(path, rrb.Blueprint(), "partial"):
        assert path.exists()  # the file is open by now
        raise RuntimeError("boom")
    assert not path.exists()
