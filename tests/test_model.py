"""The linear hub-beam model (2.1): structure, conversions, projection and the hub torque."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hubbeam import Beam
from hubbeam.beam import lab_arm
from hubbeam.errors import UncontrollableError
from hubbeam.model import HubBeam

BEAM = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5)
HEAVY = Beam(length=1.7, EI=3.2, rho=2.5, offset=0.3, hub_inertia=0.8)


def gauss(length: float, panels: int = 400, order: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss-Legendre nodes and weights on [0, length] (independent of model.py)."""
    g, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, length, panels + 1)
    h = np.diff(edges)
    nodes = (edges[:-1, None] + 0.5 * h[:, None] * (g + 1.0)).ravel()
    weights = (0.5 * h[:, None] * w).ravel()
    return nodes, weights


# -- structure ---------------------------------------------------------------------------------


def test_state_space_matrices_follow_2_1():
    model = HubBeam.from_modal([2.0, 5.0], [-0.5, 0.25])
    a = model.A
    expected = np.zeros((6, 6))
    expected[0, 1] = 1.0
    expected[2, 3], expected[3, 2] = 2.0, -2.0
    expected[4, 5], expected[5, 4] = 5.0, -5.0
    assert np.array_equal(a, expected)
    assert np.array_equal(model.B[:, 0], [0.0, 1.0, 0.0, -0.5, 0.0, 0.25])
    assert model.n_modes == 2 and model.n_states == 6


def test_model_equations_match_modal_equations():
    """x' = A x + b v reproduces q'' + omega^2 q = b v with xi_j = omega_j q_j, eta_j = q_j'."""
    model = HubBeam(BEAM, 4)
    rng = np.random.default_rng(1)
    q, qd = rng.standard_normal(4), rng.standard_normal(4)
    v = 0.7
    x = model.state(0.3, -0.2, q, qd)
    xdot = model.A @ x + model.B[:, 0] * v
    assert xdot[0] == pytest.approx(-0.2)
    assert xdot[1] == pytest.approx(v)
    # xi_j' = omega_j q_j'  and  eta_j' = q_j''
    assert np.allclose(xdot[2::2], model.omega * qd)
    assert np.allclose(xdot[3::2], -(model.omega**2) * q + model.b * v)


def test_to_statespace():
    pytest.importorskip("control")
    import control

    model = HubBeam(BEAM, 3)
    sys = model.to_statespace()
    assert np.array_equal(sys.A, model.A)
    assert np.array_equal(sys.B, model.B)
    assert np.array_equal(sys.C, np.eye(8))
    assert np.array_equal(sys.D, np.zeros((8, 1)))
    assert np.linalg.matrix_rank(control.ctrb(sys.A, sys.B)) == 8


# -- from_modal validation -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("omega", "b", "modes"),
    [
        ([1.0, 2.0, 1.0], [1.0, 1.0, 1.0], (1, 3)),
        ([1.0, 0.0], [1.0, 1.0], (2,)),
        ([-1.0, 2.0], [1.0, 1.0], (1,)),
        ([1.0, 2.0], [1.0, 0.0], (2,)),
        ([1.0, np.nan], [1.0, 1.0], (2,)),
        ([1.0, 2.0], [np.inf, 1.0], (1,)),
    ],
)
def test_from_modal_rejects_degenerate_data_naming_modes(omega, b, modes):
    with pytest.raises(UncontrollableError) as info:
        HubBeam.from_modal(omega, b)
    assert info.value.modes == modes
    assert isinstance(info.value, ValueError)
    for m in modes:
        assert str(m) in str(info.value)


@pytest.mark.parametrize(
    ("omega", "b"),
    [([1.0, 2.0], [1.0]), ([], []), ([[1.0, 2.0]], [[1.0, 2.0]])],
)
def test_from_modal_rejects_bad_shapes(omega, b):
    with pytest.raises(UncontrollableError):
        HubBeam.from_modal(omega, b)


def test_from_modal_validates_inertia_and_density():
    with pytest.raises(ValueError, match="hub_inertia"):
        HubBeam.from_modal([1.0], [1.0], hub_inertia=-1.0)
    with pytest.raises(ValueError, match="rho"):
        HubBeam.from_modal([1.0], [1.0], rho=0.0)


def test_constructor_needs_a_beam():
    with pytest.raises(TypeError, match="from_modal"):
        HubBeam([1.0, 2.0], 2)  # type: ignore[arg-type]


# -- conversions ---------------------------------------------------------------------------------


