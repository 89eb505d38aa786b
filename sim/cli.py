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

from workcycle.optimizer.scenario import SEED_MAX, Scenario, ScenarioError

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad input from the command line; the message is one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        raise UsageError(message)


def load_scenario(path: str | None) -> Scenario:
    """Load a scenario, reading the arm and its torque limits from an MJCF when it names one."""
    from workcycle.optimizer import scenario

    def arm_from_mjcf(p: Path):
        from workcycle.sim.mjcf import arm_from_mjcf

        return arm_from_mjcf(p)

    return scenario.load(path, arm_from_mjcf=arm_from_mjcf)


#: Help of every command's scenario argument.
SCENARIO_HELP = "scenario TOML, or the name of a shipped one (workcycle scenarios); default: paper"


def cmd_scenarios(args) -> int:
    """List the shipped scenarios: the names `workcycle run NAME` takes."""
    from workcycle.optimizer import scenario

    rows = []
    for name, path in scenario.shipped_scenarios().items():
        sc = load_scenario(str(path))
        rows.append({"name": name, "description": sc.description, "path": str(path)})
    if args.json:
        print(dumps(rows))
    else:
        width = max(len(r["name"]) for r in rows)
        for r in rows:
            print(f"{r['name']:<{width}}  {r['description']}")
        print(f"(files in {scenario.ASSETS}; `workcycle run NAME` runs one)")
    return EXIT_OK


#: How a decision vector is written on the command line, by its length.
X_FORMS = {6: "v1,v2,v3,t1,t2,t3", 12: "v1,v2,v3,t1,t2,t3,ta1,ta2,ta3,tz1,tz2,tz3"}


def parse_x(text: str, option: str = "--x", dim: int = 6) -> np.ndarray:
    """A decision vector of ``dim`` numbers from comma-separated text."""
    parts = text.split(",")
    if len(parts) != dim:
        raise UsageError(f"{option}: expected {dim} comma-separated numbers {X_FORMS[dim]}, got {len(parts)}")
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


# -- evaluate ---------------------------------------------------------------------------------
def evaluation_report(sc: Scenario, x: np.ndarray) -> dict:
    """Everything `workcycle evaluate` reports about one decision vector."""
    pr = sc.problem
    ev = pr.evaluate(x, refine="all")
    tm = pr.timing(x[None, :])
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
    lines.append(verdict_line(r))
    return "\n".join(lines)


def verdict_line(r: dict) -> str:
    """The analytic verdict of a report with keys feasible and violations."""
    if r["feasible"]:
        return "verdict: feasible"
    viol = ", ".join(f"{k} by {v:.4g}" for k, v in r["violations"].items())
    return f"verdict: infeasible ({viol})"


def cmd_evaluate(args) -> int:
    sc = load_scenario(args.scenario)
    x = parse_x(args.x, dim=sc.problem.dim)
    r = evaluation_report(sc, x)
    print(dumps(r) if args.json else format_evaluation(sc, r))
    return EXIT_OK


# -- optimize ---------------------------------------------------------------------------------
def _whole_number(minimum: int, maximum: int):
    """An argparse type: a whole number in [minimum, maximum] (argparse names the option)."""

    def parse(text):
        try:
            v = int(text) if len(text) <= 30 else None
        except ValueError:
            v = None
        if v is None:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text[:40]!r}")
        if v < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {v}")
        if v > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum:,}, got {v}")
        return v

    return parse


#: Seeds of numpy.random.default_rng, as the scenario's `seed` field takes them.
_seed = _whole_number(0, SEED_MAX)
_particles = _whole_number(2, 100_000)
_iterations = _whole_number(1, 1_000_000)


class Progress:
    """A one-line progress bar on stderr, drawn only on a terminal."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.last = max(total, 1), enabled, -1

    def __call__(self, log) -> None:
        if not self.enabled:
            return
        frac = min(log.evaluations / self.total, 1.0)
        pct = int(frac * 100)
        if pct == self.last:
            return
        self.last = pct
        bar = "#" * (pct // 4) + "." * (25 - pct // 4)
        state = "feasible" if log.best_feasible else "infeasible"
        sys.stderr.write(f"\r[{bar}] {pct:3d}%  best f {log.best_f:10.2f} ({state})")
        sys.stderr.flush()

    def close(self) -> None:
        """Erase the bar: the search may stop before its budget, and the summary follows."""
        if self.enabled and self.last >= 0:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


def run_search(sc: Scenario, seed: int, algorithm: str, particles=None, iterations=None,
               progress: bool = False):
    """Run the scenario's search; returns (PSOResult, wall seconds)."""
    import time

    from workcycle.optimizer.search import optimize

    budget = sc.search.max_evaluations
    if algorithm == "paper":
        budget = min(budget, (particles or sc.search.particles) * (iterations or sc.search.iterations))
    bar = Progress(budget, progress)
    t0 = time.perf_counter()
    try:
        try:
            res = optimize(sc.problem, np.random.default_rng(seed), algorithm, particles=particles,
                           iterations=iterations, search=sc.search, callback=bar)
        except ValueError as e:  # a budget too small for the swarm
            raise UsageError(f"search.{e}") from None
    finally:
        bar.close()
    return res, time.perf_counter() - t0


