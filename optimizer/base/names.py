"""The names of the decision vector's entries: one home for reports, recordings and messages.

For an arm of n joints, x = (v1..vn [rad/s], t1..tn [s]) for a fixed profile shape; with a free
shape it also holds each joint's jerk time and constant-acceleration time, (ta1..tan, tz1..tzn)
[s]. So x has 2n entries, or 4n with a free shape. The spline's x (workcycle.optimizer.motion.spline)
is its control points q<joint>_k<knot> [rad] and its duration T [s].
"""

from __future__ import annotations

__all__ = ["NEGLIGIBLE", "constraint_names", "constraint_unit", "entry_text", "entry_unit", "is_cycle", "is_profile",
           "joint_count",
           "spline_constraint_names", "x_form", "x_names"]


def x_names(n: int, shape_free: bool = False) -> tuple[str, ...]:
    """The names of x's entries for n joints: 2n, or 4n with a free shape."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n: expected a positive number of joints, got {n!r}")
    groups = ("v", "t", "ta", "tz") if shape_free else ("v", "t")
    return tuple(f"{g}{i}" for g in groups for i in range(1, n + 1))


def x_form(n: int, shape_free: bool = False) -> str:
    """How x is written on one line: ``v1,v2,v3,t1,t2,t3`` for 3 joints."""
    return ",".join(x_names(n, shape_free))


def joint_count(dim: int, shape_free: bool) -> int:
    """The number of joints n of an x of ``dim`` entries (2n, or 4n with a free shape)."""
    per = 4 if shape_free else 2
    if dim < per or dim % per:
        raise ValueError(f"dim: expected a multiple of {per}, got {dim}")
    return dim // per


def constraint_names(shape_free: bool = False, n: int = 3) -> tuple[str, ...]:
    """Names of the constraints σ_k(x) <= 0 of n joints, in the order of Evaluation.sigma: 6n
    (the paper's 18 for its 3 joints), then, when the profile's shape is free, 5n more on t_a,
    t_z and the jerk."""
    joints = range(1, n + 1)
    forms = [form for form, _ in _FORMS[:6]] + ([form for form, _ in _FORMS[6:]] if shape_free else [])
    return tuple(form.format(i) for form in forms for i in joints)


#: Each constraint's form and the unit of its σ_k (what it is broken by).
_FORMS = (("v{} >= 0", "rad/s"), ("v{} <= v_max", "rad/s"), ("t{} >= 0", "s"), ("t{} <= t_max", "s"),
          ("|M{}| <= M_max", "N·m"), ("t_d{} > 0", "s"), ("t_a{} >= t_a,min", "s"), ("t_a{} <= t_a,max", "s"),
          ("t_z{} >= 0", "s"), ("t_z{} <= t_z,max", "s"), ("jerk{} <= j_max", "rad/s³"))


#: The spline's constraints per joint, then on its duration (spline_constraint_names).
_SPLINE_FORMS = (("|M{}| <= M_max", "N·m"), ("|v{}| <= v_max", "rad/s"), ("q{} within box", "rad"),
                 ("jerk{} <= j_max", "rad/s³"))
_SPLINE_DURATION = ("T >= T_min", "T <= t_cap")


def spline_constraint_names(n: int) -> tuple[str, ...]:
    """Names of the spline's constraints σ_k(x) <= 0, in the order of its Evaluation.sigma: per
    joint the torque, velocity, box and jerk limits, then the duration's bounds."""
    return tuple(f.format(j) for f, _ in _SPLINE_FORMS for j in range(1, n + 1)) + _SPLINE_DURATION


def is_profile(names) -> bool:
    """Whether x's names are a velocity profile's (v1.., t1.., …), not the spline's control points."""
    return bool(names) and names[0].startswith("v")


def is_cycle(names) -> bool:
    """Whether x's names are a cycle's, each move's named by it (m1.v1, …, m3.t6)."""
    return bool(names) and "." in names[0]


def entry_unit(name: str) -> str:
    """The unit of an entry of x, by its name: rad/s for a velocity, rad for a control point, else s."""
    return "rad/s" if name.startswith("v") else ("rad" if name.startswith("q") else "s")


def constraint_unit(name: str) -> str:
    """The unit of a constraint's value σ_k, by its name (:func:`constraint_names`,
    :func:`spline_constraint_names`)."""
    if name in _SPLINE_DURATION:
        return "s"
    for form, unit in _FORMS + _SPLINE_FORMS:
        head, tail = form.split("{}")
        if name.startswith(head) and name.endswith(tail) and name[len(head):len(name) - len(tail)].isdigit():
            return unit
    raise ValueError(f"name: not a constraint name, got {name!r}")


#: An entry of x smaller than this in magnitude [rad/s or s] is shown as 0: the search's
#: round-off (a start time of 1e-9 s, a velocity of 1e-16 rad/s of a joint that barely moves),
#: a thousandth of the replay's 1 ms step and far below what the printed digits carry.
NEGLIGIBLE = 1e-6


def entry_text(value: float, spec: str = ".6g") -> str:
    """An entry of x as reports show it: ``format(value, spec)``, or "0" when it is negligible."""
    return "0" if abs(value) < NEGLIGIBLE else format(value, spec)