def test_state_physical_round_trip():
    model = HubBeam(HEAVY, 5)
    rng = np.random.default_rng(2)
    q, qd = rng.standard_normal(5), rng.standard_normal(5)
    x = model.state(1.25, -0.5, q, qd)
    assert np.array_equal(x[2::2], model.omega * q)
    theta, rate, q2, qd2 = model.physical(x)
    assert theta == 1.25 and rate == -0.5
    assert np.allclose(q2, q, rtol=1e-15) and np.array_equal(qd2, qd)
    xs = np.stack([x, 2 * x], axis=1)
    theta, rate, q2, qd2 = model.physical(xs)
    assert np.allclose(q2[:, 1], 2 * q) and np.array_equal(theta, [1.25, 2.5])
    assert np.array_equal(model.state(), np.zeros(12))


def test_deflection_tip_moment_energy():
    model = HubBeam(HEAVY, 4)
    q = np.array([0.02, -0.01, 0.004, 0.001])
    qd = np.array([0.1, 0.2, -0.3, 0.05])
    x = model.state(0.0, 0.0, q, qd)
    s = np.linspace(0.0, HEAVY.length, 7)
    shapes = np.stack([HEAVY.mode_shape(j, s) for j in range(1, 5)])
    assert np.allclose(model.deflection(x, s), q @ shapes, rtol=1e-13, atol=1e-16)
    assert np.allclose(model.deflection_rate(x, s), qd @ shapes, rtol=1e-13, atol=1e-16)
    assert model.tip_deflection(x) == pytest.approx(model.deflection(x, [HEAVY.length])[0])
    curv = np.array([HEAVY.mode_shape(j, [0.0], derivative=2)[0] for j in range(1, 5)])
    assert model.root_moment(x) == pytest.approx(HEAVY.EI * (q @ curv), rel=1e-12)
    energy = 0.5 * HEAVY.rho * np.sum((model.omega * q) ** 2 + qd**2)
    assert model.elastic_energy(x) == pytest.approx(energy, rel=1e-14)
    # the elastic energy is the beam's: (EI/2) int w_xx^2 + (rho/2) int w_t^2
    nodes, weights = gauss(HEAVY.length)
    u2 = HEAVY.shapes(4, nodes, derivative=2)
    u0 = HEAVY.shapes(4, nodes)
    pde = 0.5 * HEAVY.EI * weights @ (q @ u2) ** 2 + 0.5 * HEAVY.rho * weights @ (qd @ u0) ** 2
    assert model.elastic_energy(x) == pytest.approx(pde, rel=1e-9)


def test_conversions_need_mode_shapes():
    model = HubBeam.from_modal([1.0, 3.0], [0.5, 0.1])
    with pytest.raises(ValueError, match="mode shapes"):
        model.deflection(np.zeros(6), [0.0])
    with pytest.raises(ValueError, match="mode shapes"):
        model.tip_deflection(np.zeros(6))


@pytest.mark.parametrize("n", [3, 8])
def test_project_recovers_modal_amplitudes(n):
    model = HubBeam(HEAVY, n)
    rng = np.random.default_rng(n)
    q = rng.standard_normal(n) / np.arange(1, n + 1) ** 2
    qd = rng.standard_normal(n)
    s = np.linspace(0.0, HEAVY.length, 1501)
    shapes = HEAVY.shapes(n, s)
    q2, qd2 = model.project(s, q @ shapes, qd @ shapes)
    assert np.allclose(q2, q, rtol=0, atol=1e-8 * np.max(np.abs(q)))
    assert np.allclose(qd2, qd, rtol=0, atol=1e-8 * np.max(np.abs(qd)))
    q3, qd3 = model.project(s, q @ shapes)
    assert np.allclose(q3, q2) and np.array_equal(qd3, np.zeros(n))


