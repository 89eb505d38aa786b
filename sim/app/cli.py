"""The ``workcycle`` command line: parsers, printing, and the mapping of outcomes to exit codes.

Nothing imports this module. The jobs it calls raise
:class:`~workcycle.optimizer.base.errors.InputError` for bad input, naming the field or argument;
only here are those names turned into flags (``x`` -> ``--x``).

Exit status:

* 0: success, or a passing verdict;
* 1: a failing verdict (no candidate validates, infeasible, beyond tolerance);
* 2: bad input: one line on stderr, ``workcycle: error: <field>: <reason>``, no traceback, and
  nothing written;
* 3: the environment failed: a file could not be written or did not read back (disk full,
  file-size limit, permission); one line naming the path and the reason, and no run folder;
* 70: a bug: an unexpected exception, shown with its traceback;
* 130: interrupted (Ctrl-C); 128 + N: terminated by signal N.
"""

from __future__ import annotations

import argparse
import errno
import os
import signal
import sys
import traceback
from pathlib import Path

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.search.pareto import POINTS
from workcycle.sim.analysis.robustness import PAYLOAD_SHARE, PerturbationRanges
from workcycle.sim.analysis.tolerances import MASS_TOLERANCE, RELATIVE_TOLERANCE, TORQUE_TOLERANCE
from workcycle.sim.app import help as helptext
from workcycle.sim.app import sweep_command, trajectory_command
from workcycle.sim.app.entry import caused_by_interrupt
from workcycle.sim.app.flags import UsageError, add_verdict_flags, field_type, flag_of, number
from workcycle.sim.app.help import X_UNITS
from workcycle.sim.app.lazy import lazy
from workcycle.sim.outputs.rundir import OutputError, remove_staging

jobs = lazy("workcycle.sim.jobs.commands")
pareto_job = lazy("workcycle.sim.jobs.pareto")
pipeline = lazy("workcycle.sim.jobs.pipeline")
text = lazy("workcycle.sim.outputs.text")
verdicts = lazy("workcycle.sim.outputs.verdicts")
jsonio = lazy("workcycle.sim.outputs.jsonio")

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_ENVIRONMENT, EXIT_BUG, EXIT_INTERRUPTED = 0, 1, 2, 3, 70, 130

#: Help of every command's scenario argument.
SCENARIO_HELP = "scenario TOML, or the name of a shipped one (workcycle scenarios); default: paper"
RESULT_SCENARIO = ", or with --result the scenario.toml of the result's run folder"
RESULT_HELP = ('JSON file with a key "x": a run\'s result.json (its folder\'s scenario.toml is the default '
               "scenario), or the output of optimize --json")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        raise UsageError(message)


def _say(line: str) -> None:
    """A line of progress on stderr (stdout stays the report, or JSON)."""
    print(f"workcycle: {line}", file=sys.stderr, flush=True)


def _ready(sc, kernel: bool = True) -> None:
    """Compile the scenario's kernel (without ``kernel``, only its dynamics) before the work
    starts, saying so when it compiles (the first run), so that no progress bar shows an ETA."""
    from workcycle.sim.jobs.warmup import warm_up

    warm_up(sc.problem, _say, kernel=kernel)


# -- the commands -----------------------------------------------------------------------------
def cmd_scenarios(args) -> int:
    """List the shipped scenarios: the names `workcycle run NAME` takes."""
    from workcycle.optimizer.scenario.loader import ASSETS, shipped_scenarios

    rows = [{"name": name, "description": jobs.load_scenario(path).description, "path": path}
            for name, path in shipped_scenarios().items()]
    if args.json:
        print(jsonio.dumps(rows))
    else:
        width = max(len(r["name"]) for r in rows)
        for r in rows:
            print(f"{r['name']:<{width}}  {r['description']}")
        print(f"(files in {ASSETS}; `workcycle run NAME` runs one)")
    return EXIT_OK


def cmd_evaluate(args) -> int:
    sc = jobs.load_scenario(args.scenario)
    x = jobs.parse_x(args.x, sc.problem.x_names)
    _ready(sc)
    r = jobs.evaluation_report(sc, x)
    print(jsonio.dumps(r) if args.json else text.format_evaluation(sc, r))
    return EXIT_OK


