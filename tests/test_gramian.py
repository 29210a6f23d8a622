"""The minimum-energy (Gramian) baseline reaches its own claim: checked against definitions."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.linalg

from hubbeam.beam import Beam, lab_arm
from hubbeam.gramian import (
    MinimumEnergyControl,
    gramian_closed_form,
    gramian_van_loan,
    minimum_energy,
)
from hubbeam.model import HubBeam
from hubbeam.simulate import simulate

BEAM = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5)


def _definition(model: HubBeam, T: float) -> np.ndarray:
    """``int_0^T e^{As} b b^T e^{A^T s} ds`` by composite Gauss-Legendre and expm per node."""
    g, w = np.polynomial.legendre.leggauss(16)
    panels = 32
    edges = np.linspace(0.0, T, panels + 1)
    A, b = model.A, model.b_vector
    W = np.zeros((model.n_states, model.n_states))
    for lo, hi in itertools.pairwise(edges):
        for gi, wi in zip(g, w, strict=True):
            s = 0.5 * (lo + hi) + 0.5 * (hi - lo) * gi
            f = scipy.linalg.expm(A * s) @ b
            W += 0.5 * (hi - lo) * wi * np.outer(f, f)
    return W


@pytest.mark.parametrize("n", [1, 2, 3])
def test_closed_form_gramian_matches_definition(n):
    model = HubBeam(BEAM, n)
    W = gramian_closed_form(model, 1.3)
    ref = _definition(model, 1.3)
    assert np.max(np.abs(W - ref)) <= 1e-12 * np.max(np.abs(ref))


@pytest.mark.parametrize(("beam", "T"), [(BEAM, 1.0), (lab_arm(), 2.0), (Beam(1, 1, 1), 0.7)])
@pytest.mark.parametrize("n", [1, 4, 10])
def test_van_loan_equals_closed_form(beam, T, n):
    model = HubBeam(beam, n)
    W_vl, Phi = gramian_van_loan(model, T)
    W_cf = gramian_closed_form(model, T)
    assert np.max(np.abs(W_vl - W_cf)) <= 1e-12 * np.max(np.abs(W_cf))
    assert np.allclose(Phi, scipy.linalg.expm(model.A * T), rtol=0, atol=1e-12)


def _random_pair(model: HubBeam, rng) -> tuple[np.ndarray, np.ndarray]:
    n = model.n_states
    scale = np.ones(n)
    scale[2:] = 0.01
    return rng.normal(size=n) * scale, rng.normal(size=n) * scale


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("precision", ["auto", "float64", "exact", 192])
def test_terminal_error_by_simulation(n, precision):
    model = HubBeam(BEAM, n)
    rng = np.random.default_rng(10 + n)
    x0, x1 = _random_pair(model, rng)
    t0, t1 = 0.3, 1.3
    ctrl = minimum_energy(model, x0, x1, t0, t1, precision=precision)
    sim = simulate(model, ctrl.control, x0, (t0, t1))
    err = np.linalg.norm(sim.x_final - x1) / max(np.linalg.norm(x0), np.linalg.norm(x1))
    assert err <= 1e-8
    assert ctrl.terminal_error <= 1e-8
    if precision == "exact":
        assert ctrl.precision.startswith("arb")
    elif precision == 192:
        assert ctrl.precision == "arb192"
    elif precision == "float64":
        assert ctrl.precision == "float64"


def test_rest_to_rest_lab_arm_and_energy():
    model = HubBeam(lab_arm(), 5)
    x0 = np.zeros(model.n_states)
    x1 = model.state(theta=np.pi / 2)
    ctrl = minimum_energy(model, x0, x1, 0.0, 2.0)
    sim = simulate(model, ctrl.control, x0, (0.0, 2.0))
    assert np.linalg.norm(sim.x_final - x1) <= 1e-9 * np.linalg.norm(x1)
    # energy: the closed form mu^T G mu against quadrature of v^2
    g, w = np.polynomial.legendre.leggauss(40)
    edges = np.linspace(0.0, 2.0, 401)
    lo, hi = edges[:-1, None], edges[1:, None]
    nodes = 0.5 * (lo + hi) + 0.5 * (hi - lo) * g
    quad = float(np.sum(0.5 * (hi - lo) * w * ctrl.control(nodes) ** 2))
    assert ctrl.control_energy == pytest.approx(quad, rel=1e-10)
    dense = ctrl.control(np.linspace(0.0, 2.0, 20001))
    assert ctrl.peak_control >= np.max(np.abs(dense)) * (1 - 1e-12)
    assert ctrl.peak_control <= np.max(np.abs(dense)) * (1 + 1e-4)


def test_control_is_the_definition():
    """``v(t) = b^T e^{A^T (t1 - t)} lambda`` with ``W lambda = x1 - e^{AT} x0``."""
    model = HubBeam(BEAM, 3)
    rng = np.random.default_rng(3)
    x0, x1 = _random_pair(model, rng)
    t0, t1 = -0.5, 0.8
    ctrl = minimum_energy(model, x0, x1, t0, t1)
    A, b = model.A, model.b_vector
    W = _definition(model, t1 - t0)
    lam = np.linalg.solve(W, x1 - scipy.linalg.expm(A * (t1 - t0)) @ x0)
    ts = np.linspace(t0, t1, 7)
    ref = [b @ scipy.linalg.expm(A.T * (t1 - t)) @ lam for t in ts]
    assert np.allclose(ctrl.control(ts), ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))
    assert np.all(ctrl.control(np.array([t0 - 1.0, t1 + 1.0])) == 0.0)


def test_minimum_energy_is_minimal():
    """Any other control with the same boundary data costs more: v + u for u orthogonal."""
    model = HubBeam(BEAM, 2)
    x0 = np.zeros(model.n_states)
    x1 = model.state(theta=1.0)
    ctrl = minimum_energy(model, x0, x1, 0.0, 1.0)
    from hubbeam.steer import rest_to_rest

    other = rest_to_rest(model, 1.0, 1.0)
    assert other.control_energy > ctrl.control_energy


def test_auto_switches_to_multiprecision_when_float64_is_inaccurate():
    # a short maneuver of a clamped (d = 0) beam: the float64 Van Loan solve loses ~1e-5
    model = HubBeam(Beam(1.0, 1.0, 1.0), 6)
    x0 = np.zeros(model.n_states)
    x1 = model.state(theta=1.0)
    f64 = minimum_energy(model, x0, x1, 0.0, 0.2, precision="float64")
    auto = minimum_energy(model, x0, x1, 0.0, 0.2, rtol=1e-6)
    assert f64.terminal_error > 1e-6
    assert auto.precision.startswith("arb")
    assert auto.terminal_error < f64.terminal_error
    sim = simulate(model, auto.control, x0, (0.0, 0.2))
    sim64 = simulate(model, f64.control, x0, (0.0, 0.2))
    assert np.linalg.norm(sim.x_final - x1) < np.linalg.norm(sim64.x_final - x1)


def test_result_is_frozen():
    model = HubBeam(BEAM, 1)
    ctrl = minimum_energy(model, np.zeros(4), model.state(theta=1.0), 0.0, 1.0)
    assert isinstance(ctrl, MinimumEnergyControl)
    with pytest.raises(AttributeError):
        ctrl.t0 = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        ctrl.coefficients[0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"x0": np.zeros(3)}, "x0"),
        ({"x1": [np.nan, 0, 0, 0]}, "x1"),
        ({"t1": 0.0}, "t1"),
        ({"precision": "double"}, "precision"),
        ({"rtol": 2.0}, "rtol"),
    ],
)
def test_bad_input(kwargs, word):
    model = HubBeam(BEAM, 1)
    args = {"x0": np.zeros(4), "x1": model.state(theta=1.0), "t0": 0.0, "t1": 1.0}
    args.update(kwargs)
    precision = args.pop("precision", "auto")
    rtol = args.pop("rtol", 1e-9)
    with pytest.raises(ValueError, match=word):
        minimum_energy(model, precision=precision, rtol=rtol, **args)
    with pytest.raises(ValueError, match="T"):
        gramian_van_loan(model, -1.0)
    with pytest.raises(TypeError, match="model"):
        gramian_closed_form("beam", 1.0)


def test_deprecated_precision_spelling_still_works():
    model = HubBeam(BEAM, 2)
    x0, x1 = _random_pair(model, np.random.default_rng(3))
    with pytest.warns(DeprecationWarning, match="'exact'"):
        ctrl = minimum_energy(model, x0, x1, 0.0, 1.0, precision="multiprecision")
    assert ctrl.precision.startswith("arb")


def test_absurd_horizon_is_refused_before_lapack():
    # t1 = 1e300 once reached LAPACK ("SVD did not converge", DLASCL noise on stderr)
    model = HubBeam(lab_arm(), 3)
    x0, x1 = np.zeros(8), np.r_[1.0, np.zeros(7)]
    for t1 in (1e300, 1e20):
        with pytest.raises(ValueError, match="t1 - t0"):
            minimum_energy(model, x0, x1, 0.0, t1)
    # a slow beam whose Van Loan exponential is not finite well inside the phase limit:
    # "float64" says so, "auto" goes on to ball arithmetic
    slow = HubBeam(Beam(length=100.0, EI=1.0, rho=1.0), 1)
    y0, y1 = np.zeros(4), slow.state(theta=1.0)
    with pytest.raises(ValueError, match="t1 - t0"):
        minimum_energy(slow, y0, y1, 0.0, 1e13, precision="float64")
    assert minimum_energy(slow, y0, y1, 0.0, 1e13).precision.startswith("arb")
