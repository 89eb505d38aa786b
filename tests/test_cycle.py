"""A cycle of moves ([cycle] in a scenario): its cost against its single moves and the closed
form of a dwell, its replay's torque jump at a pick against the analytic one, its scenario
errors, and its runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest
from rerun.chunk import RrdReader

from workcycle.optimizer.arm import backend
from workcycle.optimizer.base.errors import ScenarioError
from workcycle.optimizer.scenario import loader
from workcycle.optimizer.scenario.toml_text import to_toml
from workcycle.optimizer.search.optimize import slack_map, synchronised_seeds
from workcycle.sim.validate.replay import replay

_RELATIVE = 1e-9  # a sum of the same integrals in another order: round-off
_ROUNDOFF = 1e-9  # [N·m] MuJoCo's and the analytic torques agree to about 1e-12 N·m

A = [-0.266, -0.607, -1.928]
B = [1.004, 0.507, 1.676]
C = [0.3, -0.2, -1.0]


def _cycle(stops: str, closed: bool = False, extra: str = "") -> loader.Scenario:
    return loader.loads(f"[robot]\npayload = 0.5\n[limits]\ncycle_time = 30.0\n{extra}\n[cycle]\n"
                        f"closed = {str(closed).lower()}\nstops = [{stops}]\n")


def _x(problem) -> np.ndarray:
    """A cycle's x: each move a synchronised motion in the middle of its range."""
    return np.concatenate([slack_map(p)(synchronised_seeds(p, 3)[1:2])[0] for p in problem.moves])


def test_a_cycle_is_the_sum_of_its_moves():
    sc = _cycle(f"{{ joints = {A} }}, {{ joints = {B}, pick = 2.0 }}, {{ joints = {C}, place = true }}")
    pr = sc.problem
    x = _x(pr)
    ev = pr.evaluate(x, refine="all")
    singles = []
    for (qa, qb), payload in (((A, B), 0.5), ((B, C), 2.5)):
        one = loader.loads(f"[robot]\npayload = {payload}\n[limits]\ncycle_time = 30.0\n"
                           f"[task]\nstart = {{ joints = {qa} }}\nend = {{ joints = {qb} }}\n")
        singles.append(one.problem)
    evs = [p.evaluate(x[s], refine="all") for p, s in zip(singles, pr.slices, strict=True)]
    assert ev.f[0] == pytest.approx(sum(e.f[0] for e in evs), rel=_RELATIVE)
    assert np.array_equal(ev.peak_torque[0], np.maximum(evs[0].peak_torque[0], evs[1].peak_torque[0]))
    assert ev.cycle_time[0] == pytest.approx(evs[0].cycle_time[0] + evs[1].cycle_time[0], rel=1e-15)
    assert pr.payloads.tolist() == [0.5, 2.5]
    assert pr.x_names[:2] == ("m1.v1", "m1.v2") and pr.x_names[-1] == "m2.t3"
    assert ev.names[-1] == "t_cycle <= t_cap" and ev.names[0] == "move 1: v1 >= 0"


def test_a_dwell_costs_the_closed_form_of_holding_still():
    pr0 = _cycle(f"{{ joints = {A} }}, {{ joints = {B}, pick = 2.0 }}, {{ joints = {C}, place = true }}").problem
    dwell = 0.7
    pr = _cycle(f"{{ joints = {A} }}, {{ joints = {B}, pick = 2.0, dwell = {dwell} }}, "
                f"{{ joints = {C}, place = true }}").problem
    x = _x(pr0)
    # the paper's arm held still at B with the 0.5 kg tool and the 2 kg part: τ = ∂V/∂q, angles
    # from the vertical (spec §1, Tab. 2)
    g, l2, l3, m2, m3, c2, c3, mp = 9.81, 1.0, 1.0, 1.2, 1.0, 0.5, 0.5, 2.5
    s2, s23 = np.sin(B[1]), np.sin(B[1] + B[2])
    tau3 = -g * (m3 * c3 + mp * l3) * s23
    tau2 = -g * (m2 * c2 + (m3 + mp) * l2) * s2 + tau3
    w = [0.1, 0.6, 0.3]  # the paper's weights
    closed_form = (w[1] * tau2**2 + w[2] * tau3**2) * dwell
    extra = pr.evaluate(x).f[0] - pr0.evaluate(x).f[0]
    assert extra == pytest.approx(closed_form, rel=1e-12)
    assert pr.evaluate(x).cycle_time[0] == pytest.approx(pr0.evaluate(x).cycle_time[0] + dwell, rel=1e-15)


