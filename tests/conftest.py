"""Fixtures shared by the test modules.

* ``paper_scenario``: the paper's scenario, loaded once (frozen: tests cannot change it).
* ``paper_x``: the paper's published x* (workcycle.optimizer.config.paper), (6,) [rad/s, s].
* ``cli``: the command line called in-process, ``cli(*argv) -> (exit status, stdout, stderr)``.
  Tests about signals or a fresh process use a subprocess instead (``cli_process``).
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

import pytest

from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.scenario.loader import load
from workcycle.sim.app.cli import main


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
