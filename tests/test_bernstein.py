"""Tests of hubbeam.bernstein against the definition of the Bernstein basis.

No expected value is produced by hubbeam. The references are

* the definition ``p(tau) = sum_k c_k C(n, k) tau^k (1 - tau)^(n - k)``, expanded into
  monomials term by term (``tau^k (1 - tau)^(n - k) = sum_j C(n - k, j) (-1)^j tau^(k + j)``)
  and evaluated or differentiated in exact rational arithmetic (:class:`fractions.Fraction`);
* ``scipy.stats.binom.pmf`` for the basis functions;
* ``numpy.polynomial.chebyshev.chebval`` for the Chebyshev conversion.
"""

from __future__ import annotations

import math
from fractions import Fraction
from math import comb, factorial

import numpy as np
import pytest
from exact_reference import bern_to_monomial as to_monomial
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binom

from hubbeam import bernstein as bz

# -- exact references --------------------------------------------------------------------------


def frac(x) -> Fraction:
    """Exact value of a float (or int) as a Fraction."""
    return Fraction(float(x)) if not isinstance(x, int | Fraction) else Fraction(x)


def poly_eval(a, t) -> Fraction:
    out = Fraction(0)
    for coef in reversed(a):
        out = out * t + coef
    return out


def poly_deriv(a, m: int = 1) -> list[Fraction]:
    for _ in range(m):
        a = [k * a[k] for k in range(1, len(a))] or [Fraction(0)]
    return a


def bern_exact(c, t) -> Fraction:
    """The definition, evaluated term by term."""
    n = len(c) - 1
    t = frac(t)
    return sum(
        (frac(ck) * comb(n, k) * t**k * (1 - t) ** (n - k) for k, ck in enumerate(c)),
        Fraction(0),
    )


RATIONAL_POINTS = [Fraction(0), Fraction(1, 7), Fraction(1, 3), Fraction(1, 2), Fraction(5, 6), 1]


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


# -- evaluation and the basis ------------------------------------------------------------------


@pytest.mark.parametrize("n", [0, 1, 2, 5, 12])
def test_evaluate_matches_definition(n):
    c = rng(n).integers(-9, 10, n + 1).astype(float)
    tau = np.array([0.0, 0.125, 0.3, 0.5, 0.77, 1.0])
    got = bz.evaluate(c, tau)
    for t, g in zip(tau, got, strict=True):
        ref = float(bern_exact(c, t))
        assert g == pytest.approx(ref, rel=1e-14, abs=1e-14 * np.abs(c).sum())


def test_evaluate_shapes_and_last_axis():
    c = rng(1).normal(size=(2, 3, 6))
    tau = np.linspace(0, 1, 12).reshape(3, 4)
    out = bz.evaluate(c, tau)
    assert out.shape == (2, 3, 3, 4)
    for i in range(2):
        for j in range(3):
            for a in range(3):
                for b in range(4):
                    ref = float(bern_exact(c[i, j], tau[a, b]))
                    assert out[i, j, a, b] == pytest.approx(ref, rel=1e-13, abs=1e-13)
    # scalar tau gives the leading shape only
    assert bz.evaluate(c, 0.4).shape == (2, 3)


def test_evaluate_complex():
    c = rng(2).normal(size=7) + 1j * rng(3).normal(size=7)
    for t in (0.0, 0.2, 0.9, 1.0):
        ref = complex(float(bern_exact(c.real, t)), float(bern_exact(c.imag, t)))
        assert complex(bz.evaluate(c, t)) == pytest.approx(ref, rel=1e-13, abs=1e-14)


@pytest.mark.parametrize("n", [0, 1, 3, 10, 50, 200, 1000])
def test_basis_matrix_is_binomial_pmf(n):
    tau = np.array([0.0, 1e-3, 0.1, 0.37, 0.5, 0.81, 0.999, 1.0])
    bm = bz.basis_matrix(n, tau)
    assert bm.shape == (tau.size, n + 1)
    k = np.arange(n + 1)
    ref = binom.pmf(k[None, :], n, tau[:, None])
    # relative accuracy where the entry is representable, absolute below
    big = ref > 1e-250
    rel = np.abs(bm[big] - ref[big]) / ref[big]
    assert rel.max() < 2e-12 * max(1.0, np.log(n + 1))
    assert np.all(np.abs(bm[~big]) < 1e-240)
    # partition of unity and nonnegativity
    assert np.all(bm >= 0.0)
    assert np.allclose(bm.sum(axis=1), 1.0, rtol=0, atol=1e-13 * max(1, np.sqrt(n)))
    # endpoints are exactly the first / last basis function
    assert np.array_equal(bm[0], (k == 0).astype(float))
    assert np.array_equal(bm[-1], (k == n).astype(float))


