"""The paper's published result, eq. (18): the one home of x*, f and t_k as printed.

B. Posiadała and M. Tomala, *Optimization of work cycle of manipulator with revolute joints*
(restated in the project's spec, §6). Its arm, task and limits are the default scenario
(:mod:`workcycle.optimizer.scenario.loader`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["PAPER_CYCLE_TIME", "PAPER_F", "PAPER_RESULT", "PAPER_X"]

#: (6,) the published optimum x* = (v1, v2, v3 [rad/s], t1, t2, t3 [s]), 3 decimals as printed.
PAPER_X = np.array([0.477, 0.596, 0.608, 1.254, 0.0, 1.849])
PAPER_X.flags.writeable = False

#: The published cost at x* [N²·m²·s] (the paper's fixed-step integral).
PAPER_F = 4765.15

#: The published cycle time at x* [s].
PAPER_CYCLE_TIME = 7.98

#: The same, as result.json reports it.
PAPER_RESULT = {"x": PAPER_X.tolist(), "f": PAPER_F, "cycle_time": PAPER_CYCLE_TIME}
