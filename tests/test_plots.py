"""The PNG figures of `workcycle run --plots` and `workcycle pareto --plots`."""

import struct
import sys
from itertools import pairwise
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from workcycle.optimizer.base.errors import InputError  # noqa: E402
from workcycle.optimizer.scenario.loader import load  # noqa: E402
from workcycle.optimizer.search.optimize import optimize  # noqa: E402
from workcycle.sim.outputs.front_plot import front_figure, write_front_plot  # noqa: E402
from workcycle.sim.outputs.plots import FILES, figures, require_matplotlib, write_plots  # noqa: E402
from workcycle.sim.validate.replay import replay as run_replay  # noqa: E402

# A feasible cycle of the paper's scenario near the optimum.
X_FEASIBLE = np.array([0.2146, 0.19316, 0.6090, 0.0, 0.0, 0.0])

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# A readable figure: at least this many pixels each way (the figures are about 1000 px wide).
MIN_WIDTH, MIN_HEIGHT = 800, 500
# More than this would be a sign of a runaway canvas.
MAX_SIDE = 4000
# Share of pixels that are not white: a drawn figure has axes, text and curves.
MIN_INK = 0.02


def _png_size(path):
    """(width, height) [px] of a PNG file, from its IHDR chunk."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path.name}: not a PNG"
    assert data[12:16] == b"IHDR", f"{path.name}: no IHDR chunk"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def inputs():
    sc = load()
    history = optimize(sc.problem, np.random.default_rng(3), "paper", particles=30, iterations=6,
                       search=sc.search).history
    return sc, run_replay(sc, X_FEASIBLE), history


def test_writes_the_four_figures(inputs, tmp_path):
    sc, rep, history = inputs
    paths = write_plots(tmp_path, sc, rep, history)
    assert [p.name for p in paths] == list(FILES.values())
    for p in paths:
        assert p.parent == tmp_path and p.is_file()
        w, h = _png_size(p)
        assert MIN_WIDTH <= w <= MAX_SIDE and MIN_HEIGHT <= h <= MAX_SIDE, f"{p.name}: {w}x{h}"
        ink = _ink(p)
        assert ink >= MIN_INK, f"{p.name}: looks blank ({ink:.3%} ink)"


def test_no_convergence_figure_without_history(inputs, tmp_path):
    sc, rep, _ = inputs
    paths = write_plots(tmp_path, sc, rep, [])
    assert [p.name for p in paths] == [FILES["fig6"], FILES["fig7"], FILES["fig8"]]
    assert not (tmp_path / FILES["convergence"]).exists()


def test_missing_folder(inputs, tmp_path):
    sc, rep, history = inputs
    with pytest.raises(FileNotFoundError):
        write_plots(tmp_path / "nope", sc, rep, history)


def _without_matplotlib(monkeypatch):
    # A None entry in sys.modules makes the import raise ImportError.
    for name in ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)


def _is_missing_matplotlib(e):
    reason = ("needs matplotlib, an optional extra: pip install matplotlib, or install workcycle with its plots "
              "extra (README, Installing)")
    return (isinstance(e, InputError) and (e.field, e.reason) == ("plots", reason)
            and str(e) == f"plots: {reason}")


def test_missing_matplotlib_is_bad_input_about_plots(inputs, tmp_path, monkeypatch):
    sc, rep, history = inputs
    _without_matplotlib(monkeypatch)
    with pytest.raises(InputError) as e:
        require_matplotlib()
    assert _is_missing_matplotlib(e.value)
    with pytest.raises(InputError) as e:
        write_plots(tmp_path, sc, rep, history)
    assert _is_missing_matplotlib(e.value)
    with pytest.raises(InputError) as e:
        write_front_plot(tmp_path / "front.png", SimpleNamespace(name="stub"), [], [], [], 4.2)
    assert _is_missing_matplotlib(e.value)
    assert list(tmp_path.iterdir()) == []


def _ink(path):
    """Share of the pixels that are not white."""
    import matplotlib.image

    img = matplotlib.image.imread(path)
    return np.mean(np.any(img[..., :3] < 0.95, axis=-1))


def _front(*points):
    """Front points (index, f, t_k, passed) and their slopes, as the pareto job passes them."""
    front = [SimpleNamespace(index=k, f=f, cycle_time=tk, passed=ok) for k, (f, tk, ok) in enumerate(points)]
    slopes = [{"cycle_time": [a.cycle_time, b.cycle_time], "dt": b.cycle_time - a.cycle_time,
               "df_dt": (b.f - a.f) / (b.cycle_time - a.cycle_time)} for a, b in pairwise(front)]
    return front, slopes


def _cap(cap, found=None):
    return SimpleNamespace(cap=cap, found=found)


@pytest.mark.parametrize("case", ["front", "one point", "nothing feasible"])
def test_front_plot(tmp_path, case):
    sc = SimpleNamespace(name="stub")
    found = SimpleNamespace(f=5200.0, cycle_time=5.1, feasible=True)
    miss = SimpleNamespace(f=9000.0, cycle_time=4.4, feasible=False)
    front, slopes = {"front": _front((6100.0, 4.6, True), (5000.0, 5.2, False), (4700.0, 6.0, True)),
                     "one point": _front((4700.0, 6.0, True)), "nothing feasible": _front()}[case]
    rows = [_cap(4.3), _cap(4.4, miss)] + ([_cap(5.5, found)] if front else [])
    path = write_front_plot(tmp_path / "front.png", sc, front, rows, slopes, 4.2)
    assert path == tmp_path / "front.png"
    w, h = _png_size(path)
    assert MIN_WIDTH <= w <= MAX_SIDE and MIN_HEIGHT <= h <= MAX_SIDE, f"{w}x{h}"
    assert _ink(path) >= MIN_INK, "the figure looks blank"


def _has_color(path, color, tolerance=2):
    import matplotlib.image

    img = (matplotlib.image.imread(path)[..., :3] * 255).round().astype(int)
    return bool(np.any(np.all(np.abs(img - color) <= tolerance, axis=-1)))


def test_fig7_draws_the_required_torque_and_the_margins(inputs, tmp_path):
    from workcycle.sim.recording.palette import JOINT_COLORS, PURPLE

    sc, rep, history = inputs
    write_plots(tmp_path, sc, rep, history)
    fig7 = tmp_path / FILES["fig7"]
    assert _has_color(fig7, PURPLE), "the required torque (purple) is missing"
    # the margin and difference panels draw each joint in its colour
    for c in JOINT_COLORS[:3]:
        assert _has_color(fig7, c), c
    w, h = _png_size(fig7)
    assert h == round((1.4 + 2.2 * 3 + 1.7 * 2) * 120), "three torque panels and the margin and difference panels"


def _history(violation, penalty):
    from workcycle.optimizer.search.swarm import IterLog

    x = X_FEASIBLE
    return [IterLog(iteration=k + 1, evaluations=10 * (k + 1), best_f=5000.0 - 100.0 * k, best_x=x,
                    best_feasible=violation == 0, best_violation=violation, best_penalty=penalty,
                    spread=0.3 / (k + 1), phase="swarm" if k < 4 else "polish") for k in range(8)]


@pytest.mark.parametrize("violation, penalty, height", [(0.0, 0.0, 6.2), (0.3, 0.0, 8.0), (0.3, 12.0, 8.0)])
def test_convergence_has_no_all_zero_panel(inputs, tmp_path, violation, penalty, height):
    # a search whose best was always feasible has no violation panel: two panels, 6.2 in tall;
    # with a violation or a penalty, three, 8 in
    sc, rep, _ = inputs
    write_plots(tmp_path, sc, rep, _history(violation, penalty))
    assert _png_size(tmp_path / FILES["convergence"])[1] == round(height * 120)


def test_the_infeasible_band_never_covers_a_front_point():
    """Issue 25: the cap 3.738 s found nothing, the shorter cap 3.613 s found a cycle of 3.612 s
    that validated; the band of "no feasible cycle" ends at that point, not at 3.738 s."""
    from workcycle.sim.outputs.front_plot import infeasible_band

    front, _ = _front((3712.25, 3.6123, True), (3342.62, 3.8629, True))
    rows = [_cap(3.3625, SimpleNamespace(feasible=False)), _cap(3.6127, SimpleNamespace(feasible=True)),
            _cap(3.7378, SimpleNamespace(feasible=False)), _cap(3.8629, SimpleNamespace(feasible=True))]
    assert infeasible_band(front, rows, 3.1739) == (3.1739, 3.6123)
    assert infeasible_band([], rows, 3.1739) == (3.1739, 3.8629)  # nothing found: every cap swept
    assert infeasible_band(front, rows, 3.6123) is None


# -- the figures' data, read back from the matplotlib objects -----------------------------------
def _line(ax, label):
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return line


def _xy(line):
    return np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)


def test_fig6_plots_each_joints_planned_and_simulated_velocity_against_time(inputs):
    sc, rep, history = inputs
    top, bottom = figures(sc, rep, history)["fig6"].axes
    assert (top.get_ylabel(), bottom.get_ylabel(), bottom.get_xlabel()) == (
        "joint velocity [rad/s]", "simulated − planned\n[rad/s]", "time [s]")
    for i in range(3):
        for label, series in ((f"joint {i + 1} planned", rep.qd_plan), (f"joint {i + 1} simulated", rep.qd_sim)):
            t, v = _xy(_line(top, label))
            np.testing.assert_array_equal(t, rep.time)
            np.testing.assert_array_equal(v, np.asarray(series)[:, i])
        t, d = _xy(_line(bottom, f"joint {i + 1}"))
        np.testing.assert_array_equal(d, np.asarray(rep.qd_sim)[:, i] - np.asarray(rep.qd_plan)[:, i])
    # the planned and the simulated series differ (a swap would show): tracking is not exact
    assert np.max(np.abs(np.asarray(rep.qd_sim) - np.asarray(rep.qd_plan))) > 0


def test_fig7_plots_each_joints_torques_limits_margin_and_difference(inputs):
    sc, rep, history = inputs
    fig = figures(sc, rep, history)["fig7"]
    *joints, margin_ax, difference_ax = fig.axes
    lim, req = np.asarray(rep.torque_limit), np.asarray(rep.tau_required)
    assert len(joints) == 3
    for i, ax in enumerate(joints):
        assert ax.get_ylabel() == f"M{i + 1} [N·m]"
        t, ff = _xy(_line(ax, "analytic (feed-forward)"))
        np.testing.assert_array_equal(t, rep.time)
        np.testing.assert_array_equal(ff, np.asarray(rep.tau_ff)[:, i])
        np.testing.assert_array_equal(_xy(_line(ax, "required (MuJoCo inverse dynamics)"))[1], req[:, i])
        levels = sorted(float(ln.get_ydata()[0]) for ln in ax.get_lines() if ln.get_linestyle() == "-.")
        assert levels == [-lim[i], lim[i]]  # the limits ±M_max
        assert ax.get_title(loc="left").startswith(f"joint {i + 1}: peak |required| {np.max(np.abs(req[:, i])):.3f} of "
                                         f"{lim[i]:g} N·m")
        _, m = _xy(_line(margin_ax, f"joint {i + 1}"))
        np.testing.assert_array_equal(m, np.maximum(lim[i] - np.abs(req[:, i]), m.min()))
        assert np.all(m > 0)  # this cycle passes: its margin never reaches the floor
        _, d = _xy(_line(difference_ax, f"joint {i + 1}"))
        np.testing.assert_allclose(d, (np.asarray(rep.tau_applied)[:, i] - np.asarray(rep.tau_ff)[:, i]) * 1e3,
                                   rtol=0, atol=0)
    assert margin_ax.get_yscale() == "log" and margin_ax.get_ylabel() == "M_max − |M required|\n[N·m], log"
    assert difference_ax.get_ylabel() == "applied − analytic\n[mN·m]" and difference_ax.get_xlabel() == "time [s]"


def test_fig8_plots_the_paths_in_each_plane(inputs):
    sc, rep, history = inputs
    axes = figures(sc, rep, history)["fig8"].axes
    arm, q = sc.problem.arm, np.asarray(rep.q_sim)
    # joint 3 (the elbow) in closed form (spec §1: φ2 from the upward vertical): at the end of
    # link 2, atop the column of height l1
    l1, l2 = arm.lengths[0], arm.lengths[1]
    elbow = np.stack([l2 * np.sin(q[:, 1]) * np.cos(q[:, 0]), l2 * np.sin(q[:, 1]) * np.sin(q[:, 0]),
                      l1 + l2 * np.cos(q[:, 1])], axis=-1)
    for ax, (a, b), plane in zip(axes, ((0, 1), (0, 2), (1, 2)), ("xy", "xz", "yz"), strict=True):
        assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == (f"{plane[0]} [m]", f"{plane[1]} [m]",
                                                                      f"plane {plane}")
        for label, path in (("end effector, planned", rep.ee_plan), ("end effector, simulated", rep.ee_sim)):
            x, y = _xy(_line(ax, label))
            np.testing.assert_array_equal(x, np.asarray(path)[:, a])
            np.testing.assert_array_equal(y, np.asarray(path)[:, b])
        x, y = _xy(_line(ax, "joint 3, simulated"))
        np.testing.assert_allclose(np.stack([x, y], axis=-1), elbow[:, [a, b]], rtol=0, atol=1e-12)  # round-off


def test_the_convergence_figure_plots_the_gap_and_the_spread(inputs):
    sc, rep, _ = inputs
    history = _history(0.0, 0.0)
    gap_ax, spread_ax = figures(sc, rep, history)["convergence"].axes
    it, gap = _xy(_line(gap_ax, "best is feasible"))
    best = np.array([h.best_f for h in history])
    np.testing.assert_array_equal(it, np.arange(1, 9))
    expected = best - best.min()
    np.testing.assert_array_equal(gap, np.where(expected > 0, expected, np.nan))  # the curve ends at f_best
    (spread,) = [ln for ln in spread_ax.get_lines()]
    np.testing.assert_array_equal(_xy(spread)[1], [h.spread for h in history])
    assert (gap_ax.get_ylabel(), spread_ax.get_xlabel()) == ("f − f_best [N²·m²·s]", "iteration")


def test_the_front_figure_plots_the_front_its_verdicts_and_slopes():
    front, slopes = _front((6100.0, 4.6, True), (5000.0, 5.2, False), (4700.0, 6.0, True))
    rows = [_cap(4.3), _cap(4.4, SimpleNamespace(f=9000.0, cycle_time=4.4, feasible=False)),
            _cap(6.5, SimpleNamespace(f=4700.0, cycle_time=6.0, feasible=True))]
    top, bottom = front_figure(SimpleNamespace(name="stub"), front, rows, slopes, 4.2).axes
    assert (top.get_ylabel(), bottom.get_ylabel(), bottom.get_xlabel()) == (
        "cost f [N²·m²·s]", "df/dt_k [N²·m²]", "cycle time t_k [s]")
    t, f = _xy(_line(top, "front: cheapest known cycle with t_k <= x"))
    np.testing.assert_array_equal(t, [4.6, 5.2, 6.0, 6.5])  # on to the largest cap
    np.testing.assert_array_equal(f, [6100.0, 5000.0, 4700.0, 4700.0])
    marks = {c.get_label(): c.get_offsets().tolist() for c in top.collections if c.get_label().startswith("front")}
    assert marks == {"front point: validation passed": [[4.6, 6100.0], [6.0, 4700.0]],
                     "front point: validation FAILED": [[5.2, 5000.0]]}
    heights = [bar.get_height() for bar in bottom.patches]
    np.testing.assert_allclose(heights, [(5000.0 - 6100.0) / 0.6, (4700.0 - 5000.0) / 0.8], rtol=1e-12)
