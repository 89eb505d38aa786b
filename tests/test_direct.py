"""Modules the other tests reach only through the jobs, tested on their own: the CMA-ES polish,
the scenario's cell reader, the recording's search and robustness parts, and the robust run's
choices."""

import math

import numpy as np
import pytest
from rerun.chunk import RrdReader

from workcycle.optimizer.arm.kinematics import end_effector
from workcycle.optimizer.base.errors import ScenarioError
from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.cell import fit_fields, read_arm, resolve_point
from workcycle.optimizer.scenario.loader import load, loads
from workcycle.optimizer.search.cma_polish import SIGMA_STOP, cma_polish
from workcycle.sim.jobs.commands import load_scenario
from workcycle.sim.jobs.robust_run import choose_robust, nominal_scenario
from workcycle.sim.recording.robust import log_robustness, robustness_tab
from workcycle.sim.recording.search import check_candidates, log_search, search_tabs

# The polish on a convex quadratic reaches its minimum to this distance in the unit box: its
# step shrinks geometrically until SIGMA_STOP or the budget.
_POLISH_REACH = 1e-6


def _bookkeeping(f, violation):
    """An evaluate() for cma_polish that keeps every point it was given and the best one
    (feasibility first), as the search's own does."""
    seen, best = [], {}

    def evaluate(xs):
        xs = np.atleast_2d(xs)
        seen.append(xs.copy())
        fs, vs = np.array([f(x) for x in xs]), np.array([violation(x) for x in xs])
        for x, fx, vx in zip(xs, fs, vs, strict=True):
            if not best or (vx, fx) < (best["v"], best["f"]):
                best.update(x=x.copy(), f=fx, v=vx)
        return fs, vs

    return evaluate, seen, best


def test_the_polish_finds_a_quadratics_minimum_in_the_box():
    lo, hi, centre = np.zeros(6), np.array([1.0, 2.0, 1.0, 4.0, 4.0, 4.0]), np.array([0.3, 1.1, 0.7, 2.0, 0.5, 3.9])
    evaluate, seen, best = _bookkeeping(lambda x: float(np.sum(((x - centre) / (hi - lo)) ** 2)), lambda x: 0.0)
    spreads = []
    cma_polish(evaluate, spreads.append, (lo + hi) / 2, lo, hi, np.random.default_rng(0), 3000, 0.2)
    points = np.concatenate(seen)
    lam = 4 + int(3 * math.log(6))
    assert len(points) <= 3000 and len(points) % lam == 0 and len(spreads) == len(seen)  # whole generations
    assert np.all((points >= lo) & (points <= hi))  # every sample clipped into the box
    assert np.max(np.abs(best["x"] - centre) / (hi - lo)) < _POLISH_REACH
    # the same generator gives the same polish, to the bit
    again, seen2, _ = _bookkeeping(lambda x: float(np.sum(((x - centre) / (hi - lo)) ** 2)), lambda x: 0.0)
    cma_polish(again, lambda s: None, (lo + hi) / 2, lo, hi, np.random.default_rng(0), 3000, 0.2)
    np.testing.assert_array_equal(np.concatenate(seen2), points)


def test_the_polish_ranks_feasibility_first():
    """The unconstrained minimum at x0 = 0.5 violates x0 <= 0.2: the polish ends on the bound."""
    lo, hi = np.zeros(2), np.ones(2)
    evaluate, _, best = _bookkeeping(lambda x: (x[0] - 0.5) ** 2 + (x[1] - 0.5) ** 2, lambda x: max(0.0, x[0] - 0.2))
    cma_polish(evaluate, lambda s: None, np.array([0.9, 0.9]), lo, hi, np.random.default_rng(1), 4000, 0.3)
    assert best["v"] == 0.0
    assert best["x"] == pytest.approx([0.2, 0.5], abs=1e-4)


def test_the_polish_stops_when_its_step_vanishes():
    """A flat function gives no ranking: the step still shrinks or the budget ends it; a budget
    smaller than one generation evaluates nothing."""
    evaluate, seen, _ = _bookkeeping(lambda x: 0.0, lambda x: 0.0)
    cma_polish(evaluate, lambda s: None, np.full(3, 0.5), np.zeros(3), np.ones(3), np.random.default_rng(2), 5, 0.2)
    assert seen == []  # λ = 7 > 5
    assert SIGMA_STOP > 0


# -- the cell reader ----------------------------------------------------------------------------
def test_read_arm_from_the_robot_fields_and_its_errors():
    t = {"robot": {"mjcf": "", "site": "", "lengths": [0.4, 1.0, 1.0], "masses": [0.9, 1.2, 1.0],
                   "com": [0.2, 0.5, 0.5], "inertia": [[0.05, 0.03, 0.05], [0.1, 0.1, 0.002], [0.1, 0.1, 0.002]],
                   "payload": 2.0, "gravity": 9.81}}
    arm, mjcf = read_arm(t, set(), None, None)
    assert mjcf is None and arm.lengths == (0.4, 1.0, 1.0) and arm.payload == 2.0
    with pytest.raises(ScenarioError, match=r"^robot.site: applies to robot.mjcf, which is not given$"):
        read_arm(t, {("robot", "site")}, None, None)


