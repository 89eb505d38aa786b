"""Point-to-point motion models of one joint: the paper's S-curve and three alternatives.

Every model moves a joint rest-to-rest along its path s_i = φ_i(B) − φ_i(A) (eq. 4), starting
at t_i, with v_i the peak velocity (the nominal velocity of eq. 5 for the S-curve). A model is
an integer id; each is selectable per joint (``Problem.motion``):

``scurve`` (the paper, eqs. (4), (5), spec §3)
    After t_i the acceleration rises linearly from 0 to a_i over t_a, holds for t_z and falls
    back to 0 over t_a; the joint cruises at v_i for t_d and decelerates as the mirror image:
    a_i = v_i / (t_a + t_z), t_d = |s|/v − t_z − 2·t_a, duration |s|/v + 2·t_a + t_z, jerk
    a_i / t_a. q, q̇, q̈ are continuous (C²).
``trapezoid`` (the classic trapezoidal velocity, the S-curve's limit t_a → 0)
    Constant acceleration a_i = v_i / t_z for t_z, cruise for t_d = |s|/v − t_z, constant
    deceleration for t_z; duration |s|/v + t_z. q and q̇ are continuous, q̈ jumps: the jerk is
    infinite at the four switching instants (C¹). t_a is not used.
``cycloidal`` (the sinusoidal alternative the paper names from Siciliano et al. [12])
    q = s·(u − sin(2πu)/(2π)), u = (t − t_i)/T, with T = 2|s|/v so that the peak velocity
    2|s|/T is v. Peak acceleration 2π|s|/T², jerk 4π²|s|/T³ at the ends (C²; the jerk jumps at
    start and end). t_a, t_z are not used.
``quintic`` (the 5th-order rest-to-rest polynomial)
    q = s·(10u³ − 15u⁴ + 6u⁵), T = 15|s|/(8v) (peak velocity 15|s|/(8T) = v at mid-motion),
    peak acceleration (10/√3)·|s|/T², jerk 60|s|/T³ at the ends (C²). t_a, t_z are not used.

The S-curve and the trapezoid are computed by superposition: the deceleration is the
acceleration phase, negated and delayed by Δ = |s|/v. That form stays valid when t_d < 0, so
infeasible particles still get a well-defined motion that ends exactly at B. A joint with
v <= 0 never starts.

``phase``, ``trapezoid_phase``, ``duration`` and ``local_motion`` use arithmetic and
``np.minimum``/``np.maximum``/``np.sin``/``np.cos`` only, so the same functions serve NumPy arrays
here and scalars in the compiled objective kernel.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from workcycle.optimizer.base.errors import InputError

__all__ = [
    "CYCLOIDAL",
    "MODELS",
    "QUINTIC",
    "SCURVE",
    "TRAPEZOID",
    "Timing",
    "duration",
    "has_cruise",
    "joint_motion",
    "local_motion",
    "model_ids",
    "peak_acceleration",
    "peak_jerk",
    "phase",
    "scurve",
    "timing",
    "trajectory",
    "trapezoid_phase",
    "velocity_for_duration",
]

MODELS = ("scurve", "trapezoid", "cycloidal", "quintic")
SCURVE, TRAPEZOID, CYCLOIDAL, QUINTIC = range(4)
_TWO_PI = 2.0 * math.pi
_LARGEST = float(np.finfo(float).max)
#: T·v/|s| of the quintic: its peak velocity is 15|s|/(8T).
_QUINTIC_T = 15.0 / 8.0


def model_ids(motion, n: int = 3) -> np.ndarray:
    """(n,) integer ids of a model name, or of one name per joint of n."""
    names = (motion,) * n if isinstance(motion, str) else tuple(motion)
    if len(names) != n:
        raise InputError("motion", f"expected one model or {n}, got {len(names)}")
    for n in names:
        if n not in MODELS:
            raise InputError("motion", f"unknown model {n!r}; expected one of {', '.join(MODELS)}")
    return np.array([MODELS.index(n) for n in names], dtype=np.int64)


def has_cruise(model: int) -> bool:
    """Whether the model has a cruise phase whose length t_d must stay positive."""
    return model in (SCURVE, TRAPEZOID)


def phase(tau, v, ta, tz):
    """Position, velocity and acceleration of the S-curve's acceleration phase, then cruise.

    Args:
      tau: time since the phase started [s] (any shape; negative means not started).
      v: velocity reached at the end of the phase [rad/s], > 0.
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


