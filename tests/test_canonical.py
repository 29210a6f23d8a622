"""The Brunovsky canonical form (Theorem 1): checked against its definition, both routes."""

from __future__ import annotations

import math
from fractions import Fraction
from types import SimpleNamespace

import numpy as np
import pytest
from flint import arb, ctx, fmpq, fmpq_mat
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hubbeam import Beam
from hubbeam.canonical import (
    BrunovskyForm,
    Float64RangeError,
    brunovsky,
    estimate_bits,
)
from hubbeam.errors import PrecisionError, UncontrollableError
from hubbeam.model import HubBeam

BEAM = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5)


def beam_model(n: int) -> HubBeam:
    return HubBeam(BEAM, n)


def q(x: float) -> fmpq:
    f = Fraction(float(x))
    return fmpq(f.numerator, f.denominator)


def exact_A_b(model: HubBeam) -> tuple[fmpq_mat, fmpq_mat]:
    """The model's A and b as exact rational matrices (independent of canonical.py)."""
    a = fmpq_mat([[q(v) for v in row] for row in model.A])
    b = fmpq_mat([[q(v)] for v in model.B[:, 0]])
    return a, b


def contains(ball: arb, value: fmpq) -> bool:
    """Whether the ball contains the exact rational (converted at high precision)."""
    old = ctx.prec
    ctx.prec = 20000
    try:
        return bool(ball.contains(arb(value)))
    finally:
        ctx.prec = old


def elementary_symmetric(xs: list[fmpq]) -> list[fmpq]:
    """e_0..e_N by brute force over subsets (small N only)."""
    from itertools import combinations

    out = []
    for k in range(len(xs) + 1):
        s = fmpq(0)
        for sub in combinations(xs, k):
            p = fmpq(1)
            for x in sub:
                p *= x
            s += p
        out.append(s)
    return out


@st.composite
def modal_data(draw, max_modes: int = 12):
    """Random distinct positive omega (unsorted) and nonzero b, as floats."""
    n = draw(st.integers(1, max_modes))
    omega = draw(
        st.lists(
            st.floats(0.05, 500.0, allow_nan=False, allow_infinity=False),
            min_size=n,
            max_size=n,
            unique=True,
        ).filter(lambda w: min(np.diff(np.sort(w)), default=1.0) > 1e-6 * max(w))
    )
    mag = draw(st.lists(st.floats(1e-3, 10.0), min_size=n, max_size=n))
    sign = draw(st.lists(st.sampled_from([-1.0, 1.0]), min_size=n, max_size=n))
    return np.array(omega), np.array(mag) * np.array(sign)


# -- exact rational arithmetic, random modal data ---------------------------------------------


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(modal_data())
def test_random_models_exact_residuals_zero_and_routes_agree(data):
    omega, b = data
    model = HubBeam.from_modal(omega, b)
    ex = brunovsky(model, precision="exact")
    ge = brunovsky(model, precision="exact", method="generic")
    for form in (ex, ge):
        assert form.precision == "exact"
        r = form.residuals()
        assert r.exact
        assert (r.similarity, r.input, r.conditions) == (0.0, 0.0, 0.0)
    assert ex.alpha == 1 and ge.alpha == 1
    assert ex.h == ge.h
    assert ex.Phi == ge.Phi
    assert ex.gamma == ge.gamma
    assert ex.beta == ge.beta
    assert ex.charpoly == ge.charpoly


@settings(max_examples=25, deadline=None)
@given(modal_data(max_modes=8), st.fractions(min_value=-5, max_value=5).filter(lambda c: c != 0))
def test_definition_checked_with_independent_matrix_products(data, c0):
    """Phi A = A_c Phi, Phi b = alpha e_n, h A^k b = 0, directly with flint matrices."""
    omega, b = data
    model = HubBeam.from_modal(omega, b)
    form = brunovsky(model, c0=c0, precision="exact")
    n = model.n_states
    a, bb = exact_A_b(model)
    phi = form.Phi
    # rows of Phi are h A^k
    row = fmpq_mat([list(form.h)])
    for k in range(n):
        assert [row[0, j] for j in range(n)] == [phi[k, j] for j in range(n)]
        row = row * a
    # companion matrix: superdiagonal ones, last row -gamma_p in column 2p
    ac = fmpq_mat(n, n)
    for i in range(n - 1):
        ac[i, i + 1] = 1
    for p, g in enumerate(form.gamma, start=1):
        ac[n - 1, 2 * p] = -g
    assert form.companion() == ac
    assert phi * a == ac * phi
    e_n = fmpq_mat(n, 1)
    e_n[n - 1, 0] = form.alpha
    assert phi * bb == e_n
    # alpha = c0 prod omega_j^2, gamma_p = e_{N+1-p}(omega^2), beta from h A^{2N+2}
    w2 = [q(w) ** 2 for w in omega]
    prod = fmpq(1)
    for x in w2:
        prod *= x
    assert form.c0 == fmpq(c0.numerator, c0.denominator)
    assert form.alpha == form.c0 * prod
    e = elementary_symmetric(w2)
    nm = len(w2)
    assert list(form.gamma) == [e[nm + 1 - p] for p in range(1, nm + 1)]
    last = row  # h A^n
    assert [last[0, 2 + 2 * j] for j in range(nm)] == list(form.beta)
    assert all(last[0, 2 * j + 1] == 0 for j in range(nm + 1)) and last[0, 0] == 0
    # characteristic polynomial of A, from flint directly
    cp = a.charpoly().coeffs()
    assert list(form.charpoly) == cp[:n]


