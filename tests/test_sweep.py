"""`workcycle sweep`: the spec, the base placement, and the points on Dask distributed.

The reference is the serial sweep (``--serial``: the points one after another in one process):
the table of a LocalCluster of 2 workers, of a worker killed with SIGKILL mid-sweep, and of a
scheduler and a worker started as separate processes (on 127.0.0.1 only) must equal it byte for
byte. The points are the paper's arm on the smallest search budget, so that the sweeps stay
short.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario import loader
from workcycle.optimizer.scenario.placement import to_base, to_world
from workcycle.optimizer.scenario.sweep_spec import MAX_POINTS, load_spec, point_seed
from workcycle.sim.plant.robot import READER
from workcycle.sim.validate.checks import validate

_ROUND_OFF = 1e-12  # [m] a point turned into the base frame and back
_TIMEOUT = 600  # [s] one sweep subprocess, on a loaded machine

#: Three points of the paper's arm, on the smallest budget (the schema's least, 100 evaluations).
_SPEC = """
scenario = "paper"
seed = 5
[set]
"search.max_evaluations" = 100
[[axis]]
field = "robot.payload"
values = [1.5, 2.0, 2.5]
"""


def _spec(tmp_path, text=_SPEC, name="tiny"):
    p = tmp_path / f"{name}.toml"
    p.write_text(text, encoding="utf-8")
    return p


def _sweep(*args, env=None):
    """`workcycle sweep *args` in a fresh process: (exit status, stdout, stderr)."""
    r = subprocess.run([sys.executable, "-m", "workcycle.sim.app.entry", "sweep", *map(str, args)],
                       capture_output=True, text=True, timeout=_TIMEOUT, env=env)
    return r.returncode, r.stdout, r.stderr


def _folder(out: Path) -> Path:
    (folder,) = [p for p in out.iterdir() if p.name.endswith("-sweep-s5")]
    return folder


def _published(folder: Path) -> list[str]:
    """The run folders of a sweep, and nothing half-written beside them."""
    runs = sorted(p.name for p in (folder / "runs").iterdir())
    assert all(re.fullmatch(r"p\d{5}-[0-9a-f]{12}", n) for n in runs), runs
    return runs


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The serial sweep of _SPEC: its folder."""
    tmp = tmp_path_factory.mktemp("serial")
    code, out, err = _sweep(_spec(tmp), "--serial", "--out", tmp / "out")
    assert code == 0, err
    return _folder(tmp / "out")


# -- the spec ---------------------------------------------------------------------------------
BAD_SPECS = {
    "unknown field": ('scenario = "paper"\n[[axis]]\nfield = "robot.paylod"\nvalues = [1.0]\n',
                      "axis.robot.paylod: unknown scenario field"),
    "empty axis": ('scenario = "paper"\n[[axis]]\nfield = "robot.payload"\nvalues = []\n',
                   "axis.robot.payload.values: is empty"),
    "a grid of 10^9 points": ('scenario = "paper"\n' + "".join(
        f'[[axis]]\nfield = "{f}"\nrange = [0.5, 1.5, 1000]\n'
        for f in ("robot.payload", "limits.cycle_time", "limits.velocity")),
        f"axis: the grid has 1,000,000,000 points, more than {MAX_POINTS:,}"),
    "a value the schema refuses": ('scenario = "paper"\n[[axis]]\nfield = "limits.cycle_time"\nvalues = [5.0, -1.0]\n',
                                   "axis.limits.cycle_time: must be > 0, got -1.0"),
    "unknown key": ('scenario = "paper"\nsed = 3\n[[axis]]\nfield = "robot.payload"\nvalues = [1.0]\n',
                    "sed: unknown key"),
    "an index of a scalar": ('scenario = "paper"\n[[axis]]\nfield = "robot.payload[0]"\nvalues = [1.0]\n',
                             "axis.robot.payload[0]: robot.payload is not a list"),
}


@pytest.mark.parametrize("case", list(BAD_SPECS))
def test_a_bad_spec_is_one_line_naming_the_field_and_exit_2(case, tmp_path, cli):
    text, message = BAD_SPECS[case]
    code, out, err = cli("sweep", _spec(tmp_path, text), "--out", tmp_path / "out")
    assert (code, out, err) == (2, "", f"workcycle: error: {message}\n")
    assert not (tmp_path / "out").exists()  # nothing written


def test_a_scheduler_address_is_checked(tmp_path, cli):
    code, _, err = cli("sweep", _spec(tmp_path), "--scheduler", "127.0.0.1", "--out", tmp_path / "out")
    assert (code, err) == (2, "workcycle: error: --scheduler: expected tcp://HOST:PORT, got '127.0.0.1'\n")


