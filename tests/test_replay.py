"""Torque-controlled replay in MuJoCo and its checks."""

from __future__ import annotations

import dataclasses
import json

import mujoco
import numpy as np
import pytest

from workcycle.optimizer.arm.dynamics import inverse_dynamics
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.loader import load, loads
from workcycle.sim.analysis.robustness import PerturbationRanges, box_plants, robustness
from workcycle.sim.app.cli import main
from workcycle.sim.plant.model import Plant
from workcycle.sim.validate.checks import Check, assess, validate
from workcycle.sim.validate.replay import plan_times, replay

#: A feasible cycle near the paper's optimum, found by a local search on the analytic model:
#: f = 4784.2, t_k = 6.809 s, continuous peaks (8.359, 49.984, 29.989) N·m, so joints 2 and 3
#: sit within 0.02 N·m of their limits. `workcycle evaluate --x 0.467,0.595,0.605,0.85,0,0.652`.
X_FEASIBLE = np.array([0.467, 0.595, 0.605, 0.85, 0.0, 0.652])

# MuJoCo's inverse dynamics of the nominal plant equals the analytic model to round-off [N·m].
_TORQUE_ROUNDOFF = 1e-9
# With the exact model, mid-step feed-forward and PD, only the 1 ms zero-order hold separates the
# simulated arm from the plan (~3e-7 rad). This bound is 30x that, and 100x below the default
# max_tracking_error, so a controller or model fault of any size shows [rad].
_EXACT_TRACKING = 1e-5
# The sampled peak at 1 ms lies below the continuous peak by at most jerk-limited curvature over
# half a step; at the paper's x* the sharpest peak (joint 3) loses 2.5 mN·m [N·m].
_SAMPLED_PEAK_SLACK = 5e-3
# "Large" open-loop error: the clamped arm falls away from the plan by radians, not micro-radians.
_OPEN_LOOP_LARGE = 0.1  # rad


@pytest.fixture(scope="module")
def scenario():
    return load()


@pytest.fixture(scope="module")
def feasible(scenario):
    return validate(scenario, X_FEASIBLE)


@pytest.fixture(scope="module")
def paper(scenario):
    return validate(scenario, PAPER_X)


@pytest.fixture(scope="module")
def paper_open_loop(scenario):
    return validate(scenario, PAPER_X, open_loop=True)


def test_the_feasible_point_is_feasible_on_the_analytic_model(scenario):
    ev = scenario.problem.evaluate(X_FEASIBLE, refine="all")
    assert ev.feasible[0]
    # ... and it sits near its limits, so passing the replay means something.
    assert np.all(scenario.problem.torque_limit[1:] - ev.peak_torque[0, 1:] < 0.02)


def test_a_feasible_optimum_passes(feasible):
    assert feasible.passed, feasible.reasons
    assert feasible.reasons == ()
    assert all(c.passed for c in feasible.checks)
    assert feasible.first_failure is None
    assert np.all(feasible.max_tracking_error < _EXACT_TRACKING)
    assert feasible.final_position_error < _EXACT_TRACKING
    assert np.all(feasible.peak_required_torque <= feasible.torque_limit)
    assert feasible.saturated_steps == 0
    assert feasible.warnings == {} and feasible.contacts == ()


def test_replay_arrays_are_complete_and_consistent(scenario, feasible):
    r = feasible.replay
    dt = scenario.validation.timestep
    n = len(r.time)
    np.testing.assert_allclose(np.diff(r.time), dt, rtol=0, atol=1e-12)
    assert r.time[0] == 0.0 and r.time[r.end_index] >= r.cycle_time > r.time[r.end_index - 1]
    for name in ("q_plan", "qd_plan", "qdd_plan", "q_sim", "qd_sim", "tau_ff", "tau_cmd", "tau_applied",
                 "tau_required", "ee_plan", "ee_sim"):
        a = getattr(r, name)
        assert a.shape == (n, 3), name
        assert np.all(np.isfinite(a)), name
        assert not a.flags.writeable, name
    # The drives clamp the command at the limits, exactly.
    np.testing.assert_array_equal(r.tau_applied, np.clip(r.tau_cmd, -r.torque_limit, r.torque_limit))
    # The plant's inverse dynamics along the plan is the analytic model's, at the step times.
    want = inverse_dynamics(r.q_plan, r.qd_plan, r.qdd_plan, scenario.problem.arm)
    np.testing.assert_allclose(r.tau_required, want, rtol=0, atol=_TORQUE_ROUNDOFF)
    # The feed-forward is the analytic torque of each step's midpoint.
    np.testing.assert_allclose(r.ff_time, r.time + dt / 2, rtol=0, atol=1e-12)
    q, qd, qdd = scenario.problem.trajectory(X_FEASIBLE, r.ff_time)
    np.testing.assert_array_equal(r.tau_ff, inverse_dynamics(q, qd, qdd, scenario.problem.arm))
    # The arm starts at rest at A and the plan ends at B.
    np.testing.assert_array_equal(r.q_sim[0], scenario.problem.q_start)
    np.testing.assert_allclose(r.q_plan[-1], scenario.problem.q_end, rtol=0, atol=1e-12)


