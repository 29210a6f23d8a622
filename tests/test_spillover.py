"""Spillover: the vibration a plan for N modes leaves in the modes it did not model."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hubbeam import Beam, HubBeam, MinimalPolynomial, rest_to_rest, steer
from hubbeam.beam import lab_arm
from hubbeam.spillover import spillover

BEAM = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5, hub_inertia=0.3)


def test_residual_falls_fast_with_the_planned_modes():
    """Planning more modes leaves less in the rest: the residual energy falls by orders of
    magnitude per mode added (the transition is smooth and the spectrum grows like j^2)."""
    energies = []
    for n in (1, 2, 3, 4):
        m = rest_to_rest(HubBeam(BEAM, n), 1.0, 5.0)
        sp = spillover(m, truth_modes=30)
        assert sp.terminal_error_planned <= 1e-12
        assert sp.energy == pytest.approx(sp.energy_unmodelled, rel=1e-6, abs=1e-28)
        energies.append(sp.energy_unmodelled)
    ratios = np.array(energies[1:]) / np.array(energies[:-1])
    assert np.all(ratios < 1e-2), energies


def test_single_unmodelled_mode_against_direct_integration():
    """Truth = 2 modes, plan = 1: mode 2's state at t1 from DOP853 on its own equation."""
    m = rest_to_rest(HubBeam(BEAM, 1), 1.0, 2.0)
    sp = spillover(m, truth_modes=2)
    truth = HubBeam(BEAM, 2)
    w, b = truth.omega[1], truth.b[1]

    def rhs(t, y):
        return [w * y[1], -w * y[0] + b * float(m.control(np.array([t]))[0])]

    sol = solve_ivp(rhs, (0.0, 2.0), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14)
    xi, eta = sol.y[:, -1]
    assert sp.amplitudes[1] == pytest.approx(np.hypot(xi, eta) / w, rel=1e-7)
    assert sp.energy_unmodelled == pytest.approx(0.5 * (xi**2 + eta**2), rel=1e-6)
    tip = abs(truth.modes.tip[1]) * np.hypot(xi, eta) / w
    assert sp.tip_amplitude == pytest.approx(tip, rel=1e-6)


def test_vibrating_start_is_embedded_with_unmodelled_modes_at_rest():
    model = HubBeam(BEAM, 3)
    x0 = model.state(0.0, 0.0, [1e-3, 0.0, 0.0], [0.0, 0.0, 0.0])
    m = steer(model, x0, model.state(1.0), 0.0, 3.0)
    sp = spillover(m, truth_modes=10)
    assert sp.terminal_error_planned <= 1e-10
    assert sp.energy_unmodelled > 0


def test_bad_arguments():
    m = rest_to_rest(HubBeam(BEAM, 3), 1.0, 2.0)
    with pytest.raises(ValueError, match="truth_modes"):
        spillover(m, truth_modes=3)
    modal = HubBeam.from_modal([3.0, 20.0], [-0.5, -0.1])
    with pytest.raises(ValueError, match="Beam"):
        spillover(rest_to_rest(modal, 1.0, 2.0))


def test_default_truth_model_grows_with_the_plan():
    # a 60-mode plan has a default truth model (the old fixed default of 60 raised)
    from hubbeam.spillover import default_truth_modes

    assert default_truth_modes(4) == 60 and default_truth_modes(60) == 80
    from hubbeam.shaping import shaped_rest_to_rest

    # any plan of 60 modes will do (spillover takes every plan); a shaped one is cheap
    m = shaped_rest_to_rest(HubBeam(lab_arm(), 60), 0.1, 2.0, modes=[1])
    sp = spillover(m)
    assert sp.truth_modes == 80 and sp.planned_modes == 60


