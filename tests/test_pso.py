"""Both swarms on closed-form problems with known optima, and the search's contracts."""

import dataclasses

import numpy as np
import pytest

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.search.paper_swarm import PaperSettings, paper_pso
from workcycle.optimizer.search.restart_search import DefaultSettings, default_pso
from workcycle.optimizer.search.swarm import Status, better

_OPT_TOL = 1e-6  # distance to a known optimum after a converged default search
_PAPER_TOL = 1e-3  # the paper's swarm has no polish
_PAPER_ON_CONSTRAINT = 1e-2  # ... and crawls along an active constraint under its penalty


def sphere(x):
    return np.sum((x - 0.3) ** 2, axis=1), np.zeros((len(x), 0))


def rosenbrock(x):
    f = np.sum(100 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1 - x[:, :-1]) ** 2, axis=1)
    return f, np.zeros((len(x), 0))


def on_constraint(x):
    """min (x0 − 2)² + (x1 − 1)² subject to x0 + x1 <= 2: the optimum (1.5, 0.5) is on it."""
    return (x[:, 0] - 2) ** 2 + (x[:, 1] - 1) ** 2, (x[:, 0] + x[:, 1] - 2)[:, None]


BOX5 = (np.full(5, -5.0), np.full(5, 5.0))


def test_default_finds_sphere_minimum():
    r = default_pso(sphere, *BOX5, np.random.default_rng(0), DefaultSettings(max_evaluations=8000))
    np.testing.assert_allclose(r.x, 0.3, atol=_OPT_TOL)
    assert r.feasible and r.f < 1e-12


def test_default_finds_bounded_rosenbrock_minimum():
    lo, hi = np.full(4, -2.0), np.full(4, 2.0)
    r = default_pso(rosenbrock, lo, hi, np.random.default_rng(1), DefaultSettings(max_evaluations=20000))
    np.testing.assert_allclose(r.x, 1.0, atol=_OPT_TOL)


def test_default_optimum_on_a_constraint():
    lo, hi = np.full(2, -3.0), np.full(2, 3.0)
    r = default_pso(on_constraint, lo, hi, np.random.default_rng(2), DefaultSettings(max_evaluations=8000))
    assert r.feasible
    np.testing.assert_allclose(r.x, [1.5, 0.5], atol=_OPT_TOL)
    assert r.f == pytest.approx(0.5, abs=1e-9)


def test_default_respects_the_box_when_the_optimum_is_outside():
    lo, hi = np.full(5, 0.5), np.full(5, 1.0)
    seen = []

    def f(x):
        seen.append(x.copy())
        return sphere(x)

    r = default_pso(f, lo, hi, np.random.default_rng(3), DefaultSettings(max_evaluations=3000))
    allx = np.concatenate(seen)
    assert np.all(allx >= lo) and np.all(allx <= hi)
    np.testing.assert_allclose(r.x, 0.5, atol=_OPT_TOL)


def test_paper_swarm_on_closed_form_problems():
    r = paper_pso(sphere, *BOX5, np.random.default_rng(4), PaperSettings(particles=60, iterations=150))
    np.testing.assert_allclose(r.x, 0.3, atol=_PAPER_TOL)
    lo, hi = np.full(2, -3.0), np.full(2, 3.0)
    r = paper_pso(on_constraint, lo, hi, np.random.default_rng(5), PaperSettings(particles=60, iterations=150))
    np.testing.assert_allclose(r.x, [1.5, 0.5], atol=_PAPER_ON_CONSTRAINT)
    assert abs(r.sigma[0]) <= 1e-3


def test_same_seed_is_bit_identical():
    for algo, settings in ((default_pso, DefaultSettings(max_evaluations=2000)),
                           (paper_pso, PaperSettings(particles=30, iterations=20))):
        a = algo(rosenbrock, np.full(3, -2.0), np.full(3, 2.0), np.random.default_rng(9), settings)
        b = algo(rosenbrock, np.full(3, -2.0), np.full(3, 2.0), np.random.default_rng(9), settings)
        np.testing.assert_array_equal(a.x, b.x)
        assert a.f == b.f and a.evaluations == b.evaluations
        assert [h.best_f for h in a.history] == [h.best_f for h in b.history]
        c = algo(rosenbrock, np.full(3, -2.0), np.full(3, 2.0), np.random.default_rng(10), settings)
        assert c.f != a.f


