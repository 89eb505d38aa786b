"""The outputs of an arm of n = 6 joints: the recording, the front's recording, the figures and the texts.

No 6-joint model is needed: the replay is fabricated ((T, 6) arrays, as a Replay of such an arm
holds), the scenario is a stub with ``problem.n = 6`` and no arm, and the arm's skeleton and end
effector (:mod:`workcycle.optimizer.arm.backend`) are replaced by a made-up chain of 6 links. The same
outputs of the paper's 3-joint arm are tested in test_recording.py, test_recording_front.py and
test_plots.py.
"""

import re
from types import SimpleNamespace

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
from rerun.chunk import RrdReader

import workcycle.optimizer.arm.backend
from workcycle.optimizer.base.names import x_form, x_names
from workcycle.optimizer.search.swarm import IterLog
from workcycle.sim.outputs.text import format_evaluation, format_front, format_optimization
from workcycle.sim.outputs.validation_text import format_regression, format_validation
from workcycle.sim.recording.front import write_front_recording
from workcycle.sim.recording.helpers import time_nanos
from workcycle.sim.recording.palette import JOINT_COLORS, RED
from workcycle.sim.recording.run import arm_frame_indices, write_recording
from workcycle.sim.recording.text import candidates_markdown
from workcycle.sim.validate.checks import Check

N = 6
LIMIT = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])  # [N·m], a UR5e's
LINKS = np.array([0.16, 0.42, 0.39, 0.13, 0.10, 0.09, 0.05])  # the made-up chain's segments [m]
DT, CYCLE = 0.005, 1.4  # step and cycle time [s]
# 3D positions are stored as float32: relative round-off 2^-24 of coordinates up to ~1.4 m.
POSITION_TOLERANCE = 1.4 * 2.0 ** -24 * 2


def fake_skeleton(q, arm=None):
    """A chain of 6 joints: q (..., 6) [rad] -> (..., 8, 3) points [m] (base, 6 frames, site)."""
    q = np.asarray(q, dtype=float)
    heading = np.cumsum(q, axis=-1)  # (..., 6)
    step = np.stack([np.cos(heading), np.sin(heading), np.full_like(heading, 0.3)], axis=-1)  # (..., 6, 3)
    step = np.concatenate([np.broadcast_to([0.0, 0.0, 1.0], q.shape[:-1] + (1, 3)), step], axis=-2)
    segments = step * LINKS[:, None]
    base = np.zeros(q.shape[:-1] + (1, 3))
    return np.concatenate([base, np.cumsum(segments, axis=-2)], axis=-2)


def fake_end_effector(q, arm=None):
    return fake_skeleton(q, arm)[..., -1, :]


@pytest.fixture(autouse=True)
def six_joint_arm(monkeypatch):
    monkeypatch.setattr(workcycle.optimizer.arm.backend, "skeleton", fake_skeleton)
    monkeypatch.setattr(workcycle.optimizer.arm.backend, "end_effector", fake_end_effector)


Q_START = np.array([0.0, -1.2, 1.0, -0.5, 0.3, 0.0])
Q_END = np.array([1.1, -0.7, 0.4, -1.2, 0.6, 0.8])
X = np.concatenate([np.linspace(0.8, 1.3, N), np.linspace(0.0, 0.25, N)])  # (12,) [rad/s, s]
SC = SimpleNamespace(name="six", description="A made-up 6-joint arm.", source=None,
                     problem=SimpleNamespace(n=N, shape_free=False, q_start=Q_START, q_end=Q_END, arm=None,
                                             x_names=x_names(N)))


def _replay():
    t = np.arange(round(1.5 / DT) + 1) * DT
    s = np.clip(t / CYCLE, 0.0, 1.0)
    s = s * s * (3 - 2 * s)  # smooth 0 -> 1 over the cycle
    j = np.arange(N)
    q_plan = Q_START + (Q_END - Q_START) * s[:, None]
    q_sim = q_plan + 1e-4 * np.sin(7 * t[:, None] + j)
    tau_ff = 0.8 * LIMIT * np.sin(2 * np.pi * t[:, None] / CYCLE + j)
    tau_cmd = tau_ff + 0.01 * np.cos(5 * t[:, None] + j)
    return SimpleNamespace(
        x=X, time=t, cycle_time=CYCLE, timestep=DT, torque_limit=LIMIT, q_plan=q_plan, q_sim=q_sim,
        qd_plan=np.gradient(q_plan, DT, axis=0), qd_sim=np.gradient(q_sim, DT, axis=0), tau_ff=tau_ff,
        tau_cmd=tau_cmd, tau_applied=np.clip(tau_cmd, -LIMIT, LIMIT), tau_required=1.001 * tau_ff,
        ee_plan=fake_end_effector(q_plan), ee_sim=fake_end_effector(q_sim))


