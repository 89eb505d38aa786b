"""The command line's help: each command's description and its exit statuses, and the version.

The texts live here so that the parsers in :mod:`workcycle.sim.app.cli` stay short; every
number in them comes from the code that uses it.
"""

from __future__ import annotations

import argparse
import textwrap
from importlib import metadata

from workcycle.optimizer.config.schema import FIELDS
from workcycle.optimizer.search.restart_search import FREE_SHAPE_PARTICLES, DefaultSettings
from workcycle.sim.jobs.warmup import COMPILE_ESTIMATE_S

#: What --plots needs.
PLOTS_NEED = "needs matplotlib, the plots extra: README, Installing"

__all__ = ["PLOTS_NEED", "PROGRAM", "COMMANDS", "Formatter", "description", "epilog", "texts", "version",
           "PARTICLES_HELP", "ITERATIONS_HELP", "ALGORITHM_HELP", "X_UNITS", "FRONT_RULE"]

_SEARCH = {k: f.default for k, f in FIELDS["search"].items()}

#: The exit statuses every command shares (the README's table says the same).
_COMMON = ("  2   bad input: one line 'workcycle: error: <field or flag>: <reason>', nothing written\n"
           "  3   the environment failed (disk full, permission, a file that did not read back)\n"
           "  70  a bug: an unexpected exception, with its traceback\n"
           "  130 interrupted (Ctrl-C); 143 on SIGTERM")

#: Units of x, the decision vector, as every command takes it.
X_UNITS = ("v1..vn [rad/s] (each joint's peak velocity), t1..tn [s] (its start time); with a free "
           "shape also ta1..tan, tz1..tzn [s]: 2n numbers, 4n with a free shape")

#: The rule that keeps a cycle on the cost-time front (workcycle.optimizer.search.pareto).
FRONT_RULE = ("every feasible cycle any of the searches found that no other found is both no longer and no "
              "costlier than (the non-dominated set; its last point is the cheapest cycle found)")

ALGORITHM_HELP = ("'default': restarted small swarms with a CMA-ES polish, in coordinates where every point "
                  "keeps the velocity and timing limits; 'paper': the paper's PSO exactly "
                  f"(default: the scenario's search.algorithm, '{_SEARCH['algorithm']}')")
PARTICLES_HELP = (f"swarm size: of the paper's search (default: the scenario's search.particles, "
                  f"{_SEARCH['particles']}), or of each run of the default search (default "
                  f"{DefaultSettings().particles}, {FREE_SHAPE_PARTICLES} with a free shape)")
ITERATIONS_HELP = (f"iteration limit: of the paper's search (default: the scenario's search.iterations, "
                   f"{_SEARCH['iterations']}), or of the default search's swarm and polish generations "
                   f"together (default: none; search.max_evaluations, {_SEARCH['max_evaluations']}, "
                   "bounds both searches)")

PROGRAM = ("Optimise the work cycle of a serial robot arm (the paper's 3R arm, or any chain of hinge "
           "joints read from an MJCF) and prove each result in a torque-controlled MuJoCo replay. "
           "Units are SI: angles in rad, times in s, torques in N·m, the cost f in N²·m²·s. "
           "The first command that evaluates a cycle compiles the objective kernel once (about "
           f"{COMPILE_ESTIMATE_S['closed_form']} s for the 3R arm, {COMPILE_ESTIMATE_S['chain']} s for a chain; "
           "numba caches it) and says so.")

