"""A stated uncertainty (issue 13): the closed-form worst case over a box of plants against the
plants one at a time, the robust search's optimum on every vertex, the nominal optimum failing
some plant, and an empty box giving today's problem bit for bit."""

import dataclasses
import itertools

import mujoco
import numpy as np
import pytest
from rerun.chunk import RrdReader

from workcycle.optimizer.arm import backend as arms
from workcycle.optimizer.arm import dynamics
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import ASSETS, fingerprint, load, loads
from workcycle.optimizer.search.optimize import optimize
from workcycle.sim.analysis.regress import random_states
from workcycle.sim.analysis.robustness import box_plants, robustness
from workcycle.sim.plant.model import Plant
from workcycle.sim.validate.checks import Check

#: The closed form and a vertex's torque are both exact; they differ by round-off [N·m].
_ROUNDOFF = 1e-9


@pytest.fixture(scope="module")
def robust():
    return load(ASSETS / "robust.toml")


def _box(arm):
    return Uncertainty(payload=0.3, mass_scale=[0.05, 0.1, 0.2], damping=[0.1, 0.2, 0.3], friction=[0.1, 0.05, 0.2],
                       armature=[0.01, 0.02, 0.005])


def _worst(box, arm, q, qd, qdd):
    """The closed form's worst case, from the 3R rows written out here."""
    rows = box.coefficient_rows(arm)
    tau = dynamics.inverse_dynamics(q, qd, qdd, arm)
    worst = box.worst_torque(tau, qd, qdd, np.array([dynamics.inverse_dynamics(q, qd, qdd, r) for r in rows]))
    np.testing.assert_array_equal(worst, arms.worst_case(box, arms.box_rows(box, arm), q, qd, qdd, arm))
    return worst


def test_the_closed_form_worst_case_is_the_largest_over_every_vertex(paper_scenario):
    """Every one of the 2^13 vertices (payload, 3 link scales, and each joint's damping,
    friction and armature on its own), one plant at a time with the analytic model."""
    arm = paper_scenario.problem.arm
    box = _box(arm)
    q, qd, qdd = random_states(40, seed=3)
    qd[:5, 1] = 0.0  # at rest, the static friction bound
    worst = _worst(box, arm, q, qd, qdd)
    best = np.zeros_like(worst)
    for corner in itertools.product(*([(-1, 1)] * 4 + [(0, 1)] * 9)):
        p, scales, eff = corner[0], np.array(corner[1:4]), np.array(corner[4:]).reshape(3, 3)
        plant = arm.replace(payload=arm.payload + p * box.payload,
                            masses=tuple(m * (1 + s * d) for m, s, d in zip(arm.masses, scales, box.mass_scale,
                                                                            strict=True)),
                            inertia=tuple(tuple(v * (1 + s * d) for v in row)
                                          for row, s, d in zip(arm.inertia, scales, box.mass_scale, strict=True)))
        b, f, a = (eff[k] * v for k, v in enumerate((box.damping, box.friction, box.armature)))
        tau = dynamics.inverse_dynamics(q, qd, qdd, plant) + b * qd + a * qdd
        # Coulomb friction f·sign(q̇); at rest any value in [−f, f], at its worst f
        best = np.maximum(best, np.abs(tau + f * np.sign(qd)))
        best = np.maximum(best, np.where(qd == 0.0, np.abs(tau) + f, 0.0))
    np.testing.assert_allclose(worst, best, rtol=0, atol=_ROUNDOFF)


def test_the_closed_form_worst_case_is_mujocos_largest_over_the_vertices(paper_scenario):
    """The same against MuJoCo's inverse dynamics of each vertex plant (payload, damping and
    armature: MuJoCo's dry friction is a soft constraint, not f·sign(q̇), so it is left out).
    A joint's damping and armature act on its own torque alone, so the vertices where every
    joint's are at 0 or all at their bound hold each joint's worst case."""
    arm = paper_scenario.problem.arm
    box = Uncertainty(payload=0.3, mass_scale=np.zeros(3), damping=[0.1, 0.2, 0.3], friction=np.zeros(3),
                      armature=[0.01, 0.02, 0.005])
    q, qd, qdd = random_states(30, seed=4)
    worst = _worst(box, arm, q, qd, qdd)
    best = np.zeros_like(worst)
    for plant, kind in box_plants(Plant(arm), box, 0, seed=0):
        assert kind == "vertex"
        model = plant.build(paper_scenario.problem.torque_limit, 0.001)
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        data = mujoco.MjData(model)
        for i in range(len(q)):
            data.qpos[:], data.qvel[:], data.qacc[:] = q[i], qd[i], qdd[i]
            mujoco.mj_inverse(model, data)
            best[i] = np.maximum(best[i], np.abs(data.qfrc_inverse))
    np.testing.assert_allclose(worst, best, rtol=0, atol=_ROUNDOFF)


