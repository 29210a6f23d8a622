"""Argument checks shared by the public functions: clear errors that name the parameter."""

from __future__ import annotations

import math
import numbers
import os
from pathlib import Path

import numpy as np

#: Largest number of modes any function accepts. Far beyond what any physical beam model
#: needs; it exists so that a typo (1e9 modes) fails at once instead of exhausting memory.
MAX_MODES = 100_000


def positive_float(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` unless it is finite and > 0."""
    x = real_float(name, value)
    if not x > 0.0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    return x


def nonnegative_float(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` unless it is finite and >= 0."""
    x = real_float(name, value)
    if x < 0.0:
        raise ValueError(f"{name} must be non-negative, got {value!r}")
    return x


def real_float(name: str, value: object) -> float:
    """Return ``value`` as a finite float, or raise ``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        x = float(value)
    except OverflowError:
        raise ValueError(f"{name} is beyond float64's range, got {str(value)[:20]}...") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return x


def count(name: str, value: object, *, minimum: int = 1, maximum: int = MAX_MODES) -> int:
    """Return ``value`` as an int in ``[minimum, maximum]`` or raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    n = int(value)
    if n < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {n}")
    if n > maximum:
        raise ValueError(f"{name} must be <= {maximum}, got {n}")
    return n


def finite_vector(name: str, value: object, length: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite 1-D float64 array, optionally of a given length."""
    arr = real_array(name, value)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if length is not None and arr.shape[0] != length:
        raise ValueError(f"{name} must have length {length}, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr)).tolist()
        raise ValueError(f"{name} has non-finite entries at positions {bad}")
    return arr


def finite_times(name: str, value: object) -> np.ndarray:
    """Return ``value`` as a finite float64 array of any shape (times or positions)."""
    arr = real_array(name, value)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def real_array(name: str, value: object) -> np.ndarray:
    """Return ``value`` as a float64 array, refusing anything that is not real numbers.

    Complex numbers (even with a zero imaginary part), booleans, strings, bytes and
    arbitrary objects are refused with a ``ValueError`` naming ``name``, instead of
    numpy's silent casts (a complex state would lose its imaginary part with a mere
    warning; ``True`` would become 1.0; ``"1"`` would parse). Integers and floats of any
    width are accepted; so are objects that are ``numbers.Real`` (``Fraction``, mpmath's
    ``mpf``), converted to the nearest float64.
    """
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be real numbers, got a string")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of real numbers: {exc}") from None
    kind = raw.dtype.kind
    if kind in "iuf" and isinstance(value, (list, tuple)) and _holds_bool(value):
        raise ValueError(f"{name} must be real numbers, got booleans")
    if kind == "c":
        raise ValueError(f"{name} must be real numbers, got complex values")
    if kind == "b":
        raise ValueError(f"{name} must be real numbers, got booleans")
    if kind in "USVMm":
        raise ValueError(f"{name} must be real numbers, got {raw.dtype} entries")
    if kind == "O":
        for item in raw.ravel():
            if isinstance(item, bool) or not isinstance(item, numbers.Real):
                raise ValueError(
                    f"{name} must be real numbers, got an entry of type {type(item).__name__}"
                )
    try:
        return np.asarray(raw, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{name} must be an array of real numbers: {exc}") from None


def _holds_bool(value: list | tuple) -> bool:
    """Whether a (nested) list holds a ``bool``, which numpy would silently make 0.0 or 1.0."""
    pending: list[object] = [value]
    while pending:
        item = pending.pop()
        if isinstance(item, (bool, np.bool_)):
            return True
        if isinstance(item, (list, tuple)):
            pending.extend(item)
    return False


#: Least phase ``(t1 - t0) min(omega)`` [rad] of any plan: below it the control is beyond
#: any representable size (it grows like its inverse to the power 2N + 2).
MIN_PHASE = 1e-6


def plan_duration(omega: np.ndarray, t0: float, t1: float, name: str = "t1 - t0") -> float:
    """``t1 - t0``, refused (``ValueError`` naming it) when no plan over it can be formed.

    ``t1 > t0`` is required, the difference must be resolvable in float64, and the slowest
    mode must turn by at least :data:`MIN_PHASE` radians in it.
    """
    if not t1 > t0:
        raise ValueError(f"t1 must be greater than t0, got t0={t0!r}, t1={t1!r}")
    T = t1 - t0
    if T <= 1e-12 * max(abs(t0), abs(t1)):
        raise ValueError(f"{name} is too small to be resolved in float64")
    phase = T * float(np.min(omega))
    if not phase >= MIN_PHASE:
        raise ValueError(
            f"{name} = {T:g} s is too short: the slowest mode turns by only {phase:.1e} rad "
            f"(at least {MIN_PHASE:g} is needed; such a plan would need an acceleration beyond "
            "any representable value)"
        )
    return T


def data_scale(scale: float) -> None:
    """Refuse boundary data whose size float64 cannot steer accurately (``ValueError``)."""
    if not np.isfinite(scale) or scale > 1e150:
        raise ValueError("x0 and x1 are too large to be steered in float64 (|x| > 1e150)")
    if 0.0 < scale < 1e-150:
        raise ValueError(
            f"x0 and x1 are too small to be steered in float64 (|x| = {scale:.1e} < 1e-150: "
            "relative errors would be measured in subnormal numbers); rescale the data"
        )


def hub_beam(value: object, name: str = "model") -> object:
    """``value`` if it is a :class:`hubbeam.HubBeam`, else a ``TypeError`` naming ``name``:
    the one exception of every entry point for a model of the wrong type."""
    from .model import HubBeam

    if not isinstance(value, HubBeam):
        raise TypeError(f"{name} must be a hubbeam.HubBeam, got {type(value).__name__}")
    return value


def path_argument(name: str, value: object) -> Path:
    """``value`` as a Path, or a ``TypeError`` naming ``name`` (None, numbers, bytes) or a
    ``ValueError`` for an empty string."""
    if isinstance(value, bytes) or not isinstance(value, str | os.PathLike):
        raise TypeError(f"{name} must be a str or a path-like object, got {type(value).__name__}")
    if isinstance(value, str) and not value.strip():
        raise ValueError(f"{name} must name a file, got an empty string")
    return Path(value)


def flag(name: str, value: object) -> bool:
    """``value`` as a bool, or a ``TypeError`` naming ``name`` (``"yes"`` or 1 is no flag)."""
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)
