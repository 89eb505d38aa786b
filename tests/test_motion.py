"""Every motion model against finite differences, its stated peaks and its continuity; the
compiled kernel against the NumPy path for each; the free shape against the fixed one."""

import dataclasses
import math

import numpy as np
import pytest

from workcycle.optimizer.arm.dynamics import inverse_dynamics
from workcycle.optimizer.motion.profile import (
    CYCLOIDAL,
    MODELS,
    QUINTIC,
    SCURVE,
    TRAPEZOID,
    duration,
    peak_acceleration,
    peak_jerk,
    trajectory,
)
from workcycle.optimizer.problem.objective import CONSTRAINTS_FREE
from workcycle.optimizer.scenario.loader import load

_FD_STEP = 1e-6  # s, central differences
_FD_TOL = 1e-6  # rad/s, rad/s²: O(h²·jerk) plus round-off / h
_PEAK_REL = 1e-6  # peaks found on a 10 µs grid
_EPS = 1e-9  # s, either side of a switching instant
_ROUNDOFF = 1e-12
_KERNEL_REL = 1e-11  # compiled vs NumPy: same formulas, different operation order

Q_A = np.array([-0.266, -0.607, -1.928])
S = np.array([1.27, -1.114, 3.604])
TA = np.array([0.05, 0.03, 0.07])
TZ = np.array([0.1, 0.2, 0.15])
X = np.array([0.6, 0.5, 0.9, 0.3, 0.0, 0.7])


def _switches(model, x):
    """Every instant where a joint's motion changes regime."""
    out = []
    for j in range(3):
        t0, v, d = x[3 + j], x[j], abs(S[j]) / x[j]
        if model == SCURVE:
            for base in (t0, t0 + d):
                out += [base, base + TA[j], base + TA[j] + TZ[j], base + 2 * TA[j] + TZ[j]]
        elif model == TRAPEZOID:
            out += [t0, t0 + TZ[j], t0 + d, t0 + d + TZ[j]]
        else:
            out += [t0, t0 + duration(model, abs(S[j]), v, 0, 0)]
    return np.array(out)


@pytest.mark.parametrize("model", range(4), ids=MODELS)
def test_derivatives_match_finite_differences(model):
    models = (model,) * 3
    t = np.linspace(0, 9, 4001)
    q, qd, qdd = trajectory(t, X, Q_A, S, TA, TZ, models)
    qp, qdp, _ = trajectory(t + _FD_STEP, X, Q_A, S, TA, TZ, models)
    qm, qdm, _ = trajectory(t - _FD_STEP, X, Q_A, S, TA, TZ, models)
    ok = np.min(np.abs(t[:, None] - _switches(model, X)[None, :]), axis=1) > 2 * _FD_STEP
    np.testing.assert_allclose(((qp - qm) / (2 * _FD_STEP))[ok], qd[ok], atol=_FD_TOL)
    np.testing.assert_allclose(((qdp - qdm) / (2 * _FD_STEP))[ok], qdd[ok], atol=_FD_TOL)


@pytest.mark.parametrize("model", range(4), ids=MODELS)
def test_ends_exactly_at_b(model):
    end = max(X[3 + j] + duration(model, abs(S[j]), X[j], TA[j], TZ[j]) for j in range(3))
    q, qd, qdd = trajectory(np.array([end + 1e-9, end + 2.0]), X, Q_A, S, TA, TZ, (model,) * 3)
    np.testing.assert_allclose(q, np.broadcast_to(Q_A + S, (2, 3)), atol=1e-15, rtol=0)
    np.testing.assert_array_equal(qd, 0.0)
    np.testing.assert_array_equal(qdd, 0.0)


@pytest.mark.parametrize("model", range(4), ids=MODELS)
def test_reaches_its_stated_peak_velocity_and_acceleration(model):
    t = np.linspace(0, 12, 1_200_001)
    _, qd, qdd = trajectory(t, X, Q_A, S, TA, TZ, (model,) * 3)
    np.testing.assert_allclose(np.max(np.abs(qd), axis=0), X[:3], rtol=_PEAK_REL)
    acc = [peak_acceleration(model, abs(S[j]), X[j], TA[j], TZ[j]) for j in range(3)]
    np.testing.assert_allclose(np.max(np.abs(qdd), axis=0), acc, rtol=_PEAK_REL)


@pytest.mark.parametrize("model", range(4), ids=MODELS)
def test_continuity_to_the_order_it_claims(model):
    """q, q̇ are continuous for every model; q̈ too except for the trapezoid, whose q̈ jumps by
    its acceleration (its jerk is infinite there)."""
    bp = _switches(model, X)
    lo = trajectory(bp - _EPS, X, Q_A, S, TA, TZ, (model,) * 3)
    hi = trajectory(bp + _EPS, X, Q_A, S, TA, TZ, (model,) * 3)
    acc = max(peak_acceleration(model, abs(S[j]), X[j], TA[j], TZ[j]) for j in range(3))
    jerk = max(peak_jerk(model, abs(S[j]), X[j], TA[j], TZ[j]) for j in range(3))
    assert np.max(np.abs(lo[0] - hi[0])) <= 2 * _EPS * np.max(X[:3]) + _ROUNDOFF
    assert np.max(np.abs(lo[1] - hi[1])) <= 2 * _EPS * acc + _ROUNDOFF
    jump = np.max(np.abs(lo[2] - hi[2]))
    if model == TRAPEZOID:
        assert math.isinf(jerk)
        assert jump == pytest.approx(acc, rel=1e-6)
    else:
        assert jump <= 2 * _EPS * jerk + 1e-9