def test_a_grid_runs_the_last_axis_fastest_and_seeds_each_point(tmp_path):
    spec = load_spec(_spec(tmp_path, 'scenario = "paper"\nseed = 9\n[[axis]]\nfield = "robot.base[0]"\n'
                                     'range = [-0.2, 0.1, 4]\n[[axis]]\nfield = "limits.cycle_time"\n'
                                     'values = [8.0, 9.0]\n'))
    assert spec.fields == ("robot.base[0]", "limits.cycle_time")
    assert [p.values["robot.base[0]"] for p in spec.points] == [-0.2, -0.2, -0.1, -0.1, 0.0, 0.0, 0.1, 0.1]
    assert [p.values["limits.cycle_time"] for p in spec.points] == [8.0, 9.0] * 4
    assert [p.seed for p in spec.points] == [point_seed(9, i) for i in range(8)]
    assert len({p.seed for p in spec.points}) == 8 and point_seed(9, 0) != point_seed(10, 0)
    sc = loader.loads(spec.points[2].text, source=spec.points[2].source)
    assert sc.base == (-0.1, 0.0, 0.0, 0.0) and sc.problem.cycle_cap == 8.0


def test_a_sample_is_drawn_from_the_seed(tmp_path):
    text = 'scenario = "paper"\nsample = 5\n[[axis]]\nfield = "robot.payload"\nrange = [1.0, 3.0]\n'
    a, b = load_spec(_spec(tmp_path, text)), load_spec(_spec(tmp_path, text, "again"))
    values = [p.values["robot.payload"] for p in a.points]
    assert values == [p.values["robot.payload"] for p in b.points]
    assert values == list(np.random.default_rng(1).uniform(1.0, 3.0, 5))


def test_the_shipped_spec_is_no_scenario(cli):
    assert "sweep_base" not in loader.shipped_scenarios()
    spec = load_spec("sweep_base")
    assert spec.fields == ("robot.base[0]", "robot.base[1]") and len(spec.points) == 16


# -- the base ---------------------------------------------------------------------------------
def test_a_moved_base_keeps_the_points_in_the_world(tmp_path):
    """The paper's arm with Cartesian points: moved and turned, it solves other joints for the
    same world points, and its replay meets them in the world."""
    text = ('[task]\nstart = { point = [0.9, -0.3, 0.8], reach = 1, elbow = -1 }\n'
            'end = { point = [0.2, 0.8, 1.1], reach = 1, elbow = 1 }\n')
    base = (0.1, -0.05, 0.02, 0.3)
    a = loader.loads(text)
    b = loader.loads(text.replace("[task]", f"[robot]\nbase = {list(base)}\n[task]"))
    assert not np.allclose(a.problem.q_start, b.problem.q_start)
    assert loader.fingerprint(a) != loader.fingerprint(b)
    p = np.array([0.9, -0.3, 0.8])
    assert np.max(np.abs(to_world(to_base(p, base), base) - p)) < _ROUND_OFF
    rep = validate(b, np.concatenate([np.full(3, 0.5), np.zeros(3)]))
    end = rep.replay.end_index
    # the plan starts and ends at the world's points, and MuJoCo's model, placed, starts there too
    assert np.max(np.abs(rep.replay.ee_plan[0] - p)) < 1e-9
    assert np.max(np.abs(rep.replay.ee_plan[end] - [0.2, 0.8, 1.1])) < 1e-9
    assert np.max(np.abs(rep.replay.ee_sim[0] - p)) < 1e-9


def test_the_origin_changes_no_fingerprint(paper_scenario):
    assert "base" not in paper_scenario.resolved["robot"]
    same = loader.loads("[robot]\nbase = [0.0, 0.0, 0.0, 0.0]\n")
    assert loader.fingerprint(same) == loader.fingerprint(paper_scenario)


def test_a_base_out_of_reach_is_an_invalid_point_not_an_error(tmp_path):
    spec = load_spec(_spec(tmp_path, 'scenario = "ur5e"\n[[axis]]\nfield = "robot.base[1]"\nvalues = [0.0, -0.5]\n'))
    from workcycle.sim.jobs.sweep import plan

    tasks, invalid = plan(spec, tmp_path)
    assert [t.index for t in tasks] == [0] and list(invalid) == [1]
    assert invalid[1]["verdict"] == "invalid" and invalid[1]["reason"].startswith("task.start: ")
    with pytest.raises(InputError, match="out of reach"):
        loader.loads(spec.points[1].text, source=spec.points[1].source, reader=READER)


