"""Wall time of write_recording (and optionally write_plots) for the default scenario's optimum.

Run: python benchmarks/bench_recording.py [--repeats N] [--plots]

Runs the default search on the paper's scenario (its time is printed but not part of the figure),
replays the optimum at the scenario's timestep (1 ms: a ~6 s cycle is ~6 000 samples), then
writes the recording of that replay, the search's full history and its candidate N times, and
prints the median and fastest wall time and the file size, and the one-off import of rerun.
`workcycle run` must take at most 5 s end to end, so the recording should take well under 1 s.
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from workcycle.optimizer.scenario.loader import load  # noqa: E402
from workcycle.optimizer.search.optimize import optimize  # noqa: E402
from workcycle.sim.validate.checks import validate  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--plots", action="store_true", help="also time write_plots")
    a = ap.parse_args()

    sc = load()
    t0 = time.perf_counter()
    result = optimize(sc.problem, np.random.default_rng(sc.seed), sc.search.algorithm, search=sc.search)
    t_search = time.perf_counter() - t0
    t0 = time.perf_counter()
    report = validate(sc, result.x)
    t_replay = time.perf_counter() - t0
    rep = report.replay
    ev = sc.problem.evaluate(result.x)
    candidates = [dict(index=1, x=result.x, f=float(ev.f[0]), cycle_time=float(ev.cycle_time[0]),
                       feasible=bool(ev.feasible[0]), passed=report.passed, reasons=list(report.reasons))]
    print(f"search {t_search:.2f} s ({len(result.history)} iterations, f {result.f:.2f}); "
          f"replay + validation {t_replay:.3f} s ({len(rep.time)} samples, t_k {rep.cycle_time:.3f} s, "
          f"step {rep.timestep * 1e3:g} ms, {'passed' if report.passed else 'FAILED'})")

    t0 = time.perf_counter()
    import rerun  # noqa: F401  (once per process; `workcycle run` counts it in its recording time)

    from workcycle.sim.recording.run import write_recording
    print(f"import rerun and sim.recording: {(time.perf_counter() - t0) * 1e3:.0f} ms (once per process)")

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "recording.rrd"
        walls = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            write_recording(path, sc, rep, result.history, candidates, recording_id="bench")
            walls.append(time.perf_counter() - t0)
        size = path.stat().st_size
        print(f"write_recording: median {statistics.median(walls) * 1e3:.0f} ms, fastest {min(walls) * 1e3:.0f} ms "
              f"over {a.repeats} runs; file {size / 1e6:.1f} MB")
        if a.plots:
            from workcycle.sim.outputs.plots import write_plots

            walls = []
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                write_plots(tmp, sc, rep, result.history)
                walls.append(time.perf_counter() - t0)
            print(f"write_plots: median {statistics.median(walls) * 1e3:.0f} ms, fastest {min(walls) * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
