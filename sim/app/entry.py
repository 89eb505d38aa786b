"""The ``workcycle`` program's entry point: a signal is one line and its exit status from the
first moment.

Importing the command line loads NumPy (a command then loads numba, MuJoCo and Rerun where it
uses them), which takes a moment; an interrupt then would otherwise end in a KeyboardInterrupt
traceback, and SIGTERM would end the process without a word. Until :mod:`cli` is loaded, both
exit at once (nothing has been written yet); from then on :func:`workcycle.sim.app.cli.main`
handles them.
"""

from __future__ import annotations

import atexit
import os
import signal
import sys
import threading

#: What each signal prints while the program starts; it then exits with 128 + the signal.
_WORDS = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated"}


def _signalled_while_starting(signum, frame) -> None:
    sys.stderr.write(f"workcycle: {_WORDS[signum]}\n")
    sys.stderr.flush()
    os._exit(128 + signum)


def caused_by_interrupt(error: BaseException) -> bool:
    """Whether an interrupt caused ``error``: a compiled module whose initialisation an interrupt
    cut short reports ``ImportError: initialization failed`` with the KeyboardInterrupt as its
    cause."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


def _end_now(code: int) -> None:
    """End the process with ``code`` without the interpreter's teardown, when nothing is left to
    do: the exit handlers (Rerun's shutdown, multiprocessing's cleanup of children, logging) run
    first, then the output is flushed, and only the freeing of every loaded module is skipped
    (about 0.5 s with numba, MuJoCo and Rerun loaded, on a loaded 2-core machine). A thread that
    is still running, or output that cannot be flushed, leaves the ending to the interpreter."""
    if any(t is not threading.main_thread() and not t.daemon for t in threading.enumerate()):
        return
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed pipe: the interpreter reports it as it ends
        return
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    os._exit(code)


def main() -> int:
    for sig in _WORDS:
        signal.signal(sig, _signalled_while_starting)
    # Rerun's Rust logger would print its own lines when a write fails; the run folder's
    # read-back (workcycle.sim.outputs.rundir) reports such a failure in one line instead.
    os.environ.setdefault("RUST_LOG", "off")
    from workcycle.sim.app import cli

    signal.signal(signal.SIGINT, signal.default_int_handler)
    code = cli.main()
    if code == cli.EXIT_INTERRUPTED:
        # The line is out and nothing is left to publish. End here: an interrupt that lands while
        # a native library loads can otherwise end the process by the signal during the
        # interpreter's teardown, after the line (seen as status -2 now and then).
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    _end_now(code)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
