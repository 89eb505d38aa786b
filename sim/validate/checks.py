"""The checks that validate a replay, and the verdict they give.

:func:`validate` replays a cycle (:func:`workcycle.sim.validate.replay.replay`) and :func:`assess` judges
it. Each threshold is a field of ``[validation]``; see :class:`Check`:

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
* ``contact``: contacts of the arm with the floor or between its links. A contact that is present
  is always named, with its bodies, time and depth, and its check is never shown as ok: it fails
  the replay if ``fail_on_contact`` is set, and is a warning otherwise (the analytic model has no
  contact forces, so a contact also shows in tracking and torque).

A value that a diverged simulation leaves NaN counts as +inf, so that it fails every threshold.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from workcycle.optimizer.scenario.loader import Scenario, ValidationSettings
from workcycle.sim.plant.model import Plant
from workcycle.sim.validate.replay import ContactEvent, Replay, readonly, replay

__all__ = ["Check", "CheckResult", "ValidationReport", "assess", "validate"]


class Check(enum.Enum):
    """The checks of a replay, in the order they are reported; each value has a message."""

    SIMULATION = ("simulation", "MuJoCo warned or the state became non-finite")
    REQUIRED_TORQUE = ("required torque", "the plant needs more torque than a drive has to follow the plan")
    SATURATION = ("saturation", "the commanded torque exceeds a limit by more than saturation_tolerance")
    TRACKING = ("tracking", "a joint strays from the plan by more than max_tracking_error")
    FINAL_POSITION = ("final position", "the end effector misses B at t_k by more than max_final_error")
    TORQUE_DEVIATION = ("torque deviation", ("the applied torque differs from the analytic torque by more "
                        "than max_torque_deviation"))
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
      warning: passed, but with something present that the report must not call ok (a contact
        when fail_on_contact is off).
    """

    check: Check
    passed: bool
    value: float
    threshold: float | None
    joint: int | None
    time: float | None
    detail: str
    warning: bool = False

    @property
    def status(self) -> str:
        """How a report shows the verdict: "ok", "warn" or "FAIL"."""
        return "FAIL" if not self.passed else "warn" if self.warning else "ok"

    def to_dict(self) -> dict:
        return {"check": self.check.label, "passed": self.passed, "warning": self.warning, "value": self.value,
                "threshold": self.threshold, "joint": self.joint, "time": self.time, "detail": self.detail}


#: A segment's bounds are found on the step grid to within this [s] (round-off of their sums).
_GRID = 1e-9


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def _inf_if_bad(a: np.ndarray) -> np.ndarray:
    """a with NaN (a diverged simulation) replaced by +inf, so that it fails every threshold."""
    return np.where(np.isnan(a), np.inf, a)


def _worst(a: np.ndarray) -> tuple[float, int, int]:
    """Largest entry of a (steps, joints) array: (value, step, joint index)."""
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
    for j in range(need.shape[1]):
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
    where = "the last stop" if getattr(r, "segments", ()) else "B"
    detail = f"the end effector is {e:.3g} m from {where} at t = {r.time[k]:.3f} s (limit {tol:g} m)"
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
        problems.append(f"MuJoCo: {r.warning_messages[0].strip()}")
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
    note = "" if fail else " (fail_on_contact is off: a warning)"
    return CheckResult(Check.CONTACT, not fail, steps, 0.0 if fail else None, None,
                       r.contacts[0].first_time, "the arm touches: " + "; ".join(parts) + note, warning=not fail)


