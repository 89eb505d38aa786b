"""Robustness of a plan over a box of plants: the same cycle replayed on every vertex of the box
and on seeded random plants inside it, each judged by what matters for that plant.

The box is a scenario's ``[uncertainty]`` (:class:`workcycle.optimizer.arm.uncertainty.Uncertainty`),
or for ``workcycle validate --perturb`` of a scenario without one, the ranges given there
(:class:`PerturbationRanges`). Its vertices: the payload at either end of its range, each link's
mass scale at either end, and the damping, friction and armature of every joint either all at
0 or all at their bound. A joint's damping, friction and armature enter that joint's torque
alone, so these vertices hold, for every joint, each corner of its own effects with every corner
of the payload and links: the plants on which each joint needs its most torque.

A perturbed plant differs from the analytic model by construction, so it is judged on:

* the torque it needs along the plan (MuJoCo's inverse dynamics of that plant) against the limits;
* saturation of the commanded torque;
* tracking and the final position, against thresholds for perturbed plants (the scenario's
  ``uncertainty.max_tracking_error`` and ``max_final_error``, or where those are 0, derived
  from the PD gains and the box: :func:`perturbed_thresholds`);
* simulation warnings and contacts, as any replay.

The fidelity check (applied minus analytic torque) is the nominal plant's only.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import TYPE_CHECKING

import numpy as np

from workcycle.optimizer.arm.backend import closed_form
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.schema import FIELDS

if TYPE_CHECKING:  # the replays load MuJoCo and the kernels numba: only where they run (below)
    from workcycle.optimizer.scenario.loader import Scenario
    from workcycle.sim.plant.model import Plant
    from workcycle.sim.validate.checks import ValidationReport

__all__ = ["DERIVED_MARGIN", "PAYLOAD_SHARE", "PerturbationRanges", "RobustnessReport", "box_plants",
           "perturbed_thresholds", "robustness", "scenario_box"]

#: A derived threshold is this many times the static error the box's largest torque deviation
#: causes against the PD gains (kp·e = Δτ): room for the dynamic response and the coupling
#: between joints, which the static estimate leaves out.
DERIVED_MARGIN = 2.0


#: The payload's half-width of :class:`PerturbationRanges` where none is given: this share of
#: the nominal payload (±10 %).
PAYLOAD_SHARE = 0.1


@dataclasses.dataclass(frozen=True)
class PerturbationRanges:
    """A box given as ranges, for ``workcycle validate --perturb`` of a scenario without
    ``[uncertainty]``. The ranges have the units and bounds of the ``[uncertainty]`` fields they
    stand for (:data:`workcycle.optimizer.config.schema.FIELDS`).

    Attributes:
      payload: half-width of the payload's range [kg]: the payload lies in nominal ± payload
        (None: :data:`PAYLOAD_SHARE` of the nominal payload, ±10 %).
      damping: viscous damping of each joint in [0, damping] N·m·s/rad (default 0.1).
      friction: dry friction of each joint in [0, friction] N·m (default 0.1).
      armature: rotor inertia of each joint in [0, armature] kg·m² (default 0.01).
    Raises:
      InputError: ``ranges.<name>`` for a range that is not finite, below 0 or above its field's bound.
    """

    payload: float | None = None
    damping: float = 0.1
    friction: float = 0.1
    armature: float = 0.01

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is None and f.name == "payload":
                continue
            hi = FIELDS["uncertainty"][f.name].hi
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v <= hi):
                raise InputError(f"ranges.{f.name}", f"must be a finite number in [0, {hi:g}], got {v!r}")

    def box(self, payload: float, n: int) -> Uncertainty:
        """The box of an arm of n joints carrying ``payload`` [kg].

        Raises:
          InputError: ``ranges.payload`` when its range reaches below 0 kg.
        """
        half = PAYLOAD_SHARE * payload if self.payload is None else float(self.payload)
        if half > payload:
            raise InputError("ranges.payload", f"the range ±{half:g} kg reaches below 0 kg from the "
                             f"payload's {payload:g} kg")
        return Uncertainty(payload=half, mass_scale=np.zeros(n), damping=np.full(n, self.damping),
                           friction=np.full(n, self.friction), armature=np.full(n, self.armature))


def scenario_box(scenario: Scenario, ranges: PerturbationRanges | None = None) -> Uncertainty:
    """The box a scenario's plan is replayed over: its [uncertainty], else ``ranges`` (default
    :class:`PerturbationRanges`)."""
    box = scenario.problem.uncertainty
    if not box.empty and ranges is None:
        return box
    return (ranges or PerturbationRanges()).box(scenario.problem.arm.payload, scenario.problem.n)


def _scaled(plant: Plant, payload: float, scales, **effects) -> Plant:
    """The plant with the payload, its links' masses and inertias scaled (scales: (n,) factors)
    and the joint effects given: a 3R arm's numbers, or a chain's and its file's bodies alike."""
    arm = plant.arm.replace(payload=payload)
    scales = np.asarray(scales, dtype=float)
    if not np.any(scales != 1.0):
        return dataclasses.replace(plant, arm=arm, **effects)
    if closed_form(arm):
        arm = arm.replace(masses=tuple(m * s for m, s in zip(arm.masses, scales, strict=True)),
                          inertia=tuple(tuple(v * s for v in row) for row, s in zip(arm.inertia, scales, strict=True)))
        return dataclasses.replace(plant, arm=arm, **effects)
    arm = arm.replace(mass=arm.mass * scales, inertia=arm.inertia * scales[:, None, None])
    return dataclasses.replace(plant, arm=arm, mass_scale=tuple(float(s) for s in scales), **effects)


