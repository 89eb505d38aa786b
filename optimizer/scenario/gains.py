"""PD gains that fit any arm: the default of ``validation.kp`` and ``kd`` for an arm whose joint
count is not the paper's (``Field.any_arm``, :data:`workcycle.optimizer.config.schema.DERIVED`).

The rule, per joint j:

* I_j = 1 / max (M⁻¹)_jj over the configurations of the task: the smallest inertia joint j
  meets with the other joints free (M: the arm's mass matrix, payload included). Gains from M's
  diagonal instead would be far too stiff where the chain's coupling makes a joint lighter.
* kp_j = I_j·ω², kd_j = 2·√(kp_j·I_j) (= 2·I_j·ω): critically damped at the natural frequency ω
  where the joint is lightest, and slower, still without overshoot, wherever it is heavier.
* ω = min(:data:`OMEGA`, :data:`STEP_MARGIN` / (h·√n)) with h = ``validation.timestep``: the
  controller holds its torque over each step, and a critically damped loop held over steps of h
  is stable for ω·h < 1; the coupled loop's frequencies are at most √n·ω (the largest eigenvalue
  of M⁻¹·Kp is at most its trace, n·ω²), and STEP_MARGIN keeps them a factor 5 inside.

The configurations are the task's: :data:`SEGMENT_SAMPLES` evenly spaced on the joint-space
segment from A to B, and, for up to :data:`MAX_CORNER_JOINTS` joints, every corner of the box
A–B spans (each joint moves on its own schedule, so the cycle may visit any of them).
"""

from __future__ import annotations

import itertools

import numpy as np

from workcycle.optimizer.arm import backend as arms

__all__ = ["MAX_CORNER_JOINTS", "OMEGA", "SEGMENT_SAMPLES", "STEP_MARGIN", "derive_gains", "smallest_inertia",
           "task_configurations"]

#: Natural frequency of each joint's loop where it is lightest [rad/s]: a 1 kHz drive tracks an
#: industrial arm's cycle (torques that change over tens of ms) well within 1e-3 rad with it
#: (the UR5e of assets/ur5e.toml, whose gains follow this rule).
OMEGA = 40.0
#: Largest √n·ω·h allowed: a factor 5 inside the held loop's stability bound ω·h < 1.
STEP_MARGIN = 0.2
#: Configurations on the segment from A to B, both included.
SEGMENT_SAMPLES = 33
#: Most joints whose 2^n corners of the A–B box are added (2^12 = 4096 mass matrices).
MAX_CORNER_JOINTS = 12


def task_configurations(q_start, q_end) -> np.ndarray:
    """(k, n) joint angles [rad] the task visits or may visit: the segment from A to B and the
    corners of the box they span (see the module docstring)."""
    a, b = np.asarray(q_start, dtype=float), np.asarray(q_end, dtype=float)
    s = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)[:, None]
    out = [a + s * (b - a)]
    if a.size <= MAX_CORNER_JOINTS:
        pick = np.array(list(itertools.product((0.0, 1.0), repeat=a.size)))
        out.append(a + pick * (b - a))
    return np.concatenate(out)


def smallest_inertia(arm, q) -> np.ndarray:
    """(n,) the smallest effective inertia of each joint over configurations q (k, n) [rad]:
    1 / max_k (M(q_k)⁻¹)_jj [kg·m²]."""
    m = arms.mass_matrix(np.asarray(q, dtype=float), arm)
    inv_diag = np.diagonal(np.linalg.inv(m), axis1=-2, axis2=-1)
    return 1.0 / inv_diag.max(axis=0)


def derive_gains(arm, q_start, q_end, timestep: float, kp=None, kd=None, *,
                 more=()) -> tuple[list[float], list[float]]:
    """The PD gains of the module docstring's rule for a task from q_start to q_end (n,) [rad].

    Args:
      arm: the arm (payload included).
      timestep: the controller's (and simulation's) step h [s].
      kp, kd: (n,) gains already given [N·m/rad, N·m·s/rad], kept; None: derived (kd from the kp
        used, critically damped).
      more: a cycle's further moves, (q_start, q_end) pairs, whose configurations count too.
    Returns:
      kp (n,) [N·m/rad] and kd (n,) [N·m·s/rad], as lists of floats.
    """
    inertia = smallest_inertia(arm, np.concatenate([task_configurations(a, b) for a, b in ((q_start, q_end), *more)]))
    n = inertia.size
    omega = min(OMEGA, STEP_MARGIN / (timestep * np.sqrt(n)))
    kp_out = inertia * omega**2 if kp is None else np.asarray(kp, dtype=float)
    kd_out = 2.0 * np.sqrt(kp_out * inertia) if kd is None else np.asarray(kd, dtype=float)
    return [float(v) for v in kp_out], [float(v) for v in kd_out]
