"""Benchmark: one torque-controlled replay of an 8 s cycle at 1 ms must take <= 0.2 s.

Run: .venv/bin/python benchmarks/bench_replay.py [--repeat N]

The cycle is the paper's x* with joint 3 started later so that t_k = 8.000 s (8001 samples,
8000 mj_step calls). The figure is the best of N replays of the whole `workcycle.sim.validate.replay.replay` call:
plan, model build, control loop, end-effector kinematics and the plant's inverse dynamics
along the plan. It also prints the cost of bare mj_step on the same model (holding the arm at A) for comparison,
and of the model build a replay starts with: for a plant not built before (a perturbed plant of
`workcycle validate --perturb`) and for one built before (every replay of the nominal plant).
Exit status 1 when the best replay exceeds the budget.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import mujoco
import numpy as np

from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.motion.profile import timing
from workcycle.optimizer.scenario.loader import load
from workcycle.sim.plant.model import build_model
from workcycle.sim.validate.replay import replay

BUDGET_S = 0.2  # one replay of an 8 s cycle at 1 ms (issue 4)
CYCLE_S = 8.0


def eight_second_cycle(sc) -> np.ndarray:
    pr = sc.problem
    x = PAPER_X.copy()
    tk = timing(x[None], pr.path, pr.t_accel, pr.t_const, pr.cycle_cap).cycle_time[0]
    x[5] += CYCLE_S - tk  # joint 3 ends last at x*: delay it until t_k = 8 s
    return x


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    sc = load()
    x = eight_second_cycle(sc)
    replay(sc, x)  # warm up (imports, first compile)
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        r = replay(sc, x)
        times.append(time.perf_counter() - t0)
    steps = r.steps

    m = build_model(sc.problem.arm, sc.problem.torque_limit, sc.validation.timestep)
    d = mujoco.MjData(m)
    d.qpos[:] = sc.problem.q_start
    d.ctrl[:] = r.tau_ff[0]  # hold the arm at A
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    bare = (time.perf_counter() - t0) / steps

    # The model build alone: new plants (a different damping each time) and the same plant again.
    pr, dt = sc.problem, sc.validation.timestep
    new, same = [], []
    for i in range(args.repeat * 10):
        t0 = time.perf_counter()
        build_model(pr.arm, pr.torque_limit, dt, damping=1e-9 * (i + 1))
        new.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        build_model(pr.arm, pr.torque_limit, dt)
        same.append(time.perf_counter() - t0)

    best = min(times)
    print(f"replay of a {r.cycle_time:.3f} s cycle at {sc.validation.timestep * 1e3:g} ms ({steps} steps, RK4): "
          f"best {best * 1e3:.1f} ms, median {statistics.median(times) * 1e3:.1f} ms over {args.repeat} runs "
          f"(budget {BUDGET_S * 1e3:.0f} ms)")
    print(f"  {best / steps * 1e6:.1f} µs per step in all; bare mj_step {bare * 1e6:.1f} µs per step")
    print(f"  model build: {min(new) * 1e3:.2f} ms for a new plant, {min(same) * 1e3:.2f} ms for one built before "
          f"(best of {len(new)})")
    return 0 if best <= BUDGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
