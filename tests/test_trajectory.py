"""Tests of hubbeam.trajectory: the planned control, state and flat output against the model.

References (none produced by hubbeam's flat-output code):

* ``scipy.linalg.expm(A (t - t0)) @ x0`` for the free motion;
* ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-12, atol 1e-13) of ``x' = A x + b v`` with
  ``A``, ``b`` from :meth:`hubbeam.model.HubBeam.from_modal`, under the planned control;
* the integral form ``x(t) = x0 + int_{t0}^{t} (A x + b v) ds`` of the planned state and
  control, by composite Gauss-Legendre quadrature;
* the Brunovsky-form definition of the flat output: ``h = (1, 0, chat_1, 0, ...)`` solved
  from ``h A^k b = 0`` (k = 0..2N) with numpy, ``Y^(k)(t_i) = h A^k x_i`` and
  ``Y^(2N+2) = h A^{2N+2} x + alpha v`` with ``alpha = h A^{2N+1} b``.
"""

from __future__ import annotations

import itertools
from fractions import Fraction
from math import comb

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from hubbeam import trajectory as tr
from hubbeam.model import HubBeam
from hubbeam.precision import ArbBackend, Float64Backend, InsufficientPrecision
from hubbeam.trajectory import (
    FreeMotionBlend,
    MinimalPolynomial,
    MinimalTransition,
    Problem,
    SmoothTransition,
    free_motion,
)

# -- helpers -------------------------------------------------------------------------------


def make_problem(seed: int, n: int, *, rest: bool = False, T: float = 1.5, t0: float = 0.3):
    rng = np.random.default_rng(seed)
    omega = np.cumsum(rng.uniform(1.5, 5.0, n))
    b = rng.uniform(0.2, 1.0, n) * rng.choice([-1.0, 1.0], n)
    x0 = 0.1 * rng.normal(size=2 * n + 2)
    x1 = 0.1 * rng.normal(size=2 * n + 2)
    if rest:
        x0[1:] = 0.0
        x1[1:] = 0.0
    return Problem(omega, b, x0, x1, t0, t0 + T)


def matrices(problem: Problem):
    model = HubBeam.from_modal(problem.omega, problem.b)
    return model.A, model.b_vector


def h_vector(problem: Problem) -> np.ndarray:
    """``h = (1, 0, c_1, 0, ...)`` from ``h A^k b = 0``, ``k = 0..2N``, with numpy."""
    A, bv = matrices(problem)
    n = problem.n_modes
    kry = [bv]
    for _ in range(2 * n + 1):
        kry.append(A @ kry[-1])
    rows = [kry[k] for k in range(2 * n + 1)]
    # unknowns: the even entries 2, 4, ..., 2N of h; h_0 = 1, odd entries zero
    mat = np.array([[r[2 + 2 * j] for j in range(n)] for r in rows])
    rhs = -np.array([r[0] for r in rows])
    c, *_ = np.linalg.lstsq(mat, rhs, rcond=None)
    h = np.zeros(2 * n + 2)
    h[0] = 1.0
    h[2::2] = c
    assert np.max(np.abs(np.array(rows) @ h)) < 1e-10 * np.max(np.abs(np.array(rows)))
    return h


def simulate(problem: Problem, control):
    A, bv = matrices(problem)

    def rhs(t, x):
        return A @ x + bv * control(t)

    return solve_ivp(
        rhs,
        (problem.t0, problem.t1),
        problem.x0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-13,
        dense_output=True,
    )


def scalar_control(series):
    return lambda t: float(series(np.array([t]))[0, 0])


def planned_state(family, be, problem, t):
    series, free = family.state(be, problem)
    x = series(t)
    if free:
        x = x + free_motion(problem.omega, problem.x0, problem.t0, t)
    return x


def gauss_integral(f, a, b, panels=16, nodes=24):
    """``int_a^b f(s) ds`` for vector-valued ``f`` (last axis: points)."""
    g, w = np.polynomial.legendre.leggauss(nodes)
    edges = np.linspace(a, b, panels + 1)
    total = 0.0
    for lo, hi in itertools.pairwise(edges):
        s = 0.5 * (hi - lo) * (g + 1) + lo
        total = total + f(s) @ (0.5 * (hi - lo) * w)
    return total