def trapezoid_phase(tau, v, tacc):
    """The trapezoid's constant-acceleration phase of length tacc, then cruise at v.

    Args:
      tau: time since the phase started [s].  v: cruise velocity [rad/s], > 0.
      tacc: acceleration time [s], > 0.
    Returns:
      (p, pd, pdd) [rad, rad/s, rad/s²]; pdd is v/tacc on [0, tacc) and 0 elsewhere.
    """
    a = v / tacc
    tc = np.minimum(np.maximum(tau, 0.0), tacc)
    p = 0.5 * a * tc * tc + v * np.maximum(tau - tacc, 0.0)
    pd = a * tc
    inside = (tau >= 0.0) * (tau < tacc)  # 1 on [0, tacc), 0 elsewhere
    pdd = a * inside
    return p, pd, pdd


def duration(model, s_abs, v, ta, tz):
    """Motion duration of a joint [s] for |s| [rad], peak velocity v [rad/s] > 0, t_a, t_z [s]."""
    if model == SCURVE:
        return s_abs / v + 2.0 * ta + tz
    if model == TRAPEZOID:
        return s_abs / v + tz
    if model == CYCLOIDAL:
        return 2.0 * s_abs / v
    return _QUINTIC_T * s_abs / v


def velocity_for_duration(model, s_abs, big_t, ta, tz):
    """The peak velocity [rad/s] at which a joint covers |s| [rad] in a motion of duration
    big_t [s] with shape t_a, t_z [s]; inf where big_t is too short for the shape alone.

    Every model's duration is c·|s|/v + fixed, so v = c·|s| / (T − fixed).
    """
    c = duration(model, 1.0, 1.0, 0.0, 0.0)
    room = big_t - duration(model, 0.0, 1.0, ta, tz)
    return np.where(room > 0, c * s_abs / np.where(room > 0, room, 1.0), np.inf)


def local_motion(model, tau, v, s, ta, tz):
    """Displacement from A, velocity and acceleration of a moving joint before it ends.

    Args:
      model: model id.  tau: time since the joint started [s] (< its duration).
      v: peak velocity [rad/s], > 0.  s: signed path [rad], != 0.  ta, tz: shape [s].
    Returns:
      (dq, qd, qdd) [rad, rad/s, rad/s²].
    """
    sgn = np.sign(s)
    s_abs = np.abs(s)
    if model == SCURVE:
        delta = s_abs / v
        p0, v0, a0 = phase(tau, v, ta, tz)
        p1, v1, a1 = phase(tau - delta, v, ta, tz)
        return sgn * (p0 - p1), sgn * (v0 - v1), sgn * (a0 - a1)
    if model == TRAPEZOID:
        delta = s_abs / v
        p0, v0, a0 = trapezoid_phase(tau, v, tz)
        p1, v1, a1 = trapezoid_phase(tau - delta, v, tz)
        return sgn * (p0 - p1), sgn * (v0 - v1), sgn * (a0 - a1)
    big_t = duration(model, s_abs, v, ta, tz)
    u = np.minimum(np.maximum(tau / big_t, 0.0), 1.0)
    if model == CYCLOIDAL:
        w = _TWO_PI * u
        return (s * (u - np.sin(w) / _TWO_PI), s / big_t * (1.0 - np.cos(w)),
                s * _TWO_PI / (big_t * big_t) * np.sin(w))
    om = 1.0 - u
    return (s * u * u * u * (10.0 - 15.0 * u + 6.0 * u * u), s / big_t * 30.0 * u * u * om * om,
            s / (big_t * big_t) * 60.0 * u * om * (om - u))


