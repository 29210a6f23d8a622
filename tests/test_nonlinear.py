"""The consistent nonlinear model: invariants, the rotating cantilever, an element model."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from nonlinear_fem import angle_miss, reduced
from tip_standin import tip_lab_arm

from hubbeam import Beam, HubBeam, lab_arm, rest_to_rest
from hubbeam.nonlinear import (
    NonlinearModel,
    _run,
    nonlinear_check,
    nonlinear_miss,
    simulate_nonlinear,
    spinning_frequencies,
)

MODEL = HubBeam(lab_arm(), 3)
ZERO = lambda t: np.zeros_like(t)  # noqa: E731


def field_invariants(model: HubBeam, x: np.ndarray) -> tuple[float, float]:
    """Angular momentum and energy from the deflection field itself (docs/theory.md 10.6).

    ``T = J0 th'^2/2 + (rho/2) int [((x+d) th' + w_t)^2 + th'^2 w^2] - (th'^2/2) int Q w_x^2``,
    ``V = (EI/2) int w_xx^2``, by Gauss quadrature of the synthesized field.
    """
    beam = model.beam
    l, d, rho = beam.length, beam.offset, beam.rho
    g, wg = np.polynomial.legendre.leggauss(40)
    s = 0.5 * l * (g + 1.0)
    ws = 0.5 * l * wg
    _, rate, q, qd = model.physical(x)
    n = model.n_modes
    w = q @ beam.shapes(n, s)
    wt = qd @ beam.shapes(n, s)
    wx = q @ beam.shapes(n, s, 1)
    wxx = q @ beam.shapes(n, s, 2)
    Q = 0.5 * rho * ((l + d) ** 2 - (s + d) ** 2)
    j0 = beam.hub_inertia
    # momentum: dT/d theta'
    p = j0 * rate + ws @ (rho * ((s + d) * ((s + d) * rate + wt) + rate * w**2) - rate * Q * wx**2)
    kin = 0.5 * j0 * rate**2 + 0.5 * ws @ (rho * (((s + d) * rate + wt) ** 2 + rate**2 * w**2))
    kin -= 0.5 * rate**2 * (ws @ (Q * wx**2))
    pot = 0.5 * beam.EI * (ws @ wxx**2)
    return float(p), float(kin + pot)


def test_free_motion_conserves_momentum_and_energy():
    """No torque: a spinning, vibrating arm keeps its angular momentum and its energy."""
    x0 = MODEL.state(0.0, 3.0, [5e-3, -1e-3, 2e-4], [0.1, 0.0, -0.05])
    x1 = simulate_nonlinear(MODEL, ZERO, x0, (0.0, 1.5))
    h0, e0 = field_invariants(MODEL, x0)
    h1, e1 = field_invariants(MODEL, x1)
    assert h1 == pytest.approx(h0, rel=1e-9)
    assert e1 == pytest.approx(e0, rel=1e-9)
    assert not np.allclose(x1[2:], x0[2:])  # the beam did move
    assert not np.isclose(x1[1], x0[1], rtol=1e-6)  # and the hub's rate with it


def test_damping_keeps_momentum_and_dissipates():
    """Modal damping is internal: the momentum stays, the energy falls."""
    nm = NonlinearModel.of(MODEL)
    nm = dataclasses.replace(nm, zeta=np.array([0.05, 0.02, 0.01]))
    x0 = MODEL.state(0.0, 3.0, [5e-3, -1e-3, 2e-4], [0.1, 0.0, -0.05])
    x1 = _run(nm, ZERO, x0, 0.0, 1.5, "torque", 1e-11, None)
    h0, e0 = field_invariants(MODEL, x0)
    h1, e1 = field_invariants(MODEL, x1)
    assert h1 == pytest.approx(h0, rel=1e-9)
    assert e1 < e0 - 1e-3 * abs(e0)


def test_damped_modes_with_the_hub_held():
    """Servo at rest: each mode is a damped oscillator, ``q = e^{-z w t}(cos w_d t + ...)``."""
    zeta = np.array([0.05, 0.02, 0.01])
    nm = dataclasses.replace(NonlinearModel.of(MODEL), zeta=zeta)
    q0 = np.array([1e-3, -2e-4, 5e-5])
    x0 = MODEL.state(0.0, 0.0, q0)
    held = lambda t: np.zeros((3, *np.shape(t)))  # noqa: E731
    t = 0.7
    x1 = _run(nm, held, x0, 0.0, t, "servo", 1e-12, None)
    w = MODEL.omega
    wd = w * np.sqrt(1 - zeta**2)
    q = q0 * np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))
    _, _, q1, _ = MODEL.physical(x1)
    np.testing.assert_allclose(q1, q, rtol=1e-8, atol=1e-13)


# Hodges and Rutkowski (AIAA J. 19, 1981, 1459-1466, table 1; also Wright, Smith, Thresher and
# Wang, J. Appl. Mech. 49, 1982, 197-202): first flapwise frequency of a uniform rotating
# cantilever without hub offset, sqrt(rho l^4 / EI) omega, at rotation speeds lambda. In the
# plane of rotation the softening takes lambda^2 off omega^2 (the in-plane frequency is
# sqrt(omega_flap^2 - lambda^2)).
CANTILEVER = {1: 3.6816, 2: 4.1373, 3: 4.7973, 4: 5.5850, 5: 6.4495, 10: 11.2023, 12: 13.1702}


@pytest.mark.parametrize("lam", sorted(CANTILEVER))
def test_rotating_cantilever_against_the_classical_table(lam):
    model = HubBeam(Beam(length=1.0, EI=1.0, rho=1.0), 12)
    w = spinning_frequencies(model, lam)[0]
    assert np.sqrt(w**2 + lam**2) == pytest.approx(CANTILEVER[lam], abs=1.5e-4)


def test_southwell_coefficient():
    """Slow spin: omega^2 = omega_0^2 + (K - 1) rate^2 with the classical K_1 = 1.193."""
    model = HubBeam(Beam(length=1.0, EI=1.0, rho=1.0), 6)
    r = 1e-2
    k = (spinning_frequencies(model, r)[0] ** 2 - model.omega[0] ** 2) / r**2 + 1
    assert k == pytest.approx(1.193, abs=5e-4)


def test_lab_arm_frequency_shift_at_the_default_peak_rate():
    """152 deg/s: +0.21% with both terms; the softening alone gave -0.83%."""
    model = HubBeam(lab_arm(), 4)
    rate = np.radians(152.0)
    both = spinning_frequencies(model, rate)[0] / model.omega[0] - 1
    soft = spinning_frequencies(model, rate, "softening")[0] / model.omega[0] - 1
    assert both == pytest.approx(0.0021, abs=0.00006)
    assert soft == pytest.approx(-0.0083, abs=0.0001)


def test_lab_arm_miss_against_an_element_model():
    """3 modes, 90 deg in 2 s, torque open loop: +2.6e-5 rad; an element model agrees."""
    plan = rest_to_rest(MODEL, np.pi / 2, 2.0)
    miss = nonlinear_miss(plan, "torque")
    fem = angle_miss(plan, 3)
    assert miss.angle_error == pytest.approx(2.6e-5, rel=0.02)
    assert miss.angle_error == pytest.approx(fem, rel=1e-3)
    soft = nonlinear_miss(plan, "torque", "softening").angle_error
    assert soft == pytest.approx(-1.05e-4, rel=0.01)


def test_element_model_frequencies_and_tension():
    """The element model is a different discretization of the same arm (not a copy)."""
    w, _, _, _, _ = reduced(lab_arm(), 3)
    np.testing.assert_allclose(w, MODEL.omega, rtol=3e-6)


def test_default_slew_with_a_servo():
    """The default slew, hub angle imposed: 2.4e-5 m of tip vibration against a 21 mm peak."""
    plan = rest_to_rest(HubBeam(lab_arm(), 4), np.pi / 2, 2.0)
    miss = nonlinear_miss(plan, "servo")
    assert miss.tip_vibration == pytest.approx(2.4e-5, rel=0.03)
    assert abs(miss.angle_error) < 1e-12
    check = nonlinear_check(plan)
    assert check.within, check.reasons
    assert check.peak_tip_deflection == pytest.approx(0.021, rel=0.01)


def test_miss_grows_like_the_square_of_the_angle():
    """The neglected terms are theta'^2 q: cubic in the slew, the relative miss ~ angle^2."""
    angles = np.pi / 2 / 2.0 ** np.arange(4)
    misses = [nonlinear_miss(rest_to_rest(MODEL, a, 2.0)).terminal_error for a in angles]
    slope = np.polyfit(np.log(angles), np.log(misses), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.05)


