"""A scenario's cycle of moves: its ``[cycle]`` section checked, and its problem.

``cycle.stops`` lists the stops in order; each is a task point (``joints``, ``point`` with ``near``,
or for the paper's arm ``point`` with ``reach`` and ``elbow``), or an earlier stop by its name
(``stop = "home"``), with the keys of STOP_FIELDS.
``cycle.closed`` adds the move back from the last stop to the first. A scenario with stops gives
no ``[task]``; one without keeps its single move from task.start to task.end, unchanged, and its
resolved table has no cycle section (so its files and fingerprint are what they were).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from workcycle.optimizer.arm.backend import Arm
from workcycle.optimizer.base.errors import ScenarioError
from workcycle.optimizer.config.schema import MAX_JOINTS, Field, check_point, check_value
from workcycle.optimizer.problem.cycle import CycleProblem
from workcycle.optimizer.problem.objective import Problem

__all__ = ["STOP_FIELDS", "check_stops", "cycle_problem", "cycle_table", "is_cycle", "point_joints"]

#: A stop's keys besides its point's: the name it is reported by, how long the arm holds still
#: there, the part's mass taken up on arrival, whether the part is released on leaving, and a
#: cap on the move that arrives there (inf: only the cycle's cap).
STOP_FIELDS = {
    "name": Field("str", ""),
    "dwell": Field("float", 0.0, "s", lo=0.0, hi=1000.0),
    "pick": Field("float", 0.0, "kg", lo=0.0, hi=1e6),
    "place": Field("bool", False),
    "cap": Field("float", math.inf, "s", lo=0.0, lo_open=True, hi=1000.0, allow_inf=True),
}
#: Longest stop name [characters].
_MAX_NAME = 32


def is_cycle(t: dict) -> bool:
    """Whether checked tables give a cycle of stops."""
    return bool(t["cycle"]["stops"])


def check_stops(stops: list[dict], given: set) -> list[dict]:
    """Every stop checked and completed with the defaults of STOP_FIELDS (a stop's name
    defaults to ``stop K``, from 1); given: the (section, key) pairs the file gave.

    Raises:
      ScenarioError: naming the stop's field, e.g. ``cycle.stops[2].dwell``, or ``task``, given too.
    """
    if any(s == "task" for s, _ in given):
        raise ScenarioError("task", "a scenario with cycle.stops gives its points there, not in [task]")
    if not 2 <= len(stops) <= MAX_JOINTS:
        raise ScenarioError("cycle.stops", f"expected 2 to {MAX_JOINTS} stops, got {len(stops)}")
    out, names = [], set()
    for k, stop in enumerate(stops):
        where = f"cycle.stops[{k}]"
        own = {key: check_value(f"{where}.{key}", v, STOP_FIELDS[key]) for key, v in stop.items()
               if key in STOP_FIELDS}
        rest = {key: v for key, v in stop.items() if key not in STOP_FIELDS}
        row = {key: own.get(key, f.default) for key, f in STOP_FIELDS.items()}
        if "stop" in rest:  # by name: at the point of an earlier stop
            point, again = _earlier(f"{where}.stop", rest, out)
            row["name"] = row["name"] or f"{rest['stop']} ({again})"
        else:
            point = check_point(where, rest)
        row["name"] = row["name"] or f"stop {k + 1}"
        if len(row["name"]) > _MAX_NAME or not row["name"].isprintable():
            raise ScenarioError(f"{where}.name", f"must be 1 to {_MAX_NAME} printable characters, got {row['name']!r}")
        if row["name"] in names:
            raise ScenarioError(f"{where}.name", f"{row['name']!r} names an earlier stop too")
        names.add(row["name"])
        out.append({**row, "point": point})
    return out


def _earlier(where: str, rest: dict, before: list[dict]) -> tuple[dict, int]:
    """The point of the earlier stop that ``rest["stop"]`` names, and how many times the cycle
    is then at it."""
    if set(rest) != {"stop"}:
        raise ScenarioError(where, "names an earlier stop; give no other point keys with it")
    name = rest["stop"]
    if not isinstance(name, str):
        raise ScenarioError(where, f"expected the name of an earlier stop, got {name!r}")
    for row in before:
        if row["name"] == name:
            return dict(row["point"]), 1 + sum(r["point"] == row["point"] for r in before)
    raise ScenarioError(where, f"names no earlier stop: {name!r} (earlier: "
                        f"{', '.join(repr(r['name']) for r in before) or 'none'})")


@dataclasses.dataclass(frozen=True)
class _Carry:
    """What the arm carries along a cycle: per move, and while it dwells at each stop [kg]."""

    moves: list[float]
    holds: list[float]


def _carried(stops: list[dict], closed: bool, tool: float) -> _Carry:
    """The payload of each move and each dwell: the tool, plus the part from its pick (on
    arrival) to its place (on leaving)."""
    visits = stops + ([stops[0]] if closed else [])
    part, moves, holds = 0.0, [], []
    for k, stop in enumerate(visits):
        last = k == len(visits) - 1
        if stop["pick"] and not (last and closed):  # a closed cycle's return picks in the next cycle
            if part:
                raise ScenarioError(f"cycle.stops[{k % len(stops)}].pick", "the arm already carries a part here")
            part = stop["pick"]
        holds.append(tool + part)
        if stop["place"] and not (last and closed):
            if not part:
                raise ScenarioError(f"cycle.stops[{k % len(stops)}].place", "the arm carries no part here")
            part = 0.0
        if not last:
            moves.append(tool + part)
    if closed and part:
        raise ScenarioError("cycle.stops", f"a closed cycle must place its part before it returns; it "
                            f"still carries {part:g} kg")
    return _Carry(moves=moves, holds=holds)


def cycle_problem(t: dict, arm: Arm, q_stops: list[np.ndarray], stops: list[dict], move_problem) -> CycleProblem:
    """The cycle's problem from the checked tables t, the stops' joint angles (one (n,) array
    per stop) and ``move_problem(t, arm, q_a, q_b)``, which makes one move's Problem.

    Raises:
      ScenarioError: an uncertainty box or a spline (single moves only, for now), two stops in
        a row at the same joints, a move or the cycle that cannot fit its cap.
    """
    closed = t["cycle"]["closed"]
    if any(np.any(t["uncertainty"][k]) for k in ("payload", "mass_scale", "damping", "friction", "armature")):
        raise ScenarioError("uncertainty", "a cycle is searched and replayed for its nominal plant; a box of "
                            "plants is for a single move")
    order = list(range(len(stops))) + ([0] if closed else [])
    for a, b in zip(order, order[1:], strict=False):
        if np.array_equal(q_stops[a], q_stops[b]):
            raise ScenarioError(f"cycle.stops[{b}]", f"is at the same joints as stop {stops[a]['name']!r}, so "
                                "there is no motion between them")
    carry = _carried(stops, closed, arm.payload)
    dwell = [stops[k]["dwell"] for k in order]
    if closed:
        dwell[-1] = 0.0  # the first stop's dwell is the next cycle's
    cap = t["limits"]["cycle_time"]
    spare = cap - sum(dwell)
    if spare <= 0:
        raise ScenarioError("cycle.stops", f"the dwells take {sum(dwell):g} s, leaving no time of the "
                            f"cycle's cap of {cap:g} s to move")
    moves = []
    for k, (a, b) in enumerate(zip(order, order[1:], strict=False)):
        move_cap = min(spare, stops[b]["cap"])
        tk = {**t, "limits": {**t["limits"], "cycle_time": move_cap}}
        try:
            moves.append(move_problem(tk, arm.replace(payload=carry.moves[k]), q_stops[a], q_stops[b]))
        except ScenarioError as e:
            field = f"cycle.stops[{b}].cap" if e.field == "limits.cycle_time" and stops[b]["cap"] < spare \
                else e.field
            raise ScenarioError(field, f"move {k + 1} ({stops[a]['name']} to {stops[b]['name']}): {e.reason}") \
                from None
        if not isinstance(moves[-1], Problem):
            raise ScenarioError("motion.model", "a cycle's moves follow velocity profiles; the spline is for a "
                                "single move")
    fastest = sum(float(np.max(p.fastest_motion())) for p in moves) + sum(dwell)
    if fastest > cap:
        raise ScenarioError("limits.cycle_time", f"the cycle needs at least {fastest:.4g} s at the velocity "
                            f"limits, dwells included, more than the cap of {cap:g} s")
    return CycleProblem(arm=arm, moves=tuple(moves), stops=tuple(stops[k]["name"] for k in order),
                        dwell=np.array(dwell), hold_payload=np.array(carry.holds), cycle_cap=cap)


def cycle_table(t: dict, stops: list[dict], q_stops: list[np.ndarray]) -> dict:
    """The resolved table's cycle section: the stops with their joints solved and every key
    spelled out (a cap only where given)."""
    out = []
    for stop, q in zip(stops, q_stops, strict=True):
        row = {"name": stop["name"], "joints": [float(a) for a in q], "dwell": stop["dwell"],
               "pick": stop["pick"], "place": stop["place"]}
        if math.isfinite(stop["cap"]):
            row["cap"] = stop["cap"]
        out.append(row)
    return {"closed": t["cycle"]["closed"], "stops": out}


def point_joints(resolved: dict) -> dict[str, np.ndarray]:
    """Each task point's, or each cycle stop's, solved joint angles (n,) [rad], by name, from a
    scenario's resolved table."""
    if "cycle" in resolved:
        return {s["name"]: np.array(s["joints"], dtype=float) for s in resolved["cycle"]["stops"]}
    return {k: np.array(resolved["task"][k]["joints"], dtype=float) for k in ("start", "end")}
