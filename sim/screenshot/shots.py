"""The screenshots: each tab (and view) of each recording, shot in one headless viewer."""

from __future__ import annotations

import os
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from workcycle.sim.screenshot.viewer import SCALE, WINDOW, headless_viewer

__all__ = ["BadArgument", "Shot", "check_paths", "screenshot_recordings"]

# How long to wait [s] for the recordings to finish loading, and between polls.
_LOAD, _POLL = 60.0, 0.25
# The viewer's start-up notices (its port, the software driver) cover the top right corner for
# about 5 s: the first screenshot waits until this long after the viewer answered [s].
_NOTICES = 8.0
# The longest side of the frame painted (and dropped) after a change of tab [px]: small is quicker.
_WARM_UP_SIZE = 256
# The pause after a change of tab before its warm-up frame [s] (the blueprint change is applied
# on the viewer's next frame; the warm-up frame then fits the plots to their data).
_SETTLE = 0.3


class BadArgument(ValueError):
    """An argument that cannot work (``out`` a file, ``log_file`` a folder, ...): ``argument``
    names it, ``reason`` says why."""

    def __init__(self, argument: str, reason: str) -> None:
        super().__init__(f"{argument}: {reason}")
        self.argument, self.reason = argument, reason



@dataclass(frozen=True)
class Shot:
    """One screenshot: its file, the recording it shows, and the tab (and view) it shows."""

    path: Path
    recording: Path
    tab: str
    view: str | None = None
    view_class: str | None = None


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:40] or "tab"


def _wait_loaded(client, store_ids: Sequence[str]) -> None:
    deadline = time.monotonic() + _LOAD
    while time.monotonic() < deadline:
        state = client.get_state()
        seen = {r.store_id for r in state.recordings}
        if not state.loading and all(s in seen for s in store_ids):
            return
        time.sleep(_POLL)
    raise TimeoutError(f"the viewer did not finish loading within {_LOAD:.0f} s")


def _tabs(blueprint: dict) -> list[tuple[str, list[str], list[str]]]:
    """The Tabs containers of a blueprint: (entity path, tab ids, tab names), in the blueprint's order."""
    out = []
    for path, parts in blueprint.items():
        c = parts.get("ContainerBlueprint")
        if c and c.get("container_kind") == "Tabs":
            ids = list(c.get("contents") or [])
            names = [_name(blueprint, t) for t in ids]
            out.append((path, ids, names))
    return out


def _key(ref: str) -> str:
    """A blueprint reference (``container/<uuid>`` or ``/container/<uuid>``) as the blueprint's key."""
    return "/" + ref.lstrip("/")


def _name(blueprint: dict, ref: str) -> str:
    parts = blueprint.get(_key(ref), {})
    for key in ("ContainerBlueprint", "ViewBlueprint"):
        if key in parts and parts[key].get("display_name"):
            return parts[key]["display_name"]
    return ""


def _views_under(blueprint: dict, ref: str) -> list[str]:
    """The view ids (``view/<uuid>``) under a container or view reference, in layout order."""
    if _key(ref).startswith("/view/"):
        return [_key(ref)]
    c = blueprint.get(_key(ref), {}).get("ContainerBlueprint", {})
    return [v for child in c.get("contents") or [] for v in _views_under(blueprint, child)]


def _store_id(client, path: Path) -> str:
    opened = client.open(str(path))
    if not opened.store_ids:
        raise RuntimeError(f"the viewer opened no recording from {path}")
    return opened.store_ids[0]


def screenshot_recordings(paths: Sequence[Path], out: Path, *, views: bool = False, whole: bool = True,
                          time_s: float | None = None, size: tuple[int, int] = WINDOW, scale: int = SCALE,
                          log_file: Path | None = None) -> list[Shot]:
    """Open the recordings in one headless viewer and save a PNG of each tab of each.

    Args:
      paths: ``.rrd`` files, opened together in this order.
      out: the folder for the PNGs (made if missing).
      views: also save each view of each tab alone (with the first tab, the views outside the tabs).
      whole: save the whole window for each tab (False: the views alone).
      time_s: the time cursor [s] on a duration timeline (None: the middle of the active timeline).
      size, scale, log_file: as :func:`headless_viewer`.
    Returns:
      The screenshots, in the order written.
    Raises:
      BadArgument: ``out`` or ``log_file`` cannot be used (checked before anything starts).
      Unavailable: Xvfb or the viewer cannot run (``out`` is then not made).
      FileNotFoundError: a recording does not exist.
    """
    paths = [Path(p) for p in paths]
    for p in paths:
        if not p.is_file():
            raise FileNotFoundError(f"no such recording {str(p)!r}")
    out = Path(out)
    check_paths(out, log_file)
    shots: list[Shot] = []
    with headless_viewer(size, scale, log_file) as client:
        out.mkdir(parents=True, exist_ok=True)
        ready = time.monotonic() + _NOTICES
        store_ids = [_store_id(client, p.resolve()) for p in paths]
        _wait_loaded(client, store_ids)
        time.sleep(max(0.0, ready - time.monotonic()))
        for path, store, stem in zip(paths, store_ids, _stems(paths), strict=True):
            shots += _shoot_recording(client, path, stem, store, out, views, whole, time_s)
    return shots


