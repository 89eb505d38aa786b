"""A sweep's points on Dask distributed: a LocalCluster by default, or an existing scheduler.

Dask is imported here only, and this module only when a sweep runs on Dask, so that the rest of
the command line starts without it.

- **The default cluster** is a LocalCluster on the loopback interface (127.0.0.1) with one worker
  process per core, each with one thread, and numba limited to one thread in each
  (``NUMBA_NUM_THREADS=1`` in the workers' environment, and :func:`numba.set_num_threads` in every
  task): two kinds of thread per core would only oversubscribe it.
- **An existing cluster** (``scheduler="tcp://host:port"``, started with ``dask scheduler`` and
  ``dask worker``) gets the same tasks; each sets numba's threads to one as it starts.
- **A killed worker's task** goes to another worker: the scheduler reschedules the tasks of a
  worker that is lost (up to ``distributed.scheduler.allowed-failures`` times), and the
  LocalCluster's nanny starts a new worker in its place. Each task is also retried once if it
  raises. A task that raises after that is reported as failed; its point is run again by the
  next sweep.
- **Every task's key** is its point's (``sweep-<key>``), so a point submitted twice to one
  scheduler (two clients running one sweep) runs once.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
from collections.abc import Callable, Sequence

__all__ = ["RETRIES", "run_on_dask"]

#: How often a task that raised is tried again (a lost worker is the scheduler's business).
RETRIES = 1
#: The environment of the LocalCluster's workers: one thread each for numba and BLAS.
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "MKL_NUM_THREADS": "1", "RUST_LOG": "off"}


def _bokeh() -> bool:
    """Whether bokeh, which the dashboard needs and workcycle does not install, is there."""
    return importlib.util.find_spec("bokeh") is not None


def _local_cluster(workers: int | None):
    from distributed import LocalCluster

    # The scheduler's HTTP server (health, and the dashboard where bokeh is there) on a free port
    # of the loopback interface, as the cluster itself: never another address, never a clash.
    dashboard = "127.0.0.1:0" if _bokeh() else None
    return LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                        host="127.0.0.1", dashboard_address=dashboard, env=dict(WORKER_ENV),
                        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}, silence_logs=logging.ERROR)


def run_on_dask(tasks: Sequence, on_done: Callable, *, scheduler: str | None, workers: int | None,
                announce: Callable[[str], None]) -> str | None:
    """Submit every task (:func:`workcycle.sim.jobs.sweep.run_point`) and report each as it ends:
    ``on_done(task, row, "")``, or ``on_done(task, None, message)`` for one that raised.

    Returns the dashboard's link, or None where there is none.
    """
    from distributed import Client, as_completed

    from workcycle.sim.jobs.sweep import run_point

    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(_local_cluster(workers))
            client = stack.enter_context(Client(cluster))
            where = f"a LocalCluster of {len(cluster.workers)} single-threaded worker processes"
        else:
            client = stack.enter_context(Client(scheduler, timeout="20s"))
            n = len(client.scheduler_info(n_workers=-1).get("workers", {}))
            where = f"the scheduler {scheduler} ({n} worker{'s' if n != 1 else ''} now)"
        services = client.scheduler_info(n_workers=0).get("services", {})
        # the HTTP server is there without bokeh too (health checks); the dashboard is not
        has_bokeh = client.run_on_scheduler(_bokeh) if scheduler else _bokeh()
        link = client.dashboard_link if "dashboard" in services and has_bokeh else None
        announce(f"dask: {where}; dashboard {link or 'none (install bokeh for one)'}")
        by_key = {}
        futures = []
        for t in tasks:
            fut = client.submit(run_point, t, 1, key=f"sweep-{t.key}", pure=False, retries=RETRIES)
            by_key[fut.key] = t
            futures.append(fut)
        for fut in as_completed(futures):
            task = by_key[fut.key]
            if fut.status == "finished":
                on_done(task, fut.result(), "")
            else:
                exc = fut.exception()
                on_done(task, None, f"{type(exc).__name__}: {exc}")
            fut.release()
        return link