def optimization_report(sc: Scenario, res, seed: int, elapsed: float) -> dict:
    r = evaluation_report(sc, res.x)
    return {
        "x": res.x,
        "f": r["f"],
        "cycle_time": r["cycle_time"],
        "peak_torque": r["peak_torque"],
        "torque_limit": r["torque_limit"],
        "feasible": r["feasible"],
        "violations": r["violations"],
        "evaluations": res.evaluations,
        "iterations": res.iterations,
        "status": res.status.name.lower(),
        "stop_reason": res.status.message,
        "seed": seed,
        "algorithm": res.algorithm,
        "scenario": sc.name,
        "elapsed_s": elapsed,
        "history": [h.as_dict() for h in res.history],
    }


def format_optimization(sc: Scenario, rep: dict) -> str:
    x = rep["x"]
    lines = [
        f"scenario {sc.name}, algorithm {rep['algorithm']}, seed {rep['seed']}: "
        f"{rep['evaluations']} evaluations in {rep['elapsed_s']:.2f} s ({rep['stop_reason']})",
        "x = " + ",".join(f"{a:.6g}" for a in x) + f"   ({X_FORMS[len(x)]} [rad/s, s])",
        f"f = {rep['f']:.3f}   t_k = {rep['cycle_time']:.4f} s",
        "peak |M| / limit [N·m]: " + "   ".join(
            f"M{i + 1} {p:.4f} / {lim:g}" for i, (p, lim) in enumerate(zip(rep["peak_torque"], rep["torque_limit"]))),
        verdict_line(rep),
    ]
    return "\n".join(lines)


def cmd_optimize(args) -> int:
    sc = load_scenario(args.scenario)
    seed = sc.seed if args.seed is None else args.seed
    algorithm = args.algorithm or sc.search.algorithm
    res, elapsed = run_search(sc, seed, algorithm, args.particles, args.iterations,
                              progress=not args.json and sys.stderr.isatty())
    rep = optimization_report(sc, res, seed, elapsed)
    print(dumps(rep) if args.json else format_optimization(sc, rep))
    return EXIT_OK if rep["feasible"] else EXIT_FAIL


