"""A Rerun recording of one run: the replayed cycle, the search that found it and its candidates.

:func:`write_recording` writes an ``.rrd`` file with a default blueprint, so that opening it
(``rerun recording.rrd``) shows the paper's figures without any setup, every panel populated: the
arm and the series of the cycle play on the ``time`` timeline, and the search's convergence and
the candidates are static charts (:mod:`workcycle.sim.recording.chart`) that show on any timeline.
Whole series are sent at once with ``send_columns``; nothing is logged step by step. The
application id is :func:`workcycle.sim.recording.helpers.run_application_id` (``workcycle-run-3-joints``
for the paper's arm), and the blueprint depends on nothing but the number of joints n, so that
recordings of one id opened together share a layout that fits each. The search's and the
candidates' part is :mod:`workcycle.sim.recording.search`.

**Timelines.**

* ``time``: simulated time, a duration timeline. Its values are the replay's step times
  ``replay.time`` rounded to the nearest nanosecond, Rerun's resolution. Sample j of a torque is
  the torque held from ``time[j]`` to ``time[j + 1]`` (see :class:`workcycle.sim.validate.replay.Replay`).
  The reference lines (limits, zero lines, the plan held at B) run on for :data:`GUTTER` of the
  replay's duration past its last step, so that each plot keeps a free band at its right end
  for its legend.
* ``iteration``, ``candidate``: the search's iteration number and the candidate's index (see
  :mod:`workcycle.sim.recording.search`).

**Entities.** These paths are stable; tests and users rely on them. ``j{i}`` is joint i = 1 .. n,
for an arm of n joints (3 for the paper's arm); n is the scenario's ``problem.n``.

Joints, Fig. 6 (on ``time``, Scalars):

* ``joints/q/planned/j{i}``, ``joints/q/simulated/j{i}``: angle [rad] (``q_plan``, ``q_sim``).
* ``joints/qd/planned/j{i}``, ``joints/qd/simulated/j{i}``: velocity [rad/s] (``qd_plan``, ``qd_sim``).
* ``joints/q/hold/j{i}``, ``joints/qd/hold/j{i}``: the plan's last value held over the gutter
  (two samples, from the last step time on).

Torques, Fig. 7 (on ``time``, Scalars), all [N·m]:

* ``torque/j{i}/analytic``: the analytic feed-forward ``tau_ff``.
* ``torque/j{i}/commanded``: ``tau_cmd``, before the drive's clamp.
* ``torque/j{i}/applied``: ``tau_applied``, what the motors applied.
* ``torque/j{i}/required``: ``tau_required``, MuJoCo's inverse dynamics of the plant along the plan.
* ``torque/j{i}/limit/upper``, ``torque/j{i}/limit/lower``: +M_max and -M_max as lines, two
  samples each, at the first step time and at the end of the gutter.
* ``torque_margin/j{i}``: the margin to the limit, M_max - |tau_required| [N·m]; ``torque_margin/zero``.
* ``torque_difference/j{i}``: tau_applied - tau_ff [mN·m], the feedback and the clamp (the
  quantity of the torque-deviation check); ``torque_difference/zero``. (Required against
  analytic is not drawn: tau_ff is sampled mid-step and tau_required at the step times, so their
  difference is mostly that half step, where the jerk switches.)

Tracking (on ``time``, Scalars):

* ``tracking/q_error/j{i}``: ``q_sim - q_plan`` [µrad]; ``tracking/q_error/zero``.
* ``tracking/ee_error``: ``|ee_sim - ee_plan|`` [µm].

The series' names (their legend entries) carry the numbers a reader looks for: the peak of the
required torque, the smallest margin and when, the largest difference and tracking error.

3D view, Fig. 8 (``world`` is the base frame, z up, [m]):

* ``world/arm/links``: LineStrips3D on ``time``, one strip per frame through the m points of the
  arm's skeleton at ``q_sim`` (:func:`workcycle.optimizer.arm.backend.skeleton`, base to end effector: the
  base, joint 2, joint 3 and the end effector of the paper's arm, m = 4; the base, each body
  frame's origin and the site of a chain, m = n + 2), one frame every :data:`ARM_FRAME_PERIOD`
  and at the last step.
* ``world/arm/joints``: Points3D on ``time``, the same m points per frame.
* ``world/path/planned``, ``world/path/simulated``: static LineStrips3D, the end-effector path
  (``ee_plan``, ``ee_sim``).
* ``world/path/joint{n}``: static LineStrips3D, the simulated path of joint n, the skeleton's last
  point before the end effector: ``world/path/joint3``, the elbow, for the paper's arm (its joint
  2 does not move; it is the top of the column), the last body frame's origin for a chain.
* ``world/points/A``, ``world/points/B``: static Points3D, the end effector at the task's start and
  end configurations, labelled ``A (start)`` and ``B (end)``; ``world/poses/A``, ``world/poses/B``:
  the arm's skeleton there (thin lines).
* ``world/labels``: static Points3D naming the paths, each on its path.
* ``world/scale``: a scale bar on the floor under the middle of the end-effector path, along x
  (LineStrips3D, its length as its label);
  ``world/axes``: the base frame's x, y and z axes (Arrows3D).
* ``world/margin``: static Points3D, invisible: the corners of the scene's box widened by
  :data:`workcycle.sim.recording.scene.MARGIN`, so that the view frames the labels of A and B whole.

Search and candidates: see :mod:`workcycle.sim.recording.search` (``search/...``, ``candidates/...``).

* ``summary``: static TextDocument (markdown) of the replayed cycle
  (:func:`workcycle.sim.recording.text.summary_markdown`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from workcycle.optimizer.arm import backend as arm_model
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.optimizer.search.swarm import IterLog
from workcycle.sim.recording.cycle import cycle_tab, log_cycle, stop_labels
from workcycle.sim.recording.helpers import duration_column, log_series, panels, rrd_file, run_application_id
from workcycle.sim.recording.helpers import time_series_view as ts
from workcycle.sim.recording.palette import BLUE, GREY, ORANGE, PURPLE, RED, joint_color, lighter
from workcycle.sim.recording.robust import log_robustness, robustness_tab
from workcycle.sim.recording.scene import log_margin, log_scale
from workcycle.sim.recording.search import check_candidates, log_candidates, log_search, search_tabs
from workcycle.sim.recording.text import summary_markdown

__all__ = ["write_recording", "arm_frame_indices", "ARM_FRAME_PERIOD", "GUTTER", "joint_keys"]

# The 3D arm is logged once per this period of simulated time [s]: 100 frames per second of
# cycle, smooth in the viewer and a small fraction of the samples at a 1 ms step.
ARM_FRAME_PERIOD = 0.010

#: Share of the replay's duration that the reference lines run on past its last step: the free
#: band at the right of each plot, where the legend sits (top right) without covering data.
GUTTER = 0.35

# The 3D view's grid spacing [m] (the view's name says it; the scale bar gives a length too).
_GRID_SPACING = 0.5


def joint_keys(n: int) -> tuple[str, ...]:
    """The joints' names in entity paths: ``("j1", ..., "jn")``."""
    return tuple(f"j{i + 1}" for i in range(n))