def test_linear_limit_agrees_with_the_linear_plan():
    m = rest_to_rest(MODEL, 1e-4, 2.0)
    for hub in ("torque", "servo"):
        miss = nonlinear_miss(m, hub)
        assert miss.terminal_error < 1e-9
        assert abs(miss.angle_error) < 1e-14


def test_flagged_plans():
    """The issue's examples: a steel ruler bent by 22% of its length, the lab arm in 0.05 s."""
    ruler = Beam.from_material(
        length=0.3, E=200e9, density=7850.0, width=0.025, thickness=0.0008, hub_inertia=0.01
    )
    plan = rest_to_rest(HubBeam(ruler, 2), np.pi / 2, 0.2)
    check = nonlinear_check(plan)
    assert not check.within
    assert check.deflection_ratio > 0.2
    assert any("small-deflection" in r for r in check.reasons)
    fast = rest_to_rest(HubBeam(lab_arm(), 4), np.pi / 2, 0.05)
    check = nonlinear_check(fast)
    assert not check.within
    assert check.deflection_ratio > 10


def test_needs_the_hub_inertia_for_a_torque():
    model = HubBeam(Beam(length=1.0, EI=1.0, rho=1.0), 2)
    with pytest.raises(ValueError, match="hub_inertia"):
        simulate_nonlinear(model, ZERO, np.zeros(6), (0.0, 1.0))
    held = lambda t: np.zeros((3, *np.shape(t)))  # noqa: E731
    x = simulate_nonlinear(model, held, np.zeros(6), (0.0, 1.0), hub="servo")
    assert np.all(x == 0)