def cmd_optimize(args) -> int:
    sc = jobs.load_scenario(args.scenario)
    seed = sc.seed if args.seed is None else args.seed
    algorithm = args.algorithm or sc.search.algorithm
    _ready(sc)
    res, elapsed = jobs.run_search(sc, seed, algorithm, args.particles, args.iterations,
                                   progress=not args.json and sys.stderr.isatty())
    rep = jobs.optimization_report(sc, res, seed, elapsed)
    print(jsonio.dumps(rep) if args.json else text.format_optimization(sc, rep))
    return EXIT_OK if rep["feasible"] else EXIT_FAIL


def _result_scenario(args):
    """The scenario of a command with --result: the one named, else the run folder's own
    scenario.toml beside the result file (said on stderr), else the paper's."""
    if args.scenario is None and getattr(args, "result", None) is not None:
        beside = jobs.scenario_beside(args.result)
        if beside is not None:
            _say(f"scenario: {beside} (the result's run folder)")
            return jobs.load_scenario(beside)
    return jobs.load_scenario(args.scenario)


def _x_of(args, sc):
    """x from --x, or from --result (checked against the scenario's fingerprint unless
    --force); None when neither is given."""
    if args.x is not None:
        return jobs.parse_x(args.x, sc.problem.x_names)
    if args.result is None:
        return None
    x, made_for = jobs.read_result(args.result, sc.problem.dim)
    if not args.force:
        try:
            jobs.check_fingerprint(sc, made_for)
        except InputError as e:
            raise InputError(e.field, f"{e.reason}; --force replays it anyway") from None
    return x


def cmd_regress(args) -> int:
    from workcycle.sim.analysis.regress import default_x, regress
    from workcycle.sim.outputs.validation_text import format_regression

    verdicts.check_paths(junit=args.junit, summary=args.summary)  # before any work: nothing written on bad input
    sc = _result_scenario(args)
    x = _x_of(args, sc)
    x = default_x(sc) if x is None else x
    _ready(sc)
    r = regress(sc, x, samples=args.samples, seed=args.seed, tolerance=args.tolerance,
                mass_tolerance=args.mass_tolerance, relative_tolerance=args.relative_tolerance)
    verdicts.write("regress", r.to_dict(), sc.name, junit=args.junit, summary=args.summary)
    print(jsonio.dumps(r.to_dict()) if args.json else format_regression(r))
    return EXIT_OK if r.passed else EXIT_FAIL


def cmd_validate(args) -> int:
    from workcycle.sim.analysis.robustness import robustness, scenario_box
    from workcycle.sim.outputs.validation_text import format_robustness, format_validation
    from workcycle.sim.validate.checks import validate

    if args.trajectory is not None:  # an external trajectory instead of a cycle x
        return EXIT_OK if trajectory_command.validate(args) else EXIT_FAIL
    verdicts.check_paths(junit=args.junit, summary=args.summary)  # before any work: nothing written on bad input
    sc = _result_scenario(args)
    x = _x_of(args, sc)
    given = {k: getattr(args, f"perturb_{k}") for k in _RANGES if getattr(args, f"perturb_{k}") is not None}
    if given and args.perturb is None:  # a box that would not be replayed: refused, not ignored
        raise UsageError(f"argument --perturb-{next(iter(given))}: sets the box of --perturb N, which is not given "
                         "(--perturb 0 replays the box's vertices alone)")
    ranges = PerturbationRanges(**given) if given else None  # None: the scenario's [uncertainty] or the defaults
    if args.perturb is not None:
        scenario_box(sc, ranges)  # a box whose plants cannot exist is refused before any replay
    _ready(sc, kernel=False)  # a replay needs the arm's dynamics only
    report = validate(sc, x, open_loop=args.open_loop, feedforward=args.feedforward)
    rb = (robustness(sc, x, args.perturb, seed=args.perturb_seed, ranges=ranges,
                     open_loop=args.open_loop, feedforward=args.feedforward) if args.perturb is not None else None)
    out = report.to_dict()
    if rb is not None:
        out["perturbed"] = rb.to_dict()
    verdicts.write("validate", out, sc.name, junit=args.junit, summary=args.summary)
    if args.json:
        print(jsonio.dumps(out))
    else:
        print(format_validation(report, text.title(sc)))
        if rb is not None:
            print(format_robustness(rb))
    ok = report.passed and (rb is None or rb.passed == rb.plants)
    return EXIT_OK if ok else EXIT_FAIL


