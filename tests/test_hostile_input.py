"""Hostile input: every file the tool reads, every numeric field and every MJCF value.

Each case must end with exit 2, nothing on stdout, exactly one line on stderr that names the
field (``workcycle: error: <field>: <reason>``), no traceback, and nothing written. FIFOs and
devices run in a fresh process with a timeout, so that a regression hangs the test, not the
suite; the rest run in-process (the ``cli`` fixture).
"""

import errno
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import reference_verdict

from workcycle.optimizer.base import files
from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.config.paper import PAPER_X
from workcycle.optimizer.config.schema import FIELDS
from workcycle.optimizer.scenario.loader import fingerprint, load, loads, to_toml
from workcycle.sim.jobs import commands as jobs
from workcycle.sim.plant.mjcf import ARM_XML
from workcycle.sim.plant.robot import READER

X = ",".join(str(float(v)) for v in PAPER_X)
#: A process that the guard lets through must have finished well within this [s].
HANG_TIMEOUT = 60
NUMERIC_KINDS = ("float", "int", "joints", "vec3s", "mat33")


def _assert_bad_input(code, out, err, field):
    """Exit 2, one line naming field, no traceback."""
    assert code == 2, (code, out, err)
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"workcycle: error: {field}"), lines[0]
    assert "Traceback" not in err


def _fresh(*argv, cwd):
    """`workcycle *argv` in a fresh process that must end within HANG_TIMEOUT."""
    p = subprocess.run([sys.executable, "-m", "workcycle.sim.app.cli", *map(str, argv)], cwd=cwd,
                       capture_output=True, text=True, timeout=HANG_TIMEOUT)
    return p.returncode, p.stdout, p.stderr