def test_resolve_point_in_closed_form_lands_on_the_point():
    arm = load().problem.arm
    point = [0.6, 0.8, 1.1]
    q = resolve_point("task.end", {"point": point, "reach": 1, "elbow": -1}, arm, None, "", True, None)
    np.testing.assert_allclose(end_effector(q, arm), point, rtol=0, atol=1e-12)  # forward kinematics: round-off
    assert q[2] < 0  # the elbow branch asked for
    with pytest.raises(ScenarioError, match=r"^task.start.joints: expected 3 angles"):
        resolve_point("task.start", {"joints": [0.0, 1.0]}, arm, None, "", True, None)
    with pytest.raises(ScenarioError, match=r"^task.start: solving a point from near needs the simulator"):
        resolve_point("task.start", {"point": point, "near": [0.0, 0.5, 0.5]}, arm, None, "", True, None)


def test_fit_fields_makes_every_per_joint_field_n_long():
    sc = loads("")
    t = {section: dict(values) for section, values in sc.resolved.items() if isinstance(values, dict)}
    t[""] = {k: v for k, v in sc.resolved.items() if not isinstance(v, dict)}
    t["limits"]["velocity"] = 2.0
    fit_fields(t, set(), 3)
    assert t["limits"]["velocity"] == [2.0, 2.0, 2.0]
    t["motion"]["model"] = ["scurve", "quintic"]
    with pytest.raises(ScenarioError, match=r"^motion.model: expected one model or 3"):
        fit_fields(t, set(), 3)


# -- the recording's search and robustness parts ------------------------------------------------
def _entities(path) -> set[str]:
    return {c.entity_path for c in RrdReader(path).stream().to_chunks()}


def test_the_search_part_logs_its_history_and_checks_candidates(tmp_path):
    import rerun as rr

    from workcycle.optimizer.search.optimize import optimize

    sc = load()
    history = optimize(sc.problem, np.random.default_rng(3), "paper", particles=20, iterations=4,
                       search=sc.search).history
    rec = rr.RecordingStream("workcycle-test")
    rec.save(tmp_path / "s.rrd")
    log_search(rec, history, 3, False)
    rec.disconnect()
    assert {"/search/chart/f_gap", "/search/chart/spread", "/search/summary"} <= _entities(tmp_path / "s.rrd")
    assert [t.name for t in search_tabs()] == ["Search convergence", "Candidates"]
    good = {"index": 0, "x": list(PAPER_X), "f": 1.0, "cycle_time": 8.0, "feasible": True, "passed": True,
            "reasons": []}
    assert check_candidates([good], 3)[0]["x"].shape == (6,)
    with pytest.raises(ValueError, match=r"^candidates\[0\]: missing key 'reasons'$"):
        check_candidates([{k: v for k, v in good.items() if k != "reasons"}], 3)
    with pytest.raises(ValueError, match=r"^candidates\[0\].x: expected 6 or 12 numbers, got shape \(5,\)$"):
        check_candidates([{**good, "x": [1.0] * 5}], 3)


@pytest.mark.slow
def test_the_robustness_part_logs_the_worst_case_and_the_plants(tmp_path):
    import rerun as rr

    from workcycle.sim.analysis.robustness import robustness
    from workcycle.sim.validate.checks import validate

    sc = load_scenario("robust")
    x = np.array([0.2146, 0.19316, 0.6090, 0.0, 0.0, 0.0])
    replay = validate(sc, x).replay
    rb = robustness(sc, x, 0, seed=0)
    rec = rr.RecordingStream("workcycle-test")
    rec.save(tmp_path / "r.rrd")
    log_robustness(rec, sc, replay, rb)
    rec.disconnect()
    entities = _entities(tmp_path / "r.rrd")
    assert {f"/robust/j{i}/{k}" for i in (1, 2, 3) for k in ("worst", "nominal", "limit")} | {"/robust/plants"} \
        <= entities
    assert robustness_tab(3).name == "Robustness"
    # the worst case over the box is never below the nominal plant's torque at the same states
    from workcycle.optimizer.arm.backend import worst_case
    from workcycle.optimizer.arm.dynamics import inverse_dynamics

    worst = worst_case(sc.problem.uncertainty, sc.problem.box_rows, replay.q_plan, replay.qd_plan, replay.qdd_plan,
                       sc.problem.arm)
    nominal = inverse_dynamics(replay.q_plan, replay.qd_plan, replay.qdd_plan, sc.problem.arm)
    assert np.all(worst >= np.abs(nominal) - 1e-9) and np.any(worst > np.abs(nominal) + 0.1)


