"""Fixtures shared by the test modules.

* ``paper_scenario``: the paper's scenario, loaded once (frozen: tests cannot change it).
* ``paper_x``: the paper's published x* (workcycle.optimizer.config.paper), (6,) [rad/s, s].
* ``cli``: the command line called in-process, ``cli(*argv) -> (exit status, stdout, stderr)``.
  Tests about signals or a fresh process use a subprocess instead (``cli_process``).
* :func:`reference_verdict`: the analytic feasibility of an x judged apart from the kernel, for
  tests whose expected exit status must not come from the code path they test.
"""

import contextlib
import io
import os
import signal
import subprocess
import sys

# Nothing renders; importing dm_control (tests of the model and the environment) would
# otherwise look for a display.
os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np
import pytest

from workcycle.optimizer.arm.dynamics import inverse_dynamics
from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.loader import load
from workcycle.sim.app.cli import main

# The reference samples the torque every 0.1 ms, then again ten times finer around every sample
# within reach of the peak, down to 10 ns. A sample misses the torque between it and its
# neighbours by at most max|dM/dt|·step (the torque has corners where the jerk jumps; |dM/dt|
# stays below 1e3 N·m/s on the paper's arm at its velocity limits): 1e-5 N·m at the last step.
_REFERENCE_DT, _REFERENCE_FINEST, _MAX_TORQUE_RATE = 1e-4, 1e-8, 1e3  # [s], [s], [N·m/s]


def _reference_peak(problem, x, tk: float) -> tuple[np.ndarray, float]:
    """(3,) the peak |M| over [0, tk] [N·m] from the NumPy profile and dynamics, and how much
    it may miss [N·m]."""
    step = _REFERENCE_DT
    t = np.append(np.arange(0.0, tk, step), tk)
    while True:
        tau = np.abs(inverse_dynamics(*problem.trajectory(x, t), problem.arm))
        peak, miss = tau.max(axis=0), _MAX_TORQUE_RATE * step
        if step <= _REFERENCE_FINEST:
            return peak, miss
        near = t[np.any(tau >= peak - miss, axis=1)]  # the true peak is within a step of one of these
        step /= 10
        t = np.unique(np.clip((near[:, None] + step * np.arange(-10, 11)).ravel(), 0.0, tk))


def reference_verdict(problem, x) -> bool:
    """Whether x (6,) satisfies spec §5's constraints for a fixed-shape 3R problem, judged from
    the spec's formulas and the NumPy profile and dynamics (:func:`_reference_peak`), not the
    compiled kernel nor the evaluation's constraint code. Fails the test when a torque margin
    is too close to call within what the sampling can miss."""
    x = np.asarray(x, dtype=float)
    v, start = x[:3], x[3:6]
    ta, tz, path = problem.t_accel, problem.t_const, np.abs(problem.path)
    with np.errstate(divide="ignore"):
        decel = path / v - tz - 2 * ta  # t_d,i (spec §3)
        tk = float(np.max(start + path / v + 2 * ta + tz))
    t_max = problem.cycle_cap - decel - 2 * tz - 4 * ta
    ok = bool(np.all(v >= 0) and np.all(v <= problem.v_max) and np.all(start >= 0) and np.all(start <= t_max)
              and np.all(decel > 0))
    if not ok:
        return False
    peak, miss = _reference_peak(problem, x, tk)
    margin = problem.effective_torque_limit - peak
    assert np.all(np.abs(margin) > miss), f"too close to call: torque margins {margin} N·m"
    return bool(np.all(margin > 0))


@pytest.fixture(scope="session", autouse=True)
def _paper_kernel_compiled():
    """The paper's kernel compiled (or loaded from numba's cache) before any test, so that no
    test's output holds the first run's compilation notice, whichever test comes first."""
    from workcycle.sim.jobs.warmup import warm_up

    warm_up(load().problem)


@pytest.fixture(scope="session")
def paper_scenario():
    return load()


@pytest.fixture(scope="session")
def paper_x():
    return PAPER_X


def run_cli(*argv):
    """`workcycle *argv` in this process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    sigterm = signal.getsignal(signal.SIGTERM)  # main() installs its own
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main([str(a) for a in argv])
    finally:
        signal.signal(signal.SIGTERM, sigterm)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture
def cli():
    return run_cli


def start_cli(*argv, **kwargs) -> subprocess.Popen:
    """`workcycle *argv` in a fresh Python process, its output piped as text."""
    return subprocess.Popen([sys.executable, "-m", "workcycle.sim.app.cli", *map(str, argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


@pytest.fixture
def cli_process():
    """`workcycle *argv` in a fresh process, run to the end: a CompletedProcess."""
    def run(*argv, cwd=None):
        p = start_cli(*argv, cwd=cwd)
        out, err = p.communicate(timeout=600)
        return subprocess.CompletedProcess(p.args, p.returncode, out, err)
    return run
