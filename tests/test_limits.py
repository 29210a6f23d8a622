"""Torque and stress limits: the fastest verified slew within them."""

from __future__ import annotations

import numpy as np
import pytest

from hubbeam import FreeMotionBlend, HubBeam, SmoothTransition, lab_arm, rest_to_rest
from hubbeam.limits import fastest_slew, peaks

MODEL = HubBeam(lab_arm(), 4)


def dense_peak(m, f) -> float:
    t = np.linspace(m.t0, m.t1, 20001)
    return float(np.max(np.abs(f(t))))


@pytest.mark.parametrize(
    "limits",
    [
        {"max_torque": 1.0},
        {"max_tip_deflection": 5e-3},
        {"max_torque": 1.0, "max_root_moment": 0.4},
    ],
)
def test_fastest_slew_is_tight(limits):
    m = fastest_slew(MODEL, np.pi / 2, **limits, duration_tol=1e-3)
    assert m.verification.passed
    checks = {
        "max_torque": m.torque,
        "max_root_moment": m.root_moment,
        "max_tip_deflection": m.tip_deflection,
    }
    for key, value in limits.items():
        assert dense_peak(m, checks[key]) <= value * (1 + 1e-9)
    # a slew 1% faster breaks at least one limit (checked by dense sampling, independently)
    faster = rest_to_rest(MODEL, np.pi / 2, 0.99 * m.duration)
    fchecks = {
        "max_torque": faster.torque,
        "max_root_moment": faster.root_moment,
        "max_tip_deflection": faster.tip_deflection,
    }
    assert any(dense_peak(faster, fchecks[k]) > v for k, v in limits.items())


def test_torque_limit_holds_on_the_many_mode_arm():
    """``fastest_slew(N = 1, max_torque=1)`` reported 0.99988 N m, but the 100-mode arm
    under its control needed 1.00264 N m: the plan's torque lacked the unmodelled modes'
    dynamic share. Checked on an independent simulation of that arm."""
    from hubbeam import simulate

    model = HubBeam(lab_arm(), 1)
    m = fastest_slew(model, 1.0, max_torque=1.0)
    many = HubBeam(lab_arm(), 100)
    t = np.linspace(m.t0, m.t1, 40001)
    sim = simulate(many, m.control, np.zeros(many.n_states), (m.t0, m.t1), times=t)
    assert np.max(np.abs(many.torque(m.control(t), sim.x))) <= 1.0 * (1 + 1e-6)
    assert m.peak_torque <= 1.0


def test_peaks_match_dense_sampling():
    m = rest_to_rest(MODEL, 1.0, 2.0)
    p = peaks(m)
    assert p["torque"] == pytest.approx(dense_peak(m, m.torque), rel=1e-4)
    assert p["root_moment"] == pytest.approx(dense_peak(m, m.root_moment), rel=1e-4)
    assert p["tip_deflection"] == pytest.approx(dense_peak(m, m.tip_deflection), rel=1e-4)


def test_smooth_family_is_faster_within_the_same_torque():
    paper = fastest_slew(MODEL, np.pi / 2, max_torque=1.0)
    smooth = fastest_slew(
        MODEL, np.pi / 2, max_torque=1.0, trajectory=FreeMotionBlend(SmoothTransition(3.0))
    )
    assert smooth.duration < paper.duration


def test_bad_arguments():
    with pytest.raises(ValueError, match="at least one"):
        fastest_slew(MODEL, 1.0)
    with pytest.raises(ValueError, match="max_torque"):
        fastest_slew(MODEL, 1.0, max_torque=-1.0)
    with pytest.raises(ValueError, match="angle"):
        fastest_slew(MODEL, 0.0, max_torque=1.0)
    with pytest.raises(ValueError, match="no slew"):
        fastest_slew(MODEL, 1.0, max_torque=1e-9, max_duration=8.0)
    # below float64's spacing of durations the bisection never ended (found by a review)
    for tol in (1e-16, 1e-13, 0.0, 1.0):
        with pytest.raises(ValueError, match="duration_tol"):
            fastest_slew(MODEL, 1.0, max_torque=1.0, duration_tol=tol)


def test_max_duration_is_searched_up_to_itself():
    """A limit met only near max_duration (not a power of two) is found, not refused."""
    m = fastest_slew(MODEL, np.pi / 2, max_torque=0.12, max_duration=9.0)  # needs ~8.66 s
    assert 8.0 < m.duration <= 9.0
    assert dense_peak(m, m.torque) <= 0.12 * (1 + 1e-9)
    with pytest.raises(ValueError, match=r"max_duration=0\.3"):
        fastest_slew(MODEL, np.pi / 2, max_tip_deflection=0.5, max_duration=0.3)


def test_tip_limit_needs_no_hub_inertia():
    from hubbeam import Beam

    model = HubBeam(Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5), 2)
    m = fastest_slew(model, 1.0, max_tip_deflection=0.05)
    assert dense_peak(m, m.tip_deflection) <= 0.05 * (1 + 1e-9)