def test_quintic_and_cycloidal_closed_forms():
    s, v = 2.0, 0.8
    assert duration(CYCLOIDAL, s, v, 0, 0) == pytest.approx(2 * s / v)
    assert duration(QUINTIC, s, v, 0, 0) == pytest.approx(15 * s / (8 * v))
    t_q = duration(QUINTIC, s, v, 0, 0)
    q, qd, _ = trajectory(np.array([t_q / 2]), np.array([v, v, v, 0, 0, 0]), np.zeros(3),
                          np.full(3, s), TA, TZ, (QUINTIC,) * 3)
    np.testing.assert_allclose(q[0], s / 2, rtol=1e-15)  # symmetric about mid-motion
    np.testing.assert_allclose(qd[0], v, rtol=1e-15)


def _reference(problem, x):
    """Simpson's rule on the kernel's grid, from the NumPy profile and dynamics."""
    tk = min(problem.evaluate(x).cycle_time[0], problem.horizon)
    n = 2 * max(1, math.ceil(tk / (2 * problem.dt)))
    t = np.linspace(0.0, tk, n + 1)
    tau = inverse_dynamics(*problem.trajectory(x, t), problem.arm)
    w = np.ones(n + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return (w[:, None] * tau**2).sum(axis=0) * (tk / n) / 3.0, np.max(np.abs(tau), axis=0)


@pytest.mark.parametrize("motion", [("trapezoid",) * 3, ("cycloidal",) * 3, ("quintic",) * 3,
                                    ("quintic", "scurve", "trapezoid")])
def test_kernel_equals_numpy_for_every_model(motion):
    pr = dataclasses.replace(load().problem, motion=motion)
    rng = np.random.default_rng(0)
    xs = np.column_stack([rng.uniform(0.3, 1.15, (5, 3)), rng.uniform(0, 2, (5, 3))])
    ev = pr.evaluate(xs)
    for i, x in enumerate(xs):
        p, peak = _reference(pr, x)
        np.testing.assert_allclose(ev.P[i], p, rtol=_KERNEL_REL)
        np.testing.assert_allclose(ev.sampled_peak[i], peak, rtol=_KERNEL_REL)


def test_free_shape_at_the_fixed_shape_is_the_fixed_problem():
    fixed = load().problem
    free = dataclasses.replace(fixed, shape_free=True)
    rng = np.random.default_rng(1)
    xs = np.column_stack([rng.uniform(0.3, 1.15, (6, 3)), rng.uniform(0, 2, (6, 3))])
    x12 = np.column_stack([xs, np.tile(fixed.t_accel, (6, 1)), np.tile(fixed.t_const, (6, 1))])
    a, b = fixed.evaluate(xs, refine="all"), free.evaluate(x12, refine="all")
    for name in ("f", "P", "cycle_time", "peak_torque", "sampled_peak"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(a.sigma, b.sigma[:, :18])
    assert b.sigma.shape == (6, 33) and b.names == CONSTRAINTS_FREE
    np.testing.assert_array_equal(free.trajectory(x12[0], np.linspace(0, 5, 50))[0],
                                  fixed.trajectory(xs[0], np.linspace(0, 5, 50))[0])


def test_free_shape_constraints_name_what_is_violated():
    free = dataclasses.replace(load().problem, shape_free=True, max_jerk=np.full(3, 100.0))
    x = np.array([0.5, 0.5, 0.6, 0.0, 0.0, 0.0, 0.01, 0.6, 0.05, 0.1, 1.5, 0.0])
    viol = free.evaluate(x).violations(0)
    assert viol["t_a1 >= t_a,min"] == pytest.approx(0.02 - 0.01)
    assert viol["t_a2 <= t_a,max"] == pytest.approx(0.6 - 0.5)
    assert viol["t_z2 <= t_z,max"] == pytest.approx(1.5 - 1.0)
    # jerk of joint 3: v / (t_a (t_a + t_z)) = 0.6 / (0.05 · 0.05) = 240 > 100
    assert viol["jerk3 <= j_max"] == pytest.approx(240.0 - 100.0)
    assert "jerk2 <= j_max" not in viol


def test_motion_models_from_a_scenario():
    from workcycle.optimizer.scenario.loader import ScenarioError, loads

    sc = loads('[motion]\nmodel = ["quintic", "scurve", "cycloidal"]\n')
    assert sc.problem.motion == ("quintic", "scurve", "cycloidal")
    np.testing.assert_array_equal(sc.problem.models, [QUINTIC, SCURVE, CYCLOIDAL])
    with pytest.raises(ScenarioError) as e:
        loads('[motion]\nmodel = "bang-bang"\n')
    assert str(e.value) == ("motion.model: must be one of scurve, trapezoid, cycloidal, quintic, spline, "
                            "got 'bang-bang'")
    with pytest.raises(ScenarioError) as e:
        loads('[motion]\nmodel = "trapezoid"\nt_const = 0\n')
    assert str(e.value) == "motion.t_const: joint 1 is a trapezoid, whose acceleration time must be > 0"
    free = loads('[motion]\nshape = "free"\nmax_jerk = 500.0\n')
    assert free.problem.dim == 12 and free.problem.shape_free
    np.testing.assert_array_equal(free.problem.max_jerk, 500.0)
    assert loads('[motion]\nshape = "free"\n').problem.max_jerk[0] == np.inf