# Colours (RGB) on the viewer's dark background.
_ANALYTIC_COLOR, _REQUIRED_COLOR, _LIMIT_COLOR, _ZERO_COLOR = BLUE, PURPLE, RED, GREY
_PLANNED_COLOR = (150, 150, 150)
_SIMULATED_COLOR = (90, 170, 240)  # the palette's blue, lightened for contrast on black
_ELBOW_COLOR = ORANGE
_ARM_COLOR = (215, 215, 215)
_POSE_COLOR = (120, 120, 120)
_POINT_COLOR = (255, 90, 90)  # the palette's red, lightened: its label is legible on black

# Line widths in the time-series views [ui points]: planned lines wide and pale under the thin
# simulated ones, which they would otherwise hide (the two agree closely).
_WIDTH_PLANNED, _WIDTH_SIMULATED, _WIDTH_LIMIT = 4.0, 1.5, 1.0

#: The required torque is said to lie on the analytic line when they differ by less than this
#: share of the limit: the plot spans about ±limit, so this is about the wide line's width.
_SAME_LINE = 0.01

# Units of the small quantities: tracking errors in µrad and µm, torque differences in mN·m, so
# that their tick labels read 0.1, 0.2 rather than 0.000 0001.
_MICRO, _MILLI = 1e6, 1e3