def test_paper_velocity_clamp_and_update_rule():
    """Replay the paper's swarm step by step from its own random stream and check eqs. (7)-(9)."""
    step = np.array([0.1, 0.5])
    s = PaperSettings(particles=7, iterations=6, step=tuple(step))
    lo, hi = np.array([-3.0, -3.0]), np.array([3.0, 3.0])
    positions = []

    def f(x):
        positions.append(x.copy())
        return on_constraint(x)

    paper_pso(f, lo, hi, np.random.default_rng(11), s)
    rng = np.random.default_rng(11)
    x = rng.uniform(lo, hi, (7, 2))
    vel = rng.uniform(-step, step, (7, 2))
    np.testing.assert_array_equal(positions[0], x)
    moves = np.diff(np.stack(positions), axis=0)
    assert np.all(np.abs(moves) <= step + 1e-15)
    assert np.any(np.isclose(np.abs(moves), step))  # the clamp is active somewhere
    # the first update by hand: g is the best of the initial swarm under h(1) = 1
    fx, sx = on_constraint(x)
    fit = fx + 100 * np.maximum(sx[:, 0], 0)
    g = x[np.argmin(fit)]
    r1, r2 = rng.random((7, 2)), rng.random((7, 2))
    v1 = np.clip(0.8 * (0.6 * vel + 2.1 * r1 * (x - x) + 2.0 * r2 * (g - x)), -step, step)
    np.testing.assert_allclose(positions[1], x + v1, rtol=0, atol=1e-15)


def test_paper_penalty_grows_as_n_sqrt_n():
    """The logged penalty of a fixed infeasible best follows α·h(n)·Σσ⁺."""

    def always_infeasible(x):
        return np.zeros(len(x)), np.ones((len(x), 1)) * 0.5

    r = paper_pso(always_infeasible, np.zeros(2), np.ones(2), np.random.default_rng(0),
                  PaperSettings(particles=5, iterations=9, alpha=100.0))
    pen = np.array([h.best_penalty for h in r.history])
    n = np.arange(1, 10)
    np.testing.assert_allclose(pen, 100.0 * n * np.sqrt(n) * 0.5)


def test_paper_personal_bests_are_compared_under_the_current_penalty():
    """A feasible point with higher f must displace an infeasible best once h(n) is large."""
    calls = {"n": 0}

    def f(x):
        calls["n"] += 1
        # iteration 1: everybody infeasible by 0.01 with f = 0; later: feasible with f = 5
        if calls["n"] == 1:
            return np.zeros(len(x)), np.full((len(x), 1), 0.01)
        return np.full(len(x), 5.0), np.full((len(x), 1), -1.0)

    r = paper_pso(f, np.zeros(2), np.ones(2), np.random.default_rng(0),
                  PaperSettings(particles=3, iterations=8, alpha=100.0))
    # fitness of the stale best at n: 100·n^1.5·0.01 = n^1.5, beats 5 only while n^1.5 < 5
    switched = [h.best_feasible for h in r.history]
    assert switched == [n ** 1.5 >= 5 for n in range(1, 9)]
    assert r.feasible and r.f == 5.0


def test_ring_topology_differs_from_global_and_still_converges():
    lo, hi = BOX5
    g = paper_pso(sphere, lo, hi, np.random.default_rng(6), PaperSettings(particles=40, iterations=80))
    r = paper_pso(sphere, lo, hi, np.random.default_rng(6),
                  PaperSettings(particles=40, iterations=80, topology="ring"))
    assert r.f != g.f
    np.testing.assert_allclose(r.x, 0.3, atol=1e-2)