def test_c_j_closed_form_and_scaling_with_c0():
    model = HubBeam.from_modal([1.5, 0.25, 7.0], [0.3, -2.0, 1.25])
    f1 = brunovsky(model, c0=1, precision="exact")
    f3 = brunovsky(model, c0=Fraction(-3, 7), precision="exact")
    w = [q(x) for x in model.omega]
    b = [q(x) for x in model.b]
    for j in range(3):
        pr = fmpq(1)
        for i in range(3):
            if i != j:
                pr *= w[i] ** 2 / (w[i] ** 2 - w[j] ** 2)
        assert f1.h[2 + 2 * j] == -1 / (w[j] * b[j]) * pr
    assert f3.h == tuple(fmpq(-3, 7) * x for x in f1.h)
    assert f3.alpha == fmpq(-3, 7) * f1.alpha


# -- the beam, N up to 40 in tests (the benchmark goes to 100) ------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 10, 40])
def test_beam_auto_precision_residuals(n):
    form = brunovsky(beam_model(n))
    assert form.precision == "exact"  # auto: exact rationals are cheap up to 120 modes
    r = form.residuals()
    assert r.worst <= 1e-30
    assert r.worst == 0.0


@pytest.mark.parametrize(("n", "bits"), [(10, 512), (40, None)])
def test_beam_ball_arithmetic_residuals(n, bits):
    model = beam_model(n)
    bits = estimate_bits(model.omega) if bits is None else bits
    form = brunovsky(model, precision=bits)
    assert form.precision == bits
    assert isinstance(form.alpha, arb)
    r = form.residuals()
    assert not r.exact
    assert r.worst <= 1e-30
    # the stored balls contain the exact values
    ex = brunovsky(model, precision="exact")
    for x, y in zip(form.h, ex.h, strict=True):
        assert contains(x, y)
    assert all(contains(g, e) for g, e in zip(form.gamma, ex.gamma, strict=True))


def test_residual_exposes_too_little_precision():
    """Phi is ill-conditioned: at N = 40 about 900 bits are needed for Phi A Phi^-1 = A_c."""
    model = beam_model(40)
    r = brunovsky(model, precision=200).residuals()
    assert r.conditions <= 1e-55  # the conditions on h are well-conditioned ...
    assert r.similarity > 1.0  # ... the similarity is not


def test_generic_ball_arithmetic_agrees_with_exact_explicit():
    model = beam_model(40)
    ge = brunovsky(model, method="generic")  # auto: ball arithmetic beyond 30 modes
    assert isinstance(ge.precision, int)
    ex = brunovsky(model, precision="exact")
    for x, y in zip(ge.h, ex.h, strict=True):
        assert contains(x, y)
        if y != 0:
            assert x.rad() < abs(x.mid()) * arb(1e-40)
    assert ge.alpha.contains(1)


def test_generic_accepts_python_control_statespace():
    model = HubBeam.from_modal([2.0, 5.0], [-0.5, 0.25])
    sys = model.to_statespace()
    f = brunovsky(sys, method="generic", precision="exact")
    assert f.h == brunovsky(model, method="generic", precision="exact").h
    assert f.n_modes == 2


# -- the errata of (3.6)/(3.4) ------------------------------------------------------------------


