"""Tests of hubbeam.beam: every check is against a definition or an external table.

No expected value here is produced by hubbeam itself. The references are

* the classical table of the roots of ``cos B cosh B = -1`` and the docs/theory.md section 2.4
  reference values (frequencies and couplings for ``l = 1``, ``c = 1``);
* the defining equations, evaluated independently: the residual of ``cos B cosh B + 1``
  in mpmath, the boundary conditions and ``u'''' = lambda u``, the fundamental theorem of
  calculus between consecutive derivatives, orthonormality and ``b_j = -int (x + d) u_j``
  by composite Gauss-Legendre quadrature, Parseval's identity;
* the textbook shape ``(cosh kx - cos kx - sigma (sinh kx - sin kx)) / sqrt(l)`` evaluated
  in mpmath with 50 significant digits surviving its cancellation, with ``B`` found by
  ``findroot`` on ``cos B cosh B + 1``.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hubbeam
from hubbeam import Beam, lab_arm

# -- external references -------------------------------------------------------------------

#: The classical table of the first roots of cos B cosh B = -1 (10 decimals).
CLASSICAL_ROOTS = [1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349, 14.1371683910]

#: docs/theory.md section 2.4: roots to 17 digits, and omega_j, b_j for l = 1, c = 1.
REFERENCE_ROOTS = [
    1.8751040687119612,
    4.6940911329741746,
    7.8547574382376126,
    10.995540734875467,
    14.137168391046471,
    17.278759532088236,
]
REFERENCE_OMEGA = [
    3.516015268500151,
    22.03449156466677,
    61.69721441354910,
    120.9019160523057,
    199.8595301168035,
]
REFERENCE_B_D0 = [
    -0.5688257437099107,
    -0.09076678688638697,
    -0.03241637436974443,
    -0.01654233502085063,
    -0.01000702843057394,
]
REFERENCE_B_D05 = [
    -0.9603216217297236,
    -0.3077347344417466,
    -0.1596290228027973,
    -0.1074913458393749,
    -0.08074244888025761,
]

#: Beams with l != 1 and d > 0 used for the shape checks.
BEAMS = [
    Beam(length=2.5, EI=3.0, rho=0.7, offset=0.3, name="long"),
    Beam(length=0.35, EI=18.4, rho=0.54, offset=0.04, name="short"),
]
BEAM_IDS = [b.name for b in BEAMS]

EPS = np.finfo(float).eps


# -- independent tools ---------------------------------------------------------------------


def gauss_legendre(a: float, b: float, panels: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of composite Gauss-Legendre quadrature on ``[a, b]``."""
    t, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(a, b, panels + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[:-1] + edges[1:])
    x = (mid[:, None] + half[:, None] * t[None, :]).ravel()
    wx = (half[:, None] * w[None, :]).ravel()
    return x, wx


def mp_f(B):
    """``cos B cosh B + 1`` and its derivative, in the current mpmath precision."""
    c, s = mpmath.cos(B), mpmath.sin(B)
    ch, sh = mpmath.cosh(B), mpmath.sinh(B)
    return c * ch + 1, c * sh - s * ch


def mp_root(j: int, digits: int = 50):
    """``B_j`` by ``findroot`` on ``cos B cosh B + 1`` near ``(2j - 1) pi / 2``.

    The working precision is ``digits`` plus the ``B log10(e)`` digits that the textbook
    shape formula loses to cancellation, so that everything derived from the root (``sigma``,
    ``1 - sigma ~ e^{-B}``, the shape) keeps ``digits`` significant digits. Returns the root
    and the precision used.
    """
    dps = digits + int(((2 * j - 1) * math.pi / 2) / math.log(10)) + 15
    with mpmath.workdps(dps):
        guess = (2 * j - 1) * mpmath.pi / 2
        B = mpmath.findroot(lambda y: mp_f(y)[0], guess, verify=False)
        f, df = mp_f(B)
        # Newton distance to the true root: far below e^{-B} 10^{-digits}
        assert abs(f / df) < mpmath.exp(-B) * mpmath.mpf(10) ** (-digits - 5)
    return B, dps