# -- on Dask ----------------------------------------------------------------------------------
@pytest.mark.slow  # sweeps in fresh processes, on a cluster
def test_a_local_cluster_of_2_workers_equals_the_serial_sweep_and_resumes(serial, tmp_path):
    spec = _spec(tmp_path)
    code, out, err = _sweep(spec, "--workers", "2", "--out", tmp_path / "out")
    assert code == 0, err
    assert "a LocalCluster of 2 single-threaded worker processes" in err
    assert re.search(r"sweep: 3 done, 0 failed, 0 left, [\d.e-]+ points/s, ETA 0 s", err)
    folder = _folder(tmp_path / "out")
    assert (folder / "results.parquet").read_bytes() == (serial / "results.parquet").read_bytes()
    table = pq.read_table(folder / "results.parquet").to_pylist()
    assert [r["index"] for r in table] == [0, 1, 2] and [r["robot.payload"] for r in table] == [1.5, 2.0, 2.5]
    assert all(r["verdict"] in ("passed", "failed") and len(r["peak_torque"]) == 3 for r in table)
    runs = _published(folder)
    assert runs == [Path(r["run_folder"]).name for r in table]
    # run again: nothing is redone, and the table is the same
    code, out, err = _sweep(spec, "--workers", "2", "--out", tmp_path / "out")
    assert code == 0, err
    assert "3 points, 3 already done, 0 invalid, 0 to run" in err and "dask:" not in err
    assert _published(folder) == runs
    assert (folder / "results.parquet").read_bytes() == (serial / "results.parquet").read_bytes()
    assert {p.name for p in folder.iterdir()} == {"points", "runs", "results.parquet", "heatmap.png", "sweep.rrd"}


def _children(pid: int) -> list:
    import psutil

    return psutil.Process(pid).children(recursive=True)


