"""The recordings in the real Rerun viewer: every panel of every tab shows something on opening.

Both kinds of recording, a run's and a front's, are opened together in one headless viewer
(``python -m workcycle.sim.screenshot``'s machinery: Xvfb and the software Vulkan driver), as a
user opening ``rerun run.rrd pareto.rrd`` would. Each must keep its own layout, and each view of
each tab, shot alone, must not be blank. Skipped, saying why, where Xvfb or the viewer cannot run.
"""

import shutil
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")  # reads the PNGs

from workcycle.optimizer.scenario.loader import load  # noqa: E402
from workcycle.optimizer.search.optimize import optimize  # noqa: E402
from workcycle.sim.recording.front import write_front_recording  # noqa: E402
from workcycle.sim.recording.run import write_recording  # noqa: E402
from workcycle.sim.screenshot import Unavailable, screenshot_recordings, viewer_binary  # noqa: E402
from workcycle.sim.validate.checks import validate  # noqa: E402

# The feasible cycle near the paper's optimum and one overloading joint 3 (test_recording.py's).
X_FEASIBLE = np.array([0.2146, 0.19316, 0.6090, 0.0, 0.0, 0.0])
X_OVERLOADED = np.array([0.2146, 0.19316, 0.66, 0.0, 0.0, 0.0])
# A smaller window than the tool's default, to keep the test short (the layout is the same).
WINDOW, SCALE = (1600, 900), 1
# The tabs of each layout, in order.
RUN_TABS = ["Joints (Fig. 6)", "Torques (Fig. 7)", "Torque margins", "Tracking error", "Search convergence",
            "Candidates"]
FRONT_TABS = ["Table", "Front points", "Sweep"]
# A view's title bar, cut off before its area is judged [px]: its text is there whether or not
# the view shows anything.
TITLE_BAR = 24
# Not blank: a plot or the 3D view draws its data in colour (an empty plot has only grey axes and
# grid): at least this share of its pixels is coloured. A document or a chart (grey frame, ticks
# and text, and perhaps only a note saying why no curve is drawn) has at least this share of
# pixels brighter than the background. The views measured here have 0.7-9 % and 1-6 %.
MIN_COLORED, MIN_BRIGHT = 0.002, 0.005
# A coloured pixel: its channels spread by more than this, and it is not dark [0-255].
CHROMA, DARK = 50, 80
# A bright pixel: its mean channel is above this [0-255] (the viewer's background is about 13).
BRIGHT = 110


def colored_and_bright(png) -> tuple[float, float]:
    """Shares of the coloured and of the bright pixels of a view's PNG, below its title bar."""
    import matplotlib.image

    img = (matplotlib.image.imread(png)[TITLE_BAR:, :, :3] * 255).astype(int)
    colored = (img.max(axis=-1) - img.min(axis=-1) > CHROMA) & (img.max(axis=-1) > DARK)
    return float(colored.mean()), float((img.mean(axis=-1) > BRIGHT).mean())


def test_the_measure_tells_a_blank_view(tmp_path):
    import matplotlib.image

    blank = np.full((200, 300, 3), 13 / 255)
    blank[:TITLE_BAR, 10:200] = 0.9  # a title, which does not count
    axes = blank.copy()
    axes[100, :] = axes[:, 50, :] = 0.6  # grey axes and grid, as an empty plot has
    data = axes.copy()
    data[150:152, 60:290] = (1.0, 0.5, 0.05)  # an orange curve
    results = {}
    for name, img in (("blank", blank), ("axes", axes), ("data", data)):
        matplotlib.image.imsave(tmp_path / f"{name}.png", img)
        results[name] = colored_and_bright(tmp_path / f"{name}.png")
    assert results["blank"] == (0.0, 0.0)
    assert results["axes"][0] == 0.0 and results["axes"][1] > MIN_BRIGHT  # text-like: bright, no colour
    assert results["data"][0] > MIN_COLORED


def _run_recording(path):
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
    return write_recording(path, sc, replay, history, candidates)


def _front_recording(path):
    limit = np.array([10.0, 50.0, 30.0])

    def point(index, cap, f, tk, passed):
        return SimpleNamespace(index=index, cap=cap, f=f, cycle_time=tk, peak_torque=limit * (0.8 + 0.05 * index),
                               torque_limit=limit, rms_torque=np.sqrt(f / tk), passed=passed,
                               reasons=() if passed else ("required torque |M3| 30.1",))

    front = [point(0, 4.5, 6000.0, 4.45, True), point(1, 5.0, 5000.0, 4.9, False), point(2, 6.0, 4600.0, 5.8, True)]
    slopes = [{"cycle_time": [a.cycle_time, b.cycle_time], "df_dt": (b.f - a.f) / (b.cycle_time - a.cycle_time)}
              for a, b in zip(front, front[1:], strict=False)]
    found = [SimpleNamespace(f=p.f, cycle_time=p.cycle_time, feasible=True) for p in front]
    rows = [SimpleNamespace(cap=4.3, found=SimpleNamespace(f=7000.0, cycle_time=4.3, feasible=False), best=None,
                            best_f=None)]
    rows += [SimpleNamespace(cap=p.cap, found=fd, best=p.index, best_f=p.f) for p, fd in zip(front, found, strict=True)]
    return write_front_recording(path, SimpleNamespace(name="stub"), front, rows, slopes, 4.2)


@pytest.mark.slow
def test_every_panel_shows_something_with_its_own_layout(tmp_path):
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (Debian: apt-get install xvfb mesa-vulkan-drivers)")
    try:
        viewer_binary()
    except Unavailable as e:
        pytest.skip(str(e))
    run = _run_recording(tmp_path / "run.rrd")
    front = _front_recording(tmp_path / "pareto.rrd")
    try:
        shots = screenshot_recordings([run, front], tmp_path / "shots", views=True, whole=False, size=WINDOW,
                                      scale=SCALE, log_file=tmp_path / "viewer.log")
    except Unavailable as e:
        pytest.skip(f"the viewer cannot run here: {e}")
    for path, tabs in ((run, RUN_TABS), (front, FRONT_TABS)):
        mine = [s for s in shots if s.recording == path]
        # its own layout, though both are open in one viewer: its tabs, and views of its own entities
        assert list(dict.fromkeys(s.tab for s in mine)) == tabs, path.name
        views = [s for s in mine if s.view is not None]
        assert len(views) >= len(tabs)
        for s in views:
            colored, bright = colored_and_bright(s.path)
            if s.view_class in ("TimeSeries", "3D"):
                assert colored >= MIN_COLORED, f"{path.name}, {s.tab}: {s.view!r} looks empty ({colored:.3%} colour)"
            else:
                assert bright >= MIN_BRIGHT, f"{path.name}, {s.tab}: {s.view!r} looks blank ({bright:.3%} ink)"
    run_views = {s.view for s in shots if s.recording == run and s.view}
    assert "Joint 3 torque M3 [N·m]" in run_views and "Summary" in run_views
    assert not run_views & {s.view for s in shots if s.recording == front and s.view}
