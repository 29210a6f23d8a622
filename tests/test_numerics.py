"""Shared numerical helpers (hubbeam.numerics), each checked against its definition."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from hubbeam.numerics import (
    flat_ratios,
    free_motion,
    gauss_legendre,
    panel_edges,
    peak_abs,
    working_precision,
)


def test_gauss_legendre_is_exact_to_degree_2n_minus_1():
    edges = np.array([0.0, 0.3, 1.0, 2.5])
    x, w = gauss_legendre(edges, 5)
    assert x.shape == w.shape == (3, 5)
    for k in range(10):
        assert math.isclose(float(np.sum(w * x**k)), 2.5 ** (k + 1) / (k + 1), rel_tol=1e-14)
    assert not math.isclose(float(np.sum(w * x**10)), 2.5**11 / 11, rel_tol=1e-14)


def test_panel_edges_respect_break_points_and_width():
    e = panel_edges(0.0, 1.0, 0.3, breakpoints=[0.5, -1.0, 2.0, 0.5])
    assert e[0] == 0.0 and e[-1] == 1.0 and 0.5 in e
    assert np.all(np.diff(e) <= 0.3 + 1e-15) and np.all(np.diff(e) > 0)
    assert panel_edges(0.0, 1.0, 10.0, minimum=4).size == 5


def test_peak_abs_refines_every_near_maximum_of_an_equiripple_function():
    """Sixty crests of nearly equal height (a least-peak plan is equiripple), sampled at
    about 7 points a period: the highest crest (1% up, at t = 0.4) is sampled at 0.95,
    below sixteen others; every maximum within 10% of the largest sample is refined, so it
    is found (the top sixteen alone gave 1.0)."""
    w = 2 * np.pi * 60

    def f(t):
        t = np.asarray(t, dtype=float)
        return (1 + 0.01 * np.exp(-(((t - 0.4) / 0.004) ** 2))) * np.cos(w * t)

    dense = np.max(np.abs(f(np.linspace(0.0, 1.0, 2_000_001))))
    assert dense == pytest.approx(1.01, abs=1e-9)
    assert peak_abs(f, np.linspace(0.0, 1.0, 440)) == pytest.approx(dense, rel=1e-9)


def test_peak_abs_finds_a_narrow_peak_between_samples():
    def f(t):
        return np.exp(-(((t - 0.123456) / 0.01) ** 2)) * 3.0

    assert abs(peak_abs(f, np.linspace(0, 1, 201)) - 3.0) < 1e-10
    assert peak_abs(lambda t: -2.0 + 0 * t, np.linspace(0, 1, 5)) == 2.0


def test_free_motion_solves_the_free_system():
    from scipy.linalg import expm

    from hubbeam import HubBeam

    model = HubBeam.from_modal([2.0, 5.0], [-0.5, -0.1])
    x0 = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    t = np.array([[0.0, 0.7], [1.9, -0.4]])
    x = free_motion(model.omega, x0, 0.5, t)
    for idx in np.ndindex(t.shape):
        ref = expm(model.A * (t[idx] - 0.5)) @ x0
        np.testing.assert_allclose(x[(slice(None), *idx)], ref, atol=1e-14)


def test_flat_ratios_solve_lemma_1_exactly():
    # h = (1, 0, chat_1, 0, ...) must satisfy h A^k b = 0 for k = 0..2N: with z_j =
    # b_j omega_j chat_j, the odd conditions are sum_j (-omega_j^2)^m z_j = -[m = 0]
    omega = [Fraction(3), Fraction(7, 2), Fraction(11)]
    b = [Fraction(-1, 2), Fraction(-1, 5), Fraction(-1, 9)]
    chat = flat_ratios(omega, b)
    for m in range(len(omega)):
        s = sum((-(w**2)) ** m * bj * w * c for w, bj, c in zip(omega, b, chat, strict=True))
        assert s == (-1 if m == 0 else 0)


def test_working_precision_restores_the_context():
    flint = pytest.importorskip("flint")
    before = flint.ctx.prec
    with pytest.raises(RuntimeError), working_precision(300):
        assert flint.ctx.prec == 300
        raise RuntimeError
    assert flint.ctx.prec == before