def _folder_job_args(args):
    """Check --out, load the scenario and choose the seed: what run and pareto do first."""
    if not args.out.strip():
        raise InputError("out", "must name a folder")
    sc = jobs.load_scenario(args.scenario)
    return sc, (sc.seed if args.seed is None else args.seed), Path(args.out)


def cmd_run(args) -> int:
    verdicts.check_paths(junit=args.junit, summary=args.summary)  # before any work: nothing written on bad input
    sc, seed, out = _folder_job_args(args)
    r = pipeline.run(sc, seed, out, algorithm=args.algorithm, plots=args.plots,
                     progress=not args.json and sys.stderr.isatty(), say=_say)
    verdicts.write("run", r.document, sc.name, junit=args.junit, summary=args.summary)
    print(jsonio.dumps(r.document) if args.json else text.format_run(sc, r))
    return EXIT_OK if r.chosen is not None else EXIT_FAIL


def cmd_pareto(args) -> int:
    sc, seed, out = _folder_job_args(args)
    beside = None if args.beside is None else lazy("workcycle.sim.outputs.front_beside").read_beside(args.beside)
    r = pareto_job.run(sc, seed, out, points=args.points, plots=args.plots,
                       progress=not args.json and sys.stderr.isatty(), say=_say, beside=beside)
    print(jsonio.dumps(r.document) if args.json else text.format_front(sc, r))
    return EXIT_OK if r.passed else EXIT_FAIL


def cmd_sweep(args) -> int:
    return EXIT_OK if sweep_command.run(args) else EXIT_FAIL


# -- the parsers ------------------------------------------------------------------------------
#: Seeds of numpy.random.default_rng, as the scenario's `seed` field takes them.
_seed = field_type("seed")
#: The box of validate --perturb: the [uncertainty] fields each range stands for.
_RANGES = ("payload", "damping", "friction", "armature")
# regress's tolerances: the largest torque limit (1e9 N·m) and inertia (1e6 kg·m²) the schema
# allows bound the absolute ones; a relative difference beyond 1 is as large as the value itself.
_TORQUE_MAX, _INERTIA_MAX, _RELATIVE_MAX = 1e9, 1e6, 1.0


