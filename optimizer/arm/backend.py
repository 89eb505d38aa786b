"""The arm of a problem, whichever model describes it: the paper's 3R arm in closed form
(:class:`workcycle.optimizer.arm.params.ArmParams`) or a general serial chain
(:class:`workcycle.optimizer.arm.chain.Chain`). This module is the one place that asks which:
it picks the torque back end (:func:`torque_backend`, the kernel's torque block, and the arrays
the kernel takes, :func:`kernel_plant`), and every function here is batched over leading axes and
takes the arm last, as the two models' own functions do.

A box of plants (:class:`workcycle.optimizer.arm.uncertainty.Uncertainty`) enters through its
rows (:func:`box_rows`): the torque is linear in the inertial parameters, so the torque of a row,
Δ_k·∂τ/∂π_k, is that of the arm with the one parameter Δ_k and every other zero (the 3R arm's
lumped coefficients; a chain with only the payload's or one link's mass and inertia, gravity
included). The worst case over the box is then exact (:func:`worst_case`).
"""

from __future__ import annotations

import numpy as np

from workcycle.optimizer.arm import chain, dynamics, kinematics
from workcycle.optimizer.arm.chain import Chain
from workcycle.optimizer.arm.params import ArmParams, dynamics_coefficients
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.base.errors import InputError

__all__ = ["BACKENDS", "Arm", "box_rows", "check_arm", "closed_form", "end_effector", "gravity_torque",
           "inverse_dynamics", "joint_effects", "kernel_plant", "link_inertials", "mass_matrix", "row_torques",
           "skeleton", "torque_backend", "without", "worst_case"]

#: The torque back ends, by the names of their kernels (workcycle.optimizer.kernels).
BACKENDS = ("closed_form", "chain")

#: Either model of an arm; both have ``n`` (the number of joints), ``payload`` and ``replace``.
Arm = ArmParams | Chain


def inverse_dynamics(q, qd, qdd, arm: Arm) -> np.ndarray:
    """Joint torques of states: q, qd, qdd (..., n) [rad, rad/s, rad/s²] -> (..., n) [N·m]."""
    if isinstance(arm, Chain):
        return chain.inverse_dynamics(q, qd, qdd, arm)
    return dynamics.inverse_dynamics(q, qd, qdd, arm)


def mass_matrix(q, arm: Arm) -> np.ndarray:
    """Joint-space mass matrices: q (..., n) [rad] -> (..., n, n) [kg·m²]."""
    if isinstance(arm, Chain):
        return chain.mass_matrix(q, arm)
    return dynamics.mass_matrix(q, arm)


def gravity_torque(q, arm: Arm) -> np.ndarray:
    """Torques that hold the arm still: q (..., n) [rad] -> (..., n) [N·m]."""
    if isinstance(arm, Chain):
        return chain.gravity_torque(q, arm)
    return dynamics.gravity_torque(q, arm)


def end_effector(q, arm: Arm) -> np.ndarray:
    """End-effector (site) positions: q (..., n) [rad] -> (..., 3) [m], base frame."""
    if isinstance(arm, Chain):
        return chain.positions(q, arm)[1]
    return kinematics.end_effector(q, arm)


def skeleton(q, arm: Arm) -> np.ndarray:
    """Points to draw the arm through, base to end effector: q (..., n) [rad] -> (..., m, 3) [m].

    For the 3R arm, the base, joints 2 and 3 and the end effector (m = 4); for a chain, the base,
    each body frame's origin and the site (m = n + 2).
    """
    if isinstance(arm, Chain):
        return chain.frame_origins(q, arm)
    return kinematics.joint_positions(q, arm)


def link_inertials(arm: Arm) -> np.ndarray:
    """(n, 4) each link's mass [kg] and principal inertias about its centre of mass [kg·m²]."""
    if isinstance(arm, Chain):
        return np.column_stack([arm.mass, np.linalg.eigvalsh(arm.inertia)])
    return np.column_stack([arm.masses, np.asarray(arm.inertia, dtype=float)])


def joint_effects(arm: Arm) -> dict[str, np.ndarray]:
    """The arm's own joint effects, name -> (n,): armature [kg·m²], damping [N·m·s/rad] and
    frictionloss [N·m] (a chain's, read from its file; zeros for the 3R arm, which has none)."""
    if isinstance(arm, Chain):
        return {name: getattr(arm, name) for name in chain.JOINT_EFFECTS}
    return {name: np.zeros(arm.n) for name in chain.JOINT_EFFECTS}


def without(arm: Arm, *effects: str) -> Arm:
    """The arm with some of its joint effects (names of :func:`joint_effects`) set to 0."""
    if isinstance(arm, Chain) and effects:
        return arm.replace(**{name: np.zeros(arm.n) for name in effects})
    return arm


