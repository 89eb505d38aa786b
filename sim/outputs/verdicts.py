"""Verdicts for CI systems: the checks of a `validate`, `run` or `regress` as JUnit XML (each check
a testcase, which GitLab, Jenkins and GitHub's test reporters render, the value, the threshold
and the reason in a failure's message) and as a Markdown table (a CI job's summary).

Both are made from the command's JSON document (what ``--json`` prints), so they say exactly
what it says. Each file is written whole or not at all: to a temporary file beside it, then
renamed over it.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from pathlib import Path
from xml.etree import ElementTree

from workcycle.optimizer.base.errors import InputError

__all__ = ["KINDS", "Case", "cases", "check_path", "check_paths", "junit_xml", "summary_markdown", "write"]

#: The kinds of document, by the command that made it.
KINDS = ("validate", "run", "regress")


@dataclasses.dataclass(frozen=True)
class Case:
    """One check: its group (classname), name, verdict, and a one-line message."""

    group: str
    name: str
    passed: bool
    message: str


def _number(v) -> str:
    return "–" if v is None else (f"{v:.6g}" if isinstance(v, float) and math.isfinite(v) else str(v))


def _check_cases(group: str, checks: list[dict]) -> list[Case]:
    out = []
    for c in checks:
        message = f"{c['detail']} (value {_number(c['value'])}, threshold {_number(c['threshold'])})"
        out.append(Case(group, c["check"], bool(c["passed"]), message))
    return out


def cases(kind: str, doc: dict) -> list[Case]:
    """The testcases of a command's JSON document (kind: "validate", "run" or "regress")."""
    if kind == "validate":
        out = _check_cases("validate", doc["checks"])
        perturbed = doc.get("perturbed")
        if perturbed:
            ok = perturbed["passed"] == perturbed["plants"]
            out.append(Case("validate", "perturbed plants", ok,
                            f"{perturbed['passed']} of {perturbed['plants']} plants pass"))
        return out
    if kind == "run":
        out = _check_cases("run", doc["validation"]["checks"]) if doc.get("validation") else []
        reasons = "; ".join(doc.get("reasons") or []) or "a candidate passed"
        out.append(Case("run", "verdict", bool(doc["passed"]), reasons))
        return out
    if kind == "regress":
        out = []
        for part in ("trajectory", "random"):
            for name, c in doc[part].items():
                worst = max(c["max_abs"]) if len(c["max_abs"]) else 0.0
                out.append(Case(f"regress.{part}", name, bool(c["passed"]),
                                f"max |analytic - MuJoCo| {_number(float(worst))} {c['unit']} "
                                f"(tolerance {_number(c['tolerance'])}, {c['samples']} samples)"))
        return out
    raise ValueError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")


def junit_xml(suite: str, items: list[Case]) -> str:
    """The cases as a JUnit XML document: one testsuite named ``suite``."""
    failures = sum(not c.passed for c in items)
    root = ElementTree.Element("testsuites", tests=str(len(items)), failures=str(failures))
    ts = ElementTree.SubElement(root, "testsuite", name=suite, tests=str(len(items)), failures=str(failures),
                                errors="0", skipped="0")
    for c in items:
        tc = ElementTree.SubElement(ts, "testcase", classname=c.group, name=c.name)
        if c.passed:
            ElementTree.SubElement(tc, "system-out").text = c.message
        else:
            ElementTree.SubElement(tc, "failure", message=c.message, type="check").text = c.message
    ElementTree.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ElementTree.tostring(root, encoding="unicode") + "\n"


def summary_markdown(title: str, items: list[Case]) -> str:
    """The cases as a Markdown table under a heading with the counts."""
    failed = sum(not c.passed for c in items)
    verdict = "passed" if not failed else f"FAILED ({failed} of {len(items)} checks)"
    lines = [f"### {title}: {verdict}", "", "| check | verdict | detail |", "|---|---|---|"]
    for c in items:
        detail = c.message.replace("|", "\\|")
        lines.append(f"| {c.group}: {c.name} | {'ok' if c.passed else '**FAIL**'} | {detail} |")
    return "\n".join(lines) + "\n"


def check_path(path: str, field: str) -> Path:
    """The path a verdict file will be written to, checked before any work: its folder exists and
    it is not a folder itself.

    Raises:
      InputError: ``field`` (junit or summary), saying why the path cannot be written.
    """
    p = Path(path)
    if not path.strip():
        raise InputError(field, "must name a file")
    if p.is_dir():
        raise InputError(field, f"{path!r} is a folder; give a file's path")
    if not p.parent.is_dir():
        raise InputError(field, f"no such folder {str(p.parent)!r} for {path!r}")
    return p


def check_paths(*, junit: str | None = None, summary: str | None = None) -> None:
    """:func:`check_path` of each path given (None: not asked for)."""
    for field, path in (("junit", junit), ("summary", summary)):
        if path is not None:
            check_path(path, field)


def _write_whole(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write(kind: str, doc: dict, scenario: str, *, junit: str | None = None, summary: str | None = None) -> None:
    """Write the JUnit XML and the Markdown summary of a command's document where asked (None:
    not asked for); scenario names the scenario in their titles."""
    if junit is None and summary is None:
        return
    title = f"workcycle {kind} {scenario}"
    items = cases(kind, doc)
    if junit is not None:
        _write_whole(check_path(junit, "junit"), junit_xml(title, items))
    if summary is not None:
        _write_whole(check_path(summary, "summary"), summary_markdown(title, items))