def test_paper_optimum_fails_on_the_torque_its_plan_needs(scenario, paper):
    assert not paper.passed
    req = paper.check(Check.REQUIRED_TORQUE)
    assert not req.passed
    assert paper.first_failure is Check.REQUIRED_TORQUE
    # The closed loop itself is fine: only the plan asks too much.
    assert set(paper.failed) == {Check.REQUIRED_TORQUE}
    ev = scenario.problem.evaluate(PAPER_X, refine="all")
    lim = scenario.problem.torque_limit
    tau = paper.replay.tau_required
    for j in (1, 2):  # joints 2 and 3
        excess = np.abs(tau[:, j]) - lim[j]
        k = int(np.argmax(excess))
        cont_excess = ev.peak_torque[0, j] - lim[j]
        assert 0 < excess[k] <= cont_excess + _TORQUE_ROUNDOFF
        assert excess[k] >= cont_excess - _SAMPLED_PEAK_SLACK
        assert abs(paper.replay.time[k] - ev.peak_time[0, j]) <= scenario.validation.timestep
        # The report names the joint, the time and the amount.
        assert f"joint {j + 1} needs {abs(tau[k, j]):.4f} N·m at t = {paper.replay.time[k]:.3f} s, " \
               f"{excess[k]:.4f} N·m over" in req.detail
    assert np.all(np.abs(tau[:, 0]) < lim[0])
    assert "joint 1" not in req.detail
    assert paper.reasons[0].startswith("required torque: joint 2 needs 50.01")
    # Clipped by about 0.01 and 0.04 N·m, the drives still track well.
    assert paper.check(Check.SATURATION).passed
    assert np.all(paper.max_tracking_error < _EXACT_TRACKING)


def test_paper_optimum_open_loop_falls_away(paper_open_loop):
    r = paper_open_loop
    assert not r.passed
    assert r.open_loop
    assert r.max_tracking_error.max() > _OPEN_LOOP_LARGE
    assert Check.TRACKING in r.failed and Check.FINAL_POSITION in r.failed
    # Without PD the command is the feed-forward alone.
    np.testing.assert_array_equal(r.replay.tau_cmd, r.replay.tau_ff)


def test_open_loop_falls_away_even_where_nothing_clamps(scenario):
    """The arm is an unstable (inverted) double pendulum: open loop, the feasible cycle's
    feed-forward never reaches a limit and the arm still leaves the plan."""
    r = validate(scenario, X_FEASIBLE, open_loop=True, keep_replay=False)
    assert r.saturated_steps == 0
    assert r.max_tracking_error.max() > _OPEN_LOOP_LARGE


def test_heavier_payload_makes_the_nominal_optimum_fail(scenario, feasible):
    assert feasible.passed
    arm = scenario.problem.arm
    heavy = validate(scenario, X_FEASIBLE, plant=Plant(arm.replace(payload=1.2 * arm.payload)),
                     keep_replay=False)
    assert not heavy.passed
    assert Check.REQUIRED_TORQUE in heavy.failed
    assert any(reason.startswith("required torque: joint 2 needs") for reason in heavy.reasons)
    assert heavy.peak_required_torque[1] > heavy.torque_limit[1]
    assert heavy.plant.arm.payload == pytest.approx(2.4)


def test_step_feedforward_lags_by_half_a_step(scenario, feasible):
    """Feed-forward at the step start: tracking error of a few 1e-5 rad, and PD corrections that
    push a plan sitting on its limit over it (module docstring of sim/validate/replay.py)."""
    step = validate(scenario, X_FEASIBLE, feedforward="step", keep_replay=False)
    assert 1e-5 < step.max_tracking_error.max() < 1e-4
    assert step.max_tracking_error.max() > 10 * feasible.max_tracking_error.max()
    assert step.max_saturation_excess > feasible.max_saturation_excess


