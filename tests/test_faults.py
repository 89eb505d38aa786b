"""Faults while a run writes its folder: a file-size limit, a full disk, signals, a killed run.

Each must leave no folder (or a complete one), print one line, and exit with the status a CI
gate can act on: 3 for the environment, 130 for Ctrl-C, 143 for SIGTERM.
"""

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rerun as rr

from workcycle.sim.outputs.rundir import OutputError, RunFolder, remove_orphans, verify_folder

# A run's recording is about 4.7 MB: a 2 MB file-size limit cuts it short.
_FILE_SIZE_LIMIT = 2_000_000  # [bytes]
# A tmpfs that holds the staging folder and scenario.toml but not the recording.
_SMALL_DISK = "200k"
# Longest wait for a run to reach its search [s].
_START_TIMEOUT = 120
# After this long a started process is importing its modules, past interpreter start-up [s].
_IMPORTING = 0.5
STEM = "20260101T000000Z-paper-s1"


def _start(*argv, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "workcycle.sim.app.entry", *map(str, argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _wait_staged(p: subprocess.Popen, out: Path) -> None:
    deadline = time.monotonic() + _START_TIMEOUT
    while not (out.is_dir() and any(out.iterdir())):
        assert p.poll() is None and time.monotonic() < deadline, "the run never reached its search"
        time.sleep(0.01)


def _tiny_recording(path: Path) -> None:
    rec = rr.RecordingStream("workcycle-test")
    rec.save(path)
    rec.log("x", rr.Scalars(1.0))
    rec.disconnect()


# -- the read-back ----------------------------------------------------------------------------
def test_a_complete_folder_verifies(tmp_path):
    (tmp_path / "result.json").write_text('{"x": 1}')
    (tmp_path / "scenario.toml").write_text('name = "a"\n')
    _tiny_recording(tmp_path / "recording.rrd")
    verify_folder(tmp_path)


@pytest.mark.parametrize("name,content,reason", [
    ("result.json", '{"x": [1, 2', "does not read back"),
    ("scenario.toml", 'name = "a', "does not read back"),
    ("fig.png", b"\x89PNG\r\n\x1a\n" + b"\0" * 64, "cut short"),
    ("result.json", "", "empty"),
])
def test_a_damaged_file_is_named(tmp_path, name, content, reason):
    p = tmp_path / name
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(OutputError, match=reason) as e:
        verify_folder(tmp_path)
    assert e.value.path == p


def test_a_truncated_recording_is_caught(tmp_path):
    full = tmp_path / "full.rrd"
    _tiny_recording(full)
    data = full.read_bytes()
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "recording.rrd").write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(OutputError, match="recording"):
        verify_folder(folder)


def test_publish_refuses_a_damaged_folder_and_leaves_nothing(tmp_path):
    with pytest.raises(OutputError) as e:
        with RunFolder(tmp_path, STEM) as rf:
            (rf.path / "result.json").write_text("{")
            rf.publish()
    assert e.value.path == tmp_path / STEM / "result.json"  # named as the user would find it
    assert list(tmp_path.iterdir()) == []


# -- staging folders of killed runs -----------------------------------------------------------
def test_orphans_are_removed_and_live_runs_kept(tmp_path):
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        orphan = tmp_path / f".tmp-{STEM}-p{gone.pid}-0123abcd"
        running = tmp_path / f".tmp-{STEM}-p{live.pid}-0123abcd"
        other = tmp_path / ".tmp-not-ours"
        for d in (orphan, running, other):
            d.mkdir()
        assert remove_orphans(tmp_path) == [orphan]
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted([running.name, other.name])
    finally:
        live.kill()
        live.wait()


@pytest.mark.slow
def test_a_killed_run_is_cleaned_by_the_next(tmp_path):
    p = _start("run", "--out", tmp_path)
    _wait_staged(p, tmp_path)
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=60)
    (left,) = list(tmp_path.iterdir())
    assert left.name.startswith(".tmp-")
    with RunFolder(tmp_path, STEM) as rf:
        assert [q.name for q in tmp_path.iterdir()] == [rf.path.name]


# -- the whole run under faults ---------------------------------------------------------------
def _limit_file_size():
    resource.setrlimit(resource.RLIMIT_FSIZE, (_FILE_SIZE_LIMIT, _FILE_SIZE_LIMIT))


@pytest.mark.slow
def test_a_file_size_limit_fails_with_status_3_and_no_folder(tmp_path):
    out = tmp_path / "out"
    p = _start("run", "--out", out, preexec_fn=_limit_file_size)
    stdout, stderr = p.communicate(timeout=600)
    assert p.returncode == 3, stderr
    assert stderr.count("\n") == 1 and "recording.rrd: the recording is cut short" in stderr
    assert "Traceback" not in stderr and stdout == ""
    assert list(out.iterdir()) == []


@pytest.fixture
def small_disk(tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={_SMALL_DISK}", "tmpfs", str(mount)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip() or 'not permitted'})")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


@pytest.mark.slow
def test_a_full_disk_fails_with_status_3_naming_the_folder(small_disk):
    out = small_disk / "out"
    p = _start("run", "--out", out)
    stdout, stderr = p.communicate(timeout=600)
    assert p.returncode == 3, stderr
    assert stderr.startswith(f"workcycle: error: {out}/") and stderr.endswith("(ENOSPC)\n")
    assert stderr.count("\n") == 1 and stdout == ""
    assert list(out.iterdir()) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig,code,line", [(signal.SIGINT, 130, "workcycle: interrupted\n"),
                                           (signal.SIGTERM, 143, "workcycle: terminated\n")])
@pytest.mark.parametrize("moment", ["importing", "searching"])
def test_a_signal_at_any_moment_is_one_line_and_no_folder(tmp_path, sig, code, line, moment):
    out = tmp_path / "out"
    p = _start("run", "--out", out)
    if moment == "importing":
        time.sleep(_IMPORTING)
    else:
        _wait_staged(p, out)
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=60)
    assert (p.returncode, stderr, stdout) == (code, line, "")
    assert not out.exists() or list(out.iterdir()) == []


def test_an_unwritable_out_is_bad_input(tmp_path, cli):
    target = tmp_path / "file"
    target.write_text("x")
    code, stdout, stderr = cli("run", "--out", target / "runs")
    assert (code, stdout) == (2, "") and stderr.startswith("workcycle: error: --out: cannot create")


@pytest.mark.slow
def test_the_result_of_a_run_reads_back(tmp_path, cli):
    """The published folder passed its own read-back: every file parses."""
    code, stdout, _ = cli("run", "--out", tmp_path, "--json")
    assert code == 0
    folder = Path(json.loads(stdout)["folder"])
    verify_folder(folder)
    shutil.rmtree(folder)


@pytest.mark.slow
def test_os_error_text_names_errno(tmp_path, monkeypatch, cli):
    """Any OSError while writing is the environment's failure: status 3 and its errno name."""
    from workcycle.sim.jobs import pipeline

    def full(*a, **k):
        raise OSError(28, os.strerror(28))

    monkeypatch.setattr(pipeline, "write_recording", full)
    code, stdout, stderr = cli("run", "--out", tmp_path)
    assert (code, stdout) == (3, "")
    assert stderr.endswith(": No space left on device (ENOSPC)\n") and stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


# -- the compiled kernel ----------------------------------------------------------------------
_EVALUATE = """
import sys
import numpy as np
if sys.argv[1] == "cli":  # compile after what the command line loads
    import workcycle.sim.app.cli  # noqa: F401
from workcycle.optimizer.problem.objective import THREADED_FROM
from workcycle.optimizer.scenario.loader import ASSETS, load
from workcycle.sim.plant.robot import READER
out = []
for name in ("paper", "ur5e_robust", "ur5e"):
    pr = load(ASSETS / f"{name}.toml", reader=READER).problem
    lo, hi = pr.bounds()
    xs = lo + (hi - lo) * np.random.default_rng(1).random((THREADED_FROM, pr.dim))
    # threaded (on the process's threads), on one thread, and a batch of one: another signature
    # (read-only shapes)
    for batch in (xs, xs[:24], xs[:1]):
        ev = pr.evaluate(batch, refine="all")
        out.append(np.concatenate([ev.f, ev.P.ravel(), ev.peak_torque.ravel(), ev.sampled_peak.ravel()]))
print(np.concatenate(out).tobytes().hex())
"""


@pytest.mark.slow
def test_the_kernels_bits_depend_on_neither_the_compiling_process_nor_the_threads(tmp_path):
    """The 3R and the chain kernels, nominal and robust: compiled by a bare process with two
    threads, compiled after the command line's imports with one, and loaded from the cache with
    one and with two, the same bits."""
    def start(cache, threads, context="bare"):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / cache), NUMBA_NUM_THREADS=str(threads))
        return subprocess.Popen([sys.executable, "-c", _EVALUATE, context], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=env)

    def outputs(*procs):
        out = []
        for p in procs:
            stdout, stderr = p.communicate(timeout=1800)
            assert p.returncode == 0, stderr
            out.append(stdout)
        return out

    # the two cold compilations, each into its own cache, side by side (a compilation takes one
    # core: on two, this halves the test's time), then the two loads from the first one's cache
    cold, cli_cold = outputs(start("a", 2), start("b", 1, "cli"))
    assert any((tmp_path / "a").rglob("*.nbi")), "the first process did not fill the cache"
    assert cli_cold == cold
    assert outputs(start("a", 1), start("a", 2)) == [cold, cold]


