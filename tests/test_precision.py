"""Tests of hubbeam.precision: both backends against definitions, not against each other only.

References:

* the transition ``I_tau(m, m)``: ``scipy.special.betainc`` and ``mpmath.betainc`` (regularized);
  its defining endpoint conditions (``s(0) = 0``, ``s(1) = 1``, derivatives ``1..m-1`` zero);
* Hermite data: the float64 result is expanded into monomials exactly (Fractions) and
  differentiated; the arb result is an ``arb_poly`` differentiated exactly, whose balls must
  contain the requested values;
* Chebyshev coefficients: ``numpy.polynomial.chebyshev.chebval`` at ``2 tau - 1`` against the
  polynomial evaluated independently (mpmath).
"""

from __future__ import annotations

from fractions import Fraction

import flint
import mpmath
import numpy as np
import pytest
from exact_reference import bern_to_monomial, holds
from scipy.special import betainc

from hubbeam.precision import ArbBackend, Float64Backend, InsufficientPrecision, make_backend

# -- independent helpers ----------------------------------------------------------------------


def frac(x) -> Fraction:
    return Fraction(float(x))


def poly_eval(a, t):
    out = 0 * t
    for coef in reversed(a):
        out = out * t + coef
    return out


def poly_deriv(a, m=1):
    for _ in range(m):
        a = [k * a[k] for k in range(1, len(a))] or [Fraction(0)]
    return a


def bern_mp(c, t):
    """Bernstein evaluation in mpmath (current precision)."""
    n = len(c) - 1
    t = mpmath.mpf(t)
    return mpmath.fsum(
        mpmath.mpf(float(ck)) * mpmath.binomial(n, k) * t**k * (1 - t) ** (n - k)
        for k, ck in enumerate(c)
    )


def arb_value(p, t: float) -> flint.arb:
    return p(flint.arb(t))


@pytest.fixture
def mp50():
    old = mpmath.mp.dps
    mpmath.mp.dps = 50
    yield
    mpmath.mp.dps = old


TAUS = [0.0, 0.03, 0.2, 0.5, 0.61, 0.9, 1.0]

# -- the transition ------------------------------------------------------------------------------


@pytest.mark.parametrize("m", [1, 2, 3, 6, 15, 40])
def test_float_transition_is_regularized_incomplete_beta(m, mp50):
    be = Float64Backend(2 * m - 1)
    s = be.transition(m)
    assert s.shape == (2 * m,)
    for t in TAUS:
        ref_mp = mpmath.betainc(m, m, 0, t, regularized=True)
        assert float(bern_mp(s, t)) == pytest.approx(float(ref_mp), rel=1e-30, abs=1e-30)
        assert float(be.values(s, np.array([t]))[0]) == pytest.approx(
            betainc(m, m, t), rel=1e-13, abs=1e-15
        )


@pytest.mark.parametrize("m", [1, 2, 4, 11])
def test_float_transition_endpoint_conditions(m):
    s = Float64Backend(2 * m - 1).transition(m)
    a = bern_to_monomial(s)
    assert poly_eval(a, Fraction(0)) == 0
    assert poly_eval(a, Fraction(1)) == 1
    for k in range(1, m):
        d = poly_deriv(a, k)
        assert poly_eval(d, Fraction(0)) == 0
        assert poly_eval(d, Fraction(1)) == 0
    # the m-th derivative does not vanish: the transition is minimal
    dm = poly_deriv(a, m)
    assert poly_eval(dm, Fraction(0)) != 0


@pytest.mark.parametrize("m", [1, 2, 5, 20, 60])
def test_arb_transition_is_regularized_incomplete_beta(m, mp50):
    be = ArbBackend(256, 2 * m - 1)
    with be:
        s = be.transition(m)
        assert s.degree() == 2 * m - 1
        for t in TAUS:
            v = arb_value(s, t)
            ref = mpmath.betainc(m, m, 0, t, regularized=True)
            # the ball is far tighter than float64 and holds the 50-digit reference
            assert float(v.rad()) < 1e-20
            assert abs(float(v.mid()) - float(ref)) <= 1e-16 * abs(float(ref)) + 1e-300
            mid = mpmath.mpf(v.mid().str(50, radius=False))
            rad = mpmath.mpf(v.rad().str(10, radius=False))
            assert abs(mid - ref) <= rad + mpmath.mpf(10) ** -47
            assert float(v.mid()) == pytest.approx(betainc(m, m, t), rel=1e-13, abs=1e-15)