def series_size(series, k=None) -> np.ndarray | float:
    """Sum of the absolute Chebyshev coefficients of output ``k`` (all outputs if None): the
    scale of the float64 rounding error of the series and of the operators that built it."""
    sl = slice(None) if k is None else k
    size = np.abs(series.rigid[:, sl]).sum(axis=0)
    if series.modal is not None:
        size = size + np.abs(series.modal[..., sl]).sum(axis=(0, 1))
    return np.max(size)


def peak(series, problem, k=0):
    t = np.linspace(problem.t0, problem.t1, 400)
    return float(np.max(np.abs(series(t)[k])))


FAMILIES = [MinimalPolynomial(), FreeMotionBlend(), FreeMotionBlend(SmoothTransition(2.0))]


def family_id(f) -> str:
    return f.name


# -- Problem and free motion -----------------------------------------------------------------


def test_problem_properties():
    p = make_problem(0, 2, T=2.5, t0=1.0)
    assert p.n_modes == 2
    assert p.T == pytest.approx(2.5)
    assert not p.is_rest_to_rest
    r = make_problem(0, 2, rest=True)
    assert r.is_rest_to_rest
    # a hub rate is motion, not rest
    x0 = r.x0.copy()
    x0[1] = 0.5
    assert not Problem(r.omega, r.b, x0, r.x1, r.t0, r.t1).is_rest_to_rest


@pytest.mark.parametrize("n", [1, 2, 4])
def test_free_motion_is_matrix_exponential(n):
    p = make_problem(10 + n, n)
    A, _ = matrices(p)
    t = np.array([p.t0, p.t0 + 0.1, p.t0 + 1.3, p.t0 + 7.9, p.t0 - 2.0])
    got = free_motion(p.omega, p.x0, p.t0, t)
    assert got.shape == (2 * n + 2, t.size)
    for i, ti in enumerate(t):
        ref = expm(A * (ti - p.t0)) @ p.x0
        assert np.allclose(got[:, i], ref, rtol=0, atol=1e-14 * (1 + abs(ti - p.t0)) * 10)
    # scalar and 2-D times
    assert free_motion(p.omega, p.x0, p.t0, 0.7).shape == (2 * n + 2,)
    t2 = np.linspace(0, 1, 6).reshape(2, 3)
    g2 = free_motion(p.omega, p.x0, p.t0, t2)
    assert g2.shape == (2 * n + 2, 2, 3)
    assert np.allclose(g2[:, 1, 2], expm(A * (t2[1, 2] - p.t0)) @ p.x0, atol=1e-14)


def test_free_motion_solves_homogeneous_model():
    p = make_problem(3, 3)
    A, _ = matrices(p)
    sol = solve_ivp(
        lambda t, x: A @ x, (p.t0, p.t1), p.x0, method="DOP853", rtol=1e-12, atol=1e-14
    )
    assert np.allclose(free_motion(p.omega, p.x0, p.t0, p.t1), sol.y[:, -1], atol=1e-11)


# -- the control reaches the target ---------------------------------------------------------------


@pytest.mark.parametrize("family", FAMILIES, ids=family_id)
@pytest.mark.parametrize(("n", "rest"), [(1, False), (2, False), (3, False), (2, True)])
def test_control_reaches_target(family, n, rest):
    p = make_problem(100 + n, n, rest=rest)
    be = Float64Backend(family.degree(n))
    series = family.control(be, p)
    sol = simulate(p, scalar_control(series))
    assert sol.success
    err = np.linalg.norm(sol.y[:, -1] - p.x1)
    # the integrator's own error scales with the size of the control it integrates
    scale = max(np.linalg.norm(p.x0), np.linalg.norm(p.x1), peak(series, p) * p.T)
    assert err <= 1e-11 * scale, (err, scale)


def test_control_reaches_target_arb_backend():
    p = make_problem(7, 2)
    for family in FAMILIES:
        be = ArbBackend(256, family.degree(p.n_modes))
        with be:
            series = family.control(be, p)
        sol = simulate(p, scalar_control(series))
        scale = max(np.linalg.norm(p.x1), peak(series, p) * p.T)
        assert np.linalg.norm(sol.y[:, -1] - p.x1) <= 1e-11 * scale
        # and it is the same control as in float64
        fser = family.control(Float64Backend(family.degree(p.n_modes)), p)
        t = np.linspace(p.t0, p.t1, 57)
        assert np.max(np.abs(series(t)[0] - fser(t)[0])) <= 1e-10 * peak(series, p)


# -- the planned state ---------------------------------------------------------------------------