# Radii in the 3D view: the arm's links and joints in metres for an arm of the paper's size,
# scaled with the size of the scene (:func:`_scene_scale`); the paths, poses, points A and B and the
# labels' anchors in ui points (negative radii), the same on screen for any arm.
_R_LINK, _R_JOINT = 0.02, 0.035
_R_PLANNED, _R_PATH, _R_POSE, _R_POINT, _R_LABEL = -2.5, -1.2, -1.0, -8.0, -0.5
# The paper's arm's scene is about this large [m] (the largest side of the paths' bounding box).
_PAPER_SCENE = 2.4
# Where on each path its name sits: the share of the path's samples before it.
_LABEL_AT_PLANNED, _LABEL_AT_JOINT = 0.3, 0.65


def _check_replay(replay, n: int) -> None:
    """Reject a replay whose arrays do not fit an arm of n joints."""
    samples = len(replay.time)
    if samples < 2:
        raise ValueError(f"replay: needs at least 2 samples, got {samples}")
    if np.shape(replay.torque_limit) != (n,):
        raise ValueError(f"replay.torque_limit: expected shape ({n},), got {np.shape(replay.torque_limit)}")
    for name, width in (("q_plan", n), ("qd_plan", n), ("q_sim", n), ("qd_sim", n), ("tau_ff", n), ("tau_cmd", n),
                        ("tau_applied", n), ("tau_required", n), ("ee_plan", 3), ("ee_sim", 3)):
        shape = np.shape(getattr(replay, name))
        if shape != (samples, width):
            raise ValueError(f"replay.{name}: expected shape ({samples}, {width}), got {shape}")


# -- blueprint --------------------------------------------------------------------------------
def _blueprint(n: int, robust: bool = False, cycle: bool = False) -> rrb.Blueprint:
    """The layout of a run of n joints; it depends on n alone, on whether a box of plants was
    replayed (its "Robustness" tab; see the module docstring) and on whether the run is a cycle
    of moves (its "Cycle" tab)."""
    keys = joint_keys(n)
    joints = rrb.Vertical(
        ts("joints/q", "Joint angles q_i [rad]: planned (wide, pale) and simulated (thin)"),
        ts("joints/qd", "Joint velocities q̇_i [rad/s]: planned (wide, pale) and simulated (thin)"),
        name="Joints (Fig. 6)")
    per_joint = [ts(f"torque/{j}", f"Joint {i + 1} torque M{i + 1} [N·m]",
                    contents=["$origin/analytic", "$origin/required", "$origin/limit/**"])
                 for i, j in enumerate(keys)]
    torques = (rrb.Vertical(*per_joint, name="Torques (Fig. 7)") if n <= 3 else
               rrb.Grid(*per_joint, grid_columns=2, name="Torques (Fig. 7)"))
    margins = rrb.Vertical(
        ts("torque_margin", "Margin to the limit, M_max − |M required| [N·m] (0: at the limit)"),
        ts("torque_difference", "Applied − analytic torque [mN·m]: the feedback and the clamp"),
        name="Torque margins")
    tracking = rrb.Vertical(ts("tracking/q_error", "Tracking error q_sim − q_plan [µrad]"),
                            ts("tracking", "End-effector error |ee_sim − ee_plan| [µm]",
                               contents=["$origin/ee_error", "$origin/q_error/zero"], legend=None),
                            name="Tracking error")
    arm = rrb.Spatial3DView(origin="world", name=f"Arm (Fig. 8): paths of the end effector and joint {n}; "
                                                 f"grid {_GRID_SPACING:g} m",
                            line_grid=rrb.LineGrid3D(visible=True, spacing=_GRID_SPACING, color=(70, 70, 70)))
    left = rrb.Vertical(arm, rrb.TextDocumentView(origin="summary", name="Summary"), row_shares=[3, 1])
    extra = ((cycle_tab(),) if cycle else ()) + ((robustness_tab(n),) if robust else ())
    right = rrb.Tabs(joints, torques, margins, tracking, *extra, *search_tabs(), active_tab=0)
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[2, 3]), *panels("time"))


# -- content ----------------------------------------------------------------------------------
def _gutter_end(time) -> float:
    """The end of the reference lines [s]: past the last step by :data:`GUTTER` of the duration."""
    return float(time[-1] + GUTTER * (time[-1] - time[0]))


