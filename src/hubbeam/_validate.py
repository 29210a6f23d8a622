"""Argument checks shared by the public functions: clear errors that name the parameter."""

from __future__ import annotations

import math
import numbers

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
    x = float(value)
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
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of real numbers: {exc}") from None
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
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be real numbers: {exc}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr
