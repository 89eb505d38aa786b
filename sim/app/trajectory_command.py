"""Trajectories in and out on the command line: ``workcycle validate --trajectory FILE`` and
``workcycle export RUN_FOLDER``; their flags, and their jobs' printing.

The jobs (:mod:`workcycle.sim.jobs.trajectory`) load on first use, so that ``workcycle --help``
stays quick.
"""

from __future__ import annotations

import sys

from workcycle.sim.app import help as helptext
from workcycle.sim.app.flags import UsageError, number
from workcycle.sim.app.lazy import lazy
from workcycle.sim.validate.bounds import RATE_RANGE

__all__ = ["add_export_parser", "add_source", "export", "validate"]

_job = lazy("workcycle.sim.jobs.trajectory")
_jsonio = lazy("workcycle.sim.outputs.jsonio")

#: validate's flags that are about a cycle x, not an external trajectory.
_X_ONLY = ("force", "perturb", "perturb_payload", "perturb_damping", "perturb_friction", "perturb_armature")

_COLUMNS = ("t [s], q1..qn [rad], optionally qd1..qdn [rad/s] and with them qdd1..qddn [rad/s²], "
            "tau1..taun [N·m] (compared with the plant's, not replayed) and payload [kg] (carried from each sample "
            "on; a [cycle] scenario needs it)")


def add_source(group) -> None:
    """Add --trajectory to validate's group of sources (--x, --result)."""
    group.add_argument("--trajectory", metavar="FILE",
                       help=f"an external joint trajectory to replay instead of a cycle x: a .csv or .parquet "
                            f"file with the columns {_COLUMNS} (README: Trajectories in and out)")


def add_export_parser(sub, func) -> None:
    """Register ``export``."""
    e = sub.add_parser("export", help="write a run's chosen cycle at a controller's rate (CSV or Parquet)",
                       **helptext.texts("export"))
    e.add_argument("run_folder", metavar="RUN_FOLDER", help="the run folder (its result.json and scenario.toml)")
    lo, hi = RATE_RANGE
    e.add_argument("--rate", type=number(lo, hi), required=True, metavar="HZ",
                   help=f"samples per second, {lo:g} to {hi:g} (e.g. 500 for a UR, 1000 for a Franka)")
    e.add_argument("--format", choices=("csv", "parquet"), default=None,
                   help="the file's format (default: --out's suffix, else csv)")
    e.add_argument("--out", metavar="FILE", help="the file to write, ending in .csv or .parquet (default: "
                   "<run folder's name>-<rate>hz.<format> in the current folder)")
    e.add_argument("--json", action="store_true", help="print what was written as one JSON object")
    e.set_defaults(func=func)


def _say(line: str) -> None:
    print(f"workcycle: {line}", file=sys.stderr, flush=True)


def _numbers(v, fmt: str = ".4f") -> str:
    return "(" + ", ".join(f"{x:{fmt}}" for x in v) + ")"


def _summary(info: dict) -> str:
    given = ", ".join({"q": "q", "qd": "q̇", "qdd": "q̈", "tau": "τ", "payload": "payload"}[g] for g in info["given"])
    lines = [f"trajectory {info['file']!r}: {info['samples']} samples over {info['duration']:.6g} s from "
             f"t = {info['start']:.6g} s ({given} given; {info['interpolation']} between them), "
             f"{info['replay_steps']} replay steps",
             f"required torque at the samples (mj_inverse): peaks {_numbers(info['peak_required_torque'])} N·m"]
    if info["max_torque_difference"] is not None:
        lines[-1] += f"; the file's τ differs from it by at most {info['max_torque_difference']:.3g} N·m"
    return "\n".join(lines)


def validate(args) -> bool:
    """``workcycle validate --trajectory``: replay the file on the scenario's plant, print the
    report (or JSON) and write the verdict files; True when it passes."""
    from workcycle.sim.jobs.commands import load_scenario
    from workcycle.sim.jobs.warmup import warm_up
    from workcycle.sim.outputs import text, verdicts
    from workcycle.sim.outputs.validation_text import format_validation

    for name in _X_ONLY:
        value = getattr(args, name)
        if value not in (None, False):
            flag = "--" + name.replace("_", "-")
            raise UsageError(f"argument {flag}: not allowed with --trajectory (it is about a cycle x; an external "
                             "trajectory is replayed on the scenario's own plant)")
    verdicts.check_paths(junit=args.junit, summary=args.summary)  # before any work: nothing written on bad input
    sc = load_scenario(args.scenario)
    warm_up(sc.problem, _say, kernel=False)  # the replay needs the arm's dynamics only
    report, info = _job.validate_trajectory(sc, args.trajectory, open_loop=args.open_loop,
                                            feedforward=args.feedforward)
    out = report.to_dict()
    out["trajectory"] = info
    verdicts.write("validate", out, sc.name, junit=args.junit, summary=args.summary)
    if args.json:
        print(_jsonio.dumps(out))
    else:
        print(format_validation(report, text.title(sc)).replace("\n", "\n" + _summary(info) + "\n", 1))
    return report.passed


def export(args) -> None:
    """``workcycle export``: write the file and say what was written."""
    r = _job.export(args.run_folder, args.rate, args.format, args.out, say=_say)
    if args.json:
        print(_jsonio.dumps(r))
    else:
        print(f"wrote {r['file']}: {r['samples']} samples at {r['rate']:g} Hz, t = 0 to {r['end']:.6g} s "
              f"(t_k = {r['cycle_time']:.6g} s), {r['format']}\n"
              f"columns t [s], q [rad], qd [rad/s], qdd [rad/s²], tau [N·m] (analytic); peak |tau| "
              f"{_numbers(r['peak_torque'])} N·m")