# -- a replay that diverges (issue 20, case 1) ---------------------------------------------------
# A PD loop far beyond the integrator's stability: kp = 1e9 N·m/rad on the paper's arm at a 10 ms
# step (ω·dt ≈ 300, RK4 is stable below about 2.8), with torque limits of 1e9 N·m that leave the
# drives unclamped. The replay goes non-finite within a few steps, as the UR5e with a 10 t payload
# does (the case), in a fraction of its time.
DIVERGING = ("[limits]\ntorque = 1e9\n\n[validation]\ntimestep = 0.01\nkp = 1e9\nkd = 0.0\n\n"
             "[search]\nmax_evaluations = 100\n")


def test_a_diverged_replay_is_recorded(tmp_path):
    """The recording of a replay that went non-finite: written whole, and it reads back."""
    import numpy as np
    from rerun.chunk import RrdReader

    from workcycle.optimizer.scenario.loader import loads
    from workcycle.sim.recording.run import write_recording
    from workcycle.sim.validate.checks import validate

    sc = loads(DIVERGING)
    report = validate(sc, [0.2146, 0.19316, 0.6090, 0.0, 0.0, 0.0])
    assert not report.replay.finite and np.isnan(report.replay.q_sim[-1]).all()  # the premise: it diverged
    path = write_recording(tmp_path / "recording.rrd", sc, report.replay, [], [])
    entities = {c.entity_path for c in RrdReader(path).stream().to_chunks()}
    assert {"/world/scale", "/world/path/simulated", "/torque/j1/applied"} <= entities


@pytest.mark.slow
def test_a_run_whose_replay_diverges_publishes_a_failing_run(tmp_path, cli):
    (tmp_path / "s.toml").write_text(DIVERGING, encoding="utf-8")
    code, out, err = cli("run", tmp_path / "s.toml", "--out", tmp_path / "runs", "--json")
    assert code == 1, err
    assert "Traceback" not in err
    doc = json.loads(out)
    folder = Path(doc["folder"])
    assert [p.name for p in (tmp_path / "runs").iterdir()] == [folder.name]  # published, nothing staged
    verify_folder(folder)
    assert doc["passed"] is False
    simulation = next(c for c in doc["validation"]["checks"] if c["check"] == "simulation")
    assert simulation["passed"] is False and "non-finite state" in simulation["detail"]
    assert json.loads((folder / "result.json").read_text(encoding="utf-8"))["passed"] is False


# -- the screenshot tool under signals (issue 20, case 3 and 4), with a stub Xvfb -----------------
# The stub only sleeps, under a name holding its folder's path, so that `ps` finds it (and
# nothing else) after the tool has gone; it never names a display, as an Xvfb that hangs.
_STUB_SLEEP = '#!/bin/bash\nexec -a "$0-stub" sleep 600\n'
# Longest wait for the tool to start its Xvfb, and for it to exit once signalled [s].
_STUB_START, _EXIT = 120, 60


def _stub_xvfb(folder: Path, script: str) -> dict:
    """An environment whose PATH finds the stub script as Xvfb first."""
    folder.mkdir()
    (folder / "Xvfb").write_text(script, encoding="utf-8")
    (folder / "Xvfb").chmod(0o755)
    return dict(os.environ, PATH=f"{folder}{os.pathsep}{os.environ['PATH']}")


def _processes_under(marker: str) -> list[str]:
    """Every process on the machine whose command line holds marker (`ps`)."""
    out = subprocess.run(["ps", "-ww", "-eo", "pid=,args="], capture_output=True, text=True, check=True).stdout
    return [line for line in out.splitlines() if marker in line]