# -- the robust run's choices ---------------------------------------------------------------------
def test_the_nominal_scenario_drops_the_box_only():
    sc = load_scenario("robust")
    nominal = nominal_scenario(sc)
    assert nominal.problem.uncertainty.empty and not sc.problem.uncertainty.empty
    assert nominal.problem.torque_reserve == sc.problem.torque_reserve and nominal.problem.arm == sc.problem.arm
    assert nominal_scenario(sc, 0.1).problem.torque_reserve == 0.1


@pytest.mark.slow
def test_choose_robust_takes_the_cheapest_candidate_every_plant_passes():
    from types import SimpleNamespace

    # a cycle with joint 3 at 1.4 mN·m from its limit: a payload 1 mg heavier leaves it within
    # its limits, one 50 g heavier does not (about 0.5 N·m more on joint 3)
    tight = SimpleNamespace(x=np.array([0.2146, 0.19316, 0.6090, 0.0, 0.0, 0.0]), f=4784.0, passed=True)
    failed = SimpleNamespace(x=PAPER_X, f=1.0, passed=False)  # failed the nominal replay: never tried
    chosen, rb = choose_robust(loads("[uncertainty]\npayload = 1e-6\nplants = 0\n"), [failed, tight], seed=0)
    assert chosen is tight and rb.passed == rb.plants == 2
    chosen, rb = choose_robust(loads("[uncertainty]\npayload = 0.05\nplants = 0\n"), [failed, tight], seed=0)
    assert chosen is None and (rb.passed, rb.plants) == (1, 2)  # the report of the cheapest tried
    assert rb.first_failures == {"required torque": 1}


# -- the command line's options no other test runs ------------------------------------------------
X_FEASIBLE = "0.2146,0.19316,0.6090,0,0,0"


def test_scenarios_lists_the_shipped_files(cli):
    import json
    import tomllib

    from workcycle.optimizer.scenario.loader import ASSETS, SWEEP_PREFIX

    # the package data, listed here by the file system; the sweep specs are not scenarios
    shipped = sorted(p for p in ASSETS.glob("*.toml") if not p.stem.startswith(SWEEP_PREFIX))
    code, out, err = cli("scenarios", "--json")
    assert (code, err) == (0, "")
    rows = json.loads(out)
    assert [r["name"] for r in rows] == [p.stem for p in shipped]
    assert [r["description"] for r in rows] == [tomllib.loads(p.read_text(encoding="utf-8")).get("description", "")
                                                for p in shipped]
    code, out, _ = cli("scenarios")
    assert code == 0 and [line.split()[0] for line in out.splitlines()[:-1]] == [p.stem for p in shipped]


def test_validate_open_loop_feeds_forward_only(cli):
    import json

    closed = json.loads(cli("validate", "--x", X_FEASIBLE, "--json")[1])
    code, out, _ = cli("validate", "--x", X_FEASIBLE, "--open-loop", "--json")
    opened = json.loads(out)
    assert code == 1 and opened["open_loop"] is True and closed["open_loop"] is False
    # without feedback the clamped arm drifts off the plan by far more than the PD loop allows
    assert max(opened["max_tracking_error"]) > 100 * max(closed["max_tracking_error"])
    assert opened["first_failure"] is not None and closed["passed"] is True


def test_regress_at_a_given_x(cli):
    import json

    code, out, err = cli("regress", "--x", X_FEASIBLE, "--samples", "10", "--json")
    doc = json.loads(out)
    assert (code, err) == (0, "") and doc["passed"] is True
    assert doc["x"] == [0.2146, 0.19316, 0.609, 0.0, 0.0, 0.0] and doc["samples"] == 10
    assert doc["max_abs_error"] < 1e-9  # mj_inverse against the closed form: round-off


@pytest.mark.slow
def test_run_with_plots_writes_and_verifies_the_figures(tmp_path, cli):
    import json
    from pathlib import Path

    from workcycle.sim.outputs.plots import FILES
    from workcycle.sim.outputs.rundir import verify_folder

    (tmp_path / "s.toml").write_text("[search]\nmax_evaluations = 300\n", encoding="utf-8")
    code, out, err = cli("run", tmp_path / "s.toml", "--out", tmp_path / "runs", "--plots", "--json")
    folder = Path(json.loads(out)["folder"])
    assert code in (0, 1) and "Traceback" not in err
    assert {p.name for p in folder.iterdir()} >= set(FILES.values()) | {"result.json", "recording.rrd"}
    verify_folder(folder)  # every PNG reads back whole


@pytest.mark.slow
def test_the_installed_console_script_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(sys.executable).with_name("workcycle")
    assert script.is_file(), "pip install -e . installs the workcycle command next to the interpreter"
    p = subprocess.run([str(script), "scenarios"], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert (p.returncode, p.stderr) == (0, "")
    assert p.stdout.splitlines()[0].startswith("arm6")  # the shipped scenarios, by name
    p = subprocess.run([str(script), "evaluate", "--x", "nan,1,1,0,0,0"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stdout == "" and p.stderr.count("\n") == 1
