"""nonlinear_steer: the corrected plan ends at rest on the nonlinear arm (its own simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from hubbeam import HubBeam, lab_arm, nonlinear_steer, rest_to_rest
from hubbeam.nonlinear import nonlinear_miss


@pytest.mark.parametrize(("duration", "bound"), [(2.0, 1e-9), (1.0, 1e-8)])
def test_servo_slew_ends_at_rest(duration, bound):
    plan = rest_to_rest(HubBeam(lab_arm(), 4), np.pi / 2, duration)
    before = nonlinear_miss(plan, "servo").tip_vibration
    fixed = nonlinear_steer(plan, "servo")
    report = fixed.trajectory.report
    assert fixed.verification.passed  # still exact for the linear model
    again = nonlinear_miss(fixed, "servo")  # measured once more, independently of the report
    assert again.tip_vibration <= bound < before
    assert report.corrections <= 6
    assert fixed.trajectory.name.startswith("nonlinear-corrected(truth=servo")


def test_torque_truth_ends_at_the_target():
    """The nonlinear arm's own torque along the corrected plan, applied open loop."""
    plan = rest_to_rest(HubBeam(lab_arm(), 4), np.pi / 2, 2.0)
    before = nonlinear_miss(plan, "torque")
    fixed = nonlinear_steer(plan, "torque")
    report = fixed.trajectory.report
    assert report.miss.hub == "torque"
    assert abs(report.miss.angle_error) <= 1e-9 < abs(before.angle_error)
    assert report.miss.tip_vibration <= 1e-9
    # the torque differs from the linear model's by the nonlinear terms, which are small
    t = np.linspace(fixed.t0, fixed.t1, 401)
    gap = np.max(np.abs(report.torque(t) - fixed.torque(t)))
    assert 1e-6 < gap < 1e-2 * np.max(np.abs(fixed.torque(t)))


def test_bad_truth():
    plan = rest_to_rest(HubBeam(lab_arm(), 2), 0.1, 2.0)
    with pytest.raises(ValueError, match="truth"):
        nonlinear_steer(plan, "motor")


@pytest.fixture(scope="module")
def short_plan():
    return rest_to_rest(HubBeam(lab_arm(), 3), 1.0, 2.0)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"tol": 0}, "tol"),
        ({"tol": -1}, "tol"),
        ({"tol": float("nan")}, "tol"),
        ({"tol": 1e-300}, "tol must be at least 1e-15"),
        ({"tol": "a"}, "tol"),
        ({"max_corrections": 0}, "max_corrections"),
        ({"max_corrections": -1}, "max_corrections"),
        ({"max_corrections": 1.5}, "max_corrections"),
    ],
)
def test_bad_tol_and_max_corrections(short_plan, kwargs, word):
    with pytest.raises(ValueError, match=word):
        nonlinear_steer(short_plan, **kwargs)