def mp_textbook_shape(B, length: float, x: np.ndarray, dps: int) -> np.ndarray:
    """``d^m/dx^m`` of the textbook shape, m = 0..4, at ``x``: an array of shape (5, len(x)).

    ``u = (cosh kx - cos kx - sigma (sinh kx - sin kx)) / sqrt(l)`` with
    ``sigma = (cosh B + cos B) / (sinh B + sin B)``, ``k = B / l``, differentiated exactly:
    ``d^m cosh = k^m (cosh or sinh)``, ``d^m cos(kx) = k^m cos(kx + m pi/2)``.
    Each row is divided by ``k^m / sqrt(l)`` (the natural scale of the m-th derivative).
    """
    out = np.empty((5, len(x)))
    with mpmath.workdps(dps):
        L = mpmath.mpf(length)
        k = B / L
        sigma = (mpmath.cosh(B) + mpmath.cos(B)) / (mpmath.sinh(B) + mpmath.sin(B))
        for i, xi in enumerate(x):
            kx = k * mpmath.mpf(float(xi))
            ch, sh = mpmath.cosh(kx), mpmath.sinh(kx)
            c, s = mpmath.cos(kx), mpmath.sin(kx)
            cos_m = (c, -s, -c, s, c)
            sin_m = (s, c, -s, -c, s)
            for m in range(5):
                hyp_c = ch if m % 2 == 0 else sh
                hyp_s = sh if m % 2 == 0 else ch
                out[m, i] = float(hyp_c - cos_m[m] - sigma * (hyp_s - sin_m[m]))
    return out


# -- roots ---------------------------------------------------------------------------------


def test_roots_match_classical_table():
    B = Beam(length=1.0, EI=1.0, rho=1.0).roots(5)
    assert np.max(np.abs(B - CLASSICAL_ROOTS)) < 1e-9


@pytest.mark.parametrize("beam", BEAMS, ids=BEAM_IDS)
def test_roots_do_not_depend_on_the_beam(beam):
    assert np.max(np.abs(beam.roots(5) - CLASSICAL_ROOTS)) < 1e-9


def root_residuals_in_ulps(n: int) -> np.ndarray:
    """Newton distance ``|f(B)/f'(B)|`` of each float root, in units of its ulp (mpmath)."""
    B = Beam(length=1.0, EI=1.0, rho=1.0).roots(n)
    out = np.empty(n)
    with mpmath.workdps(50):
        for i, b in enumerate(B):
            f, df = mp_f(mpmath.mpf(float(b)))
            out[i] = float(abs(f / df)) / np.spacing(b)
    return out


def test_roots_residual_of_defining_equation():
    # |f(B)| / |f'(B)| is the distance to the exact root (to first order), so this says
    # every float root is within 2 ulp of the true root of cos B cosh B = -1.
    r = root_residuals_in_ulps(1000)
    assert np.all(r <= 2.0), (np.argmax(r) + 1, r.max())


def test_roots_approach_odd_multiples_of_half_pi_monotonically():
    n = 1000
    B = Beam(length=1.0, EI=1.0, rho=1.0).roots(n)
    ulp = np.spacing(B)
    with mpmath.workdps(50):
        gap = np.array(
            [
                float(abs(mpmath.mpf(float(b)) - (2 * j - 1) * mpmath.pi / 2))
                for j, b in enumerate(B, 1)
            ]
        )
    # Where the gap is resolvable in float64 (it is about 2 e^{-B_j}), it decreases strictly
    # and by the factor e^{-pi} per mode.
    resolved = np.flatnonzero(gap > 4 * ulp)
    assert resolved.size >= 9
    g = gap[resolved]
    assert np.all(np.diff(g) < 0)
    # the ratio from mode 3 on, where the gap is known to better than 1e-3 relative
    accurate = g[(resolved >= 2) & (g > 1e3 * ulp[resolved])]
    assert accurate.size >= 6
    assert np.allclose(accurate[1:] / accurate[:-1], math.exp(-math.pi), rtol=0.01)
    beta = (2 * np.arange(1, n + 1) - 1) * math.pi / 2
    # |sin(delta)| = sech(beta + delta) < 2 e^{-beta - delta}
    assert np.all(gap <= 2.0 * np.exp(-beta + gap) * (1 + 1e-3) + 2 * ulp)
    # Beyond that it is at the rounding level: monotone up to rounding, and -> 0.
    assert np.all(gap[1:] <= gap[:-1] + 2 * ulp[1:])
    assert np.all(gap[resolved[-1] + 3 :] <= 2 * ulp[resolved[-1] + 3 :])


