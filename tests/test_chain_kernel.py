"""The chain kernel (optimizer/kernels/chain.py) against the 3R kernel (closed_form.py) on the paper's arm, and
against chain.inverse_dynamics along the planned trajectory on the UR5e."""

from __future__ import annotations

import dataclasses
import hashlib
import math
from pathlib import Path

import mujoco
import numba
import numpy as np
import pytest

from workcycle.optimizer.arm import chain, chain_rnea
from workcycle.optimizer.arm.backend import kernel_plant
from workcycle.optimizer.arm.params import dynamics_coefficients
from workcycle.optimizer.arm.uncertainty import Uncertainty
from workcycle.optimizer.kernels import chain as chain_kernel
from workcycle.optimizer.kernels import closed_form, skeleton
from workcycle.optimizer.motion import profile
from workcycle.optimizer.motion.profile import CYCLOIDAL, QUINTIC, SCURVE, TRAPEZOID
from workcycle.optimizer.scenario.loader import ASSETS, load
from workcycle.sim.plant.chain_model import chain_from_model
from workcycle.sim.plant.mjcf import EE_SITE
from workcycle.sim.plant.model import build_model

#: The chain kernel against the 3R kernel (same profile, same rules; the torques differ by the
#: round-off of two exact models of the same arm, and the chain kernel's sample times by that of
#: its blocks' shifted start): relative agreement of ∫τ² and of the peaks. Measured: 3e-15.
REL_3R = 1e-12
#: Peak times: a refined peak's location is where two round-off-close golden-section searches
#: stop on a flat top, |Δt| ~ sqrt(2·Δτ/|τ̈|), ~1e-7 s for Δτ ~ 1e-13 N·m and |τ̈| ~ 10 N·m/s².
#: Measured: 3e-9 s. Far below the sampling step (5 ms).
PEAK_TIME_TOL = 1e-6
#: The kernel against a Simpson integral of chain.inverse_dynamics on the kernel's grid, the
#: profile from profile.joint_motion: same formulas in another order, round-off only.
REL_REFERENCE = 1e-12
#: A torque at a refined peak time against inverse_dynamics at that time [N·m] (round-off).
TAU_TOL = 1e-9

def _read_only(a) -> np.ndarray:
    """A read-only copy: the kernel is called with Problem's read-only q_start and models, and
    each combination of writable and read-only arguments compiles the kernel anew (~15 s)."""
    a = np.array(a)
    a.flags.writeable = False
    return a


UR5E_START = _read_only([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
UR5E_END = np.array([1.5, -1.0, 1.0, -2.0, -1.2, 0.8])
UR5E_LIMITS = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])


def _outputs(p, n):
    return [np.empty((p, n)) for _ in range(4)]


@pytest.fixture(scope="module", params=["payload at the site", "payload as a body"])
def paper(request):
    """The paper problem, and its arm as a Chain: read without the payload body and given the
    3R arm's payload at the site, or read with the payload body (which the chain folds into its
    last link)."""
    pr = load().problem
    if request.param == "payload at the site":
        empty = build_model(dataclasses.replace(pr.arm, payload=0.0))
        arm = chain_from_model(empty, EE_SITE).replace(payload=pr.arm.payload)
        assert arm.payload == pr.arm.payload > 0
    else:
        arm = chain_from_model(build_model(pr.arm), EE_SITE)
        assert arm.payload == 0.0 and arm.mass[-1] == pr.arm.masses[-1] + pr.arm.payload
    return pr, arm


@pytest.fixture(scope="module")
def ur5e():
    model = mujoco.MjModel.from_xml_path(str(ASSETS / "ur5e.xml"))
    return chain_from_model(model, "ee").replace(payload=3.0)


def _plant(arm):
    """The chain kernel's plant of an arm, without a box."""
    return kernel_plant(arm, Uncertainty.none(arm.n), ())


def _paper_both(pr, arm, x, refine_from):
    ta, tz = (np.ascontiguousarray(a) for a in pr.shape_of(x))
    out3, outc = _outputs(len(x), 3), _outputs(len(x), 3)
    closed_form.evaluate_swarm(x, pr.q_start, pr.path, ta, tz, pr.models,
                               (dynamics_coefficients(pr.arm), np.zeros((0, 8)), np.zeros((3, 0))), pr.dt, pr.horizon,
                               refine_from, *out3)
    chain_kernel.evaluate_swarm(x, pr.q_start, pr.path, ta, tz, pr.models, _plant(arm), pr.dt,
                                pr.horizon, refine_from, *outc)
    return out3, outc


