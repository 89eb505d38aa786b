"""Scenario files: a work cycle described in TOML, validated field by field.

Every field has a type, a range, a unit and a default (the paper's scenario); the schema is
``FIELDS`` (:mod:`workcycle.optimizer.config.schema`). Any problem with a file raises
:class:`ScenarioError`, whose one-line message names the field and the reason.
"""

from __future__ import annotations

import dataclasses
import hashlib
import tomllib
import unicodedata
from pathlib import Path

import numpy as np

from workcycle.optimizer.arm.backend import Arm, closed_form, link_inertials
from workcycle.optimizer.arm.chain import JOINT_EFFECTS, Chain
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.base.errors import InputError, ScenarioError
from workcycle.optimizer.base.files import MAX_SCENARIO_BYTES, read_text
from workcycle.optimizer.base.values import one_line
from workcycle.optimizer.config.schema import (
    DERIVED,
    FIELDS,
    SEED_MAX,
    check_tables,
)
from workcycle.optimizer.config.settings import SearchSettings, UncertaintySettings, ValidationSettings
from workcycle.optimizer.problem.objective import Problem
from workcycle.optimizer.scenario.cell import RobotReader, file_options, fit_fields, read_arm, resolve_point
from workcycle.optimizer.scenario.cycle_fields import check_stops, cycle_problem, cycle_table, is_cycle
from workcycle.optimizer.scenario.gains import derive_gains
from workcycle.optimizer.scenario.placement import ORIGIN, is_origin, point_in_base
from workcycle.optimizer.scenario.spline_fields import is_spline, spline_fields, spline_problem
from workcycle.optimizer.scenario.toml_text import to_toml

__all__ = [
    "ASSETS",
    "DEFAULT_SCENARIO",
    "FINGERPRINT_SECTIONS",
    "FIELDS",
    "SEED_MAX",
    "RobotReader",
    "Scenario",
    "ScenarioError",
    "SearchSettings",
    "ValidationSettings",
    "load",
    "loads",
    "resolve_path",
    "resolved_with_mjcf",
    "fingerprint",
    "shipped_scenarios",
    "to_toml",
]

#: The shipped models and scenarios (the package workcycle.assets, the folder assets/).
ASSETS = Path(__file__).resolve().parents[2] / "assets"

#: The paper's scenario, shipped with the package.
DEFAULT_SCENARIO = ASSETS / "paper.toml"


#: The prefix of the sweep specs shipped beside the scenarios (``workcycle sweep``), which are
#: not scenarios themselves.
SWEEP_PREFIX = "sweep_"


def shipped_scenarios() -> dict[str, Path]:
    """The scenarios shipped in workcycle.assets, by name (the file name without .toml); the
    sweep specs there (SWEEP_PREFIX) are not among them."""
    return {p.stem: p for p in sorted(ASSETS.glob("*.toml")) if not p.stem.startswith(SWEEP_PREFIX)}


def resolve_path(path: str | Path | None) -> Path:
    """The file a scenario argument names.

    None is the paper's scenario. A bare name such as ``paper`` or ``free_shape`` (no folder,
    no suffix) that is not a file here names a shipped scenario (:func:`shipped_scenarios`).
    Anything else is a path, returned as given.
    """
    if path is None:
        return DEFAULT_SCENARIO
    p = Path(path)
    if not p.exists() and p.name == str(path) and not p.suffix:
        return shipped_scenarios().get(str(path), p)
    return p


#: Most integration samples one cycle may need (limits.cycle_time / objective.dt).
MAX_SAMPLES = 200_000
#: Most MuJoCo steps one replay may need ((2·cycle_time + settle_time) / validation.timestep).
MAX_STEPS = 5_000_000