def test_history_and_stop_reasons():
    r = paper_pso(sphere, *BOX5, np.random.default_rng(0), PaperSettings(particles=10, iterations=12))
    assert r.status is Status.ITERATIONS and r.iterations == 12 and r.evaluations == 120
    assert [h.iteration for h in r.history] == list(range(1, 13))
    assert [h.evaluations for h in r.history] == list(range(10, 121, 10))
    assert all(b.best_f <= a.best_f for a, b in zip(r.history, r.history[1:], strict=False))  # no penalty
    r = paper_pso(sphere, *BOX5, np.random.default_rng(0),
                  PaperSettings(particles=10, iterations=50, max_evaluations=55))
    assert r.status is Status.EVALUATIONS and r.evaluations == 50
    r = default_pso(sphere, *BOX5, np.random.default_rng(0), DefaultSettings(max_evaluations=1000))
    assert r.status is Status.EVALUATIONS and r.evaluations <= 1000
    assert r.history[-1].evaluations == r.evaluations
    r = default_pso(sphere, *BOX5, np.random.default_rng(0),
                    DefaultSettings(max_evaluations=10**6, run_evaluations=500, patience=2, confirmations=0))
    assert r.status is Status.STAGNATION
    assert {h.phase for h in r.history} == {"swarm", "polish"}
    spreads = [h.spread for h in r.history if h.phase == "swarm"]
    assert spreads[0] > 0.2 and min(spreads) < spreads[0] / 5  # the swarm contracts
    assert Status.STAGNATION.message == "the best point stopped improving"


def test_default_search_stops_once_a_run_confirms_the_basin():
    # one basin, its minimum f = 1 (the tolerance is relative): the second run finds it again,
    # and the search ends there
    def shifted(x):
        f, sigma = sphere(x)
        return f + 1.0, sigma

    s = DefaultSettings(max_evaluations=10**6, run_evaluations=500)
    r = default_pso(shifted, *BOX5, np.random.default_rng(0), s)
    assert r.status is Status.CONFIRMED and s.run_evaluations < r.evaluations <= 2 * s.run_evaluations
    assert Status.CONFIRMED.message == "an independent run found the best point's basin again"
    # without the rule the same runs go on until patience ends them, through the same first two
    full = default_pso(shifted, *BOX5, np.random.default_rng(0), dataclasses.replace(s, confirmations=0))
    assert full.status is Status.STAGNATION and full.evaluations > r.evaluations
    same = full.history[len(r.history) - 1]
    assert (same.evaluations, same.best_f) == (r.history[-1].evaluations, r.history[-1].best_f)
    # a basin tolerance of 0 confirms nothing the polish does not reach to the last bit
    none = default_pso(shifted, *BOX5, np.random.default_rng(0), dataclasses.replace(s, basin_tolerance=0.0))
    assert none.status is not Status.CONFIRMED


def test_feasibility_first_rule():
    f_a, v_a = np.array([5.0, 1.0, 1.0, 2.0]), np.array([0.0, 0.1, 0.0, 0.2])
    f_b, v_b = np.array([1.0, 5.0, 2.0, 1.0]), np.array([0.1, 0.0, 0.0, 0.3])
    np.testing.assert_array_equal(better(f_a, v_a, f_b, v_b), [True, False, True, True])


def test_bad_bounds_are_rejected():
    with pytest.raises(ValueError, match=r"^bounds: need finite lo <= hi$"):
        default_pso(sphere, np.ones(2), np.zeros(2), np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"^topology: expected 'global' or 'ring', got 'star'$"):
        paper_pso(sphere, np.zeros(2), np.ones(2), np.random.default_rng(0), PaperSettings(topology="star"))


def test_default_search_stops_at_its_iteration_limit():
    r = default_pso(sphere, *BOX5, np.random.default_rng(0),
                    DefaultSettings(max_evaluations=100_000, iterations=7))
    assert r.status is Status.ITERATIONS
    assert r.iterations == 7 and len(r.history) == 7


def test_bad_input_is_an_input_error_naming_its_field():
    with pytest.raises(InputError) as e:
        default_pso(sphere, np.zeros((2, 2)), np.ones((2, 2)), np.random.default_rng(0))
    assert e.value.field == "bounds"
    assert str(e.value) == "bounds: lo and hi must be 1-D of one length, got (2, 2) and (2, 2)"
    with pytest.raises(InputError) as e:
        default_pso(sphere, *BOX5, np.random.default_rng(0), DefaultSettings(max_evaluations=39))
    assert (e.value.field, e.value.reason) == (
        "max_evaluations", "the default search needs at least two swarms' worth (40 for 20 particles), got 39")
    with pytest.raises(InputError) as e:
        paper_pso(sphere, *BOX5, np.random.default_rng(0), PaperSettings(particles=10, max_evaluations=9))
    assert str(e.value) == ("max_evaluations: the paper's search evaluates its whole swarm of 10 first, "
                            "got a budget of 9")
