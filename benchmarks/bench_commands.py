"""Wall and CPU times of whole `workcycle` commands, as a user runs them (issue 23: `run` on the
paper at most 2 s warm, the UR5e's at most 3 s, `validate --result` at most 0.8 s, `--help` at
most 0.2 s).

Run: python benchmarks/bench_commands.py [--repeats 5] [WORKCYCLE ...]

Each WORKCYCLE is a `workcycle` executable (default: the one beside this Python), e.g. the
console scripts of two checkouts' venvs, to compare them. Every command runs once untimed per
executable first (compile caches warm, a result.json for validate), then the executables take
turns command by command, so that the load of a shared machine hits them alike. Prints min /
median / max of the wall times and the median CPU time (user + system) of each, and the load
average before and after.
"""

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _timed(cmd) -> tuple[float, float]:
    """(wall, CPU user + system) seconds of one process, which must succeed."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed ({p.returncode}): {p.stderr.strip()}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def _commands(exe: str, out: Path) -> dict[str, list]:
    result = next(out.glob("*paper*/result.json"))
    return {
        "--help": [exe, "--help"],
        "run paper": [exe, "run", "--out", str(out)],
        "run ur5e": [exe, "run", "ur5e", "--out", str(out)],
        "validate --result": [exe, "validate", "--result", str(result)],
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("workcycle", nargs="*", default=[str(Path(sys.executable).parent / "workcycle")])
    a = ap.parse_args()
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as tmp:
        cmds = {}
        for i, exe in enumerate(a.workcycle):
            out = Path(tmp) / str(i)
            _timed([exe, "run", "--out", str(out)])  # warms the caches, and a result for validate
            cmds[exe] = _commands(exe, out)
            for cmd in cmds[exe].values():
                _timed(cmd)
        times = {exe: {name: [] for name in cmds[exe]} for exe in a.workcycle}
        for _ in range(a.repeats):
            for name in cmds[a.workcycle[0]]:
                for exe in a.workcycle:
                    times[exe][name].append(_timed(cmds[exe][name]))
    for name in cmds[a.workcycle[0]]:
        for exe in a.workcycle:
            walls = sorted(t[0] for t in times[exe][name])
            cpu = sorted(t[1] for t in times[exe][name])[len(walls) // 2]
            print(f"{name:>18}  {exe}: wall min {walls[0]:.2f} / median {walls[len(walls) // 2]:.2f} / "
                  f"max {walls[-1]:.2f} s, CPU median {cpu:.2f} s")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