def test_loose_limits_stop_at_the_fastest_verifiable_plan():
    """A limit that any slew meets: the answer is the fastest plan that still verifies."""
    m = fastest_slew(HubBeam(lab_arm(), 2), 1.0, max_tip_deflection=1e6, duration_tol=0.05)
    assert m.verification.passed and m.duration < 0.1


def test_duration_cannot_be_passed_through():
    with pytest.raises(ValueError, match="duration"):
        fastest_slew(MODEL, 1.0, max_torque=1.0, duration=2.0)


# -- the hub acceleration limit and the optimal family ----------------------------------------


def test_max_acceleration_for_the_paper_family():
    m = fastest_slew(MODEL, np.pi / 2, max_acceleration=3.0, duration_tol=1e-3)
    assert dense_peak(m, m.control) <= 3.0 * (1 + 1e-9)
    faster = rest_to_rest(MODEL, np.pi / 2, 0.99 * m.duration)
    assert dense_peak(faster, faster.control) > 3.0
    assert peaks(m, ("acceleration",))["acceleration"] <= 3.0 * (1 + 1e-9)


def test_wie_bernstein_benchmark_within_one_percent():
    """Two unit masses, unit spring, |u| <= 1, distance 1: T* = 4.2179 s (bang-bang optimum).

    In (2.1) terms v = u/2 (mean position), one mode omega = sqrt(2) with b = 2.
    """
    from hubbeam import simulate
    from hubbeam.optimal import Optimal

    model = HubBeam.from_modal([np.sqrt(2.0)], [2.0])
    m = fastest_slew(
        model,
        1.0,
        max_acceleration=0.5,
        trajectory=Optimal(smooth=0, degree=40),
        duration_tol=1e-3,
    )
    t_star = 4.2179
    assert t_star * (1 - 1e-3) <= m.duration <= 1.01 * t_star  # never below the optimum
    assert dense_peak(m, m.control) <= 0.5
    sim = simulate(model, m.control, np.zeros(4), (m.t0, m.t1))
    assert np.linalg.norm(sim.x_final - np.array([1.0, 0.0, 0.0, 0.0])) <= 1e-9


def test_optimal_family_is_faster_within_the_same_torque():
    from hubbeam import simulate
    from hubbeam.optimal import Optimal

    model = HubBeam(lab_arm(), 2)
    truth = HubBeam(lab_arm(), 6)
    fam = Optimal(objective="torque", truth_modes=6, degree=40)
    m = fastest_slew(model, np.pi / 2, max_torque=1.0, trajectory=fam, duration_tol=2e-3)
    paper = fastest_slew(model, np.pi / 2, max_torque=1.0, duration_tol=2e-3)
    assert m.duration < 0.8 * paper.duration
    # the limit holds on the simulated truth model, densely
    t = np.linspace(m.t0, m.t1, 40001)
    sim = simulate(truth, m.control, np.zeros(truth.n_states), (m.t0, m.t1), times=t)
    assert np.max(np.abs(truth.torque(m.control(t), sim.x))) <= 1.0
    # and a rigid body of the arm's inertia needs at least 2 sqrt(J angle / tau) (bang-bang)
    rigid = 2 * np.sqrt(lab_arm().total_inertia * (np.pi / 2) / 1.0)
    assert m.duration >= rigid
    # the final plan is the quietest member within the limit, not the least-torque one
    from hubbeam.sensitivity import sensitivity

    loud = rest_to_rest(model, np.pi / 2, m.duration, trajectory=fam.replace(max_torque=1.0))
    quiet_energy = sensitivity(m, band=0.0, points=1, truth_modes=6).residual_energy[0]
    loud_energy = sensitivity(loud, band=0.0, points=1, truth_modes=6).residual_energy[0]
    assert quiet_energy < 0.5 * loud_energy  # measured 0.27 (2 modes, 40 points, 6-mode truth)


# -- the drive's time grid and early refusals ----------------------------------------------


def test_time_step_rounds_the_duration_up_to_the_grid():
    import math

    from hubbeam import HubBeam, fastest_slew, lab_arm

    model = HubBeam(lab_arm(), 3)
    free = fastest_slew(model, math.pi / 2, max_torque=2.0)
    grid = fastest_slew(model, math.pi / 2, max_torque=2.0, time_step=0.001)
    k = round(grid.duration / 0.001)
    assert grid.duration == k * 0.001
    assert free.duration <= grid.duration < free.duration + 0.001 + 1e-12
    assert grid.peak_torque <= 2.0


def test_limits_needing_more_than_max_duration_are_refused_before_searching():
    import math

    import pytest

    from hubbeam import HubBeam, fastest_slew, lab_arm

    model = HubBeam(lab_arm(), 4)
    with pytest.raises(ValueError, match="max_duration"):
        fastest_slew(model, math.pi / 2, max_tip_deflection=1e-12)
    with pytest.raises(ValueError, match="max_duration"):
        fastest_slew(model, math.pi / 2, max_torque=1e-6, max_duration=100.0)
    with pytest.raises(ValueError, match="time_step"):
        fastest_slew(model, math.pi / 2, max_torque=2.0, time_step=1e5)


