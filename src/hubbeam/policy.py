"""One precision vocabulary for every computation that can run in more than float64.

:func:`hubbeam.steer`, :func:`hubbeam.minimum_energy` and :func:`hubbeam.brunovsky` all
take ``precision=`` with the same meaning (docs/theory.md section 6 says why float64 is
not always enough):

``"auto"`` (default)
    float64 where the result can be verified to the requested accuracy, more bits where
    not, raised automatically (:func:`bit_schedule`) until the check passes or
    :data:`MAX_BITS` is reached; then an error says why and what to change.
``"float64"``
    float64 only; an accuracy that float64 cannot reach is an error, never a silent answer.
``"exact"``
    the most exact route the computation has: exact rationals (python-flint ``fmpq``) for
    the Brunovsky form; for a steering plan or a Gramian solve, whose entries are
    transcendental, ball arithmetic with the bits raised until the verified error meets
    the tolerance (float64 is skipped).
an ``int`` (53 .. 2**20)
    that many bits of ball arithmetic (python-flint ``arb``), once.

Results report the precision they used with :attr:`Precision.label`: ``"float64"``,
``"exact"`` or ``"arbNNN"``; a label is accepted back as input (``"arb256"`` is 256 bits),
so a recorded plan can be re-made the same way. The older spellings ``"multiprecision"``
and ``"arb"`` still work as ``"exact"``, with a ``DeprecationWarning``.
"""

from __future__ import annotations

import numbers
import warnings
from dataclasses import dataclass

__all__ = ["MAX_BITS", "MIN_BITS", "Precision", "bit_schedule", "parse_precision"]

#: Highest working precision [bits] any ``"auto"`` or ``"exact"`` route tries.
MAX_BITS = 16384
#: Least number of bits accepted as ``precision`` (float64's own mantissa).
MIN_BITS = 53
_MAX_REQUEST = 1 << 20
_DEPRECATED = {"multiprecision": "exact", "arb": "exact"}
_MODES = ("auto", "float64", "exact", "bits")


@dataclass(frozen=True)
class Precision:
    """A parsed ``precision=`` argument.

    Attributes
    ----------
    mode : {"auto", "float64", "exact", "bits"}
        The route asked for.
    bits : int or None
        The number of bits for ``mode == "bits"``, in ``[MIN_BITS, 2**20]``; ``None``
        otherwise.

    Raises
    ------
    ValueError
        At construction, for a ``mode`` or ``bits`` outside this vocabulary.
    """

    mode: str
    bits: int | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.mode, str) and self.mode in _MODES):
            raise ValueError(
                f"Precision mode must be one of {', '.join(map(repr, _MODES))}, got {self.mode!r}"
            )
        if self.mode != "bits":
            if self.bits is not None:
                raise ValueError(
                    f"Precision bits must be None for mode {self.mode!r}, got {self.bits!r}"
                )
            return
        if isinstance(self.bits, bool) or not isinstance(self.bits, numbers.Integral):
            raise ValueError(
                f"Precision bits must be an integer for mode 'bits', got {self.bits!r}"
            )
        if not MIN_BITS <= self.bits <= _MAX_REQUEST:
            raise ValueError(f"Precision bits must lie in [{MIN_BITS}, 2**20], got {self.bits!r}")
        object.__setattr__(self, "bits", int(self.bits))

    @property
    def label(self) -> str:
        """``"auto"``, ``"float64"``, ``"exact"`` or ``"arbNNN"``."""
        return f"arb{self.bits}" if self.mode == "bits" else self.mode

    @property
    def allows_float64(self) -> bool:
        """Whether float64 may be tried (``"auto"`` and ``"float64"``)."""
        return self.mode in ("auto", "float64")


def parse_precision(value: object, name: str = "precision") -> Precision:
    """Parse a ``precision=`` argument of the shared vocabulary (module docstring).

    Raises
    ------
    ValueError
        For anything else, naming ``name`` and the accepted values.
    """
    if isinstance(value, Precision):
        return value
    if isinstance(value, str):
        key = value.strip().lower()
        if key in _DEPRECATED:
            warnings.warn(
                f"{name}={value!r} is deprecated; use {_DEPRECATED[key]!r}",
                DeprecationWarning,
                stacklevel=3,
            )
            key = _DEPRECATED[key]
        if key in ("auto", "float64", "exact"):
            return Precision(key)
        if key.startswith("arb") and key[3:].isdigit():
            return _bits(int(key[3:]), name)
    elif isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return _bits(int(value), name)
    raise ValueError(
        f"{name} must be 'auto', 'float64', 'exact' or a number of bits (an int, or 'arbNNN'), "
        f"got {value!r}"
    )


def _bits(bits: int, name: str) -> Precision:
    if not MIN_BITS <= bits <= _MAX_REQUEST:
        raise ValueError(f"{name} in bits must lie in [{MIN_BITS}, 2**20], got {bits}")
    return Precision("bits", bits)


def bit_schedule(start: int, maximum: int = MAX_BITS) -> list[int]:
    """The working precisions an automatic route tries: ``start`` doubled up to ``maximum``.

    ``start`` is rounded up to a multiple of 64 (python-flint works in limbs). Always at
    least one entry, so a ``start`` above ``maximum`` still gets one attempt.
    """
    b = max(64 * -(-int(start) // 64), 64)
    out = [b]
    while 2 * out[-1] <= maximum:
        out.append(2 * out[-1])
    return out
