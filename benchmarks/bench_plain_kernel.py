"""The paper-scale search against a plain compiled kernel, each as a whole process (issue 23:
the search's process should cost at most 0.6x the plain kernel's).

Run: python benchmarks/bench_plain_kernel.py [--repeats 5]

The plain kernel is what one would write first: numba, a loop over the particles (threaded, as
the project's kernel is), and per particle one loop over the samples t = i·dt, dt = 5 ms, of the
S-curve profile and the closed-form torque of the paper's arm, summing M_i²·dt (the rectangle
rule) and keeping the sampled peaks |M_i|. It imports numpy and numba only. It evaluates exactly
the 75 swarms of 500 particles that `workcycle optimize --algorithm paper --particles 500
--iterations 75` evaluates (recorded once in this process and handed over in an .npz file).

Both processes run with their compile caches warm (one untimed run of each first); then the
two alternate, back to back, so that the load of a shared machine hits both alike. The ratio
is that of the medians.
"""

import argparse
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

DT = 0.005  # the rectangle rule's step [s]


@numba.njit(inline="always", fastmath=True)
def phase(tau, v, ta, tz):
    t1 = 2.0 * ta + tz
    jerk = v / (ta * (ta + tz))
    tc = min(max(tau, 0.0), t1)
    u1 = max(tc - ta, 0.0)
    u2 = max(tc - ta - tz, 0.0)
    p = jerk * (tc ** 3 - u1 ** 3 - u2 ** 3) / 6.0 + v * max(tau - t1, 0.0)
    return p, jerk * (tc * tc - u1 * u1 - u2 * u2) * 0.5, jerk * (tc - u1 - u2)

@numba.njit(inline="always", fastmath=True)
def joint(t, t0, v, s, ta, tz):
    if v <= 0.0 or s == 0.0:  # a joint that never starts, or has nowhere to go
        return 0.0, 0.0, 0.0
    s_abs = abs(s)
    sgn = 1.0 if s > 0.0 else -1.0
    tau = t - t0
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= s_abs / v + 2.0 * ta + tz:
        return s, 0.0, 0.0
    p0, v0, a0 = phase(tau, v, ta, tz)
    p1, v1, a1 = phase(tau - s_abs / v, v, ta, tz)
    return sgn * (p0 - p1), sgn * (v0 - v1), sgn * (a0 - a1)

@numba.njit(parallel=True, fastmath=True, cache=True)
def swarm(x, qa, s, ta, tz, k, dt, horizon, out_p, out_peak):
    for ip in numba.prange(x.shape[0]):
        big_t = 0.0
        for j in range(3):
            if s[j] != 0.0:
                end = x[ip, 3 + j] + abs(s[j]) / x[ip, j] + 2.0 * ta[j] + tz[j] if x[ip, j] > 0.0 else math.inf
                big_t = max(big_t, end)
        big_t = min(big_t, horizon)  # a cycle that never ends is integrated up to the horizon
        p1 = p2 = p3 = 0.0
        m1 = m2 = m3 = 0.0
        for i in range(int(math.ceil(big_t / dt))):
            t = i * dt
            d1, qd1, qdd1 = joint(t, x[ip, 3], x[ip, 0], s[0], ta[0], tz[0])
            d2, qd2, qdd2 = joint(t, x[ip, 4], x[ip, 1], s[1], ta[1], tz[1])
            d3, qd3, qdd3 = joint(t, x[ip, 5], x[ip, 2], s[2], ta[2], tz[2])
            s2, c2 = math.sin(qa[1] + d2), math.cos(qa[1] + d2)
            s3, c3 = math.sin(qa[2] + d3), math.cos(qa[2] + d3)
            s23 = s2 * c3 + c2 * s3
            c23 = c2 * c3 - s2 * s3
            m11 = k[0] + k[1] * s2 * s2 + k[2] * s23 * s23 + 2.0 * k[3] * s2 * s23
            dm2 = 2.0 * (k[1] * s2 * c2 + k[2] * s23 * c23 + k[3] * (c2 * s23 + s2 * c23))
            dm3 = 2.0 * (k[2] * s23 * c23 + k[3] * s2 * c23)
            m23 = k[4] + k[3] * c3
            m22 = k[5] + k[4] + 2.0 * k[3] * c3
            g3 = -k[7] * s23
            g2 = -k[6] * s2 + g3
            t1 = m11 * qdd1 + (dm2 * qd2 + dm3 * qd3) * qd1
            t2 = (m22 * qdd2 + m23 * qdd3 - k[3] * s3 * (2.0 * qd2 * qd3 + qd3 * qd3)
                  - 0.5 * dm2 * qd1 * qd1 + g2)
            t3 = m23 * qdd2 + k[4] * qdd3 + k[3] * s3 * qd2 * qd2 - 0.5 * dm3 * qd1 * qd1 + g3
            p1 += t1 * t1 * dt
            p2 += t2 * t2 * dt
            p3 += t3 * t3 * dt
            m1 = max(m1, abs(t1))
            m2 = max(m2, abs(t2))
            m3 = max(m3, abs(t3))
        out_p[ip, 0], out_p[ip, 1], out_p[ip, 2] = p1, p2, p3
        out_peak[ip, 0], out_peak[ip, 1], out_peak[ip, 2] = m1, m2, m3