@pytest.mark.parametrize("m", [1, 3, 8])
def test_arb_transition_endpoint_conditions(m):
    be = ArbBackend(128, 2 * m - 1)
    with be:
        s = be.transition(m)
        zero, one = flint.arb(0), flint.arb(1)
        assert s(zero).contains(0)
        assert s(one).contains(1)
        d = s
        for _ in range(1, m):
            d = d.derivative()
            assert d(zero).contains(0)
            assert d(one).contains(0)
        d = d.derivative()
        assert not d(zero).contains(0)


def test_float_and_arb_transition_agree():
    m = 9
    fb = Float64Backend(2 * m - 1)
    ab = ArbBackend(128, 2 * m - 1)
    with ab:
        sa = ab.transition(m)
        for t in TAUS:
            assert float(fb.values(fb.transition(m), np.array([t]))[0]) == pytest.approx(
                float(arb_value(sa, t).mid()), rel=1e-14, abs=1e-16
            )


# -- Hermite data ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("m", "n", "extra"), [(1, 1, 0), (2, 3, 2), (3, 7, 0), (4, 11, 3), (6, 15, 1)]
)
def test_float_hermite_reproduces_endpoint_derivatives(m, n, extra):
    r = np.random.default_rng(10 * m + n)
    d0 = r.normal(size=m) * np.array([n**i for i in range(m)])
    d1 = r.normal(size=m) * np.array([n**i for i in range(m)])
    be = Float64Backend(n + extra)
    c = be.hermite(d0, d1, n)
    assert c.shape == (n + extra + 1,)  # fitted to the backend degree
    a = bern_to_monomial(c)
    # elevation keeps the polynomial of degree n: the higher monomials vanish (to rounding)
    for k in range(n + 1, len(a)):
        assert abs(float(a[k])) < 1e-9 * (np.abs(c).max() + 1)
    for i in range(m):
        di = poly_deriv(a, i)
        scale = (2 * (n + extra)) ** i * (np.abs(c).max() + 1)
        assert abs(float(poly_eval(di, Fraction(0))) - d0[i]) <= 1e-13 * scale
        assert abs(float(poly_eval(di, Fraction(1))) - d1[i]) <= 1e-13 * scale


@pytest.mark.parametrize(("m", "n"), [(1, 1), (2, 5), (4, 7), (5, 13), (12, 23)])
def test_arb_hermite_reproduces_endpoint_derivatives_exactly(m, n):
    r = np.random.default_rng(100 + m + n)
    q0 = [Fraction(int(r.integers(-20, 21)), int(r.integers(1, 9))) for _ in range(m)]
    q1 = [Fraction(int(r.integers(-20, 21)), int(r.integers(1, 9))) for _ in range(m)]
    be = ArbBackend(256, n)
    with be:
        d0 = [be.exact(q) for q in q0]
        d1 = [be.exact(q) for q in q1]
        p = be.hermite(d0, d1, n)
        assert p.degree() <= n
        zero, one = flint.arb(0), flint.arb(1)
        d = p
        for i in range(m):
            v0, v1 = d(zero), d(one)
            assert holds(v0, q0[i]), i
            assert holds(v1, q1[i]), i
            assert float(v0.rad()) < 1e-50 and float(v1.rad()) < 1e-50
            d = d.derivative()


def test_float_and_arb_hermite_agree():
    m, n = 5, 11
    r = np.random.default_rng(5)
    d0 = r.normal(size=m)
    d1 = r.normal(size=m)
    fb = Float64Backend(n)
    c = fb.hermite(d0, d1, n)
    ab = ArbBackend(200, n)
    with ab:
        p = ab.hermite([ab.real(x) for x in d0], [ab.real(x) for x in d1], n)
        for t in np.linspace(0, 1, 7):
            assert float(fb.values(c, np.array([t]))[0]) == pytest.approx(
                float(arb_value(p, t).mid()), abs=1e-13
            )


