"""A scenario's spline: its problem from the checked tables, and the fields only it has.

``motion.knots`` and ``motion.margin`` are the spline's alone; the resolved table of any other
model leaves them out, so that its scenario file and fingerprint stay what they were before the
fields existed.
"""

from __future__ import annotations

import numpy as np

from workcycle.optimizer.arm.backend import Arm
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.base.errors import InputError, ScenarioError
from workcycle.optimizer.problem.spline_problem import SplineProblem

__all__ = ["SPLINE_ONLY", "is_spline", "spline_fields", "spline_problem"]

#: The motion fields of the spline alone.
SPLINE_ONLY = ("knots", "margin")


def is_spline(models) -> bool:
    """Whether a scenario's checked motion.model names the spline."""
    return "spline" in ([models] if isinstance(models, str) else list(models))


def spline_problem(t: dict, arm: Arm, q_a: np.ndarray, q_b: np.ndarray, box: Uncertainty) -> SplineProblem:
    """The spline's problem from the checked, fitted tables ``t``; its own checks name the field."""
    lim, mot, obj = t["limits"], t["motion"], t["objective"]
    if any(m != "spline" for m in mot["model"]):
        raise ScenarioError("motion.model", "a spline moves every joint: give 'spline' for all of them or for none")
    if mot["shape"] != "fixed":
        raise ScenarioError("motion.shape", "a spline has no S-curve shape to free; leave it 'fixed'")
    try:
        problem = SplineProblem(
            arm=arm, q_start=q_a, q_end=q_b, v_max=lim["velocity"], torque_limit=lim["torque"],
            cycle_cap=lim["cycle_time"], weights=obj["weights"], dt=obj["dt"],
            torque_reserve=lim["torque_reserve"], knots=mot["knots"], margin=mot["margin"],
            max_jerk=mot["max_jerk"], uncertainty=box)
    except InputError as e:
        raise ScenarioError(f"motion.{e.field}" if e.field in mot else "motion", e.reason) from None
    t_min = problem.t_min()
    if t_min > problem.cycle_cap:
        raise ScenarioError("limits.cycle_time", f"a spline needs at least {t_min:.4g} s at the velocity "
                            f"limits, more than the cap of {problem.cycle_cap:g} s")
    return problem


def spline_fields(resolved: dict) -> dict:
    """The resolved table, without the spline's own fields unless its model is the spline."""
    if not is_spline(resolved["motion"]["model"]):
        for key in SPLINE_ONLY:
            resolved["motion"].pop(key, None)
    return resolved
