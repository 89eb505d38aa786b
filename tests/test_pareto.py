"""`workcycle pareto`: a monotone front, every point validated, a complete run folder, bad input.

The end-to-end runs use a scenario with gravity lowered to 3 m/s²: there, unlike the paper's
scenario (where joint 3's torque limit makes the cheapest cycle also the shortest feasible one),
a shorter cycle costs more, so the front has more than one point and its monotonicity is a real
check.
"""

import dataclasses
import json

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
from conftest import run_cli
from rerun.chunk import RrdReader

from workcycle.optimizer.scenario.loader import loads
from workcycle.optimizer.search import pareto
from workcycle.sim.jobs import pareto as pareto_job
from workcycle.sim.validate.checks import validate

# Low gravity gives an interior optimum (about 5.4 s) above the shortest feasible cycle (about
# 4.2 s); the small budget keeps the test fast and the front still has at least two points.
LOW_GRAVITY = 'name = "lowg"\nseed = 3\n[robot]\ngravity = 3.0\n[search]\nmax_evaluations = 8000\n'
POINTS = 3
# A front with one point would make the monotonicity checks vacuous.
MIN_FRONT_POINTS = 2
# Rerun stores a duration timeline in integer nanoseconds (rounded): half a nanosecond, plus
# float round-off of the seconds.
TIME_RESOLUTION = 0.5e-9 + 1e-15


@pytest.fixture(scope="module")
def lowg(tmp_path_factory):
    base = tmp_path_factory.mktemp("pareto")
    scenario = base / "lowg.toml"
    scenario.write_text(LOW_GRAVITY)
    out = base / "runs"
    code, stdout, stderr = run_cli("pareto", str(scenario), "--points", str(POINTS), "--out", str(out), "--plots")
    (folder,) = list(out.iterdir())
    doc = json.loads((folder / "front.json").read_text())
    return loads(LOW_GRAVITY), code, stdout, stderr, folder, doc


