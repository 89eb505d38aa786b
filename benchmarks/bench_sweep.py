"""`workcycle sweep` on 2 workers against the same points run serially (issue 22: at most 0.65x
the serial time), and the overhead per point over a plain run (at most 0.2 s).

Run: python benchmarks/bench_sweep.py [--points 16] [--rounds 1]

The points are the paper's scenario at 16 payloads from 1.0 to 2.5 kg, each a full run (default
search, replays, run folder). Each round runs, back to back in fresh folders, the serial sweep
(``--serial``: one process, numba's default threads) and the sweep on a LocalCluster of 2
single-threaded workers, each as a fresh ``workcycle sweep`` process as a user runs it; the
compile cache is warmed first. The overhead per point is the sweep's wall time less the time
the runs themselves report (``timings_s.total`` of each result.json) and the warm-up, per point:
on the serial sweep what the sweep adds to the runs (planning, records, renames, the table and
figures); on the cluster with 2 workers, (2 x wall − Σ run totals) / points, which adds the
workers' start and the scheduling. The machine's load (1-minute load average over its cores)
is printed before and after each sweep: the timings are only as good as the machine is quiet.
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _spec(folder: Path, points: int) -> Path:
    values = ", ".join(f"{1.0 + 1.5 * i / (points - 1):.4f}" for i in range(points))
    p = folder / "bench.toml"
    p.write_text(f'scenario = "paper"\nseed = 1\n[[axis]]\nfield = "robot.payload"\nvalues = [{values}]\n')
    return p


def _load() -> str:
    one = os.getloadavg()[0]
    return f"load {one:.1f} on {os.cpu_count()} cores"


def _sweep(spec: Path, out: Path, *args) -> tuple[float, float, float, str]:
    """(wall [s], warm-up [s], Σ run totals [s], stderr) of one sweep in a fresh process."""
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "workcycle.sim.app.entry", "sweep", str(spec), "--out", str(out),
                        "--no-plots", *args], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if r.returncode not in (0, 1):
        raise SystemExit(f"workcycle sweep failed ({r.returncode}): {r.stderr.strip()}")
    warm = float(re.search(r"kernels ready in ([\d.]+) s", r.stderr).group(1))
    totals = [json.loads(p.read_text())["timings_s"]["total"] for p in out.glob("*/runs/*/result.json")]
    return wall, warm, sum(totals), r.stderr


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=1)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        spec = _spec(tmp, a.points)
        subprocess.run([sys.executable, "-m", "workcycle.sim.app.entry", "run", "--out", str(tmp / "warm")],
                       capture_output=True, check=False)  # the compile cache, warm
        for k in range(a.rounds):
            print(f"round {k + 1}: {_load()}")
            s_wall, s_warm, s_runs, _ = _sweep(spec, tmp / f"serial{k}", "--serial")
            print(f"  serial:    {s_wall:7.2f} s for {a.points} points; runs {s_runs:.2f} s; "
                  f"overhead {(s_wall - s_warm - s_runs) / a.points:.3f} s per point (with start-up); {_load()}")
            d_wall, d_warm, d_runs, _ = _sweep(spec, tmp / f"dask{k}", "--workers", "2")
            print(f"  2 workers: {d_wall:7.2f} s; runs {d_runs:.2f} s; overhead "
                  f"{(2 * (d_wall - d_warm) - d_runs) / a.points:.3f} s per point-worker; {_load()}")
            print(f"  ratio 2 workers / serial: {d_wall / s_wall:.3f} (target <= 0.65)")


if __name__ == "__main__":
    main()