REPLAY = _replay()
HISTORY = [IterLog(iteration=k + 1, evaluations=50 * (k + 1), best_f=1000.0 / (k + 1), best_x=X * (1 + 0.01 * k),
                   best_feasible=k > 1, best_violation=max(0.0, 1.0 - k), best_penalty=0.0, spread=0.5 / (k + 1))
           for k in range(5)]
CANDIDATES = [dict(index=0, x=X, f=812.5, cycle_time=CYCLE, feasible=True, passed=True, reasons=[]),
              dict(index=1, x=X * 1.1, f=790.0, cycle_time=1.3, feasible=True, passed=False,
                   reasons=["required torque |M4| 28.3"])]


def _read(path):
    """entity path -> {"static" or the timeline's name -> [record batches]}."""
    out = {}
    for chunk in RrdReader(path).stream().to_chunks():
        names = sorted(chunk.timeline_names)
        out.setdefault(chunk.entity_path, {}).setdefault(",".join(names) or "static", []).append(
            chunk.to_record_batch())
    return out


def _scalars(rec, entity, timeline="time"):
    batches = rec[entity][timeline]
    idx = pa.concat_arrays([b.column(timeline.split(",")[0]) for b in batches])
    if pa.types.is_duration(idx.type):
        idx = idx.cast(pa.int64())
    col = pa.concat_arrays([b.column("Scalars:scalars") for b in batches])
    order = np.argsort(idx.to_numpy(), kind="stable")
    return idx.to_numpy()[order], pc.list_flatten(col).to_numpy()[order]


def _static(rec, entity, component):
    (batch,) = rec[entity]["static"][-1:]
    return batch.column(component)[0].as_py()


def _view_origins(path):
    """The space origins of the default blueprint's views."""
    reader = RrdReader(path)
    (store,) = reader.blueprints()
    origins = []
    for chunk in reader.stream(store=store).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in batch.schema.names:
            origins += [row[0] for row in batch.column("ViewBlueprint:space_origin").to_pylist() if row]
    return origins


def _children(rec, prefix):
    """The names one level below prefix, e.g. {"j1", ..., "j6"} under "/joints/q/planned"."""
    return {e[len(prefix) + 1:].split("/")[0] for e in rec if e.startswith(prefix + "/")}


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:  # the autouse fixture is function-scoped
        mp.setattr(workcycle.optimizer.arm.backend, "skeleton", fake_skeleton)
        mp.setattr(workcycle.optimizer.arm.backend, "end_effector", fake_end_effector)
        path = write_recording(tmp_path_factory.mktemp("rec6") / "recording.rrd", SC, REPLAY, HISTORY, CANDIDATES)
    return path, _read(path)


JOINTS = {f"j{i + 1}" for i in range(N)}


def test_every_joint_panel_has_six_series(recording):
    _, rec = recording
    for prefix in ("/joints/q/planned", "/joints/q/simulated", "/joints/qd/planned", "/joints/qd/simulated",
                   "/joints/q/hold", "/joints/qd/hold"):
        assert _children(rec, prefix) == JOINTS, prefix
    for prefix in ("/tracking/q_error", "/torque_margin", "/torque_difference"):
        assert _children(rec, prefix) == JOINTS | {"zero"}, prefix  # and the line at 0
    assert _children(rec, "/torque") == JOINTS
    for j in JOINTS:
        assert _children(rec, f"/torque/{j}") == {"analytic", "commanded", "applied", "required", "limit"}