@pytest.fixture
def here(tmp_path, monkeypatch):
    """A fresh working folder; the test checks that nothing new appears in it."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _arm(folder: Path, old: str = "", new: str = "", name: str = "arm.xml") -> Path:
    text = ARM_XML.read_text(encoding="utf-8")
    if old:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    p = folder / name
    p.write_text(text, encoding="utf-8")
    return p


def _mjcf_scenario(folder: Path, mjcf: str) -> Path:
    p = folder / "s.toml"
    p.write_text(f'name = "m"\n[robot]\nmjcf = {json.dumps(mjcf)}\n', encoding="utf-8")
    return p


# -- files: FIFOs and devices (fresh processes, a hang fails) ---------------------------------
def _fifo(folder: Path, name: str) -> Path:
    p = folder / name
    os.mkfifo(p)
    return p


def _with_include(folder: Path, target: str) -> Path:
    _arm(folder, "<worldbody>", f'<include file="{target}"/>\n  <worldbody>')
    return _mjcf_scenario(folder, "arm.xml")


def _with_mesh(folder: Path, target: str) -> Path:
    _arm(folder, "<asset>", f'<asset>\n    <mesh name="extra" file="{target}"/>')
    return _mjcf_scenario(folder, "arm.xml")


BLOCKING = {
    "result FIFO": lambda d: (["validate", "--result", _fifo(d, "r.json")], "--result"),
    "result /dev/zero": lambda d: (["validate", "--result", "/dev/zero"], "--result"),
    "scenario FIFO": lambda d: (["evaluate", _fifo(d, "s.toml"), "--x", X], "scenario"),
    "scenario /dev/zero": lambda d: (["evaluate", "/dev/zero", "--x", X], "scenario"),
    "robot.mjcf FIFO": lambda d: (["evaluate", _mjcf_scenario(d, str(_fifo(d, "arm.xml"))), "--x", X],
                                  "robot.mjcf"),
    "robot.mjcf /dev/zero": lambda d: (["evaluate", _mjcf_scenario(d, "/dev/zero"), "--x", X], "robot.mjcf"),
    "include FIFO": lambda d: (["evaluate", (_fifo(d, "parts.xml"), _with_include(d, "parts.xml"))[1],
                                "--x", X], "robot.mjcf: include 'parts.xml'"),
    "include /dev/zero": lambda d: (["evaluate", _with_include(d, "/dev/zero"), "--x", X],
                                    "robot.mjcf: include '/dev/zero'"),
    "mesh FIFO": lambda d: (["evaluate", (_fifo(d, "m.stl"), _with_mesh(d, "m.stl"))[1], "--x", X],
                            "robot.mjcf: mesh 'm.stl'"),
    "mesh /dev/zero": lambda d: (["evaluate", _with_mesh(d, "/dev/zero"), "--x", X], "robot.mjcf: mesh '/dev/zero'"),
    "run with a FIFO scenario": lambda d: (["run", _fifo(d, "s.toml"), "--out", d / "out"], "scenario"),
    "pareto with a FIFO scenario": lambda d: (["pareto", _fifo(d, "s.toml"), "--out", d / "out"], "scenario"),
    "scenario /dev/stdin": lambda d: (["evaluate", "/dev/stdin", "--x", X], "scenario"),
    "result /dev/stdin": lambda d: (["validate", "--result", "/dev/stdin"], "--result"),
}


@pytest.mark.parametrize("case", sorted(BLOCKING))
def test_fifos_and_devices_are_refused_without_blocking(case, tmp_path):
    argv, field = BLOCKING[case](tmp_path)
    before = _listing(tmp_path)
    _assert_bad_input(*_fresh(*argv, cwd=tmp_path), field)
    assert _listing(tmp_path) == before


# -- files: everything else that is not a small regular text file (in-process) ---------------
def _sparse(path: Path, size: int) -> Path:
    with open(path, "wb") as f:
        f.truncate(size)
    return path


def _symlink(path: Path, target: str) -> Path:
    path.symlink_to(target)
    return path


def _deep_json(path: Path) -> Path:
    path.write_text("[" * 200_000 + "]" * 200_000, encoding="utf-8")
    return path


#: Entities that expand to 10^9 characters ("billion laughs").
_LAUGHS = ('<?xml version="1.0"?><!DOCTYPE m [<!ENTITY l0 "lol">'
           + "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 10))
           + ']><mujoco model="&l9;"/>')


def _many_includes(d: Path) -> Path:
    n = files.MAX_MJCF_FILES + 1
    for i in range(n):
        (d / f"i{i}.xml").write_text("<mujoco/>", encoding="utf-8")
    (d / "many.xml").write_text("<mujoco>" + "".join(f'<include file="i{i}.xml"/>' for i in range(n))
                                + "</mujoco>", encoding="utf-8")
    return _mjcf_scenario(d, "many.xml")


OTHER_FILES = {
    "result folder": lambda d: (["validate", "--result", d], "--result"),
    "result too large": lambda d: (["validate", "--result", _sparse(d / "r.json", files.MAX_RESULT_BYTES + 1)],
                                   "--result"),
    "result symlink to a device": lambda d: (["validate", "--result", _symlink(d / "r.json", "/dev/zero")],
                                             "--result"),
    "result not UTF-8": lambda d: (["validate", "--result", (d / "r.json", (d / "r.json").write_bytes(
        b'{"x": "\xff\xfe"}'))[0]], "--result"),
    "result nested deeply": lambda d: (["validate", "--result", _deep_json(d / "r.json")], "--result"),
    "result integer too long": lambda d: (["validate", "--result", (d / "r.json", (d / "r.json").write_text(
        '{"x": [' + "9" * 5000 + "]}", encoding="utf-8"))[0]], "--result"),
    "result missing": lambda d: (["validate", "--result", d / "nope.json"], "--result"),
    "scenario folder": lambda d: (["evaluate", d, "--x", X], "scenario"),
    "scenario too large": lambda d: (["evaluate", _sparse(d / "s.toml", files.MAX_SCENARIO_BYTES + 1), "--x", X],
                                     "scenario"),
    "scenario symlink to a device": lambda d: (["evaluate", _symlink(d / "s.toml", "/dev/null"), "--x", X],
                                               "scenario"),
    "scenario not UTF-8": lambda d: (["evaluate", (d / "s.toml", (d / "s.toml").write_bytes(
        b'name = "\xff"\n'))[0], "--x", X], "scenario"),
    "scenario nested deeply": lambda d: (["evaluate", (d / "s.toml", (d / "s.toml").write_text(
        "a = " + "[" * 100_000 + "]" * 100_000, encoding="utf-8"))[0], "--x", X], "s.toml"),
    "scenario integer too long": lambda d: (["evaluate", (d / "s.toml", (d / "s.toml").write_text(
        "seed = " + "9" * 5000, encoding="utf-8"))[0], "--x", X], "s.toml"),
    "robot.mjcf folder": lambda d: (["evaluate", _mjcf_scenario(d, "."), "--x", X], "robot.mjcf"),
    "robot.mjcf too large": lambda d: (["evaluate", (_sparse(d / "big.xml", files.MAX_MJCF_BYTES + 1),
                                                     _mjcf_scenario(d, "big.xml"))[1], "--x", X], "robot.mjcf"),
    "robot.mjcf symlink to a device": lambda d: (["evaluate", (_symlink(d / "arm.xml", "/dev/zero"),
                                                               _mjcf_scenario(d, "arm.xml"))[1], "--x", X],
                                                 "robot.mjcf"),
    "robot.mjcf not XML": lambda d: (["evaluate", ((d / "a.xml").write_bytes(b"\xff\xfe<<"),
                                                   _mjcf_scenario(d, "a.xml"))[1], "--x", X], "robot.mjcf"),
    "include folder": lambda d: (["evaluate", ((d / "sub").mkdir(), _with_include(d, "sub"))[1], "--x", X],
                                 "robot.mjcf: include 'sub'"),
    "include too large": lambda d: (["evaluate", (_sparse(d / "p.xml", files.MAX_MJCF_BYTES + 1),
                                                  _with_include(d, "p.xml"))[1], "--x", X],
                                    "robot.mjcf: include 'p.xml'"),
    "include missing": lambda d: (["evaluate", _with_include(d, "nope.xml"), "--x", X], "robot.mjcf"),
    "mesh too large": lambda d: (["evaluate", (_sparse(d / "m.stl", files.MAX_MESH_BYTES + 1),
                                               _with_mesh(d, "m.stl"))[1], "--x", X], "robot.mjcf: mesh 'm.stl'"),
    "scenario symlink loop": lambda d: (["evaluate", _symlink(d / "s.toml", "s.toml"), "--x", X], "scenario"),
    "scenario empty name": lambda d: (["evaluate", "", "--x", X], "scenario"),
    "result empty": lambda d: (["validate", "--result", (d / "r.json", (d / "r.json").write_text(""))[0]],
                               "--result"),
    "result without x": lambda d: (["validate", "--result", (d / "r.json", (d / "r.json").write_text("[1]"))[0]],
                                   "--result"),
    "result x infinite": lambda d: (["validate", "--result", (d / "r.json", (d / "r.json").write_text(
        '{"x": [1e400, 1, 1, 0, 0, 0]}'))[0]], "--result"),
    "robot.mjcf NUL in its name": lambda d: (["evaluate", _mjcf_scenario(d, "a\u0000b.xml"), "--x", X], "robot.mjcf"),
    "include symlink loop": lambda d: (["evaluate", (_symlink(d / "p.xml", "p.xml"), _with_include(d, "p.xml"))[1],
                                        "--x", X], "robot.mjcf: include 'p.xml'"),
    "robot.mjcf nested deeply": lambda d: (["evaluate", ((d / "a.xml").write_text(
        "<mujoco>" + "<a>" * 200_000 + "</a>" * 200_000 + "</mujoco>"), _mjcf_scenario(d, "a.xml"))[1], "--x", X],
        "robot.mjcf"),
    "robot.mjcf entity expansion": lambda d: (["evaluate", ((d / "a.xml").write_text(_LAUGHS),
                                                            _mjcf_scenario(d, "a.xml"))[1], "--x", X], "robot.mjcf"),
    "include cycle": lambda d: (["evaluate", ((d / "c.xml").write_text('<mujoco><include file="c.xml"/></mujoco>'),
                                              _with_include(d, "c.xml"))[1], "--x", X], "robot.mjcf"),
    "includes beyond the cap": lambda d: (["evaluate", _many_includes(d), "--x", X], "robot.mjcf: names more than"),
    "mesh symlink to a device": lambda d: (["evaluate", (_symlink(d / "m.stl", "/dev/zero"),
                                                         _with_mesh(d, "m.stl"))[1], "--x", X],
                                           "robot.mjcf: mesh 'm.stl'"),
}


@pytest.mark.parametrize("case", sorted(OTHER_FILES))
def test_files_that_are_not_small_regular_text_are_refused(case, here, cli):
    argv, field = OTHER_FILES[case](here)
    before = _listing(here)
    _assert_bad_input(*cli(*argv), field)
    assert _listing(here) == before


def test_an_include_in_a_subfolder_is_guarded_where_mujoco_falls_back_to(tmp_path):
    """MuJoCo looks for an include in the main file's folder, then the including file's."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "a.xml").write_text('<mujoco><include file="b.xml"/></mujoco>', encoding="utf-8")
    os.mkfifo(tmp_path / "sub" / "b.xml")
    _arm(tmp_path, "<worldbody>", '<include file="sub/a.xml"/>\n  <worldbody>')
    with pytest.raises(InputError) as e:
        files.mjcf_files(tmp_path / "arm.xml")
    assert e.value.field == "robot.mjcf: include 'b.xml'"
    assert "is a FIFO" in e.value.reason