def test_saturation_counts_clamped_steps(scenario):
    fast = np.array([0.9, 0.9, 0.9, 0.0, 0.0, 0.0])  # far beyond every limit
    r = validate(scenario, fast, keep_replay=True)
    sat = r.check(Check.SATURATION)
    assert not sat.passed
    rp = r.replay
    clamped = np.any(np.abs(rp.tau_cmd) > rp.torque_limit, axis=1)
    assert r.saturated_steps == int(clamped.sum()) > 0
    assert r.max_saturation_excess == pytest.approx(float(np.max(np.abs(rp.tau_cmd) - rp.torque_limit)))
    assert np.all(np.abs(rp.tau_applied) <= rp.torque_limit)


def test_contacts_are_reported_and_fail_on_request():
    sc = loads('[task]\nend = { point = [1.0, 0.5, 0.02], reach = 1, elbow = 1 }\n'
               '[validation]\nfail_on_contact = true\n')
    r = replay(sc, np.array([0.4, 0.4, 0.4, 0.0, 0.0, 0.0]))
    pairs = {c.bodies for c in r.contacts}
    assert ("world", "payload") in pairs
    failing = assess(r, sc.validation)
    assert Check.CONTACT in failing.failed
    assert any(reason.startswith("contact: the arm touches: world-payload from t = ") for reason in failing.reasons)
    lenient = assess(r, dataclasses.replace(sc.validation, fail_on_contact=False))
    assert Check.CONTACT not in lenient.failed
    assert lenient.check(Check.CONTACT).status == "warn"  # named, never shown as ok
    assert lenient.contacts == failing.contacts


def test_divergence_is_caught(tmp_path, monkeypatch, capfd):
    sc = loads("[limits]\ntorque = 1e9\n[validation]\nkp = 1e9\n")  # unstable gains, no clamp
    # MuJoCo's process-wide warning handler is neither called nor replaced by a replay, and
    # nothing is printed or logged (MuJoCo's default writes MUJOCO_LOG.TXT in the working folder).
    monkeypatch.chdir(tmp_path)
    called: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(called.append)
    try:
        r = validate(sc, X_FEASIBLE)
    finally:
        mujoco.set_mju_user_warning(previous)
    assert called == []
    assert capfd.readouterr() == ("", "")
    assert list(tmp_path.iterdir()) == []
    sim = r.check(Check.SIMULATION)
    assert not sim.passed
    assert "mjWARN_BADQACC" in r.warnings
    # data.warning's counts: every step from the divergence on raises each of these.
    assert set(r.warnings) == {"mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC", "mjWARN_BADCTRL"}
    assert all(n > 1 for n in r.warnings.values())
    assert sim.value == sum(r.warnings.values()) + int((~np.isfinite(r.replay.q_sim).all(axis=1)).sum())
    assert "non-finite state" in sim.detail
    assert "MuJoCo: Nan, Inf or huge value in QPOS at DOF " in sim.detail
    assert r.reasons[0].startswith("simulation: mjWARN_BADQPOS x")
    assert np.isinf(r.max_tracking_error).any()


def test_a_diverged_report_is_strict_json_with_nulls():
    """The report leaves non-finite values (a diverged replay) to the one JSON policy of the
    output layer, which writes them as null."""
    jsonio = pytest.importorskip("workcycle.sim.outputs.jsonio")
    sc = loads("[limits]\ntorque = 1e9\n[validation]\nkp = 1e9\n")
    r = validate(sc, X_FEASIBLE, keep_replay=False)
    assert np.isinf(r.max_tracking_error).all()
    out = json.loads(jsonio.dumps(r.to_dict()))
    assert out["max_tracking_error"] == [None, None, None]
    assert out["final_position_error"] is None
    checks = {c["check"]: c for c in out["checks"]}
    assert checks["simulation"]["passed"] is False
    assert checks["tracking"]["value"] is None and checks["tracking"]["passed"] is False


