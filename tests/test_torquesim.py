"""The torque-driven arm: free-hub frequencies and the sampled-torque simulator, checked
against independent routes (the generalized eigenproblem of the mass and stiffness
matrices, the exact motion of the mean angle, a free-hub eigenmode's rotation)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

import hubbeam as hb
from hubbeam.torquesim import discretize, simulate_torque


def _mass_stiffness(model):
    """M r'' + K r = e tau in r = (theta, q_1..q_N): from the kinetic and strain energies."""
    n = model.n_modes
    J = model.rigid_inertia + model.rho * float(np.sum(model.b**2))
    M = np.zeros((n + 1, n + 1))
    M[0, 0] = J
    M[0, 1:] = M[1:, 0] = -model.rho * model.b
    M[1:, 1:] = model.rho * np.eye(n)
    K = np.diag(np.r_[0.0, model.rho * model.omega**2])
    return M, K


def test_free_hub_frequencies_solve_the_torque_driven_eigenproblem():
    model = hb.HubBeam(hb.lab_arm(), 60)
    w = model.free_hub_frequencies()
    M, K = _mass_stiffness(model)
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    ref = np.sqrt(w2[1:])
    assert abs(w2[0]) < 1e-8 * w2[1]  # the rigid mode
    np.testing.assert_allclose(w, ref, rtol=1e-10, atol=0)
    # and the eigenvalues of the torque-driven state matrix
    a, _ = model.torque_matrices()
    ev = np.sort(np.abs(np.linalg.eigvals(a).imag))[2::2]
    np.testing.assert_allclose(w[:20], ev[:20], rtol=1e-9)


def test_free_hub_frequencies_interlace_and_match_the_issue():
    model = hb.HubBeam(hb.lab_arm(), 60)
    w = model.free_hub_frequencies(10)
    assert np.all(model.omega[:10] < w) and np.all(w[:-1] < model.omega[1:10])
    assert w[0] / (2 * math.pi) == pytest.approx(5.459, abs=1e-3)
    assert model.omega[0] / (2 * math.pi) == pytest.approx(3.267, abs=1e-3)
    with pytest.raises(ValueError, match="n"):
        model.free_hub_frequencies(61)
    with pytest.raises(ValueError, match="hub inertia"):
        hb.HubBeam.from_modal([1.0, 3.0], [0.1, 0.2]).free_hub_frequencies()


def test_to_statespace_torque_input():
    model = hb.HubBeam(hb.lab_arm(), 3)
    sys = model.to_statespace(input="torque")
    a, b = model.torque_matrices()
    np.testing.assert_array_equal(sys.A, a)
    np.testing.assert_array_equal(sys.B, b)
    assert model.to_statespace(output="angle", input="torque").C.shape == (1, 8)
    np.testing.assert_array_equal(model.to_statespace().B, model.B)
    with pytest.raises(ValueError, match="input"):
        model.to_statespace(input="voltage")


def test_constant_torque_moves_the_mean_angle_exactly():
    # J phi'' = tau for phi = theta - (rho / J) sum b_j q_j, whatever the modes do
    model = hb.HubBeam(hb.lab_arm(), 30)
    tau, rate = 0.3, 500.0
    sim = simulate_torque(model, np.full(501, tau), rate)
    theta, _, q, _ = model.physical(sim.x)
    J = model.rigid_inertia + model.rho * float(np.sum(model.b**2))
    phi = theta - (model.rho / J) * (model.b @ q)
    np.testing.assert_allclose(phi, tau * sim.t**2 / (2 * J), rtol=1e-11, atol=1e-14)


def test_free_hub_mode_rings_at_its_frequency():
    model = hb.HubBeam(hb.lab_arm(), 12)
    w = model.free_hub_frequencies(3)[2]
    M, K = _mass_stiffness(model)
    _, vecs = scipy.linalg.eigh(K, M)
    r = vecs[:, 3]  # third elastic mode shape in (theta, q)
    x0 = model.state(theta=r[0], q=r[1:])
    dt = 1e-3
    phi, _, _ = discretize(model, dt)
    x = x0
    for _ in range(1000):
        x = phi @ x
    theta, _, q, _ = model.physical(x)
    np.testing.assert_allclose(np.r_[theta, q], math.cos(w * 1.0) * r, atol=1e-11)


def test_linear_hold_of_a_ramp_is_exact():
    model = hb.HubBeam(hb.lab_arm(), 5)
    rate = 100.0
    u = np.linspace(0.0, 1.0, 11)  # tau = 10 t on [0, 0.1]
    sim = simulate_torque(model, u, rate, hold="linear")
    fine = simulate_torque(model, np.linspace(0.0, 1.0, 1001), 10000.0, hold="linear")
    np.testing.assert_allclose(sim.x_final, fine.x_final, rtol=1e-11, atol=1e-14)


def test_damping_decays_the_vibration():
    model = hb.HubBeam(hb.lab_arm(), 4)
    x0 = model.state(q=[1e-3, 0, 0, 0])
    undamped = simulate_torque(model, np.zeros(2001), 1000.0, x0)
    damped = simulate_torque(model, np.zeros(2001), 1000.0, x0, damping=0.05)
    e0 = model.elastic_energy(x0)
    assert model.elastic_energy(undamped.x_final) > 0.2 * e0
    assert model.elastic_energy(damped.x_final) < 0.05 * e0  # about exp(-4 zeta omega_1)


@pytest.mark.parametrize("zeta", [0.05, [0.01, 0.3]])
def test_damping_override_is_the_model_built_with_it(zeta):
    """The override replaced only the diagonal of A, not the torque's coupling
    ``2 rho zeta_j b_j omega_j``: the step map of an undamped model with ``damping=0.05``
    was 0.07 off that of the damped model, and a model given its own ratio changed."""
    w, b = [10.0, 40.0], [0.5, 0.2]
    plain = hb.HubBeam.from_modal(w, b, hub_inertia=0.1, rho=1.3)
    damped = hb.HubBeam.from_modal(w, b, hub_inertia=0.1, rho=1.3, damping=zeta)
    for hold in ("zoh", "linear"):
        for got, want in zip(
            discretize(plain, 0.01, hold, damping=zeta),
            discretize(damped, 0.01, hold),
            strict=True,
        ):
            np.testing.assert_array_equal(got, want)
        for got, want in zip(
            discretize(damped, 0.01, hold, damping=zeta),
            discretize(damped, 0.01, hold),
            strict=True,
        ):
            np.testing.assert_array_equal(got, want)
    a, _ = damped.torque_matrices()
    a_plain, _ = plain.torque_matrices(damping=zeta)
    np.testing.assert_array_equal(a, a_plain)


def test_bad_arguments_are_named():
    model = hb.HubBeam(hb.lab_arm(), 2)
    with pytest.raises(ValueError, match="rate"):
        simulate_torque(model, [0.0], 0.0)
    with pytest.raises(ValueError, match="hold"):
        simulate_torque(model, [0.0], 10.0, hold="cubic")
    with pytest.raises(ValueError, match="torque"):
        simulate_torque(model, [np.nan], 10.0)
    for bad in (-1.0, 1.0, 1.5, float("nan")):  # models refuse a ratio of 1 or more too
        with pytest.raises(ValueError, match="damping"):
            discretize(model, 0.1, damping=bad)
    with pytest.raises(TypeError, match="model"):
        discretize("m", 0.1)
    with pytest.raises(ValueError, match="dt = 1e\\+300 s turns the fastest mode"):
        discretize(model, 1e300)  # gave matrices of NaN


def test_a_run_too_large_to_keep_is_refused_before_it_starts():
    """5e7 steps of a 60-mode model (49 GB of states) were accepted."""
    model = hb.HubBeam(hb.lab_arm(), 60)
    with pytest.raises(ValueError, match=r"would keep 6\.1e\+09 values .* use fewer modes"):
        simulate_torque(model, [0.0], 1e3, extra_steps=49_999_999)


def test_damping_and_t0_are_checked():
    model = hb.HubBeam(hb.lab_arm(), 2)
    for bad in ("x", [0.1, 0.1, 0.1], True):
        with pytest.raises(ValueError, match="damping"):
            simulate_torque(model, [0.0, 1.0], 10.0, damping=bad)
    # 1e300 + k / 10 are all the same float64: the sample times would be unresolvable
    with pytest.raises(ValueError, match="t0"):
        simulate_torque(model, [0.0, 1.0], 10.0, t0=1e300)
    sim = simulate_torque(model, [0.0, 1.0], 10.0, t0=1e6, damping=[0.01, 0.02])
    assert sim.t[1] - sim.t[0] == pytest.approx(0.1)