def _plain_main(path: str) -> None:
    """The plain kernel's process: load the swarms, evaluate each, print a checksum."""
    d = np.load(path)
    xs, total = d["xs"], 0.0
    out_p = np.empty((xs.shape[1], 3))
    out_peak = np.empty((xs.shape[1], 3))
    for x in xs:
        swarm(np.ascontiguousarray(x[:, :6]), d["qa"], d["s"], d["ta"], d["tz"], d["k"], DT,
              float(d["horizon"]), out_p, out_peak)
        total += float(np.sum(out_p @ d["w"]))
    print(f"{xs.shape[0]} swarms of {xs.shape[1]}: sum of f {total:.6g}")


def _record(path: Path) -> int:
    """Record the swarms the paper-scale search evaluates; returns how many."""
    import numpy as np

    from workcycle.optimizer.arm.dynamics import dynamics_coefficients
    from workcycle.optimizer.problem.objective import Problem
    from workcycle.optimizer.scenario.loader import load
    from workcycle.optimizer.search.optimize import optimize

    sc = load()
    pr = sc.problem
    seen = []
    original = Problem.evaluate

    def recording(self, x, refine="near-limit"):
        seen.append(np.array(x, dtype=float, ndmin=2))
        return original(self, x, refine)

    Problem.evaluate = recording
    try:
        optimize(pr, np.random.default_rng(sc.seed), "paper", particles=500, iterations=75, search=sc.search)
    finally:
        Problem.evaluate = original
    xs = np.array([x for x in seen if len(x) == 500])
    np.savez(path, xs=xs, qa=pr.q_start, s=pr.path, ta=pr.t_accel, tz=pr.t_const, k=dynamics_coefficients(pr.arm),
             w=pr.weights, horizon=pr.horizon)
    return len(xs)


def _wall(cmd) -> tuple[float, float]:
    """(wall, CPU user + system) seconds of one process."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--plain", help=argparse.SUPPRESS)  # the child process
    a = ap.parse_args()
    if a.plain:
        _plain_main(a.plain)
        return
    with tempfile.TemporaryDirectory() as tmp:
        npz = Path(tmp) / "swarms.npz"
        n = _record(npz)
        plain = [sys.executable, __file__, "--plain", str(npz)]
        search = [str(Path(sys.executable).parent / "workcycle"), "optimize", "--algorithm", "paper",
                  "--particles", "500", "--iterations", "75", "--json"]
        _wall(plain), _wall(search)  # warm both compile caches
        runs = {"plain": [], "search": []}
        for _ in range(a.repeats):
            runs["plain"].append(_wall(plain))
            runs["search"].append(_wall(search))
    print(f"{n} swarm evaluations of 500 particles, {a.repeats} processes of each, alternating")
    for i, what in enumerate(("wall", "CPU")):
        med = {}
        for k, v in runs.items():
            t = sorted(r[i] for r in v)
            med[k] = t[len(t) // 2]
            print(f"{what:>4} {k:>6}: min {t[0]:.2f} s, median {med[k]:.2f} s, max {t[-1]:.2f} s")
        ratios = sorted(s[i] / p[i] for s, p in zip(runs["search"], runs["plain"], strict=True))
        print(f"{what:>4} search / plain kernel: {med['search'] / med['plain']:.2f} "
              f"(pairwise {ratios[0]:.2f}-{ratios[-1]:.2f})")


if __name__ == "__main__":
    main()