def box_plants(nominal: Plant, box: Uncertainty, n_random: int, seed: int) -> tuple[tuple[Plant, str], ...]:
    """The plants a plan is replayed on: every vertex of the box (see the module docstring),
    then n_random plants drawn uniformly inside it with numpy.random.default_rng(seed).

    Returns:
      (plant, "vertex" or "random") pairs, vertices first.
    """
    n, payload = nominal.arm.n, nominal.arm.payload
    zero = np.zeros(n)
    axes = [[payload - box.payload, payload + box.payload] if box.payload else [payload]]
    axes += [[1.0 - s, 1.0 + s] if s else [1.0] for s in box.mass_scale]
    axes += [[zero, v] if v.any() else [zero] for v in (box.damping, box.friction, box.armature)]
    out = []
    for corner in itertools.product(*axes):
        p, scales, (b, f, a) = corner[0], corner[1:1 + n], corner[1 + n:]
        out.append((_scaled(nominal, p, scales, damping=tuple(b), frictionloss=tuple(f), armature=tuple(a)),
                    "vertex"))
    rng = np.random.default_rng(seed)
    for _ in range(n_random):
        p = payload + rng.uniform(-box.payload, box.payload)
        scales = 1.0 + rng.uniform(-box.mass_scale, box.mass_scale)
        b, f, a = (rng.uniform(0.0, v) for v in (box.damping, box.friction, box.armature))
        out.append((_scaled(nominal, p, scales, damping=tuple(b), frictionloss=tuple(f), armature=tuple(a)),
                    "random"))
    return tuple(out)


def perturbed_thresholds(scenario: Scenario, x, box: Uncertainty) -> tuple[float, float]:
    """The tracking [rad] and final-position [m] thresholds of perturbed plants.

    A field of [uncertainty] that is not 0 is used as it is. Otherwise it is derived: over the
    plan, the box changes joint j's torque by at most Δτ_j(t) = Σ_k |∂τ_j/∂π_k|·(full width_k),
    which the PD loop takes up with a static error Δτ_j / kp_j. The tracking threshold is
    DERIVED_MARGIN times the largest such error; the final one DERIVED_MARGIN times Σ_j r_j·e_j
    at t_k, r_j the distance from joint j to the end effector at B. Neither is below the
    nominal plant's threshold.
    """
    from workcycle.optimizer.arm import backend as arms
    from workcycle.sim.validate.replay import plan

    vs, us, pr = scenario.validation, scenario.uncertainty, scenario.problem
    p = plan(scenario, x)
    rows = pr.box_rows if box is pr.uncertainty else arms.box_rows(box, pr.arm)
    dev = sum((2.0 * np.abs(tau) for tau in arms.row_torques(rows, p.q, p.qd, p.qdd, pr.arm)), np.zeros_like(p.q))
    dev = dev + box.damping * np.abs(p.qd) + box.friction + box.armature * np.abs(p.qdd)
    kp = np.asarray(vs.kp, dtype=float)
    err = dev / np.where(kp > 0, kp, np.inf)
    tracking = us.max_tracking_error or max(vs.max_tracking_error, DERIVED_MARGIN * float(err.max()))
    pts = arms.skeleton(pr.q_end, pr.arm)
    reach = np.linalg.norm(pts[-1] - pts[:-1], axis=-1)[-pr.n:]  # from each joint's point to the tip
    final = us.max_final_error or max(vs.max_final_error, DERIVED_MARGIN * float(reach @ err[p.end_index]))
    return float(tracking), float(final)


