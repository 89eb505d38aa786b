"""The recordings' colours (RGB, components 0-255) and the lightening of a colour.

The palette is matplotlib's default colour cycle, the one the PNG figures use. This module
imports nothing, so that a figure can use it without importing Rerun.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["BLUE", "GREEN", "GREY", "JOINT_COLORS", "LIGHTEN", "ORANGE", "PURPLE", "RED", "lighter"]

BLUE, ORANGE, GREEN, RED, PURPLE, GREY = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40),
                                          (148, 103, 189), (127, 127, 127))
#: One colour per joint, joint 1 first.
JOINT_COLORS = (BLUE, ORANGE, GREEN)

#: Default share of the way from a colour to white taken by :func:`lighter` (0: unchanged, 1: white).
LIGHTEN = 0.55


def lighter(color: Sequence[int], k: float = LIGHTEN) -> tuple[int, ...]:
    """The colour ``k`` of the way to white.

    Args:
      color: an RGB colour, components 0-255.
      k: the share of the way to white, 0 to 1.
    Returns:
      The RGB colour, components rounded to integers (halves to even).
    """
    return tuple(round(float(v + (255 - v) * k)) for v in color)