@pytest.mark.slow  # the front of the lowg fixture: about 20 s of search
def test_exit_0_and_a_complete_folder(lowg):
    _, code, stdout, stderr, folder, doc = lowg
    assert code == 0, stderr
    assert folder.name.endswith("-lowg-pareto-s3")
    assert sorted(p.name for p in folder.iterdir()) == sorted(pareto_job.FILES.values())
    assert all((folder / name).stat().st_size > 0 for name in pareto_job.FILES.values())
    assert (folder / "front.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert loads((folder / "scenario.toml").read_text()).problem.arm.gravity == 3.0
    assert doc["passed"] and doc["seed"] == 3 and doc["points"] == POINTS
    assert set(doc["versions"]) >= {"python", "numpy", "mujoco", "rerun-sdk"}
    assert set(doc["timings_s"]) >= {"search", "validation", "recording", "plots", "total"}
    assert len(doc["sweep"]) == POINTS
    assert f"run folder: {folder}" in stdout and "verdict: passed" in stdout
    assert "how much does a second of cycle time cost?" in stdout and "df/dt_k =" in stdout


@pytest.mark.slow  # the front of the lowg fixture: about 20 s of search
def test_the_front_is_monotone(lowg):
    *_, doc = lowg
    front = doc["front"]
    assert len(front) >= MIN_FRONT_POINTS
    t = np.array([p["cycle_time"] for p in front])
    f = np.array([p["f"] for p in front])
    assert np.all(np.diff(t) > 0), t
    assert np.all(np.diff(f) < 0), f  # a longer cycle never costs more
    assert [p["index"] for p in front] == list(range(len(front)))
    for s, a, b in zip(doc["slopes"], front[:-1], front[1:], strict=True):
        assert s["df_dt"] == pytest.approx((b["f"] - a["f"]) / (b["cycle_time"] - a["cycle_time"]))
        assert s["df_dt"] < 0


@pytest.mark.slow  # the front of the lowg fixture: about 20 s of search
def test_front_points_are_feasible_and_validate(lowg):
    sc, *_, doc = lowg
    for p in doc["front"]:
        x = np.array(p["x"])
        assert x.shape == (sc.problem.dim,)
        at = dataclasses.replace(sc, problem=dataclasses.replace(sc.problem, cycle_cap=p["cap"]))
        ev = at.problem.evaluate(x, refine="all")
        assert ev.feasible[0] and p["feasible"]
        assert ev.f[0] == pytest.approx(p["f"], rel=1e-12)
        assert ev.cycle_time[0] == pytest.approx(p["cycle_time"], rel=1e-12) and p["cycle_time"] <= p["cap"]
        assert np.all(np.array(p["peak_torque"]) <= sc.problem.torque_limit)
        assert p["rms_torque"] == pytest.approx(np.sqrt(p["f"] / (p["cycle_time"] * sc.problem.weights.sum())))
        assert p["passed"] and p["reasons"] == [] and p["validation"]["passed"]
        assert validate(at, x, keep_replay=False).passed  # the verdict is reproducible


@pytest.mark.slow  # the front of the lowg fixture: about 20 s of search
def test_each_cap_names_its_cheapest_admissible_front_point(lowg):
    *_, doc = lowg
    front = doc["front"]
    caps = [r["cap"] for r in doc["sweep"]]
    assert caps == sorted(caps) and caps[-1] <= doc["range"]["scenario_cap"]
    assert caps[0] > doc["range"]["shortest_cycle"]
    for r in doc["sweep"]:
        admissible = [p for p in front if p["cycle_time"] <= r["cap"]]
        if not admissible:
            assert r["best_front_point"] is None
            continue
        best = min(admissible, key=lambda p: p["f"])
        assert (r["best_front_point"], r["best_f"]) == (best["index"], best["f"])
        if r["search"] is not None and r["search"]["feasible"]:
            assert r["best_f"] <= r["search"]["f"]  # the front never loses a cycle found
    # the search under the scenario's cap is a candidate too
    if doc["anchor"]["feasible"]:
        assert min(p["f"] for p in front) <= doc["anchor"]["f"]


def _read(path):
    """entity path -> list of record batches."""
    out = {}
    for chunk in RrdReader(path).stream().to_chunks():
        out.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return out


@pytest.mark.slow  # the front of the lowg fixture: about 20 s of search
def test_recording_holds_the_front(lowg):
    *_, folder, doc = lowg
    path = folder / "recording.rrd"
    assert len(RrdReader(path).blueprints()) == 1, "the default blueprint must ship in the file"
    rec = _read(path)
    for entity in ("/front/f", "/front/passed/f", "/front/cycle_time", "/front/cap", "/front/slope",
                   "/front/peak_torque/j1", "/front/peak_torque/j3", "/front/rms_torque", "/front/chart",
                   "/front/table",
                   "/sweep/best_f", "/sweep/search_f"):
        assert entity in rec, entity
    assert "/front/failed/f" not in rec  # every point passed
    batches = [b for b in rec["/front/f"] if "front_point" in b.schema.names]
    idx = pa.concat_arrays([b.column("front_point") for b in batches]).to_numpy()
    tk = pa.concat_arrays([b.column("cycle_time") for b in batches]).cast(pa.int64()).to_numpy()
    vals = pc.list_flatten(pa.concat_arrays([b.column("Scalars:scalars") for b in batches])).to_numpy()
    order = np.argsort(idx)
    np.testing.assert_array_equal(idx[order], np.arange(len(doc["front"])))
    np.testing.assert_array_equal(vals[order], [p["f"] for p in doc["front"]])
    np.testing.assert_allclose(tk[order] * 1e-9, [p["cycle_time"] for p in doc["front"]],
                               rtol=0, atol=TIME_RESOLUTION)


def test_pareto_front_drops_dominated_points_only():
    t = np.array([5.0, 4.0, 6.0, 4.5, 4.0001, 7.0, 4.5, 5.0])
    f = np.array([100.0, 130.0, 90.0, 120.0, 129.99, 95.0, 121.0, 100.0])
    keep = pareto.pareto_front(t, f)
    # 7.0 costs more than 6.0, the second 4.5 more than the first, the second 5.0 is a copy;
    # the near-copy 4.0001 (0.01 % cheaper than 4.0) stays: it is beaten by nothing
    np.testing.assert_array_equal(keep, [1, 4, 3, 0, 2])
    assert np.all(np.diff(t[keep]) > 0) and np.all(np.diff(f[keep]) < 0)
    assert pareto.pareto_front([], []).shape == (0,)


@pytest.mark.parametrize("seed", range(5))
def test_pareto_front_is_the_non_dominated_set(seed):
    """Against the definition, point by point, on random clouds with ties in both t_k and f."""
    rng = np.random.default_rng(seed)
    t = rng.integers(0, 12, 60).astype(float)
    f = rng.integers(0, 12, 60).astype(float)
    keep = pareto.pareto_front(t, f)
    beaten = [np.any((t <= t[i]) & (f <= f[i]) & ((t < t[i]) | (f < f[i]))) for i in range(t.size)]
    expected = {(t[i], f[i]) for i in range(t.size) if not beaten[i]}
    assert sorted((t[i], f[i]) for i in keep) == sorted(expected)  # each non-dominated value once


def test_sweep_range_spans_fastest_motion_to_optimum():
    sc = loads(LOW_GRAVITY)
    t_fast = pareto.shortest_cycle(sc.problem)
    assert t_fast == pytest.approx(3.604 / 1.15 + 0.2)  # joint 3: |s3| / v_max + 2·t_a + t_z
    lo, hi = pareto.sweep_range(sc.problem, 5.0)
    assert lo == pytest.approx((1 + pareto.LOW_MARGIN) * t_fast)
    assert hi == pytest.approx((1 + pareto.HIGH_MARGIN) * 5.0)
    assert pareto.sweep_range(sc.problem, 9.9)[1] == sc.problem.cycle_cap  # never above the cap
    assert pareto.sweep_range(sc.problem, None)[1] == sc.problem.cycle_cap
    tight = dataclasses.replace(sc.problem, cycle_cap=t_fast * 1.001)
    lo, hi = pareto.sweep_range(tight, None)
    assert t_fast < lo < hi


def test_a_failing_verdict_exits_1_with_a_complete_folder(tmp_path):
    scenario = tmp_path / "strict.toml"
    scenario.write_text(LOW_GRAVITY.replace("8000", "2000") + "[validation]\nmax_tracking_error = 0.0\n")
    code, stdout, _ = run_cli("pareto", str(scenario), "--points", "2", "--out", str(tmp_path / "runs"), "--json")
    assert code == 1
    doc = json.loads(stdout)
    assert not doc["passed"] and doc["front"] and doc["reasons"]
    assert all(not p["passed"] and any("tracking" in r for r in p["reasons"]) for p in doc["front"])
    (folder,) = list((tmp_path / "runs").iterdir())
    assert sorted(p.name for p in folder.iterdir()) == ["front.json", "recording.rrd", "scenario.toml"]


@pytest.mark.parametrize("args,message", [
    (["--points", "1"], "argument --points: must be >= 2, got 1"),
    (["--points", "-3"], "argument --points: must be >= 2, got -3"),
    (["--points", "two"], "argument --points: expected a whole number, got 'two'"),
    (["--seed", "-1"], "argument --seed: must be >= 0, got -1"),
    (["{tmp}/nope.toml"], "scenario: no such file"),
    (["{tmp}/bad.toml"], "robot.payload: must be >= 0, got -1"),
    (["--out", "{tmp}/file"], "--out: cannot create"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, message):
    (tmp_path / "bad.toml").write_text("[robot]\npayload = -1\n")
    (tmp_path / "file").write_text("not a folder")
    argv = ["pareto"] + [a.format(tmp=tmp_path) for a in args]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "runs")]
    code, stdout, stderr = run_cli(*argv)
    assert (code, stdout) == (2, "")
    assert stderr.startswith("workcycle: error: ") and message in stderr and stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "file"]
    assert (tmp_path / "file").read_text() == "not a folder"