def _add_harness_commands(sub) -> None:
    """Register ``regress`` and ``validate``."""
    r = sub.add_parser("regress", help="compare the analytic model with MuJoCo's dynamics",
                       **helptext.texts("regress"))
    r.add_argument("scenario", nargs="?", help=SCENARIO_HELP + RESULT_SCENARIO)
    rx = r.add_mutually_exclusive_group()
    rx.add_argument("--x", help=f"the cycle: {X_UNITS} (default: the paper's x* where it fits the scenario, "
                    "else a synchronised motion)")
    rx.add_argument("--result", metavar="FILE", help=RESULT_HELP)
    r.add_argument("--force", action="store_true",
                   help="take a --result made for another scenario (its fingerprint differs)")
    r.add_argument("--samples", type=number(0, 1_000_000, integer=True), default=1000,
                   help="random (q, qd, qdd) states, half on each elbow branch (default 1000)")
    r.add_argument("--seed", type=_seed, default=0, help="seed of the random states (default 0)")
    r.add_argument("--tolerance", type=number(0, _TORQUE_MAX, lo_open=True), default=TORQUE_TOLERANCE,
                   help=f"largest torque difference accepted [N·m] (default {TORQUE_TOLERANCE:g})")
    r.add_argument("--mass-tolerance", type=number(0, _INERTIA_MAX, lo_open=True), default=MASS_TOLERANCE,
                   help=f"largest mass-matrix difference accepted [kg·m²] (default {MASS_TOLERANCE:g})")
    r.add_argument("--relative-tolerance", type=number(0, _RELATIVE_MAX), default=RELATIVE_TOLERANCE,
                   help="where a joint's difference exceeds its absolute tolerance, the largest relative "
                        f"difference accepted (default {RELATIVE_TOLERANCE:g}; 0: absolute only)")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    add_verdict_flags(r)
    r.set_defaults(func=cmd_regress)

    v = sub.add_parser("validate", help="replay a cycle under torque control in MuJoCo and check it",
                       **helptext.texts("validate"))
    v.add_argument("scenario", nargs="?", help=SCENARIO_HELP + RESULT_SCENARIO)
    src = v.add_mutually_exclusive_group(required=True)
    src.add_argument("--x", help=f"the cycle: {X_UNITS}")
    src.add_argument("--result", metavar="FILE", help=RESULT_HELP)
    trajectory_command.add_source(src)
    v.add_argument("--force", action="store_true",
                   help="replay a --result made for another scenario (its fingerprint differs)")
    v.add_argument("--open-loop", action="store_true", help="feed-forward only, no PD (a diagnostic)")
    v.add_argument("--feedforward", choices=("midpoint", "step"), default="midpoint",
                   help="evaluate the analytic torque of each step at its midpoint (default) or at its start")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.add_argument("--perturb", type=field_type("uncertainty.plants"), default=None, metavar="N",
                   help="also replay on every vertex of the box of plants ([uncertainty], or the ranges "
                        "below) and on N random plants in it")
    v.add_argument("--perturb-seed", type=_seed, default=0, metavar="S",
                   help="seed of the sampled plants (default 0)")
    d = PerturbationRanges()
    v.add_argument("--perturb-payload", type=field_type("uncertainty.payload"), metavar="KG",
                   help=f"a box instead of [uncertainty] (with --perturb): payload within nominal ± KG kg "
                        f"(default: ±{100 * PAYLOAD_SHARE:g} %% of nominal)")  # %% : argparse formats help with %
    v.add_argument("--perturb-damping", type=field_type("uncertainty.damping"), metavar="B",
                   help=f"joint damping in [0, B] N·m·s/rad (default {d.damping:g})")
    v.add_argument("--perturb-friction", type=field_type("uncertainty.friction"), metavar="F",
                   help=f"joint dry friction in [0, F] N·m (default {d.friction:g})")
    v.add_argument("--perturb-armature", type=field_type("uncertainty.armature"), metavar="A",
                   help=f"rotor armature in [0, A] kg·m² (default {d.armature:g})")
    add_verdict_flags(v)
    v.set_defaults(func=cmd_validate)


