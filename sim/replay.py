"""Torque-controlled replay of a work cycle in MuJoCo, and the checks that validate it.

The analytic model says a cycle is feasible; the replay drives a MuJoCo model of the arm with
torque-controlled motors and checks what the analytic model cannot see.

**Simulation.** The plant is :func:`workcycle.sim.model.build_model` of the scenario's arm (or of a
perturbed :class:`~workcycle.sim.model.Plant`), stepped at ``validation.timestep`` (1 ms by default, finer
than the plan's dt of 5 ms) from rest at A to t_k + ``validation.settle_time``.

**Integrator: RK4.** The controller is digital: its torque is held over each step (zero-order
hold), as on a real 1 kHz drive. With RK4 the integration error of the plant over a step is of
fourth order, so what the replay measures is the controller's error, not the integrator's.
Semi-implicit Euler (MuJoCo's default) has first-order error, and that error dominates. On a
feasible optimum at 1 ms its tracking error is 1.6e-4 rad, against RK4's 3e-7 rad. The implicit
integrators give the same 1.6e-4 rad: they only help with stiff damping or velocity-dependent
actuators, and this plant has neither, since the PD law is explicit. RK4 costs four force
evaluations per step, about 10 µs here, well inside the budget.

**Control.** At every step time t_j the controller reads the simulated state (q, q̇) and commands

    τ_cmd = τ_ff + Kp·(q_plan(t_j) − q) + Kd·(q̇_plan(t_j) − q̇)

for the hold interval [t_j, t_j + dt], with the gains of ``validation.kp``/``kd``. τ_ff is the
analytic inverse dynamics of the plan, evaluated at the simulation's own times, not interpolated
from the optimiser's grid. By default it is taken at the midpoint t_j + dt/2 of the hold
interval (``feedforward="midpoint"``), which is the interval's mean torque to second order.
Taken at t_j (``feedforward="step"``), a held torque lags the plan by half a step. Where the
torque ramps (about 800 N·m/s at the start of the paper's cycle) that lag is 0.2-0.4 N·m. PD
then makes up for it: on a feasible optimum the tracking error is about 7e-5 rad, and the
corrections reach 0.15 N·m, beyond a limit the plan only touches. At the midpoint the tracking
error is about 3e-7 rad and the corrections stay below 1 mN·m. The open-loop diagnostic mode sends
τ_ff alone. For most of the cycle the arm is an inverted double pendulum, so open loop it falls
away from the plan even where no drive clamps. A feasible optimum's open-loop error also reaches
radians. The motors clamp the command at ±M_max as a real drive does. The replay records the
commanded torque (before the clamp) and the applied one (MuJoCo's ``actuator_force``).

**Speed.** The plan (q, q̇, q̈, τ_ff and the PD offsets) is computed for all step times up front,
vectorised. Only the control law and ``mj_step`` run per step. The torque the plant needs along
the plan (``mj_inverse``) and the end-effector positions are computed after the run.

**Checks** (each threshold is a field of ``[validation]``; see :class:`Check`):

* ``tracking``: max |q − q_plan| per joint <= ``max_tracking_error``.
* ``final position``: |ee − ee_plan| at the first step at or after t_k <= ``max_final_error``.
* ``required torque``: MuJoCo's inverse dynamics of the *simulated* plant along the plan, at every
  step, within the torque limits. There is no tolerance: any excess fails, and the report gives
  the joint, the time and the amount.
* ``saturation``: the commanded torque beyond a limit, which the drive clips. The report gives the
  step count and the largest excess. It fails beyond ``saturation_tolerance``.
* ``torque deviation``: |applied − analytic τ_ff| <= ``max_torque_deviation``, where τ_ff is
  the feed-forward sent for the step.
* ``simulation``: no MuJoCo warning, and a finite state.
* ``contact``: contacts of the arm with the floor or between non-adjacent links, which are always
  reported. They fail the replay only if ``fail_on_contact`` is set.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import mujoco
import numpy as np

from workcycle.optimizer.dynamics import inverse_dynamics
from workcycle.optimizer.kinematics import end_effector
from workcycle.optimizer.scenario import Scenario, ValidationSettings

from .model import EE_SITE, Plant, mujoco_inverse

__all__ = ["Check", "CheckResult", "ContactEvent", "Replay", "ValidationReport", "plan_times",
           "replay", "validate", "PerturbationRanges", "sample_plants", "RobustnessReport",
           "robustness"]

# A cycle end t_k that falls on a step time up to this round-off [steps] is not given one extra step.
_GRID_ROUNDOFF = 1e-9
# The control loop looks for a non-finite state every 64 steps (mask 63): a diverged MuJoCo
# state costs ~0.5 ms a step to carry on, and checking every step would cost ~1 µs a step.
_DIVERGENCE_CHECK_EVERY = 63


class Check(enum.Enum):
    """The checks of a replay, in the order they are reported; each value has a message."""

    SIMULATION = ("simulation", "MuJoCo warned or the state became non-finite")
    REQUIRED_TORQUE = ("required torque", "the plant needs more torque than a drive has to follow the plan")
    SATURATION = ("saturation", "the commanded torque exceeds a limit by more than saturation_tolerance")
    TRACKING = ("tracking", "a joint strays from the plan by more than max_tracking_error")
    FINAL_POSITION = ("final position", "the end effector misses B at t_k by more than max_final_error")
    TORQUE_DEVIATION = ("torque deviation", "the applied torque differs from the analytic torque by more "
                        "than max_torque_deviation")
    CONTACT = ("contact", "the arm touches the floor or itself")

    def __init__(self, label: str, message: str) -> None:
        self.label = label
        self.message = message


@dataclasses.dataclass(frozen=True)
class CheckResult:
    """The outcome of one check.

    Attributes:
      check: which check.  passed: its verdict.
      value: the measured quantity (its largest value), in the unit of threshold.
      threshold: the largest value allowed (None for a check without one, e.g. contacts that
        are only reported).
      joint: the joint (1-based) where value occurs, if any.
      time: when the check first fails [s], or when value occurs if it passes; None if unknown.
      detail: one line saying what was found.
    """

    check: Check
    passed: bool
    value: float
    threshold: float | None
    joint: int | None
    time: float | None
    detail: str

    def to_dict(self) -> dict:
        return {"check": self.check.label, "passed": self.passed, "value": self.value,
                "threshold": self.threshold, "joint": self.joint, "time": self.time, "detail": self.detail}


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


def _readonly(a) -> np.ndarray:
    a = np.asarray(a)
    a.setflags(write=False)
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class Replay:
    """One simulated work cycle; arrays are indexed by step, n = steps + 1 samples.

    Sample j is the state at time[j] and the torques acting from time[j] to time[j + 1] (the
    last sample's torques are those the controller would command next).

    Attributes:
      x: (d,) the decision vector, d = 6 or 12 with a free shape [rad/s, s].
      time: (n,) step times j·timestep [s].
      cycle_time: t_k [s].  end_index: first sample at or after t_k.
      timestep: [s].  open_loop: feed-forward only.  plant: the simulated robot.
      torque_limit: (3,) M_max [N·m].
      q_plan, qd_plan, qdd_plan: (n, 3) planned angles [rad], velocities [rad/s], accelerations [rad/s²].
      q_sim, qd_sim: (n, 3) simulated angles [rad] and velocities [rad/s].
      tau_ff: (n, 3) analytic feed-forward torque sent for each step [N·m], the plan's inverse
        dynamics at ff_time.
      ff_time: (n,) when tau_ff was evaluated [s]: mid-step or the step time.
      tau_cmd: (n, 3) commanded torque, before the drive's clamp [N·m].
      tau_applied: (n, 3) torque the motors applied (MuJoCo's actuator_force) [N·m].
      tau_required: (n, 3) MuJoCo inverse dynamics of the plant along the plan [N·m].
      ee_plan, ee_sim: (n, 3) planned and simulated end-effector positions [m].
      warnings: MuJoCo warning name -> count (only those that occurred).
      warning_messages: MuJoCo's warning texts, in order (the first of each kind).
      contacts: contact events, by first time.
      finite: the simulated state stayed finite.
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

    @property
    def steps(self) -> int:
        return len(self.time) - 1


def plan_times(scenario: Scenario, x) -> tuple[np.ndarray, int]:
    """Step times of a replay of x and the index of the first one at or after t_k.

    Returns:
      t: (n,) times j·timestep [s], from 0 to the first step at or after t_k + settle_time.
      end_index: the first j with t[j] >= t_k.
    Raises:
      ValueError: x is not problem.dim finite numbers, or its cycle never ends or lasts beyond the replay
        horizon (twice the cycle-time cap).
    """
    pr = scenario.problem
    x = np.asarray(x, dtype=float)
    if x.shape != (pr.dim,) or not np.all(np.isfinite(x)):
        names = "v1, v2, v3, t1, t2, t3" + (", ta1, ta2, ta3, tz1, tz2, tz3" if pr.dim == 12 else "")
        raise ValueError(f"x: expected {pr.dim} finite numbers {names}, got {x.tolist()}")
    if np.any(x[3:6] < 0):
        raise ValueError(f"x: start times must be >= 0 (the replay starts at rest at A at t = 0), "
                         f"got {x[3:6].tolist()}")
    tk = float(pr.timing(x[None, :]).cycle_time[0])
    if not math.isfinite(tk):
        raise ValueError("x: every joint that moves needs a positive velocity")
    end = tk + scenario.validation.settle_time
    if end > pr.horizon:
        raise ValueError(f"x: the cycle lasts {end:.4g} s, beyond the replay horizon of {pr.horizon:g} s "
                         f"(twice the cycle-time cap)")
    dt = scenario.validation.timestep
    end_index = max(int(math.ceil(tk / dt - _GRID_ROUNDOFF)), 0)
    steps = max(int(math.ceil(end / dt - _GRID_ROUNDOFF)), end_index)
    return np.arange(steps + 1) * dt, end_index


_WARNING_NAMES = [w.name for w in sorted(mujoco.mjtWarning.__members__.values(), key=int)
                  if w != mujoco.mjtWarning.mjNWARNING]


FEEDFORWARD = ("midpoint", "step")


def replay(scenario: Scenario, x, open_loop: bool = False, plant: Plant | None = None,
           feedforward: str = "midpoint") -> Replay:
    """Simulate the work cycle x of a scenario in MuJoCo under torque control.

    Args:
      scenario: the problem (arm, task, limits) and the [validation] settings.
      x: (d,) decision vector (v1, v2, v3 [rad/s], t1, t2, t3 [s], and with a free shape
        t_a1..3, t_z1..3 [s]).
      open_loop: send the analytic feed-forward alone (a diagnostic), without PD feedback.
      plant: the robot simulated; None is the scenario's own arm with no damping, friction or
        armature (from the scenario's MJCF if it names one). The controller always uses the
        scenario's arm.
      feedforward: "midpoint" evaluates the analytic torque for the step from t_j to t_j + dt
        at t_j + dt/2, "step" at t_j (see the module docstring).
    Raises:
      ValueError: x cannot be replayed (see :func:`plan_times`).
    """
    pr, vs = scenario.problem, scenario.validation
    x = np.array(x, dtype=float)
    t, end_index = plan_times(scenario, x)
    if plant is None:
        plant = Plant(pr.arm, mjcf=scenario.mjcf)
    limit = np.array(pr.torque_limit, dtype=float)
    dt = vs.timestep

    if feedforward not in FEEDFORWARD:
        raise ValueError(f"feedforward: expected one of {', '.join(FEEDFORWARD)}, got {feedforward!r}")

    # The plan at every step time, vectorised, and the feed-forward of every hold interval.
    q_plan, qd_plan, qdd_plan = pr.trajectory(x, t)
    t_ff = t + 0.5 * dt if feedforward == "midpoint" else t
    tau_ff = inverse_dynamics(*pr.trajectory(x, t_ff), pr.arm)
    kp, kd = np.array(vs.kp, dtype=float), np.array(vs.kd, dtype=float)
    if open_loop:
        kp, kd = np.zeros(3), np.zeros(3)
    offset = tau_ff + kp * q_plan + kd * qd_plan  # τ_cmd = offset − Kp·q − Kd·q̇

    model = plant.build(limit, dt)
    # A diverged state stays diverged (MuJoCo would otherwise reset it to qpos0 and carry on),
    # so that the checks see it; MuJoCo's warning texts are collected, not printed.
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    data = mujoco.MjData(model)
    n = len(t)
    q_sim, qd_sim = np.empty((n, 3)), np.empty((n, 3))
    tau_cmd, tau_applied = np.empty((n, 3)), np.empty((n, 3))
    data.qpos[:] = q_plan[0]
    data.qvel[:] = qd_plan[0]
    contact_steps: dict[tuple[int, int], list] = {}
    messages: list[str] = []
    previous_handler = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        _run(model, data, offset, kp, kd, q_sim, qd_sim, tau_cmd, tau_applied, contact_steps)
    finally:
        mujoco.set_mju_user_warning(previous_handler)
    warnings = {name: int(data.warning[i].number) for i, name in enumerate(_WARNING_NAMES)
                if data.warning[i].number}
    finite = bool(np.all(np.isfinite(q_sim)) and np.all(np.isfinite(qd_sim)))

    # After the run: the end effector of every simulated state, and what the plant needs.
    ee_sim = np.empty((n, 3))
    kin = mujoco.MjData(model)
    site = kin.site(EE_SITE).xpos
    for j in range(n):
        kin.qpos[:] = q_sim[j]
        mujoco.mj_kinematics(model, kin)
        ee_sim[j] = site
    tau_required = mujoco_inverse(model, q_plan, qd_plan, qdd_plan)

    contacts = tuple(sorted(
        (ContactEvent(bodies=(model.body(b1).name, model.body(b2).name), first_time=float(t[v[0]]),
                      steps=v[1], max_penetration=v[2]) for (b1, b2), v in contact_steps.items()),
        key=lambda c: c.first_time))
    arrays = dict(time=t, q_plan=q_plan, qd_plan=qd_plan, qdd_plan=qdd_plan, q_sim=q_sim, qd_sim=qd_sim,
                  tau_ff=tau_ff, ff_time=t_ff, tau_cmd=tau_cmd, tau_applied=tau_applied, tau_required=tau_required,
                  ee_plan=end_effector(q_plan, pr.arm), ee_sim=ee_sim, torque_limit=limit, x=x)
    return Replay(cycle_time=float(pr.timing(x[None]).cycle_time[0]),
                  end_index=end_index, timestep=dt, open_loop=open_loop, plant=plant,
                  warnings=warnings, warning_messages=tuple(messages), contacts=contacts, finite=finite,
                  **{k: _readonly(v) for k, v in arrays.items()})


def _run(model, data, offset, kp, kd, q_sim, qd_sim, tau_cmd, tau_applied, contact_steps) -> None:
    """The control loop: τ_cmd = offset_j − Kp·q − Kd·q̇, held over step j (see replay).

    A state that is no longer finite stops the run; the samples after it are left NaN.
    """
    n = len(q_sim)
    qpos, qvel, ctrl, force = data.qpos, data.qvel, data.ctrl, data.actuator_force
    step = mujoco.mj_step
    for j in range(n - 1):
        q_sim[j] = qpos
        qd_sim[j] = qvel
        u = offset[j] - kp * qpos - kd * qvel
        tau_cmd[j] = u
        ctrl[:] = u
        step(model, data)
        tau_applied[j] = force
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
    ctrl[:] = u
    mujoco.mj_forward(model, data)
    tau_applied[-1] = force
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


# -- checks -----------------------------------------------------------------------------------
def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def _inf_if_bad(a: np.ndarray) -> np.ndarray:
    """a with NaN (a diverged simulation) replaced by +inf, so that it fails every threshold."""
    return np.where(np.isnan(a), np.inf, a)


def _worst(a: np.ndarray) -> tuple[float, int, int]:
    """Largest entry of an (n, 3) array: (value, step, joint index)."""
    k, j = np.unravel_index(int(np.argmax(a)), a.shape)
    return float(a[k, j]), int(k), int(j)


def _check_required(r: Replay) -> CheckResult:
    need = np.abs(r.tau_required)
    excess = need - r.torque_limit
    over = excess > 0.0  # no tolerance: the drives cannot give more than their limit
    if not over.any():
        _, k, j = _worst(need / r.torque_limit)
        return CheckResult(Check.REQUIRED_TORQUE, True, float(need[k, j]), float(r.torque_limit[j]), j + 1,
                           float(r.time[k]), f"the plan needs at most {need[k, j]:.4f} of joint {j + 1}'s "
                           f"{r.torque_limit[j]:g} N·m (at t = {r.time[k]:.3f} s)")
    parts = []
    for j in range(3):
        steps = np.flatnonzero(over[:, j])
        if not steps.size:
            continue
        k = int(np.argmax(excess[:, j]))
        parts.append(f"joint {j + 1} needs {need[k, j]:.4f} N·m at t = {r.time[k]:.3f} s, "
                     f"{excess[k, j]:.4f} N·m over its {r.torque_limit[j]:g} N·m limit "
                     f"({steps.size} steps over, the first at t = {r.time[steps[0]]:.3f} s, "
                     f"the last at t = {r.time[steps[-1]]:.3f} s)")
    _, k, j = _worst(excess)
    return CheckResult(Check.REQUIRED_TORQUE, False, float(need[k, j]), float(r.torque_limit[j]), j + 1,
                       float(r.time[_first(over.any(axis=1))]), "; ".join(parts))


def _check_saturation(r: Replay, tol: float) -> tuple[CheckResult, int, float]:
    excess = _inf_if_bad(np.maximum(np.abs(r.tau_cmd) - r.torque_limit, 0.0))
    clamped = excess.max(axis=1) > 0.0
    saturated = int(np.count_nonzero(clamped))
    worst, k, j = _worst(excess)
    passed = worst <= tol
    if not saturated:
        return (CheckResult(Check.SATURATION, True, 0.0, tol, None, None,
                            "the commanded torque stays within the limits"), 0, 0.0)
    k0 = _first(excess.max(axis=1) > tol) if not passed else _first(clamped)
    detail = (f"{saturated} steps clamped; the largest excess is {worst:.4g} N·m on joint {j + 1} at "
              f"t = {r.time[k]:.3f} s (tolerance {tol:g} N·m)")
    return (CheckResult(Check.SATURATION, passed, worst, tol, j + 1, float(r.time[k0]), detail),
            saturated, worst)


def _check_tracking(r: Replay, tol: float) -> tuple[CheckResult, np.ndarray]:
    err = _inf_if_bad(np.abs(r.q_sim - r.q_plan))
    max_err = err.max(axis=0)
    worst, k, j = _worst(err)
    passed = worst <= tol
    if passed:
        detail = f"largest error {worst:.3g} rad on joint {j + 1} at t = {r.time[k]:.3f} s (limit {tol:g} rad)"
    else:
        k = _first((err > tol).any(axis=1))
        detail = f"largest error {worst:.3g} rad on joint {j + 1}, beyond {tol:g} rad from t = {r.time[k]:.3f} s"
    return CheckResult(Check.TRACKING, passed, worst, tol, j + 1, float(r.time[k]), detail), max_err


def _check_final(r: Replay, tol: float) -> tuple[CheckResult, float]:
    k = r.end_index
    e = float(_inf_if_bad(np.linalg.norm(r.ee_sim[k] - r.ee_plan[k])))
    passed = e <= tol
    detail = f"the end effector is {e:.3g} m from B at t = {r.time[k]:.3f} s (limit {tol:g} m)"
    return CheckResult(Check.FINAL_POSITION, passed, e, tol, None, float(r.time[k]), detail), e


def _check_deviation(r: Replay, tol: float) -> CheckResult:
    dev = _inf_if_bad(np.abs(r.tau_applied - r.tau_ff))
    worst, k, j = _worst(dev)
    passed = worst <= tol
    k0 = k if passed else _first((dev > tol).any(axis=1))
    detail = (f"applied minus analytic torque peaks at {worst:.4g} N·m on joint {j + 1} at t = {r.time[k]:.3f} s "
              f"(limit {tol:g} N·m)")
    return CheckResult(Check.TORQUE_DEVIATION, passed, worst, tol, j + 1, float(r.time[k0]), detail)


def _check_simulation(r: Replay) -> CheckResult:
    problems = [f"{name} x{n}" for name, n in r.warnings.items()]
    bad = ~(np.isfinite(r.q_sim).all(axis=1) & np.isfinite(r.qd_sim).all(axis=1))
    k = _first(bad)
    if k is not None:
        problems.append(f"non-finite state from t = {r.time[k]:.3f} s")
    if r.warning_messages:
        problems.append(f"first warning: {r.warning_messages[0].strip()}")
    passed = not problems
    detail = "no warnings, finite state" if passed else "; ".join(problems)
    return CheckResult(Check.SIMULATION, passed, float(sum(r.warnings.values()) + int(bad.sum())), 0.0,
                       None, float(r.time[k]) if k is not None else None, detail)


def _check_contacts(r: Replay, fail: bool) -> CheckResult:
    if not r.contacts:
        return CheckResult(Check.CONTACT, True, 0.0, 0.0 if fail else None, None, None, "no contacts")
    parts = [f"{a}-{b} from t = {c.first_time:.3f} s for {c.steps} steps (depth {c.max_penetration:.3g} m)"
             for c in r.contacts for a, b in [c.bodies]]
    steps = float(sum(c.steps for c in r.contacts))
    return CheckResult(Check.CONTACT, not fail, steps, 0.0 if fail else None, None,
                       r.contacts[0].first_time, "; ".join(parts))


@dataclasses.dataclass(frozen=True, eq=False)
class ValidationReport:
    """The verdict on one replay.

    Attributes:
      passed: every check passed.
      checks: one CheckResult per Check, in Check order.
      reasons: one line per failed check.
      max_tracking_error: (3,) max |q − q_plan| per joint [rad].
      final_position_error: end-effector error at t_k [m].
      peak_required_torque: (3,) max |τ_required| per joint [N·m].
      peak_commanded_torque: (3,) max |τ_cmd| per joint [N·m].
      peak_applied_torque: (3,) max |τ_applied| per joint [N·m].
      torque_limit: (3,) M_max [N·m].
      saturated_steps: steps where some commanded torque exceeded its limit.
      max_saturation_excess: the largest such excess [N·m].
      warnings: MuJoCo warning name -> count.
      contacts: contact events.
      settings: the thresholds used.
      replay: the simulated cycle (None when not kept).
    """

    passed: bool
    checks: tuple[CheckResult, ...]
    reasons: tuple[str, ...]
    max_tracking_error: np.ndarray
    final_position_error: float
    peak_required_torque: np.ndarray
    peak_commanded_torque: np.ndarray
    peak_applied_torque: np.ndarray
    torque_limit: np.ndarray
    saturated_steps: int
    max_saturation_excess: float
    warnings: dict[str, int]
    contacts: tuple[ContactEvent, ...]
    settings: ValidationSettings
    x: np.ndarray
    cycle_time: float
    open_loop: bool
    plant: Plant
    replay: Replay | None

    def check(self, which: Check) -> CheckResult:
        return next(c for c in self.checks if c.check is which)

    @property
    def failed(self) -> tuple[Check, ...]:
        return tuple(c.check for c in self.checks if not c.passed)

    @property
    def first_failure(self) -> Check | None:
        """The failed check that fails earliest in the cycle (ties and unknown times: Check order)."""
        bad = [c for c in self.checks if not c.passed]
        if not bad:
            return None
        order = list(Check)
        return min(bad, key=lambda c: (c.time if c.time is not None else math.inf, order.index(c.check))).check

    def to_dict(self) -> dict:
        """The JSON object of ``workcycle validate --json`` (no per-step arrays; None for a
        non-finite value)."""
        return _json_safe({
            "passed": self.passed,
            "reasons": list(self.reasons),
            "max_tracking_error": self.max_tracking_error,
            "final_position_error": self.final_position_error,
            "peak_required_torque": self.peak_required_torque,
            "peak_commanded_torque": self.peak_commanded_torque,
            "peak_applied_torque": self.peak_applied_torque,
            "torque_limit": self.torque_limit,
            "saturated_steps": self.saturated_steps,
            "max_saturation_excess": self.max_saturation_excess,
            "warnings": dict(self.warnings),
            "contacts": [c.to_dict() for c in self.contacts],
            "first_failure": self.first_failure.label if self.first_failure else None,
            "checks": [c.to_dict() for c in self.checks],
            "x": self.x,
            "cycle_time": self.cycle_time,
            "open_loop": self.open_loop,
            "timestep": self.settings.timestep,
            "plant": _plant_dict(self.plant),
        })


def _json_safe(v):
    """v with arrays as lists and non-finite floats (a diverged replay) as None."""
    if isinstance(v, dict):
        return {k: _json_safe(a) for k, a in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(a) for a in v]
    if isinstance(v, np.ndarray):
        return _json_safe(v.tolist())
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def _plant_dict(p: Plant) -> dict:
    return {"payload": p.arm.payload, "damping": list(p.damping), "frictionloss": list(p.frictionloss),
            "armature": list(p.armature)}


def assess(r: Replay, settings: ValidationSettings, keep_replay: bool = True) -> ValidationReport:
    """Run every check on a replay."""
    required = _check_required(r)
    saturation, saturated, worst = _check_saturation(r, settings.saturation_tolerance)
    tracking, max_err = _check_tracking(r, settings.max_tracking_error)
    final, final_err = _check_final(r, settings.max_final_error)
    checks = {
        Check.SIMULATION: _check_simulation(r),
        Check.REQUIRED_TORQUE: required,
        Check.SATURATION: saturation,
        Check.TRACKING: tracking,
        Check.FINAL_POSITION: final,
        Check.TORQUE_DEVIATION: _check_deviation(r, settings.max_torque_deviation),
        Check.CONTACT: _check_contacts(r, settings.fail_on_contact),
    }
    ordered = tuple(checks[c] for c in Check)
    reasons = tuple(f"{c.check.label}: {c.detail}" for c in ordered if not c.passed)

    def peak(a):
        return np.abs(a).max(axis=0)

    return ValidationReport(
        passed=not reasons, checks=ordered, reasons=reasons, max_tracking_error=_readonly(max_err),
        final_position_error=final_err, peak_required_torque=_readonly(peak(r.tau_required)),
        peak_commanded_torque=_readonly(peak(r.tau_cmd)), peak_applied_torque=_readonly(peak(r.tau_applied)),
        torque_limit=r.torque_limit, saturated_steps=saturated, max_saturation_excess=worst,
        warnings=dict(r.warnings), contacts=r.contacts, settings=settings, x=r.x, cycle_time=r.cycle_time,
        open_loop=r.open_loop, plant=r.plant, replay=r if keep_replay else None,
    )


def validate(scenario: Scenario, x, open_loop: bool = False, plant: Plant | None = None,
             keep_replay: bool = True, feedforward: str = "midpoint") -> ValidationReport:
    """Replay x (see :func:`replay`) and judge it with the scenario's [validation] thresholds."""
    r = replay(scenario, x, open_loop=open_loop, plant=plant, feedforward=feedforward)
    return assess(r, scenario.validation, keep_replay)


# -- robustness -------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class PerturbationRanges:
    """How far sampled plants differ from the model; each plant draws every value uniformly.

    Attributes:
      payload: the payload mass is scaled by a factor in [1 − payload, 1 + payload]
        (default ±10 %).
      damping: viscous damping of each joint in [0, damping] N·m·s/rad (default 0.1: 0.06 N·m
        at the paper's 0.6 rad/s).
      friction: dry friction of each joint in [0, friction] N·m (default 0.1).
      armature: rotor inertia of each joint in [0, armature] kg·m² (default 0.01, under 1 % of
        joint 2's inertia).
    """

    payload: float = 0.1
    damping: float = 0.1
    friction: float = 0.1
    armature: float = 0.01

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{f.name}: perturbation range must be a finite number >= 0, got {v!r}")
        if self.payload > 1:
            raise ValueError(f"payload: perturbation fraction must be <= 1, got {self.payload!r}")


def sample_plants(plant: Plant, n: int, seed: int, ranges: PerturbationRanges = PerturbationRanges()
                  ) -> tuple[Plant, ...]:
    """n plants around a nominal one, drawn with numpy.random.default_rng(seed)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        scale = 1.0 + rng.uniform(-ranges.payload, ranges.payload)
        out.append(dataclasses.replace(
            plant,
            arm=plant.arm.replace(payload=plant.arm.payload * scale),
            damping=tuple(np.add(plant.damping, rng.uniform(0.0, ranges.damping, 3))),
            frictionloss=tuple(np.add(plant.frictionloss, rng.uniform(0.0, ranges.friction, 3))),
            armature=tuple(np.add(plant.armature, rng.uniform(0.0, ranges.armature, 3))),
        ))
    return tuple(out)


@dataclasses.dataclass(frozen=True, eq=False)
class RobustnessReport:
    """A plan replayed against sampled plants.

    Attributes:
      seed: the sampling seed.  ranges: the perturbation ranges.
      reports: one ValidationReport per plant (replays not kept).
    """

    seed: int
    ranges: PerturbationRanges
    reports: tuple[ValidationReport, ...]

    @property
    def plants(self) -> int:
        return len(self.reports)

    @property
    def passed(self) -> int:
        return sum(r.passed for r in self.reports)

    @property
    def first_failures(self) -> dict[str, int]:
        """Check label -> how many plants fail it first."""
        out: dict[str, int] = {}
        for r in self.reports:
            if r.first_failure is not None:
                out[r.first_failure.label] = out.get(r.first_failure.label, 0) + 1
        return out

    def to_dict(self) -> dict:
        return _json_safe({
            "plants": self.plants,
            "passed": self.passed,
            "seed": self.seed,
            "ranges": dataclasses.asdict(self.ranges),
            "first_failures": self.first_failures,
            "results": [{**_plant_dict(r.plant), "passed": r.passed,
                         "first_failure": r.first_failure.label if r.first_failure else None,
                         "peak_required_torque": r.peak_required_torque,
                         "max_tracking_error": r.max_tracking_error,
                         "reasons": list(r.reasons)} for r in self.reports],
        })


def robustness(scenario: Scenario, x, n: int, seed: int = 0,
               ranges: PerturbationRanges = PerturbationRanges(), open_loop: bool = False,
               feedforward: str = "midpoint") -> RobustnessReport:
    """Replay x against n plants sampled around the scenario's arm (see :func:`sample_plants`)."""
    nominal = Plant(scenario.problem.arm, mjcf=scenario.mjcf)
    reports = tuple(validate(scenario, x, open_loop=open_loop, plant=p, keep_replay=False,
                             feedforward=feedforward)
                    for p in sample_plants(nominal, n, seed, ranges))
    return RobustnessReport(seed=seed, ranges=ranges, reports=reports)


# -- reports ----------------------------------------------------------------------------------
def format_validation(r: ValidationReport, title: str = "") -> str:
    """The human-readable report of ``workcycle validate``."""
    mode = "open loop (feed-forward only)" if r.open_loop else "feed-forward + PD"
    plant = "nominal plant" if r.plant.nominal else "perturbed plant"
    lines = []
    if title:
        lines.append(title)
    lines += [
        f"x = {', '.join(f'{v:g}' for v in r.x)}   t_k = {r.cycle_time:.4f} s   "
        f"step {r.settings.timestep * 1e3:g} ms (RK4)   {mode}   {plant} (payload {r.plant.arm.payload:g} kg)",
        "joint   max tracking [rad]   peak required / limit [N·m]   peak commanded [N·m]",
    ]
    for i in range(3):
        lines.append(f"  {i + 1}   {r.max_tracking_error[i]:18.3e}   {r.peak_required_torque[i]:13.4f} / "
                     f"{r.torque_limit[i]:<8g}   {r.peak_commanded_torque[i]:18.4f}")
    lines.append(f"end-effector error at t_k: {r.final_position_error:.3e} m   saturated steps: "
                 f"{r.saturated_steps}   warnings: {', '.join(f'{k} x{v}' for k, v in r.warnings.items()) or 'none'}")
    lines.append(f"contacts: {r.check(Check.CONTACT).detail}")
    if r.passed:
        lines.append("verdict: passed")
    else:
        lines.append(f"verdict: FAILED (first: {r.first_failure.label})")
        lines += [f"  - {reason}" for reason in r.reasons]
    return "\n".join(lines)


def format_robustness(rb: RobustnessReport) -> str:
    """The human-readable summary of ``workcycle validate --perturb``."""
    g = rb.ranges
    lines = [
        f"perturbed plants: {rb.passed} of {rb.plants} pass (seed {rb.seed}; payload ±{g.payload:g}, "
        f"damping <= {g.damping:g} N·m·s/rad, friction <= {g.friction:g} N·m, armature <= {g.armature:g} kg·m²)",
    ]
    if rb.first_failures:
        lines.append("fails first: " + ", ".join(f"{k} {v}" for k, v in
                                                 sorted(rb.first_failures.items(), key=lambda kv: -kv[1])))
    lines.append("  #   payload [kg]   max damping   max friction   max armature   verdict")
    for i, r in enumerate(rb.reports):
        p = r.plant
        verdict = "passed" if r.passed else f"failed: {r.first_failure.label}"
        lines.append(f"  {i + 1:<3} {p.arm.payload:12.4f}   {max(p.damping):11.4f}   {max(p.frictionloss):12.4f}"
                     f"   {max(p.armature):12.5f}   {verdict}")
    return "\n".join(lines)
