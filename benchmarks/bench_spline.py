"""The spline motion model over 10 seeds, each a whole `workcycle run` validated in MuJoCo
(issue 24). Run: python benchmarks/bench_spline.py [--seeds N] [--scenario spline spline_capped]

Prints, per scenario, every seed's f, t_k, verdict, wall and CPU time (user + system of the
run's process), then the median, worst and best f and the range of the times, against the
targets: f <= 2020 with t_k free and f <= 2063 with the cap at 4.4 s (5 % above the
optimal-control solutions, 1923.6 and about 1965).
"""

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {"spline": 2020.0, "spline_capped": 2063.0}
WORKCYCLE = Path(sys.executable).with_name("workcycle")


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def study(name: str, seeds: int, out: Path) -> None:
    rows = []
    for seed in range(1, seeds + 1):
        cpu0, t0 = _cpu(), time.perf_counter()
        p = subprocess.run([str(WORKCYCLE), "run", name, "--seed", str(seed), "--json", "--out", str(out)],
                           capture_output=True, text=True, check=False)
        wall, cpu = time.perf_counter() - t0, _cpu() - cpu0
        doc = json.loads(p.stdout)
        rows.append((seed, doc["f"], doc["cycle_time"], doc["passed"], wall, cpu))
        print(f"{name} seed {seed:2d}: f {doc['f']:9.2f}  t_k {doc['cycle_time']:.4f} s  "
              f"{'passed' if doc['passed'] else 'FAILED'}  wall {wall:5.1f} s  cpu {cpu:5.1f} s", flush=True)
    fs = [r[1] for r in rows]
    target = TARGETS.get(name)
    print(f"{name}: f median {statistics.median(fs):.2f}, worst {max(fs):.2f}, best {min(fs):.2f}"
          + (f" (target <= {target:g}: {sum(f <= target for f in fs)} of {len(fs)})" if target else "")
          + f"; {sum(r[3] for r in rows)} of {len(rows)} passed; wall {min(r[4] for r in rows):.1f}-"
          f"{max(r[4] for r in rows):.1f} s, cpu {min(r[5] for r in rows):.1f}-{max(r[5] for r in rows):.1f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--scenario", nargs="+", default=list(TARGETS))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.scenario:
            study(name, args.seeds, Path(tmp))


if __name__ == "__main__":
    main()
