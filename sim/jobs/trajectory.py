"""The jobs of trajectories in and out: ``workcycle validate --trajectory`` and ``workcycle export``.

* :func:`validate_trajectory` reads a trajectory file (:mod:`workcycle.sim.outputs.trajectory_file`),
  checks its values and replays it on the scenario's plant under the replay's torque control
  (:mod:`workcycle.sim.validate.reference`), and judges it with the same checks as a cycle of x.
* :func:`export` samples a run's chosen cycle at a controller's rate, with the analytic torque,
  and writes it as CSV or Parquet.

Bad input raises :class:`~workcycle.optimizer.base.errors.InputError` naming the argument
(``trajectory``, ``run_folder``, ``rate``, ``format``, ``out``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from workcycle.optimizer.base import files
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.problem.cycle import CycleProblem
from workcycle.optimizer.scenario.loader import Scenario
from workcycle.sim.jobs.commands import check_fingerprint, load_scenario, read_result
from workcycle.sim.jobs.warmup import warm_up
from workcycle.sim.outputs import trajectory_file
from workcycle.sim.outputs.trajectory_file import FORMATS, Table
from workcycle.sim.validate.bounds import RATE_RANGE
from workcycle.sim.validate.checks import ValidationReport, assess
from workcycle.sim.validate.reference import reference, replay_reference, required_at_samples

__all__ = ["default_name", "export", "export_times", "validate_trajectory"]

# A cycle end t_k within this round-off of a sample [samples] is that sample.
_ROUNDOFF = 1e-9


def validate_trajectory(sc: Scenario, path: str | Path, *, open_loop: bool = False,
                        feedforward: str = "midpoint") -> tuple[ValidationReport, dict]:
    """Replay the trajectory in the file at path on the scenario's plant and check it.

    Returns:
      The checks' report (its x is empty, its t_k the trajectory's duration) and what the file
      gave: "file", "samples" m, "start" and "duration" [s], "given" (groups), "interpolation",
      "replay_steps", "peak_required_torque" (n,) [N·m], ``mj_inverse`` at the samples' q, q̇, q̈
      (the torque at the file's own rate), and where the file gives τ, "max_torque_difference"
      [N·m], its largest difference from that torque.
    Raises:
      InputError: "trajectory": the file cannot be read as a trajectory of the scenario's arm,
        or its values fail a check (:func:`workcycle.sim.validate.reference.reference`).
    """
    table = trajectory_file.read(path, sc.problem.n, field="trajectory")
    ref = reference(sc, table.t, table.q, table.qd, table.qdd, table.payload, where=table.where,
                    source=repr(str(table.path)), field="trajectory")
    r = replay_reference(sc, ref, open_loop=open_loop, feedforward=feedforward)
    required = required_at_samples(sc, ref)
    info = {
        "file": str(table.path),
        "samples": len(ref.t),
        "start": ref.start,
        "duration": ref.duration,
        "given": list(ref.given) + (["tau"] if table.tau is not None else []),
        "payload": [float(ref.payload.min()), float(ref.payload.max())],
        "interpolation": ref.method,
        "replay_steps": r.steps,
        "peak_required_torque": np.abs(required).max(axis=0),
        "max_torque_difference": None if table.tau is None else float(np.abs(table.tau - required).max()),
    }
    return assess(r, sc.validation), info


def default_name(run_folder: Path, rate: float, fmt: str) -> str:
    """The file export writes when no --out is given: ``<run folder's name>-<rate>hz.<format>``."""
    return f"{Path(run_folder).resolve().name}-{rate:g}hz{FORMATS[fmt]}"


def export_times(cycle_time: float, rate: float) -> np.ndarray:
    """(K + 1,) the sample times k / rate [s], k = 0..K, the last the first at or after t_k."""
    return np.arange(max(math.ceil(cycle_time * rate - _ROUNDOFF), 1) + 1) / rate


def _run_cycle(run_folder: Path) -> tuple[Scenario, np.ndarray]:
    """The scenario and chosen x of a run folder, checked against each other."""
    folder = Path(run_folder)
    if not folder.is_dir():
        raise InputError("run_folder", f"{str(folder)!r} is not a folder" if folder.exists() else
                         f"no such folder {str(folder)!r}")
    result, scenario = folder / "result.json", folder / "scenario.toml"
    for p in (result, scenario):
        if not p.is_file():
            raise InputError("run_folder", f"{str(folder)!r} is not a run folder: it has no {p.name}")
    sc = load_scenario(scenario)
    try:
        chosen = json.loads(files.read_text(result, "run_folder", files.MAX_RESULT_BYTES)).get("x", False)
    except (ValueError, RecursionError, AttributeError):
        chosen = False  # read_result says what is wrong with it
    if chosen is None:
        raise InputError("run_folder", f"{str(folder)!r}: the run chose no cycle (no candidate passed its replay), "
                         "so there is nothing to export")
    x, made_for = read_result(result, sc.problem.dim, field="run_folder")
    check_fingerprint(sc, made_for, field="run_folder")
    return sc, x


def export(run_folder: str | Path, rate: float, fmt: str | None = None, out: str | Path | None = None,
           say=None) -> dict:
    """Write the chosen cycle of a run folder sampled at ``rate`` [Hz], with its analytic torque.

    The samples are at k / rate from t = 0 to the first sample at or after the cycle's end t_k
    (there the arm is at rest at B), columns t, q1..qn, qd1..qdn, qdd1..qddn and tau1..taun
    (:mod:`workcycle.sim.outputs.trajectory_file`), τ from the analytic inverse dynamics (the
    problem's ``torques``), and for a cycle of moves the payload carried at each sample. The run
    folder is not changed.

    Args:
      run_folder: a run's folder (result.json and scenario.toml).
      rate: samples per second [Hz], within RATE_RANGE.
      fmt: "csv" or "parquet"; None: the suffix of out, else csv.
      out: the file to write, which must not exist and must end in the format's suffix; None:
        :func:`default_name` in the current folder.
      say: where to say that the arm's dynamics compile (the first run), one line each.
    Returns:
      "file", "format", "rate" [Hz], "samples", "cycle_time" t_k and "end" (the last sample's
      time) [s], "peak_torque" (n,) max |τ| over the samples [N·m], "scenario" and "x".
    Raises:
      InputError: naming the argument; nothing is written.
    """
    lo, hi = RATE_RANGE
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and lo <= rate <= hi):
        raise InputError("rate", f"expected a rate in [{lo:g}, {hi:g}] Hz, got {rate!r}")
    given = None if out is None else Path(out)
    suffix = {v: k for k, v in FORMATS.items()}
    fmt = fmt or (given is not None and suffix.get(given.suffix.lower())) or "csv"
    if fmt not in FORMATS:
        raise InputError("format", f"expected one of {', '.join(FORMATS)}, got {fmt!r}")
    if given is not None and given.suffix.lower() != FORMATS[fmt]:
        raise InputError("out", f"{str(given)!r} must end in {FORMATS[fmt]} for the {fmt} format (validate "
                         "--trajectory reads a file by its suffix)")
    path = given if given is not None else Path.cwd() / default_name(Path(run_folder), rate, fmt)
    trajectory_file.check_target(path)  # before any work: nothing is computed for a file that exists
    sc, x = _run_cycle(Path(run_folder))
    pr = sc.problem
    warm_up(pr, say, kernel=False)  # the analytic torque needs the arm's dynamics only
    tk = float(pr.timing(x[None]).cycle_time[0])
    t = export_times(tk, rate)
    q, qd, qdd = pr.trajectory(x, t)
    tau = pr.torques(x, t)  # each stretch of a cycle with what the arm carries then
    payload = pr.payload_at(x, t) if isinstance(pr, CycleProblem) else None
    table = Table(path=path, t=t, q=q, qd=qd, qdd=qdd, tau=tau, payload=payload, lines=np.arange(1, len(t) + 1),
                  unit="row")
    trajectory_file.write(path, table, fmt)
    return {"file": str(path), "format": fmt, "rate": float(rate), "samples": len(t), "cycle_time": tk,
            "end": float(t[-1]), "peak_torque": np.abs(tau).max(axis=0), "scenario": sc.name, "x": x}
