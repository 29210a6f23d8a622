"""Tests of hubbeam.flat: the factored flat-output operators against their definitions.

References (none produced by hubbeam):

* exact arithmetic: the operators ``D^2 prod_j (1 + D^2/omega_j^2)`` and, for a mode ``j``,
  ``chat_j P(D + i w_j)`` are expanded as polynomials in ``d/dtau`` with Gaussian-rational
  coefficients (small integer frequencies, binary-fraction couplings and duration, so the
  float64 inputs are exact) and applied to exact polynomials;
* the identity ``e^{-iwt} P(D)[e^{iwt} s(t)] = P(D + iw) s`` evaluated with ``mpmath.diff``;
* the definition of the flat output: ``Y = theta + sum_k chat_k xi_k`` and the model (2.1)
  ``x' = A x + b v``, checked on the state polynomials;
* the defining property ``h A^k b = 0`` (``k = 0..2N``) solved exactly for ``h`` with the
  matrices of :meth:`hubbeam.model.HubBeam.from_modal`.
"""

from __future__ import annotations

from fractions import Fraction
from math import ceil, comb, log2

import flint
import mpmath
import numpy as np
import pytest
from exact_reference import holds
from hypothesis import given, settings
from hypothesis import strategies as st

from hubbeam import flat
from hubbeam.flat import ModalSeries, flat_coefficients
from hubbeam.model import HubBeam
from hubbeam.precision import ArbBackend, Float64Backend

# -- exact Gaussian rationals and polynomials -------------------------------------------------


class Q:
    """An exact Gaussian rational ``re + i im``."""

    __slots__ = ("im", "re")

    def __init__(self, re=0, im=0):
        self.re = Fraction(re)
        self.im = Fraction(im)

    @staticmethod
    def of(x) -> Q:
        if isinstance(x, Q):
            return x
        if isinstance(x, complex):
            return Q(Fraction(x.real), Fraction(x.imag))
        return Q(Fraction(x))

    def __add__(self, o):
        o = Q.of(o)
        return Q(self.re + o.re, self.im + o.im)

    __radd__ = __add__

    def __neg__(self):
        return Q(-self.re, -self.im)

    def __sub__(self, o):
        return self + (-Q.of(o))

    def __rsub__(self, o):
        return Q.of(o) - self

    def __mul__(self, o):
        o = Q.of(o)
        return Q(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)

    __rmul__ = __mul__

    def __truediv__(self, o):
        o = Q.of(o)
        d = o.re**2 + o.im**2
        return self * Q(o.re / d, -o.im / d)

    def __eq__(self, o):
        o = Q.of(o)
        return self.re == o.re and self.im == o.im

    def __hash__(self):
        return hash((self.re, self.im))

    def __complex__(self):
        return complex(float(self.re), float(self.im))


IU = Q(0, 1)  # the imaginary unit


def pmul(a, b):
    out = [Q()] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] = out[i + j] + x * y
    return out


def padd(a, b):
    n = max(len(a), len(b))
    a = list(a) + [Q()] * (n - len(a))
    b = list(b) + [Q()] * (n - len(b))
    return [x + y for x, y in zip(a, b, strict=True)]


def pscale(a, c):
    return [x * c for x in a]


def pderiv(a):
    return [k * a[k] for k in range(1, len(a))] or [Q()]


def peval(a, t):
    out = Q()
    for c in reversed(a):
        out = out * t + c
    return out


def apply_op(op, p):
    """``sum_k op[k] (d/dtau)^k p`` for an operator polynomial ``op`` in ``d/dtau``."""
    out = [Q()]
    d = list(p)
    for c in op:
        out = padd(out, pscale(d, c))
        d = pderiv(d)
    return out


def bern_to_monomial(c):
    """Exact monomial coefficients of a (float, possibly complex) Bernstein array."""
    n = len(c) - 1
    a = [Q()] * (n + 1)
    for k, ck in enumerate(c):
        ck = Q.of(complex(ck))
        for j in range(n - k + 1):
            a[k + j] = a[k + j] + ck * (comb(n, k) * comb(n - k, j) * (-1) ** j)
    return a


def arb_to_q(x) -> Q:
    """Midpoint of an arb/acb as an exact Gaussian rational."""
    if isinstance(x, flint.acb):
        return Q(
            Fraction(x.real.mid().str(60, radius=False)),
            Fraction(x.imag.mid().str(60, radius=False)),
        )
    return Q(Fraction(x.mid().str(60, radius=False)))


# -- the model used for exact checks -----------------------------------------------------------