def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_paths(out: Path | None, log_file: Path | None) -> None:
    """Raise :class:`BadArgument` unless ``out`` can be the PNGs' folder (a folder, or a path
    whose nearest existing ancestor is a writable folder) and ``log_file`` a file to append to (a
    file or ``/dev/null``, or a new file in a writable folder). Nothing is made."""
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise BadArgument("out", f"{str(out)!r} exists and is not a folder")
        base = _nearest_existing(out.absolute())
        if not base.is_dir():
            raise BadArgument("out", f"{str(out)!r} lies under {str(base)!r}, which is not a folder")
        if not os.access(base, os.W_OK | os.X_OK):
            raise BadArgument("out", f"{str(base)!r} is not writable")
    if log_file is not None:
        log = Path(log_file)
        if log.is_dir():
            raise BadArgument("log_file", f"{str(log)!r} is a folder, not a file")
        if log.exists():
            if not os.access(log, os.W_OK):
                raise BadArgument("log_file", f"{str(log)!r} is not writable")
            return
        parent = log.absolute().parent
        if not parent.is_dir():
            raise BadArgument("log_file", f"{str(log)!r}: its folder {str(parent)!r} does not exist or is not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise BadArgument("log_file", f"{str(log)!r}: its folder {str(parent)!r} is not writable")


def _stems(paths: Sequence[Path]) -> list[str]:
    """A name per file for its PNGs: its stem, or its folder's name and stem when stems repeat
    (every run folder holds a ``recording.rrd``), with the position when even those repeat."""
    stems = [p.stem for p in paths]
    if len(set(stems)) < len(stems):
        stems = [f"{p.parent.name}-{p.stem}" for p in paths]
    if len(set(stems)) < len(stems):
        stems = [f"{k}-{s}" for k, s in enumerate(stems)]
    return stems


def _shoot_recording(client, path: Path, stem: str, store: str, out: Path, views: bool, whole: bool,
                     time_s: float | None) -> list[Shot]:
    client.set_location(next(r.location for r in client.get_state().recordings if r.store_id == store))
    _set_time(client, store, time_s)
    blueprint = client.get_blueprint(store_id=store).blueprint
    tabs = _tabs(blueprint)
    container, tab_ids, tab_names = tabs[0] if tabs else (None, [None], ["layout"])
    names = {v.view_id.hex: (v.name, v.view_class) for v in client.get_state().views}
    every = [r for r in blueprint if r.startswith("/view/") and r.count("/") == 2]
    in_tabs = {v for t in tab_ids if t for v in _views_under(blueprint, t)}
    shots = []
    for k, (tab, name) in enumerate(zip(tab_ids, tab_names, strict=True)):
        if container is not None:
            client.set_blueprint({container: {"ContainerBlueprint": {"active_tab": tab}}}, store_id=store,
                                 mode="partial")
        time.sleep(_SETTLE)
        client.take_screenshot(max_size=_WARM_UP_SIZE)  # a first frame after the change: the plots fit their data
        if whole:
            file = out / f"{stem}-{k}-{_slug(name)}.png"
            file.write_bytes(client.take_screenshot())
            shots.append(Shot(file, path, name))
        if not views:
            continue
        # the tab's views, and with the first tab those outside every tab (always on screen)
        refs = (_views_under(blueprint, tab) if tab else every) + ([v for v in every if v not in in_tabs]
                                                                   if k == 0 and tab else [])
        for m, ref in enumerate(dict.fromkeys(refs)):
            view_id = ref.split("/")[2]
            view_name, view_class = names.get(view_id.replace("-", ""), (view_id, None))
            file = out / f"{stem}-{k}-{_slug(name)}-view-{m}-{_slug(view_name)}.png"
            file.write_bytes(client.take_screenshot(view_id))
            shots.append(Shot(file, path, name, view_name, view_class))
    return shots


def _set_time(client, store: str, time_s: float | None) -> None:
    rec = next(r for r in client.get_state().recordings if r.store_id == store)
    line = next((t for t in rec.timelines if t.name == rec.current_timeline), None)
    if line is None or line.start is None:
        return
    if line.time_type == "duration":
        ns = round(time_s * 1e9) if time_s is not None else (line.start + line.end) // 2
        client.set_time(line.name, duration=ns * 1e-9, play_state="paused", recording=store)
    elif line.time_type == "sequence":
        client.set_time(line.name, sequence=(line.start + line.end) // 2, play_state="paused", recording=store)


