"""Torque-controlled replay of a work cycle in MuJoCo: the simulation loop.

The analytic model says a cycle is feasible; the replay drives a MuJoCo model of the arm with
torque-controlled motors and records what happens, for the checks of :mod:`workcycle.sim.validate.checks`
to judge.

**Simulation.** The plant is :func:`workcycle.sim.plant.model.build_model` of the scenario's arm (or of a
perturbed :class:`~workcycle.sim.plant.model.Plant`), stepped at ``validation.timestep`` (finer than the
plan's dt) from rest at A to t_k + ``validation.settle_time``.

**Integrator: RK4.** The controller is digital: its torque is held over each step (zero-order
hold), as on a real 1 kHz drive. With RK4 the integration error of the plant over a step is of
fourth order, so what the replay measures is the controller's error, not the integrator's.
Semi-implicit Euler (MuJoCo's default) has first-order error, and that error dominates the
tracking error. The implicit integrators do no better: they only help with stiff damping or
velocity-dependent actuators, and this plant has neither, since the PD law is explicit. RK4's
four force evaluations per step are cheap on a 3-joint arm (``benchmarks/bench_replay.py``).

**Control.** At every step time t_j the controller reads the simulated state (q, q̇) and commands

    τ_cmd = τ_ff + Kp·(q_plan(t_j) − q) + Kd·(q̇_plan(t_j) − q̇)

for the hold interval [t_j, t_j + dt], with the gains of ``validation.kp``/``kd``. τ_ff is the
analytic inverse dynamics of the plan, evaluated at the simulation's own times, not interpolated
from the optimiser's grid. By default it is taken at the midpoint t_j + dt/2 of the hold
interval (``feedforward="midpoint"``), which is the interval's mean torque to second order.
Taken at t_j (``feedforward="step"``), a held torque lags the plan by half a step where the
torque ramps; PD then makes up for it, with corrections that push a plan sitting on its limit
over it, and a tracking error over ten times the midpoint's (``tests/test_replay.py`` pins both).
The open-loop diagnostic mode sends τ_ff alone. For most of the cycle the arm is an inverted
double pendulum, so open loop it falls away from the plan, even where no drive clamps. The
motors clamp the command at ±M_max as a real drive does. The replay records the commanded torque
(before the clamp) and the applied one (MuJoCo's ``actuator_force``).

**Speed.** The plan (q, q̇, q̈, τ_ff and the PD offsets) is computed for all step times up front,
vectorised. Only the control law and ``mj_step`` run per step. The torque the plant needs along
the plan (``mj_inverse``) and the end-effector positions are computed after the run. The model
is compiled once per plant (:func:`~workcycle.sim.plant.model.build_model` caches it).

**Warnings.** MuJoCo counts each kind of warning in ``data.warning`` and calls the process-wide
handler ``mju_warning`` only on a kind's first occurrence (``mj_warning``); with no handler set,
that prints to stdout and appends to ``MUJOCO_LOG.TXT`` in the working folder. The replay marks
every kind as seen before it steps, so MuJoCo prints nothing and no global handler is touched,
and subtracts that one from each count afterwards.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from workcycle.optimizer.arm import backend as arm
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.optimizer.scenario.placement import to_world
from workcycle.sim.plant.model import Plant
from workcycle.sim.plant.placement import place
from workcycle.sim.validate.loads import carried, load_changes, required_torque, set_load

__all__ = ["FEEDFORWARD", "ContactEvent", "Plan", "Replay", "plan", "plan_times", "readonly", "replay", "simulate",
           "step_times"]

# A cycle end t_k that falls on a step time up to this round-off [steps] is not given one extra step.
_GRID_ROUNDOFF = 1e-9
# The control loop looks for a non-finite state every 64 steps (mask 63): a diverged MuJoCo
# state is costly to carry on, and checking every step would cost more than the check saves.
_DIVERGENCE_CHECK_EVERY = 63

#: How the feed-forward of a hold interval is timed: at its midpoint or at its start.
FEEDFORWARD = ("midpoint", "step")


@dataclasses.dataclass(frozen=True)
class ContactEvent:
    """Contacts between one pair of bodies during a replay.

    Attributes:
      bodies: the two bodies ("world" is the floor).
      first_time: the first step time with this contact [s].
      steps: how many steps had it.
      max_penetration: deepest penetration seen [m].
    """

    bodies: tuple[str, str]
    first_time: float
    steps: int
    max_penetration: float

    def to_dict(self) -> dict:
        return {"bodies": list(self.bodies), "first_time": self.first_time, "steps": self.steps,
                "max_penetration": self.max_penetration}


def readonly(a) -> np.ndarray:
    """a as an array that cannot be written to (the arrays of a Replay and its report)."""
    a = np.asarray(a)
    a.setflags(write=False)
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class Replay:
    """One simulated work cycle; arrays are indexed by step, n = steps + 1 samples.

    Sample j is the state at time[j] and the torques acting from time[j] to time[j + 1] (the
    last sample's torques are those the controller would command next).

    Attributes:
      x: (d,) the decision vector, d = 2J or 4J with a free shape [rad/s, s]; (0,) for an external
        trajectory (:mod:`workcycle.sim.validate.reference`).
      time: (n,) step times j·timestep [s].
      cycle_time: t_k [s].  end_index: first sample at or after t_k.
      timestep: [s].  open_loop: feed-forward only.  plant: the simulated robot.
      torque_limit: (J,) M_max of the arm's J joints [N·m].
      q_plan, qd_plan, qdd_plan: (n, J) planned angles [rad], velocities [rad/s], accelerations [rad/s²].
      q_sim, qd_sim: (n, J) simulated angles [rad] and velocities [rad/s].
      tau_ff: (n, J) analytic feed-forward torque sent for each step [N·m], the plan's inverse
        dynamics at ff_time.
      ff_time: (n,) when tau_ff was evaluated [s]: mid-step or the step time.
      tau_cmd: (n, J) commanded torque, before the drive's clamp [N·m].
      tau_applied: (n, J) torque the motors applied (MuJoCo's actuator_force times the gear) [N·m].
      tau_required: (n, J) MuJoCo inverse dynamics of the plant along the plan [N·m].
      ee_plan, ee_sim: (n, 3) planned and simulated end-effector positions [m].
      warnings: MuJoCo warning name -> count (only those that occurred).
      warning_messages: MuJoCo's text of each kind of warning that occurred, in warnings' order,
        with the detail (DOF, actuator) of its last occurrence.
      contacts: contact events, by first time.
      finite: the simulated state stayed finite.
      segments: a cycle's dwells and moves, in time order
        (workcycle.optimizer.problem.cycle.Segment); empty for a single move.
    """

    x: np.ndarray
    time: np.ndarray
    cycle_time: float
    end_index: int
    timestep: float
    open_loop: bool
    plant: Plant
    torque_limit: np.ndarray
    q_plan: np.ndarray
    qd_plan: np.ndarray
    qdd_plan: np.ndarray
    q_sim: np.ndarray
    qd_sim: np.ndarray
    tau_ff: np.ndarray
    ff_time: np.ndarray
    tau_cmd: np.ndarray
    tau_applied: np.ndarray
    tau_required: np.ndarray
    ee_plan: np.ndarray
    ee_sim: np.ndarray
    warnings: dict[str, int]
    warning_messages: tuple[str, ...]
    contacts: tuple[ContactEvent, ...]
    finite: bool
    segments: tuple = ()

    @property
    def steps(self) -> int:
        return len(self.time) - 1


def plan_times(scenario: Scenario, x) -> tuple[np.ndarray, int]:
    """Step times of a replay of x and the index of the first one at or after t_k.

    Returns:
      t: (n,) times j·timestep [s], from 0 to the first step at or after t_k + settle_time.
      end_index: the first j with t[j] >= t_k.
    Raises:
      InputError: (field "x") x is not problem.dim finite numbers, or its cycle never ends or lasts beyond the replay
        horizon (twice the cycle-time cap).
    """
    pr = scenario.problem
    x = np.asarray(x, dtype=float)
    if x.shape != (pr.dim,) or not np.all(np.isfinite(x)):
        raise InputError("x", f"expected {pr.dim} finite numbers {', '.join(pr.x_names)}, got {x.tolist()}")
    starts = pr.timing(x[None, :]).t0[0]  # x's start times (a spline's joints all start at 0)
    if np.any(starts < 0):
        raise InputError("x", f"start times must be >= 0 (the replay starts at rest at A at t = 0), "
                         f"got {starts.tolist()}")
    tk = float(pr.timing(x[None, :]).cycle_time[0])
    if not math.isfinite(tk):
        raise InputError("x", "every joint that moves needs a positive velocity")
    if tk <= 0.0:  # a spline's duration T (a profile's cycle always lasts)
        raise InputError("x", f"the cycle must last longer than 0 s, got t_k = {tk:g} s")
    end = tk + scenario.validation.settle_time
    if end > pr.horizon:
        raise InputError("x", f"the cycle lasts {end:.4g} s, beyond the replay horizon of {pr.horizon:g} s "
                         f"(twice the cycle-time cap)")
    return step_times(tk, end, scenario.validation.timestep)


def step_times(cycle_time: float, end: float, dt: float) -> tuple[np.ndarray, int]:
    """The step times j·dt of a replay from 0 to the first step at or after ``end`` [s], and the
    index of the first one at or after ``cycle_time`` [s] (see :func:`plan_times`)."""
    end_index = max(math.ceil(cycle_time / dt - _GRID_ROUNDOFF), 0)
    steps = max(math.ceil(end / dt - _GRID_ROUNDOFF), end_index)
    return np.arange(steps + 1) * dt, end_index


@dataclasses.dataclass(frozen=True, eq=False)
class Plan:
    """The plan of x at every step time of its replay, and the feed-forward of every hold interval.

    Attributes:
      time: (n,) step times j·timestep [s] (see :func:`plan_times`).  end_index: first sample at or
        after t_k.
      q, qd, qdd: (n, J) planned angles [rad], velocities [rad/s], accelerations [rad/s²].
      ff_time: (n,) when tau_ff is evaluated [s]: mid-step or the step time.
      tau_ff: (n, J) the analytic inverse dynamics of the plan at ff_time [N·m], the feed-forward
        for the step from time[j] to time[j + 1].
      carried, carried_ff: (n,) what the arm carries at time and at ff_time [kg], for a plan that
        brings its own (an external trajectory's); None: the problem's schedule of x.
    """

    time: np.ndarray
    end_index: int
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    ff_time: np.ndarray
    tau_ff: np.ndarray
    carried: np.ndarray | None = None
    carried_ff: np.ndarray | None = None


def plan(scenario: Scenario, x, feedforward: str = "midpoint") -> Plan:
    """The plan a replay of x follows, vectorised over its step times.

    Args:
      scenario: the problem and the [validation] settings (time step, settling).
      x: (d,) decision vector.
      feedforward: "midpoint" evaluates the torque for the step from t_j to t_j + dt at
        t_j + dt/2, "step" at t_j (see the module docstring).
    Raises:
      InputError: x cannot be replayed (see :func:`plan_times`), or feedforward is not one of
        FEEDFORWARD.
    """
    pr = scenario.problem
    x = np.asarray(x, dtype=float)
    t, end_index = plan_times(scenario, x)
    if feedforward not in FEEDFORWARD:
        raise InputError("feedforward", f"expected one of {', '.join(FEEDFORWARD)}, got {feedforward!r}")
    q, qd, qdd = pr.trajectory(x, t)
    t_ff = t + 0.5 * scenario.validation.timestep if feedforward == "midpoint" else t
    tau_ff = pr.torques(x, t_ff)
    return Plan(time=t, end_index=end_index, q=q, qd=qd, qdd=qdd, ff_time=t_ff, tau_ff=tau_ff)


_WARNING_NAMES = [w.name for w in sorted(mujoco.mjtWarning.__members__.values(), key=int)
                  if w != mujoco.mjtWarning.mjNWARNING]
# The count every warning kind starts from, so that MuJoCo takes each as already reported.
_SEEN = 1


def replay(scenario: Scenario, x, open_loop: bool = False, plant: Plant | None = None,
           feedforward: str = "midpoint") -> Replay:
    """Simulate the work cycle x of a scenario in MuJoCo under torque control.

    Args:
      scenario: the problem (arm, task, limits) and the [validation] settings.
      x: (d,) decision vector (v1..vJ [rad/s], t1..tJ [s], and with a free shape t_a1..J,
        t_z1..J [s]).
      open_loop: send the analytic feed-forward alone (a diagnostic), without PD feedback.
      plant: the robot simulated; None is the scenario's own arm with no damping, friction or
        armature (from the scenario's MJCF if it names one). The controller always uses the
        scenario's arm.
      feedforward: "midpoint" evaluates the analytic torque for the step from t_j to t_j + dt
        at t_j + dt/2, "step" at t_j (see the module docstring).
    Raises:
      InputError: x cannot be replayed (see :func:`plan_times`), or feedforward is not one of
        FEEDFORWARD.
    """
    x = np.array(x, dtype=float)
    return simulate(scenario, plan(scenario, x, feedforward), x=x,
                    cycle_time=float(scenario.problem.timing(x[None]).cycle_time[0]), open_loop=open_loop,
                    plant=plant)


def simulate(scenario: Scenario, p: Plan, *, x, cycle_time: float, open_loop: bool = False,
             plant: Plant | None = None) -> Replay:
    """Simulate the plan p (of x, :func:`plan`, or of an external trajectory,
    :func:`workcycle.sim.validate.reference.reference_plan`) under torque control; see :func:`replay`.

    Args:
      x: (d,) the decision vector p is the plan of; (0,) for an external trajectory.
      cycle_time: t_k, the end of the motion [s].
    """
    pr, vs = scenario.problem, scenario.validation
    t, end_index, q_plan, qd_plan, qdd_plan, t_ff, tau_ff = (
        p.time, p.end_index, p.q, p.qd, p.qdd, p.ff_time, p.tau_ff)
    if plant is None:
        plant = Plant.of(scenario)
    limit = np.array(pr.torque_limit, dtype=float)
    dt = vs.timestep

    kp, kd = np.array(vs.kp, dtype=float), np.array(vs.kd, dtype=float)
    if open_loop:
        kp, kd = np.zeros(pr.n), np.zeros(pr.n)
    offset = tau_ff + kp * q_plan + kd * qd_plan  # τ_cmd = offset − Kp·q − Kd·q̇

    model = place(plant.build(limit, dt), scenario.base)  # the arm where it stands in the cell
    # A diverged state stays diverged (MuJoCo would otherwise reset it to qpos0 and carry on),
    # so that the checks see it. The model is this replay's own copy.
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    data = mujoco.MjData(model)
    data.warning.number[:] = _SEEN  # MuJoCo prints nothing (module docstring, "Warnings")
    n = len(t)
    q_sim, qd_sim = np.empty((n, pr.n)), np.empty((n, pr.n))
    tau_cmd, tau_applied = np.empty((n, pr.n)), np.empty((n, pr.n))
    data.qpos[:] = q_plan[0]
    data.qvel[:] = qd_plan[0]
    contact_steps: dict[tuple[int, int], list] = {}
    # what the arm carries over each step (a cycle's part), on the feed-forward's clock, plus any
    # perturbation of the plant's payload
    loads = load_changes(model, plant, carried(pr, plant, x, t_ff) if p.carried_ff is None else p.carried_ff)
    _run(model, data, offset, kp, kd, plant.drives(), q_sim, qd_sim, tau_cmd, tau_applied, contact_steps, loads)
    counts = data.warning.number - _SEEN
    occurred = [i for i in range(len(_WARNING_NAMES)) if counts[i]]
    warnings = {_WARNING_NAMES[i]: int(counts[i]) for i in occurred}
    messages = tuple(mujoco.mju_warningText(i, int(data.warning.lastinfo[i])) for i in occurred)
    finite = bool(np.all(np.isfinite(q_sim)) and np.all(np.isfinite(qd_sim)))

    # After the run: the end effector of every simulated state, and what the plant needs.
    ee_sim = np.empty((n, 3))
    kin = mujoco.MjData(model)
    site = kin.site(plant.site_name).xpos
    for j in range(n):
        kin.qpos[:] = q_sim[j]
        mujoco.mj_kinematics(model, kin)
        ee_sim[j] = site
    tau_required = required_torque(model, plant, q_plan, qd_plan, qdd_plan,
                                   carried(pr, plant, x, t) if p.carried is None else p.carried)

    contacts = tuple(sorted(
        (ContactEvent(bodies=(model.body(b1).name, model.body(b2).name), first_time=float(t[v[0]]),
                      steps=v[1], max_penetration=v[2]) for (b1, b2), v in contact_steps.items()),
        key=lambda c: c.first_time))
    arrays = {"time": t, "q_plan": q_plan, "qd_plan": qd_plan, "qdd_plan": qdd_plan, "q_sim": q_sim,
              "qd_sim": qd_sim, "tau_ff": tau_ff, "ff_time": t_ff, "tau_cmd": tau_cmd, "tau_applied": tau_applied,
              "tau_required": tau_required, "ee_sim": ee_sim,
              "ee_plan": to_world(arm.end_effector(q_plan, pr.arm), scenario.base),  # in the world, as ee_sim
              "torque_limit": limit, "x": x}
    return Replay(cycle_time=cycle_time,
                  end_index=end_index, timestep=dt, open_loop=open_loop, plant=plant,
                  warnings=warnings, warning_messages=messages, contacts=contacts, finite=finite,
                  segments=tuple(pr.segments(x)) if x.size else (),  # an external trajectory: none
                  **{k: readonly(v) for k, v in arrays.items()})


def _run(model, data, offset, kp, kd, drives, q_sim, qd_sim, tau_cmd, tau_applied, contact_steps,
         loads=None) -> None:
    """The control loop: τ_cmd = offset_j − Kp·q − Kd·q̇, held over step j (see replay); drives
    are the plant's (actuator of each joint, gear), see :meth:`Plant.drives`; loads: step ->
    (body, mass) where the payload's mass changes before the step
    (:func:`workcycle.sim.validate.loads.load_changes`).

    A state that is no longer finite stops the run; the samples after it are left NaN.
    """
    n = len(q_sim)
    qpos, qvel, ctrl, force = data.qpos, data.qvel, data.ctrl, data.actuator_force
    step = mujoco.mj_step
    actuator, gear = drives  # gear 1 divides and multiplies exactly
    loads = loads or {}
    scratch = mujoco.MjData(model) if loads else None
    for j in range(n - 1):
        if loads and j in loads:
            set_load(model, scratch, *loads[j])
        q_sim[j] = qpos
        qd_sim[j] = qvel
        u = offset[j] - kp * qpos - kd * qvel
        tau_cmd[j] = u
        ctrl[actuator] = u / gear
        step(model, data)
        tau_applied[j] = force[actuator] * gear
        if data.ncon:  # contacts found at the state of step j
            _note_contacts(model, data, j, contact_steps)
        if not j & _DIVERGENCE_CHECK_EVERY and not np.isfinite(qpos).all():
            for a in (q_sim, qd_sim, tau_cmd, tau_applied):
                a[j + 1:] = np.nan
            return
    q_sim[-1] = qpos
    qd_sim[-1] = qvel
    u = offset[-1] - kp * qpos - kd * qvel
    tau_cmd[-1] = u
    ctrl[actuator] = u / gear
    mujoco.mj_forward(model, data)
    tau_applied[-1] = force[actuator] * gear
    if data.ncon:
        _note_contacts(model, data, n - 1, contact_steps)


def _note_contacts(model, data, j: int, seen: dict) -> None:
    pairs = {}
    for c in data.contact[: data.ncon]:
        b1, b2 = sorted((int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])))
        pairs[(b1, b2)] = max(pairs.get((b1, b2), 0.0), float(-c.dist))
    for key, depth in pairs.items():
        if key in seen:
            seen[key][1] += 1
            seen[key][2] = max(seen[key][2], depth)
        else:
            seen[key] = [j, 1, depth]