OMEGA = np.array([1.0, 2.0, 3.0])
B = np.array([-0.5, 0.25, -0.125])
T = 2.0


def chat_exact(omega, b):
    """Corrected (3.6) divided by c0, exactly (docs/theory.md section 4.2)."""
    w = [Fraction(float(x)) for x in omega]
    bb = [Fraction(float(x)) for x in b]
    out = []
    for j in range(len(w)):
        acc = -1 / (w[j] * bb[j])
        for i in range(len(w)):
            if i != j:
                acc *= w[i] ** 2 / (w[i] ** 2 - w[j] ** 2)
        out.append(acc)
    return out


def D(shift=None):
    """The operator ``D + shift`` as a polynomial in ``d/dtau``: ``shift + (1/T) d/dtau``."""
    return [Q() if shift is None else Q.of(shift), Q(1 / Fraction(T))]


def op_F(omega, shift=None, skip=None):
    """``prod_{i != skip} (1 + (D + shift)^2 / omega_i^2)``."""
    d = D(shift)
    d2 = pmul(d, d)
    op = [Q(1)]
    for i, w in enumerate(omega):
        if i == skip:
            continue
        op = pmul(op, padd([Q(1)], pscale(d2, Q(1 / Fraction(float(w)) ** 2))))
    return op


def op_P(omega, shift=None):
    d = D(shift)
    return pmul(pmul(d, d), op_F(omega, shift))


def random_poly(rng, deg):
    return [Q(int(x)) for x in rng.integers(-9, 10, deg + 1)]


def close(got: complex, ref: Q, scale: float, tol: float):
    return abs(got - complex(ref)) <= tol * scale


# -- chat_j ------------------------------------------------------------------------------------


def _solve_exact(mat, rhs):
    """Gaussian elimination over the rationals."""
    n = len(rhs)
    m = [[*row, r] for row, r in zip(mat, rhs, strict=True)]
    for c in range(n):
        piv = next(r for r in range(c, n) if m[r][c] != 0)
        m[c], m[piv] = m[piv], m[c]
        for r in range(n):
            if r != c and m[r][c] != 0:
                f = m[r][c] / m[c][c]
                m[r] = [x - f * y for x, y in zip(m[r], m[c], strict=True)]
    return [m[i][n] / m[i][i] for i in range(n)]


@pytest.mark.parametrize(
    ("omega", "b"),
    [
        ([3.0], [-0.75]),
        ([1.0, 2.5], [0.5, -0.25]),
        ([2.0, 5.0, 7.0], [-1.0, 0.375, 0.125]),
        ([1.0, 3.0, 4.0, 6.0], [-0.5, -0.25, 0.75, 2.0]),
    ],
)
def test_flat_coefficients_define_h(omega, b):
    """``h = (1, 0, chat_1, 0, ...)`` solves ``h A^k b = 0``, ``k = 0..2N``, and gives
    ``alpha = h A^{2N+1} b = prod omega_j^2`` (exact, with the model's own matrices)."""
    model = HubBeam.from_modal(omega, b)
    A = [[Fraction(float(x)) for x in row] for row in model.A]
    bv = [Fraction(float(x)) for x in model.b_vector]
    n = len(omega)
    size = 2 * n + 2
    # the row vectors e_{2j} A^k b for each unknown c_j (j = 0..N), k = 0..2N+1
    krylov = [bv]
    for _ in range(2 * n + 1):
        v = krylov[-1]
        krylov.append([sum(A[r][c] * v[c] for c in range(size)) for r in range(size)])
    # unknowns c_1..c_N with c_0 = 1: sum_j c_j (A^k b)_{2j} = -(A^k b)_0 for odd k
    odd = [k for k in range(2 * n + 1) if k % 2 == 1]
    mat = [[krylov[k][2 + 2 * j] for j in range(n)] for k in odd]
    rhs = [-krylov[k][0] for k in odd]
    c = _solve_exact(mat, rhs)
    h = [Fraction(0)] * size
    h[0] = Fraction(1)
    for j in range(n):
        h[2 + 2 * j] = c[j]
    for k in range(2 * n + 1):
        assert sum(hh * x for hh, x in zip(h, krylov[k], strict=True)) == 0, k
    alpha = sum(hh * x for hh, x in zip(h, krylov[2 * n + 1], strict=True))
    prod_w2 = Fraction(1)
    for w in omega:
        prod_w2 *= Fraction(w) ** 2
    assert alpha == prod_w2
    # the corrected closed form of docs/theory.md section 4.2 is this solution, exactly ...
    assert chat_exact(omega, b) == c
    # ... and the float64 function reproduces it
    got = flat_coefficients(np.array(omega), np.array(b))
    assert got.shape == (n,)
    for g, e in zip(got, c, strict=True):
        assert g == pytest.approx(float(e), rel=1e-14)


