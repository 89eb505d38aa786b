"""The validated cell as a ``dm_env`` environment, for trying another controller on it.

:func:`environment` returns a :class:`dm_control.rl.control.Environment` whose physics is the
plant the replay validates (:func:`workcycle.sim.plant.model.build_model`, RK4 at
``validation.timestep``, the drives clamping at ±M_max) and whose episode is one work cycle x:
from rest at A for the steps of :func:`workcycle.sim.validate.replay.plan_times`. Each step holds the
action, a torque command, for one time step, as the replay's digital controller does.

* **Action:** (n,) torque command of the n joints, in joint order [N·m], bounded by the torque
  limits (the drives clip beyond).
* **Observation** at step j (time t_j): ``q`` and ``qd``, the simulated joint angles [rad] and
  velocities [rad/s]; ``q_plan`` and ``qd_plan``, the plan at t_j; ``tau_ff``, the analytic
  feed-forward for the step from t_j to t_j + dt [N·m]; ``time`` [s].
* **Reward:** −Σ w_i·τ_i²·dt, with τ the torque the drives applied over the step and w the
  scenario's objective weights: an episode's return is minus the paper's cost f of the applied
  torque (a rectangle rule instead of the analytic model's Simpson rule).
* **End:** after the plan's last step, with discount 1 (a time limit, not a failure).

For example, with ``my_controller`` mapping an observation to a torque command::

    env = environment(load("paper"), x)
    ts = env.reset()
    while not ts.last():
        ts = env.step(my_controller(ts.observation))

The replay's own controller (feed-forward + PD) run through this environment gives the replay's
trajectory bit for bit (``tests/test_env.py``), so a controller tried here meets the same plant.
As in any dm_control environment, a MuJoCo warning (a diverging state) raises
:class:`dm_control.rl.control.PhysicsError`. Importing dm_control's MuJoCo wrapper installs its
process-wide warning handler (absl logging), which is why only this module imports it. The
import also picks an OpenGL backend from ``MUJOCO_GL``; nothing here renders, so on a machine
without a display ``MUJOCO_GL=disable`` keeps GLFW from warning.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco.wrapper import MjModel
from dm_control.rl import control
from dm_env import specs

from workcycle.optimizer.scenario.loader import Scenario
from workcycle.sim.plant.model import Plant
from workcycle.sim.validate.replay import plan

__all__ = ["WorkCycleTask", "environment"]


class WorkCycleTask(control.Task):
    """One work cycle x of a scenario as a dm_control task (see the module docstring)."""

    def __init__(self, scenario: Scenario, x, feedforward: str = "midpoint", drives=None) -> None:
        """Args:
          scenario: the problem (arm, task, limits, weights) and the [validation] settings.
          x: (d,) the decision vector whose plan the episode follows.
          feedforward: when tau_ff is evaluated, as in :func:`workcycle.sim.validate.replay.replay`.
          drives: the plant's (actuator of each joint, gear) (:meth:`Plant.drives`); None is
            the actuators in joint order with gear 1.
        Raises:
          InputError: x cannot be replayed, or feedforward is unknown.
        """
        self._plan = plan(scenario, x, feedforward)
        n = scenario.problem.n
        self._actuator, self._gear = drives if drives is not None else (np.arange(n), np.ones(n))
        self._limit = np.array(scenario.problem.torque_limit, dtype=float)
        self._weights = np.array(scenario.problem.weights, dtype=float)
        self._dt = scenario.validation.timestep
        self._step = 0

    @property
    def steps(self) -> int:
        """The number of steps of an episode."""
        return len(self._plan.time) - 1

    def initialize_episode(self, physics) -> None:
        """Start at rest at A, at time 0."""
        self._step = 0
        physics.data.qpos[:] = self._plan.q[0]
        physics.data.qvel[:] = self._plan.qd[0]

    def before_step(self, action, physics) -> None:
        ctrl = np.zeros(physics.model.nu)
        ctrl[self._actuator] = np.asarray(action, dtype=float) / self._gear  # gear 1 divides exactly
        physics.set_control(ctrl)

    def after_step(self, physics) -> None:
        self._step += 1

    def action_spec(self, physics) -> specs.BoundedArray:
        return specs.BoundedArray(self._limit.shape, float, -self._limit, self._limit, name="torque")

    def get_observation(self, physics) -> collections.OrderedDict:
        j = self._step
        p = self._plan
        return collections.OrderedDict(
            q=physics.data.qpos.copy(), qd=physics.data.qvel.copy(), q_plan=p.q[j].copy(),
            qd_plan=p.qd[j].copy(), tau_ff=p.tau_ff[j].copy(), time=np.array(p.time[j]))

    def get_reward(self, physics) -> float:
        tau = physics.data.actuator_force[self._actuator] * self._gear
        return -float(np.sum(self._weights * tau * tau)) * self._dt

    def get_termination(self, physics) -> float | None:
        return 1.0 if self._step >= self.steps else None


def environment(scenario: Scenario, x, plant: Plant | None = None,
                feedforward: str = "midpoint") -> control.Environment:
    """The dm_env environment of the cell and the work cycle x (see the module docstring).

    Args:
      scenario: the problem and the [validation] settings.
      x: (d,) the decision vector whose plan the episode follows.
      plant: the robot simulated; None is the scenario's own arm, as in the replay.
      feedforward: "midpoint" or "step", when the observed tau_ff is evaluated.
    Raises:
      InputError: x cannot be replayed, feedforward is unknown, or the plant cannot be built.
    """
    pr = scenario.problem
    if plant is None:
        plant = Plant.of(scenario)
    task = WorkCycleTask(scenario, x, feedforward, plant.drives())
    model = plant.build(np.array(pr.torque_limit, dtype=float), scenario.validation.timestep)
    physics = dm_mujoco.Physics.from_model(MjModel(model))
    return control.Environment(physics, task)
