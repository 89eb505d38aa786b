"""Scenario files: a work cycle described in TOML, validated field by field.

Every field has a type, a range, a unit and a default (the paper's scenario); see
``FIELDS`` and ``assets/paper.toml``. Any problem with a file raises :class:`ScenarioError`
whose one-line message names the field and the reason.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .kinematics import UnreachableError, inverse_kinematics
from .objective import Problem
from .params import ArmParams
from .profile import MODELS

__all__ = ["ScenarioError", "Scenario", "SearchSettings", "ValidationSettings", "load", "loads",
           "FIELDS", "DEFAULT_SCENARIO", "ASSETS", "shipped_scenarios", "resolve_path",
           "to_toml"]

#: The shipped models and scenarios (the package workcycle.assets, the folder assets/).
ASSETS = Path(__file__).resolve().parent.parent / "assets"

#: The paper's scenario, shipped with the package.
DEFAULT_SCENARIO = ASSETS / "paper.toml"


def shipped_scenarios() -> dict[str, Path]:
    """The scenarios shipped in workcycle.assets, by name (the file name without .toml)."""
    return {p.stem: p for p in sorted(ASSETS.glob("*.toml"))}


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


#: Largest seed (2^63 − 1, the largest TOML integer).
SEED_MAX = 2**63 - 1
#: Largest scenario file read.
MAX_FILE_BYTES = 1 << 20
#: Most integration samples one cycle may need (limits.cycle_time / objective.dt).
MAX_SAMPLES = 200_000
#: Most MuJoCo steps one replay may need ((2·cycle_time + settle_time) / validation.timestep).
MAX_STEPS = 5_000_000


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the field and the reason."""


@dataclasses.dataclass(frozen=True)
class Field:
    kind: str  # float, int, bool, str, vec3 (scalar or 3 numbers), mat33, vec3s (exactly 3)
    default: Any
    unit: str = ""
    doc: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    allow_inf: bool = False


_PAPER = ArmParams()

