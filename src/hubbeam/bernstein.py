"""Bernstein polynomials on ``[0, 1]``: pure functions on coefficient arrays, and a small class.

A degree-``n`` polynomial is ``p(tau) = sum_k c_k C(n, k) tau^k (1 - tau)^(n - k)``. The
functions here keep the degree fixed where that is convenient (a derivative is elevated
back to degree ``n``), act on the last axis of real or complex arrays, and never form
monomial coefficients, which is what makes high degrees usable in float64.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import _validate as val

__all__ = [
    "Bernstein",
    "basis_matrix",
    "chebyshev_matrix",
    "derivative",
    "derivative_same_degree",
    "elevate",
    "evaluate",
    "from_endpoint_derivatives",
    "multiply_linear",
]


def gammaln(x: object) -> np.ndarray:
    """``log Gamma(x)``; scipy.special is imported on first use (keeps the import light)."""
    from scipy.special import gammaln as _gammaln

    return _gammaln(x)


def elevate(c: np.ndarray) -> np.ndarray:
    """Raise the degree by one without changing the polynomial (last axis)."""
    c = np.asarray(c)
    n = c.shape[-1] - 1
    k = np.arange(1, n + 1) / (n + 1)
    out = np.empty((*c.shape[:-1], n + 2), dtype=np.result_type(c, float))
    out[..., 0] = c[..., 0]
    out[..., -1] = c[..., -1]
    out[..., 1:-1] = k * c[..., :-1] + (1.0 - k) * c[..., 1:]
    return out


def derivative(c: np.ndarray) -> np.ndarray:
    """Coefficients of ``dp/dtau``, of degree ``n - 1``."""
    c = np.asarray(c)
    n = c.shape[-1] - 1
    if n == 0:
        return np.zeros_like(c)
    return n * np.diff(c, axis=-1)


def derivative_same_degree(c: np.ndarray) -> np.ndarray:
    """``dp/dtau`` elevated back to the degree of ``c``."""
    c = np.asarray(c)
    if c.shape[-1] == 1:
        return np.zeros_like(c)
    return elevate(derivative(c))


def multiply_linear(c: np.ndarray, r0: complex, r1: complex) -> np.ndarray:
    """Coefficients (degree ``n + 1``) of ``p(tau) * (r0 + r1 tau)``."""
    c = np.asarray(c)
    n = c.shape[-1] - 1
    a, b = r0, r0 + r1  # the linear factor's Bernstein coefficients
    k = np.arange(n + 2)
    out = np.zeros((*c.shape[:-1], n + 2), dtype=np.result_type(c, a, b))
    out[..., : n + 1] += (n + 1 - k[: n + 1]) * c * a
    out[..., 1:] += k[1:] * c * b
    return out / (n + 1)


@lru_cache(maxsize=64)
def _log_binomials(n: int) -> np.ndarray:
    k = np.arange(n + 1)
    return gammaln(n + 1.0) - gammaln(k + 1.0) - gammaln(n - k + 1.0)


def basis_matrix(n: int, tau: np.ndarray) -> np.ndarray:
    """``B[i, k] = C(n, k) tau_i^k (1 - tau_i)^(n - k)`` for ``tau`` in ``[0, 1]``.

    Evaluated through logarithms so that no power under- or overflows; every entry is a
    probability of the binomial distribution, accurate to a few ulps.
    """
    tau = np.clip(np.asarray(tau, dtype=float).ravel(), 0.0, 1.0)
    k = np.arange(n + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        logb = _log_binomials(n) + k * np.log(tau)[:, None] + (n - k) * np.log1p(-tau)[:, None]
    out = np.exp(logb)
    out[tau == 0.0] = (k == 0).astype(float)
    out[tau == 1.0] = (k == n).astype(float)
    return out


def evaluate(c: np.ndarray, tau: object) -> np.ndarray:
    """Value of the Bernstein polynomial ``c`` (last axis) at ``tau``.

    A positive combination of the coefficients, so the rounding error is at most a few ulps
    of ``sum_k |c_k| B_k(tau)``.
    """
    c = np.asarray(c)
    t = np.asarray(tau, dtype=float)
    vals = basis_matrix(c.shape[-1] - 1, t) @ np.moveaxis(c, -1, 0).reshape(c.shape[-1], -1)
    return np.moveaxis(vals.reshape((t.size, *c.shape[:-1])), 0, -1).reshape(
        c.shape[:-1] + t.shape
    )


def chebyshev_nodes(m: int) -> np.ndarray:
    """The ``m`` Chebyshev points of the first kind on ``[-1, 1]``, in decreasing order."""
    return np.cos(np.pi * (np.arange(m) + 0.5) / m)


@lru_cache(maxsize=64)
def chebyshev_matrix(n: int) -> np.ndarray:
    """Matrix mapping Bernstein coefficients on ``[0, 1]`` to Chebyshev ones on ``[-1, 1]``.

    Obtained by sampling the basis at ``n + 1`` Chebyshev points and a discrete cosine
    transform; each basis polynomial is bounded by 1, so the map is well conditioned.
    """
    from scipy.fft import dct

    x = chebyshev_nodes(n + 1)
    vals = basis_matrix(n, 0.5 * (x + 1.0))  # (n + 1 nodes, n + 1 basis functions)
    coef = dct(vals, type=2, axis=0) / (n + 1)
    coef[0] *= 0.5
    coef.setflags(write=False)
    return coef


def values_to_chebyshev(values: np.ndarray) -> np.ndarray:
    """Chebyshev coefficients (first axis) from values at :func:`chebyshev_nodes`."""
    from scipy.fft import dct

    m = values.shape[0]
    coef = dct(values, type=2, axis=0) / m
    coef[0] *= 0.5
    return coef


def from_endpoint_derivatives(d0: np.ndarray, d1: np.ndarray, n: int) -> np.ndarray:
    """Coefficients of the degree-``n`` polynomial with given derivatives at 0 and 1.

    Parameters
    ----------
    d0, d1 : ndarray
        ``p^(i)(0)`` and ``p^(i)(1)`` for ``i = 0..m-1`` (derivatives in ``tau``), with
        ``2 m <= n + 1``.
    n : int
        Degree.

    Notes
    -----
    Exact endpoint formulas, no linear solve:
    ``c_k = sum_{i<=k} C(k, i) (n-i)!/n! p^(i)(0)`` and
    ``c_{n-k} = sum_{i<=k} C(k, i) (-1)^i (n-i)!/n! p^(i)(1)``. Coefficients not fixed by the
    data (when ``2 m < n + 1``) are interpolated linearly between the two ends.
    """
    d0 = np.asarray(d0)
    d1 = np.asarray(d1)
    m = d0.shape[0]
    if d1.shape[0] != m or 2 * m > n + 1:
        raise ValueError("need the same number m of derivatives at both ends, 2 m <= n + 1")
    i = np.arange(m)
    # w[k, i] = C(k, i) (n - i)! / n!  for i <= k
    k = i[:, None]
    with np.errstate(invalid="ignore"):
        logw = (
            gammaln(k + 1.0)
            - gammaln(i + 1.0)
            - gammaln(np.maximum(k - i, 0) + 1.0)
            + gammaln(n - i + 1.0)
            - gammaln(n + 1.0)
        )
    w = np.where(i <= k, np.exp(logw), 0.0)
    sign = (-1.0) ** i
    dtype = np.result_type(d0, d1, float)
    c = np.zeros(n + 1, dtype=dtype)
    c[:m] = w @ d0
    c[n - m + 1 :][::-1] = w @ (sign * d1)
    if 2 * m < n + 1:
        gap = np.arange(m, n - m + 1)
        lam = (gap - (m - 1)) / (n - 2 * m + 2)
        c[gap] = (1 - lam) * c[m - 1] + lam * c[n - m + 1]
    return c


@dataclass(frozen=True)
class Bernstein:
    """A polynomial in the Bernstein basis on an interval ``[t0, t1]``.

    Like :class:`numpy.polynomial.Chebyshev`: ``coef`` and a ``domain``; calling it
    evaluates, :meth:`deriv` differentiates (in ``t``, not in scaled time).

    Parameters
    ----------
    coef : array_like
        Finite real coefficients, at least one, along the last axis (leading axes batch
        several polynomials). Complex, boolean and string entries are refused.
    domain : (float, float)
        The interval ``(t0, t1)``, finite with ``t0 < t1``. Default ``(0, 1)``.

    Raises
    ------
    ValueError
        For coefficients or a domain outside these rules (the message names which).
    """

    coef: np.ndarray
    domain: tuple[float, float] = (0.0, 1.0)

    def __post_init__(self) -> None:
        c = val.real_array("coef", self.coef)
        if c.ndim == 0 or c.shape[-1] == 0:
            raise ValueError(f"coef must hold at least one coefficient, got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError("coef must be finite")
        t0, t1 = (float(x) for x in val.finite_vector("domain", self.domain, 2))
        if not t1 > t0:
            raise ValueError(f"domain must have t0 < t1, got {self.domain!r}")
        if not (np.isfinite(t1 - t0) and np.isfinite(1.0 / (t1 - t0))):
            raise ValueError(f"domain width t1 - t0 is not representable, got {self.domain!r}")
        object.__setattr__(self, "coef", c)
        object.__setattr__(self, "domain", (t0, t1))

    @property
    def degree(self) -> int:
        """Polynomial degree (the number of coefficients minus one)."""
        return int(np.asarray(self.coef).shape[-1]) - 1

    def __call__(self, t: object) -> np.ndarray:
        t0, t1 = self.domain
        return evaluate(self.coef, (np.asarray(t, dtype=float) - t0) / (t1 - t0))

    def deriv(self, m: int = 1) -> Bernstein:
        """The ``m``-th derivative with respect to ``t``."""
        c = np.asarray(self.coef)
        scale = 1.0 / (self.domain[1] - self.domain[0])
        for _ in range(m):
            c = derivative(c) * scale
        return Bernstein(c, self.domain)
