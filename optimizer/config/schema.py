"""The scenario schema: every field of a scenario file with its type, range, unit and default.

``FIELDS`` is the one home of the defaults, which are the paper's scenario (spec §1-6): the
paper's arm (:data:`workcycle.optimizer.arm.params.PAPER_ARM`), the swarms' settings
(:mod:`workcycle.optimizer.search.paper_swarm`, :mod:`workcycle.optimizer.search.restart_search`) and the
empty scenario file all take them from here. :func:`check_tables` checks a parsed TOML document
field by field and fills in the defaults; the checks across fields are in
:mod:`workcycle.optimizer.scenario.loader`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from workcycle.optimizer.base.errors import InputError, ScenarioError
from workcycle.optimizer.motion.profile import MODELS

__all__ = [
    "FIELDS",
    "MAX_JOINTS",
    "SEED_MAX",
    "Field",
    "check_number",
    "check_point",
    "check_tables",
    "check_value",
    "default",
    "defaults",
    "field_name",
    "DERIVED",
    "fit_joints",
    "in_range",
]

#: Largest seed (2^63 − 1, the largest TOML integer).
SEED_MAX = 2**63 - 1

#: Most joints an arm may have (a per-joint list longer than this is refused before the arm is
#: read). Serial industrial arms have at most 7 or 8; 64 bounds the work of one evaluation.
MAX_JOINTS = 64
DERIVED = "derived"  #: Field.any_arm of a default derived from the arm (optimizer/scenario/gains.py)


@dataclasses.dataclass(frozen=True)
class Field:
    """One field of a scenario: its kind, its default, and the range a value must lie in.

    kind is one of float, int, bool, str, joints (per joint: a scalar, or one number per joint,
    fitted to the arm's n joints by :func:`fit_joints`), vec3s (exactly 3), mat33, point (a task
    point), lock (joint names to numbers) and models (one motion model or one per joint); lo, hi bound every number
    (open where lo_open, hi_open), and every numeric field has both, finite; choices list the
    strings allowed. allow_inf admits +inf beyond hi as well, where it means "no limit".
    any_arm: the default where the paper's per-joint list does not fit: a number, or DERIVED.
    """

    kind: str  # float, int, bool, str, joints, vec3s, pose, mat33, point, lock, models, tables
    default: Any
    unit: str = ""
    doc: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    allow_inf: bool = False
    any_arm: Any = None


#: section -> key -> Field ("" holds the top-level keys). Defaults are the paper's scenario:
#: the arm of spec §1 (Tab. 2), the task of Tab. 1, the motion of §3, the limits of §5
#: (constraints (10), (11)), the cost of §4 (eq. 15) and the search of §6.
FIELDS: dict[str, dict[str, Field]] = {
    "": {
        "name": Field("str", "", doc="scenario name in reports and run folders (<= 64 characters); empty: the file's"),
        "description": Field("str", "", doc="free text"),
        "seed": Field("int", 1, lo=0, hi=SEED_MAX, doc="seed of numpy.random.default_rng for the search"),
    },
    "robot": {
        "mjcf": Field("str", "", doc="MJCF file to read the arm from (relative to the scenario), as it comes: "
                      "any fixed-base arm whose chain to the end effector is of hinges, with actuators of any "
                      "kind (the harness drives each chain joint with a motor of its own); when set, the other "
                      "robot fields except payload, site, offset, lock and base must be left out, the file's "
                      "force ranges are the torque limits (limits.torque where it gives a joint none), and the "
                      "payload defaults to the model's"),
        "site": Field("str", "", doc="the end effector of robot.mjcf, a site or a body (its origin), where "
                      "the payload sits (empty: the model's one site at the end of the chain); an MJCF of "
                      "the paper's arm's layout is read in its closed form, any other as a general chain"),
        "offset": Field("vec3s", [0.0, 0.0, 0.0], "m", "the end effector's offset from robot.site, in its "
                        "frame (robot.mjcf only)", lo=-10.0, hi=10.0),
        "lock": Field("lock", {}, "rad or m", "joints off the chain (a gripper's fingers) locked at a value, "
                      "e.g. { finger_left = 0.02 } (robot.mjcf only); default: the file's 'home' keyframe, "
                      "else the middle of the joint's range", lo=-1000.0, hi=1000.0),
        "lengths": Field("vec3s", [0.4, 1.0, 1.0], "m", "link lengths l1, l2, l3", lo=0, lo_open=True, hi=100.0),
        "masses": Field("vec3s", [0.9, 1.2, 1.0], "kg", "link masses m1, m2, m3", lo=0, lo_open=True, hi=1e6),
        "com": Field("vec3s", [0.2, 0.5, 0.5], "m", "centre of mass of each link from its proximal joint",
                     lo=0, hi=100.0),
        "inertia": Field("mat33", [[0.05, 0.03, 0.05], [0.1, 0.1, 0.002], [0.1, 0.1, 0.002]], "kg·m²",
                         "inertia diagonals (Ixx, Iyy, Izz) of each link about its centre of mass; "
                         "z along the link, y along the joint axis", lo=0, lo_open=True, hi=1e6),
        "payload": Field("float", 2.0, "kg", "point mass at the end effector", lo=0, hi=1e6),
        "gravity": Field("float", 9.81, "m/s²", "gravitational acceleration", lo=0, hi=100.0),
        "base": Field("pose", [0.0, 0.0, 0.0, 0.0], "m, rad", "where the arm stands: [x, y, z, yaw], its base "
                      "moved by (x, y, z) and turned by yaw about the vertical; Cartesian task points stay "
                      "in the world", lo=-1000.0, hi=1000.0),
    },
    "task": {
        "start": Field("point", {"joints": [-0.266, -0.607, -1.928]}, "rad or m",
                       "point A: {joints = [φ1, …, φn]}, {point = [x, y, z], near = [φ1, …, φn] or a keyframe's name} "
                       "(solved from near), or for the paper's arm {point = [x, y, z], reach = ±1, "
                       "elbow = ±1}"),
        "end": Field("point", {"joints": [1.004, 0.507, 1.676]}, "rad or m", "point B, as start"),
    },
    "motion": {
        "model": Field("models", "scurve", doc="motion model, one for all joints or one per joint: "
                       + ", ".join(MODELS) + "; or spline, for every joint", choices=MODELS + ("spline",)),
        "t_accel": Field("joints", 0.05, "s", "jerk time t_a per joint (S-curve)", lo=0, lo_open=True, hi=10.0),
        "t_const": Field("joints", 0.1, "s", "constant-acceleration time t_z per joint (S-curve; "
                         "the acceleration time of a trapezoid)", lo=0, hi=10.0),
        "shape": Field("str", "fixed", doc="'fixed': t_a, t_z as given; 'free': t_a, t_z of each "
                       "joint are decision variables too (x of 4n)", choices=("fixed", "free")),
        "t_accel_min": Field("joints", 0.02, "s", "smallest free t_a (a jerk bound)", lo=0, lo_open=True,
                             hi=10.0),
        "t_accel_max": Field("joints", 0.5, "s", "largest free t_a", lo=0, lo_open=True, hi=10.0),
        "t_const_max": Field("joints", 1.0, "s", "largest free t_z", lo=0, lo_open=True, hi=10.0),
        "max_jerk": Field("joints", math.inf, "rad/s³", "jerk limit of a free shape or a spline (inf: none)",
                          lo=0, lo_open=True, hi=1e12, allow_inf=True),
        "knots": Field("int", 16, doc="free control points per joint of a spline (x has n·knots + 1 "
                       "entries: the control points, then the duration T)", lo=0, hi=64),
        "margin": Field("float", 0.0, "rad", "how far a spline may go beyond each joint's A–B box",
                        lo=0, hi=math.pi),
    },
    "limits": {
        "velocity": Field("joints", 1.15, "rad/s", "v_max per joint", lo=0, lo_open=True, hi=1e3),
        "torque": Field("joints", [10.0, 50.0, 30.0], "N·m", "M_max per joint", lo=0, lo_open=True, hi=1e9),
        "cycle_time": Field("float", 10.0, "s", "cycle-time cap t^(k)", lo=0, lo_open=True, hi=600.0),
        "torque_reserve": Field("float", 0.0, "", "fraction of each torque limit held back from "
                                "the search, as headroom for feedback and model mismatch",
                                lo=0, hi=1, hi_open=True),
    },
    "objective": {
        "weights": Field("joints", [0.1, 0.6, 0.3], "", "weights w_i of the cost", lo=0, hi=1e6, any_arm=1.0),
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
        # The paper's search (swarm.velocity_step, paper_swarm.paper_pso) keeps its arithmetic
        # finite under these bounds: a step moves a position by at most V_max (<= 1e3), so after
        # 1e6 iterations |x| <= ~1e9 and a velocity update chi·(w·v + c·r·(p − x)) stays below
        # ~1e13; the penalty α·n√n·Σσ is at most 1e9·1e9·σ. The swarm's first velocities are drawn
        # from [−V_max, V_max], whose width must be a finite float. Typical values are χ, w < 1,
        # c1 + c2 ≈ 4, so the bounds are far beyond any useful setting.
        "chi": Field("float", 0.8, doc="constriction factor χ (paper's search)", lo=0, lo_open=True, hi=10.0),
        "inertia": Field("float", 0.6, doc="inertia weight w (paper's search)", lo=0, hi=10.0),
        "c1": Field("float", 2.1, doc="cognitive coefficient (paper's search)", lo=0, hi=100.0),
        "c2": Field("float", 2.0, doc="social coefficient (paper's search)", lo=0, hi=100.0),
        "alpha": Field("float", 100.0, doc="penalty factor α (paper's search)", lo=0, hi=1e9),
        "step_velocity": Field("float", 0.1, "rad/s", "V_max of the three velocities (paper's search)",
                               lo=0, lo_open=True, hi=1e3),
        "step_time": Field("float", 0.5, "s", "V_max of the three start times (paper's search)",
                           lo=0, lo_open=True, hi=600.0),
    },
    "validation": {
        "timestep": Field("float", 0.001, "s", "MuJoCo time step", lo=1e-5, hi=0.01),
        "kp": Field("joints", [400.0, 2500.0, 1500.0], "N·m/rad", "PD position gains", lo=0, hi=1e9, any_arm=DERIVED),
        "kd": Field("joints", [40.0, 100.0, 80.0], "N·m·s/rad", "PD velocity gains", lo=0, hi=1e9, any_arm=DERIVED),
        # The thresholds are only compared with; their bounds are beyond any arm's reach
        # (lengths <= 100 m) and any torque limit (<= 1e9 N·m).
        "max_tracking_error": Field("float", 1e-3, "rad", "largest joint tracking error allowed", lo=0,
                                    hi=1e3),
        "max_final_error": Field("float", 1e-3, "m", "largest end-effector error at t_k", lo=0, hi=1e3),
        "saturation_tolerance": Field("float", 0.05, "N·m",
                                      "largest commanded excess over a limit that the drive may clip", lo=0,
                                      hi=1e9),
        "max_torque_deviation": Field("float", 0.5, "N·m",
                                      "largest applied minus analytic torque allowed", lo=0, hi=1e9),
        "fail_on_contact": Field("bool", False, doc="fail when the arm touches the floor or itself"),
        "settle_time": Field("float", 0.0, "s", "time simulated after t_k", lo=0, hi=60.0),
    },
    # A cycle of several moves (workcycle.optimizer.scenario.cycle_fields), in place of [task].
    "cycle": {
        "stops": Field("tables", [], doc="the stops in order, each a task point (as task.start) or an earlier "
                       "stop by its name (stop = 'home'), with an optional "
                       "name, dwell [s], pick [kg of the part taken up on arrival], place (true: the part is "
                       "released on leaving) and cap [s] on the move that arrives there; 2 to 64 stops"),
        "closed": Field("bool", False, doc="return from the last stop to the first"),
    },
    # A box of plants around the nominal one (workcycle.optimizer.arm.uncertainty); all zero is the
    # nominal plant alone, the problem of a scenario without the section.
    "uncertainty": {
        "payload": Field("float", 0.0, "kg", "half-width of the payload's range: it lies in "
                         "robot.payload ± this", lo=0, hi=1e6),
        # Below 100 %: at 100 % the lightest plant of the box has a link of no mass, which no
        # simulator can integrate (MuJoCo refuses a moving body's mass and inertia <= mjMINVAL).
        "mass_scale": Field("joints", 0.0, "%", "half-width of each link's mass scale (mass, first moment "
                            "and inertia together), below 100", lo=0, hi=100.0, hi_open=True),
        "damping": Field("joints", 0.0, "N·m·s/rad", "largest viscous damping of each joint", lo=0, hi=1e6),
        "friction": Field("joints", 0.0, "N·m", "largest Coulomb friction of each joint", lo=0, hi=1e6),
        "armature": Field("joints", 0.0, "kg·m²", "largest rotor inertia reflected to each joint", lo=0,
                          hi=1e6),
        "plants": Field("int", 50, doc="seeded random plants of the box replayed besides its vertices",
                        lo=0, hi=100_000),
        "max_tracking_error": Field("float", 0.0, "rad", "largest joint tracking error allowed on a "
                                    "perturbed plant (0: derived from the gains and the box)", lo=0, hi=1e3),
        "max_final_error": Field("float", 0.0, "m", "largest end-effector error at t_k allowed on a "
                                 "perturbed plant (0: derived from the gains and the box)", lo=0, hi=1e3),
    },
}


def default(section: str, key: str):
    """The default value of one field, checked and in its resolved form (per-joint fields as
    a scalar or a list, before :func:`fit_joints`)."""
    f = FIELDS[section][key]
    return check_value(field_name(section, key), f.default, f) if f.kind != "point" else f.default


def defaults(section: str) -> dict[str, Any]:
    """section's default values by key, in their resolved form."""
    return {key: default(section, key) for key in FIELDS[section]}