def test_plan_times_reject_cycles_that_cannot_be_replayed(scenario):
    with pytest.raises(InputError, match=r"^x: every joint that moves needs a positive velocity$") as e:
        plan_times(scenario, [0.0, 0.5, 0.5, 0.0, 0.0, 0.0])
    assert (e.value.field, e.value.reason) == ("x", "every joint that moves needs a positive velocity")
    with pytest.raises(InputError, match=r"^x: the cycle lasts 1270 s, beyond the replay horizon of 20 s"):
        plan_times(scenario, [0.001, 0.5, 0.5, 0.0, 0.0, 0.0])
    with pytest.raises(InputError) as e:
        plan_times(scenario, [0.5, 0.5, 0.5, -1.0, 0.0, 0.0])
    assert str(e.value) == ("x: start times must be >= 0 (the replay starts at rest at A at t = 0), "
                            "got [-1.0, 0.0, 0.0]")
    with pytest.raises(InputError) as e:
        replay(scenario, X_FEASIBLE, feedforward="late")
    assert e.value.field == "feedforward"
    assert str(e.value) == "feedforward: expected one of midpoint, step, got 'late'"
    t, end = plan_times(scenario, X_FEASIBLE)
    tk = float(scenario.problem.evaluate(X_FEASIBLE).cycle_time[0])
    assert t[end] >= tk > t[end - 1]
    assert t[-1] == t[end]  # no settle time in the paper's scenario


def test_box_plants_are_its_vertices_then_reproducible_random_plants(scenario):
    nominal = Plant(scenario.problem.arm)
    box = PerturbationRanges(payload=0.4, damping=0.3, friction=0.4, armature=0.05).box(2.0, 3)  # payload [kg]
    a = box_plants(nominal, box, 30, seed=5)
    assert a == box_plants(nominal, box, 30, seed=5)
    assert a != box_plants(nominal, box, 30, seed=6)
    kinds = [k for _, k in a]
    assert kinds == ["vertex"] * 16 + ["random"] * 30
    vertices = {(p.arm.payload, p.damping, p.frictionloss, p.armature) for p, k in a if k == "vertex"}
    assert len(vertices) == 16 and {v[0] for v in vertices} == {1.6, 2.4}
    assert {v[1] for v in vertices} == {(0.0,) * 3, (0.3,) * 3}
    pay = np.array([p.arm.payload for p, k in a if k == "random"])
    assert np.all((pay >= 1.6) & (pay <= 2.4)) and pay.min() < 2.0 < pay.max()
    for name, hi in (("damping", 0.3), ("frictionloss", 0.4), ("armature", 0.05)):
        v = np.array([getattr(p, name) for p, k in a if k == "random"])
        assert np.all((v >= 0) & (v <= hi)) and v.max() > hi / 2
    # the payload's half-width is in kg, as uncertainty.payload's; the default is ±10 % of nominal
    assert PerturbationRanges().box(3.0, 3).payload == pytest.approx(0.3, rel=1e-15)
    with pytest.raises(InputError, match=r"^ranges.payload: the range ±2.5 kg reaches below 0 kg from the "
                                         r"payload's 2 kg$") as e:
        PerturbationRanges(payload=2.5).box(2.0, 3)
    assert e.value.field == "ranges.payload"
    with pytest.raises(InputError) as e:
        PerturbationRanges(friction=-0.1)
    assert (e.value.field, str(e.value)) == ("ranges.friction", "ranges.friction: must be a finite number in "
                                                                "[0, 1e+06], got -0.1")


def test_robustness_of_an_optimum_on_its_limits(scenario):
    # Zero ranges reproduce the nominal plant: everything passes.
    same = robustness(scenario, X_FEASIBLE, 2, seed=0, ranges=PerturbationRanges(0, 0, 0, 0))
    assert same.passed == same.plants == 3 and same.vertices == 1 and same.first_failures == {}
    # Friction alone asks for more torque than a plan on its limit has.
    rough = robustness(scenario, X_FEASIBLE, 2, seed=0,
                       ranges=PerturbationRanges(payload=0, damping=0, friction=0.1, armature=0))
    assert rough.vertices == 2 and rough.vertices_passed == 1  # the vertex without friction passes
    assert rough.first_failures == {"required torque": 3}
    assert rough.passed == 1 and rough.plants == 4
    failed = [r for r in rough.reports if not r.passed]
    assert all(Check.REQUIRED_TORQUE in r.failed for r in failed)
    # A perturbed plant is not judged on the analytic model's fidelity.
    assert all(r.check(Check.TORQUE_DEVIATION).detail.startswith("not applied") for r in rough.reports)