@pytest.mark.parametrize("family", FAMILIES, ids=family_id)
@pytest.mark.parametrize(("n", "rest"), [(1, False), (3, False), (2, True)])
def test_state_satisfies_integral_equation(family, n, rest):
    p = make_problem(200 + n, n, rest=rest)
    A, bv = matrices(p)
    be = Float64Backend(family.degree(n))
    control = family.control(be, p)

    def x_of(t):
        return planned_state(family, be, p, t)

    # boundary values, to rounding relative to the size of the pieces that are summed
    ends = x_of(np.array([p.t0, p.t1]))
    scale = max(
        np.abs(x_of(np.linspace(p.t0, p.t1, 200))).max(), series_size(family.state(be, p)[0])
    )
    # (measured over 12 random N = 3 problems: <= 4e-12 of this scale)
    assert np.allclose(ends[:, 0], p.x0, rtol=0, atol=1e-10 * scale)
    assert np.allclose(ends[:, 1], p.x1, rtol=0, atol=1e-10 * scale)

    # x(t) = x0 + int (A x + b v) at interior points
    vscale = peak(control, p) * p.T + scale
    for frac in (0.23, 0.5, 0.81, 1.0):
        t = p.t0 + frac * p.T
        integral = gauss_integral(lambda s: A @ x_of(s) + bv[:, None] * control(s)[0], p.t0, t)
        resid = x_of(np.array([t]))[:, 0] - p.x0 - integral
        assert np.max(np.abs(resid)) <= 1e-11 * vscale, (frac, resid)


@pytest.mark.parametrize("family", FAMILIES, ids=family_id)
def test_state_matches_simulation_along_the_way(family):
    p = make_problem(300, 2)
    be = Float64Backend(family.degree(2))
    series = family.control(be, p)
    sol = simulate(p, scalar_control(series))
    t = np.linspace(p.t0, p.t1, 13)
    x = planned_state(family, be, p, t)
    scale = max(np.abs(x).max(), peak(series, p) * p.T)
    assert np.max(np.abs(x - sol.sol(t))) <= 1e-10 * scale


# -- the two families for rest-to-rest data -------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_families_agree_for_rest_to_rest(n):
    p = make_problem(400 + n, n, rest=True)
    t = np.linspace(p.t0, p.t1, 101)
    mp, fb = MinimalPolynomial(), FreeMotionBlend()
    cm = mp.control(Float64Backend(mp.degree(n)), p)(t)
    cf = fb.control(Float64Backend(fb.degree(n)), p)(t)
    assert np.max(np.abs(cm - cf)) <= 1e-11 * np.abs(cm).max()
    xm = planned_state(mp, Float64Backend(mp.degree(n)), p, t)
    xf = planned_state(fb, Float64Backend(fb.degree(n)), p, t)
    assert np.max(np.abs(xm - xf)) <= 1e-11 * np.abs(xm).max()


def test_rest_to_rest_minimal_polynomial_is_incomplete_beta():
    """theta(t) for Y = theta0 + (theta1 - theta0) I_tau(2N+2, 2N+2) (docs/theory.md 5.4)."""
    from scipy.special import betainc

    n = 2
    p = make_problem(500, n, rest=True)
    fam = MinimalPolynomial()
    series, free = fam.flat_output(Float64Backend(fam.degree(n)), p, 0)
    assert not free
    t = np.linspace(p.t0, p.t1, 31)
    tau = (t - p.t0) / p.T
    ref = p.x0[0] + (p.x1[0] - p.x0[0]) * betainc(2 * n + 2, 2 * n + 2, tau)
    assert np.allclose(series(t)[0], ref, atol=1e-14)


# -- the flat output -----------------------------------------------------------------------------


def flat_output(family, be, problem, k, t):
    series, free = family.flat_output(be, problem, k)
    y = series(t)[0]
    if free:
        A, _ = matrices(problem)
        h = h_vector(problem)
        hak = h @ np.linalg.matrix_power(A, k)
        y = y + np.array(
            [hak @ expm(A * (ti - problem.t0)) @ problem.x0 for ti in np.atleast_1d(t)]
        )
    return y