# -- regress and validate (the MuJoCo harness) ------------------------------------------------
def _amount(positive: bool = False, hi: float | None = None):
    """An argparse type: a finite number >= 0 (> 0 if positive, <= hi if given)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(v) or v < 0 or (positive and v == 0) or (hi is not None and v > hi):
            need = "> 0" if positive else ">= 0"
            need += f" and <= {hi:g}" if hi is not None else ""
            raise argparse.ArgumentTypeError(f"must be a finite number {need}, got {text!r}")
        return v

    return parse


def read_result_x(path: str, dim: int = 6) -> np.ndarray:
    """x from a JSON file with a key "x" (``workcycle optimize --json``, a run's result.json)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UsageError(f"--result: no such file {str(p)!r}") from None
    except IsADirectoryError:
        raise UsageError(f"--result: {str(p)!r} is a folder, not a file") from None
    except UnicodeDecodeError:
        raise UsageError(f"--result: {str(p)!r} is not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise UsageError(f"--result: {str(p)!r} is not JSON: {e.msg} at line {e.lineno}") from None
    except (RecursionError, ValueError):  # nesting too deep, or an integer too long to parse
        raise UsageError(f"--result: {str(p)!r} is not JSON this tool can read") from None
    except OSError as e:
        raise UsageError(f"--result: cannot read {str(p)!r}: {e.strerror}") from None
    if not isinstance(data, dict) or "x" not in data:
        raise UsageError(f"--result: {str(p)!r} has no key \"x\"")
    x = data["x"]

    def finite(v):
        try:
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        except OverflowError:  # an integer beyond float range
            return False

    if not isinstance(x, list) or len(x) != dim or not all(finite(v) for v in x):
        raise UsageError(f"--result: x in {str(p)!r} must be a list of {dim} finite numbers, "
                         f"got {str(x)[:80]}")
    return np.array(x, dtype=float)


def cmd_regress(args) -> int:
    from workcycle.sim.regress import default_x, regress
    from workcycle.sim.validation_text import format_regression

    sc = load_scenario(args.scenario)
    x = parse_x(args.x, dim=sc.problem.dim) if args.x is not None else default_x(sc)
    try:
        r = regress(sc, x, samples=args.samples, seed=args.seed, tolerance=args.tolerance,
                    mass_tolerance=args.mass_tolerance)
    except ValueError as e:
        raise UsageError(str(e)) from None
    print(dumps(r.to_dict()) if args.json else format_regression(r))
    return EXIT_OK if r.passed else EXIT_FAIL


def cmd_validate(args) -> int:
    from workcycle.sim.checks import validate
    from workcycle.sim.robustness import PerturbationRanges, robustness
    from workcycle.sim.validation_text import format_robustness, format_validation

    sc = load_scenario(args.scenario)
    x = (parse_x(args.x, dim=sc.problem.dim) if args.x is not None
         else read_result_x(args.result, sc.problem.dim))
    ranges = PerturbationRanges(payload=args.perturb_payload, damping=args.perturb_damping,
                                friction=args.perturb_friction, armature=args.perturb_armature)
    try:
        report = validate(sc, x, open_loop=args.open_loop, feedforward=args.feedforward)
        rb = (robustness(sc, x, args.perturb, seed=args.perturb_seed, ranges=ranges,
                         open_loop=args.open_loop, feedforward=args.feedforward) if args.perturb else None)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if args.json:
        out = report.to_dict()
        if rb is not None:
            out["perturbed"] = rb.to_dict()
        print(dumps(out))
    else:
        title = f"scenario {sc.name}" + (f" ({sc.source})" if sc.source else "")
        print(format_validation(report, title))
        if rb is not None:
            print(format_robustness(rb))
    ok = report.passed and (rb is None or rb.passed == rb.plants)
    return EXIT_OK if ok else EXIT_FAIL


def add_harness_commands(sub) -> None:
    """Register ``regress`` and ``validate``."""
    from workcycle.sim.regress import MASS_TOLERANCE, TORQUE_TOLERANCE

    r = sub.add_parser("regress", help="compare the analytic model with MuJoCo's dynamics",
                       description="Compare the analytic torque, bias, gravity and mass matrix with "
                                   "MuJoCo's on x's planned trajectory and on random states. Exit 0 "
                                   "within tolerance, 1 beyond it.")
    r.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    r.add_argument("--x", help="v1,v2,v3,t1,t2,t3 [rad/s, s] (default: the paper's x* where it fits the scenario, "
                        "else a synchronised motion)")
    r.add_argument("--samples", type=_whole_number(0, 1_000_000), default=1000,
                   help="random (q, qd, qdd) states, half on each elbow branch (default 1000)")
    r.add_argument("--seed", type=_seed, default=0, help="seed of the random states (default 0)")
    r.add_argument("--tolerance", type=_amount(positive=True), default=TORQUE_TOLERANCE,
                   help=f"largest torque difference accepted [N·m] (default {TORQUE_TOLERANCE:g})")
    r.add_argument("--mass-tolerance", type=_amount(positive=True), default=MASS_TOLERANCE,
                   help=f"largest mass-matrix difference accepted [kg·m²] (default {MASS_TOLERANCE:g})")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.set_defaults(func=cmd_regress)

    v = sub.add_parser("validate", help="replay a cycle under torque control in MuJoCo and check it",
                       description="Replay x in MuJoCo (feed-forward + PD, drives clamped at the torque "
                                   "limits) and check it against the scenario's [validation] thresholds. "
                                   "Exit 0 if it passes (and, with --perturb, every perturbed plant "
                                   "passes), 1 if not, 2 on bad input.")
    v.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    src = v.add_mutually_exclusive_group(required=True)
    src.add_argument("--x", help="v1,v2,v3,t1,t2,t3 [rad/s, s]")
    src.add_argument("--result", metavar="FILE", help='JSON file with a key "x" (optimize --json, result.json)')
    v.add_argument("--open-loop", action="store_true", help="feed-forward only, no PD (a diagnostic)")
    v.add_argument("--feedforward", choices=("midpoint", "step"), default="midpoint",
                   help="evaluate the analytic torque of each step at its midpoint (default) or at its start")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.add_argument("--perturb", type=_whole_number(0, 10_000), default=0, metavar="N",
                   help="also replay against N plants sampled around the model")
    v.add_argument("--perturb-seed", type=_seed, default=0, metavar="S",
                   help="seed of the sampled plants (default 0)")
    v.add_argument("--perturb-payload", type=_amount(hi=1.0), default=0.1, metavar="F",
                   help="payload mass within ±F of nominal (default 0.1, i.e. ±10%%)")
    v.add_argument("--perturb-damping", type=_amount(), default=0.1, metavar="B",
                   help="joint damping in [0, B] N·m·s/rad (default 0.1)")
    v.add_argument("--perturb-friction", type=_amount(), default=0.1, metavar="F",
                   help="joint dry friction in [0, F] N·m (default 0.1)")
    v.add_argument("--perturb-armature", type=_amount(), default=0.01, metavar="A",
                   help="rotor armature in [0, A] kg·m² (default 0.01)")
    v.set_defaults(func=cmd_validate)


# -- run --------------------------------------------------------------------------------------
def run_folder_job(args, job):
    """What every command that writes a run folder does first and last: check --out, load the
    scenario, choose the seed, then ``job(scenario, seed, out)``, turning its "--option: ..."
    ValueErrors into usage errors. Returns (scenario, job's result)."""
    if not args.out.strip():
        raise UsageError("--out: must name a folder")
    sc = load_scenario(args.scenario)
    seed = sc.seed if args.seed is None else args.seed
    try:
        return sc, job(sc, seed, Path(args.out))
    except ValueError as e:
        if str(e).startswith("--"):
            raise UsageError(str(e)) from None
        raise


def cmd_run(args) -> int:
    from workcycle.sim import pipeline

    def job(sc, seed, out):
        if args.plots:
            from workcycle.sim.plots import MISSING_MATPLOTLIB

            try:
                import matplotlib  # noqa: F401
            except ImportError:
                raise UsageError(MISSING_MATPLOTLIB) from None
        return pipeline.run(sc, seed, out, algorithm=args.algorithm, plots=args.plots,
                            progress=not args.json and sys.stderr.isatty())

    sc, r = run_folder_job(args, job)
    print(dumps(r.document) if args.json else pipeline.format_summary(sc, r))
    return EXIT_OK if r.chosen is not None else EXIT_FAIL


# -- entry point ------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="workcycle", description="Optimise a 3R work cycle and prove it in MuJoCo.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    e = sub.add_parser("evaluate", help="evaluate one decision vector x on the analytic model")
    e.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    e.add_argument("--x", required=True, help="v1,v2,v3,t1,t2,t3 [rad/s, s]")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.set_defaults(func=cmd_evaluate)

    o = sub.add_parser("optimize", help="search the best cycle on the analytic model")
    o.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    o.add_argument("--seed", type=_seed, help="seed of the search (default: the scenario's)")
    o.add_argument("--particles", type=_particles,
                   help="swarm size (the paper's search) or swarm size of each run (default search)")
    o.add_argument("--iterations", type=_iterations, help="iteration limit")
    o.add_argument("--algorithm", choices=("default", "paper"), help="search algorithm")
    o.add_argument("--json", action="store_true", help="print one JSON object")
    o.set_defaults(func=cmd_optimize)

    u = sub.add_parser("run", help="optimise, validate every candidate in MuJoCo, record, and "
                       "write a run folder (the main job)")
    u.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    u.add_argument("--seed", type=_seed, help="seed of the search (default: the scenario's)")
    u.add_argument("--out", default="runs", help="parent folder of the run folder (default: runs)")
    u.add_argument("--algorithm", choices=("default", "paper"), help="search algorithm")
    u.add_argument("--plots", action="store_true", help="also write PNG figures (needs workcycle[plots])")
    u.add_argument("--json", action="store_true", help="print result.json instead of the summary")
    u.set_defaults(func=cmd_run)

    s = sub.add_parser("scenarios", help="list the shipped scenarios (workcycle run NAME runs one)")
    s.add_argument("--json", action="store_true", help="print one JSON list")
    s.set_defaults(func=cmd_scenarios)

    add_harness_commands(sub)
    from workcycle.sim.pareto import add_command as add_pareto  # the cost-time front (issue 6)

    add_pareto(sub)
    return p


def _terminate(signum, frame):
    """SIGTERM (e.g. a cancelled CI job): remove any unfinished run folder and exit at once.

    Raising an exception here instead could be swallowed when the signal lands inside a
    callback from compiled code, and the run would go on.
    """
    import os

    from workcycle.sim.pipeline import remove_staging

    remove_staging()
    print("workcycle: terminated", file=sys.stderr, flush=True)
    os._exit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    import signal

    signal.signal(signal.SIGTERM, _terminate)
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
    except BrokenPipeError:  # the reader went away (e.g. `| head`)
        sys.stderr.close()
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    # Run the module's importable copy, so that the exception classes other modules raise
    # (they import sim.cli) are the ones main() catches.
    from workcycle.sim.cli import main as _main

    sys.exit(_main())
