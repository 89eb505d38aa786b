"""Xvfb and the native Rerun viewer on it, started and ended here, each by its own process id."""

from __future__ import annotations

import contextlib
import importlib.util
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = ["SCALE", "WINDOW", "Unavailable", "headless_viewer", "viewer_binary"]

#: Window size [logical points] and scale (physical pixels per point): a 1920x1080 window shot
#: at 3840x2160 pixels, as on a HiDPI screen.
WINDOW, SCALE = (1920, 1080), 2

# How long to wait [s] for Xvfb to name its display, for the viewer to answer its first call,
# for a recording to finish loading, and for one call to return (rerun.Viewer's own limit is 15 s).
_XVFB_START, _VIEWER_START, _LOAD = 10.0, 60.0, 60.0
# How long the viewer may take to exit when asked to [s] before it is killed.
_EXIT_WAIT = 5.0
# Pause between polls of a starting process [s].
_POLL = 0.25


class Unavailable(RuntimeError):
    """Xvfb or the viewer cannot run here (missing, or failed to start); the message says which."""



def viewer_binary() -> Path:
    """The native viewer that rerun-sdk installs (``rerun_cli/rerun``, not its Python launcher, so
    that the process started is the viewer itself)."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or not spec.submodule_search_locations:
        raise Unavailable("the rerun viewer is not installed (the rerun-sdk package's rerun_cli)")
    exe = Path(next(iter(spec.submodule_search_locations))) / ("rerun.exe" if os.name == "nt" else "rerun")
    if not exe.is_file():
        raise Unavailable(f"the rerun viewer binary is missing: {exe}")
    return exe


#: The address the viewer listens on: the loopback interface only.
_LOOPBACK = "127.0.0.1"


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((_LOOPBACK, 0))
        return s.getsockname()[1]


def _end(proc: subprocess.Popen | None) -> None:
    """End a process started here, by its own id: SIGTERM, then SIGKILL if it lingers."""
    if proc is None or proc.poll() is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(proc.pid, signal.SIGTERM)
    try:
        proc.wait(_EXIT_WAIT)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.kill(proc.pid, signal.SIGKILL)
        proc.wait(_EXIT_WAIT)


def _spawn(stack: contextlib.ExitStack, argv: list[str], **kwargs) -> subprocess.Popen:
    """Start a process and register its ending on ``stack`` at once, before anything else can
    raise (a signal's exception included)."""
    proc = subprocess.Popen(argv, **kwargs)
    stack.callback(_end, proc)
    return proc


def _start_xvfb(stack: contextlib.ExitStack, size: tuple[int, int], scale: int, log) -> str:
    """Start Xvfb, ended when ``stack`` closes; its display name (``:N``)."""
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        raise Unavailable("Xvfb is not installed (Debian: apt-get install xvfb mesa-vulkan-drivers)")
    read, write = os.pipe()
    # Twice the window's height and a little more: the pointer, which X puts at the middle of the
    # screen, is then below the window, where it hovers nothing (a hover shows a tooltip).
    screen = f"{size[0] * scale}x{2 * size[1] * scale + 64}x24"
    try:
        proc = _spawn(stack, [xvfb, "-displayfd", str(write), "-screen", "0", screen, "-nolisten", "tcp"],
                      pass_fds=(write,), stdout=log, stderr=log)
    finally:
        os.close(write)
    with os.fdopen(read) as pipe:
        display = _read_line(pipe, _XVFB_START)
    if not display.strip().isdigit():
        status = proc.poll()  # before it is ended here: its own exit, or None if it still runs
        if status is None:
            raise Unavailable(f"Xvfb did not name its display within {_XVFB_START:.0f} s")
        if status < 0:
            raise Unavailable(f"Xvfb was ended by signal {-status} ({signal.Signals(-status).name}) at start")
        raise Unavailable(f"Xvfb exited at start (exit status {status})")
    return f":{display.strip()}"


def _read_line(pipe, timeout: float) -> str:
    import selectors

    with selectors.DefaultSelector() as sel:
        sel.register(pipe, selectors.EVENT_READ)
        if not sel.select(timeout):
            return ""
    return pipe.readline()


@contextlib.contextmanager
def headless_viewer(size: tuple[int, int] = WINDOW, scale: int = SCALE, log_file: Path | None = None) -> Iterator:
    """A native Rerun viewer on its own virtual display, driven through ``rerun.Viewer``.

    Args:
      size: the window's size [logical points].
      scale: physical pixels per point (the screenshots are size·scale pixels).
      log_file: where Xvfb's and the viewer's output go (None: discarded).
    Yields the connected ``rerun.Viewer``. On leaving, the viewer and Xvfb are ended by their ids.
    Raises:
      Unavailable: Xvfb or the viewer is missing or does not start.
    """
    import rerun as rr

    exe = viewer_binary()
    with contextlib.ExitStack() as stack:
        home = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="workcycle-viewer-")))
        log = stack.enter_context(open(log_file or os.devnull, "ab"))
        display = _start_xvfb(stack, size, scale, log)
        port = _free_port()
        env = dict(os.environ, DISPLAY=display, WINIT_X11_SCALE_FACTOR=str(scale), HOME=str(home),
                   XDG_RUNTIME_DIR=str(home), XDG_DATA_HOME=str(home / "data"), XDG_CONFIG_HOME=str(home / "config"),
                   XDG_CACHE_HOME=str(home / "cache"))
        env.pop("WAYLAND_DISPLAY", None)
        # loopback only: nothing outside this machine needs the viewer
        viewer = _spawn(stack, [str(exe), "--bind", _LOOPBACK, "--port", str(port), "--window-size",
                                f"{size[0]}x{size[1]}", "--hide-welcome-screen"],
                        env=env, stdout=log, stderr=log, cwd=home)
        client = _connect(rr, port, viewer)
        yield client


def _connect(rr, port: int, viewer: subprocess.Popen):
    deadline = time.monotonic() + _VIEWER_START
    last = None
    while time.monotonic() < deadline:
        if viewer.poll() is not None:
            raise Unavailable(f"the rerun viewer exited at start (status {viewer.returncode}); no Vulkan driver?")
        try:
            client = rr.Viewer.connect(f"rerun+http://{_LOOPBACK}:{port}/proxy")
            client.get_state()
            return client
        except Exception as e:  # noqa: BLE001 - not up yet: the gRPC server or the window is starting
            last = e
            time.sleep(_POLL)
    raise Unavailable(f"the rerun viewer did not answer within {_VIEWER_START:.0f} s ({last})")