def test_six_series_equal_the_replay(recording):
    _, rec = recording
    for i in range(N):
        for entity, array in ((f"/joints/q/simulated/j{i + 1}", REPLAY.q_sim),
                              (f"/joints/qd/planned/j{i + 1}", REPLAY.qd_plan),
                              (f"/torque/j{i + 1}/applied", REPLAY.tau_applied),
                              (f"/torque/j{i + 1}/required", REPLAY.tau_required)):
            t, v = _scalars(rec, entity)
            np.testing.assert_array_equal(t, time_nanos(REPLAY.time), err_msg=entity)
            np.testing.assert_array_equal(v, array[:, i], err_msg=entity)
        _, limit = _scalars(rec, f"/torque/j{i + 1}/limit/lower")
        np.testing.assert_array_equal(limit, [-LIMIT[i]] * 2)
        _, err = _scalars(rec, f"/tracking/q_error/j{i + 1}")  # [µrad]
        np.testing.assert_array_equal(err, (REPLAY.q_sim[:, i] - REPLAY.q_plan[:, i]) * 1e6)
        _, margin = _scalars(rec, f"/torque_margin/j{i + 1}")
        np.testing.assert_array_equal(margin, LIMIT[i] - np.abs(REPLAY.tau_required[:, i]))


def test_the_blueprint_has_a_torque_panel_per_joint(recording):
    path, _ = recording
    origins = _view_origins(path)
    assert sorted(o for o in origins if o.startswith("torque/")) == sorted(f"torque/{j}" for j in JOINTS)
    assert "world" in origins
    # the layout is n's: its own application id, apart from the 3-joint arm's
    (info,) = RrdReader(path).recordings()
    assert info.application_id == "workcycle-run-6-joints"


def test_the_arm_is_drawn_through_its_skeleton(recording):
    _, rec = recording
    idx = arm_frame_indices(REPLAY.time)
    expected = fake_skeleton(REPLAY.q_sim[idx])  # (frames, 8, 3)
    (batch,) = rec["/world/arm/links"]["time"]
    strips = np.array(batch.column("LineStrips3D:strips").to_pylist())
    assert strips.shape == (len(idx), 1, N + 2, 3)
    np.testing.assert_allclose(strips[:, 0], expected, rtol=0, atol=POSITION_TOLERANCE)
    (batch,) = rec["/world/arm/joints"]["time"]
    points = np.array(batch.column("Points3D:positions").to_pylist())
    np.testing.assert_allclose(points, expected, rtol=0, atol=POSITION_TOLERANCE)
    (path,) = _static(rec, "/world/path/joint6", "LineStrips3D:strips")
    np.testing.assert_allclose(path, fake_skeleton(REPLAY.q_sim)[:, -2], rtol=0, atol=POSITION_TOLERANCE)
    assert "/world/path/joint3" not in rec
    for name, q in (("A", Q_START), ("B", Q_END)):
        (p,) = _static(rec, f"/world/points/{name}", "Points3D:positions")
        np.testing.assert_allclose(p, fake_end_effector(q), rtol=0, atol=POSITION_TOLERANCE)


def test_best_x_is_named_for_six_joints(recording):
    _, rec = recording
    assert _children(rec, "/search/best_x") == set(x_names(N))
    for m, key in enumerate(x_names(N)):
        _, v = _scalars(rec, f"/search/best_x/{key}", "iteration")
        np.testing.assert_array_equal(v, [h.best_x[m] for h in HISTORY], err_msg=key)
    # the charts: six velocity curves and six time curves, each named
    assert _static(rec, "/search/chart/velocities/names", "Points2D:labels") == list(x_names(N)[:N])
    assert _static(rec, "/search/chart/times/names", "Points2D:labels") == list(x_names(N)[N:])