# -- command line -----------------------------------------------------------------------------
_JSON_KEYS = {"passed", "reasons", "max_tracking_error", "final_position_error", "peak_required_torque",
              "peak_commanded_torque", "torque_limit", "saturated_steps", "warnings", "contacts"}


def test_cli_validate_exit_codes_and_json(capsys, tmp_path):
    x = ",".join(str(v) for v in X_FEASIBLE)
    assert main(["validate", "--x", x]) == 0
    assert "verdict: passed" in capsys.readouterr().out
    assert main(["validate", "--x", ",".join(str(v) for v in PAPER_X), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert _JSON_KEYS <= set(out)
    assert out["passed"] is False and out["reasons"][0].startswith("required torque: joint 2")
    assert len(out["max_tracking_error"]) == len(out["peak_required_torque"]) == 3
    # --result reads x from a JSON file such as `workcycle optimize --json` writes.
    res = tmp_path / "result.json"
    res.write_text(json.dumps({"x": X_FEASIBLE.tolist(), "f": 4784.2}), encoding="utf-8")
    assert main(["validate", "--result", str(res), "--json", "--perturb", "2",
                 "--perturb-payload", "0", "--perturb-damping", "0", "--perturb-friction", "0",
                 "--perturb-armature", "0"]) == 0
    out = json.loads(capsys.readouterr().out)
    # zero ranges: the one vertex, the nominal plant, and 2 random plants equal to it
    assert out["passed"] is True and out["perturbed"]["plants"] == 3 and out["perturbed"]["passed"] == 3


def test_cli_validate_perturbed_plants_fail(capsys):
    x = ",".join(str(v) for v in X_FEASIBLE)
    assert main(["validate", "--x", x, "--perturb", "2", "--perturb-seed", "4", "--perturb-payload", "0",
                 "--perturb-damping", "0", "--perturb-armature", "0"]) == 1
    out = capsys.readouterr().out
    assert "verdict: passed" in out
    assert "perturbed plants: 1 of 4 pass (1 of 2 vertices; random seed 4;" in out
    assert "fails first: required torque 3" in out


@pytest.mark.parametrize("content, message", [
    (None, "--result: no such file '{p}'"),
    ("{", "--result: '{p}' is not JSON: Expecting property name enclosed in double quotes at line 1"),
    ('{"f": 1}', "--result: '{p}' has no key \"x\""),
    ('{"x": [1, 2, 3]}', "--result: x in '{p}' has 3 numbers, this scenario's x has 6: the file was made for "
                         "another scenario (name it, e.g. the run folder's scenario.toml)"),
    ('{"x": [1, 2, "a"]}', "--result: x in '{p}' must be a list of 6 finite numbers, got [1, 2, 'a']"),
    ('{"x": [' + ", ".join(["1e300"] * 9 + ["null"]) + ']}',
     "--result: x in '{p}' must be a list of 6 finite numbers, got a list of 10 entries"),
])
def test_cli_validate_bad_result_file(capsys, tmp_path, content, message):
    p = tmp_path / "r.json"
    if content is not None:
        p.write_text(content, encoding="utf-8")
    assert main(["validate", "--result", str(p)]) == 2
    assert capsys.readouterr().err == f"workcycle: error: {message.format(p=p)}\n"


@pytest.mark.parametrize("argv, message", [
    (["validate"], "one of the arguments --x --result --trajectory is required"),
    (["validate", "--x", "1,2,3,4,5,6", "--result", "r.json"], "argument --result: not allowed with argument --x"),
    (["validate", "--x", "0.001,0.5,0.5,0,0,0"],
     "--x: the cycle lasts 1270 s, beyond the replay horizon of 20 s (twice the cycle-time cap)"),
    (["validate", "--x", "0.5,0.5,0.5,0,0,0", "--perturb", "-2"], "argument --perturb: must be >= 0, got -2"),
    (["validate", "--x", "0.5,0.5,0.5,0,0,0", "--perturb", "0", "--perturb-payload", "2.5"],
     "--perturb-payload: the range ±2.5 kg reaches below 0 kg from the payload's 2 kg"),
    (["validate", "--x", "0.5,0.5,0.5,0,0,0", "--perturb-payload", "0.2"],
     "argument --perturb-payload: sets the box of --perturb N, which is not given (--perturb 0 replays the box's "
     "vertices alone)"),
])
def test_cli_validate_bad_input(capsys, argv, message):
    assert main(argv) == 2
    assert capsys.readouterr().err == f"workcycle: error: {message}\n"