def field_name(section: str, key: str) -> str:
    """The field's name in messages: ``section.key``, or ``key`` at the top level."""
    return f"{section}.{key}" if section else key


def check_number(where: str, value, f: Field, integer: bool = False) -> float | int:
    """One number checked against f's range (and to be an integer if ``integer``).

    Raises:
      ScenarioError: ``where``, when value is not a number, not finite (+inf passes where
        f.allow_inf) or out of range.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(where, f"expected a number, got {type(value).__name__} {value!r}")
    if integer and not isinstance(value, int):
        raise ScenarioError(where, f"expected an integer, got {value!r}")
    if isinstance(value, float):  # an int is finite, however large (and the range bounds it)
        if math.isnan(value) or (math.isinf(value) and not (f.allow_inf and value > 0)):
            raise ScenarioError(where, f"must be finite, got {value!r}")
        if math.isinf(value):  # +inf where allowed: "no limit"
            return value
    if f.lo is not None and (value < f.lo or (f.lo_open and value == f.lo)):
        op = ">" if f.lo_open else ">="
        raise ScenarioError(where, f"must be {op} {f.lo:g}, got {value!r}")
    if f.hi is not None and (value > f.hi or (f.hi_open and value == f.hi)):
        op = "<" if f.hi_open else "<="
        raise ScenarioError(where, f"must be {op} {f.hi:g}, got {value!r}")
    return value


def in_range(where: str, value, section: str, key: str) -> float:
    """A number read from a file (e.g. an MJCF), checked against the scenario field it becomes
    (``FIELDS[section][key]``), so that it satisfies exactly what a scenario file would.

    Raises:
      InputError: ``where`` (e.g. "actuator 'm2' forcerange").
    """
    try:
        return float(check_number(where, float(value), FIELDS[section][key]))
    except InputError as e:
        raise InputError(e.field, e.reason) from None


def _numbers(where: str, value, f: Field, n: int | None) -> list[float]:
    """A list of n numbers (n None: 1 to MAX_JOINTS numbers, one per joint)."""
    if n is None:
        if not isinstance(value, list) or not 1 <= len(value) <= MAX_JOINTS:
            raise ScenarioError(where, f"expected a list of one number per joint (1 to {MAX_JOINTS}), "
                                f"got {_short(value)}")
    elif not isinstance(value, list) or len(value) != n:
        raise ScenarioError(where, f"expected a list of {n} numbers, got {_short(value)}")
    return [float(check_number(f"{where}[{i}]", v, f)) for i, v in enumerate(value)]


def _short(value) -> str:
    """value's repr, cut to one short line for a message."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def fit_joints(where: str, value, n: int, given: bool, any_arm=None):
    """A per-joint field's checked value fitted to an arm of n joints: a scalar repeated n times,
    a list of n kept; a default of another length becomes any_arm (n numbers, or DERIVED) where
    there is one; other lists are refused, naming the arm's n (and a default as the paper's)."""
    if not isinstance(value, list):
        return [value] * n
    if len(value) == n:
        return value
    if not given and any_arm is not None:
        return any_arm if any_arm == DERIVED else [any_arm] * n
    if not given:
        raise ScenarioError(where, f"its default {value!r} is for the paper's {len(value)} joints; give "
                            f"a scalar or {n} values for this arm's {n} joints")
    raise ScenarioError(where, f"expected a scalar or {n} values, one per joint of the arm, got {len(value)}")