def test_float_fit_elevates_and_refuses_higher_degree():
    be = Float64Backend(6)
    c = np.array([1.0, -2.0, 3.0])
    e = be.fit(c)
    assert e.shape == (7,)
    a = bern_to_monomial(e)
    ac = bern_to_monomial(c)
    for k in range(7):
        assert float(a[k]) == pytest.approx(float(ac[k]) if k < 3 else 0.0, abs=1e-12)
    with pytest.raises(ValueError):
        be.fit(np.zeros(8))


# -- the other operations -------------------------------------------------------------------------


def test_float_deriv_and_mul_linear():
    be = Float64Backend(8)
    c = np.random.default_rng(1).normal(size=9)
    a = bern_to_monomial(c)
    d = be.deriv(c)
    assert d.shape == (9,)
    da = poly_deriv(a)
    for t in (0.0, 0.3, 1.0):
        assert float(be.values(d, np.array([t]))[0]) == pytest.approx(
            float(poly_eval(da, frac(t))), abs=1e-12
        )
    p = be.mul_linear(c[:6], 1.5, -0.5j)
    assert p.shape == (9,)
    al = bern_to_monomial(c[:6])
    for t in (0.0, 0.4, 1.0):
        ref = float(poly_eval(al, frac(t))) * (1.5 - 0.5j * t)
        assert complex(be.values(p, np.array([t]))[0]) == pytest.approx(ref, abs=1e-13)
    assert be.complex_poly(c).dtype == complex
    assert be.to_float(2.5) == 2.5 + 0j
    assert be.imag_unit() == 1j


def test_arb_deriv_mul_linear_complex():
    be = ArbBackend(128, 5)
    with be:
        p = flint.arb_poly([1, 2, 3])
        dp = be.deriv(p)
        assert dp.degree() == 1
        assert dp.coeffs()[0].contains(2) and dp.coeffs()[1].contains(6)
        q = be.mul_linear(p, be.real(2.0), be.real(-1.0))
        assert q.degree() == 3
        # (1 + 2t + 3t^2)(2 - t) = 2 + 3t + 4t^2 - 3t^3
        for got, ref in zip(q.coeffs(), [2, 3, 4, -3], strict=True):
            assert got.contains(ref)
        qc = be.mul_linear(p, be.imag_unit(), be.real(1.0))
        assert isinstance(qc, flint.acb_poly)
        # (1 + 2t + 3t^2)(i + t) = i + (1 + 2i) t + (2 + 3i) t^2 + 3 t^3
        for got, ref in zip(qc.coeffs(), [1j, 1 + 2j, 2 + 3j, 3], strict=True):
            assert got.contains(flint.acb(ref.real, ref.imag) if isinstance(ref, complex) else ref)
        assert be.to_float(flint.acb(1.5, -2)) == 1.5 - 2j
        assert isinstance(be.complex_poly(p), flint.acb_poly)


def test_arb_context_restores_precision():
    saved = flint.ctx.prec
    be = ArbBackend(300, 3)
    with be:
        assert flint.ctx.prec == 300
    assert flint.ctx.prec == saved
    assert be.name == "arb300"


def test_make_backend():
    b = make_backend("float64", 7)
    assert isinstance(b, Float64Backend)
    assert b.degree == 7
    a = make_backend(512, 9)
    assert isinstance(a, ArbBackend)
    assert a.bits == 512
    assert a.degree == 9


# -- Chebyshev output ---------------------------------------------------------------------------


def test_float_chebyshev_shapes_and_values(mp50):
    n = 13
    be = Float64Backend(n)
    r = np.random.default_rng(3)
    polys = [r.normal(size=n + 1), r.normal(size=8)]  # the second is elevated
    cheb = be.chebyshev(polys)
    assert cheb.shape == (n + 1, 2)
    for t in (0.0, 0.17, 0.5, 0.93, 1.0):
        for j, p in enumerate(polys):
            ref = float(bern_mp(p, t))
            assert np.polynomial.chebyshev.chebval(2 * t - 1, cheb[:, j]) == pytest.approx(
                ref, abs=1e-13
            )
    assert be.chebyshev([]).shape == (n + 1, 0)