def test_the_guard_reads_what_it_checked(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("héllo", encoding="utf-8")
    assert files.read_text(p, "f", 100) == "héllo"
    assert files.mjcf_files(ARM_XML) == [ARM_XML.resolve()]
    with pytest.raises(InputError, match=r"^f: '.*a\.txt' is larger than 0 KiB$"):
        files.read_bytes(p, "f", 3)


# -- numbers: every numeric field, non-finite and huge ----------------------------------------
def test_every_numeric_field_has_finite_bounds():
    for section, fields in FIELDS.items():
        for key, f in fields.items():
            if f.kind in NUMERIC_KINDS:
                assert f.lo is not None and math.isfinite(f.lo), (section, key)
                assert f.hi is not None and math.isfinite(f.hi), (section, key)
                assert f.lo < f.hi, (section, key)


def _toml_number(v: float) -> str:
    return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))


def _bad_values(kind: str):
    """TOML texts of a field of this kind holding a non-finite or huge number."""
    if kind == "int":
        return ["1e308", str(10**30), "-" + str(10**30)]
    out = []
    for v in (math.inf, -math.inf, math.nan, 1e308, -1e308):
        t = _toml_number(v)
        out.append({"vec3s": f"[{t}, 1.0, 1.0]", "mat33": f"[[1.0, 1.0, 1.0], [1.0, {t}, 1.0], [1.0, 1.0, 1.0]]"}
                   .get(kind, t))
    return out


