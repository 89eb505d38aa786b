"""The spline motion model (issue 24): closed-form cases, continuous peaks, exact gradients,
the box, its scenario fields and its search."""

import dataclasses

import numpy as np
import pytest

from workcycle.optimizer.base.names import constraint_unit
from workcycle.optimizer.motion import spline
from workcycle.optimizer.problem.spline_problem import SplineProblem
from workcycle.optimizer.scenario.loader import ScenarioError, fingerprint, load, loads
from workcycle.optimizer.search.spline_polish import PolishGrid, polish
from workcycle.optimizer.search.spline_search import spline_seeds

_ROUNDOFF = 1e-9  # f [N²·m²·s] and peaks [N·m] of two exact paths to the same motion
_FINE = 1e-4  # [s] the 0.1 ms reference grid
_CENTRAL = 1e-6  # relative step of the central differences
_CENTRAL_TOL = 1e-6  # their truncation error, relative to the gradient's size


def _problem(knots=16, cap=10.0, **kw) -> SplineProblem:
    pr = load("paper").problem
    args = dict(arm=pr.arm, q_start=pr.q_start, q_end=pr.q_end, v_max=pr.v_max, torque_limit=pr.torque_limit,
                cycle_cap=cap, weights=pr.weights, dt=pr.dt, torque_reserve=0.0, knots=knots, margin=0.0,
                max_jerk=np.inf)
    args.update(kw)
    return SplineProblem(**args)


def _wavy(sp: SplineProblem, big_t: float, seed: int = 0) -> np.ndarray:
    """A cycle of free control points drawn in the box."""
    lo, hi = sp.joint_box
    rng = np.random.default_rng(seed)
    return np.concatenate([rng.uniform(lo[j], hi[j], sp.knots) for j in range(sp.n)] + [[big_t]])


@pytest.mark.parametrize("big_t", [3.7311, 6.0037])
def test_no_free_knot_is_the_quintic_move(big_t):
    """K = 0: the Bézier curve (A, A, A, B, B, B) is s·(10u³ − 15u⁴ + 6u⁵): the quintic model's f,
    peaks and trajectory, every joint taking T (v_j = 15|s_j| / (8T))."""
    pr = load("quintic").problem
    sp = _problem(knots=0)
    xq = np.concatenate([15.0 * np.abs(pr.path) / (8.0 * big_t), np.zeros(3)])
    eq, es = pr.evaluate(xq, refine="all"), sp.evaluate(np.array([big_t]), refine="all")
    assert abs(eq.f[0] - es.f[0]) < _ROUNDOFF
    np.testing.assert_allclose(es.peak_torque, eq.peak_torque, atol=_ROUNDOFF, rtol=0)
    t = np.linspace(-0.5, big_t + 0.5, 777)
    for a, b in zip(pr.trajectory(xq, t), sp.trajectory(np.array([big_t]), t), strict=True):
        np.testing.assert_allclose(b, a, atol=1e-12, rtol=0)


def test_one_knot_at_its_inserted_value_is_the_quintic_move():
    """K = 1: the quintic is a spline of one interior knot too; its control point there, found by
    least squares on the path, gives the quintic's f again."""
    sp = _problem(knots=1)
    pr = load("quintic").problem
    big_t = 5.1234
    u = np.linspace(0, 1, 41)
    target = pr.trajectory(np.concatenate([15.0 * np.abs(pr.path) / (8.0 * big_t), np.zeros(3)]), u * big_t)[0]
    b = spline.basis(u, 1)
    c = np.linalg.lstsq(b[:, 3:4], target - b[:, :3] @ np.tile(sp.q_start, (3, 1)) - b[:, 4:] @ np.tile(
        sp.q_end, (3, 1)), rcond=None)[0]
    es = sp.evaluate(np.concatenate([c[0], [big_t]]), refine="all")
    eq = pr.evaluate(np.concatenate([15.0 * np.abs(pr.path) / (8.0 * big_t), np.zeros(3)]), refine="all")
    assert abs(es.f[0] - eq.f[0]) < _ROUNDOFF