@pytest.mark.parametrize("n", range(1, 9))
def test_paper_formulas_fail_for_odd_n_and_agree_for_even_n(n):
    model = beam_model(n)
    paper = brunovsky(model, formulas="paper", precision="exact")
    fixed = brunovsky(model, precision="exact")
    markov = paper.markov_parameters()
    assert markov[0] == 0
    assert paper.gamma == fixed.gamma  # (3.13) is right once read properly
    assert paper.residuals().similarity == 0.0  # Phi is a Krylov matrix either way
    if n % 2 == 1:
        assert markov[1] == 2 * paper.c0 != 0  # h A b = 2 c0
        assert paper.residuals().conditions > 0.1
        assert paper.h[2:] == tuple(-x for x in fixed.h[2:])
        assert paper.alpha == -fixed.alpha
    else:
        assert markov[1] == 0
        assert paper.h == fixed.h
        assert paper.Phi == fixed.Phi
        assert paper.alpha == fixed.alpha
        assert paper.residuals().worst == 0.0


def test_paper_formulas_random_odd_model():
    model = HubBeam.from_modal([0.7, 3.0, 11.0], [1.0, -0.2, 0.05])
    paper = brunovsky(model, c0=Fraction(5, 3), formulas="paper", precision="exact")
    assert paper.markov_parameters()[1] == fmpq(10, 3)


# -- float64 views -----------------------------------------------------------------------------


def test_float64_accessors_small_n():
    form = brunovsky(beam_model(3))
    phi = form.Phi_float64()
    assert phi.dtype == np.float64 and np.all(np.isfinite(phi))
    assert phi[0, 0] == float(Fraction(int(form.c0.p), int(form.c0.q)))
    assert np.allclose(form.h_float64(), phi[0])
    assert form.alpha_float64() == 1.0
    assert form.gamma_float64()[-1] == pytest.approx(np.sum(beam_model(3).omega ** 2))
    assert form.beta_float64().shape == (3,)
    assert form.fits_float64()


def test_float64_accessors_refuse_out_of_range_values():
    form = brunovsky(beam_model(40))
    assert not form.fits_float64()
    with pytest.raises(Float64RangeError) as info:
        form.Phi_float64()
    assert isinstance(info.value, OverflowError)
    assert isinstance(info.value, PrecisionError)
    assert "float64" in str(info.value)
    with pytest.raises(Float64RangeError):
        form.h_float64()
    assert math.isfinite(form.alpha_float64())


def test_float64_first_failure_near_n_38():
    fits = [brunovsky(beam_model(n)).fits_float64() for n in (36, 37, 38)]
    assert fits == [True, True, False]


def test_rounding_to_float64_breaks_the_similarity_early():
    r4 = brunovsky(beam_model(3)).rounded_float64().residuals()
    r6 = brunovsky(beam_model(6)).rounded_float64().residuals()
    assert r4.conditions < 1e-15 and r6.conditions < 1e-15
    assert r4.similarity < 1e-10
    assert r6.similarity > 1e-3


# -- transform ---------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 10])
def test_transform_round_trip(n):
    model = beam_model(n)
    form = brunovsky(model)
    rng = np.random.default_rng(n)
    x = rng.standard_normal((model.n_states, 3)) * 1e-2
    xt = form.transform(x)
    assert xt.shape == x.shape
    n = model.n_states
    phi = np.array([float(Fraction(int(v.p), int(v.q))) for v in form.Phi.entries()])
    phi = phi.reshape(n, n)
    assert np.allclose(xt, phi @ x, rtol=1e-12, atol=0)
    back = form.inverse_transform(xt)
    assert np.allclose(back, x, rtol=1e-12, atol=1e-15)
    assert np.allclose(form.transform(x[:, 0]), xt[:, 0])


# -- errors ------------------------------------------------------------------------------------


def _singular_system(n_modes: int = 3) -> SimpleNamespace:
    model = HubBeam.from_modal(np.arange(1.0, n_modes + 1), np.ones(n_modes))
    bb = model.B.copy()
    bb[5, 0] = 0.0  # mode 2 not reached: uncontrollable
    return SimpleNamespace(A=model.A, B=bb, n_modes=n_modes)


@pytest.mark.parametrize("precision", ["exact", 256, "auto"])
def test_generic_rejects_uncontrollable_system(precision):
    with pytest.raises(UncontrollableError, match="singular"):
        brunovsky(_singular_system(), method="generic", precision=precision)


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [
        ({"method": "lu"}, ValueError),
        ({"formulas": "printed"}, ValueError),
        ({"method": "generic", "formulas": "paper"}, ValueError),
        ({"precision": "double"}, ValueError),
        ({"precision": 16}, ValueError),
        ({"precision": True}, ValueError),
        ({"c0": 0}, ValueError),
        ({"c0": math.inf}, ValueError),
        ({"c0": "1"}, TypeError),
    ],
)
def test_bad_options(kwargs, error):
    with pytest.raises(error):
        brunovsky(beam_model(2), **kwargs)


