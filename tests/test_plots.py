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
from workcycle.sim.outputs.plots import FILES, require_matplotlib, write_front_plot, write_plots  # noqa: E402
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
    from workcycle.sim.outputs.plots import infeasible_band

    front, _ = _front((3712.25, 3.6123, True), (3342.62, 3.8629, True))
    rows = [_cap(3.3625, SimpleNamespace(feasible=False)), _cap(3.6127, SimpleNamespace(feasible=True)),
            _cap(3.7378, SimpleNamespace(feasible=False)), _cap(3.8629, SimpleNamespace(feasible=True))]
    assert infeasible_band(front, rows, 3.1739) == (3.1739, 3.6123)
    assert infeasible_band([], rows, 3.1739) == (3.1739, 3.8629)  # nothing found: every cap swept
    assert infeasible_band(front, rows, 3.6123) is None