@dataclasses.dataclass(frozen=True, eq=False)
class RobustnessReport:
    """A plan replayed over a box of plants.

    Attributes:
      seed: the seed of the random plants.  box: the box.
      thresholds: (tracking [rad], final position [m]) applied to the perturbed plants.
      kinds: "vertex" or "random", one per report.
      reports: one ValidationReport per plant (replays not kept).
    """

    seed: int
    box: Uncertainty
    thresholds: tuple[float, float]
    kinds: tuple[str, ...]
    reports: tuple[ValidationReport, ...]

    @property
    def plants(self) -> int:
        return len(self.reports)

    @property
    def passed(self) -> int:
        return sum(r.passed for r in self.reports)

    @property
    def vertices(self) -> int:
        return self.kinds.count("vertex")

    @property
    def vertices_passed(self) -> int:
        return sum(r.passed for r, k in zip(self.reports, self.kinds, strict=True) if k == "vertex")

    @property
    def first_failures(self) -> dict[str, int]:
        """Check label -> how many plants fail it first."""
        out: dict[str, int] = {}
        for r in self.reports:
            if r.first_failure is not None:
                out[r.first_failure.label] = out.get(r.first_failure.label, 0) + 1
        return out

    def to_dict(self) -> dict:
        """The object of ``--perturb``'s JSON (plain and NumPy values, as ValidationReport.to_dict)."""
        b = self.box
        return {
            "plants": self.plants,
            "passed": self.passed,
            "vertices": self.vertices,
            "vertices_passed": self.vertices_passed,
            "seed": self.seed,
            "box": {"payload": b.payload, "mass_scale": b.mass_scale, "damping": b.damping,
                    "friction": b.friction, "armature": b.armature},
            "max_tracking_error": self.thresholds[0],
            "max_final_error": self.thresholds[1],
            "first_failures": self.first_failures,
            "results": [{**r.plant.to_dict(), "kind": k, "passed": r.passed,
                         "first_failure": r.first_failure.label if r.first_failure else None,
                         "peak_required_torque": r.peak_required_torque,
                         "max_tracking_error": r.max_tracking_error,
                         "reasons": list(r.reasons)} for r, k in zip(self.reports, self.kinds, strict=True)],
        }


def robustness(scenario: Scenario, x, n: int | None = None, seed: int = 0, ranges: PerturbationRanges | None = None,
               open_loop: bool = False, feedforward: str = "midpoint") -> RobustnessReport:
    """Replay x on every vertex of the box and n random plants in it (n None: the scenario's
    ``uncertainty.plants``), each judged as a perturbed plant (module docstring).

    The box is the scenario's [uncertainty], or ``ranges`` where given or where the scenario
    has none (see :func:`scenario_box`).
    """
    from workcycle.sim.plant.model import Plant
    from workcycle.sim.validate.checks import validate

    box = scenario_box(scenario, ranges)
    nominal = Plant.of(scenario)
    count = scenario.uncertainty.plants if n is None else n
    cases = box_plants(nominal, box, count, seed)
    thresholds = perturbed_thresholds(scenario, x, box)
    reports = tuple(validate(scenario, x, open_loop=open_loop, plant=p, keep_replay=False,
                             feedforward=feedforward, perturbed=thresholds) for p, _ in cases)
    return RobustnessReport(seed=seed, box=box, thresholds=thresholds, kinds=tuple(k for _, k in cases),
                            reports=reports)
