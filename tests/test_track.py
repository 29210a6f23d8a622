"""Feedback tracking: the lab arm, 4 modes, 90 deg in 2 s, on a 60-mode truth at 1 kHz with
a 4096-count encoder and a 1% strain gauge noise; the tip settles within +-1 mm by
t1 + 0.5 s in every corner (EI -10%/0/+10%, and payloads 0.05 and 0.1 kg where the beam
has a tip mass)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import hubbeam as hb
from hubbeam.track import Truth, track, truth_model

HAS_TIP_MASS = "tip_mass" in {f.name for f in dataclasses.fields(hb.Beam)}


@pytest.fixture(scope="module")
def plan():
    return hb.rest_to_rest(hb.HubBeam(hb.lab_arm(), 4), math.pi / 2, 2.0)


def _corner(plan, stiffness, payload):
    return track(
        plan,
        Truth(modes=60, stiffness=stiffness, payload=payload),
        rate=1000,
        sensors=("encoder", "root_strain"),
        controller="lqr",
        counts=4096,
        strain_noise=0.01,
        thickness=0.004,
        margins=False,
    )


@pytest.mark.parametrize("payload", [0.0, 0.05, 0.1])
@pytest.mark.parametrize("stiffness", [0.9, 1.0, 1.1])
def test_tip_settles_within_a_millimetre_in_every_corner(plan, stiffness, payload):
    if payload > 0 and not HAS_TIP_MASS:
        pytest.skip("payload corners need Beam.tip_mass")
    r = _corner(plan, stiffness, payload)
    assert r.settled, (r.settling_time, r.peak_tip_error_after)
    assert r.peak_tip_error_after <= 1e-3
    late = r.closed.t >= r.t1 + 0.5
    assert np.all(np.abs(r.closed.tip_error[late]) <= 1e-3)  # the report's own figure
    assert math.isfinite(r.open_loop_residual_energy)  # what is left without feedback


def test_margins_of_the_nominal_loop(plan):
    r = track(plan, Truth(modes=8), rate=1000, thickness=0.004)
    m = r.margins
    assert m["closed_loop_stable"]
    assert m["gain_margin"] > 2.0 and m["phase_margin"] > 30.0 and m["stability_margin"] > 0.4


def test_feedback_recovers_what_the_feedforward_misses(plan):
    # a hub twice as heavy: the planned torque alone leaves the hub far from its target
    beam = hb.lab_arm()
    heavy = hb.HubBeam(dataclasses.replace(beam, hub_inertia=0.2), 40)
    r = track(plan, heavy, rate=1000, thickness=0.004)
    assert r.open_loop_peak_tip_error_after > 0.05
    assert r.settled and r.peak_tip_error_after <= 1e-3
    # the open loop is the planned torque itself, replayed
    np.testing.assert_allclose(r.open.torque[:2001], plan.sample(1000).torque, rtol=0, atol=0)


def test_saturation_bounds_the_torque(plan):
    r = track(plan, Truth(modes=20, stiffness=0.9), max_torque=2.0, margins=False)
    assert r.peak_torque <= 2.0
    assert np.max(np.abs(r.closed.torque)) <= 2.0


def test_encoder_only_and_reproducible(plan):
    a = track(plan, Truth(modes=20), sensors=("encoder",), margins=False)
    b = track(plan, Truth(modes=20), sensors=("encoder",), margins=False)
    np.testing.assert_array_equal(a.closed.tip_error, b.closed.tip_error)


def test_truth_model_scales_and_refuses_what_the_beam_lacks(plan):
    true = truth_model(plan.model, Truth(modes=10, stiffness=1.21))
    np.testing.assert_allclose(true.omega[:4], 1.1 * plan.model.omega, rtol=1e-12)
    if not HAS_TIP_MASS:
        with pytest.raises(ValueError, match="tip mass"):
            truth_model(plan.model, Truth(payload=0.1))


def test_bad_arguments_are_named(plan):
    with pytest.raises(ValueError, match="sensors"):
        track(plan, sensors=("camera",))
    with pytest.raises(ValueError, match="controller"):
        track(plan, controller="pid")
    with pytest.raises(ValueError, match="rate"):
        track(plan, rate=-1)
    with pytest.raises(ValueError, match="stiffness"):
        Truth(stiffness=0)
    with pytest.raises(TypeError, match="truth"):
        track(plan, truth="60 modes")