def check_point(where: str, value) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(where, "expected a table {joints = [...]}, {point = [...], near = [...]} or "
                            "{point = [...], reach, elbow}")
    keys = set(value)
    any_f = Field("float", 0, lo=-1000.0, hi=1000.0)
    if keys == {"joints"}:
        return {"joints": _numbers(f"{where}.joints", value["joints"], any_f, None)}
    if keys == {"point", "near"}:
        return {"point": _numbers(f"{where}.point", value["point"], any_f, 3),
                "near": near if isinstance(near := value["near"], str)  # a keyframe's name, or angles
                else _numbers(f"{where}.near", near, any_f, None)}
    if keys == {"point", "reach", "elbow"}:
        out = {"point": _numbers(f"{where}.point", value["point"], any_f, 3)}
        for k in ("reach", "elbow"):
            v = value[k]
            if isinstance(v, bool) or v not in (1, -1):
                raise ScenarioError(f"{where}.{k}", f"must be 1 or -1, got {v!r}")
            out[k] = int(v)
        return out
    unknown = sorted(keys - {"joints", "point", "near", "reach", "elbow"})
    if unknown:
        raise ScenarioError(f"{where}.{unknown[0]}", "unknown key")
    raise ScenarioError(where, "give either joints, or point with near, or point with reach and elbow")