@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    """A fully resolved scenario.

    Attributes:
      name, description, seed: from the file.
      problem: the optimisation problem (a SplineProblem for the spline).  search: its settings.
      validation: replay settings and thresholds.
      uncertainty: how a box of plants (problem.uncertainty) is replayed and judged.
      mjcf: the MJCF file the arm was read from, or None.
      site: the end-effector site of a chain's MJCF ("" for the 3R arm).
      source: the file read, or None for text.  resolved: every field's value, TOML-ready.
      points: "start" and "end" -> the task point as the file gave it (its TOML table: joints;
        point and near; or point, reach and elbow); resolved["task"] holds the joints solved.
      base: robot.base, (x, y, z, yaw) [m, rad]: where the arm stands in the world
        (:mod:`workcycle.optimizer.scenario.placement`).
      offset: robot.offset (3,) [m], the end effector's offset from robot.site in its frame.
      lock: robot.lock, (joint, value) pairs [rad or m] of joints off a chain's path.
    """

    name: str
    description: str
    seed: int
    problem: Problem  # or, for the spline, a SplineProblem (the same interface)
    search: SearchSettings
    validation: ValidationSettings
    uncertainty: UncertaintySettings
    mjcf: Path | None
    site: str
    source: Path | None
    resolved: dict
    points: dict = dataclasses.field(default_factory=dict)
    base: tuple[float, ...] = ORIGIN
    offset: tuple[float, ...] = (0.0, 0.0, 0.0)
    lock: tuple[tuple[str, float], ...] = ()


#: Longest scenario name [characters]; it becomes part of run folder names.
MAX_NAME = 64

#: Unicode categories a name must not hold: controls (C0, C1, DEL), format characters (such as
#: the bidirectional overrides, which reorder what a terminal shows) and line or paragraph
#: separators. Printed raw, they could rewrite the terminal or hide text.
_UNPRINTABLE = ("Cc", "Cf", "Zl", "Zp")
#: The smallest mass [kg] and principal inertia [kg·m²] a link of a plant may have: MuJoCo's
#: mjMINVAL (mjmodel.h), below which it refuses a moving body.
_LIGHTEST = 1e-15
#: The controls a description may hold (it is free text, possibly several lines).
_DESCRIPTION_CONTROLS = "\t\n\r"


def _check_text(name: str, description: str) -> None:
    """The name: at most MAX_NAME characters, all printable; the description: no controls but
    tabs and line breaks."""
    if len(name) > MAX_NAME:
        raise ScenarioError("name", f"at most {MAX_NAME} characters, got {len(name)}")
    for i, ch in enumerate(name):
        if unicodedata.category(ch) in _UNPRINTABLE:
            raise ScenarioError("name", f"must hold printable characters only, got {ch!r} at "
                                f"position {i + 1}")
    for i, ch in enumerate(description):
        if unicodedata.category(ch) == "Cc" and ch not in _DESCRIPTION_CONTROLS:
            raise ScenarioError("description", f"must not hold control characters, got {ch!r} at "
                                f"position {i + 1}")


def _name_of(source: Path | None) -> str:
    """The name of a scenario that gives none: its file's name without the suffix, shortened to
    MAX_NAME and with unprintable characters replaced; "scenario" for text without a file."""
    if source is None or not source.stem:
        return "scenario"
    return "".join("_" if unicodedata.category(ch) in _UNPRINTABLE else ch for ch in source.stem[:MAX_NAME])


def _check_sampling(t: dict) -> None:
    """The checks across fields that bound the work of one evaluation and one replay, and keep
    the problem well posed."""
    lim, mot, obj = t["limits"], t["motion"], t["objective"]
    if obj["dt"] > lim["cycle_time"]:
        raise ScenarioError("objective.dt", "must not exceed limits.cycle_time")
    if lim["cycle_time"] / obj["dt"] > MAX_SAMPLES:
        raise ScenarioError("objective.dt", f"{obj['dt']:g} s gives {lim['cycle_time'] / obj['dt']:.3g} "
                            f"samples over limits.cycle_time; at most {MAX_SAMPLES:,} are allowed")
    steps = (2 * lim["cycle_time"] + t["validation"]["settle_time"]) / t["validation"]["timestep"]
    if steps > MAX_STEPS:
        raise ScenarioError("validation.timestep", f"{t['validation']['timestep']:g} s gives up to "
                            f"{steps:.3g} steps; at most {MAX_STEPS:,} are allowed")
    if sum(obj["weights"]) <= 0:
        raise ScenarioError("objective.weights", "at least one weight must be positive")
    if any(a > b for a, b in zip(mot["t_accel_min"], mot["t_accel_max"], strict=True)):
        raise ScenarioError("motion.t_accel_min", "must not exceed motion.t_accel_max")
    for j, m in enumerate(mot["model"]):
        if m == "trapezoid" and mot["t_const"][j] <= 0 and mot["shape"] == "fixed":
            raise ScenarioError("motion.t_const", f"joint {j + 1} is a trapezoid, whose acceleration "
                                "time must be > 0")
    # The continuous peak check finds every torque peak from the samples only if a jerk phase
    # spans a few samples (workcycle.optimizer.problem.objective): dt <= t_a / 4 for every S-curve joint.
    shortest = [(mot["t_accel_min"] if mot["shape"] == "free" else mot["t_accel"])[j]
                for j, m in enumerate(mot["model"]) if m == "scurve"]
    shortest += [mot["t_const"][j] for j, m in enumerate(mot["model"])
                 if m == "trapezoid" and mot["shape"] == "fixed"]
    if shortest and obj["dt"] > min(shortest) / 4:
        raise ScenarioError("objective.dt", f"must be at most a quarter of the shortest ramp "
                            f"({min(shortest):g} s), so that no torque peak hides between samples; "
                            f"got {obj['dt']:g} s")