def joint_motion(model, t, t0, v, s, ta, tz):
    """One joint's displacement from A, velocity and acceleration at times t (NumPy).

    Args:
      model: model id.  t: times [s] (broadcasting with the rest).  t0: start [s].
      v: peak velocity [rad/s], > 0.  s: signed path [rad], != 0.  ta, tz: shape [s].
    Returns:
      (dq, qd, qdd) [rad, rad/s, rad/s²]; dq is exactly s once the motion has ended.
    """
    tau = t - t0
    dq, qd, qdd = local_motion(model, tau, v, s, ta, tz)
    done = tau >= duration(model, np.abs(s), v, ta, tz)
    zero = tau <= 0.0
    return (np.where(done, s, np.where(zero, 0.0, dq)), np.where(done | zero, 0.0, qd),
            np.where(done | zero, 0.0, qdd))


def peak_acceleration(model, s_abs, v, ta, tz):
    """Largest |q̈| of the motion [rad/s²]."""
    if model == SCURVE:
        return v / (ta + tz)
    if model == TRAPEZOID:
        return v / tz
    big_t = duration(model, s_abs, v, ta, tz)
    if model == CYCLOIDAL:
        return _TWO_PI * s_abs / (big_t * big_t)
    return 10.0 / math.sqrt(3.0) * s_abs / (big_t * big_t)


def peak_jerk(model, s_abs, v, ta, tz):
    """Largest |d³q/dt³| of the motion [rad/s³] (inf for the trapezoid)."""
    if model == SCURVE:
        return v / (ta * (ta + tz))
    if model == TRAPEZOID:
        return np.full(np.broadcast(s_abs, v, tz).shape, np.inf) if np.ndim(v) else math.inf
    big_t = duration(model, s_abs, v, ta, tz)
    if model == CYCLOIDAL:
        return _TWO_PI * _TWO_PI * s_abs / big_t**3
    return 60.0 * s_abs / big_t**3


@dataclasses.dataclass(frozen=True)
class Timing:
    """Timing of a swarm of cycles; every field has shape (..., n) for n joints unless noted.

    Attributes:
      v: peak velocities, clipped below at 0 [rad/s].
      t0: start times [s].
      accel: peak accelerations [rad/s²] (a_i = v_i / (t_a + t_z) for the S-curve).
      cruise: cruise times t_d,i [s] (eq. 5); inf where v_i = 0; 0 for a model without cruise
        or a joint that does not move.
      duration: motion durations [s] (|s_i|/v_i + 2·t_a + t_z for the S-curve).
      end: t_i + duration_i [s] (0 for a joint that does not move).
      t_max: latest admissible start t^(k) − duration_i [s] (eq. 11).
      cycle_time: (...,) t_k(x) = max_i end_i [s].
    """

    v: np.ndarray
    t0: np.ndarray
    accel: np.ndarray
    cruise: np.ndarray
    duration: np.ndarray
    end: np.ndarray
    t_max: np.ndarray
    cycle_time: np.ndarray


def _layout(x: np.ndarray, n: int) -> bool:
    """Whether decision vectors x (..., d) of n joints carry a free shape (d = 4n; else 2n)."""
    if x.shape[-1:] not in ((2 * n,), (4 * n,)):
        raise InputError("x", f"expected shape (..., {2 * n}) or (..., {4 * n}) for {n} joints, got {x.shape}")
    return x.shape[-1] == 4 * n