def test_spillover_takes_any_plan():
    from hubbeam.gramian import minimum_energy
    from hubbeam.shaping import shaped_rest_to_rest

    model = HubBeam(lab_arm(), 3)
    g = minimum_energy(model, model.state(), model.state(theta=1.0), 0.0, 2.0)
    z = shaped_rest_to_rest(model, 1.0, 2.0, shaper="zvd")
    for plan in (g, z):
        sp = spillover(plan, 20)
        # both leave the 3 planned modes (nearly) at rest and something in the others
        assert sp.truth_modes == 20 and sp.energy_unmodelled > 0.0
        assert sp.terminal_error_planned < 1e-8  # the planned modes end at rest


# -- the closed form for polynomial plans ---------------------------------------------------


@pytest.mark.parametrize(("n", "duration"), [(1, 2.0), (2, 5.0), (4, 2.0), (4, 30.0)])
def test_closed_form_agrees_with_the_simulator(n, duration):
    from hubbeam import spillover_module as sp_mod
    from hubbeam.simulate import simulate

    m = rest_to_rest(HubBeam(lab_arm(), n), 1.2, duration)
    truth = HubBeam(lab_arm(), 40)
    x0 = np.zeros(truth.n_states)
    closed = sp_mod.polynomial_final_state(m, truth, x0)
    sim = simulate(truth, m.control, x0, (m.t0, m.t1))
    np.testing.assert_allclose(closed, sim.x_final, rtol=0, atol=1e-13)
    e_closed = 0.5 * truth.rho * (closed[2 * n + 2 :] ** 2).sum()
    e_sim = 0.5 * truth.rho * (sim.x_final[2 * n + 2 :] ** 2).sum()
    if e_sim > 1e-24:  # above the simulator's rounding floor
        assert e_closed == pytest.approx(e_sim, rel=1e-6)


def test_closed_form_with_a_vibrating_start():
    from hubbeam import spillover_module as sp_mod
    from hubbeam.simulate import simulate

    model = HubBeam(BEAM, 3)
    x0 = model.state(0.2, 0.1, [1e-3, -2e-4, 0.0], [0.0, 1e-3, 0.0])
    x1 = model.state(1.0)
    m = steer(model, x0, x1, 0.0, 3.0, trajectory=MinimalPolynomial())
    truth = HubBeam(BEAM, 12)
    big0 = np.zeros(truth.n_states)
    big0[: x0.size] = x0
    closed = sp_mod.polynomial_final_state(m, truth, big0)
    sim = simulate(truth, m.control, big0, (m.t0, m.t1))
    np.testing.assert_allclose(closed, sim.x_final, rtol=0, atol=1e-12)


def test_long_slew_spillover_does_not_simulate(monkeypatch):
    """A 300 s slew: the 60-mode check is closed form per mode, no simulation."""
    from hubbeam import spillover_module as sp_mod

    m = rest_to_rest(HubBeam(lab_arm(), 4), np.pi / 2, 300.0)

    def refuse(*args, **kwargs):
        raise AssertionError("simulated")

    monkeypatch.setattr(sp_mod, "simulate", refuse)
    sp = spillover(m, 60)
    assert sp.terminal_error_planned < 1e-9
    assert sp.energy_unmodelled < 1e-30


def test_damped_truth_matches_the_simulator():
    """A damped model's spillover (its truth keeps the damping) is the simulated one."""
    import dataclasses

    from hubbeam import simulate

    model = HubBeam(dataclasses.replace(lab_arm(), damping=0.05), 2)
    plan = rest_to_rest(model, np.pi / 2, 2.0)
    sp = spillover(plan, truth_modes=6)
    truth = HubBeam(model.beam, 6)
    x = simulate(truth, plan.control, np.zeros(truth.n_states), (plan.t0, plan.t1)).x_final
    energy = 0.5 * truth.rho * float(np.sum(x[2:] ** 2))
    assert sp.terminal_error_planned <= 1e-9 * np.pi / 2
    assert abs(sp.energy - energy) <= 1e-9 * energy