def check_value(where: str, value, f: Field):
    """value checked against f and in its resolved form; ScenarioError names ``where``."""
    if f.kind == "float":
        return float(check_number(where, value, f))
    if f.kind == "int":
        return int(check_number(where, value, f, integer=True))
    if f.kind == "bool":
        if not isinstance(value, bool):
            raise ScenarioError(where, f"expected true or false, got {value!r}")
        return value
    if f.kind == "str":
        if not isinstance(value, str):
            raise ScenarioError(where, f"expected a string, got {value!r}")
        if f.choices and value not in f.choices:
            raise ScenarioError(where, f"must be one of {', '.join(f.choices)}, got {value!r}")
        return value
    if f.kind == "joints":
        if isinstance(value, list):
            return _numbers(where, value, f, None)
        return float(check_number(where, value, f))
    if f.kind == "vec3s":
        return _numbers(where, value, f, 3)
    if f.kind == "pose":
        return _numbers(where, value, f, 4)
    if f.kind == "mat33":
        if not isinstance(value, list) or len(value) != 3:
            raise ScenarioError(where, f"expected 3 rows of 3 numbers, got {value!r}")
        return [_numbers(f"{where}[{i}]", row, f, 3) for i, row in enumerate(value)]
    if f.kind == "point":
        return check_point(where, value)
    if f.kind == "tables":  # a list of tables, each checked by its section's own module
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value) or len(value) > MAX_JOINTS:
            raise ScenarioError(where, f"expected a list of at most {MAX_JOINTS} tables, got {_short(value)}")
        return [dict(v) for v in value]
    if f.kind == "lock":
        if not isinstance(value, dict):
            raise ScenarioError(where, f"expected a table {{joint = value, ...}}, got {_short(value)}")
        for name in value:
            if not (1 <= len(name) <= 64 and name.isprintable()):
                raise ScenarioError(where, f"a joint's name must be 1 to 64 printable characters, got {name!r}")
        return {name: float(check_number(f"{where}.{name}", v, f)) for name, v in value.items()}
    if f.kind == "models":
        if isinstance(value, str):
            names = [value]
        elif isinstance(value, list) and 1 <= len(value) <= MAX_JOINTS and all(isinstance(n, str) for n in value):
            names = value
        else:
            raise ScenarioError(where, f"expected a model name or a list of one per joint, got {_short(value)}")
        for n in names:
            if n not in f.choices:
                raise ScenarioError(where, f"must be one of {', '.join(f.choices)}, got {_short(n)}")
        return value if isinstance(value, str) else list(names)
    raise AssertionError(f.kind)


def check_tables(data: dict) -> tuple[dict, set[tuple[str, str]]]:
    """Check every field of a parsed TOML document against FIELDS.

    Returns section -> key -> value with the defaults filled in, and the (section, key) pairs
    the document gave.
    """
    given: set[tuple[str, str]] = set()
    out: dict[str, dict] = {s: {} for s in FIELDS}
    for key, value in data.items():
        if key in FIELDS and key != "":
            if not isinstance(value, dict):
                raise ScenarioError(key, f"expected a table [{key}], got {value!r}")
            for sub, subval in value.items():
                if sub not in FIELDS[key]:
                    raise ScenarioError(f"{key}.{sub}", "unknown key")
                out[key][sub] = check_value(f"{key}.{sub}", subval, FIELDS[key][sub])
                given.add((key, sub))
        elif key in FIELDS[""]:
            out[""][key] = check_value(key, value, FIELDS[""][key])
            given.add(("", key))
        else:
            raise ScenarioError(key, "unknown key")
    for section, fields in FIELDS.items():
        for key in fields:
            if key not in out[section]:
                out[section][key] = default(section, key)
    return out, given