@pytest.mark.parametrize("family", FAMILIES, ids=family_id)
@pytest.mark.parametrize("n", [1, 2, 3])
def test_flat_output_endpoint_derivatives(family, n):
    p = make_problem(600 + n, n)
    A, _ = matrices(p)
    h = h_vector(p)
    be = Float64Backend(family.degree(n))
    ends = np.array([p.t0, p.t1])
    for k in range(2 * n + 2):
        hak = h @ np.linalg.matrix_power(A, k)
        ref = np.array([hak @ p.x0, hak @ p.x1])
        got = flat_output(family, be, p, k, ends)
        scale = np.abs(hak).sum() * max(np.abs(p.x0).max(), np.abs(p.x1).max())
        scale += series_size(family.flat_output(be, p, k)[0])
        # (measured over 12 random N = 3 problems: <= 2.5e-12 of this scale)
        assert np.allclose(got, ref, rtol=0, atol=1e-10 * scale), (k, got, ref)


@pytest.mark.parametrize("family", FAMILIES, ids=family_id)
@pytest.mark.parametrize("n", [1, 2])
def test_flat_output_defines_state_and_control(family, n):
    """In the interior: ``Y = h x`` and ``Y^(2N+2) = h A^{2N+2} x + alpha v``."""
    p = make_problem(700 + n, n)
    A, bv = matrices(p)
    h = h_vector(p)
    be = Float64Backend(family.degree(n))
    t = np.linspace(p.t0, p.t1, 9)[1:-1]
    x = planned_state(family, be, p, t)
    v = family.control(be, p)(t)[0]
    y0 = flat_output(family, be, p, 0, t)
    assert np.allclose(y0, h @ x, rtol=0, atol=1e-11 * np.abs(h).sum() * np.abs(x).max())
    k = 2 * n + 2
    alpha = h @ np.linalg.matrix_power(A, k - 1) @ bv
    assert alpha == pytest.approx(np.prod(p.omega**2), rel=1e-10)
    hak = h @ np.linalg.matrix_power(A, k)
    yk = flat_output(family, be, p, k, t)
    ref = hak @ x + alpha * v
    assert np.allclose(
        yk,
        ref,
        rtol=0,
        atol=1e-10 * (np.abs(hak).sum() * np.abs(x).max() + np.abs(alpha * v).max()),
    )


# -- precision failures are reported -------------------------------------------------------------


def test_minimal_polynomial_overflow_raises_insufficient_precision():
    """Vibrating data with huge frequencies: the Hermite data overflow float64, and the
    family says so instead of returning a non-finite plan."""
    omega = np.array([1e80, 3e80])
    b = np.array([-0.5, 0.25])
    x0 = np.zeros(6)
    x0[2] = 1e-3
    x1 = np.zeros(6)
    p = Problem(omega, b, x0, x1, 0.0, 1.0)
    fam = MinimalPolynomial()
    with pytest.raises(InsufficientPrecision):
        fam.control(Float64Backend(fam.degree(2)), p)


def test_default_family():
    assert isinstance(tr.default_family(make_problem(1, 2, rest=True)), MinimalPolynomial)
    assert isinstance(tr.default_family(make_problem(1, 2)), FreeMotionBlend)


# -- rest-to-rest transitions -----------------------------------------------------------------


def _bern_to_monomial(c):
    n = len(c) - 1
    a = [Fraction(0)] * (n + 1)
    for k, ck in enumerate(c):
        ck = Fraction(float(ck))
        for j in range(n - k + 1):
            a[k + j] += ck * comb(n, k) * comb(n - k, j) * (-1) ** j
    return a


def _deriv_at(a, k, t):
    for _ in range(k):
        a = [i * a[i] for i in range(1, len(a))] or [Fraction(0)]
    out = Fraction(0)
    for c in reversed(a):
        out = out * t + c
    return out


@pytest.mark.parametrize(
    "transition", [MinimalTransition(), SmoothTransition(2.0), SmoothTransition(1.3)], ids=str
)
@pytest.mark.parametrize("n", [1, 2, 4])
def test_transition_is_rest_to_rest(transition, n):
    """``s(0) = 0``, ``s(1) = 1`` and derivatives ``1..2N+1`` vanish at both ends (exact)."""
    pts = transition.points(n)
    assert pts.size == transition.degree(n) + 1
    a = _bern_to_monomial(pts)
    assert _deriv_at(a, 0, Fraction(0)) == 0
    assert _deriv_at(a, 0, Fraction(1)) == 1
    for k in range(1, 2 * n + 2):
        assert _deriv_at(a, k, Fraction(0)) == 0, k
        assert _deriv_at(a, k, Fraction(1)) == 0, k
    # monotone between (nondecreasing control points give a nondecreasing polynomial)
    tau = np.linspace(0, 1, 201)
    from scipy.stats import binom

    vals = binom.pmf(np.arange(pts.size)[None, :], pts.size - 1, tau[:, None]) @ pts
    assert np.all(np.diff(vals) >= -1e-14)


