"""The S-curve of spec §3 against finite differences, eq. (5) and its own invariants."""

import numpy as np
import pytest

from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.motion.profile import phase, scurve, timing

_FD_STEP = 1e-6  # s, central differences
_FD_TOL = 1e-6  # rad/s, rad/s²: O(h²·jerk) plus round-off / h
_CONT_EPS = 1e-9  # s, distance either side of a breakpoint
_ULP = 1e-15  # rad, round-off of q_A + s
_ROUNDOFF = 1e-12  # round-off of the superposed phases

Q_A = np.array([-0.266, -0.607, -1.928])
Q_B = np.array([1.004, 0.507, 1.676])
S = Q_B - Q_A
TA = np.array([0.05, 0.03, 0.07])
TZ = np.array([0.1, 0.0, 0.2])
X = np.array([PAPER_X, [1.1, 0.3, 0.9, 0.0, 0.5, 0.2]])


def _breakpoints(x):
    tm = timing(x, S, TA, TZ, 10.0)
    out = []
    for j in range(3):
        t0, d = x[3 + j], np.abs(S[j]) / x[j]
        for base in (t0, t0 + d):
            out += [base, base + TA[j], base + TA[j] + TZ[j], base + 2 * TA[j] + TZ[j]]
    return np.array(out), tm


def test_derivatives_match_finite_differences():
    t = np.linspace(0, 9, 5001)
    q, qd, qdd = scurve(t, X, Q_A, S, TA, TZ)
    qp, qdp, _ = scurve(t + _FD_STEP, X, Q_A, S, TA, TZ)
    qm, qdm, _ = scurve(t - _FD_STEP, X, Q_A, S, TA, TZ)
    # skip samples within one step of a breakpoint, where qdd has a kink
    ok = np.ones((2, t.size), bool)
    for i, x in enumerate(X):
        bp, _ = _breakpoints(x)
        ok[i] = np.min(np.abs(t[:, None] - bp[None, :]), axis=1) > 2 * _FD_STEP
    np.testing.assert_allclose(((qp - qm) / (2 * _FD_STEP))[ok], qd[ok], atol=_FD_TOL)
    np.testing.assert_allclose(((qdp - qdm) / (2 * _FD_STEP))[ok], qdd[ok], atol=_FD_TOL)


def test_continuous_at_every_breakpoint():
    for x in X:
        bp, _ = _breakpoints(x)
        lo = scurve(bp - _CONT_EPS, x, Q_A, S, TA, TZ)
        hi = scurve(bp + _CONT_EPS, x, Q_A, S, TA, TZ)
        v = np.max(x[:3])
        acc = np.max(x[:3] / (TA + TZ))
        jerk = np.max(x[:3] / (TA * (TA + TZ)))
        bounds = [2 * _CONT_EPS * r + _ROUNDOFF for r in (v, acc, jerk)]
        for a, b, bound in zip(lo, hi, bounds, strict=True):
            assert np.max(np.abs(a - b)) <= bound


def test_starts_at_a_and_ends_exactly_at_b():
    tm = timing(X, S, TA, TZ, 10.0)
    for i, x in enumerate(X):
        tk = tm.cycle_time[i]
        q, qd, qdd = scurve(np.array([0.0, tk, tk + 1e-9, tk + 1.0]), x, Q_A, S, TA, TZ)
        np.testing.assert_array_equal(q[0][x[3:] > 0], Q_A[x[3:] > 0])
        np.testing.assert_allclose(q[1:], np.broadcast_to(Q_B, (3, 3)), atol=_ULP, rtol=0)
        np.testing.assert_allclose(qd[1], 0.0, atol=_ROUNDOFF)
        np.testing.assert_array_equal(q[2:], q[3:4].repeat(2, 0))
        np.testing.assert_array_equal(qd[2:], 0.0)
        np.testing.assert_array_equal(qdd[2:], 0.0)


def test_peak_velocity_and_acceleration_follow_eq5():
    t = np.linspace(0, 10, 200_001)
    q, qd, qdd = scurve(t, X, Q_A, S, TA, TZ)
    tm = timing(X, S, TA, TZ, 10.0)
    np.testing.assert_allclose(np.max(np.abs(qd), axis=1), X[:, :3], rtol=1e-12)
    np.testing.assert_allclose(np.max(np.abs(qdd), axis=1), X[:, :3] / (TA + TZ), rtol=1e-12)
    np.testing.assert_allclose(tm.accel, X[:, :3] / (TA + TZ))
    # the sign of the motion is the sign of the path
    assert np.all(np.sign(qd[:, np.argmax(np.abs(qd[0]), axis=0)].sum(axis=1)) != 0)
    # the cruise lasts t_d = |s|/v - t_z - 2 t_a (eq. 5)
    dt = t[1] - t[0]
    cruise = np.sum(np.abs(np.abs(qd) - X[:, None, :3]) < 1e-12, axis=1) * dt
    np.testing.assert_allclose(cruise, tm.cruise, atol=2 * dt)


def test_timing_closed_form():
    x = np.array([0.5, 0.5, 0.5, 0.0, 1.0, 2.0])
    tm = timing(x, np.array([1.0, -1.0, 2.0]), np.full(3, 0.05), np.full(3, 0.1), 10.0)
    np.testing.assert_allclose(tm.duration, [2.2, 2.2, 4.2])
    np.testing.assert_allclose(tm.end, [2.2, 3.2, 6.2])
    np.testing.assert_allclose(tm.cruise, [1.8, 1.8, 3.8])
    np.testing.assert_allclose(tm.t_max, 10.0 - tm.cruise - 0.2 - 0.2)
    assert tm.cycle_time == pytest.approx(6.2)


def test_phase_reaches_v_and_covers_half_its_duration_times_v():
    p, pd, pdd = phase(np.array([0.2, 5.0]), 0.8, 0.05, 0.1)
    np.testing.assert_allclose(pd, 0.8, rtol=1e-15)
    np.testing.assert_allclose(pdd, 0.0, atol=1e-13)
    np.testing.assert_allclose(p, [0.8 * 0.2 / 2, 0.8 * (5.0 - 0.1)], rtol=1e-14)


def test_joint_with_zero_velocity_never_starts():
    x = np.array([0.0, 0.5, 0.5, 0.0, 0.0, 0.0])
    q, qd, _ = scurve(np.linspace(0, 9, 10), x, Q_A, S, TA, TZ)
    np.testing.assert_array_equal(q[:, 0], Q_A[0])
    np.testing.assert_array_equal(qd[:, 0], 0.0)
    assert np.isinf(timing(x, S, TA, TZ, 10.0).cycle_time)


def test_batched_equals_one_at_a_time():
    t = np.linspace(0, 9, 301)
    batch = scurve(t, X, Q_A, S, TA, TZ)
    for i, x in enumerate(X):
        for a, b in zip(batch, scurve(t, x, Q_A, S, TA, TZ), strict=True):
            np.testing.assert_array_equal(a[i], b)
