"""The paper's quasi-trapezoidal (S-curve) point-to-point motion, eqs. (4), (5) and spec §3.

After its start time t_i a joint's acceleration rises linearly from 0 to a_i over t_a, holds for
t_z and falls back to 0 over t_a; the joint then cruises at its nominal velocity v_i for t_d and
decelerates as the mirror image:

    a_i = v_i / (t_a + t_z),    t_d,i = |s_i| / v_i − t_z − 2·t_a,
    duration_i = |s_i| / v_i + 2·t_a + t_z,    t_k(x) = max_i (t_i + duration_i).

The profile is computed by superposition: the deceleration is the acceleration phase, negated
and delayed by Δ = |s|/v. That form stays valid (and still ends exactly at B) when t_d < 0, so
infeasible particles get a well-defined motion too. A joint with v <= 0 never starts.

``phase`` is written with arithmetic and ``np.minimum``/``np.maximum`` only, so the same function
serves NumPy arrays here and scalars in the compiled objective kernel.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["Timing", "timing", "scurve", "phase", "joint_motion"]


def phase(tau, v, ta, tz):
    """Position, velocity and acceleration of the acceleration phase followed by cruise.

    Args:
      tau: time since the phase started [s] (any shape; negative means not started).
      v: nominal velocity reached at the end of the phase [rad/s], > 0.
      ta: jerk time [s], > 0.  tz: constant-acceleration time [s], >= 0.
    Returns:
      (p, pd, pdd): distance [rad], velocity [rad/s] and acceleration [rad/s²] along the path.
    """
    t1 = 2.0 * ta + tz
    jerk = v / (ta * (ta + tz))
    tc = np.minimum(np.maximum(tau, 0.0), t1)
    u0 = tc
    u1 = np.maximum(tc - ta, 0.0)
    u2 = np.maximum(tc - ta - tz, 0.0)
    p = jerk * (u0 * u0 * u0 - u1 * u1 * u1 - u2 * u2 * u2) / 6.0 + v * np.maximum(tau - t1, 0.0)
    pd = jerk * (u0 * u0 - u1 * u1 - u2 * u2) * 0.5
    pdd = jerk * (u0 - u1 - u2)
    return p, pd, pdd


def joint_motion(t, t0, v, s, ta, tz):
    """One joint's displacement from A, velocity and acceleration at times t.

    Args:
      t: times [s] (any shape broadcasting with the rest).
      t0: start time [s].  v: nominal velocity magnitude [rad/s], > 0.  s: signed path [rad].
      ta, tz: ramp constants [s].
    Returns:
      (dq, qd, qdd) [rad, rad/s, rad/s²]; dq is exactly s once the motion has ended.
    """
    delta = np.abs(s) / v
    sign = np.sign(s)
    tau = t - t0
    p0, v0, a0 = phase(tau, v, ta, tz)
    p1, v1, a1 = phase(tau - delta, v, ta, tz)
    done = tau >= delta + 2.0 * ta + tz
    dq = np.where(done, s, sign * (p0 - p1))
    qd = np.where(done, 0.0, sign * (v0 - v1))
    qdd = np.where(done, 0.0, sign * (a0 - a1))
    return dq, qd, qdd


@dataclasses.dataclass(frozen=True)
class Timing:
    """Timing of a swarm of S-curve cycles; every field has shape (n, 3) unless noted.

    Attributes:
      v: nominal velocities, clipped below at 0 [rad/s].
      t0: start times [s].
      accel: peak accelerations a_i = v_i / (t_a + t_z) [rad/s²].
      cruise: cruise times t_d,i [s] (eq. 5); inf where v_i = 0.
      duration: motion durations |s_i|/v_i + 2·t_a + t_z [s].
      end: t_i + duration_i [s].
      t_max: latest admissible start t^(k) − t_d,i − 2·t_z − 4·t_a [s] (eq. 11).
      cycle_time: (n,) t_k(x) = max_i end_i [s].
    """

    v: np.ndarray
    t0: np.ndarray
    accel: np.ndarray
    cruise: np.ndarray
    duration: np.ndarray
    end: np.ndarray
    t_max: np.ndarray
    cycle_time: np.ndarray


def timing(x, s, ta, tz, t_cap: float) -> Timing:
    """Timing quantities of eqs. (5) and (11).

    Args:
      x: (..., 6) decision vectors (v1, v2, v3 [rad/s], t1, t2, t3 [s]).
      s: (3,) signed joint paths φ(B) − φ(A) [rad].
      ta, tz: (3,) ramp constants per joint [s].
      t_cap: cycle-time cap t^(k) [s].
    """
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (6,):
        raise ValueError(f"x: expected shape (..., 6), got {x.shape}")
    s, ta, tz = (np.asarray(a, dtype=float) for a in (s, ta, tz))
    v = np.maximum(x[..., :3], 0.0)
    t0 = x[..., 3:]
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.where(s == 0.0, 0.0, np.abs(s) / v)
    still = s == 0.0
    duration = np.where(still, 0.0, delta + 2.0 * ta + tz)
    cruise = np.where(still, 0.0, delta - tz - 2.0 * ta)
    end = np.where(still, 0.0, t0 + duration)
    t_max = t_cap - cruise - 2.0 * tz - 4.0 * ta
    return Timing(
        v=v,
        t0=t0,
        accel=v / (ta + tz),
        cruise=cruise,
        duration=duration,
        end=end,
        t_max=t_max,
        cycle_time=np.max(end, axis=-1),
    )


def scurve(t, x, q_a, s, ta, tz):
    """Joint trajectories of a swarm of cycles.

    Args:
      t: (n_times,) or (n, n_times) sample times [s].
      x: (n, 6) decision vectors (v [rad/s], t0 [s]); (6,) for a single cycle.
      q_a: (3,) joint angles at A [rad].
      s: (3,) signed joint paths φ(B) − φ(A) [rad].
      ta, tz: (3,) ramp constants per joint [s].
    Returns:
      q, qd, qdd, each of shape (n, n_times, 3) (or (n_times, 3) for a single x)
      [rad, rad/s, rad/s²]. A joint with v <= 0 or s = 0 stays at A.
    """
    x = np.asarray(x, dtype=float)
    single = x.ndim == 1
    x2 = np.atleast_2d(x)
    t = np.asarray(t, dtype=float)
    tt = np.broadcast_to(t, (x2.shape[0],) + t.shape[-1:])[..., None]  # (n, T, 1)
    v = np.maximum(x2[:, None, :3], 0.0)
    t0 = x2[:, None, 3:]
    s = np.asarray(s, dtype=float)
    moving = (v > 0.0) & (s != 0.0)
    v_safe = np.where(moving, v, 1.0)
    dq, qd, qdd = joint_motion(tt, t0, v_safe, s, np.asarray(ta, float), np.asarray(tz, float))
    q = np.asarray(q_a, dtype=float) + np.where(moving, dq, 0.0)
    qd = np.where(moving, qd, 0.0)
    qdd = np.where(moving, qdd, 0.0)
    if single:
        return q[0], qd[0], qdd[0]
    return q, qd, qdd
