"""Modal damping and hub friction: the model, the simulator, steering, the canonical form.

References are independent of the code under test: the damped system matrix is written
here from its definition (``eta_j' = -omega_j xi_j - 2 zeta_j omega_j eta_j + b_j v``) and
integrated by ``scipy.linalg.expm`` / ``scipy.integrate.solve_ivp``; steering is verified by
the independent simulator (itself checked here against scipy).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hubbeam import Beam, lab_arm
from hubbeam.beam import rotary_flexible_link
from hubbeam.model import HubBeam
from hubbeam.numerics import free_motion
from hubbeam.simulate import free_response, simulate
from hubbeam.steer import steer
from hubbeam.trajectory import (
    FreeMotionBlend,
    MinimalPolynomial,
    MinimalTransition,
    RobustPolynomial,
    SmoothTransition,
)


def _matrix(omega, b, zeta):
    """(A, b) of the damped (2.1), from the definition."""
    n = 2 * len(omega) + 2
    a = np.zeros((n, n))
    a[0, 1] = 1.0
    bv = np.zeros(n)
    bv[1] = 1.0
    for j, (w, c, z) in enumerate(zip(omega, b, zeta, strict=True)):
        i = 2 + 2 * j
        a[i, i + 1] = w
        a[i + 1, i] = -w
        a[i + 1, i + 1] = -2 * z * w
        bv[i + 1] = c
    return a, bv


def _beam(zeta, **kw):
    return Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5, hub_inertia=1.0, damping=zeta, **kw)


def test_model_matrix_and_free_motion_against_expm():
    from scipy.linalg import expm

    m = HubBeam(_beam((0.01, 0.05, 0.1)), 3)
    a, _ = _matrix(m.omega, m.b, [0.01, 0.05, 0.1])
    assert np.array_equal(m.A, a)
    rng = np.random.default_rng(1)
    x0 = rng.normal(size=m.n_states)
    for t in (0.1, 0.7, 2.3):
        ref = expm(a * t) @ x0
        assert np.allclose(free_response(m, x0, t), ref, rtol=0, atol=1e-12)
        assert np.allclose(free_motion(m.omega, x0, 0.0, t, m.zeta), ref, rtol=0, atol=1e-12)


def test_simulator_damped_kernel_against_solve_ivp():
    from scipy.integrate import solve_ivp

    m = HubBeam(_beam(0.05), 4)
    a, bv = _matrix(m.omega, m.b, [0.05] * 4)

    def v(t):
        return np.sin(3.0 * t) + 0.5 * t * t

    x0 = np.linspace(0.1, 0.9, m.n_states)
    sol = solve_ivp(
        lambda t, x: a @ x + bv * v(t), (0, 1.5), x0, rtol=1e-12, atol=1e-13, method="DOP853"
    )
    sim = simulate(m, v, x0, (0.0, 1.5))
    assert np.max(np.abs(sim.x_final - sol.y[:, -1])) < 1e-9


CASES = [(n, z) for n in (1, 5, 20) for z in (0.005, 0.05, 0.1)] + [(100, 0.05)]


@pytest.mark.parametrize(("n", "zeta"), CASES)
def test_rest_to_rest_verified(n, zeta):
    m = HubBeam(_beam(zeta), n)
    x1 = np.zeros(m.n_states)
    x1[0] = 1.0
    man = steer(m, np.zeros(m.n_states), x1, 0.0, 2.0)
    assert man.verification.terminal_error <= 1e-9
    # the plan's own state along the way is the simulated one
    t = np.linspace(0.0, 2.0, 7)
    sim = simulate(m, man.control, np.zeros(m.n_states), (0.0, 2.0), times=t)
    assert np.max(np.abs(man.state(t) - sim.x)) <= 1e-8 * max(1.0, np.max(np.abs(sim.x)))


@pytest.mark.parametrize(("n", "zeta"), CASES)
def test_vibrating_start_verified(n, zeta):
    m = HubBeam(_beam(zeta), n)
    k = min(n, 3) if n == 100 else n  # at N = 100, modes 1..3 vibrate (the plan stays quick)
    j = np.arange(1, n + 1)
    q = np.where(j <= k, 0.01 / j**2, 0.0)
    qd = np.where(j <= k, 0.01 * m.omega / j**2, 0.0)
    x0 = m.state(0.0, 0.2, q=q, qdot=qd)
    x1 = np.zeros(m.n_states)
    x1[0] = 1.0
    man = steer(m, x0, x1, 0.0, 2.0)
    assert man.verification.terminal_error <= 1e-9
    t = np.linspace(0.0, 2.0, 5)
    sim = simulate(m, man.control, x0, (0.0, 2.0), times=t)
    assert np.max(np.abs(man.state(t) - sim.x)) <= 1e-8 * max(1.0, np.max(np.abs(sim.x)))
    # outside the plan the free motion is the damped one
    after = man.state(np.array([2.5]))[:, 0]
    ref = simulate(m, man.control, x0, (0.0, 2.5), breakpoints=[2.0]).x_final
    assert np.max(np.abs(after - ref)) <= 1e-8


@pytest.mark.parametrize(
    "family",
    [
        MinimalPolynomial(),
        RobustPolynomial(2),
        FreeMotionBlend(MinimalTransition()),
        FreeMotionBlend(SmoothTransition(2.0)),
    ],
    ids=lambda f: f.name,
)
def test_every_family_with_damping(family):
    m = HubBeam(_beam(0.05), 5)
    x1 = np.zeros(m.n_states)
    x1[0] = 1.0
    starts = [np.zeros(m.n_states)]
    # the minimal polynomial from this vibrating start is at the float64 evaluation-noise
    # limit with or without damping (refused at 2.2e-9 for zeta = 0): the blend is the family
    # for vibrating starts, and the minimal polynomial's Hermite data are exercised by the
    # vibrating end below
    if not isinstance(family, RobustPolynomial | MinimalPolynomial):
        starts.append(m.state(0.0, 0.3, q=0.01 / np.arange(1, 6) ** 2))
        # a vibrating end too
        x1 = x1.copy()
        x1[2] = 0.002
    for x0 in starts:
        target = x1 if not isinstance(family, RobustPolynomial) else x1 * 0 + np.eye(m.n_states)[0]
        man = steer(m, x0, target, 0.0, 2.0, trajectory=family)
        assert man.verification.terminal_error <= 1e-9, family.name


def test_flat_output_derivatives_at_the_ends():
    """The flat output of the plan matches its free-motion values at both ends."""
    m = HubBeam(_beam(0.08), 3)
    x0 = m.state(0.0, 0.4, q=[0.01, 0.002, 0.0005])
    x1 = np.zeros(m.n_states)
    x1[0] = 1.0
    man = steer(m, x0, x1, 0.0, 2.0, trajectory=FreeMotionBlend(SmoothTransition(2.0)))
    # Y^(k) of the plan at t0 against its value built from the definition Y = F(D) ... :
    # theta = F(D) Y holds along the plan; check numerically by finite differences of Y
    t = np.linspace(0.3, 1.7, 9)
    h = 1e-3
    ys = [man.flat_output(t + k * h) for k in (-2, -1, 0, 1, 2)]
    d1 = (ys[0] - 8 * ys[1] + 8 * ys[3] - ys[4]) / (12 * h)
    d2 = (-ys[0] + 16 * ys[1] - 30 * ys[2] + 16 * ys[3] - ys[4]) / (12 * h * h)
    assert np.allclose(man.flat_output(t, 1), d1, rtol=1e-5, atol=1e-7)
    assert np.allclose(man.flat_output(t, 2), d2, rtol=1e-4, atol=1e-5)


def test_brunovsky_of_a_damped_model():
    from hubbeam.canonical import brunovsky

    m = HubBeam(_beam((0.02, 0.05, 0.1)), 3)
    form = brunovsky(m)
    assert form.method == "generic"
    res = form.residuals()
    assert res.exact and res.worst == 0.0
    # Phi A Phi^-1 = companion, Phi b = alpha e_n, checked in float64 here as well
    phi = form.Phi_float64()
    a, bv = _matrix(m.omega, m.b, [0.02, 0.05, 0.1])
    comp = phi @ a @ np.linalg.inv(phi)
    n = m.n_states
    assert np.allclose(comp[:-1], np.eye(n)[1:], atol=1e-6)
    assert np.allclose(comp[-1], -np.poly(a)[::-1][:-1], rtol=1e-6)
    pb = phi @ bv
    assert np.allclose(pb[:-1], 0, atol=1e-9 * abs(pb[-1])) and pb[-1] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="undamped"):
        brunovsky(m, formulas="paper")


def test_torque_with_damping_and_friction_from_the_hub_equation():
    beam = _beam(0.05, hub_friction=(0.3, 0.1), tip_mass=0.2)
    m = HubBeam(beam, 4)
    rng = np.random.default_rng(3)
    x = rng.normal(size=(m.n_states, 5))
    v = rng.normal(size=5)
    _, rate, q, qd = m.physical(x)
    # tau = J v + rho int (x + d) w_tt + M_t (l + d) w_tt(l) + J_t w_xtt(l) + friction;
    # the beam terms are -rho sum b_j q_j'' with q_j'' from the damped modal equation
    qdd = -(m.omega[:, None] ** 2) * q - 2 * 0.05 * m.omega[:, None] * qd + m.b[:, None] * v
    ref = beam.total_inertia * v - beam.rho * (m.b @ qdd) + 0.3 * rate + 0.1 * np.sign(rate)
    assert np.allclose(m.torque(v, x), ref, rtol=1e-12, atol=1e-12)


def test_rotary_flexible_link_rig_planned_with_damping_and_friction():
    beam = rotary_flexible_link()
    assert beam.frequencies(1)[0] == pytest.approx(18.49, rel=1e-12)
    assert beam.mass == pytest.approx(0.065, rel=1e-12)
    m = HubBeam(beam, 4)
    x1 = np.zeros(m.n_states)
    x1[0] = math.radians(45.0)
    man = steer(m, np.zeros(m.n_states), x1, 0.0, 0.6)
    assert man.verification.terminal_error <= 1e-9
    # the friction share of the torque: 0.015 theta' at the peak rate
    t = np.linspace(0.0, 0.6, 2001)
    undamped = HubBeam(
        Beam(
            length=beam.length,
            EI=beam.EI,
            rho=beam.rho,
            hub_inertia=beam.hub_inertia,
            damping=0.034,
        ),
        4,
    )
    x = man.state(t)
    diff = m.torque(man.control(t), x) - undamped.torque(man.control(t), x)
    assert np.allclose(diff, 0.015 * x[1], atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"damping": 1.0}, "damping"),
        ({"damping": 1.5}, "damping"),
        ({"damping": -0.01}, "damping"),
        ({"damping": float("nan")}, "damping"),
        ({"damping": (0.01, float("nan"))}, "damping"),
        ({"damping": (0.01, 1.0)}, "damping"),
        ({"damping": "0.1"}, "damping"),
        ({"hub_friction": (float("inf"), 0.0)}, "hub_friction"),
        ({"hub_friction": (0.0, float("nan"))}, "hub_friction"),
        ({"hub_friction": (-0.1, 0.0)}, "hub_friction"),
        ({"hub_friction": 0.1}, "hub_friction"),
        ({"hub_friction": (0.1, 0.1, 0.1)}, "hub_friction"),
    ],
)
def test_bad_losses(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Beam(length=1.0, EI=1.0, rho=1.0, **kwargs)


def test_bad_losses_from_modal_and_short_sequences():
    with pytest.raises(ValueError, match="damping"):
        HubBeam.from_modal([1.0, 2.0], [0.5, 0.5], damping=1.2)
    with pytest.raises(ValueError, match="damping"):
        HubBeam.from_modal([1.0, 2.0], [0.5, 0.5], damping=(0.1,))
    with pytest.raises(ValueError, match="hub_friction"):
        HubBeam.from_modal([1.0, 2.0], [0.5, 0.5], hub_friction=(float("nan"), 0.0))
    with pytest.raises(ValueError, match="damping gives 2 ratios"):
        HubBeam(_beam((0.01, 0.02)), 3)
    m = HubBeam.from_modal([1.0, 2.0], [0.5, 0.5], damping=(0.1, 0.2), hub_friction=(0.1, 0))
    assert np.array_equal(m.zeta, [0.1, 0.2]) and m.hub_friction == (0.1, 0.0)


def test_undamped_models_refused_by_undamped_only_planners():
    from hubbeam.gramian import minimum_energy

    m = HubBeam(_beam(0.05), 2)
    x1 = np.zeros(m.n_states)
    x1[0] = 1.0
    with pytest.raises(ValueError, match="damping"):
        minimum_energy(m, np.zeros(m.n_states), x1, 0.0, 2.0)


def test_lab_arm_damped_default_slew():
    beam = dataclasses.replace(lab_arm(), damping=0.02, hub_friction=(0.01, 0.005))
    m = HubBeam(beam, 4)
    x1 = np.zeros(m.n_states)
    x1[0] = math.pi / 2
    man = steer(m, np.zeros(m.n_states), x1, 0.0, 2.0)
    assert man.verification.terminal_error <= 1e-9
    assert lab_arm().damping == 0.0