def test_the_torque_jump_at_a_pick_in_mujoco_is_the_analytic_one():
    sc = _cycle(f"{{ joints = {A} }}, {{ joints = {B}, pick = 2.0, dwell = 0.2 }}, {{ joints = {C}, place = true }}")
    pr = sc.problem
    x = _x(pr)
    r = replay(sc, x)
    pick = next(s for s in r.segments if s.kind == "dwell").start  # the arm arrives at B: the part is taken up
    k = int(np.searchsorted(r.time, pick - 1e-12))
    assert r.time[k - 1] < pick <= r.time[k]
    jump_mujoco = r.tau_required[k] - r.tau_required[k - 1]
    analytic = pr.torques(x, r.time[k - 1:k + 1])
    jump_analytic = analytic[1] - analytic[0]
    assert np.max(np.abs(jump_mujoco - jump_analytic)) < _ROUNDOFF
    # the jump is the part's gravity torque, about 2 kg·g·l3 on joint 3: not nothing
    assert abs(jump_analytic[2]) > 5.0
    # and where the arm carries the part, MuJoCo holds it with the analytic gravity torque
    mid = int(np.searchsorted(r.time, pick + 0.1))
    held = backend.gravity_torque(np.array(B), pr.arm.replace(payload=2.5))
    assert np.max(np.abs(r.tau_required[mid] - held)) < _ROUNDOFF
    # the place: the jump back when the arm leaves C is not in this cycle (C is its last stop)
    assert [s.payload for s in r.segments] == [0.5, 2.5, 2.5]


def test_the_resolved_table_reloads_to_the_same_cycle():
    sc = _cycle(f"{{ name = 'home', joints = {A}, dwell = 0.1 }}, {{ name = 'pick', joints = {B}, pick = 2.0, "
                f"dwell = 0.3, cap = 9.0 }}, {{ name = 'place', joints = {C}, place = true, dwell = 0.3 }}",
                closed=True)
    again = loader.loads(to_toml(sc.resolved))
    assert loader.fingerprint(again) == loader.fingerprint(sc)
    assert again.problem.stops == ("home", "pick", "place", "home")
    assert again.problem.dwell.tolist() == [0.1, 0.3, 0.3, 0.0]  # the first stop's dwell counted once
    assert again.problem.moves[0].cycle_cap == 9.0 and again.problem.moves[1].cycle_cap == pytest.approx(29.3)


def test_a_stop_by_name_is_the_earlier_stops_point():
    sc = _cycle(f"{{ name = 'home', joints = {A} }}, {{ joints = {B}, pick = 1.0 }}, {{ stop = 'home' }}, "
                f"{{ joints = {C}, place = true }}, {{ stop = 'home' }}")
    pr = sc.problem
    assert pr.stops == ("home", "stop 2", "home (2)", "stop 4", "home (3)")
    assert np.array_equal(pr.moves[1].q_end, np.array(A)) and np.array_equal(pr.moves[3].q_end, np.array(A))
    assert pr.payloads.tolist() == [0.5, 1.5, 1.5, 0.5]


def test_a_single_move_scenario_has_no_cycle_section():
    sc = loader.load("paper")
    assert "cycle" not in sc.resolved and "task" in sc.resolved