NUMBER_CASES = [(s, k, v) for s, fields in FIELDS.items() for k, f in fields.items() if f.kind in NUMERIC_KINDS
                for v in _bad_values(f.kind) if not (f.allow_inf and v == "inf")]
NUMBER_CASES += [("task", p, f"{{ joints = [0.0, {v}, 0.0] }}") for p in ("start", "end")
                 for v in ("inf", "nan", "1e308")]
NUMBER_CASES += [("task", "end", f"{{ point = [{v}, 0.5, 0.5], reach = 1, elbow = 1 }}")
                 for v in ("inf", "nan", "1e308")]


@pytest.mark.parametrize("section, key, value", NUMBER_CASES, ids=lambda v: str(v)[:30])
def test_non_finite_and_huge_numbers_are_refused_in_every_section(section, key, value, here, cli):
    text = f"{key} = {value}\n" if not section else f"[{section}]\n{key} = {value}\n"
    (here / "s.toml").write_text(text, encoding="utf-8")
    field = f"{section}.{key}" if section else key
    _assert_bad_input(*cli("evaluate", "s.toml", "--x", X), field)
    assert _listing(here) == {"s.toml"}


def test_an_unlimited_jerk_is_the_one_infinite_value():
    sc = loads('[motion]\nshape = "free"\nmax_jerk = inf\n')
    assert all(math.isinf(v) for v in sc.problem.max_jerk)
    assert loads(to_toml(sc.resolved)).resolved == sc.resolved


def test_the_paper_search_at_its_bounds_stays_finite(cli, here):
    """The largest χ, w, c1, c2, α and steps: no overflow, a finite answer."""
    s = FIELDS["search"]
    (here / "s.toml").write_text(
        '[search]\nalgorithm = "paper"\nparticles = 10\niterations = 5\nmax_evaluations = 100\n'
        + "".join(f"{k} = {s[k].hi!r}\n" for k in ("chi", "inertia", "c1", "c2", "alpha", "step_velocity",
                                                   "step_time")), encoding="utf-8")
    code, out, err = cli("optimize", "s.toml", "--json")
    doc = json.loads(out, parse_constant=lambda c: pytest.fail(c))
    verdict = reference_verdict(loads((here / "s.toml").read_text(encoding="utf-8")).problem, doc["x"])
    assert code == (0 if verdict else 1), err  # the exit status is the verdict, judged apart from the kernel
    assert all(math.isfinite(v) for v in doc["x"])