def _uncertainty(t: dict, arm: Arm) -> Uncertainty:
    """The box of plants of [uncertainty] (mass scales given in %)."""
    u = t["uncertainty"]
    try:
        box = Uncertainty(payload=u["payload"], mass_scale=np.array(u["mass_scale"]) / 100.0,
                          damping=u["damping"], friction=u["friction"], armature=u["armature"])
        if not box.empty:
            box.check(arm)
    except InputError as e:
        raise ScenarioError(f"uncertainty.{e.field}" if e.field in u else "uncertainty", e.reason) from None
    sizes = link_inertials(arm) if box.mass_scale.any() else None  # (n, 4) mass, principal inertias
    for i, s in enumerate(box.mass_scale):  # the box's lightest plant must be one a simulator accepts
        lightest = (1.0 - s) * sizes[i][sizes[i] > 0] if s else None
        if lightest is not None and lightest.size and lightest.min() <= _LIGHTEST:
            given = u["mass_scale"][i] if isinstance(u["mass_scale"], list) else u["mass_scale"]  # [%]
            raise ScenarioError("uncertainty.mass_scale", f"at {given!r} % link {i + 1}'s lightest plant has a mass "
                                f"or inertia of {lightest.min():.3g} (kg, kg·m²), not above {_LIGHTEST:g}")
    return box


def _problem(t: dict, arm: Arm, q_a: np.ndarray, q_b: np.ndarray) -> Problem:
    """The optimisation problem, checked to leave every moving joint time to arrive."""
    lim, mot, obj = t["limits"], t["motion"], t["objective"]
    if is_spline(mot["model"]):
        return spline_problem(t, arm, q_a, q_b, _uncertainty(t, arm))
    problem = Problem(
        arm=arm, q_start=q_a, q_end=q_b, t_accel=mot["t_accel"], t_const=mot["t_const"],
        v_max=lim["velocity"], torque_limit=lim["torque"], cycle_cap=lim["cycle_time"],
        weights=obj["weights"], dt=obj["dt"], torque_reserve=lim["torque_reserve"],
        motion=tuple(mot["model"]), shape_free=mot["shape"] == "free",
        t_accel_min=mot["t_accel_min"], t_accel_max=mot["t_accel_max"],
        t_const_max=mot["t_const_max"], max_jerk=mot["max_jerk"], uncertainty=_uncertainty(t, arm),
    )
    fastest = problem.fastest_motion()
    slow = np.flatnonzero((problem.path != 0) & (fastest > problem.cycle_cap))
    if slow.size:
        i = int(slow[0])
        raise ScenarioError(
            "limits.cycle_time", f"joint {i + 1} needs at least {fastest[i]:.4g} s at its velocity "
            f"limit, more than the cap of {problem.cycle_cap:g} s")
    return problem


def _resolved(t: dict, q_a: np.ndarray, q_b: np.ndarray, arm: Arm, mjcf: Path | None) -> dict:
    """The complete table of every field's value, top-level keys first, as TOML writes it."""
    resolved = spline_fields({s: dict(v) for s, v in t.items() if s and s != "cycle"})
    resolved.update(t[""])
    resolved["task"] = {"start": {"joints": [float(a) for a in q_a]},
                        "end": {"joints": [float(a) for a in q_b]}}
    if not closed_form(arm):  # a chain's numbers are its file's: the table names the file
        resolved["robot"] = {"mjcf": str(mjcf), "site": t["robot"]["site"], "payload": arm.payload,
                             "base": t["robot"]["base"]}
        for key, value in (("offset", t["robot"]["offset"]), ("lock", t["robot"]["lock"])):
            if any(value):  # the defaults left out, as before the fields existed
                resolved["robot"][key] = value
    else:  # a 3R arm's copy carries the arm's numbers, whatever file they were read from
        for key in ("mjcf", "site", "offset", "lock"):
            resolved["robot"].pop(key)
    if is_origin(t["robot"]["base"]):  # the default: left out, as before the field existed
        resolved["robot"].pop("base")
    return resolved