@pytest.mark.parametrize("refine", ["all", "near-limit"])
def test_paper_arm_matches_the_3r_kernel(paper, refine):
    pr, arm = paper
    lo, hi = pr.bounds()
    x = np.ascontiguousarray(lo + (hi - lo) * np.random.default_rng(1).random((8, 6)))
    x[0] = [0.9, 1.1, 1.0, 0.3, 0.0, 0.6]  # a fast cycle of about 4 s, every joint moving
    refine_from = np.zeros(3) if refine == "all" else 0.98 * pr.effective_torque_limit
    (p3, peak3, tpeak3, speak3), (pc, peakc, tpeakc, speakc) = _paper_both(pr, arm, x, refine_from)
    assert np.all(p3 > 0)
    np.testing.assert_allclose(pc, p3, rtol=REL_3R, atol=0)
    np.testing.assert_allclose(speakc, speak3, rtol=REL_3R, atol=0)
    np.testing.assert_allclose(peakc, peak3, rtol=REL_3R, atol=0)
    np.testing.assert_allclose(tpeakc, tpeak3, rtol=0, atol=PEAK_TIME_TOL)
    if refine == "all":
        assert np.any(peak3 > speak3)  # the refinement has something to agree on


def test_cycle_end_matches_the_3r_kernel(paper):
    pr, _ = paper
    lo, hi = pr.bounds()
    x = lo + (hi - lo) * np.random.default_rng(2).random((20, 6))
    x[0, 1] = 0.0  # a joint that must move never starts
    ta, tz = pr.shape_of(x)
    for i in range(len(x)):
        expected = closed_form.cycle_end(x[i], pr.path, ta[i], tz[i], pr.models)
        assert chain_kernel.cycle_end(x[i], pr.path, ta[i], tz[i], pr.models) == expected
    assert math.isinf(chain_kernel.cycle_end(x[0], pr.path, ta[0], tz[0], pr.models))


# -- the UR5e: against chain.inverse_dynamics on the planned trajectory -----------------------

def _ur5e_swarm(rng, p, models):
    n = 6
    x = np.concatenate([rng.uniform(0.5, np.pi, (p, n)), rng.uniform(0.0, 1.0, (p, n))], axis=1)
    ta = np.where(models == SCURVE, 0.05, 0.0) + np.zeros((p, n))
    tz = np.where(models == SCURVE, 0.1, np.where(models == TRAPEZOID, 0.15, 0.0)) + np.zeros((p, n))
    return np.ascontiguousarray(x), ta, tz


def _ur5e_evaluate(arm, x, ta, tz, models, refine_from, horizon=8.0, dt=0.005):
    models = _read_only(models)
    out = _outputs(len(x), 6)
    chain_kernel.evaluate_swarm(x, UR5E_START, UR5E_END - UR5E_START, ta, tz, models, _plant(arm),
                                dt, horizon, refine_from, *out)
    return out


def _planned(x, ta, tz, models, t):
    """q, qd, qdd (len(t), 6) of one particle, joint by joint from profile.joint_motion."""
    s = UR5E_END - UR5E_START
    cols = [profile.joint_motion(int(models[j]), t, x[6 + j], x[j], s[j], ta[j], tz[j]) for j in range(6)]
    q, qd, qdd = (np.stack([c[k] for c in cols], axis=-1) for k in range(3))
    return UR5E_START + q, qd, qdd


def _cycle(x, ta, tz, models):
    s = UR5E_END - UR5E_START
    return max(x[6 + j] + profile.duration(int(models[j]), abs(s[j]), x[j], ta[j], tz[j]) for j in range(6))


@pytest.mark.parametrize("models", [np.full(6, SCURVE),
                                    np.array([SCURVE, TRAPEZOID, CYCLOIDAL, QUINTIC, SCURVE, CYCLOIDAL])],
                         ids=["scurve", "mixed"])
