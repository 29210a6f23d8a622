"""Arithmetic backends for the flat-output operators: float64 and multiprecision balls.

Both backends represent polynomials in scaled time ``tau = (t - t0)/T`` on ``[0, 1]`` and
offer the same handful of operations, so the operator algebra in :mod:`hubbeam.flat` is
written once:

- :class:`Float64Backend`: Bernstein coefficients in numpy arrays (real or complex). The
  degree is kept fixed (derivatives are elevated back), nothing is ever expanded in
  monomials, and de Casteljau-stable positive combinations are used throughout.
- :class:`ArbBackend`: python-flint ``arb_poly``/``acb_poly`` in the monomial basis at a
  chosen number of bits. Ball arithmetic carries a rigorous error bound through every
  operation; :meth:`ArbBackend.chebyshev` refuses (raises :class:`InsufficientPrecision`)
  when the bound is too wide to give float64-accurate values, so a result is never
  silently wrong.

Each backend converts its polynomials into Chebyshev coefficients on ``[-1, 1]`` in
float64, which is what the fast evaluator of a plan uses.
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import lru_cache
from math import comb

import numpy as np

from . import bernstein as bz

__all__ = ["ArbBackend", "Float64Backend", "InsufficientPrecision", "make_backend"]


class InsufficientPrecision(ArithmeticError):
    """Raised inside a backend when its working precision cannot deliver a result."""


class Float64Backend:
    """float64 Bernstein arithmetic (fast; accurate for moderate numbers of modes)."""

    name = "float64"
    bits = 53

    def __init__(self, degree: int) -> None:
        self.degree = degree  # every polynomial is kept at this degree

    # scalars -------------------------------------------------------------------------
    def real(self, x: float) -> float:
        """A real scalar of this backend (a Python float)."""
        return float(x)

    def imag_unit(self) -> complex:
        """The imaginary unit of this backend."""
        return 1j

    def to_float(self, x) -> complex:
        """A backend scalar as a Python complex."""
        return complex(x)

    # polynomials ---------------------------------------------------------------------
    def fit(self, c: np.ndarray) -> np.ndarray:
        """Elevate ``c`` to the backend degree."""
        c = np.asarray(c)
        while c.shape[-1] - 1 < self.degree:
            c = bz.elevate(c)
        if c.shape[-1] - 1 != self.degree:
            raise ValueError("polynomial degree exceeds the backend degree")
        return c

    def transition(self, m: int) -> np.ndarray:
        """The minimal rest-to-rest transition of degree ``2m - 1``: ``I_tau(m, m)``."""
        return np.concatenate([np.zeros(m), np.ones(m)])

    def bernstein(self, points: np.ndarray) -> np.ndarray:
        """The polynomial with these (float64, exact) Bernstein coefficients."""
        return np.asarray(points, dtype=float)

    def hermite(self, d0: np.ndarray, d1: np.ndarray, n: int) -> np.ndarray:
        """Degree-``n`` polynomial with ``tau``-derivatives ``d0`` at 0 and ``d1`` at 1."""
        return self.fit(bz.from_endpoint_derivatives(np.asarray(d0), np.asarray(d1), n))

    def complex_poly(self, p: np.ndarray) -> np.ndarray:
        """The polynomial ``p`` with complex coefficients."""
        return np.asarray(p, dtype=complex)

    def deriv(self, p: np.ndarray) -> np.ndarray:
        """``dp/dtau``, kept at the backend degree."""
        return bz.derivative_same_degree(p)

    def mul_linear(self, p: np.ndarray, r0, r1) -> np.ndarray:
        """``p (r0 + r1 tau)``, elevated to the backend degree."""
        return self.fit(bz.multiply_linear(p, r0, r1))

    def chebyshev(self, polys: list) -> np.ndarray:
        """Chebyshev coefficients on ``[-1, 1]``, shape ``(degree + 1, len(polys))``."""
        if not polys:
            return np.zeros((self.degree + 1, 0))
        c = np.stack([self.fit(p) for p in polys], axis=-1)
        mat = bz.chebyshev_matrix(self.degree)
        if np.iscomplexobj(c):  # two real products: numpy has no fast real @ complex
            return mat @ np.ascontiguousarray(c.real) + 1j * (mat @ np.ascontiguousarray(c.imag))
        return mat @ c

    def values(self, p: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``p(tau)`` (de Casteljau) at an array of ``tau`` in ``[0, 1]``."""
        return bz.evaluate(p, tau)


