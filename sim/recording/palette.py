"""The recordings' colours (RGB, components 0-255) and the lightening of a colour.

The palette is matplotlib's default colour cycle, the one the PNG figures use. This module
imports nothing, so that a figure can use it without importing Rerun.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["BLUE", "BROWN", "CYAN", "GREEN", "GREY", "JOINT_COLORS", "LIGHTEN", "OLIVE", "ORANGE", "PINK", "PURPLE",
           "RED", "hex_color", "joint_color", "lighter"]

BLUE, ORANGE, GREEN, RED, PURPLE, GREY = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40),
                                          (148, 103, 189), (127, 127, 127))
BROWN, PINK, OLIVE, CYAN = (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207)
#: One colour per joint, joint 1 first: the colour cycle without red (the torque limits, points A
#: and B) and grey (planned paths, neutral lines). An arm of more joints reuses them in turn.
JOINT_COLORS = (BLUE, ORANGE, GREEN, PURPLE, BROWN, PINK, OLIVE, CYAN)

#: Default share of the way from a colour to white taken by :func:`lighter` (0: unchanged, 1: white).
LIGHTEN = 0.55


def joint_color(i: int) -> tuple[int, int, int]:
    """The colour of joint i + 1 (i from 0), taken in turn from :data:`JOINT_COLORS`."""
    return JOINT_COLORS[i % len(JOINT_COLORS)]


def hex_color(color: Sequence[int]) -> str:
    """An RGB colour, components 0-255, as ``#rrggbb`` (matplotlib's form)."""
    return "#" + "".join(f"{int(v):02x}" for v in color)


def lighter(color: Sequence[int], k: float = LIGHTEN) -> tuple[int, ...]:
    """The colour ``k`` of the way to white.

    Args:
      color: an RGB colour, components 0-255.
      k: the share of the way to white, 0 to 1.
    Returns:
      The RGB colour, components rounded to integers (halves to even).
    """
    return tuple(round(float(v + (255 - v) * k)) for v in color)
