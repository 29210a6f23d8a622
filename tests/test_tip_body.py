"""Tests of the tip body (payload) in hubbeam.beam and hubbeam.model.

References are independent of the code under test:

* the frequencies: the roots of the exact 4 x 4 boundary determinant of the general
  solution ``C1 cosh X + C2 sinh X + C3 cos X + C4 sin X`` (clamped root, tip-body tip),
  bracketed on mpmath's own grid and refined by ``findroot`` in mpmath at 30+ digits;
* the shapes: orthonormality in ``int u_j u_k dx + (M_t u_j(l) u_k(l) + J_t u_j'(l)
  u_k'(l)) / rho`` and ``b_j = -(int (x + d) u_j dx + ...)``, both by composite
  Gauss-Legendre quadrature written here;
* the classical first root 1.24792 for a tip mass equal to the beam mass;
* the static cantilever (Euler-Bernoulli) under the rigid-rotation inertia load, written
  here as a double quadrature of the bending moment, for the mode-acceleration constants.
"""

from __future__ import annotations

import dataclasses
import math

import mpmath as mp
import numpy as np
import pytest

from hubbeam import Beam
from hubbeam.model import HubBeam


def _determinant(B, mu, kappa):
    """The boundary determinant for l = rho = EI = 1 (X derivatives), scaled by sech^2."""
    ch, sh, c, s = mp.cosh(B), mp.sinh(B), mp.cos(B), mp.sin(B)
    u = [ch, sh, c, s]
    u1 = [sh, ch, -s, c]
    u2 = [ch, sh, -c, -s]
    u3 = [sh, ch, s, -c]
    rows = [
        [1, 0, 1, 0],
        [0, 1, 0, 1],
        [u2[i] - kappa * B**3 * u1[i] for i in range(4)],
        [u3[i] + mu * B * u[i] for i in range(4)],
    ]
    return mp.det(mp.matrix(rows)) / ch**2


def _reference_roots(mu, kappa, n):
    """The first n roots of the determinant, from mpmath's own sign changes."""
    mp.mp.dps = 40
    mu, kappa = mp.mpf(mu), mp.mpf(kappa)
    step = mp.mpf(1) / 50
    roots, b = [], mp.mpf(1) / 1000
    f_prev = _determinant(b, mu, kappa)
    while len(roots) < n:
        c = b + step
        f = _determinant(c, mu, kappa)
        if f_prev * f < 0:
            roots.append(
                mp.findroot(lambda x: _determinant(x, mu, kappa), (b, c), solver="anderson")
            )
        b, f_prev = c, f
    return np.array([float(r) for r in roots]), roots


TIP_CASES = [(0.0, 0.0), (0.1, 0.0), (1.0, 0.0), (10.0, 0.0), (0.0, 0.05), (1.0, 0.1)]


@pytest.mark.parametrize(("mu", "kappa"), TIP_CASES)
def test_frequencies_against_exact_determinant(mu, kappa):
    beam = Beam(length=1.0, EI=1.0, rho=1.0, tip_mass=mu, tip_inertia=kappa)
    ours = beam.roots(12)
    _, ref = _reference_roots(mu, kappa, 12)
    rel = max(abs((mp.mpf(float(a)) - r) / r) for a, r in zip(ours, ref, strict=True))
    assert rel <= 1e-10
    # frequencies: omega = c (B/l)^2 with c = 1
    omega = beam.frequencies(12)
    assert np.allclose(omega, np.array([float(r) ** 2 for r in ref]), rtol=1e-10, atol=0)


def test_classical_first_root_for_equal_tip_mass():
    assert Beam(length=1, EI=1, rho=1, tip_mass=1.0).roots(1)[0] == pytest.approx(
        1.24792, abs=1e-5
    )


