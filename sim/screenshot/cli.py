"""``python -m workcycle.sim.screenshot``: the command line, its exit statuses and its signals."""

from __future__ import annotations

import argparse
import math
import re
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from workcycle.sim.screenshot.shots import BadArgument, screenshot_recordings
from workcycle.sim.screenshot.viewer import SCALE, WINDOW, Unavailable

__all__ = ["Signalled", "build_parser", "main"]

# The largest --time [s]: a recording's timeline is at most the cycle-time cap (<= 600 s, the
# schema's bound) plus the settle time (<= 60 s) and the gutter.
_TIME_MAX = 1e3
# The window's sides accepted by --size [points]: 8K is 7680x4320.
_SIDE = (64, 7680)


class Signalled(BaseException):
    """SIGINT, SIGTERM or SIGHUP arrived (``signum``); raised by :func:`main`'s handler, so that
    every clean-up runs. A BaseException, as KeyboardInterrupt: no ``except Exception`` stops it."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum



def _seconds(text: str) -> float:
    """An argparse type: a finite time >= 0 [s] (a recording's timeline starts at 0)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and 0 <= v <= _TIME_MAX):
        raise argparse.ArgumentTypeError(f"must be a finite number in [0, {_TIME_MAX:g}] s, got {text!r}")
    return v


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"(\d{2,5})x(\d{2,5})", text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (_SIDE[0] <= w <= _SIDE[1] and _SIDE[0] <= h <= _SIDE[1]):
        raise argparse.ArgumentTypeError(f"each side must be in [{_SIDE[0]}, {_SIDE[1]}] points, got {text!r}")
    return w, h


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, as the workcycle command line
        print(f"screenshot: error: {message}", file=sys.stderr)
        sys.exit(EXIT_USAGE)


#: Exit statuses of the command line.
EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_UNAVAILABLE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: The signals that end the tool through its clean-ups.
_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: The command line's names of the library's arguments.
_FLAGS = {"out": "--out", "log_file": "--log"}


def _on_signal(signum, frame):
    for s in _SIGNALS:  # the clean-up that follows is not cut short by a second signal
        signal.signal(s, signal.SIG_IGN)
    raise Signalled(signum)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m workcycle.sim.screenshot",
                description="Save a PNG of each tab of Rerun recordings, shot in the real viewer "
                            "on a virtual display (needs Xvfb). Exit 0 on success, 1 for a missing "
                            "recording or a viewer that stops answering, 2 for bad arguments, 3 "
                            "when Xvfb or the viewer cannot run here, 130 on SIGINT, 128 + N on "
                            "signal N.")
    p.add_argument("recordings", nargs="+", type=Path, help=".rrd files, opened together in one viewer")
    p.add_argument("--out", type=Path, required=True, help="folder for the PNGs (made if missing)")
    p.add_argument("--views", action="store_true", help="also save each view alone")
    p.add_argument("--time", type=_seconds, default=None, help="time cursor [s] (default: the middle of the timeline)")
    p.add_argument("--size", type=_size, default=WINDOW, help="window size in points (default 1920x1080)")
    p.add_argument("--scale", type=int, choices=(1, 2, 3), default=SCALE, help="pixels per point (default 2)")
    p.add_argument("--log", type=Path, default=None, help="file for the viewer's and Xvfb's output")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    previous = {s: signal.signal(s, _on_signal) for s in _SIGNALS}
    try:
        shots = screenshot_recordings(args.recordings, args.out, views=args.views, time_s=args.time,
                                      size=args.size, scale=args.scale, log_file=args.log)
    except Signalled as e:
        print("screenshot: interrupted" if e.signum == signal.SIGINT else f"screenshot: terminated ({e})",
              file=sys.stderr)
        return EXIT_INTERRUPTED if e.signum == signal.SIGINT else 128 + e.signum
    except BadArgument as e:
        print(f"screenshot: error: {_FLAGS.get(e.argument, e.argument)}: {e.reason}", file=sys.stderr)
        return EXIT_USAGE
    except Unavailable as e:
        print(f"screenshot: unavailable: {e}", file=sys.stderr)
        return EXIT_UNAVAILABLE
    except (FileNotFoundError, TimeoutError, RuntimeError) as e:
        print(f"screenshot: error: {e}", file=sys.stderr)
        return EXIT_FAIL
    except OSError as e:  # the environment: a PNG or the log could not be written
        print(f"screenshot: error: {e.filename or 'output'}: {e.strerror or e}", file=sys.stderr)
        return EXIT_UNAVAILABLE
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    for s in shots:
        print(s.path)
    return EXIT_OK