def _add_pareto_command(sub) -> None:
    p = sub.add_parser(
        "pareto", help="sweep the cycle-time cap, build the cost-time front, validate every point",
        **helptext.texts("pareto"))
    p.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    p.add_argument("--points", type=number(2, 200, integer=True), default=POINTS,
                   help=f"number of caps swept, >= 2 (default {POINTS})")
    p.add_argument("--seed", type=_seed, help="seed of the searches (default: the scenario's)")
    p.add_argument("--out", default="runs", help="parent folder of the run folder (default: runs)")
    p.add_argument("--plots", action="store_true", help=f"also write front.png ({helptext.PLOTS_NEED})")
    p.add_argument("--beside", metavar="FRONT_JSON", help="with --plots: also draw this earlier pareto run's "
                   "front (its front.json or run folder) on the same axes")
    p.add_argument("--json", action="store_true", help="print front.json instead of the table")
    p.set_defaults(func=cmd_pareto)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="workcycle", description=helptext.description(), epilog=helptext.epilog(),
                formatter_class=helptext.Formatter)
    p.add_argument("--version", action="version", version=helptext.version())
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    e = sub.add_parser("evaluate", help="evaluate one decision vector x on the analytic model",
                       **helptext.texts("evaluate"))
    e.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    e.add_argument("--x", required=True, help=f"the cycle: {X_UNITS}")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.set_defaults(func=cmd_evaluate)

    o = sub.add_parser("optimize", help="search the best cycle on the analytic model", **helptext.texts("optimize"))
    o.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    o.add_argument("--seed", type=_seed, help="seed of the search (default: the scenario's)")
    o.add_argument("--particles", type=field_type("search.particles"), help=helptext.PARTICLES_HELP)
    o.add_argument("--iterations", type=field_type("search.iterations"), help=helptext.ITERATIONS_HELP)
    o.add_argument("--algorithm", choices=("default", "paper"), help=helptext.ALGORITHM_HELP)
    o.add_argument("--json", action="store_true", help="print one JSON object")
    o.set_defaults(func=cmd_optimize)

    u = sub.add_parser("run", help="optimise, validate every candidate in MuJoCo, record, and "
                       "write a run folder (the main job)", **helptext.texts("run"))
    u.add_argument("scenario", nargs="?", help=SCENARIO_HELP)
    u.add_argument("--seed", type=_seed, help="seed of the search (default: the scenario's)")
    u.add_argument("--out", default="runs", help="parent folder of the run folder (default: runs)")
    u.add_argument("--algorithm", choices=("default", "paper"), help=helptext.ALGORITHM_HELP)
    u.add_argument("--plots", action="store_true", help=f"also write PNG figures ({helptext.PLOTS_NEED})")
    u.add_argument("--json", action="store_true", help="print result.json instead of the summary")
    add_verdict_flags(u)
    u.set_defaults(func=cmd_run)

    s = sub.add_parser("scenarios", help="list the shipped scenarios (workcycle run NAME runs one)",
                       **helptext.texts("scenarios"))
    s.add_argument("--json", action="store_true", help="print one JSON list")
    s.set_defaults(func=cmd_scenarios)

    _add_harness_commands(sub)
    _add_pareto_command(sub)
    sweep_command.add_parser(sub, lambda lo, hi: number(lo, hi, integer=True), cmd_sweep)
    trajectory_command.add_export_parser(sub, lambda args: trajectory_command.export(args) or EXIT_OK)
    return p


# -- the entry point --------------------------------------------------------------------------
def _terminate(signum, frame):
    """SIGTERM (e.g. a cancelled CI job): remove any unfinished run folder and exit at once.

    Raising an exception here instead could be swallowed when the signal lands inside a
    callback from compiled code, and the run would go on.
    """
    remove_staging()
    print("workcycle: terminated", file=sys.stderr, flush=True)
    os._exit(128 + signum)


def _interrupted() -> int:
    """Ctrl-C: one line, and no staging folder left (even one made just before the interrupt)."""
    remove_staging()
    print("workcycle: interrupted", file=sys.stderr)
    return EXIT_INTERRUPTED


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGTERM, _terminate)
    parser = build_parser()
    args = None
    try:
        args = parser.parse_args(argv)
        return int(args.func(args))
    except UsageError as e:
        print(f"workcycle: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except InputError as e:
        print(f"workcycle: error: {flag_of(args, e.field)}: {e.reason}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return _interrupted()
    except BrokenPipeError:  # the reader went away (e.g. `| head`)
        sys.stderr.close()
        return EXIT_OK
    except OutputError as e:
        print(f"workcycle: error: {e.path}: {e.reason}", file=sys.stderr)
        return EXIT_ENVIRONMENT
    except OSError as e:  # a write failed: disk full, file-size limit, permission
        where = e.filename if e.filename is not None else "output"
        code = errno.errorcode.get(e.errno, str(e.errno)) if e.errno is not None else "?"
        print(f"workcycle: error: {where}: {e.strerror or e} ({code})", file=sys.stderr)
        return EXIT_ENVIRONMENT
    except Exception as e:
        if caused_by_interrupt(e):
            return _interrupted()
        # a bug: never reported as bad input
        traceback.print_exc()
        print("workcycle: internal error: the traceback above is a bug; please report it",
              file=sys.stderr)
        return EXIT_BUG


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
