"""The analytic model against MuJoCo's dynamics: torque, bias, gravity, mass matrix."""

from __future__ import annotations

import json

import numpy as np
import pytest

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.loader import load
from workcycle.sim.analysis.regress import compare_all, random_states, regress
from workcycle.sim.app.cli import main
from workcycle.sim.plant.model import build_model

# Both sides are exact closed forms of the same rigid-body dynamics: only round-off may separate
# them. Torques peak near 400 N·m on the random states, so 1e-9 N·m leaves ~1e3 x double
# precision; the mass matrix (entries <= 13 kg·m²) is held to 1e-12 kg·m².
_TORQUE_TOLERANCE = 1e-9  # N·m, round-off
_MASS_TOLERANCE = 1e-12  # kg·m², round-off
_SAMPLES = 400
#: The feasible cycle of tests/test_replay.py (f = 4784.2, joints 2 and 3 within 0.02 N·m of
#: their limits).
_X_FEASIBLE = np.array([0.467, 0.595, 0.605, 0.85, 0.0, 0.652])


@pytest.fixture(scope="module")
def scenario():
    return load()


@pytest.fixture(scope="module")
def report(scenario):
    return regress(scenario, PAPER_X, samples=_SAMPLES, seed=11,
                   tolerance=_TORQUE_TOLERANCE, mass_tolerance=_MASS_TOLERANCE)


def test_random_states_cover_both_elbow_branches_reproducibly():
    q, qd, qdd = random_states(_SAMPLES, seed=11)
    assert q.shape == qd.shape == qdd.shape == (_SAMPLES, 3)
    assert np.sum(q[:, 2] > 0) == _SAMPLES // 2 and np.sum(q[:, 2] < 0) == _SAMPLES // 2
    # Both reach signs occur too (the arm leaning over its base and away from it).
    rho = np.sin(q[:, 1]) + np.sin(q[:, 1] + q[:, 2])
    assert np.any(rho > 0) and np.any(rho < 0)
    q2, _, _ = random_states(_SAMPLES, seed=11)
    np.testing.assert_array_equal(q, q2)
    q3, _, _ = random_states(_SAMPLES, seed=12)
    assert not np.array_equal(q, q3)


@pytest.mark.parametrize("group", ["trajectory", "random"])
@pytest.mark.parametrize("name, tol", [("torque", _TORQUE_TOLERANCE), ("bias", _TORQUE_TOLERANCE),
                                       ("gravity", _TORQUE_TOLERANCE), ("mass_matrix", _MASS_TOLERANCE)])
def test_analytic_model_matches_mujoco(report, group, name, tol):
    c = getattr(report, group)[name]
    assert c.samples > 0
    assert np.all(c.max_abs <= tol), (group, name, c.max_abs)
    assert c.passed


def test_report_summary(report):
    assert report.passed
    assert report.max_abs_error <= _TORQUE_TOLERANCE
    assert report.max_mass_matrix_error <= _MASS_TOLERANCE
    # The trajectory is sampled every millisecond up to t_k = 7.977 s.
    assert report.trajectory["torque"].samples == 7978
    assert report.random["torque"].samples == _SAMPLES


def test_regression_holds_on_a_feasible_optimums_trajectory(scenario):
    r = regress(scenario, _X_FEASIBLE, samples=0, tolerance=_TORQUE_TOLERANCE, mass_tolerance=_MASS_TOLERANCE)
    assert r.trajectory["torque"].samples == 6811  # t = 0, 1, ..., 6810 ms, the first step after t_k = 6.809 s
    assert r.random["torque"].samples == 0
    assert r.passed and r.max_abs_error <= _TORQUE_TOLERANCE


def test_regression_detects_a_model_that_drifted(scenario):
    """The same comparison fails when MuJoCo's payload is off by 1 g."""
    arm = scenario.problem.arm
    model = build_model(arm.replace(payload=arm.payload + 1e-3))
    q, qd, qdd = random_states(50, seed=0)
    out = compare_all(arm, model, q, qd, qdd, _TORQUE_TOLERANCE, _MASS_TOLERANCE)
    assert not out["torque"].passed and not out["gravity"].passed and not out["mass_matrix"].passed
    # 1 g at up to 2 m from joint 2 weighs up to 0.0196 N·m there.
    assert 1e-3 < out["gravity"].max_abs[1] <= 2.0 * 1e-3 * 9.81 + 1e-12


def test_bad_arguments_are_input_errors_naming_the_argument(scenario):
    with pytest.raises(InputError) as e:
        regress(scenario, PAPER_X, samples=-1)
    assert (e.value.field, str(e.value)) == ("samples", "samples: expected a whole number >= 0, got -1")
    with pytest.raises(InputError) as e:
        regress(scenario, [0.001, 0.5, 0.5, 0.0, 0.0, 0.0], samples=0)
    assert e.value.field == "x"
    assert str(e.value).startswith("x: the cycle lasts 1270 s, beyond the replay horizon of 20 s")


def test_cli_regress_json_and_exit_codes(capsys):
    assert main(["regress", "--samples", "20", "--seed", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["passed"] is True and out["max_abs_error"] <= _TORQUE_TOLERANCE
    assert len(out["trajectory"]["torque"]["max_abs"]) == 3
    assert len(out["random"]["mass_matrix"]["max_rel"]) == 3
    # A tolerance below round-off cannot be met: exit 1, not an error.
    assert main(["regress", "--samples", "20", "--tolerance", "1e-18", "--relative-tolerance", "0"]) == 1
    assert "verdict: FAILED" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["regress", "--samples", "-1"], "workcycle: error: argument --samples: must be >= 0, got -1\n"),
    (["regress", "--tolerance", "0"], "workcycle: error: argument --tolerance: must be > 0, got 0\n"),
    (["regress", "--x", "1,2"], "workcycle: error: --x: expected 6 comma-separated numbers v1,v2,v3,t1,t2,t3, got 2\n"),
])
def test_cli_regress_bad_input(capsys, argv, message):
    assert main(argv) == 2
    assert capsys.readouterr().err == message