def test_basis_matrix_small_exact():
    n = 6
    tau = [Fraction(1, 5), Fraction(2, 3)]
    bm = bz.basis_matrix(n, np.array([float(t) for t in tau]))
    for i, t in enumerate(tau):
        t = frac(float(t))
        for k in range(n + 1):
            ref = comb(n, k) * t**k * (1 - t) ** (n - k)
            assert bm[i, k] == pytest.approx(float(ref), rel=1e-14)


def test_basis_matrix_clips_outside_unit_interval():
    bm = bz.basis_matrix(4, np.array([-0.5, 1.5]))
    assert np.array_equal(bm[0], [1, 0, 0, 0, 0])
    assert np.array_equal(bm[1], [0, 0, 0, 0, 1])


# -- elevation, derivative, product with a linear factor -----------------------------------------


@pytest.mark.parametrize("n", [0, 1, 4, 9])
def test_elevate_preserves_polynomial(n):
    c = rng(10 + n).integers(-20, 21, n + 1).astype(float)
    e = bz.elevate(c)
    assert e.shape == (n + 2,)
    a = to_monomial(c)
    ae = to_monomial(e)
    assert len(ae) == n + 2
    scale = float(sum(abs(frac(x)) for x in c)) + 1
    for m in range(n + 2):
        ref = a[m] if m <= n else Fraction(0)
        # monomial coefficients amplify rounding by up to ~2^n C(n, m)
        assert float(ae[m]) == pytest.approx(float(ref), abs=1e-13 * scale * 4**n)
    for t in RATIONAL_POINTS:
        assert float(bern_exact(e, t)) == pytest.approx(float(bern_exact(c, t)), abs=1e-14 * scale)


def test_elevate_repeatedly_and_batched():
    c = rng(4).normal(size=(3, 5))
    e = c
    for _ in range(7):
        e = bz.elevate(e)
    assert e.shape == (3, 12)
    for row in range(3):
        for t in RATIONAL_POINTS:
            assert float(bern_exact(e[row], t)) == pytest.approx(
                float(bern_exact(c[row], t)), abs=1e-14 * np.abs(c[row]).sum()
            )


@pytest.mark.parametrize("n", [1, 2, 5, 11])
def test_derivative_is_exact_for_integer_coefficients(n):
    c = rng(20 + n).integers(-30, 31, n + 1).astype(float)
    d = bz.derivative(c)
    assert d.shape == (n,)
    da = poly_deriv(to_monomial(c))
    # integer input: n * diff is exact, so the derivative polynomial is exactly right
    dref = to_monomial(d)
    assert [x for x in dref] == da + [Fraction(0)] * (len(dref) - len(da))
    # second derivative by applying twice
    if n >= 2:
        d2 = bz.derivative(d)
        for t in RATIONAL_POINTS:
            assert bern_exact(d2, t) == poly_eval(poly_deriv(to_monomial(c), 2), frac(t))


def test_derivative_constant_and_same_degree():
    assert np.array_equal(bz.derivative(np.array([3.0])), [0.0])
    assert np.array_equal(bz.derivative_same_degree(np.array([3.0])), [0.0])
    c = rng(5).normal(size=9)
    d = bz.derivative_same_degree(c)
    assert d.shape == c.shape
    da = poly_deriv(to_monomial(c))
    for t in RATIONAL_POINTS:
        assert float(bern_exact(d, t)) == pytest.approx(
            float(poly_eval(da, frac(t))), abs=1e-13 * 8 * np.abs(c).sum()
        )


def test_derivative_batched_last_axis():
    c = rng(6).normal(size=(4, 7))
    d = bz.derivative(c)
    assert d.shape == (4, 6)
    for row in range(4):
        da = poly_deriv(to_monomial(c[row]))
        for t in RATIONAL_POINTS:
            assert float(bern_exact(d[row], t)) == pytest.approx(
                float(poly_eval(da, frac(t))), abs=1e-13 * np.abs(c[row]).sum() * 6
            )


