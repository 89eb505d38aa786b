"""A work cycle of several moves: stops visited in order, a dwell at each, and a part picked at one
stop and placed at another.

Each move goes from rest at one stop to rest at the next and is a :class:`Problem` of its own (its
motion model per joint, its start offsets, its payload). x is the concatenation of the moves'
decision vectors, and the cycle's time runs

    dwell₀, move₀, dwell₁, move₁, …, move_{m−1}, dwell_m

so move k starts at T_k = Σ_{i<=k} dwell_i + Σ_{i<k} t_k,i and the cycle lasts
Σ dwell_i + Σ t_k,i. The cost is the whole cycle's Σ_j w_j ∫ τ_j² dt: the moves' integrals plus,
for every dwell, Σ_j w_j·τ_g,j(q_stop)²·dwell, the arm holding still against gravity with what it
carries there. That part does not depend on x.

The part: a stop's ``pick`` [kg] is taken up when the arm arrives there, and a stop that
``place``s releases it when the arm leaves. So the gripper holds the part through the dwells at
both stops: whatever instant within a dwell the gripper actually closes or opens, this is the
upper bound of the cost and of the torque.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from workcycle.optimizer.arm import backend
from workcycle.optimizer.arm.backend import Arm
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.motion.profile import Timing
from workcycle.optimizer.problem.limits import CycleLimits
from workcycle.optimizer.problem.objective import Evaluation, Problem

__all__ = ["CYCLE_TIME_CONSTRAINT", "CycleProblem", "Segment"]

#: The name of the constraint on the whole cycle's time.
CYCLE_TIME_CONSTRAINT = "t_cycle <= t_cap"


@dataclasses.dataclass(frozen=True)
class Segment:
    """One stretch of a cycle: a dwell at a stop or a move between two stops.

    Attributes:
      kind: "dwell" or "move".  index: the stop's (for a dwell) or the move's index.
      start, end: when it begins and ends [s].  payload: what the arm carries then [kg].
    """

    kind: str
    index: int
    start: float
    end: float
    payload: float


def _shared(name: str, doc: str) -> property:
    """A property of the cycle that is the same in each of its moves: the first move's."""
    return property(lambda self: getattr(self.moves[0], name), doc=doc)