def test_beam_limits_have_a_lower_bound_on_the_duration():
    """``int (T - t) g dt = S angle`` for the root moment and the tip deflection of any
    rest-to-rest plan (the identity behind rigid_lower_bound), checked by quadrature of the
    plan's own outputs; hence ``max |g| >= 2 |S| angle / T^2``."""
    import dataclasses
    import math

    from hubbeam import HubBeam, lab_arm, rest_to_rest
    from hubbeam.limits import rigid_lower_bound
    from hubbeam.numerics import gauss_legendre

    for beam in (lab_arm(), dataclasses.replace(lab_arm(), tip_mass=0.05, damping=0.02)):
        model = HubBeam(beam, 4)
        angle = math.pi / 2
        plan = rest_to_rest(model, angle, 2.0)
        t, w = gauss_legendre(np.linspace(plan.t0, plan.t1, 401), 16)
        t, w = t.ravel(), w.ravel()
        weight = w * (plan.t1 - t)
        s_m = beam.EI * beam.root_moment_static
        s_w = beam.tip_deflection_static
        assert weight @ plan.root_moment(t) == pytest.approx(s_m * angle, rel=1e-8)
        assert weight @ plan.tip_deflection(t) == pytest.approx(s_w * angle, rel=1e-8)
        for key, peak in (("root_moment", plan.peak_root_moment), ("tip", None)):
            if key == "tip":
                key, peak = "tip_deflection", plan.peak_tip_deflection
            # the plan's own peak, as a limit, needs at least the bound: no more than 2 s
            assert rigid_lower_bound(model, angle, {key: peak}) <= 2.0


def test_a_root_moment_limit_beyond_max_duration_is_refused_before_searching():
    import math

    from hubbeam import HubBeam, fastest_slew, lab_arm
    from hubbeam.limits import rigid_lower_bound

    model = HubBeam(lab_arm(), 4)
    bound = rigid_lower_bound(model, math.pi / 2, {"root_moment": 1e-7})
    # |EI S_M| = rho (l^3/3 + d l^2/2) (docs/theory.md 12.6): T^2 >= 2 |EI S_M| angle / limit;
    # the 4-mode sum S_N, used if smaller, is 0.1% below the beam's S_M
    full = math.sqrt(2 * 0.54 * (1 / 3 + 0.04 / 2) * (math.pi / 2) / 1e-7)
    assert 0.998 * full <= bound <= full
    with pytest.raises(ValueError, match="at least 2447 s"):
        fastest_slew(model, math.pi / 2, max_root_moment=1e-7, max_duration=2000.0)
    with pytest.raises(ValueError, match="at least"):
        fastest_slew(model, math.pi / 2, max_tip_deflection=1e-9, max_duration=2000.0)


def test_quasi_static_search_lands_within_tolerance():
    """A root moment limit met only by a slow (quasi-static) slew: the answer meets it and a
    slew shorter by the tolerance does not (the prediction from duration^-2 scaling only
    places the last two plans)."""
    import math

    model = HubBeam(lab_arm(), 2)
    quick = rest_to_rest(model, math.pi / 2, 2.0)
    limit = quick.peak_root_moment * (2.0 / 40.0) ** 2  # about a 40 s slew
    m = fastest_slew(model, math.pi / 2, max_root_moment=limit, duration_tol=1e-3)
    assert 30.0 < m.duration < 50.0
    assert dense_peak(m, m.root_moment) <= limit * (1 + 1e-9)
    shorter = rest_to_rest(model, math.pi / 2, m.duration * (1 - 1e-3))
    assert shorter.peak_root_moment > limit


def test_helpers_name_bad_arguments():
    """on_grid, rigid_lower_bound and peaks raised ZeroDivisionError, OverflowError or a
    KeyError, or returned 0 for a NaN angle or an unknown limit."""
    from hubbeam.limits import on_grid, rigid_lower_bound

    model = HubBeam(lab_arm(), 2)
    for args, word in [
        ((1.0, 0.0), "time_step"),
        ((1.0, -0.1), "time_step"),
        ((1.0, float("inf")), "time_step"),
        ((float("nan"), 0.1), "duration"),
        ((1e308, 1e-308), "time_step"),
    ]:
        with pytest.raises(ValueError, match=word):
            on_grid(*args)
    assert on_grid(1.0, 0.3) == pytest.approx(1.2)
    for angle, limits, word in [
        (1.0, {"torque": 0.0}, "limits\\['torque'\\]"),
        (1.0, {"torque": -1.0}, "limits\\['torque'\\]"),
        (float("nan"), {"torque": 1.0}, "angle"),
        (1.0, {"torq": 1.0}, "unknown quantity 'torq'"),
    ]:
        with pytest.raises(ValueError, match=word):
            rigid_lower_bound(model, angle, limits)
    m = rest_to_rest(model, 1.0, 2.0)
    assert set(peaks(m, "torque")) == {"torque"}
    with pytest.raises(ValueError, match="which"):
        peaks(m, ("t",))
    with pytest.raises(ValueError, match="budget"):
        fastest_slew(model, 1.0, max_torque=1.0, budget=-1.0)