#: command -> (description, exit statuses particular to it).
COMMANDS = {
    "scenarios": ("List the shipped scenarios by name, with their descriptions; `workcycle run NAME` "
                  "runs one, and every command's SCENARIO may be such a name.",
                  "  0   listed"),
    "evaluate": ("Evaluate one decision vector x on the analytic model of the scenario: each joint's "
                 "path [rad], velocity [rad/s], start and motion times [s], continuous-time peak torque "
                 "against its limit [N·m], P_i = ∫M_i² dt [N²·m²·s], the cost f, the cycle time t_k [s] "
                 "and the constraints violated, with the amount of each. Cartesian task points are "
                 "shown with the joint angles solved for them. Nothing is simulated.",
                 "  0   evaluated, whether the cycle is feasible or not (the verdict is printed)"),
    "optimize": ("Search the cheapest feasible cycle on the analytic model alone (no replay, no run "
                 "folder): prints the best x, f, t_k, the peak torques and the verdict. A progress bar "
                 "follows the evaluations on a terminal.",
                 "  0   the best cycle found is feasible\n  1   it is not"),
    "run": ("The main job: optimise, replay every distinct candidate optimum in MuJoCo (feed-forward "
            "+ PD, drives clamped at the torque limits), choose the cheapest that passes the checks, "
            "record it for the Rerun viewer and write the run folder "
            "<out>/<timestamp>-<scenario>-s<seed>/ (the timestamp in UTC; scenario.toml, result.json, "
            "recording.rrd, and the PNG figures with --plots). With a box of plants ([uncertainty]) "
            "the chosen cycle must pass every plant of it too.",
            "  0   the chosen cycle validates\n  1   no candidate does (the reasons are listed)"),
    "validate": ("Replay one cycle in MuJoCo under torque control and check it against the scenario's "
                 "[validation] thresholds: warnings, the torque the plant needs [N·m], saturation, "
                 "tracking [rad], the final end-effector error [m], applied against analytic torque, "
                 "contacts. x comes from --x, or from --result: a run's result.json (whose run folder's "
                 "scenario.toml is used when no SCENARIO is given) or the JSON of optimize --json. Or, "
                 "with --trajectory, an external joint trajectory (CSV or Parquet: t, q1..qn, optionally "
                 "q̇ and q̈), interpolated to the plant's step, its feed-forward from mj_inverse.",
                 "  0   the cycle passes (and, with --perturb, so does every perturbed plant)\n"
                 "  1   it fails"),
    "export": ("Sample the chosen cycle of RUN_FOLDER (a run folder of `workcycle run`) at --rate from "
               "t = 0 to the first sample at or after t_k, and write t [s], q1..qn [rad], qd1..qdn "
               "[rad/s], qdd1..qddn [rad/s²] and the analytic torque tau1..taun [N·m] as CSV or Parquet. "
               "The run folder is never changed: the file goes to --out, by default "
               "<run folder's name>-<rate>hz.<format> in the current folder; an existing file is never "
               "overwritten, and the file is written whole or not at all.",
               "  0   written"),
    "regress": ("Compare the analytic model with MuJoCo's dynamics along a cycle's planned trajectory "
                "and on random states: the torque (mj_inverse), the bias and gravity forces [N·m] and "
                "the mass matrix (mj_fullM) [kg·m²], per joint, absolute and relative. The cycle is "
                "--x, or --result's (a run's result.json, with its run folder's scenario.toml when no "
                "SCENARIO is given), or else the paper's x* where it fits the scenario.",
                "  0   every difference within tolerance\n  1   beyond it"),
    "pareto": ("Sweep the cycle-time cap t^(k) from just above the shortest cycle the velocity limits "
               "allow to a little above the optimum's cycle time, optimise each cap, and keep the "
               f"cost-time front: {FRONT_RULE}. Every front point is replayed in MuJoCo, and the run "
               "folder <out>/<timestamp>-<scenario>-pareto-s<seed>/ (UTC) holds scenario.toml, front.json, "
               "recording.rrd and, with --plots, front.png. Times in s, f in N²·m²·s, df/dt_k in N²·m².",
               "  0   every front point validates\n  1   one does not, or no cap gave a feasible cycle"),
}


#: Width the descriptions are wrapped to [characters].
_WIDTH = 88


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Descriptions and epilogs as written here (wrapped by :func:`description`, the exit
    statuses one per line); the arguments' help wrapped by argparse."""


def description(command: str | None = None) -> str:
    """A command's description (None: the program's), wrapped."""
    return textwrap.fill(COMMANDS[command][0] if command else PROGRAM, _WIDTH)


def epilog(command: str | None = None) -> str:
    """The exit statuses of a command (None: of the program), as the help's epilog."""
    own = COMMANDS[command][1] if command else ("  0   success, or a passing verdict\n"
                                                "  1   a failing verdict (each command's --help says which)")
    return "exit status:\n" + own + "\n" + _COMMON


def texts(command: str) -> dict:
    """The description, exit statuses and formatter of a command's parser (keywords of
    ``add_parser``)."""
    return {"description": description(command), "epilog": epilog(command), "formatter_class": Formatter}


def version() -> str:
    """``workcycle X.Y.Z`` and the versions of the packages that decide its results."""
    def of(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"

    deps = ", ".join(f"{n} {of(n)}" for n in ("numpy", "numba", "mujoco", "rerun-sdk"))
    return f"workcycle {of('workcycle')} ({deps})"