@pytest.mark.parametrize("n", [200, 1000])
def test_high_roots_against_determinant(n):
    """Float64-stable to mode 1000: the last root is a root of the exact determinant."""
    beam = Beam(length=1.0, EI=1.0, rho=1.0, tip_mass=0.5, tip_inertia=0.02)
    B = float(beam.roots(n)[-1])
    mp.mp.dps = 30 + int(B / 2)
    ref = mp.findroot(lambda x: _determinant(x, mp.mpf(0.5), mp.mpf(0.02)), mp.mpf(B))
    assert abs((B - ref) / ref) <= 1e-14
    # and it is the n-th: a tip body lowers each root, but not below the limit of an
    # immovable tip (clamped-clamped, (n - 3/2) pi asymptotically, two roots lower)
    free = Beam(length=1.0, EI=1.0, rho=1.0).roots(n)[-1]
    assert (n - 2) * math.pi < B < free


def _rule(length, panels=4000):
    g, w = np.polynomial.legendre.leggauss(16)
    e = np.linspace(0.0, length, panels + 1)
    half, mid = 0.5 * np.diff(e), 0.5 * (e[:-1] + e[1:])
    return (mid[:, None] + half[:, None] * g).ravel(), (half[:, None] * w).ravel()


@pytest.mark.parametrize(
    ("mu", "kappa", "d"),
    [(0.1, 0.0, 0.3), (1.0, 0.0, 0.0), (10.0, 0.0, 0.5), (0.0, 0.05, 0.2), (1.0, 0.1, 0.2)],
)
def test_shapes_orthonormal_in_tip_inner_product(mu, kappa, d):
    l, rho, EI = 1.3, 0.7, 2.0
    beam = Beam(
        length=l, EI=EI, rho=rho, offset=d, tip_mass=mu * rho * l, tip_inertia=kappa * rho * l**3
    )
    modes = beam.modes(1000)
    idx = np.r_[0:25, 995:1000]
    x, w = _rule(l)
    U = np.stack([beam.mode_shape(j + 1, x) for j in idx])
    tip = np.array([beam.mode_shape(j + 1, [l])[0] for j in idx])
    slope = np.array([beam.mode_shape(j + 1, [l], 1)[0] for j in idx])
    gram = (U * w) @ U.T + (
        beam.tip_mass * np.outer(tip, tip) + beam.tip_inertia * np.outer(slope, slope)
    ) / rho
    err = np.abs(gram - np.eye(idx.size))
    assert np.max(err[:25, :25]) < 1e-12  # modes 1..25
    # modes 996..1000: the tip slope of a tip-inertia mode cancels to 1/(kappa B^3)
    assert np.max(err) < 1e-9
    # b_j = -(int (x + d) u_j + (M_t (l + d) u_j(l) + J_t u_j'(l)) / rho) by quadrature
    bq = -((U * w) @ (x + d) + (beam.tip_mass * (l + d) * tip + beam.tip_inertia * slope) / rho)
    assert np.allclose(modes.coupling[idx[:25]], bq[:25], rtol=1e-9, atol=0)
    # modes 996..1000: the quadrature (not the closed form) loses digits to the tip slope
    assert np.allclose(modes.coupling[idx], bq, rtol=1e-5, atol=0)
    # the stored tip value, tip slope and root curvature are those of the shapes
    assert np.allclose(modes.tip[idx], tip, rtol=1e-12, atol=1e-12)
    curv = np.array([beam.mode_shape(j + 1, [0.0], 2)[0] for j in idx])
    assert np.allclose(modes.root_curvature[idx], curv, rtol=1e-12)
    assert np.all(curv > 0)
    # the tip conditions of the shapes themselves: u'' = (J_t/rho) k^4 u', u''' = -(M_t/rho) k^4 u
    k4 = modes.eigenvalues[idx]
    u2 = np.array([beam.mode_shape(j + 1, [l], 2)[0] for j in idx])
    u3 = np.array([beam.mode_shape(j + 1, [l], 3)[0] for j in idx])
    scale2 = np.abs(k4 * beam.tip_inertia / rho * slope) + np.abs(curv)
    scale3 = np.abs(k4 * beam.tip_mass / rho * tip) + np.abs(curv) * np.sqrt(k4) ** 0.5
    # rounding: the tip value and slope come out of O(1) terms that cancel to 1/(mu B) and
    # 1/(kappa B^3), so allow eps-level errors amplified by those factors
    B = modes.roots[idx]
    amp = 1e-12 * (1.0 + mu * B + kappa * B**3)
    assert np.all(np.abs(u2 - beam.tip_inertia / rho * k4 * slope) <= amp * scale2)
    assert np.all(np.abs(u3 + beam.tip_mass / rho * k4 * tip) <= amp * scale3)