def test_flat_coefficients_sign_for_odd_n():
    """For N = 1 the h A b = 0 condition is c_0 + c_1 omega_1 b_1 = 0 (no (-1)^N)."""
    got = flat_coefficients(np.array([4.0]), np.array([0.5]))
    assert got[0] == pytest.approx(-1 / (4.0 * 0.5), rel=1e-15)


# -- the all-but-one helper -----------------------------------------------------------------------


def _imul(a, b):
    out = [0] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


@pytest.mark.parametrize("n", [0, 1, 2, 3, 4, 5, 6, 7])
def test_all_but_one_products(n):
    rng = np.random.default_rng(n)
    qs = [[int(x) for x in rng.integers(-4, 5, 3)] for _ in range(n)]
    p = [int(x) for x in rng.integers(-4, 5, 2)]
    calls = [0]

    def make(q):
        def f(poly):
            calls[0] += 1
            return _imul(poly, q)

        return f

    factors = [make(q) for q in qs]
    out = flat._all_but_one(p, factors)
    assert len(out) == n
    for k in range(n):
        ref = p
        for i in range(n):
            if i != k:
                ref = _imul(ref, qs[i])
        assert out[k] == ref, k
    if n >= 2:  # the documented O(n log n) number of factor applications
        assert calls[0] <= n * ceil(log2(n))