def _reference(rec, entity: str, time, value: float, name: str, color, width=_WIDTH_LIMIT, start=None) -> None:
    """A constant line from ``start`` (the first step time) to the end of the gutter."""
    ends = duration_column("time", [time[0] if start is None else start, _gutter_end(time)])
    log_series(rec, entity, [ends], [value] * 2, name, color, width=width)


def _log_joints(rec, t, time, replay) -> None:
    for kind, plan, sim, unit in (("q", replay.q_plan, replay.q_sim, "rad"),
                                  ("qd", replay.qd_plan, replay.qd_sim, "rad/s")):
        plan, sim = np.asarray(plan), np.asarray(sim)
        for i, j in enumerate(joint_keys(plan.shape[1])):
            c, name = joint_color(i), f"{'q' if kind == 'q' else 'q̇'}{i + 1} [{unit}]"
            # planned, simulated and the hold share a name: one legend entry per joint
            log_series(rec, f"joints/{kind}/planned/{j}", [t], plan[:, i], name, lighter(c), width=_WIDTH_PLANNED)
            log_series(rec, f"joints/{kind}/simulated/{j}", [t], sim[:, i], name, c, width=_WIDTH_SIMULATED)
            _reference(rec, f"joints/{kind}/hold/{j}", time, float(plan[-1, i]), name, lighter(c),
                       width=_WIDTH_PLANNED, start=time[-1])


def _peak(values, time) -> tuple[float, float]:
    k = int(np.argmax(np.abs(values)))
    return float(values[k]), float(time[k])


def _log_torques(rec, t, time, replay) -> None:
    limit = np.asarray(replay.torque_limit, dtype=float)
    arrays = {"analytic": replay.tau_ff, "commanded": replay.tau_cmd, "applied": replay.tau_applied,
              "required": replay.tau_required}
    arrays = {k: np.asarray(a, dtype=float) for k, a in arrays.items()}
    widths = {"analytic": _WIDTH_PLANNED, "commanded": _WIDTH_SIMULATED, "applied": _WIDTH_SIMULATED,
              "required": _WIDTH_SIMULATED}
    colors = {"analytic": lighter(_ANALYTIC_COLOR, 0.3), "commanded": ORANGE, "applied": BLUE,
              "required": _REQUIRED_COLOR}
    for i, j in enumerate(joint_keys(len(limit))):
        peak = float(np.max(np.abs(arrays["required"][:, i])))
        gap = float(np.max(np.abs(arrays["required"][:, i] - arrays["analytic"][:, i])))
        # the required torque usually lies on the analytic one: the legend says so, as the
        # thin line drawn over the wide one is all that shows of the two
        names = {"analytic": "analytic (plan), wide", "commanded": "commanded", "applied": "applied",
                 "required": f"required, thin: peak {peak:.4g}" + (f"; on the analytic line (within {gap:.2g})"
                                                                  if gap < _SAME_LINE * limit[i] else "")}
        for kind, a in arrays.items():
            log_series(rec, f"torque/{j}/{kind}", [t], a[:, i], names[kind], colors[kind], width=widths[kind])
        for side, sign in (("upper", 1.0), ("lower", -1.0)):
            _reference(rec, f"torque/{j}/limit/{side}", time, sign * limit[i], f"limit ±{limit[i]:g}", _LIMIT_COLOR)
        margin = limit[i] - np.abs(arrays["required"][:, i])
        k = int(np.argmin(margin))
        log_series(rec, f"torque_margin/{j}", [t], margin, f"M{i + 1}: min {margin[k]:.4g} at {time[k]:.3f} s",
                   joint_color(i), width=_WIDTH_SIMULATED)
        d = (arrays["applied"][:, i] - arrays["analytic"][:, i]) * _MILLI
        big, when = _peak(d, time)
        log_series(rec, f"torque_difference/{j}", [t], d, f"M{i + 1}: max |Δ| {abs(big):.3g} at {when:.3f} s",
                   joint_color(i), width=_WIDTH_SIMULATED)
    _reference(rec, "torque_margin/zero", time, 0.0, "0: at the limit", _LIMIT_COLOR)
    _reference(rec, "torque_difference/zero", time, 0.0, "0", _ZERO_COLOR)


