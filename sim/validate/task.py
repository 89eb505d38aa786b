"""A feasible task, or a clear error before the search: :func:`check_task`.

The analytic model knows neither joint ranges nor contacts, so a task that breaks either would be
searched for in vain and then fail its replay on tracking or torque, for a reason none of the
checks names. Before any search, on the scenario's own plant (the MuJoCo model the replay
steps, payload included):

* each joint of A and B lies inside its range (a joint with ``limited`` set), up to
  :data:`RANGE_TOLERANCE`; the error names the point's field, the joint and its range;
* nothing touches at A, at B, or at :data:`SEGMENT_SAMPLES` evenly spaced configurations of the
  joint-space segment between them (every joint moving at once); the error names the two bodies
  ("world" is the floor), where it found them touching and how deep.

A point solved from ``near`` lies inside the ranges already (the solve keeps it there,
:mod:`workcycle.sim.plant.ik`), so the range check is about points given as joints.
"""

from __future__ import annotations

import mujoco
import numpy as np

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import fmt_numbers
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.sim.plant.model import Plant

__all__ = ["RANGE_TOLERANCE", "SEGMENT_SAMPLES", "check_task", "contacts_at", "joint_ranges"]

#: How far a point's joint may lie beyond its range [rad]: round-off of a range given in degrees
#: and converted, or of angles typed with many digits (1e-9 rad is far below any useful margin).
RANGE_TOLERANCE = 1e-9

#: Configurations of the joint-space segment from A to B checked for contacts, besides A and B:
#: the cycle's joints move one after another, so this is a first look, not a proof (the replay
#: checks every step).
SEGMENT_SAMPLES = 8


def contacts_at(model: mujoco.MjModel, q) -> list[tuple[str, str, float]]:
    """The pairs of bodies in contact at joint angles q (n,) [rad]: (body, body, depth [m]), the
    deepest of each pair, deepest first."""
    d = mujoco.MjData(model)
    d.qpos[:] = q
    mujoco.mj_forward(model, d)
    pairs: dict[tuple[int, int], float] = {}
    for c in d.contact[: d.ncon]:
        key = tuple(sorted((int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2]))))
        pairs[key] = max(pairs.get(key, -np.inf), float(-c.dist))
    named = [(model.body(a).name or f"body #{a}", model.body(b).name or f"body #{b}", depth)
             for (a, b), depth in pairs.items()]
    return sorted(named, key=lambda p: -p[2])


def joint_ranges(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(nq,) the lower and upper ends of each joint coordinate's range [rad], -inf and +inf for a
    joint without ``limited`` (the plant's joints are hinges, one coordinate each)."""
    lo, hi = np.full(model.nq, -np.inf), np.full(model.nq, np.inf)
    for j in range(model.njnt):
        if model.jnt_limited[j]:
            lo[model.jnt_qposadr[j]], hi[model.jnt_qposadr[j]] = (float(v) for v in model.jnt_range[j])
    return lo, hi


def _check_ranges(model: mujoco.MjModel, field: str, q: np.ndarray) -> None:
    los, his = joint_ranges(model)
    for j in range(model.njnt):
        a = int(model.jnt_qposadr[j])
        lo, hi, value = float(los[a]), float(his[a]), float(q[a])
        if not lo - RANGE_TOLERANCE <= value <= hi + RANGE_TOLERANCE:
            name = model.joint(j).name or f"#{j}"
            raise InputError(f"{field}.joints", f"joint {j + 1} ({name!r}) is at {value:g} rad, outside its range "
                             f"[{lo:g}, {hi:g}] rad")


def check_task(scenario: Scenario, plant: Plant | None = None) -> None:
    """Raise unless A and B lie inside the joint ranges and nothing touches at A, B or the
    samples of the segment between them (see the module docstring).

    Args:
      scenario: the task and its arm.
      plant: the plant to check on; None is the scenario's own (its MJCF, payload included).
    Raises:
      InputError: field "task.start.joints" or "task.end.joints" for a joint outside its range;
        "task.start", "task.end" or "task" (between them) for two bodies that touch, e.g.
        "task.start: bodies 'base' and 'shoulder' touch at A (depth 0.004 m), q = (...) rad".
    """
    pr = scenario.problem
    if plant is None:
        plant = Plant.of(scenario)
    model = plant.build(pr.torque_limit, scenario.validation.timestep)
    a, b = np.asarray(pr.q_start, dtype=float), np.asarray(pr.q_end, dtype=float)
    _check_ranges(model, "task.start", a)
    _check_ranges(model, "task.end", b)
    for s in np.linspace(0.0, 1.0, SEGMENT_SAMPLES + 2):
        q = a + s * (b - a) if s < 1.0 else b
        found = contacts_at(model, q)
        if not found:
            continue
        body1, body2, depth = found[0]
        field, where = ("task.start", "at A") if s == 0.0 else ("task.end", "at B") if s == 1.0 else (
            "task", f"at {100 * s:.0f} % of the joint-space segment from A to B")
        more = f"; {len(found) - 1} other pair(s) touch too" if len(found) > 1 else ""
        raise InputError(field, f"bodies {body1!r} and {body2!r} touch {where} (depth {depth:.3g} m), q = "
                         f"{fmt_numbers(q)} rad{more}: move the point, or check the model's collision geoms")
