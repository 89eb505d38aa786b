"""The library's typed errors.

Bad input raises :class:`InputError` (or a subclass), which names the field or argument it is
about in neutral terms: a scenario field (``task.end``), a function argument (``x``), an MJCF
element (``robot.mjcf: motor m2``). Only the command line knows flags and exit statuses; it maps
an InputError to exit 2 and shows ``<field>: <reason>``. Any other exception is a bug.
"""

from __future__ import annotations

__all__ = ["InputError", "ScenarioError"]


class InputError(ValueError):
    """Bad input: ``field`` names what was given, ``reason`` says what is wrong with it.

    A ValueError, so that callers that catch bad values in general catch it too.
    """

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason

    def __reduce__(self):  # pickles with both arguments
        return type(self), (self.field, self.reason)


class ScenarioError(InputError):
    """A scenario that cannot be used: ``field`` is the scenario field (``task.end``), the
    file (``paper.toml``) or ``scenario`` for the file as a whole."""
