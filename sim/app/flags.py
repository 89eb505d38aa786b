"""The command line's numeric argparse types: a flag takes the finite bounds of the scenario field
it stands for (:data:`workcycle.optimizer.config.schema.FIELDS`), or stated ones.
"""

from __future__ import annotations

import argparse
import math

from workcycle.optimizer.config.schema import FIELDS

__all__ = ["field_type", "number"]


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
