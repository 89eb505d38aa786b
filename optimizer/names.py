"""The names of the decision vector's entries: one home for reports, recordings and messages.

x = (v1, v2, v3 [rad/s], t1, t2, t3 [s]) for a fixed profile shape; with a free shape it also
holds each joint's jerk time and constant-acceleration time, (ta1, ta2, ta3, tz1, tz2, tz3) [s].
"""

from __future__ import annotations

__all__ = ["X_NAMES", "x_names", "x_form"]

#: Every entry's name, in order; a fixed shape uses the first 6.
X_NAMES = ("v1", "v2", "v3", "t1", "t2", "t3", "ta1", "ta2", "ta3", "tz1", "tz2", "tz3")


def x_names(dim: int) -> tuple[str, ...]:
    """The names of x's ``dim`` entries (6, or 12 with a free shape)."""
    if dim not in (6, 12):
        raise ValueError(f"dim: expected 6 or 12, got {dim}")
    return X_NAMES[:dim]


def x_form(dim: int) -> str:
    """How x of ``dim`` entries is written on one line: ``v1,v2,v3,t1,t2,t3``."""
    return ",".join(x_names(dim))