def test_needs_shapes():
    model = HubBeam.from_modal([1.0, 2.0], [0.5, 0.2], hub_inertia=1.0)
    with pytest.raises(ValueError, match="shapes"):
        NonlinearModel.of(model)


@pytest.mark.parametrize("span", [(0.0, np.inf), (0.0, 1.0, 2.0), (1.0, 0.0), "ab"])
def test_bad_t_span(span):
    with pytest.raises(ValueError, match="t_span"):
        simulate_nonlinear(MODEL, ZERO, np.zeros(MODEL.n_states), span)


@pytest.mark.parametrize(("arg", "value"), [("hub", "motor"), ("terms", "all")])
def test_bad_options(arg, value):
    with pytest.raises(ValueError, match=arg):
        simulate_nonlinear(MODEL, ZERO, np.zeros(MODEL.n_states), (0.0, 1.0), **{arg: value})


def tip_invariants(model: HubBeam, x: np.ndarray) -> tuple[float, float]:
    """:func:`field_invariants` plus the tip body's terms (docs/theory.md 10.1 and 10.6).

    The tip mass moves with ``(l + d) th' + w_t(l)`` across and ``th' w(l)`` along the beam and
    pulls the beam taut (``M_t (l + d)`` in ``Q``); the rotary inertia turns at ``th' + w_xt(l)``.
    """
    beam = model.beam
    l, d = beam.length, beam.offset
    mt, jt = beam.tip_mass, beam.tip_inertia
    p, e = field_invariants(model, x)
    _, rate, q, qd = model.physical(x)
    n = model.n_modes
    g, wg = np.polynomial.legendre.leggauss(40)
    s = 0.5 * l * (g + 1.0)
    wx = q @ beam.shapes(n, s, 1)
    stretch = 0.5 * l * wg @ wx**2  # int w_x^2 dx
    end = np.array([l])
    wl, wtl = q @ beam.shapes(n, end)[:, 0], qd @ beam.shapes(n, end)[:, 0]
    wtxl = qd @ beam.shapes(n, end, 1)[:, 0]
    across = (l + d) * rate + wtl
    p += mt * ((l + d) * across + rate * wl**2 - rate * (l + d) * stretch) + jt * (rate + wtxl)
    e += 0.5 * mt * (across**2 + rate**2 * wl**2 - rate**2 * (l + d) * stretch)
    e += 0.5 * jt * (rate + wtxl) ** 2
    return float(p), float(e)