def test_minimal_transition_is_incomplete_beta():
    from scipy.special import betainc
    from scipy.stats import binom

    n = 3
    tr_ = MinimalTransition()
    assert tr_.degree(n) == 4 * n + 3
    pts = tr_.points(n)
    tau = np.linspace(0, 1, 41)
    vals = binom.pmf(np.arange(pts.size)[None, :], pts.size - 1, tau[:, None]) @ pts
    assert np.allclose(vals, betainc(2 * n + 2, 2 * n + 2, tau), atol=1e-14)


def test_smooth_transition_shape_and_validation():
    st_ = SmoothTransition(2.0)
    n = 3
    deg = st_.degree(n)
    assert deg == int(np.ceil(2.0 * (4 * n + 4))) - 1
    pts = st_.points(n)
    m = 2 * n + 2
    assert np.all(pts[:m] == 0.0) and np.all(pts[-m:] == 1.0)
    # the middle points sample the C-infinity step r(u) = e^{-1/u} / (e^{-1/u} + e^{-1/(1-u)})
    k = np.arange(m, deg - m + 1)
    u = (k - m + 1) / (deg - 2 * m + 2)
    r = 1.0 / (1.0 + np.exp(1.0 / u - 1.0 / (1.0 - u)))
    assert np.allclose(pts[m : deg - m + 1], r, rtol=1e-13, atol=1e-300)
    # symmetric: s(1 - tau) = 1 - s(tau)
    assert np.allclose(pts[::-1], 1.0 - pts, atol=1e-15)
    for bad in (1.0, 0.5, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            SmoothTransition(bad)
    fam = FreeMotionBlend(st_)
    assert fam.degree(n) == deg + 1
    assert "smooth" in fam.name


def test_smooth_blend_arb_matches_float():
    p = make_problem(800, 2)
    fam = FreeMotionBlend(SmoothTransition(1.5))
    be = ArbBackend(320, fam.degree(2))
    with be:
        sa = fam.control(be, p)
    sf = fam.control(Float64Backend(fam.degree(2)), p)
    t = np.linspace(p.t0, p.t1, 41)
    assert np.max(np.abs(sa(t)[0] - sf(t)[0])) <= 1e-10 * peak(sf, p)


@pytest.mark.parametrize("family", FAMILIES, ids=family_id)
def test_control_reaches_target_partially_excited(family):
    """Modes at rest at both ends are skipped by the planner; the others must still land."""
    p0 = make_problem(900, 3)
    x0, x1 = p0.x0.copy(), p0.x1.copy()
    x0[2:4] = 0.0  # mode 1 at rest at both ends
    x1[2:4] = 0.0
    x0[6:8] = 0.0  # mode 3 excited only at the end
    p = Problem(p0.omega, p0.b, x0, x1, p0.t0, p0.t1)
    be = Float64Backend(family.degree(3))
    series = family.control(be, p)
    sol = simulate(p, scalar_control(series))
    scale = max(np.linalg.norm(x0), np.linalg.norm(x1), peak(series, p) * p.T)
    assert np.linalg.norm(sol.y[:, -1] - x1) <= 1e-11 * scale
    x = planned_state(family, be, p, np.array([p.t0, p.t1]))
    assert np.allclose(x[:, 0], x0, atol=1e-10 * scale)
    assert np.allclose(x[:, 1], x1, atol=1e-10 * scale)


def test_state_arb_matches_float():
    p = make_problem(950, 2)
    t = np.linspace(p.t0, p.t1, 23)
    for family in FAMILIES:
        fb = Float64Backend(family.degree(2))
        xf = planned_state(family, fb, p, t)
        ab = ArbBackend(320, family.degree(2))
        with ab:
            xa = planned_state(family, ab, p, t)
        assert np.max(np.abs(xa - xf)) <= 1e-11 * np.abs(xa).max(), family.name
        assert np.allclose(xa[:, 0], p.x0, atol=1e-13 * np.abs(xa).max())
        assert np.allclose(xa[:, -1], p.x1, atol=1e-13 * np.abs(xa).max())


@pytest.mark.parametrize(
    "family", [FreeMotionBlend(), FreeMotionBlend(SmoothTransition(2.0))], ids=family_id
)
def test_blend_every_mode_excited_beam(family):
    """The hard case of docs/theory.md section 7.1 (l = c = 1, d = 0.5, N = 8, T = 2): every
    mode excited, brought to rest. The planned state hits both ends and satisfies
    ``x(t1) = x0 + int (A x + b v)`` (quadrature resolving the fastest mode)."""
    from hubbeam import Beam

    n = 8
    model = HubBeam(Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5), n)
    j = np.arange(1, n + 1)
    x0 = np.zeros(2 * n + 2)
    x0[2::2] = model.omega * 0.01 / j**2  # xi = omega q
    x0[3::2] = 0.01 * model.omega / j**2  # eta = q'
    x1 = np.zeros(2 * n + 2)
    x1[0] = 1.0
    p = Problem(model.omega, model.b, x0, x1, 0.0, 2.0)
    be = Float64Backend(family.degree(n))
    control = family.control(be, p)
    ends = planned_state(family, be, p, np.array([p.t0, p.t1]))
    scale = np.abs(x0).max() + 1.0
    assert np.allclose(ends[:, 0], x0, rtol=0, atol=1e-13 * scale)
    assert np.allclose(ends[:, 1], x1, rtol=0, atol=1e-13 * scale)
    A, bv = model.A, model.b_vector
    series, free = family.state(be, p)
    assert free

    def rhs(t):
        x = series(t) + free_motion(p.omega, x0, p.t0, t)
        return A @ x + bv[:, None] * control(t)[0]

    integral = gauss_integral(rhs, p.t0, p.t1, panels=200, nodes=24)
    resid = x1 - x0 - integral
    size = np.abs(rhs(np.linspace(p.t0, p.t1, 2001))).max() * p.T
    assert np.max(np.abs(resid)) <= 1e-12 * size


