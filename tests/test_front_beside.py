"""`workcycle pareto --beside`: another run's front read from its front.json and drawn on the same axes."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from workcycle.optimizer.base.errors import InputError
from workcycle.sim.outputs.front_beside import front_figure_beside, read_beside, write_front_plot_beside


def _write(tmp_path, doc) -> str:
    p = tmp_path / "front.json"
    p.write_text(json.dumps(doc), encoding="utf-8")
    return str(p)


def _doc():
    return {"scenario": "free_shape", "front": [
        {"cycle_time": 4.4, "f": 3122.9, "passed": True}, {"cycle_time": 3.61, "f": 3712.3, "passed": True}]}


def test_reads_a_front_in_increasing_cycle_time_from_the_file_or_its_folder(tmp_path):
    b = read_beside(_write(tmp_path, _doc()))
    assert (b.scenario, b.cycle_time, b.f, b.passed) == ("free_shape", [3.61, 4.4], [3712.3, 3122.9], [True, True])
    assert read_beside(tmp_path).to_dict() == b.to_dict()


@pytest.mark.parametrize("doc, reason", [
    ("not json", "is not JSON"),
    ({"front": []}, "is not the front.json of a `workcycle pareto` run"),
    ({"scenario": "x", "front": [{"cycle_time": "4", "f": 1.0, "passed": True}]}, "front[0] needs finite"),
    ({"scenario": "x", "front": [{"cycle_time": 4.0, "f": float("nan"), "passed": True}]}, "front[0] needs finite"),
])
def test_bad_files_are_one_line_naming_the_flag(tmp_path, doc, reason):
    p = tmp_path / "front.json"
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    with pytest.raises(InputError) as e:
        read_beside(p)
    assert e.value.field == "--beside" and reason in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(InputError, match="no such file"):
        read_beside(tmp_path / "missing.json")


def test_both_fronts_share_the_axes(tmp_path):
    front = [SimpleNamespace(index=0, f=2100.0, cycle_time=3.9, passed=True),
             SimpleNamespace(index=1, f=1956.4, cycle_time=5.06, passed=True)]
    slopes = [{"cycle_time": [3.9, 5.06], "dt": 1.16, "df_dt": (1956.4 - 2100.0) / 1.16}]
    rows = [SimpleNamespace(cap=5.3, found=SimpleNamespace(f=1956.4, cycle_time=5.06, feasible=True))]
    beside = read_beside(_write(tmp_path, _doc()))
    top = front_figure_beside(SimpleNamespace(name="spline"), front, rows, slopes, 3.13, beside).axes[0]
    lines = {ln.get_label(): ln for ln in top.get_lines()}
    t, f = (np.asarray(a) for a in lines["front of 'free_shape' (its own run)"].get_data())
    np.testing.assert_array_equal(f[:2], [3712.3, 3122.9])
    np.testing.assert_array_equal(t[:2], [3.61, 4.4])
    assert "front: cheapest known cycle with t_k <= x" in lines
    lo, hi = top.get_ylim()
    assert lo < 1956.4 and hi > 3712.3  # both fronts in view
    write_front_plot_beside(tmp_path / "front.png", SimpleNamespace(name="spline"), front, rows, slopes, 3.13, beside)
    assert (tmp_path / "front.png").stat().st_size > 10_000
