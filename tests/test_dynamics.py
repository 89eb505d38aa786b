"""Closed-form Lagrange dynamics against invariants and closed-form cases.

The comparison with MuJoCo's mj_inverse lives in test_regress.py.
"""

import numpy as np
import pytest

from workcycle.optimizer.arm.dynamics import (
    bias_forces,
    gravity_torque,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    potential_energy,
)
from workcycle.optimizer.arm.kinematics import joint_positions
from workcycle.optimizer.arm.params import PAPER_ARM, ArmParams
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.motion.profile import scurve

_FD_STEP = 1e-6  # s
_ENERGY_TOL = 1e-7  # W of ~100 W: O(h²·d³E/dt³) truncation, larger next to jerk kinks
_ROUNDOFF = 1e-12  # N·m

RNG_ARM = ArmParams(lengths=(0.3, 0.8, 0.6), masses=(1.0, 2.0, 1.5), com=(0.1, 0.3, 0.25),
                    inertia=((0.02, 0.02, 0.03), (0.10, 0.12, 0.03), (0.05, 0.052, 0.004)),
                    payload=0.7, gravity=9.81)


@pytest.mark.parametrize("arm", [PAPER_ARM, RNG_ARM])
def test_energy_balance_along_a_trajectory(arm):
    """d/dt (T + V) = q̇·M along any motion."""
    qa, qb = np.array([-0.266, -0.607, -1.928]), np.array([1.004, 0.507, 1.676])
    x = np.array([0.9, 1.0, 1.1, 0.0, 0.3, 0.1])
    ta, tz = np.full(3, 0.05), np.full(3, 0.1)
    t = np.linspace(0.01, 4.0, 1500)
    q, qd, qdd = scurve(t, x, qa, qb - qa, ta, tz)
    power = np.sum(qd * inverse_dynamics(q, qd, qdd, arm), axis=-1)

    def energy(tt):
        qq, qqd, _ = scurve(tt, x, qa, qb - qa, ta, tz)
        return kinetic_energy(qq, qqd, arm) + potential_energy(qq, arm)

    dedt = (energy(t + _FD_STEP) - energy(t - _FD_STEP)) / (2 * _FD_STEP)
    assert np.max(np.abs(power)) > 10.0  # the test means something
    np.testing.assert_allclose(dedt, power, atol=_ENERGY_TOL)


def test_kinetic_energy_from_first_principles():
    """½ q̇ᵀ M q̇ equals Σ ½ m |v_c|² + ½ ωᵀ J ω computed from the link frames."""
    rng = np.random.default_rng(11)
    arm = RNG_ARM
    l1, l2, l3 = arm.lengths
    m1, m2, m3 = arm.masses
    r1, r2, r3 = arm.com
    for _ in range(20):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
        e_r = np.array([np.cos(q[0]), np.sin(q[0]), 0.0])
        e_t = np.array([-np.sin(q[0]), np.cos(q[0]), 0.0])
        e_z = np.array([0.0, 0.0, 1.0])
        h = 1e-6

        def points(qq):
            pts = joint_positions(qq, arm)
            d2 = (pts[2] - pts[1]) / l2
            d3 = (pts[3] - pts[2]) / l3
            return [pts[1] + r2 * d2, pts[2] + r3 * d3, pts[3]]

        vel = [(a - b) / (2 * h) for a, b in zip(points(q + h * qd), points(q - h * qd), strict=True)]
        t = 0.5 * (m2 * vel[0] @ vel[0] + m3 * vel[1] @ vel[1] + arm.payload * vel[2] @ vel[2])
        t += 0.5 * arm.inertia[0][2] * qd[0] ** 2
        for th, w_plane, J in ((q[1], qd[1], arm.inertia[1]), (q[1] + q[2], qd[1] + qd[2], arm.inertia[2])):
            z_l = np.sin(th) * e_r + np.cos(th) * e_z
            x_l = np.cos(th) * e_r - np.sin(th) * e_z
            omega = qd[0] * e_z + w_plane * e_t
            t += 0.5 * (J[0] * (omega @ x_l) ** 2 + J[1] * (omega @ e_t) ** 2 + J[2] * (omega @ z_l) ** 2)
        assert kinetic_energy(q, qd, arm) == pytest.approx(t, rel=1e-8)