class ArbBackend:
    """Multiprecision ball arithmetic (python-flint) in the monomial basis of ``tau``."""

    name = "arb"

    def __init__(self, bits: int, degree: int) -> None:
        import flint

        self.flint = flint
        self.bits = int(bits)
        self.degree = degree
        self.name = f"arb{self.bits}"

    def __enter__(self) -> ArbBackend:
        self._saved = self.flint.ctx.prec
        self.flint.ctx.prec = self.bits
        return self

    def __exit__(self, *exc) -> None:
        self.flint.ctx.prec = self._saved

    # scalars -------------------------------------------------------------------------
    def real(self, x: float):
        """A real scalar of this backend: the float ``x`` as an exact ``arb``."""
        return self.flint.arb(float(x))

    def imag_unit(self):
        """The imaginary unit as an ``acb``."""
        return self.flint.acb(0, 1)

    def exact(self, q: Fraction):
        """The rational ``q`` as an ``arb`` ball at the working precision."""
        return self.flint.arb(self.flint.fmpq(q.numerator, q.denominator))

    # polynomials ---------------------------------------------------------------------
    def transition(self, m: int):
        """``I_tau(m, m)``: the normalized integral of ``tau^(m-1) (1-tau)^(m-1)``, exactly."""
        f = self.flint
        base = f.fmpq_poly([0, 1]) * f.fmpq_poly([1, -1])
        integ = (base ** (m - 1)).integral()
        integ = integ / integ(1)
        return f.arb_poly([f.arb(c) for c in integ.coeffs()])

    def bernstein(self, points: np.ndarray):
        """The polynomial with these float64 Bernstein coefficients, converted exactly.

        ``a_m = C(n, m) Delta^m c_0`` (forward differences) in exact integer arithmetic.
        """
        f = self.flint
        pts = np.asarray(points, dtype=float)
        n = pts.size - 1
        fr = [Fraction(float(x)) for x in pts]
        den = max(q.denominator for q in fr)
        ints = [q.numerator * (den // q.denominator) for q in fr]
        coeffs = []
        for mm in range(n + 1):
            coeffs.append(f.fmpq(comb(n, mm) * ints[0], den))
            ints = [ints[k + 1] - ints[k] for k in range(len(ints) - 1)]
        return f.arb_poly([f.arb(c) for c in coeffs])

    def hermite(self, d0, d1, n: int):
        """Degree-``n`` polynomial with ``tau``-derivatives ``d0`` at 0 and ``d1`` at 1.

        Bernstein control points by the exact endpoint formulas, then monomial coefficients
        ``a_m = C(n, m) sum_{k<=m} (-1)^(m-k) C(m, k) c_k``; the ball arithmetic accounts for
        the growth of these coefficients.
        """
        f = self.flint
        m = len(d0)
        if len(d1) != m or 2 * m > n + 1:
            raise ValueError("need the same number m of derivatives at both ends, 2 m <= n + 1")
        c = [f.arb(0)] * (n + 1)
        for k in range(m):
            s0 = f.arb(0)
            s1 = f.arb(0)
            for i in range(k + 1):
                w = f.fmpq(comb(k, i)) / f.fmpq(_falling(n, i))
                s0 += f.arb(w) * d0[i]
                s1 += f.arb(w) * d1[i] * (-1) ** i
            c[k] = s0
            c[n - k] = s1
        for g in range(m, n - m + 1):  # free points, linear between the two ends
            lam = f.arb(f.fmpq(g - (m - 1), n - 2 * m + 2))
            c[g] = (1 - lam) * c[m - 1] + lam * c[n - m + 1]
        coeffs = []
        for mm in range(n + 1):
            acc = f.arb(0)
            for k in range(mm + 1):
                acc += c[k] * ((-1) ** (mm - k) * comb(mm, k))
            coeffs.append(acc * comb(n, mm))
        return f.arb_poly(coeffs)

    def complex_poly(self, p):
        """The polynomial ``p`` as an ``acb_poly``."""
        return self.flint.acb_poly(p)

    def to_float(self, x) -> complex:
        """The midpoint of a backend scalar as a Python complex."""
        return complex(_mid(self.flint.acb(x)))

    def deriv(self, p):
        """``dp/dtau``."""
        return p.derivative()

    def mul_linear(self, p, r0, r1):
        """``p (r0 + r1 tau)`` (complex if either factor is)."""
        f = self.flint
        if isinstance(r0, f.acb) or isinstance(r1, f.acb) or isinstance(p, f.acb_poly):
            return f.acb_poly(p) * f.acb_poly([r0, r1])
        return p * f.arb_poly([r0, r1])

    def fit(self, p):
        """``p`` itself: the monomial representation needs no degree elevation."""
        return p

    def _nodes(self, m: int):
        f = self.flint
        pi = f.arb.pi()
        return [(1 + (pi * f.arb(f.fmpq(2 * k + 1, 2 * m))).cos()) / 2 for k in range(m)]

    def chebyshev(self, polys: list) -> np.ndarray:
        """Chebyshev coefficients, shape ``(degree + 1, len(polys))``, in float64.

        Vectorized and exact up to the balls' own radii: the midpoints of the monomial
        coefficients are scaled to integers (rounding below ``2^-(bits + 64)`` of the
        largest, which is added to the radius), multiplied at once by the integer matrix of
        ``((1 + x)/2)^k`` in the Chebyshev basis (:func:`_monomial_to_chebyshev`, exact
        ``fmpz_mat`` arithmetic), and each exact result is rounded once to float64. The
        values on ``[0, 1]`` are then uncertain by at most ``sum_k rad(a_k)`` (the balls)
        plus that rounding.

        Raises
        ------
        InsufficientPrecision
            If that uncertainty exceeds about 1e-17 relative to the polynomial's size.
        """
        m = self.degree + 1
        if not polys:
            return np.zeros((m, 0))
        columns, rads, is_complex = [], [], []
        for p in polys:
            parts = _coefficient_parts(self.flint, p, m)
            is_complex.append(len(parts) == 2)
            radius = 0.0
            for mids, rad in parts:
                columns.append(mids)
                radius += rad
            rads.append(radius)
        scaled, shifts, trunc = _common_scale(columns, self.bits + 64)
        f = self.flint
        ints = f.fmpz_mat(m, len(scaled), [c[i] for i in range(m) for c in scaled])
        exact = _monomial_to_chebyshev(m) * ints
        denominator = 2 * (m - 1)  # the matrix is 4^(m-1) times the true one
        out = np.empty((m, len(polys)), dtype=complex if any(is_complex) else float)
        col = 0
        for k in range(len(polys)):
            n_parts = 2 if is_complex[k] else 1
            vals = []
            for part in range(n_parts):
                shift = shifts[col + part] - denominator
                vals.append(
                    np.array([_scaled_float(int(exact[i, col + part]), shift) for i in range(m)])
                )
            radius = rads[k] + sum(trunc[col : col + n_parts])
            coef = vals[0] + 1j * vals[1] if n_parts == 2 else vals[0]
            scale = float(np.max(np.abs(coef)))
            if not np.isfinite(radius) or radius > 0.5e-17 * max(scale, 1e-300):
                if scale > 0 or radius > 1e-300:
                    raise InsufficientPrecision(
                        f"{self.bits} bits: polynomial values known only to "
                        f"{radius / max(scale, 1e-300):.1e} relative"
                    )
            out[:, k] = coef
            col += n_parts
        return out


def _coefficient_parts(flint, p, m: int) -> list:
    """``[(midpoints as (mantissa, exponent), radius sum)]`` of the real (and imaginary)
    monomial coefficients of ``p``, padded to ``m``."""
    coeffs = p.coeffs() if p.degree() >= 0 else []
    if len(coeffs) > m:
        raise ValueError("polynomial degree exceeds the backend degree")
    if isinstance(p, flint.acb_poly):
        split = [[c.real for c in coeffs], [c.imag for c in coeffs]]
    else:
        split = [list(coeffs)]
    out = []
    for part in split:
        mids = [c.mid().man_exp() for c in part] + [(0, 0)] * (m - len(part))
        rad = math.fsum(float(c.rad()) for c in part)
        out.append((mids, rad * (1.0 + 1e-12)))  # float() of a radius may round down
    return out


def _common_scale(columns: list, bits: int):
    """Integer mantissas ``A_k`` with ``a_k ~ A_k 2^E`` per column, ``E`` chosen so that the
    largest keeps ``bits`` bits; also ``E`` and the rounding bound ``m 2^E`` per column."""
    ints, shifts, trunc = [], [], []
    for mids in columns:
        top = max((int(e) + int(man).bit_length() for man, e in mids if man), default=None)
        if top is None:
            ints.append([0] * len(mids))
            shifts.append(0)
            trunc.append(0.0)
            continue
        e0 = top - bits
        col = []
        inexact = False
        for man, e in mids:
            man, e = int(man), int(e)
            if e >= e0:
                col.append(man << (e - e0))
            else:
                q, r = divmod(man, 1 << (e0 - e))  # floor; error below 2^e0
                col.append(q)
                inexact = inexact or r != 0
        ints.append(col)
        shifts.append(e0)
        trunc.append(math.ldexp(len(mids), e0) if inexact else 0.0)
    return ints, shifts, trunc


def _scaled_float(n: int, shift: int) -> float:
    """``n 2^shift`` rounded once to float64 (an error beyond its range)."""
    try:
        if shift >= 0:
            return float(n << shift)
        return n / (1 << -shift)  # Python's int division rounds correctly
    except OverflowError:
        raise InsufficientPrecision("a Chebyshev coefficient exceeds float64") from None


@lru_cache(maxsize=8)
def _monomial_to_chebyshev(m: int):
    """``4^(m-1)`` times the matrix whose column ``k`` holds the Chebyshev coefficients of
    ``tau^k = ((1 + x)/2)^k``, as an exact ``fmpz_mat`` (``x = 2 tau - 1``).

    With ``N_k = 4^k [tau^k]``: ``N_k[j] = 2 N_{k-1}[j] + N_{k-1}[j+1] + N_{k-1}[j-1]``,
    the last term doubled for ``j = 1`` and absent for ``j = 0`` (``x T_0 = T_1``,
    ``x T_i = (T_{i+1} + T_{i-1})/2``).
    """
    import flint

    cols = []
    c = [1] + [0] * (m - 1)
    for k in range(m):
        if k:
            new = [0] * m
            for j in range(min(k, m - 1) + 1):
                v = 2 * c[j] + (c[j + 1] if j + 1 < m else 0)
                if j == 1:
                    v += 2 * c[0]
                elif j >= 2:
                    v += c[j - 1]
                new[j] = v
            c = new
        cols.append([x << (2 * (m - 1 - k)) for x in c])
    return flint.fmpz_mat(m, m, [cols[k][j] for j in range(m) for k in range(m)])


def _falling(n: int, i: int) -> int:
    out = 1
    for r in range(i):
        out *= n - r
    return out


def _mid(v) -> complex:
    import flint

    if isinstance(v, flint.acb):
        return complex(float(v.real.mid()), float(v.imag.mid()))
    return float(v.mid())


def _rad(v) -> float:
    import flint

    if isinstance(v, flint.acb):
        return float(v.real.rad()) + float(v.imag.rad())
    return float(v.rad())


def make_backend(precision: object, degree: int):
    """A backend for ``precision``: ``"float64"`` or a number of bits for arb."""
    if precision == "float64":
        return Float64Backend(degree)
    return ArbBackend(int(precision), degree)
