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

    def conversion_rounding(self, polys: list, weights=None) -> float:
        """``eps sum_k (|M| sum_i w_i |b_i|)_k``: what the rounding of :meth:`chebyshev`'s
        map ``M`` (Bernstein to Chebyshev) does to the values of ``sum_i w_i p_i``, for
        random rounding (the worst case is ``degree`` times more). It is where the float64
        plans' own error comes from: the verified error of the plans of
        benchmarks/bench_speed.py is 0.07 to 4.2 times it, carried to ``x(t1)``
        (:func:`hubbeam.steer._predicted_effect`)."""
        if not polys:
            return 0.0
        c = np.stack([self.fit(p) for p in polys], axis=-1)
        size = np.abs(c.real) + np.abs(c.imag) if np.iscomplexobj(c) else np.abs(c)
        w = np.ones(len(polys)) if weights is None else np.abs(np.asarray(weights))
        spread = np.abs(bz.chebyshev_matrix(self.degree)) @ (size @ w)
        return float(np.finfo(float).eps * np.sum(spread))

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

        A ball matrix product: the monomial coefficients (real and imaginary parts as
        columns) times the exact integer matrix of ``((1 + x)/2)^k`` in the Chebyshev basis
        (:func:`_monomial_to_chebyshev`), in ``arb_mat`` arithmetic at ``keep`` bits, so
        that each result's radius covers the balls' own radii and every rounding. The
        conversion cancels about ``1.5 m`` bits of the ``m`` monomial coefficients
        (measured 1.46-1.57 m for the plans of benchmarks/bench_speed.py), so ``keep =
        1.75 m + 96`` bits usually suffice; where they do not, the product is redone at
        ``bits + 64``. The midpoints are rounded once to float64; the values on ``[0, 1]``
        are uncertain by at most the sum of the radii.

        Raises
        ------
        InsufficientPrecision
            If that uncertainty exceeds about 1e-17 relative to the polynomial's size.
        """
        m = self.degree + 1
        if not polys:
            return np.zeros((m, 0))
        f = self.flint
        columns, is_complex = [], []
        for p in polys:
            coeffs = p.coeffs() if p.degree() >= 0 else []
            if len(coeffs) > m:
                raise ValueError("polynomial degree exceeds the backend degree")
            if isinstance(p, f.acb_poly):
                columns += [[c.real for c in coeffs], [c.imag for c in coeffs]]
                is_complex.append(True)
            else:
                columns.append(list(coeffs))
                is_complex.append(False)
        zero = f.arb(0)
        for col in columns:
            col.extend([zero] * (m - len(col)))
        keep = min(self.bits + 64, (7 * m) // 4 + 96)
        while True:
            out, failure = self._converted(columns, is_complex, m, keep)
            if failure is None:
                return out
            if keep >= self.bits + 64:
                raise InsufficientPrecision(
                    f"{self.bits} bits: polynomial values known only to {failure:.1e} relative"
                )
            keep = self.bits + 64

    def _converted(self, columns: list, is_complex: list, m: int, keep: int):
        """``(coefficients, None)``, or ``(None, relative uncertainty)`` when some
        polynomial is not known to about 1e-17 at ``keep`` bits."""
        f = self.flint
        saved = f.ctx.prec
        f.ctx.prec = keep
        try:
            x = f.arb_mat(m, len(columns), [c[i] for i in range(m) for c in columns])
            # the integer matrix is 4^(m-1) times the true one: an exact power of two
            prod = (_monomial_to_chebyshev_arb(m) * x) * f.arb(2) ** (-2 * (m - 1))
        finally:
            f.ctx.prec = saved
        entries = prod.entries()
        mids = np.array([float(e.mid()) for e in entries]).reshape(m, len(columns))
        rads = np.array([float(e.rad()) for e in entries]).reshape(m, len(columns))
        rads *= 1.0 + 1e-12  # float() of a radius may round down
        if not np.all(np.isfinite(mids)):
            raise InsufficientPrecision("a Chebyshev coefficient exceeds float64")
        out = np.empty((m, len(is_complex)), dtype=complex if any(is_complex) else float)
        col = 0
        for k, cplx in enumerate(is_complex):
            n_parts = 2 if cplx else 1
            coef = mids[:, col] + 1j * mids[:, col + 1] if cplx else mids[:, col]
            radius = float(np.sum(rads[:, col : col + n_parts]))
            scale = float(np.max(np.abs(coef)))
            if not np.isfinite(radius) or radius > 0.5e-17 * max(scale, 1e-300):
                if scale > 0 or radius > 1e-300:
                    return None, radius / max(scale, 1e-300)
            out[:, k] = coef
            col += n_parts
        return out, None


def _falling(n: int, i: int) -> int:
    out = 1
    for r in range(i):
        out *= n - r
    return out


@lru_cache(maxsize=8)
def _monomial_to_chebyshev_arb(m: int):
    """:func:`_monomial_to_chebyshev` as an ``arb_mat`` (exact: integers)."""
    import flint

    return flint.arb_mat(_monomial_to_chebyshev(m))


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
