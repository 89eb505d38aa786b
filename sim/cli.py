"""The ``workcycle`` command line.

Exit status: 0 success (or a passing verdict), 1 a failing verdict, 2 bad input. Bad input gets
one line on stderr, ``workcycle: error: <field>: <reason>``, and no traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from optimizer.scenario import Scenario, ScenarioError

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad input from the command line; the message is one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        raise UsageError(message)


def load_scenario(path: str | None) -> Scenario:
    """Load a scenario, reading the arm from an MJCF when the file names one."""
    from optimizer import scenario

    def arm_from_mjcf(p: Path):
        from sim.model import params_from_mjcf

        return params_from_mjcf(p)

    return scenario.load(path, arm_from_mjcf=arm_from_mjcf)


def parse_x(text: str, option: str = "--x") -> np.ndarray:
    parts = text.split(",")
    if len(parts) != 6:
        raise UsageError(f"{option}: expected 6 comma-separated numbers v1,v2,v3,t1,t2,t3, got {len(parts)}")
    try:
        x = np.array([float(p) for p in parts])
    except ValueError:
        raise UsageError(f"{option}: not a number in {text!r}") from None
    if not np.all(np.isfinite(x)):
        raise UsageError(f"{option}: values must be finite, got {text!r}")
    return x


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(type(o))


def dumps(obj) -> str:
    return json.dumps(obj, default=_json_default, indent=2, allow_nan=False)


def _finite(v):
    return v if (isinstance(v, float) and math.isfinite(v)) or not isinstance(v, float) else None


# -- evaluate ---------------------------------------------------------------------------------
def evaluation_report(sc: Scenario, x: np.ndarray) -> dict:
    """Everything `workcycle evaluate` reports about one decision vector."""
    from optimizer.profile import timing

    pr = sc.problem
    ev = pr.evaluate(x, refine="all")
    tm = timing(x[None, :], pr.path, pr.t_accel, pr.t_const, pr.cycle_cap)
    return {
        "x": x,
        "f": float(ev.f[0]),
        "cycle_time": float(ev.cycle_time[0]),
        "P": ev.P[0],
        "peak_torque": ev.peak_torque[0],
        "peak_time": ev.peak_time[0],
        "sampled_peak_torque": ev.sampled_peak[0],
        "torque_limit": pr.torque_limit,
        "effective_torque_limit": pr.effective_torque_limit,
        "feasible": bool(ev.feasible[0]),
        "violations": ev.violations(0),
        "q_start": pr.q_start,
        "q_end": pr.q_end,
        "path": pr.path,
        "duration": tm.duration[0],
        "cruise_time": tm.cruise[0],
    }


def format_evaluation(sc: Scenario, r: dict) -> str:
    x = r["x"]
    lines = [
        f"scenario {sc.name}" + (f" ({sc.source})" if sc.source else ""),
        "joint   path s   v [rad/s]   start [s]   motion [s]   peak |M| / limit [N·m]      P_i",
    ]
    for i in range(3):
        lines.append(
            f"  {i + 1}   {r['path'][i]:+7.4f}   {x[i]:9.4f}   {x[3 + i]:9.4f}   {r['duration'][i]:10.4f}"
            f"   {r['peak_torque'][i]:9.4f} / {r['torque_limit'][i]:<8.4g}   {r['P'][i]:10.3f}"
        )
    lines.append(f"f = {r['f']:.3f}   t_k = {r['cycle_time']:.4f} s")
    if r["feasible"]:
        lines.append("verdict: feasible")
    else:
        viol = ", ".join(f"{k} by {v:.4g}" for k, v in r["violations"].items())
        lines.append(f"verdict: infeasible ({viol})")
    return "\n".join(lines)


def cmd_evaluate(args) -> int:
    sc = load_scenario(args.scenario)
    x = parse_x(args.x)
    r = evaluation_report(sc, x)
    print(dumps(r) if args.json else format_evaluation(sc, r))
    return EXIT_OK


# -- entry point ------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="workcycle", description="Optimise a 3R work cycle and prove it in MuJoCo.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    e = sub.add_parser("evaluate", help="evaluate one decision vector x on the analytic model")
    e.add_argument("scenario", nargs="?", help="scenario TOML (default: the paper's)")
    e.add_argument("--x", required=True, help="v1,v2,v3,t1,t2,t3 [rad/s, s]")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.set_defaults(func=cmd_evaluate)

    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args))
    except (UsageError, ScenarioError) as e:
        print(f"workcycle: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("workcycle: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
