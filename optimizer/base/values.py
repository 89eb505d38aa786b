"""Small helpers every layer shares for values and their messages: a message on one line
(:func:`one_line`), a vector as an error message shows it (:func:`fmt_numbers`), and a per-joint
value checked and fitted to an arm of n joints (:func:`per_joint`).
"""

from __future__ import annotations

import math

import numpy as np

from workcycle.optimizer.base.errors import InputError

__all__ = ["fmt_numbers", "one_line", "per_joint"]


def one_line(text) -> str:
    """text (e.g. a MuJoCo message) on one line: its non-blank lines joined by "; "."""
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def fmt_numbers(v) -> str:
    """The numbers of v as "(a, b, c)", 6 significant digits each: how error messages show a vector."""
    return "(" + ", ".join(f"{float(a):.6g}" for a in np.ravel(v)) + ")"


def per_joint(name: str, value, n: int, *, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False,
              allow_inf: bool = False) -> np.ndarray:
    """A scalar (repeated) or n values, one per joint, as a read-only (n,) float array (a copy).

    Args:
      name: the field or argument, for the message.
      lo, hi: the range of every value; lo_open excludes lo itself.
      allow_inf: +inf passes (e.g. "no limit"), whatever hi.
    Raises:
      InputError: ``name``, when value is not numbers, not of shape () or (n,), not finite (NaN
        never passes) or out of range.
    """
    try:
        a = np.array(value, dtype=float)
    except (ValueError, TypeError):
        raise InputError(name, f"expected a number or {n} numbers, got {value!r}") from None
    if a.shape == ():
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise InputError(name, f"expected a scalar or {n} values, one per joint, got shape {a.shape}")
    inf = np.isposinf(a) if allow_inf else np.zeros(n, dtype=bool)
    finite = np.isfinite(a) | inf
    inside = (a > lo if lo_open else a >= lo) & ((a <= hi) | inf)
    if not np.all(finite & inside):
        op = ">" if lo_open else ">="
        if math.isfinite(hi):
            rng = f"in ({lo:g}, {hi:g}]" if lo_open else f"in [{lo:g}, {hi:g}]"
        else:
            rng = f"{op} {lo:g}" if math.isfinite(lo) else ""
        what = "finite values" + (f" {rng}" if rng else "") + (" (or inf)" if allow_inf else "")
        raise InputError(name, f"expected {what}, got {fmt_numbers(a)}")
    a.flags.writeable = False
    return a
