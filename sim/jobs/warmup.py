"""The first run's one-time compilation, said aloud.

numba compiles the objective kernel (and, for a general chain, its recursive Newton-Euler) the
first time a process calls it, and caches the machine code: in ``__pycache__`` beside the
sources, or in ``NUMBA_CACHE_DIR`` when that is set. Later processes load it in a fraction of a
second. :func:`warm_up` runs that compilation before a command's real work, so that the search's
progress bar and its ETA start only once the kernel is ready, and says what it is doing when it
takes longer than loading from the cache does, on a terminal or not.

Measured with an empty ``NUMBA_CACHE_DIR``, as on a fresh machine (the CPU time of one core, so
the wall time of an idle machine): the 3R arm's kernel 29 s, a chain's (the UR5e) 54 s plus 12 s
for its dynamics. Loading both from the cache takes about 0.5 s of CPU.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the help text reads COMPILE_ESTIMATE_S: numba loads only when a warm-up runs
    from workcycle.optimizer.problem.objective import Problem

__all__ = ["ANNOUNCE_AFTER_CPU", "COMPILE_ESTIMATE_S", "warm_up"]

#: CPU seconds after which the warm-up is taken to be compiling, not loading from the cache:
#: loading takes about 0.5 s of CPU, compiling 29 s or more. CPU time, not wall time, so that a
#: busy machine does not make a cache load look like a compilation.
ANNOUNCE_AFTER_CPU = 2.0
#: What a compilation takes on one idle core [s], by the kernel's torque back end
#: (:func:`workcycle.optimizer.arm.backend.torque_backend`; see the module docstring).
COMPILE_ESTIMATE_S = {"closed_form": 30, "chain": 65}
#: How often the watcher looks at the CPU time [s].
_POLL = 0.2


def _estimate(problem: Problem) -> int:
    from workcycle.optimizer.arm import backend as arms

    return COMPILE_ESTIMATE_S[arms.torque_backend(problem.arm)]


def warm_up(problem: Problem, say=None, *, kernel: bool = True) -> float:
    """Compile (or load from numba's cache) what evaluating and replaying ``problem`` runs.

    Args:
      problem: the scenario's problem.
      say: called with a line of text when the warm-up turns out to compile, and again when it
        is done; None to stay silent.
      kernel: also the objective's kernel; False for a command that only replays (validate):
        the 3R arm's dynamics are NumPy, and loading the kernel would cost numba's start-up
        (about 0.5 s) for nothing.
    Returns:
      The wall time the warm-up took [s].
    """
    from workcycle.optimizer.arm import backend as arms

    lo, hi = problem.bounds()
    x = np.vstack([lo + 0.5 * (hi - lo), hi])  # two rows: the search's batched signature
    q = np.zeros((2, problem.n))
    done = threading.Event()
    announced = threading.Event()
    c0, t0 = time.process_time(), time.perf_counter()

    def watch() -> None:
        while not done.wait(_POLL):
            if time.process_time() - c0 > ANNOUNCE_AFTER_CPU:
                announced.set()
                say(f"compiling the kernel, once, about {_estimate(problem)} s on a free core "
                    "(numba caches it; later runs start at once)")
                return

    watcher = threading.Thread(target=watch, daemon=True) if say is not None else None
    if watcher is not None:
        watcher.start()
    try:
        if kernel:
            problem.evaluate(x, refine="all")
        arms.inverse_dynamics(q, q, q, problem.arm)
        arms.mass_matrix(q, problem.arm)
        arms.gravity_torque(q, problem.arm)
    finally:
        done.set()
        if watcher is not None:
            watcher.join()
    elapsed = time.perf_counter() - t0
    if announced.is_set():
        say(f"compiled in {elapsed:.1f} s")
    return elapsed
