"""Building blocks shared by the Rerun recordings of workcycle.

Both recordings, the run's (:mod:`workcycle.sim.recording.run`) and the cost-time front's
(:mod:`workcycle.sim.recording.front`), are written with these helpers: their application ids,
one way to put seconds on a duration timeline, one way to log a whole scalar series with its
style, one time-series view, the panels' default state and one ``.rrd`` writer that leaves the
file whole or not at all. Their colours are :mod:`workcycle.sim.recording.palette`'s; their static charts
:mod:`workcycle.sim.recording.chart`'s.

**Application ids.** The viewer keeps one blueprint per application id: recordings of one id
opened together (``rerun a.rrd b.rrd``, or one after the other in one viewer) all get the layout
of the last one loaded. So each kind of recording has its own id, and a layout depends on nothing
but its id: :func:`run_application_id` (``workcycle-run-3-joints`` for the paper's arm: the run's
layout has a torque panel per joint) and :data:`FRONT_APPLICATION_ID` (``workcycle-pareto``).
No blueprint holds a number taken from the data (a range, a title with a value); the data's
numbers are in the series' names, the charts and the documents.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

__all__ = ["FRONT_APPLICATION_ID", "RUN_APPLICATION_ID", "duration_column", "log_series", "panels", "rrd_file",
           "run_application_id", "time_nanos", "time_series_view"]

#: The prefix of the application id of a run's recording (:func:`run_application_id`).
RUN_APPLICATION_ID = "workcycle-run"
#: The application id of the cost-time front's recording.
FRONT_APPLICATION_ID = "workcycle-pareto"


def run_application_id(n: int) -> str:
    """The application id of the recording of a run of an arm of n joints: ``workcycle-run-{n}-joints``."""
    if not (isinstance(n, int | np.integer) and n >= 1):
        raise ValueError(f"n: expected a number of joints >= 1, got {n!r}")
    return f"{RUN_APPLICATION_ID}-{int(n)}-joints"


def time_nanos(t) -> np.ndarray:
    """Times as Rerun stores them on a duration timeline.

    Args:
      t: (n,) times [s].
    Returns:
      (n,) int64 nanoseconds, rounded to the nearest (Rerun itself would truncate float
      seconds, which turns 0.003 s into 2 999 999 ns).
    """
    return np.rint(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def duration_column(timeline: str, t) -> rr.TimeColumn:
    """A duration timeline column.

    Args:
      timeline: the timeline's name (e.g. ``"time"``, ``"cycle_time"``).
      t: (n,) times [s], stored to the nearest nanosecond (:func:`time_nanos`).
    """
    return rr.TimeColumn(timeline, duration=time_nanos(t).astype("timedelta64[ns]"))


def log_series(rec: rr.RecordingStream, entity: str, indexes: Sequence[rr.TimeColumn], values,
               name: str, color: Sequence[int], *, width: float | None = None,
               marker_size: float | None = None) -> None:
    """Log a whole scalar series at once, with its static style.

    The style is a line (``width``) or markers (``marker_size``): give exactly one.

    Args:
      rec: the recording stream.
      entity: the entity path.
      indexes: the time columns of the n samples (one or more timelines).
      values: (n,) the scalars, in the series' unit.
      name: the series' name in the legend.
      color: its RGB colour, components 0-255.
      width: the line width [ui points].
      marker_size: the marker size [ui points].
    """
    if (width is None) == (marker_size is None):
        raise TypeError("log_series: give exactly one of width and marker_size")
    style = (rr.SeriesLines(names=name, colors=[color], widths=[width]) if marker_size is None
             else rr.SeriesPoints(names=name, colors=[color], marker_sizes=[marker_size]))
    rec.log(entity, style, static=True)
    rec.send_columns(entity, indexes=list(indexes),
                     columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))


def time_series_view(origin: str, name: str, contents: str | list[str] = "$origin/**", *,
                     legend: rrb.Corner2D | None = rrb.Corner2D.RightTop) -> rrb.TimeSeriesView:
    """A time-series view of the entities under ``origin`` (or those ``contents`` selects).

    Args:
      legend: the legend's corner, or None for no legend. Top right by default: the recordings
        keep the right end of each plot free for it (a reference line that runs on past the last
        sample, see :mod:`workcycle.sim.recording.run`).
    """
    plot_legend = (rrb.PlotLegend(visible=False) if legend is None
                   else rrb.PlotLegend(corner=legend, visible=True))
    return rrb.TimeSeriesView(origin=origin, contents=contents, name=name, plot_legend=plot_legend)


def panels(timeline: str) -> list:
    """The viewer's panels as a recording opens: the blueprint tree and the selection collapsed so
    that the views get the room, and the time panel collapsed to its one line (play, the
    timeline's name and the time) on ``timeline``."""
    return [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
            rrb.TimePanel(timeline=timeline, state="collapsed")]


@contextlib.contextmanager
def rrd_file(path: Path, blueprint: rrb.Blueprint, name: str, application_id: str,
             recording_id: str | None = None) -> Iterator[rr.RecordingStream]:
    """A recording stream saved to ``path`` with a default blueprint, whole or not at all.

    Args:
      path: the ``.rrd`` file; an existing file is replaced.
      blueprint: the default blueprint stored with the recording.
      name: the recording's name, shown by the viewer.
      application_id: the Rerun application id (the viewer's key for the blueprint).
      recording_id: the Rerun recording id; None lets Rerun draw a random one.
    Yields the stream. On leaving, the stream is disconnected (which writes the footer); if the
    body raised, the partial file is removed. Raises OSError if no file was written.
    """
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    ok = False
    try:
        rec.save(path, default_blueprint=blueprint)
        rec.send_recording_name(name)
        yield rec
        ok = True
    finally:
        rec.disconnect()
        if not ok:
            path.unlink(missing_ok=True)
    if not path.is_file() or path.stat().st_size == 0:
        raise OSError(f"recording: {str(path)!r} was not written")