# -- robust rest-to-rest plans ---------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 2, 3])
def test_robust_polynomial_sensitivity_rate(order):
    """Residual energy after a frequency error e falls like e^(2 order) (order 1 = paper)."""
    from hubbeam import HubBeam, lab_arm, rest_to_rest, simulate
    from hubbeam.trajectory import RobustPolynomial

    model = HubBeam(lab_arm(), 3)
    m = rest_to_rest(model, np.pi / 2, 2.0, trajectory=RobustPolynomial(order))
    assert m.verification.terminal_error <= 1e-9
    errors = np.array([4e-3, 2e-3, 1e-3])
    residual = []
    for e in errors:
        wrong = HubBeam.from_modal(model.omega * (1 + e), model.b)
        x = simulate(wrong, m.control, np.zeros(model.n_states), (0.0, 2.0)).x_final
        residual.append(0.5 * np.sum(x[2:] ** 2))
    slope = np.polyfit(np.log(errors), np.log(residual), 1)[0]
    assert slope == pytest.approx(2 * order, abs=0.15)


def test_robust_polynomial_rejects_vibrating_data_and_bad_order():
    from hubbeam import HubBeam, lab_arm, steer
    from hubbeam.trajectory import RobustPolynomial, family_from_name

    model = HubBeam(lab_arm(), 2)
    x0 = model.state(0.0, 0.0, [1e-3, 0.0])
    with pytest.raises(ValueError, match="rest-to-rest"):
        steer(model, x0, model.state(1.0), 0.0, 2.0, trajectory=RobustPolynomial())
    with pytest.raises(ValueError, match="order"):
        RobustPolynomial(0)
    assert family_from_name(RobustPolynomial(3).name) == RobustPolynomial(3)


def test_size_parameters_are_bounded():
    # SmoothTransition(1e6) once tried to allocate petabytes
    from hubbeam.trajectory import RobustPolynomial

    with pytest.raises(ValueError, match="spread must be at most"):
        SmoothTransition(1e6)
    with pytest.raises(ValueError, match="order must be at most"):
        RobustPolynomial(1000)
    SmoothTransition(64.0)  # the bound itself is accepted


@pytest.mark.parametrize("bad", ["1", None, 10**400, 1j, [1.0], []])
def test_smooth_transition_spread_must_be_a_real_number(bad):
    with pytest.raises(ValueError, match="spread"):
        SmoothTransition(bad)


def test_free_motion_blend_checks_its_transition():
    with pytest.raises(TypeError, match="transition"):
        FreeMotionBlend(None)
    with pytest.raises(TypeError, match="transition"):
        FreeMotionBlend(tr.MinimalTransition)  # the class, not an instance
    assert FreeMotionBlend(SmoothTransition(3)).transition.spread == 3.0