# -- shapes: boundary conditions and the differential equation -----------------------------


@pytest.mark.parametrize("beam", BEAMS, ids=BEAM_IDS)
def test_boundary_conditions(beam):
    L = beam.length
    B = beam.roots(200)
    worst = 0.0
    for j in range(1, 201):
        k = B[j - 1] / L
        scale = [k**m / math.sqrt(L) for m in range(4)]
        bc = [
            beam.mode_shape(j, 0.0, 0) / scale[0],
            beam.mode_shape(j, 0.0, 1) / scale[1],
            beam.mode_shape(j, L, 2) / scale[2],
            beam.mode_shape(j, L, 3) / scale[3],
        ]
        err = max(abs(float(e)) for e in bc)
        worst = max(worst, err / max(1.0, B[j - 1]))
    # rounding of k x ~ B: the error grows like B eps
    assert worst < 20 * EPS


@pytest.mark.parametrize("beam", BEAMS, ids=BEAM_IDS)
def test_fourth_derivative_is_lambda_times_shape(beam):
    L = beam.length
    x = np.linspace(0.0, L, 301)
    lam = beam.eigenvalues(200)
    B = beam.roots(200)
    worst = 0.0
    for j in range(1, 201):
        u0 = beam.mode_shape(j, x, 0)
        u4 = beam.mode_shape(j, x, 4)
        scale = lam[j - 1] / math.sqrt(L)
        worst = max(worst, np.max(np.abs(u4 - lam[j - 1] * u0)) / scale / max(1.0, B[j - 1]))
    assert worst < 20 * EPS


@pytest.mark.parametrize("beam", BEAMS, ids=BEAM_IDS)
def test_derivatives_are_derivatives(beam):
    """u^(m)(b) - u^(m)(a) = int_a^b u^(m+1) on every panel (fundamental theorem of calculus)."""
    L = beam.length
    panels, order = 400, 12
    t, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, L, panels + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[:-1] + edges[1:])
    xq = mid[:, None] + half[:, None] * t[None, :]
    B = beam.roots(200)
    worst = 0.0
    for j in (1, 2, 3, 7, 20, 50, 120, 200):
        k = B[j - 1] / L
        for m in range(4):
            ends = beam.mode_shape(j, edges, m)
            upper = beam.mode_shape(j, xq, m + 1)
            integral = (upper * w[None, :]).sum(axis=1) * half
            err = np.max(np.abs(np.diff(ends) - integral)) / (k**m / math.sqrt(L))
            worst = max(worst, err / max(1.0, B[j - 1]))
    assert worst < 20 * EPS


# -- shapes: orthonormality ----------------------------------------------------------------


@pytest.mark.parametrize("beam", BEAMS, ids=BEAM_IDS)
def test_orthonormal_by_quadrature(beam):
    n = 100
    x, w = gauss_legendre(0.0, beam.length, panels=200, order=16)
    U = beam.shapes(n, x)
    gram = (U * w) @ U.T
    assert np.max(np.abs(gram - np.eye(n))) < 1e-10


# -- shapes: against the textbook formula in multiprecision --------------------------------


