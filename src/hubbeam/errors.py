"""Exceptions raised by hubbeam."""

from __future__ import annotations

__all__ = ["PrecisionError", "UncontrollableError"]


class UncontrollableError(ValueError):
    """The modal data do not define a controllable model (2.1).

    Raised for repeated or non-positive frequencies, zero or non-finite couplings, or
    mismatched lengths. ``modes`` lists the offending mode numbers (1-based).
    """

    def __init__(self, message: str, modes: tuple[int, ...] = ()) -> None:
        super().__init__(message)
        self.modes = tuple(modes)


class PrecisionError(ArithmeticError):
    """A requested accuracy could not be reached.

    The message says what was reached and what to change (fewer modes, a longer maneuver,
    a looser tolerance). ``reached`` is the best verified relative error, ``requested`` the
    tolerance that was asked for.
    """

    def __init__(self, message: str, reached: float | None = None, requested: float | None = None):
        super().__init__(message)
        self.reached = reached
        self.requested = requested