def test_at_rest_at_both_ends_and_within_the_box():
    sp = _problem()
    x = _wavy(sp, 4.8)
    q, qd, qdd = sp.trajectory(x, np.array([0.0, 4.8]))
    np.testing.assert_allclose(q, [sp.q_start, sp.q_end], atol=1e-15)
    assert np.all(qd == 0.0) and np.all(qdd == 0.0)
    # at rest just inside the ends too (q̇, q̈ continuous: the spline is C⁴)
    _, qd1, qdd1 = sp.trajectory(x, np.array([1e-6, 4.8 - 1e-6]))
    _, qd2, qdd2 = sp.trajectory(x, np.array([1e-7, 4.8 - 1e-7]))
    assert np.abs(qd2).max() < 1e-9  # q̇ ~ t³ and q̈ ~ t from either end
    np.testing.assert_allclose(qdd2, qdd1 / 10, rtol=1e-3)
    q = sp.trajectory(x, np.linspace(0, 4.8, 4001))[0]
    lo, hi = sp.joint_box
    assert np.all(q >= lo - 1e-15) and np.all(q <= hi + 1e-15)
    ev = sp.evaluate(x)
    assert np.all(ev.sigma[0, 6:9] == 0.0)  # control points in the box
    x_out = x.copy()
    x_out[0] = hi[0] + 0.25
    assert sp.evaluate(x_out).violations() == {"q1 within box": pytest.approx(0.25)} | {
        k: v for k, v in sp.evaluate(x_out).violations().items() if k != "q1 within box"}


def test_continuous_peaks_against_a_fine_grid():
    """Every reported peak of |M_j| is at least the maximum over a 0.1 ms grid, and above it by no
    more than the grid can miss: h²·max|τ''|/8, from the grid's second differences."""
    sp = _problem()
    rng = np.random.default_rng(5)
    x = spline_seeds(sp)[:3] + np.concatenate([rng.normal(0.0, 0.05, (3, sp.dim - 1)), np.zeros((3, 1))], axis=1)
    ev = sp.evaluate(x, refine="all")
    for i in range(3):
        t = np.arange(0.0, x[i, -1] + _FINE / 2, _FINE)
        q, qd, qdd = sp.trajectory(x[i], t)
        tau = sp.torques(q, qd, qdd)[0]
        fine = np.abs(tau).max(axis=0)
        gap = np.abs(np.diff(tau, 2, axis=0)).max(axis=0) / 8.0
        assert np.all(ev.peak_torque[i] >= fine - 1e-12)
        assert np.all(ev.peak_torque[i] - fine <= 1.01 * gap + 1e-12)
        assert np.all(ev.peak_torque[i] >= ev.sampled_peak[i])


def test_polish_gradients_against_central_differences():
    sp = _problem()
    grid = PolishGrid(sp, 200)
    x = _wavy(sp, 5.2, 3)
    f, grad, (tau, dtau), (qd, dqd), _ = grid.derivatives(x)
    for i in range(x.size):
        h = _CENTRAL * max(1.0, abs(x[i]))
        e = np.zeros_like(x)
        e[i] = h
        fp, tp, vp, _ = grid.values(x + e)
        fm, tm, vm, _ = grid.values(x - e)
        assert abs((fp - fm) / (2 * h) - grad[i]) < _CENTRAL_TOL * np.abs(grad).max()
        assert np.abs((tp - tm) / (2 * h) - dtau[..., i]).max() < _CENTRAL_TOL * np.abs(dtau).max()
        assert np.abs((vp - vm) / (2 * h) - dqd[..., i]).max() < _CENTRAL_TOL * np.abs(dqd).max()
    assert f == pytest.approx(grid.values(x)[0], rel=1e-15)


@pytest.mark.slow
def test_the_polish_reaches_the_optimal_control_bound_within_five_percent():
    """From a straight line, the polish alone reaches f <= 2020 (5 % above the converged optimal
    control's 1923.6), every limit held in continuous time."""
    sp = _problem()
    x, _ = polish(sp, spline_seeds(sp)[2])
    ev = sp.evaluate(x, refine="all")
    assert ev.feasible[0] and ev.f[0] <= 2020.0


def test_scenario_fields_and_their_errors():
    sc = loads('[motion]\nmodel = "spline"\nknots = 4\nmargin = 0.3\n')
    assert isinstance(sc.problem, SplineProblem) and sc.problem.dim == 13
    assert sc.problem.x_names[:2] == ("q1_k1", "q1_k2") and sc.problem.x_names[-1] == "T"
    assert sc.resolved["motion"]["knots"] == 4 and sc.resolved["motion"]["margin"] == 0.3
    assert "knots" not in load("paper").resolved["motion"]  # other models: the table as before
    assert fingerprint(load("paper")) == fingerprint(loads(""))
    for text, message in (
        ('model = ["spline", "scurve", "spline"]', "motion.model: a spline moves every joint"),
        ('model = "spline"\nknots = -1', "motion.knots: must be >= 0, got -1"),
        ('model = "spline"\nknots = 65', "motion.knots: must be <= 64, got 65"),
        ('model = "spline"\nknots = 1.5', "motion.knots: expected an integer"),
        ('model = "spline"\nmargin = nan', "motion.margin: must be finite, got nan"),
        ('model = "spline"\nmargin = -0.1', "motion.margin: must be >= 0"),
        ('model = "spline"\nshape = "free"', "motion.shape: a spline has no S-curve shape to free"),
    ):
        with pytest.raises(ScenarioError) as e:
            loads("[motion]\n" + text + "\n")
        assert str(e.value).startswith(message) and "\n" not in str(e.value)
    with pytest.raises(ScenarioError, match=r"^limits\.cycle_time: a spline needs at least 3\.13"):
        loads('[motion]\nmodel = "spline"\n[limits]\ncycle_time = 3.0\n')