def test_arb_chebyshev_insufficient_precision():
    m = 100
    be = ArbBackend(64, 2 * m - 1)
    with be:
        s = be.transition(m)
        with pytest.raises(InsufficientPrecision):
            be.chebyshev([s])


def test_arb_chebyshev_succeeds_with_enough_bits(mp50):
    m = 100
    n = 2 * m - 1
    be = ArbBackend(1024, n)
    with be:
        cheb_arb = be.chebyshev([be.transition(m)])
    fb = Float64Backend(n)
    cheb_f = fb.chebyshev([fb.transition(m)])
    assert cheb_arb.shape == (n + 1, 1)
    # both are the Chebyshev series of I_tau(m, m)
    for t in (0.0, 0.3, 0.45, 0.5, 0.52, 0.7, 1.0):
        ref = float(mpmath.betainc(m, m, 0, t, regularized=True))
        va = np.polynomial.chebyshev.chebval(2 * t - 1, cheb_arb[:, 0])
        vf = np.polynomial.chebyshev.chebval(2 * t - 1, cheb_f[:, 0])
        assert va == pytest.approx(ref, abs=1e-14)
        assert vf == pytest.approx(ref, abs=1e-13)
    assert np.max(np.abs(cheb_arb - cheb_f)) < 1e-13


@pytest.mark.parametrize("m", [3, 8, 16])
def test_float_and_arb_chebyshev_agree_moderate_degree(m):
    n = 2 * m + 3
    fb = Float64Backend(n)
    ab = ArbBackend(256, n)
    r = np.random.default_rng(m)
    d0, d1 = r.normal(size=m), r.normal(size=m)
    cf = fb.chebyshev([fb.transition(m), fb.hermite(d0, d1, n)])
    with ab:
        ca = ab.chebyshev(
            [ab.transition(m), ab.hermite([ab.real(x) for x in d0], [ab.real(x) for x in d1], n)]
        )
    assert cf.shape == ca.shape == (n + 1, 2)
    assert np.max(np.abs(cf - ca)) < 1e-13 * max(1.0, np.abs(ca).max())


def test_arb_chebyshev_complex_and_zero():
    n = 6
    ab = ArbBackend(128, n)
    with ab:
        p = flint.acb_poly([flint.acb(1, 2), flint.acb(0, -1), 3])
        zero = flint.arb_poly([])
        cheb = ab.chebyshev([p, zero])
    assert cheb.shape == (n + 1, 2)
    assert np.all(cheb[:, 1] == 0)
    for t in (0.0, 0.25, 1.0):
        ref = (1 + 2j) - 1j * t + 3 * t**2
        assert np.polynomial.chebyshev.chebval(2 * t - 1, cheb[:, 0]) == pytest.approx(
            ref, abs=1e-14
        )


def test_arb_chebyshev_never_silently_wrong(mp50):
    """For every working precision, chebyshev() either refuses or is float64-accurate."""
    m = 60
    n = 2 * m - 1
    taus = (0.1, 0.4, 0.5, 0.55, 0.9)
    refs = [float(mpmath.betainc(m, m, 0, t, regularized=True)) for t in taus]
    outcomes = []
    for bits in range(64, 1025, 32):
        be = ArbBackend(bits, n)
        with be:
            s = be.transition(m)
            try:
                cheb = be.chebyshev([s])
            except InsufficientPrecision:
                outcomes.append(False)
                continue
        outcomes.append(True)
        vals = np.polynomial.chebyshev.chebval(2 * np.array(taus) - 1, cheb[:, 0])
        assert np.max(np.abs(vals - refs)) < 1e-14, bits
    # both regimes occur in the scanned range, and more bits never hurt
    assert not outcomes[0] and outcomes[-1]
    first = outcomes.index(True)
    assert all(outcomes[first:])


