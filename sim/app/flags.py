"""The command line's flags: the numeric argparse types (a flag takes the finite bounds of the
scenario field it stands for, :data:`workcycle.optimizer.config.schema.FIELDS`, or stated ones), the
flag a library field was given by (:func:`flag_of`), and the error of a bad command line.
"""

from __future__ import annotations

import argparse
import math

from workcycle.optimizer.config.schema import FIELDS

__all__ = ["NAMED_FLAGS", "UsageError", "add_verdict_flags", "field_type", "flag_of", "number"]

#: The library fields (arguments of the jobs) that a command line gives as the flag of the same name.
NAMED_FLAGS = frozenset({"x", "result", "out", "points", "plots", "samples", "scheduler", "workers", "junit",
                         "summary", "trajectory", "rate", "format"})


class UsageError(Exception):
    """Bad input from the command line itself (argparse); the message is one line."""


def flag_of(args, field: str) -> str:
    """The name the user gave a library field on this command line (args: the parsed ones, or None)."""
    if field == "x" and getattr(args, "x", None) is None and getattr(args, "result", None) is not None:
        return "--result"
    if field in NAMED_FLAGS:
        return "--" + field
    if field.startswith("ranges."):  # validate's box: --perturb-payload, ...
        return "--perturb-" + field.removeprefix("ranges.")
    return field


def number(lo: float, hi: float, *, integer: bool = False, lo_open: bool = False, field: str | None = None):
    """An argparse type: a finite number in [lo, hi] (> lo where lo_open), a whole one if integer
    (argparse names the option). ``field`` names the scenario field the flag stands for, whose
    bounds these are; the bounds and the field are attributes of the type, for the tests."""

    def parse(text: str):
        try:
            v = (int(text) if len(text) <= 30 else None) if integer else float(text)
        except ValueError:
            v = None
        if v is None:
            raise argparse.ArgumentTypeError(f"expected a {'whole number' if integer else 'number'}, "
                                             f"got {text[:40]!r}")
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"must be finite, got {text[:40]!r}")
        if v < lo or (lo_open and v == lo):
            raise argparse.ArgumentTypeError(f"must be {'>' if lo_open else '>='} {lo:g}, got {text[:40]}")
        if v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi:,}, got {text[:40]}" if integer else
                                             f"must be <= {hi:g}, got {text[:40]}")
        return v

    parse.bounds, parse.lo_open, parse.integer, parse.field = (lo, hi), lo_open, integer, field
    return parse


def field_type(name: str):
    """An argparse type with the bounds of the scenario field ``name`` (``section.key``)."""
    section, _, key = name.rpartition(".")
    f = FIELDS[section][key]
    return number(f.lo, f.hi, integer=f.kind == "int", lo_open=f.lo_open, field=name)


def add_verdict_flags(parser) -> None:
    """--junit FILE and --summary FILE: the command's checks for a CI system
    (:mod:`workcycle.sim.outputs.verdicts`)."""
    parser.add_argument("--junit", metavar="FILE", help="also write the checks as JUnit XML, one testcase each "
                        "(GitLab, Jenkins and GitHub test reporters read it)")
    parser.add_argument("--summary", metavar="FILE", help="also write the checks as a Markdown table (a CI job's "
                        "summary)")