#: section -> key -> Field. Defaults are the paper's scenario (spec §1-6).
FIELDS: dict[str, dict[str, Field]] = {
    "": {
        "name": Field("str", "paper", doc="scenario name, used in run folder names (at most 64 characters)"),
        "description": Field("str", "", doc="free text"),
        "seed": Field("int", 1, lo=0, hi=SEED_MAX, doc="seed of numpy.random.default_rng for the search"),
    },
    "robot": {
        "mjcf": Field("str", "", doc="MJCF file to read the arm from (relative to the scenario); "
                      "when set, the other robot fields except payload must be left out, and its motor "
                      "ranges are the torque limits"),
        "lengths": Field("vec3s", list(_PAPER.lengths), "m", "link lengths l1, l2, l3", lo=0, lo_open=True, hi=100.0),
        "masses": Field("vec3s", list(_PAPER.masses), "kg", "link masses m1, m2, m3", lo=0, lo_open=True, hi=1e6),
        "com": Field("vec3s", list(_PAPER.com), "m", "centre of mass of each link from its proximal joint", lo=0, hi=100.0),
        "inertia": Field("mat33", [list(r) for r in _PAPER.inertia], "kg·m²",
                         "inertia diagonals (Ixx, Iyy, Izz) of each link about its centre of mass; "
                         "z along the link, y along the joint axis", lo=0, lo_open=True, hi=1e6),
        "payload": Field("float", _PAPER.payload, "kg", "point mass at the end effector", lo=0, hi=1e6),
        "gravity": Field("float", _PAPER.gravity, "m/s²", "gravitational acceleration", lo=0, hi=100.0),
    },
    "task": {
        "start": Field("point", {"joints": [-0.266, -0.607, -1.928]}, "rad or m",
                       "point A: {joints = [φ1, φ2, φ3]} or {point = [x, y, z], reach = ±1, elbow = ±1}"),
        "end": Field("point", {"joints": [1.004, 0.507, 1.676]}, "rad or m", "point B, as start"),
    },
    "motion": {
        "model": Field("models", "scurve", doc="motion model, one for all joints or one per joint: "
                       + ", ".join(MODELS), choices=MODELS),
        "t_accel": Field("vec3", 0.05, "s", "jerk time t_a per joint (S-curve)", lo=0, lo_open=True, hi=10.0),
        "t_const": Field("vec3", 0.1, "s", "constant-acceleration time t_z per joint (S-curve; "
                         "the acceleration time of a trapezoid)", lo=0, hi=10.0),
        "shape": Field("str", "fixed", doc="'fixed': t_a, t_z as given; 'free': t_a, t_z of each "
                       "joint are decision variables too (x of 12)", choices=("fixed", "free")),
        "t_accel_min": Field("vec3", 0.02, "s", "smallest free t_a (a jerk bound)", lo=0, lo_open=True,
                             hi=10.0),
        "t_accel_max": Field("vec3", 0.5, "s", "largest free t_a", lo=0, lo_open=True, hi=10.0),
        "t_const_max": Field("vec3", 1.0, "s", "largest free t_z", lo=0, lo_open=True, hi=10.0),
        "max_jerk": Field("vec3", math.inf, "rad/s³", "jerk limit of a free shape (inf: none)",
                          lo=0, lo_open=True, allow_inf=True),
    },
    "limits": {
        "velocity": Field("vec3", 1.15, "rad/s", "v_max per joint", lo=0, lo_open=True, hi=1e3),
        "torque": Field("vec3", [10.0, 50.0, 30.0], "N·m", "M_max per joint", lo=0, lo_open=True, hi=1e9),
        "cycle_time": Field("float", 10.0, "s", "cycle-time cap t^(k)", lo=0, lo_open=True, hi=600.0),
        "torque_reserve": Field("float", 0.0, "", "fraction of each torque limit held back from "
                                "the search, as headroom for feedback and model mismatch",
                                lo=0, hi=1, hi_open=True),
    },
    "objective": {
        "weights": Field("vec3", [0.1, 0.6, 0.3], "", "weights w_i of the cost", lo=0, hi=1e6),
        "dt": Field("float", 0.005, "s", "largest integration step; at most a quarter of the smallest "
                     "S-curve t_a, so that no torque peak hides between samples", lo=1e-4, hi=0.05),
    },
    "search": {
        "algorithm": Field("str", "default", doc="'default' or 'paper'", choices=("default", "paper")),
        "particles": Field("int", 500, doc="swarm size of the paper's search", lo=2, hi=100_000),
        "iterations": Field("int", 75, doc="iterations of the paper's search", lo=1, hi=1_000_000),
        "max_evaluations": Field("int", 37_500, doc="evaluation budget of either search", lo=100, hi=10_000_000),
        "topology": Field("str", "global", doc="'global' or 'ring' (local best, paper only)",
                          choices=("global", "ring")),
        "chi": Field("float", 0.8, doc="constriction factor χ (paper's search)", lo=0, lo_open=True),
        "inertia": Field("float", 0.6, doc="inertia weight w (paper's search)", lo=0),
        "c1": Field("float", 2.1, doc="cognitive coefficient (paper's search)", lo=0),
        "c2": Field("float", 2.0, doc="social coefficient (paper's search)", lo=0),
        "alpha": Field("float", 100.0, doc="penalty factor α (paper's search)", lo=0),
        "step_velocity": Field("float", 0.1, "rad/s", "V_max of the three velocities (paper's search)",
                               lo=0, lo_open=True),
        "step_time": Field("float", 0.5, "s", "V_max of the three start times (paper's search)",
                           lo=0, lo_open=True),
    },
    "validation": {
        "timestep": Field("float", 0.001, "s", "MuJoCo time step", lo=1e-5, hi=0.01),
        "kp": Field("vec3", [400.0, 2500.0, 1500.0], "N·m/rad", "PD position gains", lo=0, hi=1e9),
        "kd": Field("vec3", [40.0, 100.0, 80.0], "N·m·s/rad", "PD velocity gains", lo=0, hi=1e9),
        "max_tracking_error": Field("float", 1e-3, "rad", "largest joint tracking error allowed", lo=0),
        "max_final_error": Field("float", 1e-3, "m", "largest end-effector error at t_k", lo=0),
        "saturation_tolerance": Field("float", 0.05, "N·m",
                                      "largest commanded excess over a limit that the drive may clip", lo=0),
        "max_torque_deviation": Field("float", 0.5, "N·m",
                                      "largest applied minus analytic torque allowed", lo=0),
        "fail_on_contact": Field("bool", False, doc="fail when the arm touches the floor or itself"),
        "settle_time": Field("float", 0.0, "s", "time simulated after t_k", lo=0, hi=60.0),
    },
}


