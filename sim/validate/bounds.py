"""The bounds of an external trajectory's sampling, apart from the replay's code so that the
command line can name them without loading MuJoCo or SciPy (:mod:`workcycle.sim.validate.reference`
checks them; ``workcycle export`` writes within them)."""

from __future__ import annotations

__all__ = ["MAX_GAP", "MAX_STEPS", "MIN_STEP", "RATE_RANGE", "VELOCITY_TOLERANCE"]

#: Longest step between two samples [s]. Between samples the replay follows an interpolating
#: polynomial, which is not anything the file says; planners and drives write 100 Hz to 1 kHz
#: (a UR's controller 500 Hz, a Franka's 1 kHz), so a step over 0.1 s means missing samples.
MAX_GAP = 0.1
#: Shortest step between two samples [s]: no controller samples faster than 1 MHz, and the
#: interpolant's coefficients grow as 1/step⁵ (the quintic's), so a shorter step is two samples
#: of one instant that differ by the round-off of their times, not a motion.
MIN_STEP = 1e-6
#: Most replay steps a trajectory may take: 200 s at the default 1 ms step. The replay keeps
#: about fifteen (steps, n) arrays of floats, 170 MB for 7 joints at this bound.
MAX_STEPS = 200_000
#: How far a given q̇ may exceed its velocity limit, relative to it: the round-off of a planner
#: that runs at the limit (the limit itself is the scenario's, with no slack).
VELOCITY_TOLERANCE = 1e-9
#: The rates ``workcycle export`` writes at [Hz]: at least one sample per MAX_GAP, so that what
#: it writes validates as a trajectory, and at most 10 kHz, beyond any robot controller's cycle
#: (a UR's 500 Hz, a Franka's 1 kHz, EtherCAT drives' up to 8 kHz).
RATE_RANGE = (1.0 / MAX_GAP, 10_000.0)