def test_static_torque_is_gravity():
    rng = np.random.default_rng(5)
    q = rng.uniform(-3, 3, (100, 3))
    z = np.zeros_like(q)
    np.testing.assert_allclose(inverse_dynamics(q, z, z, PAPER_ARM), gravity_torque(q, PAPER_ARM), atol=_ROUNDOFF)
    np.testing.assert_allclose(bias_forces(q, z, PAPER_ARM), gravity_torque(q, PAPER_ARM), atol=_ROUNDOFF)


def test_gravity_closed_form_cases():
    g = PAPER_ARM.gravity
    # arm straight up: no gravity torque
    np.testing.assert_allclose(gravity_torque([0.3, 0.0, 0.0], PAPER_ARM), 0.0, atol=_ROUNDOFF)
    # arm horizontal: joint 2 carries every moment about its axis
    tau = gravity_torque([0.0, np.pi / 2, 0.0], PAPER_ARM)
    m2 = g * (1.2 * 0.5 + 1.0 * 1.5 + 2.0 * 2.0)
    m3 = g * (1.0 * 0.5 + 2.0 * 1.0)
    np.testing.assert_allclose(tau, [0.0, -m2, -m3], atol=_ROUNDOFF)


def test_potential_energy_gradient_is_gravity():
    rng = np.random.default_rng(2)
    q = rng.uniform(-3, 3, (50, 3))
    h = 1e-6
    grad = np.stack([(potential_energy(q + h * e, PAPER_ARM) - potential_energy(q - h * e, PAPER_ARM)) / (2 * h)
                     for e in np.eye(3)], axis=-1)
    np.testing.assert_allclose(grad, gravity_torque(q, PAPER_ARM), atol=1e-7)


def test_mass_matrix_symmetric_positive_definite_and_consistent():
    rng = np.random.default_rng(9)
    q = rng.uniform(-np.pi, np.pi, (500, 3))
    m = mass_matrix(q, PAPER_ARM)
    np.testing.assert_array_equal(m, np.swapaxes(m, -1, -2))
    assert np.all(np.linalg.eigvalsh(m) > 0)
    np.testing.assert_array_equal(m[:, 0, 1:], 0.0)  # joint 1 decouples
    # M·q̈ is the acceleration-dependent part of the inverse dynamics
    qd, qdd = rng.uniform(-2, 2, (2, 500, 3))
    lin = inverse_dynamics(q, qd, qdd, PAPER_ARM) - inverse_dynamics(q, qd, 0 * qdd, PAPER_ARM)
    np.testing.assert_allclose(lin, np.einsum("nij,nj->ni", m, qdd), atol=_ROUNDOFF)


def test_batched_equals_one_at_a_time():
    rng = np.random.default_rng(4)
    q, qd, qdd = rng.uniform(-3, 3, (3, 4, 5, 3))
    batch = inverse_dynamics(q, qd, qdd, PAPER_ARM)
    assert batch.shape == (4, 5, 3)
    for i in range(4):
        for j in range(5):
            np.testing.assert_array_equal(batch[i, j], inverse_dynamics(q[i, j], qd[i, j], qdd[i, j], PAPER_ARM))


def test_shape_errors_name_the_argument():
    with pytest.raises(InputError, match=r"^qd: expected shape \(\.\.\., 3\), got \(2,\)$") as e:
        inverse_dynamics(np.zeros(3), np.zeros(2), np.zeros(3), PAPER_ARM)
    assert e.value.field == "qd"


def test_bad_arm_names_the_parameter():
    with pytest.raises(InputError) as e:
        PAPER_ARM.replace(com=(0.2, 1.5, 0.5))
    assert (e.value.field, e.value.reason) == ("com", "offset of link 2 must lie on the link, in [0, 1.0]")