def test_an_empty_box_is_todays_problem_bit_for_bit(paper_scenario, paper_x):
    empty = loads("[uncertainty]\npayload = 0.0\n")
    assert empty.problem.uncertainty.empty
    assert fingerprint(empty) == fingerprint(paper_scenario)
    rng = np.random.default_rng(0)
    lo, hi = paper_scenario.problem.bounds()
    x = np.vstack([paper_x, lo + (hi - lo) * rng.random((50, 6))])
    a, b = paper_scenario.problem.evaluate(x, refine="all"), empty.problem.evaluate(x, refine="all")
    for name in ("f", "P", "sigma", "peak_torque", "peak_time", "sampled_peak"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_the_robust_peak_is_the_worst_case_along_the_plan(robust):
    """The swarm's continuous peak over the box bounds the closed form at 1 ms samples, and
    exceeds the nominal peak by what the box adds."""
    pr = robust.problem
    x = np.array([0.3, 0.4, 0.5, 0.5, 0.0, 1.0])
    peak = pr.evaluate(x, refine="all").peak_torque[0]
    t = np.arange(0.0, float(pr.timing(x[None]).cycle_time[0]), 1e-3)
    q, qd, qdd = pr.trajectory(x, t)
    worst = _worst(pr.uncertainty, pr.arm, q, qd, qdd).max(axis=0)
    assert np.all(peak >= worst - 1e-9) and np.all(peak <= worst + 0.01)
    nominal = load().problem.evaluate(x, refine="all").peak_torque[0]
    assert np.all(peak > nominal + 0.1)


def test_the_robust_optimum_keeps_every_vertex_within_the_limits_and_the_nominal_does_not(robust):
    x_robust = optimize(robust.problem, np.random.default_rng(1), max_evaluations=8000).x
    x_nominal = optimize(load().problem, np.random.default_rng(1), max_evaluations=8000).x
    r = robustness(robust, x_robust, n=0)
    assert r.vertices == r.plants == 16
    assert all(rep.check(Check.REQUIRED_TORQUE).passed for rep in r.reports)
    nominal = robustness(robust, x_nominal, n=0)
    assert not all(rep.check(Check.REQUIRED_TORQUE).passed for rep in nominal.reports)


@pytest.mark.parametrize("text, field, reason", [
    ("[uncertainty]\npayload = 3.0\n", "uncertainty.payload",
     "the range ±3 kg reaches below 0 kg from the payload's 2 kg"),
    ("[uncertainty]\nfriction = [0.1, 0.1]\n", "uncertainty.friction",
     "expected a scalar or 3 values, one per joint of the arm, got 2"),
    ("[uncertainty]\ndamping = -1.0\n", "uncertainty.damping", "must be >= 0, got -1.0"),
    ("[uncertainty]\nmass_scale = 150\n", "uncertainty.mass_scale", "must be < 100, got 150"),
])
def test_bad_uncertainty_names_the_field(text, field, reason):
    with pytest.raises(InputError) as e:
        loads(text)
    assert (e.value.field, e.value.reason) == (field, reason)


@pytest.mark.slow
def test_the_run_picks_a_robust_candidate_and_prices_it(cli, tmp_path):
    """workcycle run with [uncertainty], on a small budget: the chosen cycle passes every plant,
    the nominal optimum's pass count and the uniform reserve are reported."""
    import json

    text = (ASSETS / "robust.toml").read_text(encoding="utf-8")
    text = text.replace("[uncertainty]\n", "[uncertainty]\nplants = 1\n") + "\n[search]\nmax_evaluations = 2500\n"
    (tmp_path / "r.toml").write_text(text, encoding="utf-8")
    code, out, err = cli("run", tmp_path / "r.toml", "--out", tmp_path / "out")
    assert code == 0, (out, err)
    (folder,) = (tmp_path / "out").iterdir()
    doc = json.loads((folder / "result.json").read_text(encoding="utf-8"))
    rob = doc["robust"]
    assert rob["robustness"]["plants"] == 17 and rob["robustness"]["passed"] == 17
    assert rob["nominal"]["plants_passed"] < rob["nominal"]["plants"]
    assert rob["price"]["df"] > 0 and doc["paper"] is None
    assert "price of robustness" in out and "a uniform torque_reserve instead" in out
    # the recording's own layout, with the box's worst case and each plant's verdict
    from workcycle.sim.recording.helpers import run_application_id

    reader = RrdReader(folder / "recording.rrd")
    (recording,) = reader.recordings()
    assert recording.application_id == run_application_id(3) + "-robust"
    entities = {c.entity_path for c in reader.stream().to_chunks()}
    assert {"/robust/j1/worst", "/robust/j3/limit", "/robust/plants"} <= entities


def test_uncertainty_values_are_checked():
    with pytest.raises(InputError, match=r"^mass_scale: expected finite values in \[0, 1\], got \(2, 0, 0\)$"):
        Uncertainty(payload=0.0, mass_scale=[2.0, 0, 0], damping=np.zeros(3), friction=np.zeros(3),
                    armature=np.zeros(3))
    box = Uncertainty.none(3)
    assert box.empty and box.coefficient_rows(load().problem.arm).shape == (0, 8)
    assert dataclasses.replace(box, payload=0.1).coefficient_rows(load().problem.arm).shape == (1, 8)
