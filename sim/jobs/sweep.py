"""`workcycle sweep`: every point of a sweep spec is one full run, on Dask distributed.

The spec (:mod:`workcycle.optimizer.scenario.sweep_spec`) expands into points, each a scenario and
a seed. Each point is one task, :func:`run_point`: the whole of `workcycle run` (optimise,
replay, run folder). The sweep's folder ``<out>/<name>-sweep-s<seed>/`` holds:

- ``runs/p<index>-<key>/``: each point's run folder, published whole (the run's own staging and
  read-back, :mod:`workcycle.sim.outputs.rundir`) and then renamed to its point's name;
- ``points/<key>.json``: the record of each finished point, written to a temporary name and
  renamed, so a record exists whole or not at all, and only once its run folder is published;
- ``results.parquet``, ``heatmap.png`` and ``sweep.rrd`` (:mod:`workcycle.sim.outputs.sweep_table`,
  :mod:`workcycle.sim.recording.sweep`), written again whole at the end of every sweep.

A point's key is the sha256 of its scenario's fingerprint and its seed. A sweep run again finds
the records of the points that finished and submits only the others; a point whose run folder
was published but whose record was not (its worker was killed in between) is adopted, not run
again, and if two attempts of one point race, the first rename wins and the other's folder is
removed. The table holds nothing that depends on where or when a point ran, so it equals a
serial sweep's bit for bit. A point whose scenario cannot be built (a base from which a task
point is out of reach) is not run: its row says ``invalid`` and why.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.scenario import loader
from workcycle.optimizer.scenario.sweep_spec import SweepSpec
from workcycle.sim.outputs.sweep_table import write_outputs

__all__ = ["PointTask", "SweepResult", "plan", "run_point", "sweep", "sweep_folder", "warm_up"]

#: The verdicts of a point in the table.
PASSED, FAILED, INVALID = "passed", "failed", "invalid"


@dataclasses.dataclass(frozen=True)
class PointTask:
    """What a worker needs to run one point: all plain data, so that it pickles small.

    index, values: the point's (:class:`~workcycle.optimizer.scenario.sweep_spec.SweepPoint`);
    text, source: its scenario's TOML and the file its relative paths are taken from;
    seed; fingerprint of its scenario; key (sha256 of fingerprint and seed); folder: the sweep's.
    """

    index: int
    values: dict
    text: str
    source: str
    seed: int
    fingerprint: str
    key: str
    folder: str

    @property
    def run_name(self) -> str:
        return f"p{self.index:05d}-{self.key[:12]}"


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """A finished sweep: its folder, one row per point (index order), the tasks that raised
    (index -> message), the files written, and the wall time [s]."""

    folder: Path
    rows: tuple[dict, ...]
    errors: dict
    files: dict
    elapsed: float
    dashboard: str | None

    @property
    def best(self) -> dict | None:
        """The cheapest passing point's row, or None."""
        ok = [r for r in self.rows if r["verdict"] == PASSED]
        return min(ok, key=lambda r: (r["f"], r["index"])) if ok else None


def sweep_folder(spec: SweepSpec, out: Path) -> Path:
    """The sweep's folder: the same for every run of the same spec name and seed."""
    return Path(out) / f"{spec.name}-sweep-s{spec.seed}"


def _key(fingerprint: str, seed: int) -> str:
    return hashlib.sha256(f"{fingerprint}:{seed}".encode()).hexdigest()


def plan(spec: SweepSpec, folder: Path) -> tuple[list[PointTask], dict[int, dict]]:
    """Build every point's scenario (in this process, so that a bad one never reaches a worker).

    Returns the tasks of the points that can run, and the rows of those that cannot (verdict
    ``invalid``, the scenario's error as the reason), by index.
    """
    from workcycle.sim.plant.robot import READER

    tasks, invalid = [], {}
    for p in spec.points:
        try:
            sc = loader.loads(p.text, source=p.source, reader=READER)
        except InputError as e:
            invalid[p.index] = _row(p.index, p.values, None, p.seed, "",
                                    reason=f"{e.field}: {e.reason}")
            continue
        fp = loader.fingerprint(sc)
        tasks.append(PointTask(p.index, dict(p.values), p.text, str(p.source), p.seed, fp, _key(fp, p.seed),
                               str(folder)))
    return tasks, invalid


def _row(index: int, values: dict, doc: dict | None, seed: int, fingerprint: str, run_folder: str = "",
         reason: str = "") -> dict:
    """A table row: the axes' values, then the run's numbers (NaN and empty for an invalid point)."""
    nan = float("nan")
    if doc is None:
        return {"index": index, "values": values, "f": nan, "t_k": nan, "verdict": INVALID, "peak_torque": [],
                "run_folder": "", "fingerprint": fingerprint, "seed": seed, "reason": reason}
    val = doc.get("validation") or {}
    reasons = doc.get("reasons") or []
    return {"index": index, "values": values,
            "f": nan if doc["f"] is None else float(doc["f"]),
            "t_k": nan if doc["cycle_time"] is None else float(doc["cycle_time"]),
            "verdict": PASSED if doc["passed"] else FAILED,
            "peak_torque": [float(v) for v in val.get("peak_required_torque") or []],
            "run_folder": run_folder, "fingerprint": fingerprint, "seed": seed,
            "reason": "" if doc["passed"] else (reasons[0] if reasons else "failed")}


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _record_path(task: PointTask) -> Path:
    return Path(task.folder) / "points" / f"{task.key}.json"