def _log_tracking(rec, t, time, replay) -> None:
    err = (np.asarray(replay.q_sim) - np.asarray(replay.q_plan)) * _MICRO
    for i, j in enumerate(joint_keys(err.shape[1])):
        big, when = _peak(err[:, i], time)
        log_series(rec, f"tracking/q_error/{j}", [t], err[:, i], f"q{i + 1}: max |e| {abs(big):.3g} at {when:.3f} s",
                   joint_color(i), width=_WIDTH_SIMULATED)
    _reference(rec, "tracking/q_error/zero", time, 0.0, "0", _ZERO_COLOR)
    ee = np.linalg.norm(np.asarray(replay.ee_sim) - np.asarray(replay.ee_plan), axis=1) * _MICRO
    log_series(rec, "tracking/ee_error", [t], ee, "|ee sim − plan| [µm]", _SIMULATED_COLOR, width=_WIDTH_SIMULATED)


def arm_frame_indices(time, period: float = ARM_FRAME_PERIOD) -> np.ndarray:
    """Indices of the samples logged as frames of the 3D arm.

    Args:
      time: (n,) step times [s], increasing from time[0].
      period: time between frames [s].
    Returns:
      The first sample at or after each multiple of period, and the last sample.
    """
    time = np.asarray(time, dtype=float)
    marks = time[0] + period * np.arange(int(math.floor((time[-1] - time[0]) / period)) + 1)
    # Round-off of j·dt must not push a sample that is on a mark past it.
    idx = np.searchsorted(time, marks - 1e-9 * period, side="left")
    idx = np.unique(np.append(idx[idx < len(time)], len(time) - 1))
    return idx


def _finite_rows(points: np.ndarray) -> np.ndarray:
    """The points (m, 3) [m] whose coordinates are all finite: a replay that diverged holds NaN
    from the step it was stopped at (:mod:`workcycle.sim.validate.replay`)."""
    return points[np.all(np.isfinite(points), axis=-1)]


def _scene_scale(points: np.ndarray) -> float:
    """The scene's size against the paper's arm's: points (m, 3) [m], of which the finite ones
    count -> a factor for the arm's radii."""
    return float(np.clip(np.max(np.ptp(_finite_rows(points), axis=0)) / _PAPER_SCENE, 0.1, 10.0))


def _log_world(rec, time, scenario, replay) -> None:
    arm = scenario.problem.arm
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    idx = arm_frame_indices(time)
    pts = arm_model.skeleton(np.asarray(replay.q_sim)[idx], arm)  # (k, m, 3)
    frames = duration_column("time", np.asarray(time)[idx])
    planned, simulated = np.asarray(replay.ee_plan), np.asarray(replay.ee_sim)
    scale = _scene_scale(np.concatenate([planned, pts.reshape(-1, 3)]))
    rec.log("world/arm/links", rr.LineStrips3D.from_fields(radii=[_R_LINK * scale], colors=[_ARM_COLOR]),
            static=True)
    rec.send_columns("world/arm/links", indexes=[frames], columns=rr.LineStrips3D.columns(strips=pts))
    rec.log("world/arm/joints", rr.Points3D.from_fields(radii=[_R_JOINT * scale], colors=[ORANGE]), static=True)
    m = pts.shape[1]
    rec.send_columns("world/arm/joints", indexes=[frames],
                     columns=rr.Points3D.columns(positions=pts.reshape(-1, 3)).partition(np.full(len(idx), m)))
    rec.log("world/path/planned", rr.LineStrips3D([planned], radii=[_R_PLANNED], colors=[_PLANNED_COLOR]),
            static=True)
    rec.log("world/path/simulated", rr.LineStrips3D([simulated], radii=[_R_PATH], colors=[_SIMULATED_COLOR]),
            static=True)
    n = scenario.problem.n
    last_joint = arm_model.skeleton(np.asarray(replay.q_sim), arm)[:, -2, :]  # the elbow of the paper's arm
    rec.log(f"world/path/joint{n}", rr.LineStrips3D([last_joint], radii=[_R_PATH], colors=[_ELBOW_COLOR]),
            static=True)
    at = [int(_LABEL_AT_PLANNED * (len(planned) - 1)), int(_LABEL_AT_JOINT * (len(last_joint) - 1))]
    rec.log("world/labels", rr.Points3D(
        [planned[at[0]], last_joint[at[1]]], radii=[_R_LABEL], colors=[(200, 220, 240), lighter(_ELBOW_COLOR, 0.3)],
        labels=["end-effector path: planned (grey), simulated (blue)", f"path of joint {n}, simulated"],
        show_labels=True), static=True)
    for name, q, text in stop_labels(scenario):
        rec.log(f"world/points/{name}", rr.Points3D([arm_model.end_effector(q, arm)], radii=[_R_POINT],
                                                    colors=[_POINT_COLOR], labels=[text], show_labels=True),
                static=True)
        rec.log(f"world/poses/{name}", rr.LineStrips3D([arm_model.skeleton(np.asarray(q, dtype=float), arm)],
                                                       radii=[_R_POSE], colors=[_POSE_COLOR]), static=True)
    scene = np.concatenate([planned, last_joint, pts.reshape(-1, 3)])
    log_scale(rec, scene, planned)
    log_margin(rec, scene)