# -- MJCF values ------------------------------------------------------------------------------
M2 = '<motor name="m2" joint="j2" gear="1" ctrlrange="-50 50" forcerange="-50 50"/>'
LINK2 = '<inertial pos="0 0 0.5" mass="1.2" diaginertia="0.1 0.1 0.002"/>'
MJCF_CASES = {
    "forcerange infinite": (M2, M2.replace('forcerange="-50 50"', 'forcerange="-inf inf"'),
                            "robot.mjcf: motor 'm2' forcerange: must be finite"),
    "ctrlrange infinite": (M2, M2.replace('ctrlrange="-50 50"', 'ctrlrange="-inf inf"'),
                           "robot.mjcf: motor 'm2' ctrlrange: must be finite"),
    "forcerange huge": (M2, M2.replace("-50 50", "-1e300 1e300"),
                        "robot.mjcf: actuator 'm2' forcerange: must be <= 1e+09"),
    "mass huge": (LINK2, LINK2.replace('mass="1.2"', 'mass="1e300"'),
                  "robot.mjcf: body 'link2' mass: must be <= 1e+06"),
    "mass not a number": (LINK2, LINK2.replace('mass="1.2"', 'mass="nan"'),
                          "robot.mjcf: inertial mass: must be finite"),
    "inertia huge": (LINK2, LINK2.replace("0.1 0.1 0.002", "1e300 1e300 0.002"),
                     "robot.mjcf: body 'link2' inertia: must be <= 1e+06"),
    "centre of mass not a number": (LINK2, LINK2.replace('pos="0 0 0.5"', 'pos="0 nan 0.5"'),
                                    "robot.mjcf: inertial pos: must be finite"),
    "length huge": ('<body name="link2" pos="0 0 0.4">', '<body name="link2" pos="0 0 1e300">',
                    "robot.mjcf: body 'link2' pos: must be <= 100"),
    "length infinite": ('<body name="link2" pos="0 0 0.4">', '<body name="link2" pos="0 0 inf">',
                        "robot.mjcf: body 'link2' pos: must be finite"),
    "payload huge": ('mass="2"', 'mass="1e300"', "robot.mjcf: body 'payload' mass: must be <= 1e+06"),
    "gravity huge": ('gravity="0 0 -9.81"', 'gravity="0 0 -1e300"', "robot.mjcf: option gravity: must be <= 100"),
    "gravity not a number": ('gravity="0 0 -9.81"', 'gravity="0 0 nan"', "robot.mjcf: option gravity: must be finite"),
}


@pytest.mark.parametrize("case", sorted(MJCF_CASES))
def test_mjcf_values_go_through_the_scenario_checks(case, here, cli):
    old, new, message = MJCF_CASES[case]
    _arm(here, old, new)
    _mjcf_scenario(here, "arm.xml")
    before = _listing(here)
    code, out, err = cli("evaluate", "s.toml", "--x", X)
    _assert_bad_input(code, out, err, message)
    assert _listing(here) == before


@pytest.mark.parametrize("command", ["evaluate", "optimize", "validate", "regress", "run", "pareto"])
def test_an_infinite_forcerange_is_bad_input_for_every_command(command, here, cli):
    old, new, message = MJCF_CASES["forcerange infinite"]
    _arm(here, old, new)
    _mjcf_scenario(here, "arm.xml")
    extra = {"evaluate": ["--x", X], "validate": ["--x", X], "run": ["--out", "out"], "pareto": ["--out", "out"]}
    _assert_bad_input(*cli(command, "s.toml", *extra.get(command, [])), message)
    assert not (here / "out").exists()


def test_an_arm_at_the_bounds_reloads_from_its_resolved_copy(tmp_path):
    """The largest torque limit an MJCF may give: the run folder's scenario.toml reloads."""
    _arm(tmp_path, M2, M2.replace("-50 50", "-1e9 1e9"))
    sc = load(_mjcf_scenario(tmp_path, "arm.xml"), reader=READER)
    assert sc.problem.torque_limit[1] == 1e9
    again = loads(to_toml(sc.resolved))
    assert again.resolved == sc.resolved


# -- names, JSON, fingerprints ----------------------------------------------------------------
@pytest.mark.parametrize("name", ["a\\u001b[31mred", "bell\\u0007", "\\u202eevil", "line\\u2028two", "del\\u007f"])
def test_control_characters_in_a_name_are_refused(name, here, cli):
    (here / "s.toml").write_text(f'name = "{name}"\n', encoding="utf-8")
    code, out, err = cli("evaluate", "s.toml", "--x", X)
    _assert_bad_input(code, out, err, "name")
    assert all(ch.isprintable() for ch in err.rstrip("\n"))


def test_a_description_may_hold_line_breaks_but_no_escape():
    assert loads('description = "two\\nlines\\tand a tab"\n').description == "two\nlines\tand a tab"
    with pytest.raises(InputError, match=r"^description: must not hold control characters"):
        loads('description = "\\u001b[2J"\n')


def _strict(text: str):
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))