@dataclasses.dataclass(frozen=True, eq=False)
class ValidationReport:
    """The verdict on one replay.

    Attributes:
      passed: every check passed.
      checks: one CheckResult per Check, in Check order.
      reasons: one line per failed check.
      max_tracking_error: (n,) max |q − q_plan| per joint [rad].
      final_position_error: end-effector error at t_k [m].
      peak_required_torque: (n,) max |τ_required| per joint [N·m].
      peak_commanded_torque: (n,) max |τ_cmd| per joint [N·m].
      peak_applied_torque: (n,) max |τ_applied| per joint [N·m].
      torque_limit: (n,) M_max [N·m].
      saturated_steps: steps where some commanded torque exceeded its limit.
      max_saturation_excess: the largest such excess [N·m].
      warnings: MuJoCo warning name -> count.
      contacts: contact events.
      settings: the thresholds used.
      replay: the simulated cycle (None when not kept).
      moves: a cycle's report per move (:func:`move_rows`); empty for a single move.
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
    moves: tuple[dict, ...] = ()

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
        """The object of ``workcycle validate --json``, no per-step arrays. Values are plain or
        NumPy and may be non-finite (a diverged replay): the output layer's JSON policy
        (``workcycle.sim.outputs.jsonio``) writes them."""
        return {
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
            "plant": self.plant.to_dict(),
        } | ({"moves": list(self.moves)} if self.moves else {})


def assess(r: Replay, settings: ValidationSettings, keep_replay: bool = True,
           perturbed: tuple[float, float] | None = None) -> ValidationReport:
    """Run every check on a replay.

    perturbed: for a plant that differs from the analytic model by construction, its tracking
    [rad] and final-position [m] thresholds (workcycle.sim.analysis.robustness); the torque deviation
    check, which measures the model's fidelity to the nominal plant, then does not apply.
    """
    required = _check_required(r)
    saturation, saturated, worst = _check_saturation(r, settings.saturation_tolerance)
    track_tol, final_tol = perturbed or (settings.max_tracking_error, settings.max_final_error)
    tracking, max_err = _check_tracking(r, track_tol)
    final, final_err = _check_final(r, final_tol)
    if perturbed is None:
        deviation = _check_deviation(r, settings.max_torque_deviation)
    else:
        deviation = CheckResult(Check.TORQUE_DEVIATION, True, 0.0, None, None, None,
                                "not applied: a perturbed plant differs from the analytic model by construction")
    checks = {
        Check.SIMULATION: _check_simulation(r),
        Check.REQUIRED_TORQUE: required,
        Check.SATURATION: saturation,
        Check.TRACKING: tracking,
        Check.FINAL_POSITION: final,
        Check.TORQUE_DEVIATION: deviation,
        Check.CONTACT: _check_contacts(r, settings.fail_on_contact),
    }
    ordered = tuple(checks[c] for c in Check)
    moves = move_rows(r, final_tol)
    reasons = tuple(f"{c.check.label}: {c.detail}" for c in ordered if not c.passed) + tuple(
        f"{Check.FINAL_POSITION.label}: move {m['move']} ends {m['arrival_error']:.3g} m from its stop "
        f"(limit {final_tol:g} m)"
        for m in moves if not m["arrived"])

    def peak(a):
        return np.abs(a).max(axis=0)

    return ValidationReport(
        passed=not reasons, checks=ordered, reasons=reasons, max_tracking_error=readonly(max_err),
        final_position_error=final_err, peak_required_torque=readonly(peak(r.tau_required)),
        peak_commanded_torque=readonly(peak(r.tau_cmd)), peak_applied_torque=readonly(peak(r.tau_applied)),
        torque_limit=r.torque_limit, saturated_steps=saturated, max_saturation_excess=worst,
        warnings=dict(r.warnings), contacts=r.contacts, settings=settings, x=r.x, cycle_time=r.cycle_time,
        open_loop=r.open_loop, plant=r.plant, replay=r if keep_replay else None, moves=moves,
    )


def move_rows(r: Replay, final_tol: float) -> tuple[dict, ...]:
    """Each move of a cycle's replay (none for one move): its index, start and end [s], what it
    carries [kg], its largest tracking error (n,) [rad], its peak required and applied torques
    (n,) [N·m], and its end effector's distance from the plan when it arrives [m], within
    final_tol or not."""
    rows = []
    for s in getattr(r, "segments", ()):
        if s.kind != "move":
            continue
        a = int(np.searchsorted(r.time, s.start - _GRID, side="left"))
        b = min(int(np.searchsorted(r.time, s.end - _GRID, side="left")), len(r.time) - 1)
        window = slice(a, b + 1)
        err = float(_inf_if_bad(np.linalg.norm(r.ee_sim[b] - r.ee_plan[b])))
        rows.append({"move": s.index + 1, "start": s.start, "end": s.end, "payload": s.payload,
                     "max_tracking_error": np.max(_inf_if_bad(np.abs(r.q_sim[window] - r.q_plan[window])), axis=0),
                     "peak_required_torque": np.abs(r.tau_required[window]).max(axis=0),
                     "peak_applied_torque": np.abs(r.tau_applied[window]).max(axis=0),
                     "arrival_error": err, "arrived": err <= final_tol})
    return tuple(rows)


def validate(scenario: Scenario, x, open_loop: bool = False, plant: Plant | None = None,
             keep_replay: bool = True, feedforward: str = "midpoint",
             perturbed: tuple[float, float] | None = None) -> ValidationReport:
    """Replay x (see :func:`replay`) and judge it with the scenario's [validation] thresholds
    (a perturbed plant's: see :func:`assess`)."""
    r = replay(scenario, x, open_loop=open_loop, plant=plant, feedforward=feedforward)
    return assess(r, scenario.validation, keep_replay, perturbed)