def textbook_errors(beam: Beam, j: int, npts: int = 21) -> np.ndarray:
    """Max over x of |hubbeam - textbook| / (k^m / sqrt(l)) for m = 0..4."""
    L = beam.length
    x = np.concatenate([np.linspace(0.0, L, npts), [L * 1e-3, L * 0.5e-1, L * (1 - 1e-3)]])
    B, dps = mp_root(j)
    ref = mp_textbook_shape(B, L, x, dps)
    k = float(B) / L
    errs = np.empty(5)
    for m in range(5):
        got = beam.mode_shape(j, x, m) * math.sqrt(L) / k**m
        errs[m] = np.max(np.abs(got - ref[m]))
    return errs


@pytest.mark.parametrize("j", [1, 10, 50, 200, 1000])
def test_shapes_match_textbook_formula_in_multiprecision(j):
    beam = BEAMS[0]
    errs = textbook_errors(beam, j)
    B = (2 * j - 1) * math.pi / 2
    # float64 rounding of k x ~ B propagates into every term: allow ~ B eps.
    assert np.all(errs < 10 * EPS * max(B, 4.0)), errs


# -- coupling ------------------------------------------------------------------------------


@pytest.mark.parametrize("d", [0.0, 0.04, 0.5, 3.0])
def test_coupling_matches_quadrature_of_its_definition(d):
    beam = Beam(length=0.8, EI=2.0, rho=0.3, offset=d)
    js = [1, 2, 3, 5, 10, 31, 100]
    x, w = gauss_legendre(0.0, beam.length, panels=200, order=16)
    b = beam.coupling(max(js))
    for j in js:
        quad = -np.sum(w * (x + d) * beam.mode_shape(j, x))
        assert abs(quad - b[j - 1]) < 1e-12, (j, quad, b[j - 1])


@pytest.mark.parametrize("d", [0.0, 0.3, 2.0])
def test_parseval(d):
    beam = Beam(length=1.7, EI=1.0, rho=1.0, offset=d)
    n = 1000
    b = beam.coupling(n)
    assert np.all(b < 0)  # never zero for d >= 0
    total = ((beam.length + d) ** 3 - d**3) / 3.0
    partial = np.cumsum(b**2)
    assert np.all(np.diff(partial) > 0)
    remainder = total - partial
    assert np.all(remainder > 0)
    assert np.all(np.diff(remainder) < 0)
    assert remainder[-1] < 1e-3 * total
    # remainder ~ C N^p: b_j ~ 1/j^2 at d = 0 (p = -3), b_j ~ 1/j for d > 0 (p = -1)
    N = np.arange(1, n + 1)
    sel = N >= 50
    slope = np.polyfit(np.log(N[sel]), np.log(remainder[sel]), 1)[0]
    expected = -3.0 if d == 0 else -1.0
    assert abs(slope - expected) < 0.02, slope


# -- frequencies and the reference table (docs/theory.md section 2.4) ------------------------


@pytest.mark.parametrize("beam", [*BEAMS, Beam(length=1.0, EI=1.0, rho=1.0)])
def test_frequencies_definition(beam):
    B = np.array(REFERENCE_ROOTS)
    expected = math.sqrt(beam.EI / beam.rho) * (B / beam.length) ** 2
    assert np.allclose(beam.frequencies(6), expected, rtol=4 * EPS, atol=0)
    assert np.allclose(beam.eigenvalues(6), (B / beam.length) ** 4, rtol=8 * EPS, atol=0)


def test_reference_table():
    for d, ref_b in [(0.0, REFERENCE_B_D0), (0.5, REFERENCE_B_D05)]:
        beam = Beam(length=1.0, EI=1.0, rho=1.0, offset=d)
        assert np.allclose(beam.frequencies(5), REFERENCE_OMEGA, rtol=1e-14, atol=0)
        assert np.allclose(beam.coupling(5), ref_b, rtol=1e-14, atol=0)


