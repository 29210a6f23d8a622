"""The nonlinear model: invariants of its free motion, its linear limit, and the miss rate."""

from __future__ import annotations

import numpy as np
import pytest

from hubbeam import HubBeam, lab_arm, rest_to_rest
from hubbeam.nonlinear import nonlinear_miss, simulate_nonlinear

MODEL = HubBeam(lab_arm(), 3)


def invariants(model: HubBeam, x: np.ndarray) -> tuple[float, float]:
    """Angular momentum and energy from the Lagrangian of docs/theory.md section 1.3 (free hub)."""
    _theta, rate, q, qd = model.physical(x)
    rho, b, j = model.rho, model.b, model.beam.total_inertia
    momentum = (j + rho * q @ q) * rate - rho * b @ qd
    kinetic = 0.5 * (j + rho * q @ q) * rate**2 - rho * rate * (b @ qd) + 0.5 * rho * qd @ qd
    potential = 0.5 * rho * np.sum(model.omega**2 * q**2)
    return float(momentum), float(kinetic + potential)


def test_free_motion_conserves_momentum_and_energy():
    """With no torque a spinning, vibrating beam keeps its angular momentum and energy."""
    x0 = MODEL.state(0.0, 3.0, [5e-3, -1e-3, 2e-4], [0.1, 0.0, -0.05])
    x1 = simulate_nonlinear(MODEL, lambda t: np.zeros_like(t), x0, (0.0, 1.5))
    h0, e0 = invariants(MODEL, x0)
    h1, e1 = invariants(MODEL, x1)
    assert h1 == pytest.approx(h0, rel=1e-9)
    assert e1 == pytest.approx(e0, rel=1e-9)
    # and the beam did move (the check is not vacuous)
    assert not np.allclose(x1[2:], x0[2:])


def test_miss_grows_like_the_square_of_the_angle():
    """Neglected terms are theta'^2 q: cubic in the slew, so the relative miss ~ angle^2."""
    angles = np.pi / 2 / 2.0 ** np.arange(4)
    misses = [nonlinear_miss(rest_to_rest(MODEL, a, 2.0)).terminal_error for a in angles]
    slope = np.polyfit(np.log(angles), np.log(misses), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.05)
    assert misses[0] < 1e-3  # a quarter turn in 2 s: the linear plan is still good


def test_linear_limit_agrees_with_the_linear_plan():
    """A tiny slew: the nonlinear model lands where the linear plan says (to angle^2)."""
    m = rest_to_rest(MODEL, 1e-4, 2.0)
    miss = nonlinear_miss(m)
    assert miss.terminal_error < 1e-9
    assert abs(miss.angle_error) < 1e-14


def test_needs_the_hub_inertia():
    from hubbeam import Beam

    model = HubBeam(Beam(length=1.0, EI=1.0, rho=1.0), 2)
    with pytest.raises(ValueError, match="hub_inertia"):
        simulate_nonlinear(model, lambda t: np.zeros_like(t), np.zeros(6), (0.0, 1.0))


@pytest.mark.parametrize("span", [(0.0, np.inf), (0.0, 1.0, 2.0), (1.0, 0.0), "ab"])
def test_bad_t_span(span):
    with pytest.raises(ValueError, match="t_span"):
        simulate_nonlinear(MODEL, lambda t: np.zeros_like(t), np.zeros(MODEL.n_states), span)