def test_the_tables_list_six_joints(recording):
    _, rec = recording
    (table,) = _static(rec, "/candidates/table", "TextDocument:text")
    assert "| v1, v2, v3, v4, v5, v6 [rad/s] | t1, t2, t3, t4, t5, t6 [s] |" in table
    rows = [line for line in table.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == 2
    v, t = rows[0].split("|")[2:4]
    np.testing.assert_allclose([float(a) for a in v.split(",")], X[:N], rtol=1e-4)
    np.testing.assert_allclose([float(a) for a in t.split(",")], X[N:], rtol=1e-3, atol=1e-12)
    (summary,) = _static(rec, "/summary", "TextDocument:text")
    peaks = re.search(r"peak applied torque / limit \[N·m\]: (.*)", summary).group(1).split(", ")
    assert [float(p.split(" / ")[1]) for p in peaks] == list(LIMIT)
    np.testing.assert_allclose([float(p.split(" / ")[0]) for p in peaks],
                               np.abs(REPLAY.tau_applied).max(axis=0), atol=5e-4)
    assert len(re.search(r"max tracking error \[rad\]: (.*)", summary).group(1).split(", ")) == N
    v = re.search(r"- x: v = \(([^)]*)\) rad/s", summary).group(1)
    np.testing.assert_allclose([float(a) for a in v.split(",")], X[:N], rtol=1e-4)


@pytest.mark.parametrize("n", [3, N])
def test_a_free_shape_adds_the_t_a_and_t_z_columns(n):
    x = np.arange(1, 4 * n + 1) / 100.0
    table = candidates_markdown([dict(index=0, x=x, f=1.0, cycle_time=2.0, feasible=True, passed=True, reasons=[])],
                                x, n, shape_free=True)
    head = next(line for line in table.splitlines() if line.startswith("| # |"))
    assert head.split(" | ")[1:5] == [", ".join(f"{g}{i + 1}" for i in range(n)) + unit
                                      for g, unit in (("v", " [rad/s]"), ("t", " [s]"), ("ta", " [s]"), ("tz", " [s]"))]
    row = next(line for line in table.splitlines() if line.startswith("| 0 ★ |"))
    cells = row.split(" | ")[1:5]
    np.testing.assert_allclose([float(a) for c in cells for a in c.split(",")], x)


@pytest.mark.parametrize("name, array", [("q_sim", REPLAY.q_sim[:, :5]), ("tau_required", REPLAY.tau_required[:-1]),
                                         ("torque_limit", LIMIT[:3]), ("ee_sim", REPLAY.ee_sim[:, :2])])
def test_malformed_arrays_are_refused(tmp_path, name, array):
    bad = SimpleNamespace(**{**vars(REPLAY), name: array})
    want = "(6,)" if name == "torque_limit" else f"({len(REPLAY.time)}, {3 if name.startswith('ee') else 6})"
    with pytest.raises(ValueError, match=rf"replay\.{name}: expected shape {re.escape(want)}, got"):
        write_recording(tmp_path / "r.rrd", SC, bad, HISTORY, CANDIDATES)
    assert not (tmp_path / "r.rrd").exists()


def test_a_three_joint_x_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"candidates\[0\]\.x: expected 12 or 24 numbers, got shape \(6,\)"):
        write_recording(tmp_path / "r.rrd", SC, REPLAY, HISTORY, [dict(CANDIDATES[0], x=X[:6])])


def _front_point(index, cap, f, tk, passed):
    return SimpleNamespace(index=index, cap=cap, f=f, cycle_time=tk, peak_torque=LIMIT * (0.8 + 0.05 * index),
                           torque_limit=LIMIT, rms_torque=np.sqrt(f / tk), passed=passed,
                           reasons=() if passed else ("required torque |M5| 28.4",))


FRONT = [_front_point(0, 1.4, 900.0, 1.35, True), _front_point(1, 1.8, 700.0, 1.75, False)]
SLOPES = [{"cycle_time": [1.35, 1.75], "dt": 0.4, "df_dt": (700.0 - 900.0) / 0.4}]
ROWS = [SimpleNamespace(cap=1.4, found=SimpleNamespace(f=900.0, cycle_time=1.35, feasible=True, anchor=False),
                        best=0, best_f=900.0),
        SimpleNamespace(cap=1.8, found=SimpleNamespace(f=700.0, cycle_time=1.75, feasible=True, anchor=True),
                        best=1, best_f=700.0)]


def test_front_recording_has_six_peak_torques(tmp_path):
    rec = _read(write_front_recording(tmp_path / "front.rrd", SC, FRONT, ROWS, SLOPES, 1.2))
    assert _children(rec, "/front/peak_torque") == JOINTS == _children(rec, "/front/torque_limit")
    for i in range(N):
        _, v = _scalars(rec, f"/front/peak_torque/j{i + 1}", "cycle_time,front_point")
        np.testing.assert_array_equal(v, [p.peak_torque[i] for p in FRONT])
    assert _static(rec, "/front/chart_peaks/names", "Points2D:labels") == ["limit"] + [f"M{i + 1}" for i in range(N)]
    bad = [SimpleNamespace(**{**vars(FRONT[0]), "peak_torque": LIMIT[:3]})]
    with pytest.raises(ValueError, match=r"front\[0\]: peak_torque and torque_limit: expected shape \(6,\)"):
        write_front_recording(tmp_path / "bad.rrd", SC, bad, ROWS, SLOPES, 1.2)
    assert not (tmp_path / "bad.rrd").exists()