@pytest.mark.parametrize("beam", BEAMS, ids=BEAM_IDS)
def test_root_curvature_positive_and_tip_amplitude(beam):
    n = 1000
    L = beam.length
    B = beam.roots(n)
    k = B / L
    curv = np.array([beam.mode_shape(j, 0.0, 2) for j in range(1, n + 1)])
    tip = np.array([beam.mode_shape(j, L) for j in range(1, n + 1)])
    assert np.all(curv > 0)
    # textbook formula at x = 0: u'' = k^2 (cosh 0 + cos 0) / sqrt(l) = 2 k^2 / sqrt(l)
    assert np.allclose(curv, 2 * k**2 / math.sqrt(L), rtol=10 * EPS, atol=0)
    assert np.max(np.abs(np.abs(tip) * math.sqrt(L) - 2.0)) < 20 * EPS * np.max(B)
    # sign of the tip: (-1)^(j+1) (textbook formula in mpmath for the first modes)
    for j in range(1, 8):
        Bj, dps = mp_root(j, digits=20)
        ref = mp_textbook_shape(Bj, L, np.array([L]), dps)[0, 0]
        assert np.sign(tip[j - 1]) == np.sign(ref) == (-1) ** (j + 1)


@pytest.mark.parametrize("beam", BEAMS, ids=BEAM_IDS)
def test_modes_fields_match_definitions(beam):
    n = 30
    L = beam.length
    md = beam.modes(n)
    assert md.n == n
    assert md.beam is beam
    B = md.roots
    assert np.max(np.abs(B[:6] - REFERENCE_ROOTS)) < 4 * EPS * 20
    assert np.allclose(md.wavenumbers, B / L, rtol=2 * EPS, atol=0)
    assert np.allclose(md.eigenvalues, (B / L) ** 4, rtol=8 * EPS, atol=0)
    assert np.allclose(
        md.frequencies, math.sqrt(beam.EI / beam.rho) * (B / L) ** 2, rtol=4 * EPS, atol=0
    )
    assert np.allclose(md.frequencies_hz, md.frequencies / (2 * math.pi), rtol=2 * EPS, atol=0)
    assert np.allclose(md.root_curvature, 2 * (B / L) ** 2 / math.sqrt(L), rtol=4 * EPS, atol=0)
    assert np.allclose(np.abs(md.tip), 2 / math.sqrt(L), rtol=1e-13, atol=0)
    assert np.array_equal(np.sign(md.tip), (-1.0) ** np.arange(n))
    # sigma = (cosh B + cos B) / (sinh B + sin B), at 50 digits
    for j in (1, 2, 5, 12, 30):
        Bj, dps = mp_root(j)
        with mpmath.workdps(dps):
            sigma = (mpmath.cosh(Bj) + mpmath.cos(Bj)) / (mpmath.sinh(Bj) + mpmath.sin(Bj))
        assert abs(md.sigma[j - 1] - float(sigma)) < 4 * EPS
    # coupling against quadrature of -int (x + d) u_j
    x, w = gauss_legendre(0.0, L, panels=60, order=16)
    U = beam.shapes(n, x)
    quad = -(U * (w * (x + beam.offset))).sum(axis=1)
    assert np.max(np.abs(md.coupling - quad)) < 1e-12 * max(1.0, L**1.5)


# -- property tests: scaling laws ----------------------------------------------------------

lengths = st.floats(min_value=0.05, max_value=20.0)
stiffness = st.floats(min_value=1e-3, max_value=1e6)
densities = st.floats(min_value=1e-3, max_value=1e3)


@settings(max_examples=60, deadline=None)
@given(length=lengths, EI=stiffness, rho=densities, d=st.floats(min_value=0.0, max_value=5.0))
def test_frequencies_scale_with_wave_speed_over_length_squared(length, EI, rho, d):
    beam = Beam(length=length, EI=EI, rho=rho, offset=d)
    scaled = beam.frequencies(5) * length**2 / math.sqrt(EI / rho)
    assert np.allclose(scaled, REFERENCE_OMEGA, rtol=1e-13, atol=0)


