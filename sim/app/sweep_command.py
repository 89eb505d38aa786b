"""The ``workcycle sweep`` command: its parser and its job's printing.

Only :func:`run` imports the sweep's job, and with it Dask: the other commands start without it.
"""

from __future__ import annotations

import re
import signal
import sys
from pathlib import Path

from workcycle.optimizer.base.errors import InputError

__all__ = ["add_parser", "run"]

#: What --scheduler takes: a Dask scheduler's address.
_ADDRESS = re.compile(r"(tcp|tls)://[^\s/:]+:\d{1,5}")


def add_parser(sub, whole_number, func) -> None:
    """Register ``sweep`` (``whole_number(lo, hi)``: the command line's argparse type)."""
    w = sub.add_parser(
        "sweep", help="run every point of a sweep spec (a grid, a sample, or files) as a run, on Dask",
        description="Expand SPEC (a base scenario and its axes) into points and run each as `workcycle run` "
                    "on Dask distributed: a LocalCluster of one single-threaded worker per core, or the "
                    "cluster of --scheduler. Finished points are kept and not run again. Writes "
                    "<out>/<name>-sweep-s<seed>/ with results.parquet, heatmap.png and sweep.rrd. Exit 0 if "
                    "every point ran and one passes, 1 if not, 2 on a bad spec.")
    w.add_argument("spec", help="the sweep's TOML file (README: Sweeps)")
    w.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="an existing Dask scheduler (default: a LocalCluster on this machine)")
    w.add_argument("--workers", type=whole_number(1, 1024),
                   help="worker processes of the LocalCluster (default: one per core)")
    w.add_argument("--serial", action="store_true", help="run the points one after another here, without Dask")
    w.add_argument("--out", default="runs", help="parent folder of the sweep's folder (default: runs)")
    w.add_argument("--no-plots", action="store_true", help="no heat map PNG")
    w.set_defaults(func=func)


def _progress(done, failed, left, rate, eta) -> None:
    print(f"sweep: {done} done, {failed} failed, {left} left, {rate:.3g} points/s, ETA "
          + ("-" if eta is None else f"{eta:.0f} s"), file=sys.stderr, flush=True)


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def run(args) -> bool:
    """Run the sweep of the parsed arguments and print its summary; True when every point ran
    and one passed.

    Raises:
      InputError: "out", "scheduler", or the spec's key or axis field.
    """
    from workcycle.optimizer.scenario.sweep_spec import load_spec
    from workcycle.sim.jobs import sweep as sweep_job
    from workcycle.sim.outputs.sweep_table import format_sweep

    if not args.out.strip():
        raise InputError("out", "must name a folder")
    if args.scheduler is not None and not _ADDRESS.fullmatch(args.scheduler):
        raise InputError("scheduler", f"expected tcp://HOST:PORT, got {args.scheduler[:60]!r}")
    if args.scheduler is not None and args.workers is not None:
        raise InputError("workers", "sizes the LocalCluster; an existing scheduler has its own workers")
    spec = load_spec(args.spec)
    # SIGTERM unwinds (SystemExit) instead of exiting at once, so that the cluster's worker
    # processes are shut down with it; the finished points are kept and the next sweep resumes.
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    r = sweep_job.sweep(spec, Path(args.out), scheduler=args.scheduler, workers=args.workers, serial=args.serial,
                        plots=not args.no_plots, progress=_progress, announce=_say)
    print(format_sweep(spec, r))
    return not r.errors and r.best is not None
