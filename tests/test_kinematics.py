import math

import numpy as np
import pytest

from workcycle.optimizer.arm.kinematics import (
    UnreachableError,
    branch_of,
    end_effector,
    inverse_kinematics,
    joint_positions,
)
from workcycle.optimizer.arm.params import PAPER_ARM
from workcycle.optimizer.base.errors import InputError

_TAB1 = 1e-3  # Tab. 1 prints 3 decimals
_ROUNDTRIP = 1e-12  # round-off

A_XYZ, B_XYZ = [-1.1, 0.3, 0.4], [0.7, 1.1, 0.7]
A_Q, B_Q = [-0.266, -0.607, -1.928], [1.004, 0.507, 1.676]


def test_ik_reproduces_tab1():
    np.testing.assert_allclose(inverse_kinematics(A_XYZ, -1, -1, PAPER_ARM), A_Q, atol=_TAB1)
    np.testing.assert_allclose(inverse_kinematics(B_XYZ, 1, 1, PAPER_ARM), B_Q, atol=_TAB1)


def test_fk_of_tab1_joints_gives_tab1_points():
    np.testing.assert_allclose(end_effector(A_Q, PAPER_ARM), A_XYZ, atol=2e-3)
    np.testing.assert_allclose(end_effector(B_Q, PAPER_ARM), B_XYZ, atol=2e-3)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("elbow", [1, -1])
def test_fk_ik_round_trip(elbow):
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(400):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi, np.pi), elbow * rng.uniform(0.05, 3.0)])
        p = end_effector(q, PAPER_ARM)
        if math.hypot(p[0], p[1]) < 1e-3:
            continue
        reach, e = branch_of(q, PAPER_ARM)
        assert e == elbow
        q2 = inverse_kinematics(p, reach, e, PAPER_ARM)
        np.testing.assert_allclose(end_effector(q2, PAPER_ARM), p, atol=_ROUNDTRIP)
        np.testing.assert_allclose(_wrap(q2 - q), 0.0, atol=1e-9)  # angles: conditioning of acos
        checked += 1
    assert checked > 350


def test_joint_positions_chain_lengths():
    rng = np.random.default_rng(3)
    q = rng.uniform(-3, 3, (50, 3))
    pts = joint_positions(q, PAPER_ARM)
    seg = np.linalg.norm(np.diff(pts, axis=-2), axis=-1)
    np.testing.assert_allclose(seg, np.broadcast_to(PAPER_ARM.lengths, seg.shape), atol=_ROUNDTRIP)


def test_unreachable_point_names_the_point():
    with pytest.raises(UnreachableError) as e:
        inverse_kinematics([3.0, 0.0, 0.4], 1, 1, PAPER_ARM, name="task.end")
    assert str(e.value) == (
        "task.end: (3, 0, 0.4) m is out of reach: its distance 3 m from joint 2 is outside [0, 2] m"
    )
    assert isinstance(e.value, InputError) and e.value.field == "task.end"
    assert e.value.reason.startswith("(3, 0, 0.4) m is out of reach")


def test_point_on_base_axis_is_rejected():
    with pytest.raises(UnreachableError, match=r"^point: lies on the base axis"):
        inverse_kinematics([0.0, 0.0, 1.0], 1, 1, PAPER_ARM)


def test_branch_must_be_a_sign():
    with pytest.raises(InputError, match=r"^point: elbow must be \+1 or -1, got 0$") as e:
        inverse_kinematics(A_XYZ, 1, 0, PAPER_ARM)
    assert (e.value.field, e.value.reason) == ("point", "elbow must be +1 or -1, got 0")