@pytest.mark.slow  # sweeps in fresh processes, on a cluster
def test_a_worker_killed_mid_sweep_loses_and_duplicates_nothing(serial, tmp_path):
    """SIGKILL one worker process while both are running points: its point is run again
    elsewhere, and the table equals the serial one (no point lost, none twice)."""
    spec = _spec(tmp_path)
    proc = subprocess.Popen([sys.executable, "-m", "workcycle.sim.app.entry", "sweep", str(spec), "--workers", "2",
                             "--out", str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    killed = None
    try:
        for line in proc.stderr:  # the cluster is up: kill a worker once it has started a point
            if line.startswith("dask:"):
                break
        deadline = time.monotonic() + _TIMEOUT
        while killed is None and time.monotonic() < deadline:
            stages = list((tmp_path / "out").glob("*-sweep-s5/runs/.stage-*"))
            workers = [c for c in _children(proc.pid) if "spawn_main" in " ".join(c.cmdline())]
            if stages and workers:
                killed = workers[0].pid
                os.kill(killed, signal.SIGKILL)
            time.sleep(0.2)
        rest, _ = proc.communicate(timeout=_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert killed is not None and proc.returncode == 0
    folder = _folder(tmp_path / "out")
    assert (folder / "results.parquet").read_bytes() == (serial / "results.parquet").read_bytes()
    assert len(_published(folder)) == 3 and len(list((folder / "points").glob("*.json"))) == 3


@pytest.mark.slow  # sweeps in fresh processes, on a cluster
def test_a_scheduler_and_a_worker_started_apart(serial, tmp_path):
    """`dask scheduler` and `dask worker` as processes of their own, on 127.0.0.1 only."""
    dask = Path(sys.executable).with_name("dask")
    info = tmp_path / "scheduler.json"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    sched = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                              "--scheduler-file", info], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        deadline = time.monotonic() + 120
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(info.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "1", "--host",
                                   "127.0.0.1", "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        code, out, err = _sweep(_spec(tmp_path), "--scheduler", address, "--out", tmp_path / "out")
        assert code == 0, err
        assert f"dask: the scheduler {address}" in err
        folder = _folder(tmp_path / "out")
        assert (folder / "results.parquet").read_bytes() == (serial / "results.parquet").read_bytes()
    finally:
        for p in (worker, sched):
            if p is not None:
                p.terminate()
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    p.kill()


def test_a_worker_loads_the_kernels_the_sweep_warmed(tmp_path):
    """After the sweep's warm-up, a fresh single-threaded process (a worker) loads every kernel
    the point runs from numba's cache: no compilation, so the workers never compile in turn."""
    from workcycle.sim.jobs.sweep import plan, warm_up

    tasks, _ = plan(load_spec(_spec(tmp_path)), tmp_path)
    warm_up(tasks[0])
    probe = (  # every numba dispatcher of the kernels' modules: how many loaded, how many compiled
        "import pickle, pkgutil, importlib, sys\n"
        "from workcycle.sim.jobs.sweep import warm_up\n"
        "import workcycle.optimizer.kernels as k\n"
        "warm_up(pickle.loads(sys.stdin.buffer.read()))\n"
        "hits = misses = 0\n"
        "for m in pkgutil.iter_modules(k.__path__):\n"
        "    mod = importlib.import_module(f'{k.__name__}.{m.name}')\n"
        "    for d in vars(mod).values():\n"
        "        st = getattr(d, 'stats', None)\n"
        "        if st is not None and hasattr(st, 'cache_hits'):\n"
        "            hits += sum(st.cache_hits.values()); misses += sum(st.cache_misses.values())\n"
        "print(hits, misses)\n")
    import pickle

    r = subprocess.run([sys.executable, "-c", probe], input=pickle.dumps(tasks[0]), capture_output=True,
                       env={**os.environ, "NUMBA_NUM_THREADS": "1"}, timeout=_TIMEOUT)
    assert r.returncode == 0, r.stderr.decode()
    hits, misses = map(int, r.stdout.split())
    assert hits >= 1 and misses == 0


def test_a_list_of_files_is_one_point_each(tmp_path):
    (tmp_path / "a.toml").write_text('name = "a"\n[robot]\npayload = 1.0\n')
    spec = load_spec(_spec(tmp_path, 'files = ["a.toml", "free_shape"]\n[set]\n"search.max_evaluations" = 100\n'))
    assert spec.fields == ("scenario",) and [p.values for p in spec.points] == [{"scenario": "a.toml"},
                                                                                 {"scenario": "free_shape"}]
    a, b = (loader.loads(p.text, source=p.source) for p in spec.points)
    assert (a.name, a.problem.arm.payload, a.search.max_evaluations) == ("a", 1.0, 100)
    assert b.problem.shape_free and b.search.max_evaluations == 100


def _rows():
    """Rows of a 2 x 2 grid over the base's x and y, one cell out of reach."""
    rows = []
    for i, (x, y) in enumerate([(0.0, 0.0), (0.0, 0.1), (0.1, 0.0), (0.1, 0.1)]):
        ok = i != 2
        rows.append({"index": i, "values": {"robot.base[0]": x, "robot.base[1]": y},
                     "f": 100.0 + i if ok else float("nan"), "t_k": 1.0 if ok else float("nan"),
                     "verdict": "passed" if ok else "invalid", "peak_torque": [1.0, 2.0] if ok else [],
                     "run_folder": f"runs/p{i:05d}" if ok else "", "fingerprint": "ab" * 32, "seed": i,
                     "reason": "" if ok else "task.start: out of reach"})
    return rows


def test_the_outputs_read_back_and_the_map_marks_what_did_not_pass(tmp_path):
    from types import SimpleNamespace

    from workcycle.sim.outputs.sweep_table import write_outputs
    from workcycle.sim.recording.sweep import sweep_map

    spec = SimpleNamespace(name="grid", fields=("robot.base[0]", "robot.base[1]"))
    files = write_outputs(tmp_path, spec, _rows())
    assert set(files) == {"table", "heatmap", "recording"}
    table = pq.read_table(files["table"])
    assert table.column_names == ["index", "robot.base[0]", "robot.base[1]", "f", "t_k", "verdict", "peak_torque",
                                  "run_folder", "fingerprint", "seed", "reason"]
    assert table.column("verdict").to_pylist() == ["passed", "passed", "invalid", "passed"]
    m = sweep_map(spec.fields, _rows())
    assert (m.x_field, m.y_field, m.best) == ("robot.base[0]", "robot.base[1]", 0)
    assert m.passed.tolist() == [True, True, False, True] and m.step == (0.1, 0.1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["heatmap.png", "results.parquet", "sweep.rrd"]


def test_the_command_line_imports_dask_only_for_a_sweep():
    probe = ("import sys\nimport workcycle.sim.app.cli as cli\n"
             "assert cli.build_parser().parse_args(['sweep', 'x.toml']).command == 'sweep'\n"
             "print(sorted(m for m in ('dask', 'distributed') if m in sys.modules))\n")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=_TIMEOUT)
    assert (r.returncode, r.stdout) == (0, "[]\n"), r.stderr