def test_bad_model_and_frequencies_are_named():
    """brunovsky('m', method='generic') raised AttributeError; estimate_bits([0.0]) failed
    converting NaN to an integer."""
    with pytest.raises(TypeError, match="A and B"):
        brunovsky("m", method="generic")
    for bad in ([0.0], [float("nan")], [1.0, math.inf]):
        with pytest.raises(ValueError, match="omega"):
            estimate_bits(bad)
    with pytest.raises(ValueError, match="omega"):
        estimate_bits("abc")


def test_explicit_needs_modal_data():
    pytest.importorskip("control")
    with pytest.raises(TypeError, match="generic"):
        brunovsky(beam_model(2).to_statespace())


def test_form_is_frozen_and_described():
    form = brunovsky(beam_model(2))
    assert isinstance(form, BrunovskyForm)
    with pytest.raises(AttributeError):
        form.alpha = 2  # type: ignore[misc]
    assert form.n_modes == 2 and form.n_states == 6
    assert form.method == "explicit" and form.formulas == "corrected"
    assert "BrunovskyForm" in repr(form)


# -- the rest of Theorem 1 and Lemma 1, and Theorem 2's control law (3.11) ------------------


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_det_phi_and_lemma_1_as_printed(n):
    omega = [0.7, 3.0, 11.0, 1.9, 5.5][:n]
    model = HubBeam.from_modal(omega, [1.0, -0.2, 0.05, 0.3, -1.1][:n])
    form = brunovsky(model, c0=3, precision="exact")
    w2 = [q(x) ** 2 for x in omega]
    pc, pw, vdm = form.c0, fmpq(1), fmpq(1)
    for j in range(n):
        pc *= form.h[2 + 2 * j]
        pw *= q(omega[j])
        for i in range(j):
            vdm *= w2[j] - w2[i]
    assert form.Phi.det() == pc**2 * pw**5 * vdm**2
    # (2.3): (W^-1)_{kp} = prod_{i!=k} 1/(w_i^2 - w_k^2) * e_{N-p}(w^2 without w_k)
    wi = fmpq_mat([[(-x) ** k for x in w2] for k in range(n)]).inv()
    for k in range(n):
        e = elementary_symmetric([w2[i] for i in range(n) if i != k])
        pr = fmpq(1)
        for i in range(n):
            if i != k:
                pr /= w2[i] - w2[k]
        assert [wi[k, p - 1] for p in range(1, n + 1)] == [pr * e[n - p] for p in range(1, n + 1)]


@pytest.mark.parametrize("n", [1, 2, 3])
def test_control_law_3_11_drives_the_model(n):
    """x = Phi^-1 (y, y', ..., y^(n-1)) solves x' = A x + b v with v from (3.11), exactly."""
    from flint import fmpq_poly

    model = HubBeam.from_modal([1.5, 4.0, 9.0][:n], [-0.6, 0.2, 0.1][:n])
    form = brunovsky(model, c0=Fraction(2, 3), precision="exact")
    ns = model.n_states
    y = fmpq_poly([fmpq(k % 5 - 2, k + 1) for k in range(ns + 4)])
    ders = [y]
    for _ in range(ns):
        ders.append(ders[-1].derivative())
    v = ders[ns]
    for p, g in enumerate(form.gamma, start=1):
        v += g * ders[2 * p]
    v = v / form.alpha
    pinv = form.Phi.inv()
    x = [sum((pinv[i, k] * ders[k] for k in range(ns)), fmpq_poly([])) for i in range(ns)]
    a, bb = exact_A_b(model)
    for i in range(ns):
        rhs = sum((a[i, j] * x[j] for j in range(ns)), fmpq_poly([])) + bb[i, 0] * v
        assert x[i].derivative() == rhs


def test_transform_refuses_to_flush_underflow_to_zero():
    """At N = 50 (alpha = 1) some entries of Phi x underflow float64: say so, never return 0."""
    from hubbeam.canonical import Float64RangeError

    model = HubBeam(Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5), 50)
    form = brunovsky(model)
    with pytest.raises(Float64RangeError, match=r"underflows|overflows"):
        form.transform(np.ones(model.n_states))


@pytest.mark.parametrize(
    ("c0", "error"), [("x", TypeError), (math.nan, ValueError), (1j, TypeError)]
)
def test_bad_c0_is_named(c0, error):
    with pytest.raises(error, match="c0"):
        brunovsky(HubBeam(BEAM, 2), c0=c0)
