"""The dm_env environment of the cell: the replay's plant, step for step."""

from __future__ import annotations

import dm_env
import numpy as np
import pytest
from dm_control.rl.control import PhysicsError

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import load, loads
from workcycle.sim.analysis.env import environment
from workcycle.sim.plant.model import Plant
from workcycle.sim.validate.replay import replay

#: The feasible cycle of tests/test_replay.py (joints 2 and 3 within 0.02 N·m of their limits).
X_FEASIBLE = np.array([0.467, 0.595, 0.605, 0.85, 0.0, 0.652])


def _pd_episode(env, kp, kd):
    """Run the replay's control law, τ = (τ_ff + Kp·q_plan + Kd·q̇_plan) − Kp·q − Kd·q̇, from the
    observations; returns the observed states, the commands and the rewards."""
    ts = env.reset()
    assert ts.step_type == dm_env.StepType.FIRST
    q, cmd, rewards = [ts.observation["q"]], [], []
    while True:
        o = ts.observation
        u = (o["tau_ff"] + kp * o["q_plan"] + kd * o["qd_plan"]) - kp * o["q"] - kd * o["qd"]
        cmd.append(u)
        ts = env.step(u)
        q.append(ts.observation["q"])
        rewards.append(ts.reward)
        if ts.last():
            assert ts.discount == 1.0
            return np.array(q), np.array(cmd), np.array(rewards)


@pytest.mark.parametrize("payload", [None, 2.2])
def test_the_replays_controller_gives_the_replays_trajectory(payload):
    sc = load()
    plant = None if payload is None else Plant(sc.problem.arm.replace(payload=payload), damping=0.05)
    r = replay(sc, X_FEASIBLE, plant=plant)
    env = environment(sc, X_FEASIBLE, plant=plant)
    q, cmd, rewards = _pd_episode(env, np.array(sc.validation.kp), np.array(sc.validation.kd))
    # Bit for bit: the same model, the same steps, the same commands.
    assert len(q) == len(r.time)
    np.testing.assert_array_equal(q, r.q_sim)
    np.testing.assert_array_equal(cmd, r.tau_cmd[:-1])
    # The reward is the applied torque's share of the paper's cost over each step.
    w = np.array(sc.problem.weights)
    np.testing.assert_allclose(rewards, -(w * r.tau_applied[:-1] ** 2).sum(axis=1) * sc.validation.timestep,
                               rtol=1e-15, atol=0)
    f = float(sc.problem.evaluate(X_FEASIBLE).f[0])
    if payload is None:  # the exact plant applies the analytic torque, so -return ≈ f
        assert -rewards.sum() == pytest.approx(f, rel=1e-3)


def test_specs_and_observations():
    sc = load()
    env = environment(sc, X_FEASIBLE)
    a = env.action_spec()
    np.testing.assert_array_equal(a.maximum, sc.problem.torque_limit)
    np.testing.assert_array_equal(a.minimum, -np.array(sc.problem.torque_limit))
    obs = env.observation_spec()
    assert set(obs) == {"q", "qd", "q_plan", "qd_plan", "tau_ff", "time"}
    ts = env.reset()
    np.testing.assert_array_equal(ts.observation["q"], sc.problem.q_start)
    assert ts.observation["time"] == 0.0
    # A second episode starts from A again.
    env.step(np.zeros(3))
    np.testing.assert_array_equal(env.reset().observation["q"], sc.problem.q_start)


def test_a_diverging_controller_raises_a_physics_error():
    sc = loads("[limits]\ntorque = 1e9\n")
    env = environment(sc, X_FEASIBLE)
    env.reset()
    with pytest.raises(PhysicsError):
        for _ in range(1000):
            env.step(np.full(3, 1e9))


def test_bad_input_is_an_input_error():
    with pytest.raises(InputError) as e:
        environment(load(), [0.0, 0.5, 0.5, 0.0, 0.0, 0.0])
    assert str(e.value) == "x: every joint that moves needs a positive velocity"