def _adopt(task: PointTask, final: Path) -> dict:
    """The row of a published run folder, checked to be this point's."""
    doc = json.loads((final / "result.json").read_text(encoding="utf-8"))
    if doc.get("fingerprint") != task.fingerprint or doc.get("seed") != task.seed:
        raise RuntimeError(f"{final}: holds another point's run (fingerprint or seed differ)")
    return _row(task.index, task.values, doc, task.seed, task.fingerprint,
                run_folder=str(final.relative_to(task.folder)))


def run_point(task: PointTask, threads: int | None = None) -> dict:
    """Run one point, or return its record if it finished before; on a Dask worker or here.

    Args:
      threads: numba's threads for this task (1 on a worker: one process per core).
    Returns the point's row (see :func:`_row`), also written to ``points/<key>.json``.
    """
    record = _record_path(task)
    if record.exists():
        return json.loads(record.read_text(encoding="utf-8"))
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    from workcycle.sim.jobs import pipeline
    from workcycle.sim.plant.robot import READER

    runs = Path(task.folder) / "runs"
    final = runs / task.run_name
    if not final.exists():
        stage = runs / f".stage-{task.run_name}"
        sc = loader.loads(task.text, source=Path(task.source), reader=READER)
        result = pipeline.run(sc, task.seed, stage)
        try:
            os.rename(result.folder, final)
        except OSError:
            if not final.exists():
                raise
            shutil.rmtree(result.folder, ignore_errors=True)  # another attempt published it first
        try:
            stage.rmdir()
        except OSError:  # another attempt's staging folder is still there
            pass
    row = _adopt(task, final)
    record.parent.mkdir(exist_ok=True)
    _write_atomic(record, json.dumps(row, allow_nan=True))
    return row


def warm_up(task: PointTask) -> float:
    """Compile (or load from numba's cache) every kernel a point runs, on a tiny search of its
    problem; returns the seconds it took. Run here once before submitting, it leaves the cache
    filled, so that the workers load the kernels instead of each compiling them."""
    import numpy as np

    from workcycle.optimizer.search.optimize import optimize
    from workcycle.sim.plant.robot import READER

    t0 = time.perf_counter()
    sc = loader.loads(task.text, source=Path(task.source), reader=READER)
    small = dataclasses.replace(sc.search, max_evaluations=100, particles=10, iterations=2)
    res = optimize(sc.problem, np.random.default_rng(0), sc.search.algorithm, search=small)
    sc.problem.evaluate(res.x, refine="all")
    return time.perf_counter() - t0


Progress = Callable[[int, int, int, float, float | None], None]


def _run_serial(tasks: Sequence[PointTask], on_done: Callable[[PointTask, dict | None, str], None]) -> None:
    for t in tasks:
        on_done(t, run_point(t), "")


def sweep(spec: SweepSpec, out: Path, *, scheduler: str | None = None, workers: int | None = None,
          serial: bool = False, plots: bool = True, progress: Progress | None = None,
          announce: Callable[[str], None] | None = None) -> SweepResult:
    """Run a sweep (module docstring) and write its table, heat map and recording.

    Args:
      scheduler: a Dask scheduler's address (``tcp://host:port``), or None for a LocalCluster of
        ``workers`` single-threaded worker processes (default: one per core).
      serial: run the points one after another in this process, without Dask (the reference the
        distributed sweep must equal).
      progress: called after each point with (done, failed, left, points/s, ETA [s] or None).
      announce: called with one-line messages (the cluster, its dashboard, the points skipped).
    """
    t0 = time.perf_counter()
    say = announce or (lambda _msg: None)
    folder = sweep_folder(spec, Path(out).absolute())  # a worker elsewhere may have another cwd
    try:
        (folder / "points").mkdir(parents=True, exist_ok=True)
        (folder / "runs").mkdir(exist_ok=True)
    except OSError as e:
        raise InputError("out", f"cannot create {str(folder)!r}: {e.strerror}") from None
    tasks, invalid = plan(spec, folder)
    todo = [t for t in tasks if not _record_path(t).exists()]
    say(f"sweep {spec.name}: {len(spec.points)} points, {len(tasks) - len(todo)} already done, "
        f"{len(invalid)} invalid, {len(todo)} to run; folder {folder}")
    rows: dict[int, dict] = dict(invalid)
    errors: dict[int, str] = {}
    done = [len(tasks) - len(todo) + len(invalid)]
    t_run = [time.perf_counter()]
    finished = [0]

    def on_done(task: PointTask, row: dict | None, error: str) -> None:
        if row is None:
            errors[task.index] = error
        else:
            rows[task.index] = row
            done[0] += 1
        finished[0] += 1
        if progress is not None:
            dt = time.perf_counter() - t_run[0]
            rate = finished[0] / dt if dt > 0 else 0.0
            left = len(todo) - finished[0]
            progress(done[0], len(errors), left, rate, left / rate if rate > 0 else None)

    dashboard = None
    if todo:
        say(f"numba: kernels ready in {warm_up(todo[0]):.1f} s (compiled once here, or loaded from the cache)")
        t_run[0] = time.perf_counter()
        if serial:
            _run_serial(todo, on_done)
        else:
            from workcycle.sim.jobs.sweep_cluster import run_on_dask  # imports dask only now

            dashboard = run_on_dask(todo, on_done, scheduler=scheduler, workers=workers, announce=say)
    for t in tasks:
        if t.index not in rows and t.index not in errors:
            rows[t.index] = json.loads(_record_path(t).read_text(encoding="utf-8"))
    ordered = tuple(rows[i] for i in sorted(rows))
    files = write_outputs(folder, spec, ordered, plots=plots)
    return SweepResult(folder, ordered, errors, files, time.perf_counter() - t0, dashboard)
