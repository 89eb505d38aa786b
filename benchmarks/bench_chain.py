"""Cost per sample of the chain kernel on the UR5e against the 3R kernel on the paper's arm
(issue 12: at most 10x; a 6-joint RNEA needs about 10x the arithmetic of the 3R closed form).

Run: python benchmarks/bench_chain.py [repeats]
Both are 500-particle evaluations, measured in the same run, warm (a first call compiles or loads
the cache), alternately, each timed `repeats` times; the median is reported, of the wall time and
of the process's CPU time (all threads; steadier when other work shares the cores). Samples are counted
as the kernels take them: N + 1 per particle, N = 2·ceil(T / (2·dt)), T = min(t_k, horizon).
- 3R: the paper problem (`workcycle.optimizer.scenario.loader.load()`), x uniform in its bounds.
- UR5e: assets/ur5e.xml with a 3 kg payload, a pick-to-place move in which all six joints move
  (q_start, q_end below), S-curves with v_max = π rad/s, t_a = 0.05 s, t_z = 0.1 s, dt = 5 ms;
  v uniform in [0.5, π] rad/s, t uniform in [0, 2] s, horizon 8 s.
Refinement as Problem.evaluate's default: local maxima within REFINE_MARGIN of the limit.
"""

import sys
import time

import mujoco
import numba
import numpy as np

from workcycle.optimizer.arm.backend import kernel_plant
from workcycle.optimizer.arm.params import dynamics_coefficients
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.kernels import chain as chain_kernel
from workcycle.optimizer.kernels import closed_form
from workcycle.optimizer.motion.profile import SCURVE
from workcycle.optimizer.problem.objective import REFINE_MARGIN
from workcycle.optimizer.scenario.loader import ASSETS, load
from workcycle.sim.plant.chain_model import chain_from_model

P = 500
UR5E_START = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
UR5E_END = np.array([1.5, -1.0, 1.0, -2.0, -1.2, 0.8])
UR5E_LIMITS = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])  # N·m
UR5E_PAYLOAD = 3.0  # kg
UR5E_DT, UR5E_HORIZON = 0.005, 8.0  # s


def _samples(end, dt, horizon):
    big_t = np.minimum(end, horizon)
    return int(np.sum(2 * np.maximum(1, np.ceil(big_t / (2 * dt))) + 1))


def paper_case(rng):
    pr = load().problem
    lo, hi = pr.bounds()
    x = np.ascontiguousarray(lo + (hi - lo) * rng.random((P, 6)))
    ta, tz = (np.ascontiguousarray(a) for a in pr.shape_of(x))
    out = [np.empty((P, 3)) for _ in range(4)]
    plant = (dynamics_coefficients(pr.arm), np.zeros((0, 8)), np.zeros((3, 0)))
    args = (x, pr.q_start, pr.path, ta, tz, pr.models, plant, float(pr.dt), float(pr.horizon),
            (1 - REFINE_MARGIN) * pr.effective_torque_limit, *out)
    end = np.array([closed_form.cycle_end(x[i], pr.path, ta[i], tz[i], pr.models) for i in range(P)])
    return (lambda: closed_form.evaluate_swarm(*args)), _samples(end, pr.dt, pr.horizon)


def ur5e_case(rng):
    model = mujoco.MjModel.from_xml_path(str(ASSETS / "ur5e.xml"))
    arm = chain_from_model(model, "ee").replace(payload=UR5E_PAYLOAD)
    arrays = kernel_plant(arm, Uncertainty.none(arm.n), ())
    n = 6
    s = UR5E_END - UR5E_START
    x = np.ascontiguousarray(np.concatenate([rng.uniform(0.5, np.pi, (P, n)), rng.uniform(0.0, 2.0, (P, n))], axis=1))
    ta, tz = np.full((P, n), 0.05), np.full((P, n), 0.1)
    models = np.full(n, SCURVE, dtype=np.int64)
    out = [np.empty((P, n)) for _ in range(4)]
    args = (x, UR5E_START, s, ta, tz, models, arrays, UR5E_DT, UR5E_HORIZON, (1 - REFINE_MARGIN) * UR5E_LIMITS, *out)
    end = np.array([chain_kernel.cycle_end(x[i], s, ta[i], tz[i], models) for i in range(P)])
    return (lambda: chain_kernel.evaluate_swarm(*args)), _samples(end, UR5E_DT, UR5E_HORIZON)


def main(repeats: int = 30) -> None:
    rng = np.random.default_rng(0)
    cases = {"3R": paper_case(rng), "UR5e": ur5e_case(rng)}
    for run, _ in cases.values():
        run()  # compile, or load from the cache
    wall = {name: [] for name in cases}
    cpu = {name: [] for name in cases}
    for _ in range(repeats):
        for name, (run, _) in cases.items():
            t0, c0 = time.perf_counter(), time.process_time()
            run()
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(time.process_time() - c0)
    per_sample = {}
    for name, (_, samples) in cases.items():
        w, c = float(np.median(wall[name])), float(np.median(cpu[name]))
        per_sample[name] = (w / samples * 1e9, c / samples * 1e9)
        print(f"{name:5s}: {P} particles, {samples / P:.0f} samples per particle; median over {repeats} runs: "
              f"wall {w * 1e3:.2f} ms = {per_sample[name][0]:.2f} ns/sample, "
              f"CPU {c * 1e3:.2f} ms = {per_sample[name][1]:.2f} ns/sample")
    ratio = [u / r for u, r in zip(per_sample["UR5e"], per_sample["3R"], strict=True)]
    print(f"ratio UR5e/3R per sample: wall {ratio[0]:.2f}, CPU {ratio[1]:.2f} (threads: {numba.get_num_threads()})")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 30)
