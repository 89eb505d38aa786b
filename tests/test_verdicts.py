"""Verdicts for CI systems (sim/outputs/verdicts.py): `validate`, `run` and `regress` write their
checks as JUnit XML with --junit and as a Markdown table with --summary. The JUnit file is read
back with junitparser, as a CI system's test reporter reads it."""

from __future__ import annotations

import json

import pytest
from junitparser import Failure, JUnitXml

from workcycle.optimizer.config.paper import PAPER_X

PAPER_X_TEXT = ",".join(repr(float(v)) for v in PAPER_X)
#: A cycle of the paper's scenario that passes every check: its optimum (`workcycle optimize --json`).
PASSING_X = "0.2146311885264951,0.19316681032245545,0.6090733137283141,0.0,0.00014148722495056863,0.0"


def _cases(path):
    (suite,) = list(JUnitXml.fromfile(str(path)))
    return suite, {c.name: c for c in suite}


@pytest.mark.parametrize("x, failed", [(PASSING_X, set()), (PAPER_X_TEXT, {"required torque"})],
                         ids=["passing", "failing"])
def test_validate_writes_one_testcase_per_check(cli, tmp_path, x, failed):
    junit, summary = tmp_path / "v.xml", tmp_path / "v.md"
    code, out, _ = cli("validate", "--x", x, "--junit", junit, "--summary", summary, "--json")
    doc = json.loads(out)
    assert code == (1 if failed else 0)
    suite, cases = _cases(junit)
    assert suite.name == "workcycle validate paper"
    assert set(cases) == {c["check"] for c in doc["checks"]} and suite.tests == len(doc["checks"]) == 7
    assert suite.failures == len(failed) and {n for n, c in cases.items() if not c.is_passed} == failed
    for name in failed:  # the failure's message gives the value, the threshold and the reason
        (result,) = cases[name].result
        assert isinstance(result, Failure)
        check = next(c for c in doc["checks"] if c["check"] == name)
        assert result.message.startswith(check["detail"]) and "threshold" in result.message
    text = summary.read_text(encoding="utf-8")
    assert text.startswith("### workcycle validate paper: " + ("passed" if not failed else "FAILED (1 of 7 checks)"))
    assert text.count("\n| validate: ") == 7


def test_regress_writes_each_comparison(cli, tmp_path):
    junit = tmp_path / "r.xml"
    code, out, _ = cli("regress", "--samples", "20", "--junit", junit, "--json")
    assert code == 0
    suite, cases = _cases(junit)
    doc = json.loads(out)
    assert suite.tests == len(doc["trajectory"]) + len(doc["random"]) and suite.failures == 0
    assert sorted(c.classname for c in suite) == ["regress.random"] * len(doc["random"]) + [
        "regress.trajectory"] * len(doc["trajectory"])


@pytest.mark.slow
def test_run_writes_the_chosen_cycles_checks_and_its_verdict(cli, tmp_path):
    junit = tmp_path / "run.xml"
    code, _, err = cli("run", "--out", tmp_path / "runs", "--junit", junit)
    assert code == 0, err
    suite, cases = _cases(junit)
    assert "verdict" in cases and suite.tests == 8 and suite.failures == 0


@pytest.mark.parametrize("where, reason", [
    ("folder", "is a folder; give a file's path"),
    ("missing/v.xml", "no such folder"),
    (" ", "must name a file"),
])
def test_a_path_that_cannot_be_written_is_refused_before_any_work(cli, tmp_path, where, reason):
    (tmp_path / "folder").mkdir()
    target = where if where.strip() == "" else str(tmp_path / where)
    code, out, err = cli("validate", "--x", PASSING_X, "--junit", target)
    assert (code, out) == (2, "") and err.startswith("workcycle: error: --junit: ") and reason in err
    assert err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder"]  # nothing written