def test_tip_body_free_motion_conserves_momentum_and_energy():
    model = HubBeam(tip_lab_arm(0.1, 2e-4), 3)
    x0 = model.state(0.0, 3.0, [5e-3, -1e-3, 2e-4], [0.1, 0.0, -0.05])
    x1 = simulate_nonlinear(model, ZERO, x0, (0.0, 1.0))
    h0, e0 = tip_invariants(model, x0)
    h1, e1 = tip_invariants(model, x1)
    assert h1 == pytest.approx(h0, rel=1e-9)
    assert e1 == pytest.approx(e0, rel=1e-9)
    # the tip terms matter: without them the same invariants are not conserved
    f0, f1 = field_invariants(model, x0), field_invariants(model, x1)
    assert abs(f1[0] - f0[0]) > 1e-6 * abs(f0[0])


def test_tip_body_miss_against_an_element_model():
    """Lab arm with a 0.1 kg payload: the open-loop miss matches the element model's."""
    model = HubBeam(tip_lab_arm(0.1, 2e-4), 3)
    w, _, _, _, _ = reduced(model.beam, 3, tip_mass=0.1, tip_inertia=2e-4)
    np.testing.assert_allclose(model.omega, w, rtol=3e-6)
    plan = rest_to_rest(model, np.pi / 2, 2.0)
    miss = nonlinear_miss(plan, "torque")
    fem = angle_miss(plan, 3)
    assert miss.angle_error == pytest.approx(fem, rel=1e-3)
    assert abs(miss.angle_error) > 1e-6


# -- Coulomb hub friction: stick and slip ---------------------------------------------------------


def _coulomb_arm(cf: float, modes: int = 1, EI: float = 1840.0) -> HubBeam:
    """A stiff arm (nearly rigid: the checks below are the rigid body's) with Coulomb
    friction ``cf`` [N m] at the hub."""
    beam = Beam(length=1.0, EI=EI, rho=0.54, offset=0.04, hub_inertia=0.1, hub_friction=(0.0, cf))
    return HubBeam(beam, modes)


def _constant(value: float):
    return lambda t: np.full(np.shape(t), value)


def test_coulomb_friction_stops_a_coasting_hub_and_holds_it():
    """No torque, the hub spinning at 0.1 rad/s: friction stops it after the rigid body's
    distance r0^2 J / (2 cf) and then holds it at rest (the friction's sign flipping at
    rest made the solver crawl: a plan's open-loop check never ended)."""
    model = _coulomb_arm(0.05)
    J = model.beam.total_inertia
    x = simulate_nonlinear(model, _constant(0.0), model.state(0.0, 0.1), (0.0, 1.0))
    assert x[1] == 0.0
    assert x[0] == pytest.approx(0.1**2 * J / (2 * 0.05), rel=1e-4)