def _children(pid: int) -> list[str]:
    out = subprocess.run(["ps", "-ww", "-o", "pid=,args=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return out.splitlines()


def _start_screenshot(rrd: Path, out: Path, env: dict, *extra) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "workcycle.sim.screenshot", str(rrd), "--out", str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


@pytest.mark.parametrize("sig,code,line", [(signal.SIGINT, 130, "screenshot: interrupted\n"),
                                           (signal.SIGTERM, 143, "screenshot: terminated (SIGTERM)\n"),
                                           (signal.SIGHUP, 129, "screenshot: terminated (SIGHUP)\n")])
def test_a_signalled_screenshot_ends_its_xvfb(tmp_path, sig, code, line):
    stub = tmp_path / "stub"
    env = _stub_xvfb(stub, _STUB_SLEEP)
    _tiny_recording(tmp_path / "a.rrd")
    p = _start_screenshot(tmp_path / "a.rrd", tmp_path / "shots", env)
    deadline = time.monotonic() + _STUB_START
    while not any(str(stub) in c for c in _children(p.pid)):  # Xvfb started: the tool waits for its display
        assert p.poll() is None and time.monotonic() < deadline, p.communicate()
        time.sleep(0.05)
    p.send_signal(sig)
    out, err = p.communicate(timeout=_EXIT)
    assert (p.returncode, out, err) == (code, "", line)
    assert _processes_under(str(stub)) == []  # no child survives
    assert not (tmp_path / "shots").exists()  # nothing made


@pytest.mark.parametrize("script,reason", [
    ("#!/bin/sh\nexit 1\n", "Xvfb exited at start (exit status 1)"),
    ("#!/bin/sh\nkill -TERM $$\n", "Xvfb was ended by signal 15 (SIGTERM) at start"),
])
def test_an_xvfb_that_fails_is_reported_as_its_own_failure(tmp_path, script, reason):
    env = _stub_xvfb(tmp_path / "stub", script)
    _tiny_recording(tmp_path / "a.rrd")
    p = _start_screenshot(tmp_path / "a.rrd", tmp_path / "shots", env)
    out, err = p.communicate(timeout=_STUB_START)
    assert (p.returncode, out, err) == (3, "", f"screenshot: unavailable: {reason}\n")
    assert not (tmp_path / "shots").exists()  # --out is made only once the viewer answers


@pytest.mark.slow
def test_an_xvfb_that_never_names_a_display_is_ended(tmp_path):
    stub = tmp_path / "stub"
    env = _stub_xvfb(stub, _STUB_SLEEP)
    _tiny_recording(tmp_path / "a.rrd")
    p = _start_screenshot(tmp_path / "a.rrd", tmp_path / "shots", env)
    out, err = p.communicate(timeout=_STUB_START)
    assert (p.returncode, out) == (3, "")
    assert err == "screenshot: unavailable: Xvfb did not name its display within 10 s\n"
    assert _processes_under(str(stub)) == [] and not (tmp_path / "shots").exists()


def _listening(pid: int) -> list[str]:
    """The local addresses on which process pid listens for TCP connections (`ss`)."""
    out = subprocess.run(["ss", "-Hltnp"], capture_output=True, text=True, check=True).stdout
    return [line.split()[3] for line in out.splitlines() if f"pid={pid}," in line]


@pytest.mark.slow
def test_the_viewer_listens_on_loopback_only_and_is_ended_on_sigterm(tmp_path):
    """With the real Xvfb and viewer (skipped where they cannot run): the viewer binds
    127.0.0.1, and SIGTERM while it loads ends it and Xvfb (issue 20, cases 3 and 5)."""
    from workcycle.sim.screenshot import Unavailable, viewer_binary

    if shutil.which("Xvfb") is None or shutil.which("ss") is None:
        pytest.skip("needs Xvfb and ss")
    try:
        exe = str(viewer_binary())
    except Unavailable as e:
        pytest.skip(str(e))
    _tiny_recording(tmp_path / "a.rrd")
    p = _start_screenshot(tmp_path / "a.rrd", tmp_path / "shots", dict(os.environ))
    deadline, addresses, children = time.monotonic() + _STUB_START, [], []
    while not addresses:
        if p.poll() is not None:
            out, err = p.communicate()
            if p.returncode == 3:
                pytest.skip(err.strip())
            pytest.fail(f"the tool exited with {p.returncode} before its viewer listened: {err}")
        assert time.monotonic() < deadline, "the viewer never listened"
        children = _children(p.pid)
        viewer = [int(c.split()[0]) for c in children if exe in c]
        addresses = _listening(viewer[0]) if viewer else []
        time.sleep(0.1)
    assert all(a.startswith("127.0.0.1:") for a in addresses), addresses
    pids = [c.split()[0] for c in children]
    assert len(pids) == 2  # Xvfb and the viewer
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=_EXIT)
    assert (p.returncode, err) == (143, "screenshot: terminated (SIGTERM)\n")
    alive = subprocess.run(["ps", "-o", "pid=", "-p", ",".join(pids)], capture_output=True, text=True).stdout
    assert alive.split() == []  # no child survives
