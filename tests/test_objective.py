"""The batched objective against the paper, a NumPy reference and fine sampling."""

import dataclasses
import itertools
import math

import numpy as np
import pytest

from workcycle.optimizer.arm.dynamics import inverse_dynamics
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.paper import PAPER_CYCLE_TIME, PAPER_F, PAPER_X
from workcycle.optimizer.problem.objective import CONSTRAINTS, REFINE_MARGIN, TORQUE_ROUNDOFF
from workcycle.optimizer.scenario.loader import load
from workcycle.optimizer.search.paper_swarm import paper_h
from workcycle.optimizer.search.paper_swarm import paper_penalty as penalty

# Half the last printed digit of: x* (3 decimals) [rad/s, s], the paper's f (2 decimals)
# [N²·m²·s] and t_k (2 decimals) [s], the spec's measured t_k (3 decimals) [s] and peaks
# (2 decimals) [N·m].
_X_PRINTED, _F_PRINTED, _TK_PRINTED, _SPEC_TK_PRINTED, _PEAK_PRINTED = 5e-4, 5e-3, 5e-3, 5e-4, 5e-3
_PHASES = 50  # grid phases tried for the sampled peaks (every 0.1 ms of the 5 ms step)
# A peak sampled every _FINE_DT misses the continuous one by at most max|dM/dt|·_FINE_DT: the
# torque has corners where the jerk jumps, |dM/dt| < 400 N·m/s at x* (joint 2's, 317 N·m/s).
_FINE_MISS = 400 * 2e-5  # N·m
_KERNEL_REL = 1e-11  # compiled vs NumPy: same formulas, different operation order
_FINE_DT = 2e-5  # s, reference sampling for continuous peaks
_FINE_GAP = 1e-5  # N·m: |M̈|·(fine dt)²/8 with |M̈| < 1e5 N·m/s²
_ROUNDOFF = 1e-9  # N·m
_SIMPSON_KINKS = 0.01  # N²·m²·s: O(h²) error at the jerk kinks of the profile
_EXACT_F_PIN = 4767.1  # N²·m²·s, regression pin (test_simpson_integral_is_the_exact_integral)

X_PAPER = PAPER_X


@pytest.fixture(scope="module")
def problem():
    return load().problem


def _breakpoints(problem, x):
    """Every instant where a joint's jerk jumps: the torque may have a corner there."""
    ta, tz, out = problem.t_accel, problem.t_const, []
    for j in range(3):
        for base in (x[3 + j], x[3 + j] + abs(problem.path[j]) / x[j]):
            out += [base, base + ta[j], base + ta[j] + tz[j], base + 2 * ta[j] + tz[j]]
    return np.array(out)