def test_infinite_values_are_null_with_their_reason(cli):
    code, out, err = cli("evaluate", "--x", "0,0.596,0.608,1.254,0,1.849", "--json")
    assert code == 0, err
    doc = _strict(out)
    assert doc["cycle_time"] is None and doc["cycle_time_note"] == "null: infinite"
    assert doc["duration"][0] is None and doc["duration_note"] == "null at [0]: infinite"
    assert doc["violations"]["t1 <= t_max"] is None
    assert doc["violations"]["t1 <= t_max_note"] == "null: infinite"


def test_a_joint_that_never_starts_is_bad_input_to_validate(cli):
    """The replay needs a finite cycle: one line, even with --json."""
    _assert_bad_input(*cli("validate", "--x", "0,0.596,0.608,1.254,0,1.849", "--json"), "--x")


def test_the_fingerprint_is_of_the_resolved_problem():
    paper = load()
    # neither the name, the seed, the search nor the order of the fields matters
    assert fingerprint(loads('name = "renamed"\nseed = 3\n[search]\nalgorithm = "paper"\n')) == fingerprint(paper)
    assert fingerprint(loads("[limits]\ncycle_time = 10.0\nvelocity = 1.15\n")) == \
        fingerprint(loads("[limits]\nvelocity = 1.15\ncycle_time = 10.0\n"))
    other = loads("[robot]\npayload = 2.5\n")
    assert fingerprint(other) != fingerprint(paper)
    assert len(fingerprint(paper)) == 64 and int(fingerprint(paper), 16) >= 0


def test_a_result_from_another_scenario_is_refused(tmp_path):
    paper, other = load(), loads("[robot]\npayload = 2.5\n")
    p = tmp_path / "result.json"
    p.write_text(json.dumps({"x": list(PAPER_X), "fingerprint": fingerprint(paper)}), encoding="utf-8")
    x, found = jobs.read_result(p)
    assert list(x) == list(PAPER_X)
    jobs.check_fingerprint(paper, found)
    with pytest.raises(InputError) as e:
        jobs.check_fingerprint(other, found)
    assert e.value.field == "result" and e.value.reason.startswith("was made for another scenario")
    p.write_text(json.dumps({"x": list(PAPER_X)}), encoding="utf-8")
    assert jobs.read_result(p)[1] is None
    jobs.check_fingerprint(other, None)  # no fingerprint: taken as it is
    p.write_text(json.dumps({"x": list(PAPER_X), "fingerprint": 7}), encoding="utf-8")
    with pytest.raises(InputError, match="fingerprint"):
        jobs.read_result(p)


@pytest.mark.parametrize("call, code", [("open", errno.EACCES), ("read", errno.EIO), ("open", errno.EMFILE)])
def test_a_read_the_environment_fails_is_an_os_error_naming_the_path(call, code, tmp_path, monkeypatch):
    """Not bad input: the command line reports it as an environment failure (path and errno)."""
    p = tmp_path / "s.toml"
    p.write_text("", encoding="utf-8")

    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(files.os, call, fail)
    with pytest.raises(OSError) as e:
        load(p)
    assert not isinstance(e.value, InputError)
    assert (e.value.errno, e.value.filename) == (code, str(p))


def test_a_copy_of_an_mjcf_scenario_reloads_to_the_same_problem(tmp_path):
    """A run folder's scenario.toml that names its copy of the MJCF: the same resolved table,
    the same fingerprint, and the copy is what it reads."""
    import shutil

    from workcycle.optimizer.scenario.loader import resolved_with_mjcf

    sc = load(_mjcf_scenario(tmp_path, str(ARM_XML)), reader=READER)
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(ARM_XML, run / "robot.xml")
    (run / "scenario.toml").write_text(to_toml(resolved_with_mjcf(sc, "robot.xml")), encoding="utf-8")
    again = load(run / "scenario.toml", reader=READER)
    assert again.mjcf == (run / "robot.xml").resolve()
    assert again.resolved == sc.resolved
    assert fingerprint(again) == fingerprint(sc)
    with pytest.raises(InputError, match="does not read its arm from an MJCF"):
        resolved_with_mjcf(load(), "robot.xml")