def check_arm(arm) -> None:
    """Raise InputError("arm") unless arm is an arm model."""
    if not isinstance(arm, (ArmParams, Chain)):
        raise InputError("arm", f"expected ArmParams or Chain, got {type(arm).__name__}")


def torque_backend(arm: Arm) -> str:
    """The kernel whose torque block computes the arm's torques (one of :data:`BACKENDS`): the
    closed form for the paper's 3R arm, the recursive Newton-Euler passes for any other chain."""
    return "closed_form" if isinstance(arm, ArmParams) else "chain"


def closed_form(arm: Arm) -> bool:
    """Whether the arm is the paper's 3R arm in closed form (:func:`torque_backend`), whose
    numbers (ArmParams) are the scenario's own and are written into its MJCF, and for which the
    3R's own tools exist (inverse kinematics by reach and elbow, the spline's exact polish); a
    chain's numbers are those its MJCF gives."""
    return torque_backend(arm) == "closed_form"


def box_rows(box: Uncertainty, arm: Arm):
    """The box's rows for the arm's back end, each a model whose torque is Δ_k·∂τ/∂π_k (rows of
    zero width left out): (r, 8) lumped coefficients of the 3R arm, or a tuple of r chains (the
    payload's, with a point mass Δ at the site alone, then each scaled link's, with that link's
    mass and inertia times its scale alone)."""
    box.check(arm)
    if isinstance(arm, ArmParams):
        return box.coefficient_rows(arm)
    zeros = np.zeros(arm.n)
    rows = []
    rigid = arm.rigid()  # a row's torque is its parameter's alone: no joint effects
    if box.payload:
        rows.append(rigid.replace(mass=zeros, inertia=np.zeros((arm.n, 3, 3)), payload=box.payload))
    for i, s in enumerate(box.mass_scale):
        if s:
            keep = np.arange(arm.n) == i
            rows.append(rigid.replace(mass=np.where(keep, s * arm.mass, 0.0),
                                    inertia=np.where(keep[:, None, None], s * arm.inertia, 0.0), payload=0.0))
    return tuple(rows)


def row_torques(rows, q, qd, qdd, arm: Arm) -> np.ndarray:
    """(r, ..., n) the torques of a box's rows (:func:`box_rows`) at states q, qd, qdd (..., n)
    [N·m]; (0,) without rows."""
    if len(rows) == 0:
        return np.zeros(0)
    if isinstance(arm, Chain):
        return np.array([chain.inverse_dynamics(q, qd, qdd, r) for r in rows])
    return np.array([dynamics.inverse_dynamics(q, qd, qdd, r) for r in rows])


def worst_case(box: Uncertainty, rows, q, qd, qdd, arm: Arm) -> np.ndarray:
    """The worst |τ_j| over the box along states q, qd, qdd (..., n) [rad, rad/s, rad/s²] ->
    (..., n) [N·m]: :meth:`Uncertainty.worst_torque` with the rows' torques, plus a chain's whole
    static friction where a joint is at rest (the bound the kernels' peaks use)."""
    tau = inverse_dynamics(q, qd, qdd, arm)
    worst = box.worst_torque(tau, qd, qdd, row_torques(rows, q, qd, qdd, arm))
    if isinstance(arm, Chain) and arm.frictionloss.any():  # at rest, the chain's whole static friction
        worst = worst + chain.static_friction(qd, arm)
    return worst


def kernel_plant(arm: Arm, box: Uncertainty, rows) -> tuple:
    """The plant tuple the arm's kernel takes (workcycle.optimizer.kernels), its box included:
    for the 3R arm (k, rows, terms); for a chain its kernel_arrays, then the rows' moment,
    inertia and mass stacked, then terms, then the chain's own joint effects
    (:func:`workcycle.optimizer.arm.chain.effect_arrays`). terms is (3, n) of the box's joint
    effects' half-widths (zeros where it has rows but none), or (3, 0) for an empty box."""
    effects = box.damping.any() or box.friction.any() or box.armature.any()
    # With rows, the kernels read terms for every joint: zeros where the box has no joint effects.
    terms = np.ascontiguousarray(box.joint_terms()) if effects or len(rows) else np.zeros((3, 0))
    if isinstance(arm, ArmParams):
        return dynamics_coefficients(arm), np.ascontiguousarray(np.reshape(rows, (-1, 8))), terms
    n = arm.n
    stacked = [chain.kernel_arrays(r)[2:5] for r in rows]
    row_arrays = tuple(np.ascontiguousarray(np.array([a[k] for a in stacked]).reshape((len(rows), *shape)))
                       for k, shape in enumerate(((n, 3), (n, 6), (n,))))
    return (*chain.kernel_arrays(arm), *row_arrays, terms, chain.effect_arrays(arm))