@dataclasses.dataclass(frozen=True, eq=False)
class CycleProblem(CycleLimits):
    """A cycle of moves (see the module docstring).

    Attributes:
      arm: the arm, with the robot's own payload (its tool, without the part).
      moves: the m moves, in order, each a Problem whose arm carries the move's payload and
        whose cycle_cap is the move's own cap; all of the same arm, limits and weights.
      stops: the names of the m + 1 stops visited (a closed cycle's last is its first).
      dwell: (m + 1,) the time held at each stop visited [s] (a closed cycle's return holds 0:
        its first stop's dwell is the next cycle's).
      hold_payload: (m + 1,) what the arm carries while it dwells at each stop [kg].
      cycle_cap: the whole cycle's time cap, dwells included [s].
    """

    arm: Arm
    moves: tuple[Problem, ...]
    stops: tuple[str, ...]
    dwell: np.ndarray
    hold_payload: np.ndarray
    cycle_cap: float

    def __post_init__(self) -> None:
        moves = tuple(self.moves)
        if not moves or not all(isinstance(p, Problem) for p in moves):
            raise InputError("moves", "expected one or more Problems")
        m = len(moves)
        dwell = np.array(self.dwell, dtype=float)
        hold = np.array(self.hold_payload, dtype=float)
        for name, arr in (("dwell", dwell), ("hold_payload", hold)):
            if arr.shape != (m + 1,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise InputError(name, f"expected {m + 1} finite values >= 0, one per stop visited")
            arr.setflags(write=False)
        if len(self.stops) != m + 1:
            raise InputError("stops", f"expected {m + 1} names, one per stop visited, got {len(self.stops)}")
        first = moves[0]
        for k, p in enumerate(moves[1:], start=1):
            if p.n != first.n or p.shape_free != first.shape_free:
                raise InputError("moves", f"move {k + 1} has another arm or decision vector than move 1")
            if not np.array_equal(p.q_start, moves[k - 1].q_end):
                raise InputError("moves", f"move {k + 1} does not start where move {k} ends")
        object.__setattr__(self, "moves", moves)
        object.__setattr__(self, "stops", tuple(self.stops))
        object.__setattr__(self, "dwell", dwell)
        object.__setattr__(self, "hold_payload", hold)
        object.__setattr__(self, "cycle_cap", float(self.cycle_cap))
        object.__setattr__(self, "_names", sum((tuple(f"move {k + 1}: {c}" for c in p.constraint_names)
                                                for k, p in enumerate(moves)), ()) + (CYCLE_TIME_CONSTRAINT,))
        # what holding still costs: Σ_j w_j·τ_g,j² per second at each stop, and its per-joint parts
        q_stops = np.stack([p.q_start for p in moves] + [moves[-1].q_end])
        tau = np.stack([backend.gravity_torque(q, self.arm.replace(payload=float(h)))
                        for q, h in zip(q_stops, hold, strict=True)])
        object.__setattr__(self, "hold_torque", tau)  # (m + 1, n) [N·m]
        object.__setattr__(self, "_dwell_p", np.sum(tau ** 2 * dwell[:, None], axis=0))  # (n,) [N²·m²·s]

    # -- what the cycle shares with its moves: every move's ------------------------------------
    torque_limit = _shared("torque_limit", "(n,) M_max per joint [N·m].")
    v_max = _shared("v_max", "(n,) velocity limits [rad/s].")
    weights = _shared("weights", "(n,) w_i of eq. (15).")
    dt = _shared("dt", "Largest integration step [s].")
    torque_reserve = _shared("torque_reserve", "Fraction of each torque limit held back from the search.")
    shape_free = _shared("shape_free", "Whether each move's t_a and t_z are decision variables.")
    max_jerk = _shared("max_jerk", "(n,) jerk limit of a free shape [rad/s³].")
    uncertainty = _shared("uncertainty", "The box of plants (a cycle is searched for its nominal plant).")
    motion = _shared("motion", "The motion model of each joint.")
    models = _shared("models", "(n,) motion model ids.")
    t_accel = _shared("t_accel", "(n,) t_a per joint [s].")
    t_const = _shared("t_const", "(n,) t_z per joint [s].")
    t_accel_min = _shared("t_accel_min", "(n,) lower bound of a free t_a [s].")
    t_accel_max = _shared("t_accel_max", "(n,) upper bound of a free t_a [s].")
    t_const_max = _shared("t_const_max", "(n,) upper bound of a free t_z [s].")
    box_rows = _shared("box_rows", "The box's rows.")

    @property
    def q_start(self) -> np.ndarray:
        """(n,) the first stop [rad]."""
        return self.moves[0].q_start

    @property
    def q_end(self) -> np.ndarray:
        """(n,) the last stop [rad] (a closed cycle's first)."""
        return self.moves[-1].q_end

    @property
    def payloads(self) -> np.ndarray:
        """(m,) what each move carries [kg]."""
        return np.array([p.arm.payload for p in self.moves])

    @property
    def dim(self) -> int:
        """Length of x: the sum of the moves'."""
        return sum(p.dim for p in self.moves)

    @property
    def slices(self) -> tuple[slice, ...]:
        """The part of x that is each move's."""
        out, at = [], 0
        for p in self.moves:
            out.append(slice(at, at + p.dim))
            at += p.dim
        return tuple(out)

    @property
    def x_names(self) -> tuple[str, ...]:
        """x's entries, named by move and joint: ``m1.v1`` … ``m3.t6``."""
        return sum((tuple(f"m{k + 1}.{name}" for name in p.x_names) for k, p in enumerate(self.moves)), ())

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """Each move's constraints, named by move, then the cycle's time."""
        return self._names

    def parts(self, x) -> list[np.ndarray]:
        """Each move's decision vectors of x: (p, d_k) per move."""
        x = self.checked_swarm(x)
        return [x[:, s] for s in self.slices]

    def fastest_motion(self) -> np.ndarray:
        """(n,) each joint's longest shortest move [s]."""
        return np.max([p.fastest_motion() for p in self.moves], axis=0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(d,) the moves' search boxes, concatenated."""
        boxes = [p.bounds() for p in self.moves]
        return np.concatenate([b[0] for b in boxes]), np.concatenate([b[1] for b in boxes])

    # -- time ----------------------------------------------------------------------------------
    def move_times(self, x) -> np.ndarray:
        """(p, m) each move's duration t_k [s]."""
        return np.stack([p.timing(xk).cycle_time for p, xk in zip(self.moves, self.parts(x), strict=True)], axis=1)

    def move_starts(self, x) -> np.ndarray:
        """(p, m) when each move starts [s]."""
        tk = self.move_times(x)
        held = np.cumsum(self.dwell[:-1])
        before = np.concatenate([np.zeros((tk.shape[0], 1)), np.cumsum(tk[:, :-1], axis=1)], axis=1)
        return held[None, :] + before

    def timing(self, x) -> Timing:
        """The cycle's timing: its time, and the moves' joints' start times t0 (p, m·n) [s];
        the other fields are every move's, side by side (p, m·n)."""
        parts = [p.timing(xk) for p, xk in zip(self.moves, self.parts(x), strict=True)]
        cat = {f.name: np.concatenate([getattr(t, f.name) for t in parts], axis=-1)
               for f in dataclasses.fields(Timing) if f.name != "cycle_time"}
        total = np.sum(np.stack([t.cycle_time for t in parts], axis=-1), axis=-1) + float(np.sum(self.dwell))
        return Timing(cycle_time=total, **cat)

    def segments(self, x) -> tuple[Segment, ...]:
        """The dwells and moves of one cycle x, in time order (dwells of 0 s left out)."""
        x = np.asarray(x, dtype=float)
        starts, tk = self.move_starts(x[None])[0], self.move_times(x[None])[0]
        out = []
        for k, p in enumerate(self.moves):
            if self.dwell[k] > 0:
                out.append(Segment("dwell", k, float(starts[k] - self.dwell[k]), float(starts[k]),
                                   float(self.hold_payload[k])))
            out.append(Segment("move", k, float(starts[k]), float(starts[k] + tk[k]), float(p.arm.payload)))
        end = float(starts[-1] + tk[-1])
        if self.dwell[-1] > 0:
            out.append(Segment("dwell", len(self.moves), end, end + float(self.dwell[-1]),
                               float(self.hold_payload[-1])))
        return tuple(out)

    def payload_at(self, x, t) -> np.ndarray:
        """(n_times,) what the arm carries at times t of cycle x [kg] (after the cycle: at its end)."""
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, float(self.hold_payload[0]))
        for s in self.segments(x):
            out[t >= s.start] = s.payload
        return out

    # -- evaluation ----------------------------------------------------------------------------
    def evaluate(self, x, refine: str = "near-limit") -> Evaluation:
        """Evaluate a swarm (see Problem.evaluate): f and P are the cycle's, dwells included;
        sigma holds each move's constraints, then the cycle's time; peaks are over the cycle,
        their times on its clock."""
        parts = self.parts(x)
        evs = [p.evaluate(xk, refine) for p, xk in zip(self.moves, parts, strict=True)]
        starts = self.move_starts(np.concatenate(parts, axis=1))
        total_p = evs[0].P.copy()
        f = evs[0].f.copy()
        for ev in evs[1:]:
            total_p += ev.P
            f += ev.f
        total_p += self._dwell_p
        f += float(np.dot(self.weights, self._dwell_p))
        peaks = np.stack([ev.peak_torque for ev in evs], axis=1)  # (p, m, n)
        times = np.stack([ev.peak_time for ev in evs], axis=1) + starts[:, :, None]
        which = np.argmax(peaks, axis=1)  # (p, n) the move of each joint's peak
        peak = np.take_along_axis(peaks, which[:, None, :], axis=1)[:, 0]
        peak_time = np.take_along_axis(times, which[:, None, :], axis=1)[:, 0]
        sampled = np.max(np.stack([ev.sampled_peak for ev in evs], axis=1), axis=1)
        hold = np.abs(self.hold_torque[self.dwell > 0])  # a dwell's torque is its stop's gravity torque
        if hold.size:
            top = hold.max(axis=0)
            peak = np.maximum(peak, top)
            sampled = np.maximum(sampled, top)
        cycle_time = np.sum(np.stack([ev.cycle_time for ev in evs], axis=1), axis=1) + float(np.sum(self.dwell))
        sigma = np.concatenate([ev.sigma for ev in evs] + [(cycle_time - self.cycle_cap)[:, None]], axis=1)
        return Evaluation(x=np.concatenate(parts, axis=1), f=f, P=total_p, sigma=sigma,
                          cycle_time=cycle_time, peak_torque=peak, peak_time=peak_time,
                          sampled_peak=sampled, names=self.constraint_names)

    def move_evaluations(self, x, refine: str = "all") -> list[Evaluation]:
        """Each move's own Evaluation of one cycle x (its clock starts at the move)."""
        return [p.evaluate(xk, refine) for p, xk in zip(self.moves, self.parts(x), strict=True)]

    def move_rows(self, x) -> list[dict]:
        """Each move of one cycle x: from and to which stop, what it carries [kg], when it starts
        and how long it lasts [s], its cost f [N²·m²·s], its peak torques (n,) [N·m] and the
        dwell at its end [s] with that dwell's cost."""
        x = np.asarray(x, dtype=float)
        starts = self.move_starts(x[None])[0]
        rows = []
        for k, ev in enumerate(self.move_evaluations(x)):
            hold = float(np.dot(self.weights, self.hold_torque[k + 1] ** 2) * self.dwell[k + 1])
            rows.append({"move": k + 1, "from": self.stops[k], "to": self.stops[k + 1],
                         "payload": float(self.moves[k].arm.payload), "start": float(starts[k]),
                         "duration": float(ev.cycle_time[0]), "f": float(ev.f[0]),
                         "peak_torque": ev.peak_torque[0], "dwell": float(self.dwell[k + 1]), "dwell_f": hold})
        return rows

    # -- the planned motion --------------------------------------------------------------------
    def trajectory(self, x, t):
        """The planned joint trajectory of one cycle x (d,) at times t (n_times,) [s]:
        q, qd, qdd of shape (n_times, n) [rad, rad/s, rad/s²], at rest at the stops."""
        x = np.asarray(x, dtype=float)
        if x.ndim != 1:
            return tuple(np.stack(a) for a in zip(*(self.trajectory(xi, t) for xi in x), strict=True))
        t = np.asarray(t, dtype=float)
        starts = self.move_starts(x[None])[0]
        q, qd, qdd = (np.empty(t.shape + (self.n,)) for _ in range(3))
        k_of = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.moves) - 1)
        for k, (p, s) in enumerate(zip(self.moves, self.slices, strict=True)):
            at = k_of == k
            if at.any():
                q[at], qd[at], qdd[at] = p.trajectory(x[s], t[at] - starts[k])
        return q, qd, qdd

    def torques(self, x, t) -> np.ndarray:
        """(n_times, n) the analytic inverse dynamics along the plan of x at times t [N·m], each
        stretch with what the arm carries then."""
        q, qd, qdd = self.trajectory(x, t)
        m = self.payload_at(x, t)
        tau = np.empty_like(q)
        for mass in np.unique(m):
            at = m == mass
            tau[at] = backend.inverse_dynamics(q[at], qd[at], qdd[at], self.arm.replace(payload=float(mass)))
        return tau