def test_project_rejects_bad_samples():
    model = HubBeam(HEAVY, 2)
    with pytest.raises(ValueError):
        model.project([0.0, 0.5, 1.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="length"):
        model.project(np.linspace(0, 1.0, 10), np.zeros(10))


# -- the hub torque ------------------------------------------------------------------------------


def test_rigid_inertia_tends_to_hub_inertia():
    """J - rho sum_{j<=N} b_j^2 -> J0 (Parseval), the gap decreasing like 1/N."""
    gaps = []
    for n in (1, 2, 5, 10, 50, 200, 1000):
        gap = HubBeam(HEAVY, n).rigid_inertia - HEAVY.hub_inertia
        gaps.append(gap)
    assert all(g > 0 for g in gaps)
    assert all(a > b for a, b in itertools.pairwise(gaps))
    # the gap is rho times the tail sum of b_j^2: compare with the tail summed independently
    big = 20000
    b_all = HEAVY.coupling(big)
    d, length, rho = HEAVY.offset, HEAVY.length, HEAVY.rho
    remainder = 4 * d**2 * length / (np.pi**2 * big)  # sum_{j > big} b_j^2, leading order
    tail = rho * (np.sum(b_all[200:] ** 2) + remainder)
    assert gaps[5] == pytest.approx(tail, rel=1e-5)
    # the tail behaves like rho * 4 d^2 l / (pi^2 N)  (b_j ~ -2 d / (k_j sqrt(l)))
    assert gaps[6] * 1000 == pytest.approx(rho * 4 * d**2 * length / np.pi**2, rel=0.05)
    assert HubBeam.from_modal([1.0], [0.5], hub_inertia=0.8).rigid_inertia == 0.8
    assert HubBeam(BEAM, 3).rigid_inertia is None


@pytest.mark.parametrize("n", [1, 4, 12])
def test_torque_equals_hub_equation(n):
    """tau = J theta'' + rho int (x + d) w_tt dx with w_tt from the modal equations."""
    model = HubBeam(HEAVY, n)
    rng = np.random.default_rng(10 + n)
    q, qd = rng.standard_normal(n) * 1e-2, rng.standard_normal(n)
    x = model.state(0.4, 1.1, q, qd)
    v = -2.3
    qdd = -(model.omega**2) * q + model.b * v  # q_j'' + omega_j^2 q_j = b_j v
    nodes, weights = gauss(HEAVY.length)
    w_tt = qdd @ HEAVY.shapes(n, nodes)
    arm = nodes + HEAVY.offset
    j_total = HEAVY.hub_inertia + HEAVY.rho * weights @ arm**2
    rhs = j_total * v + HEAVY.rho * weights @ (arm * w_tt)
    assert model.torque(v, x) == pytest.approx(rhs, rel=1e-10)
    xs = np.stack([x, -x], axis=1)
    tau = model.torque(np.array([v, -v]), xs)
    assert tau.shape == (2,) and tau[1] == pytest.approx(-rhs, rel=1e-10)


def test_torque_from_modal_data():
    model = HubBeam.from_modal([2.0, 7.0], [-0.4, 0.1], hub_inertia=1.5, rho=2.0)
    x = model.state(0.0, 0.0, [0.01, -0.02], [0.0, 0.0])
    assert model.torque(3.0, x) == pytest.approx(
        1.5 * 3.0 + 2.0 * (-0.4 * 2.0 * 0.02 + 0.1 * 7.0 * -0.14)
    )


def test_torque_needs_hub_inertia():
    with pytest.raises(ValueError, match="hub inertia"):
        HubBeam(BEAM, 2).torque(1.0, np.zeros(6))


def test_to_statespace_angle_output_is_siso():
    control = pytest.importorskip("control")
    model = HubBeam(Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5), 2)
    sys = model.to_statespace("angle")
    assert sys.ninputs == 1 and sys.noutputs == 1
    # its transfer function at s is e_theta (sI - A)^-1 b = 1/s^2 (the rigid mode alone)
    s = 2.5j
    assert complex(control.evalfr(sys, s)) == pytest.approx(1 / s**2)
    with pytest.raises(ValueError, match="output"):
        model.to_statespace("tip")


@pytest.mark.parametrize(
    "bad, what",
    [
        ([1 + 0.5j, 0, 0, 0, 0, 0], "complex"),
        ([1 + 0j, 0, 0, 0, 0, 0], "complex"),
        ([True, False, False, False, False, False], "booleans"),
        ([0.5, False, 0.0, 0.0, 0.0, 0.0], "booleans"),
        (["1", "0", "0", "0", "0", "0"], "U1"),
        ([object()] * 6, "object"),
    ],
)
def test_states_refuse_what_is_not_real(bad, what):
    model = HubBeam(lab_arm(), 2)
    with pytest.raises(ValueError, match=f"x1 must be real numbers.*{what}"):
        model.check_state(bad, "x1")
    with pytest.raises(ValueError, match="q must be real numbers, got complex"):
        model.state(q=[1e-3 + 1e-3j, 0j])
    with pytest.raises(ValueError, match="x1 must be real numbers, got a string"):
        model.check_state("123456", "x1")


def test_outputs_refuse_non_finite_states():
    # root_moment, tip_deflection and torque once returned NaN for NaN states
    model = HubBeam(HEAVY, 4)
    nan = np.full(model.n_states, np.nan)
    for call in (
        lambda: model.root_moment(nan),
        lambda: model.tip_deflection(nan),
        lambda: model.torque(0.0, nan),
        lambda: model.root_moment(np.zeros(model.n_states) + 1j),
    ):
        with pytest.raises(ValueError, match="x"):
            call()
    x = np.zeros(model.n_states)
    for call in (
        lambda: model.root_moment(x, np.nan),
        lambda: model.tip_deflection(x, np.inf),
        lambda: model.torque(np.nan, x),
    ):
        with pytest.raises(ValueError, match="v"):
            call()
    assert model.root_moment(x) == 0.0