def timing(x, s, ta, tz, t_cap: float, models=(SCURVE, SCURVE, SCURVE)) -> Timing:
    """Timing quantities of eqs. (5) and (11), for n joints.

    Args:
      x: (..., 2n) or (..., 4n) decision vectors (v1..vn [rad/s], t1..tn [s], then, when the
        shape is free, t_a1..n and t_z1..n [s], which override ta and tz).
      s: (n,) signed joint paths φ(B) − φ(A) [rad].
      ta, tz: (n,) or (..., n) shape constants per joint [s].
      t_cap: cycle-time cap t^(k) [s].
      models: (n,) model ids.
    """
    x = np.asarray(x, dtype=float)
    s = np.asarray(s, dtype=float)
    n = s.shape[0]
    if _layout(x, n):
        ta, tz = x[..., 2 * n:3 * n], x[..., 3 * n:4 * n]
    # (n,) or (..., n): the joints' columns broadcast against v's in the arithmetic below
    ta = np.asarray(ta, dtype=float)
    tz = np.asarray(tz, dtype=float)
    v = np.maximum(x[..., :n], 0.0)
    t0 = x[..., n:2 * n]
    still = s == 0.0
    dur = np.empty(x.shape[:-1] + (n,))
    cruise = np.empty_like(dur)
    acc = np.empty_like(dur)
    ids = [int(m) for m in models]
    with np.errstate(divide="ignore", invalid="ignore"):
        for m in sorted(set(ids)):  # the joints of one model at once: each element's operations are a joint's
            cols = [j for j in range(n) if ids[j] == m]
            sa = np.abs(s[cols])
            vj, taj, tzj = v[..., cols], ta[..., cols], tz[..., cols]
            dur[..., cols] = duration(m, sa, vj, taj, tzj)
            acc[..., cols] = peak_acceleration(m, sa, vj, taj, tzj)
            if m == SCURVE:
                cruise[..., cols] = sa / vj - tzj - 2.0 * taj
            elif m == TRAPEZOID:
                cruise[..., cols] = sa / vj - tzj
            else:
                cruise[..., cols] = 0.0
    dur = np.where(still, 0.0, dur)
    cruise = np.where(still, 0.0, cruise)
    # nan_to_num(acc, nan=0.0), without its overhead
    acc = np.where(still | np.isnan(acc), 0.0, np.clip(acc, -_LARGEST, _LARGEST))
    end = np.where(still, 0.0, t0 + dur)
    return Timing(v=v, t0=t0, accel=acc, cruise=cruise, duration=dur, end=end,
                  t_max=t_cap - dur, cycle_time=np.max(end, axis=-1))


def trajectory(t, x, q_a, s, ta, tz, models=(SCURVE, SCURVE, SCURVE)):
    """Joint trajectories of a swarm of cycles, for n joints.

    Args:
      t: (n_times,) or (p, n_times) sample times [s].
      x: (p, 2n) or (p, 4n) decision vectors (v [rad/s], t0 [s], and t_a, t_z [s] when the
        shape is free); (2n,) or (4n,) for a single cycle.
      q_a: (n,) joint angles at A [rad].
      s: (n,) signed joint paths φ(B) − φ(A) [rad].
      ta, tz: (n,) shape constants per joint [s] (ignored for a 4n-vector).
      models: (n,) model ids.
    Returns:
      q, qd, qdd, each of shape (p, n_times, n) (or (n_times, n) for a single x)
      [rad, rad/s, rad/s²]. A joint with v <= 0 or s = 0 stays at A.
    """
    x = np.asarray(x, dtype=float)
    single = x.ndim == 1
    x2 = np.atleast_2d(x)
    t = np.asarray(t, dtype=float)
    tt = np.broadcast_to(t, (x2.shape[0],) + t.shape[-1:])  # (n, T)
    s = np.asarray(s, dtype=float)
    n = s.shape[0]
    if _layout(x2, n):
        ta_p, tz_p = x2[:, 2 * n:3 * n], x2[:, 3 * n:4 * n]
    else:
        ta_p = np.broadcast_to(np.asarray(ta, dtype=float), (x2.shape[0], n))
        tz_p = np.broadcast_to(np.asarray(tz, dtype=float), (x2.shape[0], n))
    q_a = np.asarray(q_a, dtype=float)
    q = np.empty(tt.shape + (n,))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    for j in range(n):
        v = x2[:, j:j + 1]
        moving = (v > 0.0) & (s[j] != 0.0)
        v_safe = np.where(moving, v, 1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            dq, d1, d2 = joint_motion(int(models[j]), tt, x2[:, n + j:n + j + 1], v_safe, s[j],
                                      ta_p[:, j:j + 1], tz_p[:, j:j + 1])
        q[..., j] = q_a[j] + np.where(moving, dq, 0.0)
        qd[..., j] = np.where(moving, d1, 0.0)
        qdd[..., j] = np.where(moving, d2, 0.0)
    if single:
        return q[0], qd[0], qdd[0]
    return q, qd, qdd


def scurve(t, x, q_a, s, ta, tz):
    """The paper's S-curve for every joint: :func:`trajectory` with the S-curve model."""
    return trajectory(t, x, q_a, s, ta, tz)