@pytest.mark.parametrize("stops, closed, extra, field, reason", [
    (f"{{ joints = {A} }}", False, "", "cycle.stops", "expected 2 to 64 stops, got 1"),
    (f"{{ joints = {A}, wait = 1 }}, {{ joints = {B} }}", False, "", "cycle.stops[0].wait", "unknown key"),
    (f"{{ joints = {A}, dwell = -1 }}, {{ joints = {B} }}", False, "", "cycle.stops[0].dwell", "must be >= 0, got -1"),
    (f"{{ joints = {A}, dwell = nan }}, {{ joints = {B} }}", False, "", "cycle.stops[0].dwell",
     "must be finite, got nan"),
    (f"{{ joints = {A}, pick = 'heavy' }}, {{ joints = {B} }}", False, "", "cycle.stops[0].pick",
     "expected a number, got str 'heavy'"),
    (f"{{ joints = {A} }}, {{ joints = {B}, place = true }}", False, "", "cycle.stops[1].place",
     "the arm carries no part here"),
    (f"{{ joints = {A}, pick = 1 }}, {{ joints = {B}, pick = 1 }}", False, "", "cycle.stops[1].pick",
     "the arm already carries a part here"),
    (f"{{ joints = {A}, pick = 1 }}, {{ joints = {B} }}", True, "", "cycle.stops",
     "a closed cycle must place its part before it returns; it still carries 1 kg"),
    (f"{{ joints = {A} }}, {{ joints = {A} }}", False, "", "cycle.stops[1]",
     "is at the same joints as stop 'stop 1', so there is no motion between them"),
    (f"{{ name = 'p', joints = {A} }}, {{ name = 'p', joints = {B} }}", False, "", "cycle.stops[1].name",
     "'p' names an earlier stop too"),
    (f"{{ joints = {A}, dwell = 20 }}, {{ joints = {B}, dwell = 10 }}", False, "", "cycle.stops",
     "the dwells take 30 s, leaving no time of the cycle's cap of 30 s to move"),
    (f"{{ joints = {A} }}, {{ joints = {B} }}", False, "[uncertainty]\npayload = 0.1", "uncertainty",
     "a cycle is searched and replayed for its nominal plant; a box of plants is for a single move"),
    (f"{{ joints = {A} }}, {{ joints = {B} }}", False, f"[task]\nstart = {{ joints = {A} }}", "task",
     "a scenario with cycle.stops gives its points there, not in [task]"),
    ("1, 2", False, "", "cycle.stops", "expected a list of at most 64 tables, got [1, 2]"),
    (f"{{ joints = {A} }}, {{ joints = {B}, pick = 8.0, dwell = 0.5 }}", False, "", "cycle.stops[1]",
     "holding 8.5 kg here needs |M2| = 120.4 N·m, over its limit of 50 N·m"),
    (f"{{ joints = {A} }}, {{ stop = 'home' }}", False, "", "cycle.stops[1].stop",
     "names no earlier stop: 'home' (earlier: 'stop 1')"),
    (f"{{ joints = {A} }}, {{ stop = 'stop 1', joints = {B} }}", False, "", "cycle.stops[1].stop",
     "names an earlier stop; give no other point keys with it"),
    (f"{{ joints = {A} }}, {{ stop = 1 }}", False, "", "cycle.stops[1].stop",
     "expected the name of an earlier stop, got 1"),
])
def test_bad_cycles_name_the_field(stops, closed, extra, field, reason):
    with pytest.raises(ScenarioError) as e:
        _cycle(stops, closed, extra)
    assert (e.value.field, e.value.reason) == (field, reason)


def test_a_move_that_cannot_meet_its_cap_names_the_stop():
    with pytest.raises(ScenarioError) as e:
        _cycle(f"{{ joints = {A} }}, {{ joints = {B}, cap = 0.5 }}")
    assert e.value.field == "cycle.stops[1].cap"
    assert e.value.reason.startswith("move 1 (stop 1 to stop 2): joint 1 needs at least")


def test_the_shipped_pick_and_place():
    from workcycle.sim.jobs.commands import load_scenario

    pr = load_scenario("pick_place").problem
    assert pr.stops == ("home", "pick", "place", "home") and pr.n == 6 and pr.dim == 36
    assert pr.payloads.tolist() == [0.0, 3.0, 0.0] and pr.hold_payload.tolist() == [0.0, 3.0, 3.0, 0.0]
    assert pr.dwell.tolist() == [0.0, 0.3, 0.3, 0.0]
    # the pick and place points are the tool flange's, solved from near
    for k, point in ((1, [0.05, 0.9, 0.07]), (2, [0.2, -0.33, 0.86])):
        site = backend.end_effector(pr.moves[k].q_start, pr.arm)
        assert np.linalg.norm(site - np.array(point)) < 1e-9