@settings(max_examples=60, deadline=None)
@given(length=lengths, EI=stiffness, rho=densities)
def test_coupling_scales_with_length_to_three_halves(length, EI, rho):
    beam = Beam(length=length, EI=EI, rho=rho)
    assert np.allclose(beam.coupling(5) / length**1.5, REFERENCE_B_D0, rtol=1e-13, atol=0)
    # with the offset scaled too: b_j(l, d = l/2) = l^{3/2} b_j(1, 1/2)
    half = Beam(length=length, EI=EI, rho=rho, offset=0.5 * length)
    assert np.allclose(half.coupling(5) / length**1.5, REFERENCE_B_D05, rtol=1e-13, atol=0)


@settings(max_examples=30, deadline=None)
@given(length=lengths, j=st.integers(min_value=1, max_value=300), u=st.floats(0.0, 1.0))
def test_shape_at_random_points_of_random_beams(length, j, u):
    # u_j(x; l) = u_j(x / l; 1) / sqrt(l), checked through the scale-free quantity
    # sqrt(l) u_j(s l) which must satisfy u'''' = lambda u and the boundary values.
    beam = Beam(length=length, EI=1.0, rho=1.0)
    x = u * length
    k = float(beam.roots(j)[-1]) / length
    u0 = float(beam.mode_shape(j, x)) * math.sqrt(length)
    u4 = float(beam.mode_shape(j, x, 4)) * math.sqrt(length) / k**4
    assert abs(u4 - u0) < 20 * EPS * max(1.0, k * length)
    assert abs(u0) <= 2.0 + 1e-12 + 20 * EPS * k * length


# -- validation ----------------------------------------------------------------------------

GOOD = {"length": 1.0, "EI": 1.0, "rho": 1.0}
NONPOSITIVE = [0.0, -1.0, math.nan, math.inf, -math.inf, "1.0", None, True, 1j]


@pytest.mark.parametrize("name", ["length", "EI", "rho"])
@pytest.mark.parametrize("bad", NONPOSITIVE, ids=repr)
def test_beam_rejects_bad_positive_parameter(name, bad):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        Beam(**{**GOOD, name: bad})


@pytest.mark.parametrize("bad", [-1.0, -1e-300, math.nan, math.inf, "0", True], ids=repr)
def test_beam_rejects_bad_offset(bad):
    with pytest.raises(ValueError, match=r"\boffset\b"):
        Beam(**GOOD, offset=bad)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "0.1"], ids=repr)
def test_beam_rejects_bad_hub_inertia(bad):
    with pytest.raises(ValueError, match=r"\bhub_inertia\b"):
        Beam(**GOOD, hub_inertia=bad)


@pytest.mark.parametrize("bad", ["", "   ", None, 3], ids=repr)
def test_beam_rejects_bad_name(bad):
    with pytest.raises(ValueError, match=r"\bname\b"):
        Beam(**GOOD, name=bad)


def test_beam_accepts_edge_values():
    beam = Beam(length=1, EI=2, rho=3, offset=0, hub_inertia=None)
    assert beam.offset == 0.0 and beam.hub_inertia is None and beam.total_inertia is None
    assert isinstance(beam.length, float)


MATERIAL = {"length": 1.0, "E": 69e9, "density": 2700.0, "width": 0.05, "thickness": 0.004}


@pytest.mark.parametrize("name", ["E", "density", "width", "thickness", "length"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf], ids=repr)
def test_from_material_rejects_bad_parameter(name, bad):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        Beam.from_material(**{**MATERIAL, name: bad})


BAD_COUNTS = [0, -1, 2.5, True, 10**9, "3", None, np.float64(3.0)]


@pytest.mark.parametrize("method", ["roots", "eigenvalues", "frequencies", "coupling", "modes"])
@pytest.mark.parametrize("n", BAD_COUNTS, ids=repr)
def test_mode_count_validated(method, n):
    beam = Beam(**GOOD)
    with pytest.raises(ValueError, match=r"\bn\b"):
        getattr(beam, method)(n)


@pytest.mark.parametrize("n", BAD_COUNTS, ids=repr)
def test_shapes_count_validated(n):
    with pytest.raises(ValueError, match=r"\bn\b"):
        Beam(**GOOD).shapes(n, [0.5])


