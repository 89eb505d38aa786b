"""The work-cycle search on the paper's scenario: quality target, paper reproduction, CLI."""

import json

import numpy as np
import pytest
from conftest import reference_verdict

from workcycle.optimizer.config.paper import PAPER_CYCLE_TIME, PAPER_F
from workcycle.optimizer.scenario.loader import load
from workcycle.optimizer.search.optimize import optimize, slack_map, synchronised_seeds

_TARGET_F = 4515.0  # issue 3: feasible with f <= 4515 in at least 19 of 20 seeds
_TARGET_TK = 6.1  # s, "t_k close to 6.1 s"
_TK_CLOSE = 0.1  # s



@pytest.fixture(scope="module")
def scenario():
    return load()


@pytest.mark.slow
def test_default_search_meets_the_quality_target(scenario):
    pr = scenario.problem
    good = 0
    for seed in range(20):
        r = optimize(pr, np.random.default_rng(seed), "default", search=scenario.search)
        ev = pr.evaluate(r.x, refine="all")  # feasibility of the continuous motion
        ok = bool(ev.feasible[0]) and ev.f[0] <= _TARGET_F and abs(ev.cycle_time[0] - _TARGET_TK) < _TK_CLOSE
        assert r.evaluations <= 37_500
        good += ok
    assert good >= 19


def test_paper_search_lands_in_the_papers_basin(scenario):
    """Seed 0 of the paper's own search ends next to its published optimum (eq. 18)."""
    r = optimize(scenario.problem, np.random.default_rng(0), "paper", search=scenario.search)
    ev = scenario.problem.evaluate(r.x, refine="all")
    assert r.evaluations == 500 * 75
    assert ev.f[0] == pytest.approx(PAPER_F, rel=0.005)
    assert ev.cycle_time[0] == pytest.approx(PAPER_CYCLE_TIME, abs=0.05)
    np.testing.assert_allclose(r.x[[1, 2, 5]], [0.596, 0.608, 1.849], atol=0.005)


def test_slack_map_keeps_the_linear_constraints(scenario):
    pr = scenario.problem
    lo, hi = pr.bounds()
    rng = np.random.default_rng(0)
    z = np.column_stack([rng.uniform(lo[:3], hi[:3], (500, 3)), rng.uniform(0, 1, (500, 3))])
    ev = pr.evaluate(slack_map(pr)(z))
    cycle = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]  # v >= 0, v <= v_max, t >= 0, t <= t_max
    assert np.all(ev.sigma[:, cycle] <= 1e-12)
    assert np.all(ev.cycle_time <= pr.cycle_cap + 1e-12)


def test_synchronised_seeds_start_together_and_end_together(scenario):
    pr = scenario.problem
    x = slack_map(pr)(synchronised_seeds(pr, 5))
    ev = pr.evaluate(x)
    np.testing.assert_array_equal(x[:, 3:], 0.0)
    ends = np.abs(pr.path) / x[:, :3] + 2 * pr.t_accel + pr.t_const
    np.testing.assert_allclose(ends, ev.cycle_time[:, None] * np.ones(3), rtol=1e-12)


@pytest.mark.slow
def test_optimize_cli_json_is_reproducible(cli_process):
    """Two fresh processes give the same search, to the last bit."""
    a = cli_process("optimize", "--json", "--seed", "3")
    b = cli_process("optimize", "--json", "--seed", "3")
    assert a.returncode == 0 and a.stderr == ""  # no progress bar when not on a terminal
    da, db = json.loads(a.stdout), json.loads(b.stdout)
    for key in ("x", "f", "cycle_time", "peak_torque", "feasible", "evaluations", "seed", "algorithm", "history"):
        assert key in da
    assert da["x"] == db["x"] and da["f"] == db["f"] and da["history"] == db["history"]
    assert da["seed"] == 3 and da["algorithm"] == "default" and da["feasible"]
    assert da["history"][-1]["evaluations"] == da["evaluations"]


def test_optimize_cli_text_and_bad_options(cli, paper_scenario):
    argv = ("optimize", "--algorithm", "paper", "--particles", "20", "--iterations", "5", "--seed", "0")
    code, stdout, _ = cli(*argv)
    res = optimize(paper_scenario.problem, np.random.default_rng(0), "paper", particles=20, iterations=5,
                   search=paper_scenario.search)
    ev = paper_scenario.problem.evaluate(res.x, refine="all")
    feasible = reference_verdict(paper_scenario.problem, res.x)  # judged apart from the kernel
    assert code == (0 if feasible else 1)  # the exit status is the analytic verdict
    assert "algorithm paper, seed 0: 100 evaluations" in stdout
    assert ("verdict: feasible" in stdout) == feasible
    assert f"f = {ev.f[0]:.3f}" in stdout
    code, stdout, stderr = cli("optimize", "--algorithm", "cma")
    assert (code, stdout) == (2, "")
    assert stderr.startswith("workcycle: error: argument --algorithm: invalid choice: 'cma'")
    assert stderr.count("\n") == 1


_FREE_TARGET = 3150.0  # issue 6: f <= 3150 on at least 9 of 10 seeds with the shape free


@pytest.mark.slow
def test_free_shape_search_meets_its_target_and_validates():
    from workcycle.optimizer.scenario.loader import DEFAULT_SCENARIO
    from workcycle.sim.validate.checks import validate

    sc = load(DEFAULT_SCENARIO.parent / "free_shape.toml")
    assert sc.problem.shape_free and sc.problem.dim == 12
    best, good = None, 0
    for seed in range(10):
        r = optimize(sc.problem, np.random.default_rng(seed), "default", search=sc.search)
        ev = sc.problem.evaluate(r.x, refine="all")
        good += bool(ev.feasible[0]) and ev.f[0] <= _FREE_TARGET
        if best is None or ev.f[0] < best[1]:
            best = (r.x, ev.f[0])
    assert good >= 9
    assert validate(sc, best[0], keep_replay=False).passed


def test_a_budget_too_small_names_the_scenario_field(scenario):
    """The search names search.max_evaluations itself, so the CLI only prints the message."""
    from workcycle.optimizer.base.errors import InputError

    with pytest.raises(InputError) as e:
        optimize(scenario.problem, np.random.default_rng(0), "default", max_evaluations=30)
    assert e.value.field == "search.max_evaluations"
    assert str(e.value) == ("search.max_evaluations: the default search needs at least two swarms' "
                            "worth (40 for 20 particles), got 30")
    with pytest.raises(InputError) as e:
        optimize(scenario.problem, np.random.default_rng(0), "paper", search=scenario.search,
                 particles=200, max_evaluations=100)
    assert str(e.value) == ("search.max_evaluations: the paper's search evaluates its whole swarm of 200 "
                            "first, got a budget of 100")
    with pytest.raises(InputError) as e:
        optimize(scenario.problem, np.random.default_rng(0), "cma")
    assert str(e.value) == "algorithm: expected one of default, paper, got 'cma'"