def _fake_search(x_of):
    """A stand-in for pareto._search that returns the fixture's first front point at once."""
    def search(problem, cap, rng, search, max_evaluations, anchor=False, init=None):
        x = np.array(x_of)
        pr = dataclasses.replace(problem, cycle_cap=float(cap))
        ev = pr.evaluate(x, refine="all")
        return pareto.Found(float(cap), x, float(ev.f[0]), float(ev.cycle_time[0]), ev.peak_torque[0],
                            bool(ev.feasible[0]), float(ev.violation[0]), 1, 0.0, anchor)
    return search


@pytest.mark.slow  # the front of the lowg fixture: about 20 s of search
@pytest.mark.parametrize("where, error", [("recording", KeyboardInterrupt), ("front.json", OSError)])
def test_a_failure_while_writing_leaves_no_folder(lowg, tmp_path, monkeypatch, where, error):
    sc, *_, doc = lowg
    monkeypatch.setattr(pareto, "_search", _fake_search(doc["front"][0]["x"]))

    def boom(*a, **k):
        raise error("disk full") if error is OSError else error

    monkeypatch.setattr(pareto_job, "write_front_recording" if where == "recording" else "versions", boom)
    with pytest.raises(error) as e:  # the failure itself, not another raised on the way out
        pareto_job.run(sc, 1, tmp_path, points=2)
    assert type(e.value) is error
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow  # the front of the lowg fixture: about 20 s of search
def test_a_second_run_never_overwrites_the_first(lowg, tmp_path, monkeypatch):
    sc, *_, doc = lowg
    monkeypatch.setattr(pareto, "_search", _fake_search(doc["front"][0]["x"]))
    first = pareto_job.run(sc, 1, tmp_path, points=2)
    before = (first.folder / "front.json").read_bytes()
    second = pareto_job.run(sc, 1, tmp_path, points=2)
    assert first.folder != second.folder and first.folder.parent == second.folder.parent
    assert (first.folder / "front.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([first.folder.name, second.folder.name])
