"""An external joint trajectory as the reference of a replay (``workcycle validate --trajectory``).

A trajectory from another planner has no decision vector x and no analytic model behind it, so
the replay follows it as given and takes the torque from the plant itself:

* **Checks.** :func:`reference` takes the samples t (m,), q (m, n) and, where given, q̇ and q̈. t
  must increase strictly (from any start: the replay starts at the first sample, its time 0),
  with no step shorter than MIN_STEP or longer than MAX_GAP, and the whole must fit in MAX_STEPS
  replay steps (:mod:`workcycle.sim.validate.bounds`); every q must lie in its joint's range (the
  plant's MJCF, up to :data:`~workcycle.sim.validate.task.RANGE_TOLERANCE`) and every q̇ given
  within the scenario's ``limits.velocity``. A value that fails raises an InputError naming the
  sample's place in the file, the column and the reason.
* **Between the samples.** The reference at the plant's step times is a piecewise polynomial
  through the samples (SciPy): with q, q̇ and q̈ the quintic Hermite interpolant
  (:func:`quintic_hermite`: q, q̇ and q̈ exact at every sample, q̈ continuous); with q and q̇
  the cubic Hermite one (``CubicHermiteSpline``: q and q̇ exact, q̈ jumps at the samples); with q
  alone the cubic spline (``CubicSpline``, not-a-knot ends: q exact, q̈ continuous), whose
  derivatives are then q̇ and q̈. After the last sample the reference holds its q at rest for
  ``validation.settle_time``, as a cycle holds at B.
* **What the arm carries.** An optional payload (m,) [kg] is the mass at the end effector from
  each sample until the next (a cell's part, picked and placed), as the replay of a cycle changes
  the payload body's mass (:mod:`workcycle.sim.validate.loads`); a scenario with a [cycle] needs
  it, since its own schedule comes from its x. Without it the arm carries robot.payload.
* **Feed-forward.** τ_ff of each hold interval is MuJoCo's inverse dynamics (``mj_inverse``) of
  the scenario's own plant along the reference, with what the arm carries then, at the
  interval's midpoint or start, as the analytic torque is for a cycle of x; the replay
  (:func:`workcycle.sim.validate.replay.simulate`) and the checks are then the same.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from scipy import interpolate

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.schema import FIELDS
from workcycle.optimizer.problem.cycle import CycleProblem
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.sim.plant.model import Plant
from workcycle.sim.plant.placement import place
from workcycle.sim.validate.bounds import MAX_GAP, MAX_STEPS, MIN_STEP, VELOCITY_TOLERANCE
from workcycle.sim.validate.loads import required_torque
from workcycle.sim.validate.replay import FEEDFORWARD, Plan, Replay, simulate, step_times
from workcycle.sim.validate.task import RANGE_TOLERANCE, joint_ranges

__all__ = ["Reference", "reference", "reference_plan",
           "quintic_hermite", "replay_reference", "required_at_samples"]



@dataclasses.dataclass(frozen=True, eq=False)
class Reference:
    """An external trajectory, checked, and its interpolant.

    Attributes:
      t: (m,) sample times from the first [s] (the file's minus its first).
      q, qd, qdd: (m, n) the samples [rad, rad/s, rad/s²]: given, or the interpolant's
        derivatives where the file has no such column.
      given: the groups given: ("q",), ("q", "qd") or ("q", "qd", "qdd"), and "payload" if given.
      payload: (m,) what the arm carries from each sample until the next [kg] (robot.payload
        throughout where none is given).
      method: the interpolant, in words.
      start: the file's first time [s].
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    payload: np.ndarray
    given: tuple[str, ...]
    method: str
    start: float
    _poly: tuple[Callable, Callable, Callable]

    @property
    def duration(self) -> float:
        """From the first sample to the last [s]."""
        return float(self.t[-1])

    def at(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q̇, q̈ (k, n) [rad, rad/s, rad/s²] at times t (k,) [s] from the first sample; after
        the last one, its q at rest."""
        t = np.asarray(t, dtype=float)
        inside = np.minimum(t, self.duration)
        q, qd, qdd = (np.asarray(f(inside), dtype=float) for f in self._poly)
        after = t > self.duration
        q[after] = self.q[-1]
        qd[after] = 0.0
        qdd[after] = 0.0
        return q, qd, qdd

    def carried(self, t) -> np.ndarray:
        """(k,) what the arm carries at times t (k,) [s] from the first sample [kg]: the payload of
        the last sample at or before each."""
        i = np.searchsorted(self.t, np.asarray(t, dtype=float), side="right") - 1
        return self.payload[np.clip(i, 0, len(self.t) - 1)]


def quintic_hermite(t, q, qd, qdd) -> np.ndarray:
    """The coefficients of the quintic Hermite interpolant through samples t (m,) [s] of q, q̇, q̈
    (m, n), as ``scipy.interpolate.PPoly`` takes them: (6, m − 1, n), the highest power first,
    in powers of the time since each interval's start.

    On each interval of length h the quintic has the given q, q̇, q̈ at both ends; its
    coefficients are those of the closed form (what ``BPoly.from_derivatives`` builds interval
    by interval, tests/test_trajectory.py), computed for all intervals at once.
    """
    h = np.diff(t)[:, None]
    p0, p1, v0, v1, a0, a1 = q[:-1], q[1:], qd[:-1], qd[1:], qdd[:-1], qdd[1:]
    dp = p1 - p0
    c3 = (20 * dp - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h**2) / (2 * h**3)
    c4 = (-30 * dp + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h**2) / (2 * h**4)
    c5 = (12 * dp - 6 * (v1 + v0) * h + (a1 - a0) * h**2) / (2 * h**5)
    return np.stack([c5, c4, c3, 0.5 * a0, v0, p0])


def _polynomials(t, q, qd, qdd):
    """The interpolant's q, q̇, q̈ as functions of time, and its name (module docstring)."""
    if qdd is not None:
        spline, method = interpolate.PPoly(quintic_hermite(t, q, qd, qdd), t), "quintic Hermite through q, q̇, q̈"
    elif qd is not None:
        spline, method = interpolate.CubicHermiteSpline(t, q, qd, axis=0), "cubic Hermite through q, q̇"
    else:
        spline, method = interpolate.CubicSpline(t, q, axis=0), "cubic spline through q (not-a-knot)"
    return (spline, spline.derivative(1), spline.derivative(2)), method


def reference(scenario: Scenario, t, q, qd=None, qdd=None, payload=None, *,
              where: Callable[[int], str] | None = None, source: str = "the trajectory",
              field: str = "trajectory") -> Reference:
    """The checked reference of samples t (m,) [s], q (m, n) [rad] and optionally qd (m, n)
    [rad/s], with qd qdd (m, n) [rad/s²], and payload (m,) [kg] (see the module docstring).

    Args:
      where: sample i's place in its file, as errors name it (default ``sample i+1``).
      source: the file, as errors about the whole name it.
    Raises:
      InputError: ``field``: a shape that is not the scenario's n joints, a value that is not
        finite, fewer than 2 samples, times that do not increase or have a step under MIN_STEP or
        over MAX_GAP,
        a trajectory over MAX_STEPS replay steps, a q out of its joint's range or a q̇ over its
        velocity limit, a payload outside robot.payload's range, or none for a scenario with a
        [cycle].
    """
    pr, dt = scenario.problem, scenario.validation.timestep
    where = where or (lambda i: f"sample {i + 1}")
    t = np.asarray(t, dtype=float)
    arrays = {"q": q, "qd": qd, "qdd": qdd}
    given = tuple(k for k, v in arrays.items() if v is not None)
    if given not in (("q",), ("q", "qd"), ("q", "qd", "qdd")):
        raise InputError(field, "q̈ needs q̇: give q, q and q̇, or all three")
    arrays = {k: np.asarray(arrays[k], dtype=float) for k in given}
    m = t.shape[0] if t.ndim == 1 else -1
    if m < 2 or any(a.shape != (m, pr.n) for a in arrays.values()):
        raise InputError(field, f"expected t of m >= 2 samples and q (m, {pr.n}), got t {t.shape} and "
                         + ", ".join(f"{k} {a.shape}" for k, a in arrays.items()))
    for name, a in {"t": t[:, None], **arrays}.items():
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            raise InputError(field, f"{where(int(bad[0, 0]))}, column {name}{'' if name == 't' else bad[0, 1] + 1}: "
                             "not a finite number")
    step = np.diff(t)
    if np.any(step <= 0.0):
        i = int(np.flatnonzero(step <= 0.0)[0]) + 1
        raise InputError(field, f"{where(i)}, column t: {t[i]:.9g} s is not after the sample before it "
                         f"({t[i - 1]:.9g} s): times must increase strictly")
    if np.any(step < MIN_STEP):
        i = int(np.flatnonzero(step < MIN_STEP)[0]) + 1
        raise InputError(field, f"{where(i)}, column t: {t[i]:.9g} s is {step[i - 1]:.3g} s after the sample "
                         f"before it, less than {MIN_STEP:g} s between samples")
    if np.any(step > MAX_GAP):
        i = int(np.flatnonzero(step > MAX_GAP)[0]) + 1
        raise InputError(field, f"{where(i)}, column t: a gap of {step[i - 1]:.6g} s after {t[i - 1]:.9g} s, "
                         f"more than {MAX_GAP:g} s between samples (are samples missing?)")
    duration = float(t[-1] - t[0])
    if (duration + scenario.validation.settle_time) / dt > MAX_STEPS:
        raise InputError(field, f"{source} lasts {duration:.6g} s: the replay takes at most {MAX_STEPS} steps "
                         f"of {dt:g} s ({MAX_STEPS * dt:g} s with validation.settle_time)")
    lo, hi = joint_ranges(Plant.of(scenario).build(pr.torque_limit, dt))
    out = (arrays["q"] < lo - RANGE_TOLERANCE) | (arrays["q"] > hi + RANGE_TOLERANCE)
    if out.any():
        i, j = (int(v) for v in np.argwhere(out)[0])
        raise InputError(field, f"{where(i)}, column q{j + 1}: {arrays['q'][i, j]:.9g} rad is outside joint {j + 1}'s "
                         f"range [{lo[j]:g}, {hi[j]:g}] rad")
    if "qd" in arrays:
        v_max = np.asarray(pr.v_max, dtype=float)
        fast = np.abs(arrays["qd"]) > v_max * (1.0 + VELOCITY_TOLERANCE)
        if fast.any():
            i, j = (int(v) for v in np.argwhere(fast)[0])
            raise InputError(field, f"{where(i)}, column qd{j + 1}: {arrays['qd'][i, j]:.9g} rad/s is beyond joint "
                             f"{j + 1}'s velocity limit of {v_max[j]:g} rad/s (limits.velocity)")
    if payload is None and isinstance(pr, CycleProblem):
        raise InputError(field, f"{source}: no column 'payload': the scenario is a cycle that picks and places a "
                         "part, so give what the arm carries at each sample [kg]")
    mass = np.full(m, float(pr.arm.payload)) if payload is None else np.asarray(payload, dtype=float)
    lo_kg, hi_kg = FIELDS["robot"]["payload"].lo, FIELDS["robot"]["payload"].hi  # robot.payload's range
    if mass.shape != (m,):
        raise InputError(field, f"expected a payload of m = {m} masses, got shape {mass.shape}")
    wrong = ~(np.isfinite(mass) & (mass >= lo_kg) & (mass <= hi_kg))
    if wrong.any():
        i = int(np.flatnonzero(wrong)[0])
        raise InputError(field, f"{where(i)}, column payload: {mass[i]:g} kg is outside robot.payload's range "
                         f"[{lo_kg:g}, {hi_kg:g}] kg")
    s = t - t[0]
    poly, method = _polynomials(s, arrays["q"], arrays.get("qd"), arrays.get("qdd"))
    derived = [np.asarray(f(s), dtype=float) for f in poly]
    full = [arrays.get(k, derived[i]) for i, k in enumerate(("q", "qd", "qdd"))]
    return Reference(t=s, q=full[0], qd=full[1], qdd=full[2], payload=mass,
                     given=given + (("payload",) if payload is not None else ()), method=method,
                     start=float(t[0]), _poly=poly)


def _controller_model(scenario: Scenario):
    """The scenario's own plant as the replay builds it, placed in the cell: the model whose
    inverse dynamics are the feed-forward."""
    return place(Plant.of(scenario).build(scenario.problem.torque_limit, scenario.validation.timestep),
                 scenario.base)


def reference_plan(scenario: Scenario, ref: Reference, feedforward: str = "midpoint") -> Plan:
    """The plan of a replay that follows ref: the reference at every step time from 0 to its
    duration + ``validation.settle_time`` and the feed-forward τ_ff (``mj_inverse`` of the
    scenario's plant) of every hold interval, at its midpoint or its start.

    Raises:
      InputError: feedforward is not one of FEEDFORWARD.
    """
    if feedforward not in FEEDFORWARD:
        raise InputError("feedforward", f"expected one of {', '.join(FEEDFORWARD)}, got {feedforward!r}")
    dt = scenario.validation.timestep
    t, end_index = step_times(ref.duration, ref.duration + scenario.validation.settle_time, dt)
    q, qd, qdd = ref.at(t)
    t_ff = t + 0.5 * dt if feedforward == "midpoint" else t
    carried_ff = ref.carried(t_ff)
    tau_ff = required_torque(_controller_model(scenario), Plant.of(scenario), *ref.at(t_ff), carried_ff)
    return Plan(time=t, end_index=end_index, q=q, qd=qd, qdd=qdd, ff_time=t_ff, tau_ff=tau_ff,
                carried=ref.carried(t), carried_ff=carried_ff)


def required_at_samples(scenario: Scenario, ref: Reference) -> np.ndarray:
    """(m, n) the torque the scenario's plant needs at each sample of ref, ``mj_inverse`` at its
    q, q̇, q̈ with what the arm carries there [N·m]."""
    return required_torque(_controller_model(scenario), Plant.of(scenario), ref.q, ref.qd, ref.qdd, ref.payload)


def replay_reference(scenario: Scenario, ref: Reference, open_loop: bool = False,
                     feedforward: str = "midpoint") -> Replay:
    """Simulate the scenario's plant following ref under the replay's torque control
    (:func:`workcycle.sim.validate.replay.simulate`); its x is empty and its t_k is ref's duration."""
    p = reference_plan(scenario, ref, feedforward)
    return simulate(scenario, p, x=np.empty(0), cycle_time=ref.duration, open_loop=open_loop)