def test_margin_widens_the_box_and_the_names_have_units():
    sp = _problem(margin=0.3)
    lo, hi = sp.bounds()
    np.testing.assert_allclose(lo[:16], -0.266 - 0.3)
    np.testing.assert_allclose(hi[:16], 1.004 + 0.3)
    assert lo[-1] == pytest.approx(abs(1.676 + 1.928) / 1.15) and hi[-1] == 10.0
    assert {constraint_unit(n) for n in sp.constraint_names} == {"N·m", "rad/s", "rad", "rad/s³", "s"}


def test_a_jerk_limit_is_a_constraint():
    sp = _problem(max_jerk=np.full(3, 5.0))
    x = _wavy(sp, 6.0)
    ev = sp.evaluate(x, refine="all")
    t = np.concatenate([np.arange(0.0, 6.0, _FINE), [1e-12, 6.0 - 1e-12]])  # the jerk jumps at the ends
    c = spline.control_points(x, sp.q_start, sp.q_end, sp.knots)
    jerk = np.abs(spline.spline_motion(t, c, 6.0, sp.knots, jerk=True)[3]).max(axis=0)
    np.testing.assert_allclose(ev.sigma[0, 9:12], jerk - 5.0, atol=1e-6)
    assert dataclasses.replace(sp, max_jerk=np.full(3, np.inf)).evaluate(x).sigma[0, 9:12].tolist() == [0.0] * 3


def test_the_search_runs_the_swarm_then_the_polish():
    from workcycle.optimizer.search.optimize import optimize

    sc = loads('[motion]\nmodel = "spline"\nknots = 3\n[search]\nmax_evaluations = 100\n')
    r = optimize(sc.problem, np.random.default_rng(1), search=sc.search)
    assert r.x.shape == (10,) and r.feasible and r.history[-1].phase == "polish"
    assert r.history[-1].best_f == r.f < min(h.best_f for h in r.history[:-1] if h.best_feasible)
    ev = sc.problem.evaluate(r.x, refine="all")
    assert ev.feasible[0] and ev.f[0] == r.f


def test_a_cycle_of_no_duration_is_not_replayable():
    from workcycle.optimizer.base.errors import InputError
    from workcycle.sim.validate.replay import plan_times

    sc = load("spline")
    x = np.concatenate([spline.straight_line(sc.problem.q_start, sc.problem.q_end, 16), [0.0]])
    with pytest.raises(InputError, match=r"^x: the cycle must last longer than 0 s, got t_k = 0 s$"):
        plan_times(sc, x)
    t, end = plan_times(sc, np.concatenate([x[:-1], [5.0]]))
    assert end == 5000 and t[end] == pytest.approx(5.0)


def test_the_candidates_table_and_check_name_the_splines_entries():
    from workcycle.sim.recording.search import check_candidates
    from workcycle.sim.recording.text import candidates_markdown

    names = spline.x_names(3, 2)
    x = np.arange(7.0)
    good = dict(index=0, x=x, f=1956.5, cycle_time=6.0, feasible=True, passed=True, reasons=[])
    assert check_candidates([good], 3, names)[0]["x"].shape == (7,)
    with pytest.raises(ValueError, match=r"candidates\[0\]\.x: expected 7 numbers, got shape \(6,\)"):
        check_candidates([{**good, "x": x[:6]}], 3, names)
    table = candidates_markdown([good], x, 3, False, names)
    assert "| q1_k1..k2 [rad] | q2_k1..k2 [rad] | q3_k1..k2 [rad] | T [s] | f |" in table
    assert "| 0 ★ | 0, 1 | 2, 3 | 4, 5 | 6.0000 | 1956.50 | 6.0000 | feasible | passed | – |" in table


def test_the_papers_search_is_refused_for_a_spline():
    from workcycle.optimizer.base.errors import InputError
    from workcycle.optimizer.search.optimize import optimize

    with pytest.raises(InputError, match=r"^algorithm: the paper's search moves velocity profiles"):
        optimize(load("spline").problem, np.random.default_rng(1), "paper")