# -- figures -----------------------------------------------------------------------------------
def test_figures_of_six_joints(tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib.image

    from workcycle.sim.outputs.plots import FILES, write_plots

    paths = write_plots(tmp_path, SC, REPLAY, HISTORY)
    assert [p.name for p in paths] == list(FILES.values())
    sizes = {p.name: matplotlib.image.imread(p).shape[:2] for p in paths}
    for name, (h, w) in sizes.items():
        assert w >= 800 and 500 <= h <= 4000, f"{name}: {w}x{h}"
    # Fig. 7 has a panel per joint and two below them, the margin and the difference: 6 panels of
    # 2.2 in, 2 of 1.7 in and 1.4 in outside them, at 120 dpi.
    assert sizes[FILES["fig7"]][0] == round((1.4 + 2.2 * N + 1.7 * 2) * 120)
    # Fig. 6 draws each joint in its own colour: every joint colour is on the canvas.
    img = (matplotlib.image.imread(tmp_path / FILES["fig6"])[..., :3] * 255).round().astype(int)
    for c in JOINT_COLORS[:N]:
        assert np.any(np.all(np.abs(img - c) <= 2, axis=-1)), f"joint colour {c} missing from Fig. 6"


def test_figures_of_six_joints_plot_each_joints_data():
    """Read back from the Figures: each joint's series, in its panel, with its label and unit."""
    pytest.importorskip("matplotlib")
    from workcycle.sim.outputs.plots import figures

    figs = figures(SC, REPLAY, HISTORY)
    top = figs["fig6"].axes[0]
    by_label = {ln.get_label(): np.asarray(ln.get_ydata()) for ln in top.get_lines()}
    *panels, _, _ = figs["fig7"].axes
    assert len(panels) == N
    for i in range(N):
        np.testing.assert_array_equal(by_label[f"joint {i + 1} planned"], np.asarray(REPLAY.qd_plan)[:, i])
        np.testing.assert_array_equal(by_label[f"joint {i + 1} simulated"], np.asarray(REPLAY.qd_sim)[:, i])
        assert panels[i].get_ylabel() == f"M{i + 1} [N·m]"
        required = {ln.get_label(): np.asarray(ln.get_ydata()) for ln in panels[i].get_lines()}
        np.testing.assert_array_equal(required["required (MuJoCo inverse dynamics)"],
                                      np.asarray(REPLAY.tau_required)[:, i])
        np.testing.assert_array_equal(required["analytic (feed-forward)"], np.asarray(REPLAY.tau_ff)[:, i])


# -- texts -------------------------------------------------------------------------------------
def _joint_lines(text):
    return [line for line in text.splitlines() if re.match(r"^  \d   ", line)]


def test_evaluation_and_optimization_texts_list_six_joints():
    path, duration, peak, P = Q_END - Q_START, np.linspace(1.0, 1.3, N), 0.9 * LIMIT, np.linspace(10.0, 60.0, N)
    r = dict(x=X, path=path, duration=duration, peak_torque=peak, torque_limit=LIMIT, P=P, f=812.5,
             cycle_time=CYCLE, feasible=True, violations={})
    lines = _joint_lines(format_evaluation(SC, r))
    assert [int(line.split()[0]) for line in lines] == list(range(1, N + 1))
    for i, line in enumerate(lines):
        cols = line.split()
        np.testing.assert_allclose([float(cols[1]), float(cols[2]), float(cols[3]), float(cols[5]), float(cols[7])],
                                   [path[i], X[i], X[N + i], peak[i], LIMIT[i]], atol=5e-5)
    rep = dict(r, algorithm="default", seed=1, evaluations=100, elapsed_s=0.5, stop_reason="budget")
    text = format_optimization(SC, rep)
    assert f"({x_form(N)} [rad/s, s])" in text
    assert re.search(r"M6 25\.2000 / 28\b", text)


def _validation_report():
    return SimpleNamespace(
        x=X, cycle_time=CYCLE, settings=SimpleNamespace(timestep=DT), open_loop=False,
        plant=SimpleNamespace(nominal=True, arm=SimpleNamespace(payload=3.0)),
        max_tracking_error=np.linspace(1e-7, 6e-7, N), peak_required_torque=0.95 * LIMIT, torque_limit=LIMIT,
        peak_commanded_torque=0.97 * LIMIT, final_position_error=2e-7, saturated_steps=0, warnings={},
        check=lambda which: SimpleNamespace(detail="no contacts") if which is Check.CONTACT else None,
        passed=True, first_failure=None, reasons=())


def test_validation_text_lists_six_joints():
    text = format_validation(_validation_report(), "scenario six")
    lines = _joint_lines(text)
    assert [int(line.split()[0]) for line in lines] == list(range(1, N + 1))
    for i, line in enumerate(lines):
        cols = line.split()
        np.testing.assert_allclose([float(cols[1]), float(cols[2]), float(cols[4])],
                                   [1e-7 * (1 + i), 0.95 * LIMIT[i], LIMIT[i]], rtol=1e-3)
    assert f"({x_form(N)} [rad/s, s])" in text.splitlines()[1]


def _regression_report(n):
    def comparison(name):
        return SimpleNamespace(name=name, unit="N·m", samples=40, max_abs=np.full(n, 1e-12),
                               max_rel=np.full(n, 1e-14), passed=True, tolerance=1e-9)
    group = {k: comparison(k) for k in ("torque", "gravity")}
    return SimpleNamespace(x=X[:2 * n], samples=40, seed=0, trajectory=group, random=group, max_abs_error=1e-12,
                           tolerance=1e-9, max_mass_matrix_error=1e-13, mass_tolerance=1e-9, passed=True,
                           left_out=("joint-limit and contact forces: disabled",))


@pytest.mark.parametrize("n", [3, N])
def test_regression_text_columns_follow_the_joints(n):
    lines = format_regression(_regression_report(n)).splitlines()
    head = next(line for line in lines if line.startswith("trajectory"))
    row = next(line for line in lines if line.startswith("  torque"))
    assert len(re.findall(r"1\.00e-12", row)) == n and len(re.findall(r"1\.00e-14", row)) == n
    # the header's second column is where the relative differences start, at the same offset
    # from the first (2 characters short of it, as for the paper's 3 joints)
    head_gap = head.index("max rel.") - head.index("max |diff|")
    row_gap = row.index("1.00e-14") - row.index("1.00e-12")
    assert row_gap - head_gap == 2
    assert lines[-2] == "note: joint-limit and contact forces: disabled"


def test_front_text_lists_six_peaks_under_their_header():
    anchor = FRONT[1]
    doc = dict(seed=1, points=2, budget=dict(point_evaluations=100, total_evaluations=200),
               range=dict(cap_lo=1.4, cap_hi=1.8, optimum_cycle_time=anchor.cycle_time, shortest_cycle=1.2,
                          scenario_cap=2.0),
               anchor=dict(f=anchor.f), slopes=SLOPES, reasons=["front point 1 failed"],
               timings_s=dict(search=1.0, validation=0.5, recording=0.1, plots=0.0, total=1.6))
    r = SimpleNamespace(document=doc, sweep=ROWS, front=FRONT, folder="runs/x", passed=False)
    lines = format_front(SC, r).splitlines()
    head = next(line for line in lines if line.startswith("   #   cap"))
    assert "peak |M1|, |M2|, |M3|, |M4|, |M5|, |M6| [N·m]" in head
    rows = [line for line in lines if re.match(r"^\s+\d\s+\d+\.\d{4}\s+\d+\.\d{4}\s+\d+\.\d{2}\s", line)]
    assert len(rows) == len(FRONT)
    for p, line in zip(FRONT, rows, strict=True):
        peaks = line[head.index("peak |M1|"):head.index("RMS [N·m]")]
        np.testing.assert_allclose([float(a) for a in peaks.split(",")], p.peak_torque, atol=5e-3)
        assert line[head.index("RMS [N·m]"):].split()[0] == f"{p.rms_torque:.2f}"


def test_palette_has_six_distinct_legible_joint_colours():
    assert len(JOINT_COLORS) >= N
    assert JOINT_COLORS[:3] == ((31, 119, 180), (255, 127, 14), (44, 160, 44))  # the paper's figures'
    assert RED not in JOINT_COLORS, "red is the torque limits' colour"
    # distinct: at least this far apart in RGB (a pair of shades a reader cannot tell apart is
    # within about 30)
    min_distance = 60.0
    for a in range(len(JOINT_COLORS)):
        for b in range(a):
            d = np.linalg.norm(np.subtract(JOINT_COLORS[a], JOINT_COLORS[b]))
            assert d >= min_distance, (JOINT_COLORS[a], JOINT_COLORS[b], d)

    # legible on the figures' white: WCAG contrast ratio of at least 2 (yellow has 1.07)
    def luminance(c):
        c = np.asarray(c) / 255
        lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
        return float(lin @ [0.2126, 0.7152, 0.0722])

    for c in JOINT_COLORS:
        assert 1.05 / (luminance(c) + 0.05) >= 2.0, c