def resolved_with_mjcf(scenario: Scenario, mjcf: str) -> dict:
    """The resolved table with the arm named by an MJCF file instead of given by its numbers:
    what a run folder's scenario.toml holds when the arm came from an MJCF, so that reloading it
    reads the same model (its geometry too, which the numbers do not carry).

    mjcf is the path of the MJCF (a copy of scenario.mjcf) relative to the folder the TOML will
    be written to. The robot table keeps mjcf and payload only (the other robot fields cannot be
    given with robot.mjcf); reloaded, it gives the same resolved table and fingerprint.
    """
    if scenario.mjcf is None:
        raise InputError("robot.mjcf", f"scenario {scenario.name} does not read its arm from an MJCF")
    table = {s: (dict(v) if isinstance(v, dict) else v) for s, v in scenario.resolved.items()}
    robot = {"mjcf": mjcf}
    if not closed_form(scenario.problem.arm):
        for key in ("site", "offset", "lock"):
            if key in scenario.resolved["robot"]:
                robot[key] = scenario.resolved["robot"][key]
    robot["payload"] = scenario.resolved["robot"]["payload"]
    if "base" in scenario.resolved["robot"]:
        robot["base"] = scenario.resolved["robot"]["base"]
    table["robot"] = robot
    return table


def loads(text: str, source: Path | None = None, reader: RobotReader | None = None) -> Scenario:
    """Parse and validate a scenario from TOML text.

    Args:
      text: the TOML document.
      source: the file it came from; relative paths in it are taken from its folder.
      reader: reads an arm and its torque limits from an MJCF file and solves Cartesian points
        from ``near``; needed only when robot.mjcf or such a point is given. An MJCF's motor
        ranges are the torque limits, and a limits.torque that differs from them is an error.
    """
    where = source.name if source else "scenario"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(where, f"not valid TOML: {e}") from None
    except ValueError as e:  # an integer of more than 4300 digits
        raise ScenarioError(where, f"not valid TOML: {one_line(str(e))[:120]}") from None
    except RecursionError:  # arrays or tables nested thousands deep
        raise ScenarioError(where, "not valid TOML: nested too deeply") from None
    t, given = check_tables(data)
    _check_text(t[""]["name"], t[""]["description"])
    if not t[""]["name"]:  # a scenario is called by its file's name unless it names itself
        t[""]["name"] = _name_of(source)
    arm, mjcf = read_arm(t, given, source, reader)
    fit_fields(t, given, arm.n)
    site = t["robot"]["site"]
    base = tuple(t["robot"]["base"])  # Cartesian points are the world's: solved in the base frame
    options = file_options(t, given) if mjcf is not None else None
    if is_cycle(t):
        stops = check_stops(t["cycle"]["stops"], given)
        q_stops = [resolve_point(f"cycle.stops[{k}]", point_in_base(s["point"], base), arm, mjcf, site, True,
                                 reader, options) for k, s in enumerate(stops)]
        _check_sampling(t)
        problem = cycle_problem(t, arm, q_stops, stops, _problem)
        points, legs = {s["name"]: dict(s["point"]) for s in stops}, [(p.q_start, p.q_end) for p in problem.moves]
    else:
        q_a, q_b = (resolve_point(f"task.{k}", point_in_base(t["task"][k], base), arm, mjcf, site,
                                  ("task", k) in given, reader, options) for k in ("start", "end"))
        if np.array_equal(q_a, q_b):
            raise ScenarioError("task.end", "equals task.start, so there is no motion to optimise")
        _check_sampling(t)
        problem = _problem(t, arm, q_a, q_b)
        points = {k: dict(t["task"][k]) for k in ("start", "end")}
        legs = [(q_a, q_b)]
    val = t["validation"]
    if DERIVED in (val["kp"], val["kd"]):  # an arm the paper's gains do not fit
        val["kp"], val["kd"] = derive_gains(arm, *legs[0], val["timestep"],
                                            kp=None if val["kp"] == DERIVED else val["kp"],
                                            kd=None if val["kd"] == DERIVED else val["kd"], more=legs[1:])
    resolved = _resolved(t, *legs[0], arm, mjcf)
    if is_cycle(t):  # the stops in place of the task
        resolved = {**{k: v for k, v in resolved.items() if k != "task"}, "cycle": cycle_table(t, stops, q_stops)}
    return Scenario(
        name=t[""]["name"],
        description=t[""]["description"],
        seed=t[""]["seed"],
        problem=problem,
        search=SearchSettings(**t["search"]),
        validation=ValidationSettings(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in val.items()}),
        uncertainty=UncertaintySettings(**{k: t["uncertainty"][k] for k in ("plants", "max_tracking_error",
                                                                           "max_final_error")}),
        mjcf=mjcf,
        site=site,
        offset=tuple(t["robot"]["offset"]),
        lock=tuple(t["robot"]["lock"].items()),
        source=source,
        base=base,
        resolved=resolved,
        points=points,
    )