def test_mode_count_accepts_numpy_integers():
    beam = Beam(**GOOD)
    assert beam.roots(np.int64(3)).shape == (3,)


@pytest.mark.parametrize("j", [0, -1, 2.5, True, 10**9], ids=repr)
def test_mode_shape_rejects_bad_j(j):
    with pytest.raises(ValueError, match=r"\bj\b"):
        Beam(**GOOD).mode_shape(j, 0.5)


@pytest.mark.parametrize("m", [5, -1, 1.0, True], ids=repr)
def test_mode_shape_rejects_bad_derivative(m):
    with pytest.raises(ValueError, match=r"\bderivative\b"):
        Beam(**GOOD).mode_shape(1, 0.5, derivative=m)


@pytest.mark.parametrize(
    "x", [-0.1, -1e-9, 2.5 * (1 + 1e-9), 3.0, [0.0, 1.0, 2.6], math.nan, [0.5, math.nan], math.inf]
)
def test_mode_shape_rejects_bad_x(x):
    beam = Beam(length=2.5, EI=1.0, rho=1.0)
    with pytest.raises(ValueError, match=r"\bx\b"):
        beam.mode_shape(1, x)


def test_mode_shape_keeps_the_shape_of_x():
    beam = Beam(length=2.5, EI=1.0, rho=1.0)
    x = np.linspace(0, 2.5, 12).reshape(3, 4)
    assert beam.mode_shape(3, x).shape == (3, 4)
    assert beam.shapes(4, x).shape == (4, 3, 4)
    assert np.ndim(beam.mode_shape(3, 1.0)) == 0


# -- the default beam ----------------------------------------------------------------------


def test_lab_arm():
    arm = lab_arm()
    assert hubbeam.lab_arm().length == 1.0
    assert arm.EI == pytest.approx(69e9 * 0.05 * 0.004**3 / 12, rel=1e-15)
    assert arm.rho == pytest.approx(2700 * 0.05 * 0.004, rel=1e-15)
    assert arm.offset == 0.04
    assert arm.hub_inertia == 0.1
    assert arm.length == 1.0
    # the documented figures: EI = 18.4 N m^2, rho = 0.54 kg/m, first mode about 3.3 Hz
    assert arm.EI == pytest.approx(18.4, rel=1e-3)
    assert arm.rho == pytest.approx(0.54, rel=1e-12)
    f1 = math.sqrt(arm.EI / arm.rho) * CLASSICAL_ROOTS[0] ** 2 / (2 * math.pi)
    assert arm.modes(1).frequencies_hz[0] == pytest.approx(f1, rel=1e-9)
    assert 3.2 < f1 < 3.4
    assert arm.total_inertia == pytest.approx(0.1 + arm.rho * (1.04**3 - 0.04**3) / 3, rel=1e-15)


def test_shapes_reject_positions_outside_the_beam():
    beam = Beam(length=2.0, EI=1.0, rho=1.0)
    with pytest.raises(ValueError, match="x must lie"):
        beam.shapes(3, [0.0, 2.5])
    with pytest.raises(ValueError, match="x"):
        beam.shapes(3, [np.nan])


@pytest.mark.parametrize("length", [1e-110, 1e-150, 1e-200])
def test_lengths_whose_mass_underflows_are_refused_naming_length(length):
    # rho length^3 underflows to zero below l ~ 1e-108: the tip ratios would divide by it
    with pytest.raises(ValueError, match=r"length=.*below float64's normal range"):
        Beam(length=length, EI=18.4, rho=0.54, offset=0.04, hub_inertia=0.1)
    with pytest.raises(ValueError, match="length"):
        Beam(length=length, EI=18.4, rho=0.54, tip_mass=0.1)


@pytest.mark.parametrize("length", [1e-80, 1e100])
def test_modes_whose_eigenvalues_leave_float64_are_refused_naming_length(length):
    import warnings

    beam = Beam(length=length, EI=1e-100, rho=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way to the error
        with pytest.raises(ValueError, match=r"length=.*eigenvalues"):
            beam.modes(3)
