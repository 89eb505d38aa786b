"""`workcycle run` on the default scenario end to end (issue 5: at most 5 s of wall time with
the compile cache warm). Run: python benchmarks/bench_run.py [--repeats N]

Each repeat is a fresh process, as a user or CI runs it; the first one warms the compile
cache and is reported separately. Prints the wall time and the split the run reports itself.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def once(out: Path) -> tuple[float, dict]:
    env = dict(os.environ)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "workcycle.sim.app.cli", "run", "--out", str(out), "--json"],
                       capture_output=True, text=True, env=env, check=False)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"workcycle run failed ({r.returncode}): {r.stderr.strip()}")
    return wall, json.loads(r.stdout)["timings_s"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        wall, _ = once(Path(tmp) / "warm")
        print(f"first run (warms the compile cache): {wall:.2f} s")
        for i in range(a.repeats):
            wall, t = once(Path(tmp) / f"r{i}")
            rest = wall - t["total"]
            print(f"run {i + 1}: wall {wall:.2f} s = start-up and imports {rest:.2f} s + search "
                  f"{t['search']:.2f} s + validation {t['validation']:.2f} s + recording "
                  f"{t['recording']:.2f} s + writing "
                  f"{t['total'] - t['search'] - t['validation'] - t['recording'] - t['plots']:.2f} s")


if __name__ == "__main__":
    main()