@pytest.mark.slow
def test_the_shipped_paper_cycle_runs_and_passes(tmp_path: Path):
    out = subprocess.run([sys.executable, "-m", "workcycle.sim.app.cli", "run", "paper_cycle", "--json",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    moves = doc["moves"]
    assert [m["payload"] for m in moves] == [2.0, 0.0]
    # the same path costs more with the part than without it
    assert moves[0]["f"] > 5 * moves[1]["f"]
    assert doc["validation"]["passed"] and len(doc["validation"]["moves"]) == 2


def _read(path):
    """entity path -> {"static" or a timeline's name: [record batches]}."""
    out = {}
    for chunk in RrdReader(path).stream().to_chunks():
        names = chunk.timeline_names
        out.setdefault(chunk.entity_path, {}).setdefault(names[0] if names else "static", []).append(
            chunk.to_record_batch())
    return out


def test_the_recording_shows_the_moves_and_the_stops(tmp_path: Path):
    from workcycle.sim.recording.helpers import time_nanos
    from workcycle.sim.recording.run import write_recording

    sc = _cycle(f"{{ name = 'home', joints = {A} }}, {{ name = 'pick', joints = {B}, pick = 2.0, dwell = 0.2 }}, "
                f"{{ name = 'place', joints = {C}, place = true }}")
    x = _x(sc.problem)
    r = replay(sc, x)
    path = write_recording(tmp_path / "recording.rrd", sc, r, [], [])
    rec = _read(path)

    def _scalars(entity):
        (b,) = rec[entity]["time"]
        return b.column("time").cast(pa.int64()).to_numpy(), pc.list_flatten(b.column("Scalars:scalars")).to_numpy()

    def _static(entity, component):
        return rec[entity]["static"][-1].column(component)[0].as_py()

    t, payload = _scalars("/cycle/payload")
    assert np.array_equal(t, time_nanos(r.time))
    pick = r.segments[1].start
    assert np.all(payload[r.time < pick] == 0.5) and np.all(payload[r.time >= pick] == 2.5)
    _, move = _scalars("/cycle/move")
    assert set(move.tolist()) == {0.0, 1.0, 2.0}  # 0: the dwell at pick
    for k, (name, q) in enumerate((("1. home", A), ("2. pick (dwell 0.2 s, pick 2 kg)", B), ("3. place (place)", C))):
        assert _static(f"/world/points/stop{k + 1}", "Points3D:labels") == [name]
        (p,) = _static(f"/world/points/stop{k + 1}", "Points3D:positions")
        np.testing.assert_allclose(p, backend.end_effector(np.array(q), sc.problem.arm), rtol=0, atol=1e-6)
    texts = [row.as_py()[0] for b in rec["/cycle/segments"]["time"] for row in b.column("TextLog:text")]
    assert [s[:6] for s in texts] == ["move 1", "dwell ", "move 2"]
    (summary,) = [b.column("TextDocument:text")[0].as_py()[0] for b in rec["/summary"]["static"]]
    assert "| 2 | pick → place | 2.5 |" in summary


def test_a_peak_held_through_a_dwell_is_timed_at_the_arrival():
    # an open cycle that ends picking a part up at B: only its last dwell carries it, and it
    # holds B against the part's weight (8.5 kg there would be over the limits: see the bad cycles above)
    sc = _cycle(f"{{ joints = {A} }}, {{ joints = {B}, pick = 2.0, dwell = 0.5 }}")
    pr = sc.problem
    x = _x(pr)
    ev = pr.evaluate(x, refine="all")
    held = np.abs(pr.hold_torque[1])
    (move,) = pr.move_evaluations(x)
    assert held[2] > move.peak_torque[0][2]  # the premise
    assert ev.peak_torque[0][2] == held[2]
    arrival = move.cycle_time[0]
    assert ev.peak_time[0][2] == pytest.approx(arrival, abs=1e-12)
    assert pr.segments(x)[-1].kind == "dwell" and pr.segments(x)[-1].start == pytest.approx(arrival, abs=1e-12)


def test_regress_takes_a_cycles_moves(tmp_path):
    """`workcycle regress` of a cycle compares the analytic model with MuJoCo along each move's
    shortest synchronised motion."""
    from workcycle.sim.analysis.regress import default_x

    sc = loader.load("paper_cycle")
    x = default_x(sc)
    assert x.shape == (sc.problem.dim,)
    assert sc.problem.evaluate(x).cycle_time[0] < sc.problem.horizon
    out = subprocess.run([sys.executable, "-m", "workcycle.sim.app.cli", "regress", "paper_cycle"],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.rstrip().endswith("verdict: passed")


def test_the_candidates_table_of_a_cycle_has_each_moves_entries():
    from workcycle.sim.recording.text import candidates_markdown

    pr = _cycle(f"{{ joints = {A} }}, {{ joints = {B}, pick = 2.0 }}, {{ joints = {C}, place = true }}").problem
    x = _x(pr)
    table = candidates_markdown([dict(index=1, x=x, f=1.5, cycle_time=2.5, feasible=True, passed=True, reasons=[])],
                                x, pr.n, False, pr.x_names)
    head, _, row = table.splitlines()[-3:]
    assert head == ("| # | m1 v [rad/s] | m1 t [s] | m2 v [rad/s] | m2 t [s] | f | t_k [s] | analytic | simulation "
                    "| reasons |")
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[0] == "1 ★" and cells[5:] == ["1.50", "2.5000", "feasible", "passed", "–"]
    assert [float(v) for v in cells[3].split(", ")] == pytest.approx(x[pr.slices[1]][:3], rel=1e-3)
