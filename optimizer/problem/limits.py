"""What every cycle problem has, whatever its motion (:class:`~workcycle.optimizer.problem.objective.Problem`,
:class:`~workcycle.optimizer.problem.spline_problem.SplineProblem`): the checks of its cycle-time
cap, sampling step, torque reserve and box of plants, and the quantities derived from them."""

from __future__ import annotations

import math

import numpy as np

from workcycle.optimizer.arm import backend
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.base.errors import InputError

__all__ = ["CycleLimits"]


class CycleLimits:
    """A mixin of a frozen problem dataclass with the fields arm, q_start, q_end, torque_limit,
    cycle_cap, dt, torque_reserve and uncertainty and a property dim; its ``__post_init__`` calls
    :meth:`checked_box` and stores the box's rows as ``_box_rows``."""

    def checked_box(self, n: int) -> Uncertainty:
        """Check cycle_cap, dt and torque_reserve and return the box of plants (the empty one of
        n joints when uncertainty is None).

        Raises:
          InputError: naming the field.
        """
        if not (math.isfinite(self.cycle_cap) and self.cycle_cap > 0):
            raise InputError("cycle_cap", "must be a positive number of seconds")
        if not (math.isfinite(self.dt) and 0 < self.dt <= self.cycle_cap):
            raise InputError("dt", "must be positive and not longer than the cycle-time cap")
        if not (math.isfinite(self.torque_reserve) and 0 <= self.torque_reserve < 1):
            raise InputError("torque_reserve", "must be a fraction in [0, 1)")
        box = self.uncertainty if self.uncertainty is not None else Uncertainty.none(n)
        if not isinstance(box, Uncertainty):
            raise InputError("uncertainty", f"expected an Uncertainty, got {type(box).__name__}")
        return box

    def checked_swarm(self, x) -> np.ndarray:
        """Decision vectors x, (p, d) or (d,), as a (p, d) float array (d: the problem's dim).

        Raises:
          InputError: "x", of another shape or not finite.
        """
        x = np.asarray(x, dtype=float)
        d = self.dim
        if x.ndim == 1:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != d:
            raise InputError("x", f"expected shape (n, {d}) or ({d},), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise InputError("x", "values must be finite")
        return x

    @property
    def n(self) -> int:
        """The number of joints."""
        return self.arm.n

    @property
    def box_rows(self):
        """The box's rows for the arm's back end (workcycle.optimizer.arm.backend.box_rows),
        computed once per problem."""
        return self._box_rows

    @property
    def path(self) -> np.ndarray:
        """(n,) signed joint paths s_i = φ_i(B) − φ_i(A) [rad], eq. (4)."""
        return self.q_end - self.q_start

    @property
    def effective_torque_limit(self) -> np.ndarray:
        """(n,) the limits the search must respect, (1 − reserve)·M_max [N·m]."""
        return self.torque_limit * (1.0 - self.torque_reserve)

    @property
    def horizon(self) -> float:
        """Latest time integrated [s]: twice the cycle-time cap."""
        return 2.0 * self.cycle_cap

    def torques(self, x, t) -> np.ndarray:
        """(n_times, n) the analytic inverse dynamics along the plan of one x at times t [N·m]."""
        return backend.inverse_dynamics(*self.trajectory(x, t), self.arm)

    def payload_at(self, x, t) -> np.ndarray:
        """(n_times,) what the arm carries at times t [kg]: its payload, all along one move."""
        return np.full(np.shape(t), float(self.arm.payload))

    def move_rows(self, x) -> list[dict]:
        """A cycle's report of each of its moves (see CycleProblem.move_rows); none for one move."""
        return []

    def segments(self, x) -> tuple:
        """A cycle's dwells and moves (see CycleProblem.segments); none for one move."""
        return ()
