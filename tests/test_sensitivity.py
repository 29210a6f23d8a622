"""Sensitivity to frequency errors, against closed forms and the spillover report."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from hubbeam import HubBeam, lab_arm, rest_to_rest, spillover
from hubbeam.gramian import minimum_energy
from hubbeam.sensitivity import sensitivity
from hubbeam.shaping import shaped_rest_to_rest


@dataclass
class ConstantPush:
    """``v = a`` on ``[0, T]``: a plan-like object with a closed-form residual."""

    a: float
    t0: float
    t1: float

    def control(self, t):
        return np.full_like(np.asarray(t, dtype=float), self.a)


def test_constant_control_matches_closed_form():
    """``z(T) = b a (1 - e^{-i w T}) / w``, so ``E = (rho/2) (2 b a sin(w T/2) / w)^2``."""
    w, b, rho, a, T = 3.0, -0.7, 2.5, 0.4, 1.7
    model = HubBeam.from_modal([w], [b], rho=rho)
    s = sensitivity(ConstantPush(a, 0.0, T), band=0.2, points=9, model=model)
    wp = w * (1 + s.errors)
    expected = 0.5 * rho * (2 * b * a * np.sin(wp * T / 2) / wp) ** 2
    np.testing.assert_allclose(s.residual_energy, expected, rtol=1e-10)
    assert s.errors[0] == -0.2 and s.errors[-1] == 0.2 and s.errors.size == 9
    assert np.all(np.isnan(s.tip_amplitude))  # modal data: no shapes
    assert s.worst_residual_energy == pytest.approx(float(np.max(expected)), rel=1e-10)


def test_zero_band_with_many_points_repeats_the_nominal_residual():
    """A zero band repeats e = 0: each distinct error is simulated once (it used to split
    the repeated frequencies into single modes, 24060 simulations for 401 points)."""
    w, b, rho, a, T = 3.0, -0.7, 2.5, 0.4, 1.7
    model = HubBeam.from_modal([w, 8.0], [b, 0.2], rho=rho)
    s = sensitivity(ConstantPush(a, 0.0, T), band=0.0, points=401, model=model)
    one = sensitivity(ConstantPush(a, 0.0, T), band=0.0, points=1, model=model)
    assert s.errors.shape == s.residual_energy.shape == (401,)
    assert np.all(s.errors == 0.0)
    np.testing.assert_array_equal(s.residual_energy, one.residual_energy[0])
    expected = (
        0.5
        * rho
        * sum((2 * bj * a * np.sin(wj * T / 2) / wj) ** 2 for wj, bj in ((w, b), (8.0, 0.2)))
    )
    assert s.residual_energy[0] == pytest.approx(expected, rel=1e-10)


def test_nominal_point_agrees_with_spillover():
    model = HubBeam(lab_arm(), 2)
    m = rest_to_rest(model, np.pi / 2, 2.0)
    s = sensitivity(m, band=0.1, points=3, truth_modes=8)
    sp = spillover(m, truth_modes=8)
    assert s.errors[1] == 0.0
    assert s.residual_energy[1] == pytest.approx(sp.energy, rel=1e-8)
    assert s.tip_amplitude[1] == pytest.approx(sp.tip_amplitude, rel=1e-8)
    assert s.root_moment_amplitude[1] == pytest.approx(sp.root_moment_amplitude, rel=1e-8)


def test_shapers_zvd_flatter_than_zv():
    """ZV zeroes the residual at the design frequency; ZVD also its slope."""
    model = HubBeam.from_modal([5.0], [-0.5])
    zv = shaped_rest_to_rest(model, 1.0, 2.0, shaper="zv")
    zvd = shaped_rest_to_rest(model, 1.0, 2.0, shaper="zvd")
    s_zv = sensitivity(zv, band=0.1, points=5, model=model)
    s_zvd = sensitivity(zvd, band=0.1, points=5, model=model)
    assert s_zv.residual_energy[2] < 1e-20 and s_zvd.residual_energy[2] < 1e-20
    assert s_zvd.residual_energy[0] < 0.1 * s_zv.residual_energy[0]
    assert s_zvd.residual_energy[-1] < 0.1 * s_zv.residual_energy[-1]


def test_gramian_plan_and_plans_without_a_model():
    model = HubBeam.from_modal([2.0, 6.0], [-0.8, 0.3])
    x1 = np.zeros(model.n_states)
    x1[0] = 1.0
    g = minimum_energy(model, np.zeros(model.n_states), x1, 0.0, 3.0)
    s = sensitivity(g, band=0.0, points=1, model=model)
    assert s.residual_energy[0] < 1e-18  # exact on its own model
    with pytest.raises(ValueError, match="model"):
        sensitivity(ConstantPush(1.0, 0.0, 1.0))


def test_coincident_scaled_frequencies_are_simulated_apart():
    """omega_2 (1 - 0.5) = omega_1 (1 + 0.5): the two scaled truths share a frequency."""
    model = HubBeam.from_modal([1.0, 3.0], [-0.5, 0.2])
    s = sensitivity(ConstantPush(0.3, 0.0, 2.0), band=0.5, points=3, model=model)
    w = np.outer(1 + s.errors, model.omega)
    z = 2 * model.b * 0.3 * np.sin(w * 2.0 / 2) / w
    np.testing.assert_allclose(s.residual_energy, 0.5 * np.sum(z**2, axis=1), rtol=1e-10)


def test_bad_arguments():
    model = HubBeam.from_modal([2.0], [1.0])
    plan = ConstantPush(1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="band"):
        sensitivity(plan, band=-0.1, model=model)
    with pytest.raises(ValueError, match="points"):
        sensitivity(plan, points=0, model=model)
    with pytest.raises(ValueError, match="control"):
        sensitivity(object(), model=model)
    # unnamed ("could not convert string to float"), a TypeError, or a NaN dropped silently
    for bad in ("abc", [1j], [float("nan")]):
        with pytest.raises(ValueError, match="breakpoints"):
            sensitivity(plan, model=model, breakpoints=bad)


def test_maneuver_exposes_its_sensitivity():
    import math

    from hubbeam import HubBeam, lab_arm, rest_to_rest
    from hubbeam.spillover import spillover

    m = rest_to_rest(HubBeam(lab_arm(), 1), math.pi / 2, 2.0)
    assert m.report is None  # only the optimal family reports on itself
    s = m.sensitivity(0.05, 11, 20)
    assert s.errors.size == 11 and s.truth_modes == 20
    # e = 0 is the nominal truth: the spillover check (another code path) agrees
    nominal = float(s.residual_energy[5])
    assert abs(nominal - spillover(m, 20).energy) <= 1e-9 * nominal
    assert m.worst_residual_energy >= nominal