# -- issue 20: a box whose plants cannot exist ----------------------------------------------------
@pytest.mark.parametrize("value, message", [
    ("100", "uncertainty.mass_scale: must be < 100, got 100"),
    ("[10, 100, 10]", "uncertainty.mass_scale[1]: must be < 100, got 100"),
    # 1 − s = 1e-16 leaves the paper's link 1 a smallest principal inertia of 3.3e-18 kg·m²
    ("99.99999999999999", "uncertainty.mass_scale: at 99.99999999999999 % link 1's lightest plant has a mass or "
                          "inertia of 3.33e-18 (kg, kg·m²), not above 1e-15"),
])
def test_a_box_whose_lightest_plant_cannot_exist_is_refused_at_load(value, message, here, cli):
    (here / "s.toml").write_text(f"[uncertainty]\npayload = 0.2\nmass_scale = {value}\n", encoding="utf-8")
    code, out, err = cli("run", "s.toml", "--out", here / "runs")
    _assert_bad_input(code, out, err, "uncertainty.mass_scale")
    assert err == f"workcycle: error: {message}\n"
    assert _listing(here) == {"s.toml"}


# -- issue 20: every numeric flag has its field's finite bounds -----------------------------------
#: What each numeric flag stands for: a scenario field (whose bounds it must have), or None for
#: a flag of the command line alone (which must still have finite bounds).
FLAG_FIELDS = {
    "--seed": "seed", "--perturb-seed": "seed", "--particles": "search.particles",
    "--iterations": "search.iterations", "--perturb": "uncertainty.plants",
    "--perturb-payload": "uncertainty.payload", "--perturb-damping": "uncertainty.damping",
    "--perturb-friction": "uncertainty.friction", "--perturb-armature": "uncertainty.armature",
    "--points": None, "--samples": None, "--tolerance": None, "--mass-tolerance": None,
    "--relative-tolerance": None, "--workers": None, "--rate": None,
}
#: The options that take text, not a number.
TEXT_OPTIONS = {"--x", "--result", "--out", "--algorithm", "--feedforward", "--scheduler", "--beside", "--junit",
                "--summary", "--trajectory", "--format"}


def _numeric_options():
    import argparse

    from workcycle.sim.app.cli import build_parser

    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    for command, parser in sub.choices.items():
        for a in parser._actions:
            if a.option_strings and a.nargs != 0 and a.option_strings[0] not in TEXT_OPTIONS | {"-h"}:
                yield command, a


NUMERIC_OPTIONS = sorted({(c, a.option_strings[0]) for c, a in _numeric_options()})


def test_the_walk_finds_every_numeric_flag():
    assert {flag for _, flag in NUMERIC_OPTIONS} == set(FLAG_FIELDS)


@pytest.mark.parametrize("command, flag", NUMERIC_OPTIONS)
def test_every_numeric_flag_has_its_fields_finite_bounds(command, flag, cli):
    action = next(a for c, a in _numeric_options() if (c, a.option_strings[0]) == (command, flag))
    parse = action.type
    lo, hi = parse.bounds
    assert math.isfinite(lo) and math.isfinite(hi) and lo < hi
    field = FLAG_FIELDS[flag]
    if field is not None:
        section, _, key = field.rpartition(".")
        f = FIELDS[section][key]
        assert (parse.field, lo, hi, parse.lo_open, parse.integer) == (field, f.lo, f.hi, f.lo_open, f.kind == "int")
    # the bounds hold: both ends accepted (unless open), beyond them, non-finite and huge refused
    assert parse(str(hi)) == hi
    if not parse.lo_open:
        assert parse(str(lo)) == lo
    beyond = [str(lo), str(hi * 10 + 1), "-1", "nan", "inf", "-inf", "1e308", "1" + "0" * 400]
    for text in beyond[0 if parse.lo_open else 1:]:
        if text == "-1" and lo < -1:
            continue
        code, out, err = cli(command, flag, text)
        assert code == 2 and out == "", (flag, text, code, err)
        assert err.startswith(f"workcycle: error: argument {flag}: ") and err.count("\n") == 1, err


def test_a_huge_perturbation_range_is_refused(cli, here):
    """The issue's case: --perturb-damping 1e300 printed a 300-digit number."""
    code, out, err = cli("validate", "--x", X, "--perturb", "0", "--perturb-damping", "1e300")
    assert (code, out, err) == (2, "", "workcycle: error: argument --perturb-damping: must be <= 1e+06, got 1e300\n")
    assert _listing(here) == set()


@pytest.mark.parametrize("flag", ["--perturb-payload", "--perturb-damping", "--perturb-friction", "--perturb-armature"])
def test_a_box_flag_without_perturb_is_refused(flag, cli, here):
    code, out, err = cli("validate", "--x", X, flag, "0.1")
    assert (code, out) == (2, "")
    assert err == (f"workcycle: error: argument {flag}: sets the box of --perturb N, which is not given "
                   "(--perturb 0 replays the box's vertices alone)\n")