def test_coulomb_friction_holds_below_breakaway_and_slides_above():
    model = _coulomb_arm(0.05)
    J = model.beam.total_inertia
    held = simulate_nonlinear(model, _constant(0.04), model.state(0.0), (0.0, 1.0))
    assert np.all(held == 0.0)  # the friction holds the hub: nothing moves
    slid = simulate_nonlinear(model, _constant(0.06), model.state(0.0), (0.0, 1.0))
    assert slid[1] == pytest.approx(0.01 / J, rel=0.01)  # the rigid body's, to the beam's swing
    # sliding all along, the angular momentum about the axis gains (tau - cf) t exactly
    _, rate, q, qd = model.physical(slid)
    momentum = NonlinearModel.of(model, "consistent").momentum(rate, q, qd)
    assert momentum == pytest.approx(0.01, rel=1e-8)


def test_nonlinear_check_with_coulomb_friction_finishes():
    """The reviewed case (hubbeam slew with hub_friction = [0.01, 0.02] ran for minutes)."""
    beam = Beam(
        length=1.0, EI=18.4, rho=0.54, offset=0.04, hub_inertia=0.1, hub_friction=(0.01, 0.02)
    )
    m = rest_to_rest(HubBeam(beam, 4), np.pi / 2, 2.0)
    check = nonlinear_check(m)
    assert check.within
    assert abs(check.angle_error) < 1e-3


def test_simulate_nonlinear_names_bad_arguments():
    x0 = MODEL.state(0.0)
    for kwargs, words in [
        ({"rtol": float("nan")}, "rtol"),
        ({"rtol": 0.0}, "rtol"),
        ({"rtol": -1.0}, "rtol"),
        ({"rtol": "a"}, "rtol"),
        ({"atol": float("nan")}, "atol"),
        ({"atol": 0.0}, "atol"),
    ]:
        with pytest.raises(ValueError, match=words):
            simulate_nonlinear(MODEL, ZERO, x0, (0.0, 1.0), **kwargs)
    with pytest.raises(ValueError, match="t_span"):
        simulate_nonlinear(MODEL, ZERO, x0, (0.0, 1e300))
    with pytest.raises(TypeError, match="drive"):
        simulate_nonlinear(MODEL, None, x0, (0.0, 1.0))
    with pytest.raises(ValueError, match="drive must return finite"):
        simulate_nonlinear(MODEL, lambda t: np.full(np.shape(t), np.nan), x0, (0.0, 1.0))


def test_nonlinear_checks_name_a_bad_plan_and_rate():
    with pytest.raises(TypeError, match="maneuver"):
        nonlinear_miss(None)
    with pytest.raises(TypeError, match="plan"):
        nonlinear_check(1.0)
    with pytest.raises(ValueError, match="rate"):
        spinning_frequencies(MODEL, 1e300)


def test_coulomb_friction_at_the_threshold_sticks_instead_of_looping():
    """At breakaway the torque asked of the friction equals it: a slide of zero length
    followed, over and over, until MAX_FRICTION_PHASES (found by a review session): a
    constant torque of exactly f holds the hub, and a vibrating beam whose reaction hovers
    at f ends with the hub at rest."""
    arm = dataclasses.replace(lab_arm(), hub_friction=(0.0, 0.02))
    model = HubBeam(arm, 1)
    x = simulate_nonlinear(model, _constant(0.02), model.state(0.0), (0.0, 1.0))
    assert np.all(x == 0.0)
    model = HubBeam(dataclasses.replace(lab_arm(), hub_friction=(0.0, 0.002)), 2)
    x0 = np.zeros(model.n_states)
    x0[2] = 0.01
    x = simulate_nonlinear(model, _constant(0.0), x0, (0.0, 30.0))
    assert x[1] == 0.0 and np.all(np.isfinite(x))