def load(path: str | Path | None = None, reader: RobotReader | None = None) -> Scenario:
    """Load a scenario file; None loads the paper's scenario, and a bare name a shipped one
    (:func:`resolve_path`). The file is read through the one file guard
    (:func:`workcycle.optimizer.base.files.read_text`)."""
    p = resolve_path(path)
    try:
        text = read_text(p, "scenario", MAX_SCENARIO_BYTES)
    except InputError as e:
        reason = e.reason
        if reason.startswith("no such file") and p.name == str(path) and not p.suffix:
            reason += f" (shipped scenarios: {', '.join(shipped_scenarios())})"
        raise ScenarioError(e.field, reason) from None
    return loads(text, source=p.resolve(), reader=reader)


#: The sections of the resolved table that a fingerprint covers: what defines the problem x
#: solves and how its replay is checked (and [uncertainty], when its box is not empty). The
#: name, description, seed and search settings say how an x was found or labelled, not what
#: it is a solution of.
FINGERPRINT_SECTIONS = ("robot", "task", "motion", "limits", "objective", "validation")


def _chain_digest(chain: Chain) -> str:
    """sha256 of a chain's numbers (all but the payload, which the robot table holds)."""
    h = hashlib.sha256()
    names = ("pos", "quat", "axis", "anchor", "mass", "com", "inertia", "gravity", "site")
    if chain.has_effects:  # a chain without them keeps the digest it had before they existed
        names += JOINT_EFFECTS
    for name in names:
        h.update(np.ascontiguousarray(getattr(chain, name), dtype="<f8").tobytes())
    return h.hexdigest()


def fingerprint(scenario: Scenario) -> str:
    """The fingerprint of a scenario's resolved problem: the sha256 (64 hex digits) of the
    canonical TOML (:func:`to_toml`) of its resolved sections FINGERPRINT_SECTIONS.

    Two scenarios with the same fingerprint pose the same optimisation problem (the same arm
    numbers, whether given in the file or read from an MJCF, the same task, motion, limits and
    cost) and check a replay with the same settings, whatever order the file gave them in, so
    an x found for one is a candidate of the other. A chain read from an MJCF is covered by the
    digest of its numbers. An MJCF's geometry beyond the arm's numbers (collision shapes) is not.
    """
    # Keys sorted, so that the order a file gives its fields in does not matter; robot.mjcf
    # (where the arm's numbers came from) left out, since the numbers themselves are in.
    sections = FINGERPRINT_SECTIONS + (() if scenario.problem.uncertainty.empty else ("uncertainty",))
    if "cycle" in scenario.resolved:  # a cycle's stops in place of the task
        sections = tuple(s for s in sections if s != "task") + ("cycle",)
    # (robot.base at the origin is not in the table: a scenario keeps the fingerprint it had
    # before the field existed, and its result files stay valid.)
    table = {s: {k: v for k, v in sorted(scenario.resolved[s].items()) if (s, k) != ("robot", "mjcf")}
             for s in sections}
    if not closed_form(scenario.problem.arm):  # the numbers of a chain read from its file
        table["robot"]["chain_sha256"] = _chain_digest(scenario.problem.arm)
    return hashlib.sha256(to_toml(table).encode("utf-8")).hexdigest()