@pytest.mark.parametrize("n", [0, 1, 5, 17, 40])
def test_bernstein_input_both_backends(n):
    """``bernstein(points)`` is the polynomial ``sum_k c_k C(n, k) tau^k (1 - tau)^(n - k)``."""
    r = np.random.default_rng(200 + n)
    pts = r.normal(size=n + 1) * 2.0 ** r.integers(-30, 30, n + 1)
    ref = bern_to_monomial(pts)
    fb = Float64Backend(n)
    assert np.array_equal(fb.bernstein(pts), pts)
    ab = ArbBackend(128, n)
    with ab:
        p = ab.bernstein(pts)
        coeffs = p.coeffs()
        assert len(coeffs) <= n + 1
        for k in range(n + 1):
            got = coeffs[k] if k < len(coeffs) else flint.arb(0)
            assert holds(got, ref[k]), k
        for t in (0.0, 0.3, 1.0):
            v = arb_value(p, t)
            exact = poly_eval(ref, frac(t))
            assert holds(v, exact)


def test_arb_mul_linear_accepts_complex_slope():
    """Like the float64 backend, ``p (r0 + r1 tau)`` for any real/complex ``r0``, ``r1``."""
    fb = Float64Backend(2)
    pf = fb.mul_linear(np.array([1.0, 3.0]), 1.0, 1j)  # (1 + 2 tau)(1 + i tau)
    for t in (0.0, 0.5, 1.0):
        assert complex(fb.values(pf, np.array([t]))[0]) == pytest.approx(
            (1 + 2 * t) * (1 + 1j * t)
        )
    be = ArbBackend(128, 2)
    with be:
        p = flint.arb_poly([1, 2])
        q = be.mul_linear(p, be.real(1.0), be.imag_unit())
        for got, ref in zip(q.coeffs(), [1, 2 + 1j, 2j], strict=True):
            assert got.contains(flint.acb(ref.real, ref.imag) if isinstance(ref, complex) else ref)


def test_arb_hermite_rejects_overdetermined_data():
    """With ``2 m > n + 1`` no degree-``n`` polynomial has the data in general; the float64
    backend refuses, and the arb backend must not return a polynomial that misses it."""
    fb = Float64Backend(4)
    with pytest.raises(ValueError):
        fb.hermite(np.array([1.0, 2.0, 3.0]), np.zeros(3), 4)
    be = ArbBackend(128, 4)
    with be:
        d0 = [be.real(1.0), be.real(2.0), be.real(3.0)]
        d1 = [be.real(0.0)] * 3
        try:
            p = be.hermite(d0, d1, 4)
        except ValueError:
            return
        d = p
        for i in range(3):
            assert d(flint.arb(0)).contains(d0[i]), i
            assert d(flint.arb(1)).contains(d1[i]), i
            d = d.derivative()


