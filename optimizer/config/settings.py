"""The settings sections of a scenario as frozen records: [search], [validation] and the replay
settings of [uncertainty]. Their fields, defaults and bounds are :data:`workcycle.optimizer.config.schema.FIELDS`.
"""

from __future__ import annotations

import dataclasses

__all__ = ["SearchSettings", "UncertaintySettings", "ValidationSettings"]


@dataclasses.dataclass(frozen=True)
class SearchSettings:
    """The [search] section (the fields of FIELDS["search"])."""

    algorithm: str
    particles: int
    iterations: int
    max_evaluations: int
    topology: str
    chi: float
    inertia: float
    c1: float
    c2: float
    alpha: float
    step_velocity: float
    step_time: float


@dataclasses.dataclass(frozen=True)
class ValidationSettings:
    """The [validation] section (the fields of FIELDS["validation"]), lists as tuples."""

    timestep: float
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    max_tracking_error: float
    max_final_error: float
    saturation_tolerance: float
    max_torque_deviation: float
    fail_on_contact: bool
    settle_time: float


@dataclasses.dataclass(frozen=True)
class UncertaintySettings:
    """The [uncertainty] section's replay settings (the box itself is Problem.uncertainty)."""

    plants: int
    max_tracking_error: float
    max_final_error: float