def write_recording(path, scenario: Scenario, replay, history: Sequence[IterLog],
                    candidates: Sequence[Mapping], *, recording_id: str | None = None, robust=None) -> Path:
    """Write a Rerun recording of a replayed cycle, its search and its candidates.

    The entities and timelines are listed in the module docstring. The file holds a default
    blueprint that lays them out as the paper's Figs. 6-8, the torques' margins, the tracking
    error, the search's convergence and the candidates' verdicts.

    Args:
      path: the ``.rrd`` file to write; its folder must exist. An existing file is replaced.
      scenario: the scenario the cycle belongs to (``problem``: arm, n, shape_free, q_start, q_end;
        name, description).
      replay: a :class:`workcycle.sim.validate.replay.Replay` (or an object with the same attributes) of the
        scenario's n joints: ``time`` (T,) [s], ``q_plan``/``q_sim`` (T, n) [rad], ``qd_plan``/``qd_sim``
        (T, n) [rad/s], ``tau_ff``/``tau_cmd``/``tau_applied``/``tau_required`` (T, n) [N·m],
        ``ee_plan``/``ee_sim`` (T, 3) [m], ``torque_limit`` (n,) [N·m], ``cycle_time`` [s], ``x`` (d,),
        d = 2n or 4n with a free shape [rad/s, s].
      history: the search's IterLog entries, in order (may be empty).
      candidates: dicts with ``index`` (int), ``x`` (2n,) or (4n,) [rad/s, s], ``f``, ``cycle_time`` [s],
        ``feasible`` (bool, the analytic verdict), ``passed`` (bool, the replay's verdict) and
        ``reasons`` (list of str).
      recording_id: the Rerun recording id; None lets Rerun draw a random one.
      robust: the :class:`workcycle.sim.analysis.robustness.RobustnessReport` of the cycle's plants, for a
        scenario with [uncertainty]: a "Robustness" tab shows the box's worst-case torque against
        the limits and each plant's verdict (the layout's application id ends in ``-robust``).
    Returns:
      The path written.
    Raises:
      ValueError: the replay's arrays or a candidate are malformed.
      FileNotFoundError: the folder of path does not exist.
      OSError: the file was not written.
    On any error the partial file is removed.
    """
    path = Path(path)
    n, shape_free = scenario.problem.n, scenario.problem.shape_free
    _check_replay(replay, n)
    names = scenario.problem.x_names
    cands = check_candidates(candidates, n, names)
    history = list(history)
    if not path.parent.is_dir():
        raise FileNotFoundError(f"recording: no such folder {str(path.parent)!r}")
    time = np.asarray(replay.time, dtype=float)
    app = run_application_id(n) + ("-robust" if robust is not None else "")
    cycle = bool(getattr(replay, "segments", ()))  # a cycle of moves (a replay of one move may lack the field)
    layout = _blueprint(n, robust is not None, cycle)
    with rrd_file(path, layout, f"{scenario.name}: t_k {replay.cycle_time:.3f} s", app, recording_id) as rec:
        t = duration_column("time", time)
        _log_joints(rec, t, time, replay)
        _log_torques(rec, t, time, replay)
        _log_tracking(rec, t, time, replay)
        _log_world(rec, time, scenario, replay)
        log_search(rec, history, n, shape_free, names)
        log_candidates(rec, cands, replay, n, shape_free, names)
        if cycle:
            log_cycle(rec, scenario, replay)
        if robust is not None:
            log_robustness(rec, scenario, replay, robust)
        rec.log("summary", rr.TextDocument(summary_markdown(scenario, replay, history, cands),
                                           media_type=rr.MediaType.MARKDOWN), static=True)
    return path