def test_all_but_one_noncommuting_order_irrelevant_for_commuting_factors():
    # factors that commute but are distinguishable: multiplication by distinct primes
    primes = [2, 3, 5, 7, 11]
    factors = [lambda x, p=p: x * p for p in primes]
    out = flat._all_but_one(1, factors)
    total = 2 * 3 * 5 * 7 * 11
    assert out == [total // p for p in primes]


# -- rigid control and state ---------------------------------------------------------------------


def _float_setup(deg):
    be = Float64Backend(deg)
    return be, flat.scalars(be, OMEGA, B, T)


TAU_Q = [Fraction(0), Fraction(1, 8), Fraction(1, 3), Fraction(1, 2), Fraction(7, 9), Fraction(1)]


def _values(c, taus):
    a = bern_to_monomial(np.asarray(c))
    return [complex(peval(a, Q(t))) for t in taus]


def test_rigid_control_float_exact_reference():
    deg = 14
    be, sc = _float_setup(deg)
    rng = np.random.default_rng(1)
    pb = rng.integers(-9, 10, deg + 1).astype(float)  # Bernstein coefficients, exact
    p = bern_to_monomial(pb)
    ref = apply_op(op_P(OMEGA), p)
    got = flat.rigid_control(be, sc, pb)
    assert got.shape == (deg + 1,)
    scale = max(abs(complex(peval(ref, Q(t)))) for t in TAU_Q) + 1
    worst = 0.0
    for t, g in zip(TAU_Q, _values(got, TAU_Q), strict=True):
        worst = max(worst, abs(g - complex(peval(ref, Q(t)))) / scale)
    assert worst < 1e-12


def test_rigid_control_arb_contains_exact():
    deg = 10
    rng = np.random.default_rng(2)
    p = random_poly(rng, deg)
    ref = apply_op(op_P(OMEGA), p)
    be = ArbBackend(200, deg)
    with be:
        sc = flat.scalars(be, OMEGA, B, T)
        pa = flint.arb_poly([flint.fmpq(x.re.numerator, x.re.denominator) for x in p])
        got = flat.rigid_control(be, sc, pa)
        coeffs = got.coeffs()
        ref = ref + [Q()] * (len(coeffs) - len(ref))
        for k, g in enumerate(coeffs):
            assert holds(g, ref[k].re), k
            assert float(g.rad()) < 1e-40
        for k in range(len(coeffs), len(ref)):
            assert ref[k] == 0


def test_rigid_state_is_the_flat_parametrization():
    """theta = F(D) p, eta_0 = D theta, xi_k = (b_k/w_k) D^2 F_k(D) p, eta_k = D xi_k / w_k."""
    deg = 12
    be, sc = _float_setup(deg)
    pb = np.random.default_rng(3).integers(-9, 10, deg + 1).astype(float)
    p = bern_to_monomial(pb)
    states = flat.rigid_state(be, sc, pb)
    n = OMEGA.size
    assert len(states) == 2 * n + 2
    d = D()
    refs = [apply_op(op_F(OMEGA), p), apply_op(pmul(d, op_F(OMEGA)), p)]
    for k in range(n):
        wk, bk = Fraction(OMEGA[k]), Fraction(B[k])
        xi = pscale(apply_op(pmul(pmul(d, d), op_F(OMEGA, skip=k)), p), Q(bk / wk))
        refs += [xi, pscale(apply_op(d, xi), Q(1 / wk))]
    for poly, ref in zip(states, refs, strict=True):
        scale = max(abs(complex(peval(ref, Q(t)))) for t in TAU_Q) + 1
        for t, g in zip(TAU_Q, _values(poly, TAU_Q), strict=True):
            assert abs(g - complex(peval(ref, Q(t)))) <= 1e-12 * scale


def test_rigid_state_satisfies_model_and_flat_output():
    """The rigid pipelines satisfy x' = A x + b v and theta + sum chat_k xi_k = p."""
    deg = 15
    be, sc = _float_setup(deg)
    pb = np.random.default_rng(4).normal(size=deg + 1)
    x = [bern_to_monomial(s) for s in flat.rigid_state(be, sc, pb)]
    v = bern_to_monomial(flat.rigid_control(be, sc, pb))
    p = bern_to_monomial(pb)
    chat = chat_exact(OMEGA, B)
    model = HubBeam.from_modal(OMEGA, B)
    A = model.A
    bv = model.b_vector
    d = D()
    for t in TAU_Q:
        xt = np.array([complex(peval(s, Q(t))).real for s in x])
        dxt = np.array([complex(peval(apply_op(d, s), Q(t))).real for s in x])
        vt = complex(peval(v, Q(t))).real
        resid = dxt - (A @ xt + bv * vt)
        assert np.max(np.abs(resid)) <= 1e-11 * (np.max(np.abs(dxt)) + 1)
        yt = xt[0] + sum(float(chat[k]) * xt[2 + 2 * k] for k in range(OMEGA.size))
        assert yt == pytest.approx(
            complex(peval(p, Q(t))).real, abs=1e-11 * (np.abs(xt).max() + 1)
        )


# -- modal control and state ---------------------------------------------------------------------


@pytest.mark.parametrize("j", [0, 1, 2])
def test_modal_control_float_exact_reference(j):
    deg = 16
    be, sc = _float_setup(deg)
    rng = np.random.default_rng(10 + j)
    sb = rng.integers(-9, 10, deg + 1).astype(float)
    s = bern_to_monomial(sb)
    w = Fraction(OMEGA[j])
    ref = pscale(apply_op(op_P(OMEGA, shift=IU * w), s), Q(chat_exact(OMEGA, B)[j]))
    got = flat.modal_control(be, sc, j, be.complex_poly(sb))
    assert got.shape == (deg + 1,)
    scale = max(abs(complex(peval(ref, Q(t)))) for t in TAU_Q) + 1
    for t, g in zip(TAU_Q, _values(got, TAU_Q), strict=True):
        assert abs(g - complex(peval(ref, Q(t)))) <= 1e-12 * scale


@pytest.mark.parametrize("j", [0, 2])
def test_modal_control_arb_contains_exact(j):
    deg = 12
    rng = np.random.default_rng(20 + j)
    s = random_poly(rng, deg)
    w = Fraction(OMEGA[j])
    ref = pscale(apply_op(op_P(OMEGA, shift=IU * w), s), Q(chat_exact(OMEGA, B)[j]))
    be = ArbBackend(256, deg)
    with be:
        sc = flat.scalars(be, OMEGA, B, T)
        sa = be.complex_poly(
            flint.arb_poly([flint.fmpq(x.re.numerator, x.re.denominator) for x in s])
        )
        got = flat.modal_control(be, sc, j, sa)
        coeffs = got.coeffs()
        assert len(coeffs) <= len(ref)
        ref = ref + [Q()] * (len(coeffs) - len(ref))
        for k, g in enumerate(coeffs):
            e = ref[k]
            assert holds(g.real, e.re), k
            assert holds(g.imag, e.im), k
            assert float(g.real.rad()) + float(g.imag.rad()) < 1e-40
        for k in range(len(coeffs), len(ref)):
            assert ref[k] == 0


def test_modal_control_shift_identity_mpmath():
    """``g = chat_j e^{-iwt} P(D)[e^{iwt} s(tau(t))]`` with derivatives by mpmath.diff, N = 2."""
    omega = np.array([1.5, 4.0])
    b = np.array([-0.75, 0.5])
    Tm = 1.25
    t0 = 0.5
    deg = 9
    be = Float64Backend(deg)
    sc = flat.scalars(be, omega, b, Tm)
    sb = np.random.default_rng(30).normal(size=deg + 1)
    old = mpmath.mp.dps
    mpmath.mp.dps = 40
    try:
        n = deg

        def s_of_t(t):
            tau = (t - t0) / Tm
            return mpmath.fsum(
                mpmath.mpf(float(c)) * mpmath.binomial(n, k) * tau**k * (1 - tau) ** (n - k)
                for k, c in enumerate(sb)
            )

        w2 = [mpmath.mpf(float(w)) ** 2 for w in omega]
        # P(D) = D^2 prod_i (1 + D^2 / w_i^2) as coefficients of D^k
        pc = [mpmath.mpf(1)]
        for wi2 in w2:
            new = [mpmath.mpf(0)] * (len(pc) + 2)
            for k, c in enumerate(pc):
                new[k] += c
                new[k + 2] += c / wi2
            pc = new
        pc = [mpmath.mpf(0), mpmath.mpf(0), *pc]
        for j in range(2):
            wj = mpmath.mpf(float(omega[j]))
            chat = -1 / (wj * mpmath.mpf(float(b[j])))
            for i in range(2):
                if i != j:
                    chat *= w2[i] / (w2[i] - w2[j])
            got_c = flat.modal_control(be, sc, j, be.complex_poly(sb))

            def f(t, wj=wj):
                return mpmath.exp(1j * wj * t) * s_of_t(t)

            for tau in (0.2, 0.5, 0.85):
                t = t0 + Tm * mpmath.mpf(tau)
                derivs = mpmath.diffs(f, t, len(pc) - 1)
                val = mpmath.fsum(c * dk for c, dk in zip(pc, derivs, strict=False))
                ref = complex(chat * mpmath.exp(-1j * wj * t) * val)
                got = complex(_values(got_c, [Fraction(tau)])[0])
                assert abs(got - ref) <= 1e-11 * (abs(ref) + 1), (j, tau, got, ref)
    finally:
        mpmath.mp.dps = old


@pytest.mark.parametrize("j", [0, 1, 2])
def test_modal_state_satisfies_model_and_flat_output(j):
    """For ``Y = chat_j e^{i w_j t} s``, the complex state polynomials ``g`` (state part
    ``e^{i w_j t} g``) satisfy ``(D + i w_j) x = A x + b v`` and
    ``theta + sum_k chat_k xi_k = chat_j s``."""
    deg = 14
    be, sc = _float_setup(deg)
    sb = np.random.default_rng(40 + j).normal(size=deg + 1)
    s = be.complex_poly(sb)
    x = [bern_to_monomial(p) for p in flat.modal_state(be, sc, j, s)]
    v = bern_to_monomial(flat.modal_control(be, sc, j, s))
    chat = chat_exact(OMEGA, B)
    model = HubBeam.from_modal(OMEGA, B)
    A, bv = model.A, model.b_vector
    w = Fraction(OMEGA[j])
    shift = D(IU * w)
    sm = bern_to_monomial(sb)
    for t in TAU_Q:
        xt = np.array([complex(peval(p, Q(t))) for p in x])
        dxt = np.array([complex(peval(apply_op(shift, p), Q(t))) for p in x])
        vt = complex(peval(v, Q(t)))
        resid = dxt - (A @ xt + bv * vt)
        assert np.max(np.abs(resid)) <= 1e-11 * (np.max(np.abs(dxt)) + 1)
        yt = xt[0] + sum(float(chat[k]) * xt[2 + 2 * k] for k in range(OMEGA.size))
        ref = float(chat[j]) * complex(peval(sm, Q(t)))
        assert abs(yt - ref) <= 1e-11 * (abs(ref) + np.abs(xt).max())


def test_modal_state_arb_matches_float():
    deg = 11
    sb = np.random.default_rng(50).integers(-5, 6, deg + 1).astype(float)
    fb, fsc = _float_setup(deg)
    fs = flat.modal_state(fb, fsc, 1, fb.complex_poly(sb))
    ab = ArbBackend(256, deg)
    with ab:
        asc = flat.scalars(ab, OMEGA, B, T)
        # the same polynomial in the monomial basis
        a = bern_to_monomial(sb)
        sa = ab.complex_poly(
            flint.arb_poly([flint.fmpq(q.re.numerator, q.re.denominator) for q in a])
        )
        astates = flat.modal_state(ab, asc, 1, sa)
        for fpoly, apoly in zip(fs, astates, strict=True):
            for t in TAU_Q:
                va = complex(arb_to_q(apoly(flint.acb(float(t)))))
                vf = _values(fpoly, [t])[0]
                assert abs(va - vf) <= 1e-12 * (abs(va) + 1)


def test_modal_and_rigid_flat_derivatives():
    deg = 10
    be, sc = _float_setup(deg)
    sb = np.random.default_rng(60).integers(-9, 10, deg + 1).astype(float)
    s = bern_to_monomial(sb)
    for k in range(4):
        op = [Q(1)]
        for _ in range(k):
            op = pmul(op, D())
        ref_r = apply_op(op, s)
        got_r = flat.rigid_flat(be, sc, sb, k)
        for t, g in zip(TAU_Q, _values(got_r, TAU_Q), strict=True):
            assert abs(g - complex(peval(ref_r, Q(t)))) <= 1e-12 * (abs(g) + 1)
        for j in range(OMEGA.size):
            sh = D(IU * Fraction(OMEGA[j]))
            op = [Q(1)]
            for _ in range(k):
                op = pmul(op, sh)
            ref_m = apply_op(op, s)
            got_m = flat.modal_flat(be, sc, j, be.complex_poly(sb), k)
            for t, g in zip(TAU_Q, _values(got_m, TAU_Q), strict=True):
                assert abs(g - complex(peval(ref_m, Q(t)))) <= 1e-12 * (abs(g) + 1)


# -- ModalSeries ----------------------------------------------------------------------------------


def _direct(series_args, t):
    t0, t1, rigid, modal, omega = series_args
    x = 2 * (t - t0) / (t1 - t0) - 1
    out = np.array(
        [np.polynomial.chebyshev.chebval(x, rigid[:, k]) for k in range(rigid.shape[1])]
    )
    if modal is not None:
        for j in range(modal.shape[1]):
            for k in range(modal.shape[2]):
                g = np.polynomial.chebyshev.chebval(x, modal[:, j, k])
                out[k] += (np.exp(1j * omega[j] * (t - t0)) * g).real
    return out


@pytest.mark.parametrize("n_points", [1, 37, 5000])
def test_modal_series_evaluates_definition(n_points):
    rng = np.random.default_rng(n_points)
    m, n, k = 9, 3, 4
    t0, t1 = 1.5, 4.0
    rigid = rng.normal(size=(m, k))
    modal = rng.normal(size=(m, n, k)) + 1j * rng.normal(size=(m, n, k))
    omega = np.array([2.0, 7.5, 31.0])
    series = ModalSeries(t0, t1, rigid, modal, omega)
    t = np.sort(rng.uniform(t0, t1, n_points))
    t[0] = t0
    got = series(t)
    assert got.shape == (k, n_points)
    ref = _direct((t0, t1, rigid, modal, omega), t)
    assert np.max(np.abs(got - ref)) < 1e-12 * np.abs(ref).max()


def test_modal_series_rigid_only_and_shapes():
    rng = np.random.default_rng(7)
    rigid = rng.normal(size=(6, 2))
    series = ModalSeries(0.0, 2.0, rigid)
    t = np.linspace(0, 2, 12).reshape(3, 4)
    got = series(t)
    assert got.shape == (2, 3, 4)
    ref = _direct((0.0, 2.0, rigid, None, None), t.ravel()).reshape(2, 3, 4)
    assert np.allclose(got, ref, atol=1e-14)
    # empty modal part behaves like none
    empty = ModalSeries(0.0, 2.0, rigid, np.zeros((6, 0, 2), complex), np.zeros(0))
    assert np.allclose(empty(t), ref, atol=1e-14)
    # scalar time
    assert series(1.0).shape == (2,)


def test_modal_series_multidimensional_times():
    rng = np.random.default_rng(8)
    rigid = rng.normal(size=(5, 1))
    modal = rng.normal(size=(5, 2, 1)) + 1j * rng.normal(size=(5, 2, 1))
    omega = np.array([3.0, 11.0])
    series = ModalSeries(-1.0, 1.0, rigid, modal, omega)
    t = np.linspace(-1, 1, 20).reshape(4, 5)
    got = series(t)
    assert got.shape == (1, 4, 5)
    ref = _direct((-1.0, 1.0, rigid, modal, omega), t.ravel()).reshape(1, 4, 5)
    assert np.allclose(got, ref, atol=1e-13)


@settings(max_examples=25, deadline=None)
@given(
    tau=st.floats(0, 1),
    w=st.floats(0.1, 100.0),
    re=st.floats(-10, 10),
    im=st.floats(-10, 10),
)
def test_modal_series_single_term_property(tau, w, re, im):
    """A constant complex amplitude G gives Re(G e^{i w (t - t0)}) exactly as defined."""
    t0, t1 = 0.25, 1.75
    modal = np.zeros((3, 1, 1), complex)
    modal[0, 0, 0] = re + 1j * im
    series = ModalSeries(t0, t1, np.zeros((3, 1)), modal, np.array([w]))
    t = t0 + tau * (t1 - t0)
    ref = re * np.cos(w * (t - t0)) - im * np.sin(w * (t - t0))
    assert series(np.array([t]))[0, 0] == pytest.approx(ref, abs=1e-12 * (abs(re) + abs(im) + 1))


@pytest.mark.parametrize("js", [[0, 1, 2], [2, 0], [1], []])
def test_modal_controls_float64_exact_reference(js):
    """The vectorized float64 pipeline: row ``r`` is ``chat_j P(D + i w_j) s``, ``j = js[r]``."""
    deg = 15
    be = Float64Backend(deg)
    sb = np.random.default_rng(70 + len(js)).integers(-9, 10, deg + 1).astype(float)
    s = bern_to_monomial(sb)
    got = flat.modal_controls_float64(be, OMEGA, B, T, js, be.complex_poly(sb))
    assert len(got) == len(js)
    chat = chat_exact(OMEGA, B)
    for j, g in zip(js, got, strict=True):
        assert g.shape == (deg + 1,)
        ref = pscale(apply_op(op_P(OMEGA, shift=IU * Fraction(OMEGA[j])), s), Q(chat[j]))
        scale = max(abs(complex(peval(ref, Q(t)))) for t in TAU_Q) + 1
        for t, v in zip(TAU_Q, _values(g, TAU_Q), strict=True):
            assert abs(v - complex(peval(ref, Q(t)))) <= 1e-12 * scale


def _mp_series(series: ModalSeries, t: float, column: int = 0) -> float:
    """The series at ``t`` in 60-digit arithmetic (mpmath), from its float64 coefficients."""
    with mpmath.workdps(60):
        tt = mpmath.mpf(t)
        x = 2 * (tt - mpmath.mpf(series.t0)) / (mpmath.mpf(series.t1) - mpmath.mpf(series.t0)) - 1
        cheb = [mpmath.chebyt(i, x) for i in range(series.rigid.shape[0])]
        rigid = series.rigid[:, column]
        val = mpmath.fsum(mpmath.mpf(c) * p for c, p in zip(rigid, cheb, strict=True))
        if series.modal is not None:
            for j, w in enumerate(series.omega):
                coef = series.modal[:, j, column]
                g = mpmath.fsum(mpmath.mpc(c) * p for c, p in zip(coef, cheb, strict=True))
                val += (g * mpmath.expj(mpmath.mpf(w) * (tt - mpmath.mpf(series.t0)))).real
        return float(val)


def test_modal_series_large_phases_are_accurate():
    """Phases of 1e5 rad: the reduced, exactly formed phase keeps the values to ~1e-15."""
    rng = np.random.default_rng(11)
    m = 12
    omega = np.array([3.0e3, 4.1e4, 9.9e4])
    rigid = rng.normal(size=(m, 1))
    modal = rng.normal(size=(m, 3, 1)) + 1j * rng.normal(size=(m, 3, 1))
    series = ModalSeries(0.3, 1.3, rigid, modal, omega)
    t = np.array([0.3, 0.3 + 1e-7, 0.77777, 1.2999999, 1.3])
    got = series(t)[0]
    ref = np.array([_mp_series(series, float(x)) for x in t])
    size = np.abs(rigid).sum() + np.abs(modal).sum()
    assert np.max(np.abs(got - ref)) <= 4e-16 * size * m


def test_modal_series_chunks_and_any_shape_agree_with_pointwise():
    """More points than one chunk, in any shape: the same values as point by point."""
    rng = np.random.default_rng(12)
    m, n, k = 40, 5, 3
    omega = np.linspace(5.0, 900.0, n)
    rigid = rng.normal(size=(m, k))
    modal = rng.normal(size=(m, n, k)) + 1j * rng.normal(size=(m, n, k))
    series = ModalSeries(0.0, 2.0, rigid, modal, omega)
    t = rng.uniform(0.0, 2.0, size=(3, 7001))
    got = series(t)
    assert got.shape == (k, 3, 7001)
    for idx in [(0, 0), (1, 4095), (1, 4096), (2, 7000)]:
        one = series(np.array([t[idx]]))[:, 0]
        assert np.allclose(got[(slice(None), *idx)], one, rtol=0, atol=1e-13 * np.abs(one).max())
    rigid_only = ModalSeries(0.0, 2.0, rigid[:, :1])
    big = rng.uniform(0.0, 2.0, 20000)
    ref = np.polynomial.chebyshev.chebval(big - 1.0, rigid[:, 0])
    assert np.allclose(rigid_only(big)[0], ref, rtol=0, atol=1e-13 * np.abs(rigid[:, 0]).sum())


def test_rounding_noise_reference_matches_longdouble():
    """The split-product reference gives the RMS a plain longdouble evaluation gives."""
    rng = np.random.default_rng(13)
    m, n = 60, 4
    omega = np.array([10.0, 300.0, 2000.0, 7000.0])
    rigid = rng.normal(size=(m, 1)) * 1e3
    modal = (rng.normal(size=(m, n, 1)) + 1j * rng.normal(size=(m, n, 1))) * 1e3
    series = ModalSeries(0.0, 1.0, rigid, modal, omega)
    ld = np.longdouble
    t = np.linspace(0.0, 1.0, 1001)
    x = np.clip(ld(2) * t.astype(ld) - ld(1), -1, 1)
    vand = np.polynomial.chebyshev.chebvander(x, m - 1)
    ref = vand @ rigid[:, 0].astype(ld)
    ph = np.outer(t.astype(ld), omega.astype(ld))
    ref += np.sum(np.cos(ph) * (vand @ modal[:, :, 0].real.astype(ld)), axis=1)
    ref -= np.sum(np.sin(ph) * (vand @ modal[:, :, 0].imag.astype(ld)), axis=1)
    rms = float(np.sqrt(np.mean(((series(t)[0] - ref).astype(float)) ** 2)))
    assert series.rounding_noise() == pytest.approx(rms, rel=1e-3)


def test_rigid_series_is_numpys_chebval_to_the_last_bit():
    """The chunked Clenshaw loop repeats numpy's recurrence exactly (same rounding)."""
    rng = np.random.default_rng(14)
    for m in (1, 2, 3, 40, 165):
        rigid = rng.normal(size=(m, 2)) * 10.0 ** rng.integers(-3, 4, size=(m, 1))
        series = ModalSeries(0.5, 2.5, rigid)
        t = rng.uniform(0.5, 2.5, 10000)
        ref = np.polynomial.chebyshev.chebval((t - 0.5) * 1.0 - 1.0, rigid)
        assert np.array_equal(series(t), ref)


def test_composed_operator_matches_exact_factor_by_factor_application():
    """In ball arithmetic ``prod_i (1 + a1_i D + a2_i D^2)`` is composed first and applied
    with one product; the reference applies the factors one at a time, exactly in rationals
    (real factors) or in balls (complex ones), and the balls must contain it."""
    from hubbeam.flat import _apply, _product_apply, _rigid_pairs, _shifted_pairs

    def rational(x):
        man, exp = (int(v) for v in x.mid().man_exp())
        return flint.fmpq(man << exp) if exp >= 0 else flint.fmpq(man, 1 << -exp)

    def q(x: float):
        return flint.fmpq(*Fraction(x).as_integer_ratio())

    omega = np.array([3.5, 22.25, 61.75, 120.875])
    b = np.array([1.0, -0.75, 0.5, -0.5])
    T = 2.0
    be = ArbBackend(512, 60)
    with be:
        sc = flat.scalars(be, omega, b, T)
        s = be.transition(15)
        got = _product_apply(be, s, _rigid_pairs(sc))
        exact = flint.fmpq_poly([rational(c) for c in s.coeffs()])
        for w in omega:
            exact = exact + exact.derivative().derivative() / (q(T) ** 2 * q(w) ** 2)
        assert got.degree() == exact.degree()
        for c, r in zip(got.coeffs(), exact.coeffs(), strict=True):
            assert c.contains(flint.arb(r))
        for j in range(omega.size):
            pairs = _shifted_pairs(sc, j)
            got = _product_apply(be, s, pairs)
            one = s
            for a1, a2 in pairs:
                one = _apply(be, one, a1, a2)
            assert got.degree() == one.degree()
            for c, r in zip(got.coeffs(), one.coeffs(), strict=True):
                assert c.overlaps(r)