def _reference(problem, x, dt):
    """Simpson's rule on the kernel's grid, from the NumPy profile and dynamics."""
    tk = problem.evaluate(x).cycle_time[0]
    big_t = min(tk, problem.horizon)
    n = 2 * max(1, math.ceil(big_t / (2 * dt)))
    t = np.linspace(0.0, big_t, n + 1)
    q, qd, qdd = problem.trajectory(x, t)
    tau = inverse_dynamics(q, qd, qdd, problem.arm)
    w = np.ones(n + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    p = (w[:, None] * tau**2).sum(axis=0) * (big_t / n) / 3.0
    return p, np.max(np.abs(tau), axis=0), t, tau


def _rounding_box(x, half):
    """(64, 6) the vertices of the box of x's that print as x (each component ± half)."""
    return np.array([x + half * np.array(s) for s in itertools.product((-1.0, 1.0), repeat=len(x))])


def test_paper_optimum_reproduces_eq18(problem):
    """f and t_k against the paper's eq. (18), within an error budget computed here.

    The paper prints x* to 3 decimals: any x within ±0.0005 of it is its optimum as well, and
    over that box f and t_k move by up to their spread at its vertices (f and t_k are smooth in
    x there). The paper integrates with a fixed step (spec §4) by a rule it does not state: the
    budget adds the spread between the left-rectangle rule and Simpson's on the dt grid (NumPy
    reference, not the kernel). Printed values add half their last digit.
    """
    ev = problem.evaluate(X_PAPER, refine="all")
    box = problem.evaluate(_rounding_box(X_PAPER, _X_PRINTED), refine="all")
    p_simpson, _, t, tau = _reference(problem, X_PAPER, problem.dt)
    p_left = (tau[:-1] ** 2).sum(axis=0) * (t[1] - t[0])
    f_budget = (np.max(np.abs(box.f - ev.f[0])) + abs((p_simpson - p_left) @ problem.weights)
                + _F_PRINTED)
    assert abs(ev.f[0] - PAPER_F) <= f_budget
    tk_budget = np.max(np.abs(box.cycle_time - ev.cycle_time[0])) + _TK_PRINTED
    assert abs(ev.cycle_time[0] - PAPER_CYCLE_TIME) <= tk_budget
    assert ev.cycle_time[0] == pytest.approx(7.977, abs=_SPEC_TK_PRINTED)  # spec §7's measured 7.977 s
    assert not ev.feasible[0]
    assert set(ev.violations(0)) == {"|M2| <= M_max", "|M3| <= M_max"}
    assert 0 < ev.violations(0)["|M2| <= M_max"] < 0.02
    assert 0 < ev.violations(0)["|M3| <= M_max"] < 0.05


def test_sampled_peaks_at_the_paper_optimum_are_the_specs(problem):
    """Spec §7: "the sampled peak |M| is about (5.46, 50.01, 30.02) N·m", sampled on the 5 ms
    grid of a phase it does not give. The budget: between the smallest and the largest peak
    sampled over grid phases (NumPy reference), ± half the printed last digit. The kernel's
    refined peak is the continuous maximum (a fine sampling's, within what that misses)."""
    ev = problem.evaluate(X_PAPER, refine="all")
    tk = ev.cycle_time[0]
    peaks = []
    for phase in np.linspace(0.0, problem.dt, _PHASES, endpoint=False):
        t = np.arange(phase, tk, problem.dt)
        peaks.append(np.max(np.abs(inverse_dynamics(*problem.trajectory(X_PAPER, t), problem.arm)), axis=0))
    lo, hi = np.min(peaks, axis=0), np.max(peaks, axis=0)
    spec = np.array([5.46, 50.01, 30.02])
    assert np.all((lo - _PEAK_PRINTED <= spec) & (spec <= hi + _PEAK_PRINTED)), (lo, hi)
    t = np.arange(0.0, tk, _FINE_DT)
    fine = np.max(np.abs(inverse_dynamics(*problem.trajectory(X_PAPER, t), problem.arm)), axis=0)
    assert np.all((fine - _ROUNDOFF <= ev.peak_torque[0]) & (ev.peak_torque[0] <= fine + _FINE_MISS))


def test_simpson_integral_is_the_exact_integral(problem):
    """At the paper's dt the rule agrees with a 100x finer one, the exact integral."""
    p_dt, *_ = _reference(problem, X_PAPER, problem.dt)
    p_fine, *_ = _reference(problem, X_PAPER, problem.dt / 100)
    # joint 1's small torque has kinks where Simpson's rule is only second order
    np.testing.assert_allclose(p_dt, p_fine, atol=_SIMPSON_KINKS)
    assert p_dt @ problem.weights == pytest.approx(p_fine @ problem.weights, rel=1e-6)
    # a regression pin, not an independent reference: this model's exact integral as spec §7
    # records it ("measured independently with this model"), to its one printed decimal
    assert p_fine @ problem.weights == pytest.approx(_EXACT_F_PIN, abs=0.05)


def test_kernel_equals_numpy_reference(problem):
    rng = np.random.default_rng(0)
    xs = np.column_stack([rng.uniform(0.3, 1.15, (8, 3)), rng.uniform(0, 3, (8, 3))])
    ev = problem.evaluate(xs, refine="all")
    for i, x in enumerate(xs):
        p, peak, _, _ = _reference(problem, x, problem.dt)
        np.testing.assert_allclose(ev.P[i], p, rtol=_KERNEL_REL)
        np.testing.assert_allclose(ev.sampled_peak[i], peak, rtol=_KERNEL_REL)


def test_batched_equals_one_at_a_time(problem):
    rng = np.random.default_rng(1)
    xs = np.column_stack([rng.uniform(0.2, 1.2, (20, 3)), rng.uniform(-0.5, 6, (20, 3))])
    xs[3, 0] = -0.1  # a joint that never starts
    batch = problem.evaluate(xs)
    for i, x in enumerate(xs):
        one = problem.evaluate(x)
        for name in ("f", "P", "sigma", "cycle_time", "peak_torque", "peak_time", "sampled_peak"):
            np.testing.assert_array_equal(getattr(batch, name)[i], getattr(one, name)[0], err_msg=name)


def _near_boundary(problem, n, seed):
    """Random cycles that keep every other constraint and whose sampled peak torque lies
    within -0.5 %..+0.2 % of a limit."""
    rng = np.random.default_rng(seed)
    lo, hi = problem.bounds()
    xs = rng.uniform(lo, hi * np.array([1, 1, 1, 0.3, 0.3, 0.3]), (20_000, 6))
    ev = problem.evaluate(xs)
    r = np.max(ev.sampled_peak / problem.torque_limit, axis=1)
    others = np.all(np.delete(ev.sigma, [12, 13, 14], axis=1) <= 0, axis=1)
    return xs[others & (r > 0.995) & (r < 1.002)][:n]


def _fine_peak(problem, x):
    """max |M| on a 250x finer grid that also holds every breakpoint of the profile."""
    tk = problem.evaluate(x).cycle_time[0]
    t = np.union1d(np.arange(0.0, tk, _FINE_DT), _breakpoints(problem, x))
    t = t[(t >= 0) & (t <= tk)]
    q, qd, qdd = problem.trajectory(x, t)
    return np.max(np.abs(inverse_dynamics(q, qd, qdd, problem.arm)), axis=0)


def test_continuous_peaks_match_fine_sampling(problem):
    xs = _near_boundary(problem, 8, seed=2)
    assert len(xs) == 8
    ev = problem.evaluate(xs, refine="all")
    worst_gap = 0.0
    for i, x in enumerate(xs):
        fine = _fine_peak(problem, x)
        assert np.all(ev.peak_torque[i] >= fine - _ROUNDOFF)
        assert np.all(ev.peak_torque[i] <= fine + _FINE_GAP)
        worst_gap = max(worst_gap, np.max((ev.peak_torque[i] - ev.sampled_peak[i]) / problem.torque_limit))
    # the margin the fast mode relies on is a wide one
    assert worst_gap < REFINE_MARGIN / 4


@pytest.mark.slow
def test_feasible_means_feasible_between_samples(problem):
    """Whatever the fast mode calls feasible keeps every limit on a 250x finer grid."""
    xs = _near_boundary(problem, 20, seed=3)
    ev = problem.evaluate(xs)
    assert len(xs) == 20
    assert 4 <= ev.feasible.sum() <= 16  # both verdicts occur
    sampled_only = np.all(ev.sampled_peak <= problem.torque_limit, axis=1) & ~ev.feasible
    assert sampled_only.any()  # some cycles break a limit only between the samples
    for i in np.flatnonzero(ev.feasible):
        assert np.all(_fine_peak(problem, xs[i]) <= problem.torque_limit + _ROUNDOFF)
    for i in np.flatnonzero(sampled_only):
        assert np.any(_fine_peak(problem, xs[i]) > problem.torque_limit)
    full = problem.evaluate(xs, refine="all")
    np.testing.assert_array_equal(full.feasible, ev.feasible)


def test_constraints_are_named_and_each_can_be_violated(problem):
    assert len(CONSTRAINTS) == 18 and len(set(CONSTRAINTS)) == 18
    cases = {
        "v1 >= 0": [-0.1, 0.6, 0.6, 0.0, 0.0, 0.0],
        "v2 <= v_max": [0.5, 1.3, 0.6, 0.0, 0.0, 0.0],
        "t3 >= 0": [0.5, 0.6, 0.6, 0.0, 0.0, -0.2],
        "t1 <= t_max": [0.5, 0.6, 0.7, 8.0, 0.0, 0.0],
        "|M2| <= M_max": [0.5, 1.1, 0.6, 0.0, 0.0, 0.0],
        "t_d2 > 0": [0.5, 6.0, 0.6, 0.0, 0.0, 0.0],  # v2 > |s2| / (2 t_a + t_z) = 5.57
    }
    for name, x in cases.items():
        ev = problem.evaluate(np.array(x))
        assert name in ev.violations(0), (name, ev.violations(0))


def test_sigma_values_follow_eq10_11(problem):
    x = np.array([0.5, 0.6, 0.7, 0.3, 0.2, 0.1])
    ev = problem.evaluate(x)
    s = np.abs(problem.path)
    td = s / x[:3] - 0.1 - 0.1
    np.testing.assert_allclose(ev.sigma[0, 0:3], -x[:3])
    np.testing.assert_allclose(ev.sigma[0, 3:6], x[:3] - 1.15)
    np.testing.assert_allclose(ev.sigma[0, 6:9], -x[3:])
    np.testing.assert_allclose(ev.sigma[0, 9:12], x[3:] - (10.0 - td - 0.2 - 0.2))
    np.testing.assert_allclose(ev.sigma[0, 12:15], ev.peak_torque[0] - (np.array([10, 50, 30]) - TORQUE_ROUNDOFF),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(ev.sigma[0, 15:18], -td)


def test_penalty_follows_eq13_14():
    np.testing.assert_allclose(paper_h([1, 4, 9, 75]), [1.0, 8.0, 27.0, 75 * math.sqrt(75)])
    sigma = np.zeros((2, 18))
    sigma[0, 3], sigma[0, 12], sigma[0, 5] = 0.2, 0.5, -3.0
    np.testing.assert_allclose(penalty(sigma, 4), [100 * 8 * 0.7, 0.0])
    np.testing.assert_allclose(penalty(sigma, 1, alpha=10, weights=np.full(18, 2.0)), [14.0, 0.0])


def test_torque_reserve_tightens_the_limit(problem):
    tight = dataclasses.replace(problem, torque_reserve=0.01)
    xs = _near_boundary(problem, 30, seed=3)
    loose_ev, tight_ev = problem.evaluate(xs), tight.evaluate(xs)
    np.testing.assert_allclose(tight_ev.sigma[:, 12:15],
                               tight_ev.peak_torque - (0.99 * np.array([10, 50, 30]) - TORQUE_ROUNDOFF),
                               rtol=0, atol=1e-12)
    assert loose_ev.feasible.any() and not tight_ev.feasible.any()


def test_bad_x_is_rejected(problem):
    with pytest.raises(InputError, match=r"^x: expected shape \(n, 6\) or \(6,\), got \(2, 5\)$"):
        problem.evaluate(np.zeros((2, 5)))
    with pytest.raises(InputError, match=r"^x: values must be finite$") as e:
        problem.evaluate(np.array([np.nan, 0, 0, 0, 0, 0]))
    assert (e.value.field, e.value.reason) == ("x", "values must be finite")
    with pytest.raises(InputError, match=r"^refine: expected 'near-limit' or 'all', got 'some'$"):
        problem.evaluate(PAPER_X, refine="some")


def test_bad_problem_names_the_field():
    pr = load().problem
    with pytest.raises(InputError) as e:
        dataclasses.replace(pr, dt=0.0)
    assert str(e.value) == "dt: must be positive and not longer than the cycle-time cap"
    assert e.value.field == "dt"
    with pytest.raises(InputError) as e:
        dataclasses.replace(pr, weights=[1.0, -1.0, 0.0])
    assert (e.value.field, str(e.value)) == ("weights", "weights: expected finite values >= 0, got (1, -1, 0)")


def test_kernel_cache_entries_follow_the_sources_they_inline():
    """Every cached entry point of the 3R kernel holds the digest of the files it inlines (the
    profile, the skeleton, the dynamics and its own) in its closure, which numba hashes into the
    cache key: an edit there selects a new entry."""
    import hashlib
    from pathlib import Path

    import numba

    from workcycle.optimizer.arm import dynamics
    from workcycle.optimizer.kernels import closed_form, skeleton
    from workcycle.optimizer.motion import profile

    digest = hashlib.sha256(b"".join(Path(m.__file__).read_bytes()
                                     for m in (profile, skeleton, dynamics, closed_form))).hexdigest()
    assert closed_form.SOURCES_DIGEST == digest
    entry_points = closed_form.ENTRY_POINTS
    assert closed_form.evaluate_swarm in entry_points and closed_form.cycle_end in entry_points
    for d in entry_points:
        assert isinstance(d, numba.core.registry.CPUDispatcher)
        assert digest in [c.cell_contents for c in d.py_func.__closure__ or ()], d.py_func.__name__


def test_the_reference_verdict_tells_feasible_from_not(problem):
    """conftest.reference_verdict, which other tests take their expected exit status from: a
    feasible cycle near the optimum, the paper's x* (over joints 2 and 3's limits by a hair),
    a joint too fast, a start too late."""
    from conftest import reference_verdict

    feasible = np.array([0.2146, 0.19316, 0.6090, 0.0, 0.0, 0.0])
    assert reference_verdict(problem, feasible) and problem.evaluate(feasible).feasible[0]
    assert not reference_verdict(problem, X_PAPER)
    assert not reference_verdict(problem, [1.2, 0.5, 0.5, 0.0, 0.0, 0.0])  # v1 > 1.15 rad/s
    assert not reference_verdict(problem, [0.5, 0.5, 0.5, 9.0, 0.0, 0.0])  # t1 beyond t_max,1