@dataclasses.dataclass(frozen=True)
class SearchSettings:
    algorithm: str
    particles: int
    iterations: int
    max_evaluations: int
    topology: str
    chi: float
    inertia: float
    c1: float
    c2: float
    alpha: float
    step_velocity: float
    step_time: float


@dataclasses.dataclass(frozen=True)
class ValidationSettings:
    timestep: float
    kp: tuple[float, float, float]
    kd: tuple[float, float, float]
    max_tracking_error: float
    max_final_error: float
    saturation_tolerance: float
    max_torque_deviation: float
    fail_on_contact: bool
    settle_time: float


@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    """A fully resolved scenario.

    Attributes:
      name, description, seed: from the file.
      problem: the optimisation problem (arm, points, motion, limits, weights, dt).
      search: PSO settings.  validation: replay settings and thresholds.
      mjcf: the MJCF file the arm was read from, or None.
      source: the file read, or None for text.
      resolved: the complete table of every field's value, as a TOML-ready dict.
    """

    name: str
    description: str
    seed: int
    problem: Problem
    search: SearchSettings
    validation: ValidationSettings
    mjcf: Path | None
    source: Path | None
    resolved: dict


def _where(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def _number(where: str, value, f: Field, integer=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: expected a number, got {type(value).__name__} {value!r}")
    if integer and not isinstance(value, int):
        raise ScenarioError(f"{where}: expected an integer, got {value!r}")
    if math.isnan(value) or (not f.allow_inf and not math.isfinite(value)):
        raise ScenarioError(f"{where}: must be finite, got {value!r}")
    if f.lo is not None and (value < f.lo or (f.lo_open and value == f.lo)):
        op = ">" if f.lo_open else ">="
        raise ScenarioError(f"{where}: must be {op} {f.lo:g}, got {value!r}")
    if f.hi is not None and (value > f.hi or (f.hi_open and value == f.hi)):
        op = "<" if f.hi_open else "<="
        raise ScenarioError(f"{where}: must be {op} {f.hi:g}, got {value!r}")
    return value


def _numbers(where: str, value, f: Field, n: int) -> list[float]:
    if not isinstance(value, list) or len(value) != n:
        raise ScenarioError(f"{where}: expected a list of {n} numbers, got {value!r}")
    return [float(_number(f"{where}[{i}]", v, f)) for i, v in enumerate(value)]


def _point(where: str, value) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: expected a table {{joints = [...]}} or {{point = [...], reach, elbow}}")
    keys = set(value)
    any_f = Field("float", 0, lo=-1000.0, hi=1000.0)
    if keys == {"joints"}:
        return {"joints": _numbers(f"{where}.joints", value["joints"], any_f, 3)}
    if keys == {"point", "reach", "elbow"}:
        out = {"point": _numbers(f"{where}.point", value["point"], any_f, 3)}
        for k in ("reach", "elbow"):
            v = value[k]
            if isinstance(v, bool) or v not in (1, -1):
                raise ScenarioError(f"{where}.{k}: must be 1 or -1, got {v!r}")
            out[k] = int(v)
        return out
    unknown = sorted(keys - {"joints", "point", "reach", "elbow"})
    if unknown:
        raise ScenarioError(f"{where}.{unknown[0]}: unknown key")
    raise ScenarioError(f"{where}: give either joints, or point with reach and elbow")


def _check(where: str, value, f: Field):
    if f.kind == "float":
        return float(_number(where, value, f))
    if f.kind == "int":
        return int(_number(where, value, f, integer=True))
    if f.kind == "bool":
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: expected true or false, got {value!r}")
        return value
    if f.kind == "str":
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: expected a string, got {value!r}")
        if f.choices and value not in f.choices:
            raise ScenarioError(f"{where}: must be one of {', '.join(f.choices)}, got {value!r}")
        return value
    if f.kind == "vec3":
        if isinstance(value, list):
            return _numbers(where, value, f, 3)
        return [float(_number(where, value, f))] * 3
    if f.kind == "vec3s":
        return _numbers(where, value, f, 3)
    if f.kind == "mat33":
        if not isinstance(value, list) or len(value) != 3:
            raise ScenarioError(f"{where}: expected 3 rows of 3 numbers, got {value!r}")
        return [_numbers(f"{where}[{i}]", row, f, 3) for i, row in enumerate(value)]
    if f.kind == "point":
        return _point(where, value)
    if f.kind == "models":
        names = [value] * 3 if isinstance(value, str) else value
        if not isinstance(names, list) or len(names) != 3 or not all(isinstance(n, str) for n in names):
            raise ScenarioError(f"{where}: expected a model name or a list of 3, got {value!r}")
        for n in names:
            if n not in f.choices:
                raise ScenarioError(f"{where}: must be one of {', '.join(f.choices)}, got {n!r}")
        return list(names)
    raise AssertionError(f.kind)


def _resolve_tables(data: dict) -> tuple[dict, set[tuple[str, str]]]:
    """Check every field; return section -> key -> value with defaults, and the keys given."""
    given: set[tuple[str, str]] = set()
    out: dict[str, dict] = {s: {} for s in FIELDS}
    for key, value in data.items():
        if key in FIELDS and key != "":
            if not isinstance(value, dict):
                raise ScenarioError(f"{key}: expected a table [{key}], got {value!r}")
            for sub, subval in value.items():
                if sub not in FIELDS[key]:
                    raise ScenarioError(f"{key}.{sub}: unknown key")
                out[key][sub] = _check(f"{key}.{sub}", subval, FIELDS[key][sub])
                given.add((key, sub))
        elif key in FIELDS[""]:
            out[""][key] = _check(key, value, FIELDS[""][key])
            given.add(("", key))
        else:
            raise ScenarioError(f"{key}: unknown key")
    for section, fields in FIELDS.items():
        for key, f in fields.items():
            if key not in out[section]:
                out[section][key] = _check(_where(section, key), f.default, f) if f.kind != "point" else f.default
    return out, given


def _resolve_point(where: str, spec: dict, arm: ArmParams) -> np.ndarray:
    if "joints" in spec:
        return np.array(spec["joints"], dtype=float)
    try:
        return inverse_kinematics(spec["point"], spec["reach"], spec["elbow"], arm, name=where)
    except UnreachableError as e:
        raise ScenarioError(str(e)) from None


#: Reads an MJCF file: returns the arm and its motors' torque limits (3,) [N·m].
ArmLoader = Callable[[Path], tuple[ArmParams, np.ndarray]]


def loads(text: str, source: Path | None = None, arm_from_mjcf: ArmLoader | None = None) -> Scenario:
    """Parse and validate a scenario from TOML text.

    Args:
      text: the TOML document.
      source: the file it came from; relative paths in it are taken from its folder.
      arm_from_mjcf: reads the arm and its torque limits from an MJCF file; needed only when
        robot.mjcf is set. The file's motor ranges are then the torque limits, and a
        limits.torque that differs from them is an error.
    """
    where = source.name if source else "scenario"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{where}: not valid TOML: {e}") from None
    t, given = _resolve_tables(data)
    if len(t[""]["name"]) > 64:
        raise ScenarioError(f"name: at most 64 characters, got {len(t['']['name'])}")
    robot = t["robot"]
    mjcf: Path | None = None
    if robot["mjcf"]:
        clash = sorted(k for (s, k) in given if s == "robot" and k not in ("mjcf", "payload"))
        if clash:
            raise ScenarioError(f"robot.{clash[0]}: cannot be given together with robot.mjcf")
        base = source.parent if source else Path.cwd()
        try:
            mjcf = (base / robot["mjcf"]).resolve()
            exists, is_dir = mjcf.is_file(), mjcf.is_dir()
        except (ValueError, OSError):
            raise ScenarioError(f"robot.mjcf: not a usable path {robot['mjcf']!r}") from None
        if is_dir:
            raise ScenarioError(f"robot.mjcf: {str(mjcf)!r} is a folder, not a file")
        if not exists:
            raise ScenarioError(f"robot.mjcf: no such file {str(mjcf)!r}")
        if arm_from_mjcf is None:
            raise ScenarioError("robot.mjcf: reading an MJCF needs the simulator (use the workcycle CLI)")
        try:
            arm, motor_limits = arm_from_mjcf(mjcf)
        except ValueError as e:
            raise ScenarioError(f"robot.mjcf: {e}") from None
        motor_limits = [float(a) for a in motor_limits]
        if ("limits", "torque") in given and t["limits"]["torque"] != motor_limits:
            raise ScenarioError(
                f"limits.torque: {t['limits']['torque']} differs from the motor ranges "
                f"{motor_limits} of robot.mjcf")
        t["limits"]["torque"] = motor_limits
        if ("robot", "payload") in given:
            arm = arm.replace(payload=robot["payload"])
        robot.update(lengths=list(arm.lengths), masses=list(arm.masses), com=list(arm.com),
                     inertia=[list(r) for r in arm.inertia], payload=arm.payload, gravity=arm.gravity)
    else:
        try:
            arm = ArmParams(lengths=robot["lengths"], masses=robot["masses"], com=robot["com"],
                            inertia=robot["inertia"], payload=robot["payload"], gravity=robot["gravity"])
        except ValueError as e:
            raise ScenarioError(f"robot.{e}") from None
    q_a = _resolve_point("task.start", t["task"]["start"], arm)
    q_b = _resolve_point("task.end", t["task"]["end"], arm)
    if np.array_equal(q_a, q_b):
        raise ScenarioError("task.end: equals task.start, so there is no motion to optimise")
    lim, mot, obj = t["limits"], t["motion"], t["objective"]
    if obj["dt"] > lim["cycle_time"]:
        raise ScenarioError("objective.dt: must not exceed limits.cycle_time")
    if lim["cycle_time"] / obj["dt"] > MAX_SAMPLES:
        raise ScenarioError(f"objective.dt: {obj['dt']:g} s gives {lim['cycle_time'] / obj['dt']:.3g} samples "
                            f"over limits.cycle_time; at most {MAX_SAMPLES:,} are allowed")
    steps = (2 * lim["cycle_time"] + t["validation"]["settle_time"]) / t["validation"]["timestep"]
    if steps > MAX_STEPS:
        raise ScenarioError(f"validation.timestep: {t['validation']['timestep']:g} s gives up to {steps:.3g} "
                            f"steps; at most {MAX_STEPS:,} are allowed")
    if sum(obj["weights"]) <= 0:
        raise ScenarioError("objective.weights: at least one weight must be positive")
    if any(a > b for a, b in zip(mot["t_accel_min"], mot["t_accel_max"])):
        raise ScenarioError("motion.t_accel_min: must not exceed motion.t_accel_max")
    for j, m in enumerate(mot["model"]):
        if m == "trapezoid" and mot["t_const"][j] <= 0 and mot["shape"] == "fixed":
            raise ScenarioError(f"motion.t_const: joint {j + 1} is a trapezoid, whose acceleration "
                                "time must be > 0")
    # The continuous peak check finds every torque peak from the samples only if a jerk phase
    # spans a few samples (workcycle.optimizer.objective): dt <= t_a / 4 for every S-curve joint.
    shortest = [(mot["t_accel_min"] if mot["shape"] == "free" else mot["t_accel"])[j]
                for j, m in enumerate(mot["model"]) if m == "scurve"]
    shortest += [mot["t_const"][j] for j, m in enumerate(mot["model"])
                 if m == "trapezoid" and mot["shape"] == "fixed"]
    if shortest and obj["dt"] > min(shortest) / 4:
        raise ScenarioError(f"objective.dt: must be at most a quarter of the shortest ramp "
                            f"({min(shortest):g} s), so that no torque peak hides between samples; "
                            f"got {obj['dt']:g} s")
    problem = Problem(
        arm=arm, q_start=q_a, q_end=q_b, t_accel=mot["t_accel"], t_const=mot["t_const"],
        v_max=lim["velocity"], torque_limit=lim["torque"], cycle_cap=lim["cycle_time"],
        weights=obj["weights"], dt=obj["dt"], torque_reserve=lim["torque_reserve"],
        motion=tuple(mot["model"]), shape_free=mot["shape"] == "free",
        t_accel_min=mot["t_accel_min"], t_accel_max=mot["t_accel_max"],
        t_const_max=mot["t_const_max"], max_jerk=mot["max_jerk"],
    )
    fastest = problem.fastest_motion()
    slow = np.flatnonzero((problem.path != 0) & (fastest > problem.cycle_cap))
    if slow.size:
        i = int(slow[0])
        raise ScenarioError(
            f"limits.cycle_time: joint {i + 1} needs at least {fastest[i]:.4g} s at its velocity "
            f"limit, more than the cap of {problem.cycle_cap:g} s")
    val = t["validation"]
    resolved = {s: dict(v) for s, v in t.items() if s}
    resolved.update(t[""])
    resolved["task"] = {"start": {"joints": [float(a) for a in q_a]},
                        "end": {"joints": [float(a) for a in q_b]}}
    # The resolved copy carries the arm's numbers, whatever file they were read from.
    resolved["robot"].pop("mjcf")
    return Scenario(
        name=t[""]["name"],
        description=t[""]["description"],
        seed=t[""]["seed"],
        problem=problem,
        search=SearchSettings(**t["search"]),
        validation=ValidationSettings(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in val.items()}),
        mjcf=mjcf,
        source=source,
        resolved=resolved,
    )


def load(path: str | Path | None = None, arm_from_mjcf: ArmLoader | None = None) -> Scenario:
    """Load a scenario file; None loads the paper's scenario, and a bare name a shipped one
    (:func:`resolve_path`)."""
    p = resolve_path(path)
    try:
        if p.exists() and not p.is_dir() and not p.is_file():
            raise ScenarioError(f"scenario: {str(p)!r} is not a regular file")
        if p.is_file() and p.stat().st_size > MAX_FILE_BYTES:
            raise ScenarioError(f"scenario: {str(p)!r} is larger than {MAX_FILE_BYTES // 1024} KiB")
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        hint = (f" (shipped scenarios: {', '.join(shipped_scenarios())})"
                if p.name == str(path) and not p.suffix else "")
        raise ScenarioError(f"scenario: no such file {str(p)!r}{hint}") from None
    except IsADirectoryError:
        raise ScenarioError(f"scenario: {str(p)!r} is a folder, not a file") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"scenario: {str(p)!r} is not UTF-8 text") from None
    except OSError as e:
        raise ScenarioError(f"scenario: cannot read {str(p)!r}: {e.strerror}") from None
    return loads(text, source=p.resolve(), arm_from_mjcf=arm_from_mjcf)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        # JSON escapes quotes, backslashes and control characters as TOML's basic strings
        # want them; TOML also forbids a raw DEL
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(a) for a in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(a)}" for k, a in v.items()) + " }"
    raise TypeError(type(v))


def to_toml(resolved: dict) -> str:
    """Write a resolved scenario table back as TOML (top-level keys first, then sections)."""
    lines = []
    for k, v in resolved.items():
        if not isinstance(v, dict):
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in resolved.items():
        if isinstance(v, dict):
            lines.append("")
            lines.append(f"[{k}]")
            for kk, vv in v.items():
                lines.append(f"{kk} = {_toml_value(vv)}")
    return "\n".join(lines) + "\n"