def test_rigid_inertia_and_parseval_with_tip_body():
    beam = Beam(
        length=1.0, EI=3.0, rho=0.5, offset=0.1, hub_inertia=0.2, tip_mass=0.3, tip_inertia=0.01
    )
    J = 0.2 + 0.5 * ((1.1**3 - 0.1**3) / 3) + 0.3 * 1.1**2 + 0.01
    assert beam.total_inertia == pytest.approx(J, rel=1e-14)
    m = HubBeam(beam, 3000)
    # Parseval in the tip inner product: sum b_j^2 -> int (x+d)^2 + (M_t (l+d)^2 + J_t)/rho
    assert np.sum(m.b**2) == pytest.approx(beam.rigid_second_moment, rel=1e-4)
    assert m.rigid_inertia == pytest.approx(0.2, rel=2e-3)


def _static_solution(beam, npts=20001):
    """Static cantilever under the inertia load of a unit hub acceleration (quadrature)."""
    l, d, rho = beam.length, beam.offset, beam.rho
    x = np.linspace(0.0, l, npts)
    # shear V(x) = M_t (l + d) + rho int_x^l (s + d) ds ; M(x) = -J_t - int_x^l V
    V = beam.tip_mass * (l + d) + rho * ((l * l - x * x) / 2 + d * (l - x))
    from scipy.integrate import cumulative_trapezoid

    cum = cumulative_trapezoid(V, x, initial=0.0)
    intV = cum[-1] - cum  # int_x^l V ds
    M = -beam.tip_inertia - intV
    curv = M / beam.EI
    slope = cumulative_trapezoid(curv, x, initial=0.0)
    defl = cumulative_trapezoid(slope, x, initial=0.0)
    return curv[0], defl[-1]


@pytest.mark.parametrize(("mt", "jt"), [(0.0, 0.0), (0.2, 0.0), (0.1, 0.003)])
def test_static_constants(mt, jt):
    beam = Beam(length=0.8, EI=2.0, rho=0.6, offset=0.05, tip_mass=mt, tip_inertia=jt)
    curv0, tip = _static_solution(beam)
    assert beam.root_moment_static == pytest.approx(curv0, rel=1e-6)
    assert beam.tip_deflection_static == pytest.approx(tip, rel=1e-6)
    # and the modal series of the same static deflection converges to them
    m = beam.modes(3000)
    w2 = m.frequencies**2
    assert np.sum(m.coupling * m.root_curvature / w2) == pytest.approx(curv0, rel=1e-3)
    assert np.sum(m.coupling * m.tip / w2) == pytest.approx(tip, rel=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"tip_mass": -0.1}, "tip_mass"),
        ({"tip_inertia": -1e-3}, "tip_inertia"),
        ({"tip_mass": float("nan")}, "tip_mass"),
        ({"tip_inertia": float("inf")}, "tip_inertia"),
    ],
)
def test_bad_tip_body(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Beam(length=1.0, EI=1.0, rho=1.0, **kwargs)


def test_payload_moves_the_lab_arm():
    """The lab arm with a 0.1 kg payload (the example of docs and examples/), and the issue's
    figure: a tip mass of 10% of the beam's moves the first frequency by -15.6%."""
    from hubbeam import lab_arm

    bare = lab_arm()
    loaded = dataclasses.replace(lab_arm(), tip_mass=0.1)
    ratio = loaded.frequencies(1)[0] / bare.frequencies(1)[0]
    # independent: the exact determinant at mu = 0.1 / 0.54
    _, ref = _reference_roots(0.1 / 0.54, 0.0, 1)
    assert ratio == pytest.approx((float(ref[0]) / 1.8751040687119612) ** 2, rel=1e-10)
    assert ratio == pytest.approx(0.7558, abs=1e-4)
    tenth = dataclasses.replace(bare, tip_mass=0.1 * bare.mass)
    assert tenth.frequencies(1)[0] / bare.frequencies(1)[0] == pytest.approx(1 - 0.156, abs=1e-3)