def test_the_payload_range_is_in_kg(cli):
    """--perturb-payload is a half-width in kg, as uncertainty.payload: the paper's 2 kg ± 0.5 kg."""
    code, out, err = cli("validate", "--x", X, "--perturb", "0", "--perturb-payload", "0.5", "--perturb-damping",
                         "0", "--perturb-friction", "0", "--perturb-armature", "0", "--json")
    doc = json.loads(out)["perturbed"]
    assert doc["box"]["payload"] == 0.5
    assert sorted(r["payload"] for r in doc["results"]) == [1.5, 2.5]
    code, out, err = cli("validate", "--x", X, "--perturb", "0", "--perturb-payload", "2.5")
    assert (code, out, err) == (2, "", "workcycle: error: --perturb-payload: the range ±2.5 kg reaches below 0 kg "
                                       "from the payload's 2 kg\n")


# -- issue 20: the screenshot tool's arguments ----------------------------------------------------
def _screenshot(*argv):
    """``python -m workcycle.sim.screenshot *argv`` in this process: (exit status, stdout, stderr)."""
    import contextlib
    import io

    from workcycle.sim.screenshot import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as e:  # argparse's own errors
            code = e.code
    return code, out.getvalue(), err.getvalue()


SCREENSHOT_CASES = {
    "out a file": (["--out", "a.rrd"], "--out: 'a.rrd' exists and is not a folder"),
    "out under a file": (["--out", "a.rrd/shots"],
                         "--out: 'a.rrd/shots' lies under '{here}/a.rrd', which is not a folder"),
    "out /dev/null": (["--out", "/dev/null"], "--out: '/dev/null' exists and is not a folder"),
    "log a folder": (["--out", "shots", "--log", "."], "--log: '.' is a folder, not a file"),
    "log under a file": (["--out", "shots", "--log", "a.rrd/log"],
                         "--log: 'a.rrd/log': its folder '{here}/a.rrd' does not exist or is not a folder"),
    "time nan": (["--out", "shots", "--time", "nan"],
                 "argument --time: must be a finite number in [0, 1000] s, got 'nan'"),
    "time huge": (["--out", "shots", "--time", "1e300"],
                  "argument --time: must be a finite number in [0, 1000] s, got '1e300'"),
    "size huge": (["--out", "shots", "--size", "99999x99999"],
                  "argument --size: each side must be in [64, 7680] points, got '99999x99999'"),
    "scale": (["--out", "shots", "--scale", "4"], "argument --scale: invalid choice: 4 (choose from 1, 2, 3)"),
}


@pytest.mark.parametrize("case", sorted(SCREENSHOT_CASES))
def test_the_screenshot_tool_refuses_bad_arguments_in_one_line(case, here):
    import rerun as rr

    rec = rr.RecordingStream("workcycle-test")
    rec.save(here / "a.rrd")
    rec.disconnect()
    argv, message = SCREENSHOT_CASES[case]
    code, out, err = _screenshot("a.rrd", *argv)
    assert (code, out) == (2, "")
    assert err == f"screenshot: error: {message.format(here=here)}\n"
    assert _listing(here) == {"a.rrd"}  # nothing made


def test_the_screenshot_tool_makes_nothing_when_unavailable(here, monkeypatch):
    (here / "a.rrd").write_bytes(b"")
    (here / "empty").mkdir()
    monkeypatch.setenv("PATH", str(here / "empty"))  # no Xvfb
    code, out, err = _screenshot("a.rrd", "--out", "shots/deep")
    assert (code, out) == (3, "")
    assert err == "screenshot: unavailable: Xvfb is not installed (Debian: apt-get install xvfb mesa-vulkan-drivers)\n"
    assert _listing(here) == {"a.rrd", "empty"}


def test_the_screenshot_tools_options_are_parsed():
    from workcycle.sim.screenshot import build_parser

    a = build_parser().parse_args(["x.rrd", "y.rrd", "--out", "o", "--views", "--time", "2.5", "--size", "800x600",
                                   "--scale", "1", "--log", "l.txt"])
    assert (a.recordings, a.out, a.views, a.time, a.size, a.scale, a.log) == (
        [Path("x.rrd"), Path("y.rrd")], Path("o"), True, 2.5, (800, 600), 1, Path("l.txt"))
    d = build_parser().parse_args(["x.rrd", "--out", "o"])
    assert (d.views, d.time, d.size, d.scale, d.log) == (False, None, (1920, 1080), 2, None)