def test_derivative_against_finite_differences_mpmath():
    import mpmath

    mpmath.mp.dps = 40
    n = 15
    c = rng(7).normal(size=n + 1)
    d = bz.derivative(c)

    def p(t):
        return sum(
            mpmath.mpf(float(ck)) * mpmath.binomial(n, k) * t**k * (1 - t) ** (n - k)
            for k, ck in enumerate(c)
        )

    for t in (0.1, 0.45, 0.9):
        ref = mpmath.diff(p, mpmath.mpf(t))
        assert float(bz.evaluate(d, t)) == pytest.approx(float(ref), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("n", [0, 1, 3, 8])
def test_multiply_linear_real(n):
    c = rng(30 + n).integers(-9, 10, n + 1).astype(float)
    r0, r1 = 2.0, -3.0
    out = bz.multiply_linear(c, r0, r1)
    assert out.shape == (n + 2,)
    for t in RATIONAL_POINTS:
        t = frac(t)
        ref = bern_exact(c, t) * (frac(r0) + frac(r1) * t)
        assert float(bern_exact(out, t)) == pytest.approx(float(ref), abs=1e-13 * 16 * (n + 1))


def test_multiply_linear_complex_and_batched():
    c = rng(8).normal(size=(2, 6))
    r0, r1 = 0.5 - 1.5j, 2.0 + 0.25j
    out = bz.multiply_linear(c, r0, r1)
    assert out.shape == (2, 7)
    assert np.iscomplexobj(out)
    for row in range(2):
        for t in (0.0, 0.3, 0.6, 1.0):
            ref = float(bern_exact(c[row], t)) * (r0 + r1 * t)
            got = complex(float(bern_exact(out[row].real, t)), float(bern_exact(out[row].imag, t)))
            assert got == pytest.approx(ref, abs=1e-13 * 10)


@settings(max_examples=40, deadline=None)
@given(
    coefs=st.lists(st.integers(-50, 50), min_size=1, max_size=12),
    r0=st.integers(-5, 5),
    r1=st.integers(-5, 5),
    t=st.fractions(min_value=0, max_value=1, max_denominator=50),
)
def test_property_elevate_derivative_multiply(coefs, r0, r1, t):
    c = np.array(coefs, dtype=float)
    n = c.size - 1
    scale = float(np.abs(c).sum()) + 1.0
    tt = Fraction(float(t))  # the float the code sees
    ref = bern_exact(c, tt)
    assert abs(float(bern_exact(bz.elevate(c), tt) - ref)) <= 1e-13 * scale
    prod = bz.multiply_linear(c, float(r0), float(r1))
    assert abs(float(bern_exact(prod, tt) - ref * (r0 + r1 * tt))) <= 1e-13 * scale * 11
    dref = poly_eval(poly_deriv(to_monomial(c)), tt)
    assert abs(float(bern_exact(bz.derivative(c), tt) - dref)) <= 1e-12 * scale * (n + 1)
    # evaluate agrees with the definition
    assert abs(float(bz.evaluate(c, float(tt))) - float(ref)) <= 1e-13 * scale


# -- Chebyshev conversion ----------------------------------------------------------------------


@pytest.mark.parametrize("n", [0, 1, 2, 7, 20, 60])
def test_chebyshev_matrix_converts_bases(n):
    m = bz.chebyshev_matrix(n)
    assert m.shape == (n + 1, n + 1)
    c = rng(40 + n).normal(size=(n + 1, 3))
    cheb = m @ c
    tau = np.concatenate([[0.0, 1.0], rng(41).uniform(size=9)])
    for col in range(3):
        vals = np.polynomial.chebyshev.chebval(2 * tau - 1, cheb[:, col])
        if n <= 20:
            ref = np.array([float(bern_exact(c[:, col], t)) for t in tau])
        else:
            ref = binom.pmf(np.arange(n + 1)[None, :], n, tau[:, None]) @ c[:, col]
        assert np.max(np.abs(vals - ref)) < 1e-13 * np.abs(c[:, col]).sum() * max(1, n) ** 0.5


def test_chebyshev_matrix_known_small_case():
    # degree 1: B0 = (1 - tau) = (1 - x)/2, B1 = tau = (1 + x)/2 with x = 2 tau - 1
    assert np.allclose(bz.chebyshev_matrix(1), [[0.5, 0.5], [-0.5, 0.5]], atol=1e-15)
    # degree 2: B0 = (1-x)^2/4 = 3/8 - x/2 + T2/8, B1 = (1 - x^2)/2 = 1/4 - T2/4, B2 = (1+x)^2/4
    ref = np.array([[3 / 8, 1 / 4, 3 / 8], [-1 / 2, 0, 1 / 2], [1 / 8, -1 / 4, 1 / 8]])
    assert np.allclose(bz.chebyshev_matrix(2), ref, atol=1e-15)


def test_values_to_chebyshev_interpolates():
    m = 9
    x = bz.chebyshev_nodes(m)
    assert np.all(np.diff(x) < 0)
    assert np.allclose(np.cos(m * np.arccos(x)), 0.0, atol=1e-13)  # roots of T_m
    coef = rng(9).normal(size=m)
    vals = np.polynomial.chebyshev.chebval(x, coef)
    assert np.allclose(bz.values_to_chebyshev(vals), coef, atol=1e-14)


# -- endpoint derivatives -----------------------------------------------------------------------


def _check_endpoint_exact(c, d0, d1, n):
    a = to_monomial(c)
    assert len(c) == n + 1
    for i in range(len(d0)):
        di = poly_deriv(a, i)
        got0 = poly_eval(di, Fraction(0))
        got1 = poly_eval(di, Fraction(1))
        yield i, got0, frac(d0[i]), got1, frac(d1[i])


@pytest.mark.parametrize(("m", "n"), [(1, 1), (1, 4), (2, 3), (3, 5), (3, 9), (5, 13), (10, 19)])
def test_from_endpoint_derivatives_exact_small(m, n):
    r = rng(50 + 7 * m + n)
    # integer data with the natural scaling of a degree-n polynomial (p^(i) ~ n^i)
    d0 = np.array([float(r.integers(-5, 6) * n**i) for i in range(m)])
    d1 = np.array([float(r.integers(-5, 6) * n**i) for i in range(m)])
    c = bz.from_endpoint_derivatives(d0, d1, n)
    for i, g0, e0, g1, e1 in _check_endpoint_exact(c, d0, d1, n):
        tol = 1e-13 * (2 * n) ** i * (np.abs(c).max() + 1)
        assert abs(float(g0 - e0)) <= tol, (i, float(g0), float(e0))
        assert abs(float(g1 - e1)) <= tol, (i, float(g1), float(e1))


def test_from_endpoint_derivatives_exact_small_rational_weights():
    # with data chosen so that every control point is an exact binary fraction the
    # derivatives must come out exactly
    n = 7
    d0 = np.array([1.0, 7.0, 42.0, 210.0])  # p = (1 + tau)^7 at 0: 7!/(7-i)!
    d1 = np.array([0.0, 0.0, 0.0, 0.0])
    c = bz.from_endpoint_derivatives(d0, d1, n)
    # (1 + tau)^7 has control points 2^k, the end at 1 is a zero of order 4
    assert np.allclose(c[:4], [1, 2, 4, 8], rtol=1e-15)
    assert np.allclose(c[4:], 0.0, atol=0)


def test_from_endpoint_derivatives_fraction_n20():
    n, m = 20, 10
    r = rng(77)
    d0 = r.normal(size=m) * np.array([factorial(n) / factorial(n - i) for i in range(m)])
    d1 = r.normal(size=m) * np.array([factorial(n) / factorial(n - i) for i in range(m)])
    c = bz.from_endpoint_derivatives(d0, d1, n)
    worst = 0.0
    for i, g0, e0, g1, e1 in _check_endpoint_exact(c, d0, d1, n):
        scale = factorial(n) / factorial(n - i)
        worst = max(worst, abs(float(g0 - e0)) / scale, abs(float(g1 - e1)) / scale)
    # error relative to the natural size n!/(n-i)! of the i-th derivative
    assert worst < 1e-10


def test_from_endpoint_derivatives_fills_gap_linearly():
    n, m = 12, 3
    d0 = np.array([1.0, 2.0, -3.0])
    d1 = np.array([4.0, 1.0, 0.5])
    c = bz.from_endpoint_derivatives(d0, d1, n)
    gap = c[m - 1 : n - m + 2]
    assert np.allclose(np.diff(gap, 2), 0.0, atol=1e-14)
    # and still has the requested end values exactly in tau = 0, 1
    assert c[0] == 1.0
    assert c[-1] == 4.0


def test_from_endpoint_derivatives_complex_data():
    n, m = 9, 4
    r = rng(78)
    d0 = r.normal(size=m) + 1j * r.normal(size=m)
    d1 = r.normal(size=m) + 1j * r.normal(size=m)
    c = bz.from_endpoint_derivatives(d0, d1, n)
    assert np.iscomplexobj(c)
    for part in ("real", "imag"):
        cc = getattr(c, part)
        for i, g0, e0, g1, e1 in _check_endpoint_exact(
            cc, getattr(d0, part), getattr(d1, part), n
        ):
            tol = 1e-13 * (2 * n) ** i * 10
            assert abs(float(g0 - e0)) <= tol
            assert abs(float(g1 - e1)) <= tol


@pytest.mark.parametrize("n", [39, 101])
def test_from_endpoint_derivatives_float_large_degree(n):
    """float64, large n: the derivatives of the computed polynomial match the data to
    within the rounding of its control points (the ``i``-th endpoint derivative is
    ``n!/(n-i)!`` times an ``i``-th difference of the control points, whose rounding error
    is bounded by ``eps sum_k C(i, k) |c_k|``)."""
    m = (n + 1) // 2
    r = rng(n)
    falling = np.array([np.exp(sum(np.log(n - k) for k in range(i))) for i in range(m)])
    d0 = r.uniform(-1, 1, m) * falling
    d1 = r.uniform(-1, 1, m) * falling
    c = bz.from_endpoint_derivatives(d0, d1, n)
    assert np.all(np.isfinite(c))
    # exact derivatives at the ends of the float polynomial, from its monomial form
    a = to_monomial(c)
    worst = 0.0
    for i in range(m):
        di = poly_deriv(a, i)
        got0 = poly_eval(di, Fraction(0)) / frac(falling[i])
        got1 = poly_eval(di, Fraction(1)) / frac(falling[i])
        b0 = sum(comb(i, k) * abs(c[k]) for k in range(i + 1))
        b1 = sum(comb(i, k) * abs(c[n - k]) for k in range(i + 1))
        worst = max(
            worst,
            abs(float(got0 - frac(d0[i] / falling[i]))) / b0,
            abs(float(got1 - frac(d1[i] / falling[i]))) / b1,
        )
    # plus the weights (n-i)!/n!, which the code forms through log-gamma: relative error
    # about eps * log(n!)
    assert worst < 1e-14 + 4 * 2.2e-16 * math.lgamma(n + 1)


@pytest.mark.parametrize("n", [9, 39, 101])
def test_from_endpoint_derivatives_round_trip(n):
    """Derivatives of a known polynomial (exact, then rounded) give back its control
    points to within the forward error bound ``eps sum_i C(k, i) (n-i)!/n! |p^(i)|``."""
    m = (n + 1) // 2
    c = rng(1000 + n).uniform(-1, 1, n + 1)
    a = to_monomial(c)
    d0, d1 = [], []
    for i in range(m):
        di = poly_deriv(a, i)
        d0.append(float(poly_eval(di, Fraction(0))))
        d1.append(float(poly_eval(di, Fraction(1))))
    got = bz.from_endpoint_derivatives(np.array(d0), np.array(d1), n)
    for k in range(m):
        w = [comb(k, i) * factorial(n - i) / factorial(n) for i in range(k + 1)]
        bound0 = sum(wi * abs(d) for wi, d in zip(w, d0, strict=False)) + 1.0
        bound1 = sum(wi * abs(d) for wi, d in zip(w, d1, strict=False)) + 1.0
        tol = 1e-14 + 4 * 2.2e-16 * math.lgamma(n + 1)
        assert abs(got[k] - c[k]) <= tol * bound0 * (k + 1), k
        assert abs(got[n - k] - c[n - k]) <= tol * bound1 * (k + 1), k
    if n <= 20:  # well conditioned: the control points come back to full accuracy
        assert np.max(np.abs(got - c)) < 1e-12


def test_from_endpoint_derivatives_rejects_bad_sizes():
    with pytest.raises(ValueError):
        bz.from_endpoint_derivatives(np.zeros(3), np.zeros(2), 9)
    with pytest.raises(ValueError):
        bz.from_endpoint_derivatives(np.zeros(3), np.zeros(3), 4)  # 2m = 6 > n + 1 = 5
    bz.from_endpoint_derivatives(np.zeros(3), np.zeros(3), 5)  # 2m = n + 1 is fine


# -- the class ------------------------------------------------------------------------------------


def test_bernstein_class_call_and_domain():
    c = rng(90).normal(size=8)
    p = bz.Bernstein(c, (2.0, 5.0))
    assert p.degree == 7
    t = np.array([2.0, 2.5, 3.7, 5.0])
    vals = p(t)
    for ti, v in zip(t, vals, strict=True):
        tau = (frac(ti) - 2) / 3
        assert v == pytest.approx(float(bern_exact(c, tau)), abs=1e-13 * np.abs(c).sum())
    assert bz.Bernstein(c)(0.25) == pytest.approx(float(bern_exact(c, Fraction(1, 4))))


@pytest.mark.parametrize("m", [1, 2, 3])
def test_bernstein_class_deriv_scales_with_domain(m):
    c = rng(91).integers(-9, 10, 7).astype(float)
    t0, t1 = -1.0, 3.0
    p = bz.Bernstein(c, (t0, t1))
    dp = p.deriv(m)
    assert dp.degree == 6 - m
    assert dp.domain == (t0, t1)
    a = to_monomial(c)
    da = poly_deriv(a, m)
    for t in (-1.0, 0.0, 1.5, 3.0):
        tau = (frac(t) - frac(t0)) / (frac(t1) - frac(t0))
        ref = poly_eval(da, tau) / (frac(t1) - frac(t0)) ** m  # chain rule
        assert float(dp(t)) == pytest.approx(float(ref), rel=1e-13, abs=1e-13)


def test_bernstein_class_like_numpy_polynomial():
    # the same polynomial as a numpy Polynomial on a domain: values and derivatives agree
    c = rng(92).normal(size=6)
    t0, t1 = 0.5, 2.0
    a = np.array([float(x) for x in to_monomial(c)])
    ref = np.polynomial.Polynomial(a, domain=[t0, t1], window=[0, 1])
    p = bz.Bernstein(c, (t0, t1))
    t = np.linspace(t0, t1, 11)
    assert np.allclose(p(t), ref(t), atol=1e-12)
    assert np.allclose(p.deriv()(t), ref.deriv()(t), atol=1e-11)
    assert np.allclose(p.deriv(2)(t), ref.deriv(2)(t), atol=1e-10)


def test_elevate_integer_coefficients():
    """Elevation must not change the polynomial whatever the dtype of the input."""
    c = np.array([0, 3, 1])
    e = bz.elevate(c)
    for t in RATIONAL_POINTS:
        assert float(bern_exact(e, t)) == pytest.approx(float(bern_exact(c, t)), abs=1e-15)


@pytest.mark.parametrize(
    ("coef", "domain", "word"),
    [
        ([], (0.0, 1.0), "coef"),
        (3.0, (0.0, 1.0), "coef"),
        ([1.0, np.nan], (0.0, 1.0), "coef"),
        ([1.0, 1j], (0.0, 1.0), "coef"),
        ([True, False], (0.0, 1.0), "coef"),
        ("abc", (0.0, 1.0), "coef"),
        ([1.0, 2.0], (0.0, 0.0), "domain"),
        ([1.0, 2.0], (1.0, 0.0), "domain"),
        ([1.0, 2.0], (0.0, np.inf), "domain"),
        ([1.0, 2.0], (0.0, 1.0, 2.0), "domain"),
        ([1.0, 2.0], (0.0, 5e-324), "domain"),
    ],
)
def test_bernstein_class_refuses_bad_coef_and_domain(coef, domain, word):
    with pytest.raises(ValueError, match=word):
        bz.Bernstein(coef, domain)


def test_bernstein_class_normalizes_its_arguments():
    p = bz.Bernstein([0, 1, 2], [0, 2])
    assert p.domain == (0.0, 2.0) and p.coef.dtype == float
    assert p(1.0) == pytest.approx(1.0)