def test_ur5e_matches_inverse_dynamics_on_the_trajectory(ur5e, models):
    models = models.astype(np.int64)
    x, ta, tz = _ur5e_swarm(np.random.default_rng(3), 4, models)
    p, peak, tpeak, speak = _ur5e_evaluate(ur5e, x, ta, tz, models, np.zeros(6))
    for i in range(len(x)):
        big_t = min(_cycle(x[i], ta[i], tz[i], models), 8.0)
        n_int = 2 * max(1, math.ceil(big_t / (2 * 0.005)))
        t = np.arange(n_int + 1) * (big_t / n_int)
        tau = chain.inverse_dynamics(*_planned(x[i], ta[i], tz[i], models, t), ur5e)
        w = np.ones(n_int + 1)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        np.testing.assert_allclose(p[i], (w[:, None] * tau**2).sum(axis=0) * (big_t / n_int) / 3.0,
                                   rtol=REL_REFERENCE, atol=0)
        np.testing.assert_allclose(speak[i], np.abs(tau).max(axis=0), rtol=REL_REFERENCE, atol=0)
        # each refined peak is |τ_j| at its time, and no sample exceeds it
        at_peak = chain.inverse_dynamics(*_planned(x[i], ta[i], tz[i], models, tpeak[i]), ur5e)
        np.testing.assert_allclose(peak[i], np.abs(np.diagonal(at_peak)), rtol=0, atol=TAU_TOL)
        assert np.all(peak[i] >= speak[i])
    assert np.all(peak > 0) and np.any(peak > speak)


def test_ur5e_refined_peaks_are_the_continuous_maxima(ur5e):
    """A fine grid (0.1 ms) around each refined peak finds nothing higher (beyond the grid's
    own gap to the true maximum, which it only approaches from below)."""
    models = np.full(6, SCURVE, dtype=np.int64)
    x, ta, tz = _ur5e_swarm(np.random.default_rng(4), 2, models)
    _, peak, tpeak, _ = _ur5e_evaluate(ur5e, x, ta, tz, models, np.zeros(6))
    for i in range(len(x)):
        big_t = min(_cycle(x[i], ta[i], tz[i], models), 8.0)
        t = np.linspace(0.0, big_t, int(big_t / 1e-4) + 1)
        tau = np.abs(chain.inverse_dynamics(*_planned(x[i], ta[i], tz[i], models, t), ur5e))
        assert np.all(tau.max(axis=0) <= peak[i] + TAU_TOL)


def test_batched_equals_one_at_a_time(ur5e):
    models = np.array([SCURVE, TRAPEZOID, CYCLOIDAL, QUINTIC, SCURVE, SCURVE], dtype=np.int64)
    x, ta, tz = _ur5e_swarm(np.random.default_rng(5), 9, models)
    refine_from = 0.5 * UR5E_LIMITS
    batch = _ur5e_evaluate(ur5e, x, ta, tz, models, refine_from)
    for i in range(len(x)):
        one = _ur5e_evaluate(ur5e, x[i:i + 1].copy(), ta[i:i + 1].copy(), tz[i:i + 1].copy(), models, refine_from)
        for b, o in zip(batch, one, strict=True):
            np.testing.assert_array_equal(o[0], b[i])


def test_joints_that_do_not_move(ur5e):
    """A joint with no path, or one whose velocity is 0 (never starts; the cycle runs to the
    horizon), holds its angle: the torques are those of the others' motion and of gravity."""
    models = np.full(6, SCURVE, dtype=np.int64)
    x, ta, tz = _ur5e_swarm(np.random.default_rng(6), 1, models)
    x[0, 2] = 0.0  # joint 3 never starts
    p, _, _, speak = _ur5e_evaluate(ur5e, x, ta, tz, models, np.full(6, np.inf), horizon=3.0)
    n_int = 2 * math.ceil(3.0 / (2 * 0.005))
    t = np.arange(n_int + 1) * (3.0 / n_int)
    moving = x[0].copy()
    moving[2] = 1.0  # any velocity: joint 3's column is replaced below
    q, qd, qdd = _planned(moving, ta[0], tz[0], models, t)
    q[:, 2], qd[:, 2], qdd[:, 2] = UR5E_START[2], 0.0, 0.0
    tau = chain.inverse_dynamics(q, qd, qdd, ur5e)
    np.testing.assert_allclose(speak[0], np.abs(tau).max(axis=0), rtol=REL_REFERENCE, atol=0)


def test_cache_entries_follow_the_sources_they_inline():
    """As closed_form's: every entry point holds the digest of the files it inlines in its closure."""
    digest = hashlib.sha256(b"".join(Path(m.__file__).read_bytes()
                                     for m in (profile, skeleton, chain_rnea, chain, chain_kernel))).hexdigest()
    assert chain_kernel.SOURCES_DIGEST == digest
    entry_points = chain_kernel.ENTRY_POINTS
    assert chain_kernel.evaluate_swarm in entry_points and chain_kernel.cycle_end in entry_points
    assert all(isinstance(d, numba.core.registry.CPUDispatcher) for d in entry_points)
    for d in entry_points:
        assert digest in [c.cell_contents for c in d.py_func.__closure__ or ()], d.py_func.__name__