def test_the_chebyshev_conversion_redoes_a_product_with_too_few_bits(monkeypatch):
    """A conversion at too few bits shows in the radii and is redone with all of them; at the
    default bits the result equals the exact conversion (fractions) to rounding."""
    from math import comb

    import flint

    import hubbeam.precision as prec

    be = prec.ArbBackend(256, 40)
    original = prec.ArbBackend._converted
    seen = []

    def spy(self, columns, is_complex, m, keep):
        out = original(self, columns, is_complex, m, keep)
        seen.append((keep, out[1] is None))
        return out

    with be:
        # (tau - 1/3)^40: full-precision coefficients that cancel about 40 bits
        p = flint.arb_poly([-flint.arb(1) / 3, 1]) ** 40
        monkeypatch.setattr(prec.ArbBackend, "_converted", spy)
        got = be.chebyshev([p])[:, 0]
        assert [ok for _, ok in seen] == [True]
        seen.clear()
        monkeypatch.setattr(  # the first product at 24 bits only: redone at bits + 64
            prec.ArbBackend,
            "_converted",
            lambda s, c, i, m, k: spy(s, c, i, m, 24 if k < 256 + 64 else k),
        )
        again = be.chebyshev([p])[:, 0]
        assert [ok for _, ok in seen] == [False, True]
        monkeypatch.setattr(
            prec.ArbBackend, "_converted", lambda s, c, i, m, k: original(s, c, i, m, 24)
        )
        with pytest.raises(prec.InsufficientPrecision, match="256 bits"):
            be.chebyshev([p])
    # exact: ((x + 1/3) / 2)^40, x^k = 2^(1-k) sum_j C(k, (k-j)/2) T_j (half the T_0 term)
    want = [Fraction(0)] * 41
    for k in range(41):
        a = Fraction(comb(40, k), 3 ** (40 - k) * 2**40)
        for j in range(k % 2, k + 1, 2):
            want[j] += a * comb(k, (k - j) // 2) / Fraction(2 ** (k - 1) * (2 if j == 0 else 1))
    want = np.array([float(w) for w in want])
    for out in (got, again):
        assert np.max(np.abs(out - want)) <= 1e-15 * np.max(np.abs(want))


def _exact_chebyshev(coeffs):
    """Chebyshev coefficients in ``x = 2 tau - 1`` of ``sum_k coeffs[k] tau^k`` (fractions):
    ``tau^k = 2^-k sum_i C(k, i) x^i`` and ``x^i = 2^(1-i) sum_j C(i, (i-j)/2) T_j``, the
    ``T_0`` term halved."""
    from fractions import Fraction
    from math import comb

    out = [Fraction(0)] * len(coeffs)
    for k, c in enumerate(coeffs):
        for i in range(k + 1):
            xi = Fraction(c) * comb(k, i) / 2**k
            for j in range(i % 2, i + 1, 2):
                w = Fraction(comb(i, (i - j) // 2), 2 ** (i - 1)) if i else Fraction(1)
                out[j] += xi * (w / 2 if (j == 0 and i) else w)
    return out


@pytest.mark.parametrize("power", [0, -1000, 900])
def test_the_chebyshev_conversion_is_exact_under_power_of_two_scaling(power):
    """Scaling a polynomial by an exact power of two (far into float64's range, both ways)
    scales its float64 coefficients by the same power, bit for bit where they are normal,
    real or complex; the unscaled ones match the exact rational conversion to rounding."""
    from fractions import Fraction
    from math import comb

    import flint

    be = ArbBackend(256, 31)
    with be:
        base = flint.arb_poly([-flint.arb(1) / 3, 1]) ** 30 + flint.arb_poly([0, 0, 7])
        cplx = flint.acb_poly([flint.acb(1, -2), flint.acb(0.5, 3)]) * base
        scale = flint.arb(2) ** power
        got = be.chebyshev([base * scale, cplx * scale, base, cplx])
    tiny = np.finfo(float).smallest_normal
    with np.errstate(under="ignore", over="ignore"):
        for a, b in (
            (got[:, 0].real, got[:, 2].real),
            (got[:, 1].real, got[:, 3].real),
            (got[:, 1].imag, got[:, 3].imag),
        ):
            want = np.ldexp(b, power)
            normal = np.abs(want) >= tiny  # subnormal results are rounded once, not twice
            assert np.array_equal(a[normal], want[normal])
            assert np.all(np.abs(a[~normal] - want[~normal]) <= 2.0**-1074)
    coeffs = [Fraction(comb(30, k)) * Fraction(-1, 3) ** (30 - k) for k in range(31)]
    coeffs[2] += 7
    exact = np.array([float(c) for c in _exact_chebyshev([*coeffs, 0])])
    ref = got[:, 2].real
    assert np.max(np.abs(ref - exact)) <= 2 * np.finfo(float).eps * np.max(np.abs(exact))


@pytest.mark.parametrize("degree", [540, 900, 2000])
def test_a_low_degree_polynomial_in_a_high_degree_backend_converts(degree):
    """Little cancellation at many bits: (1 - tau)^2 comes out as 3/8 T_0 - 1/2 T_1 +
    1/8 T_2 exactly, and i tau as i/2 (T_0 + T_1)."""
    import flint

    be = ArbBackend(2 * degree + 200, degree)
    with be:
        cheb = be.chebyshev([flint.arb_poly([1, -2, 1]), flint.acb_poly([0, 1j])])
    assert np.array_equal(cheb[:3, 0].real, [0.375, -0.5, 0.125])
    assert np.all(cheb[3:, 0] == 0)
    assert np.array_equal(cheb[:2, 1], [0.5j, 0.5j]) and np.all(cheb[2:, 1] == 0)
