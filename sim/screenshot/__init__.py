"""Screenshots of a recording in the real Rerun viewer, headless: one PNG per tab.

``python -m workcycle.sim.screenshot <file.rrd> [<file.rrd> ...] --out <dir>`` opens each recording
in the native viewer of the installed rerun-sdk, on a virtual X display (Xvfb) with whatever
Vulkan driver the machine has (Mesa's software driver, lavapipe, on a machine without a GPU), and
saves ``<dir>/<name>-<k>-<tab name>.png`` for each tab k of the recording's default blueprint,
with that tab shown (``<name>`` is the file's stem, or its folder's name and stem when several
files share a stem, as run folders' ``recording.rrd`` do). ``--views`` also saves each view alone,
``<dir>/<name>-<k>-<tab name>-view-<m>-<view name>.png`` (with the first tab, the views outside
the tabs too). The files written are printed, one a line. Several files given together are opened
in one viewer, as ``rerun a.rrd b.rrd`` would, and each is shot with the layout the viewer gives
it. The time cursor stands, paused, in the middle of the active timeline (``--time`` sets it).

What it needs: ``Xvfb`` on the PATH (Debian: ``apt-get install xvfb mesa-vulkan-drivers``) and
the viewer binary that rerun-sdk ships (``rerun_cli/rerun``). Without them, or when the viewer
does not start (no Vulkan driver), it raises :class:`Unavailable` (exit status 3 from the command
line; 1 for a missing file or a viewer that stops answering; 2 for bad arguments, such as an
``--out`` that is a file or lies under one, or a ``--log`` that is a folder, checked before
anything starts or is made: :class:`BadArgument`). ``--out`` is made only once the viewer
answers, so an unavailable viewer leaves nothing behind. With the software driver, on 2
cores, the viewer starts and loads in about 10 s and the first shot waits until its start-up
notices are gone (8 s after it answers); one shot of a 1920x1080 window takes about 0.7 s at
scale 1 and 2-3 s at scale 2, the default: about 80 s for the six tabs of a run.

How: Xvfb picks a free display itself (``-displayfd``), its screen twice the window's height so
that the pointer, at the screen's middle, hovers nothing; the viewer binary itself (not its Python
launcher) listens on a free local port and is driven through ``rerun.Viewer`` (open the file, set
the time cursor, switch the tab through a partial blueprint, take the screenshot). It runs with a
throw-away ``HOME``, so no state a user saved changes what it shows, and only the processes started
here, the viewer and Xvfb, are ended afterwards, each by its own process id. The viewer listens on
the loopback interface only (``--bind 127.0.0.1``). Each process is registered for ending as soon
as it is started, so SIGINT, SIGTERM or SIGHUP at any stage ends both before the tool exits (one
line, exit status 130 for SIGINT, 128 + N for signal N; a second signal during the clean-up is
ignored).

This is a stand-alone tool, a package of its own: :mod:`.viewer` starts and ends Xvfb and the
viewer, :mod:`.shots` takes the screenshots, :mod:`.cli` is its command line. Nothing in
workcycle imports it.
"""

from workcycle.sim.screenshot.cli import Signalled, build_parser, main
from workcycle.sim.screenshot.shots import BadArgument, Shot, check_paths, screenshot_recordings
from workcycle.sim.screenshot.viewer import Unavailable, headless_viewer, viewer_binary

__all__ = ["BadArgument", "Shot", "Signalled", "Unavailable", "build_parser", "check_paths", "headless_viewer",
           "main", "screenshot_recordings", "viewer_binary"]
