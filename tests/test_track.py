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


def test_unresolvable_sensor_noise_is_named():
    small = hb.rest_to_rest(hb.HubBeam(hb.lab_arm(), 4), 0.05, 2.0)
    with pytest.raises(ValueError, match=r"counts=1048576.*strain_noise") as err:
        track(small, Truth(modes=6), counts=2**20, strain_noise=0.0, margins=False)
    assert "Traceback" not in str(err.value)


# -- the consistent nonlinear truth ---------------------------------------------------------
# The nonlinear truth integrates all its modes with an explicit solver, so its cost grows
# with its fastest mode: the tests use 6 to 12 modes (benchmarks/track_corners.py
# --convergence: the lab arm's figures are converged to a few parts in 1e5 at 12-16 modes).


def _small_slew(angle: float, counts: int) -> tuple[object, object]:
    """The same small slew tracked on the linear and the nonlinear 5-mode truth."""
    small = hb.rest_to_rest(hb.HubBeam(hb.lab_arm(), 4), angle, 2.0)
    return tuple(
        track(
            small,
            Truth(modes=5, nonlinear=nl),
            counts=counts,
            duration_after=0.5,
            margins=False,
        )
        for nl in (False, True)
    )


def test_nonlinear_truth_is_the_linear_one_at_small_angles():
    # Every term the consistent model adds to (2.1) (docs/theory.md 10.6) is cubic in the
    # motion: theta'^2 E q in the beam equations, rho q.E q theta'' and 2 rho theta' q.E q' in
    # the hub's. A rest-to-rest plan scales with its angle A (theta, theta', q and the torque
    # all ~ A), so without feedback the nonlinear truth differs from the linear one by
    # C A^3 + (integration error): halving A divides the difference by 8. At 90 deg the
    # open-loop miss is 4e-5 rad (4e-5 m at the tip), so C ~ 1e-5 m/rad^3 and at A = 0.1 rad
    # the difference is ~1e-8 m, 1e-7 of the tip's travel (0.1 m), far above the integration
    # error (1e-10 relative).
    lt = hb.lab_arm().length + hb.lab_arm().offset
    counts = 2**18
    lin_a, nl_a = _small_slew(0.1, counts)
    lin_b, nl_b = _small_slew(0.05, counts)
    open_a = float(np.max(np.abs(nl_a.open.tip_error - lin_a.open.tip_error)))
    open_b = float(np.max(np.abs(nl_b.open.tip_error - lin_b.open.tip_error)))
    assert 1e-10 <= open_a <= 1e-6 * 0.1 * lt
    assert 8.0 / 1.25 <= open_a / open_b <= 8.0 * 1.25, (open_a, open_b)
    # With feedback the loop is linear but for the encoder's rounding: a difference of 1e-8
    # rad flips a reading now and then, which the loop answers like a one-count error, so the
    # closed loops agree to about one count at the tip, (l + d) 2 pi / counts (2.5e-5 m).
    closed = float(np.max(np.abs(nl_a.closed.tip_error - lin_a.closed.tip_error)))
    assert closed <= lt * 2.0 * math.pi / counts, closed


def test_nonlinear_truth_open_loop_is_what_simulate_nonlinear_gives(plan):
    # the same torque samples, each held over its step, through
    # hubbeam.nonlinear.simulate_nonlinear (its own right-hand side, state conversions and
    # tolerances) one step at a time, against the loop's truth without feedback
    from hubbeam.nonlinear import simulate_nonlinear

    truth = Truth(modes=6, nonlinear=True)
    r = track(plan, truth, rate=500, margins=False, duration_after=0.5)
    true = truth_model(plan.model, truth)
    th0, rt0, q0, qd0 = plan.model.physical(np.asarray(plan.x0, dtype=float))
    q, qd = np.zeros(true.n_modes), np.zeros(true.n_modes)
    q[:4], qd[:4] = q0, qd0
    x = true.state(float(th0), float(rt0), q, qd)
    t = r.open.t
    for k in range(t.size - 1):
        u = float(r.open.torque[k])
        x = simulate_nonlinear(
            true, lambda s, u=u: np.full(np.shape(s), u), x, (t[k], t[k + 1]), hub="torque"
        )
    assert abs(x[0] - plan.x1[0] - r.open.hub_error[-1]) <= 1e-10
    assert abs(float(true.tip_deflection(x)) - r.open.tip_deflection[-1]) <= 1e-12
    assert float(true.elastic_energy(x)) == pytest.approx(r.open.energy[-1], rel=1e-6)
    # the leftover is the nonlinear model's: the linear truth's is 3e-23 J, a hub miss of 3e-13
    assert r.open_loop_residual_energy > 1e-15 and abs(r.open.hub_error[-1]) > 1e-5


def test_default_case_settles_on_the_nonlinear_truth(plan):
    r = track(
        plan,
        Truth(modes=12, nonlinear=True),
        rate=1000,
        sensors=("encoder", "root_strain"),
        counts=4096,
        strain_noise=0.01,
        thickness=0.004,
        margins=False,
    )
    assert r.settled and r.settling_time <= 0.5
    late = r.closed.t >= r.t1 + 0.5
    assert np.all(np.abs(r.closed.tip_error[late]) <= 1e-3)
    assert r.peak_tip_error_after <= 1e-3
    # what the feedforward leaves on the nonlinear truth: the hub misses by 4e-5 rad
    assert 1e-5 <= abs(r.open.hub_error[-1]) <= 1e-4


def test_nonlinear_field_is_checked():
    assert Truth().nonlinear is False
    with pytest.raises(TypeError, match="nonlinear"):
        Truth(nonlinear="yes")


@pytest.mark.parametrize(
    ("kwargs", "error", "name"),
    [
        ({"seed": -1}, ValueError, "seed"),
        ({"seed": 1.5}, ValueError, "seed"),
        ({"seed": "a"}, ValueError, "seed"),
        ({"strain_noise": 1e300}, ValueError, "strain_noise"),
        ({"thickness": 1e300}, ValueError, "thickness"),
        ({"thickness": 1e-300}, ValueError, "thickness"),
        ({"band": 1e300}, ValueError, "band"),
        ({"window": 1e300}, ValueError, "window"),
        ({"duration_after": 1e300}, ValueError, "duration_after"),
        ({"truth": Truth(modes=2)}, ValueError, "truth"),
        ({"margins": "no"}, TypeError, "margins"),
        ({"progress": 5}, TypeError, "progress"),
        ({"sensors": 5}, TypeError, "sensors"),
    ],
)
def test_every_argument_is_checked_and_named(plan, kwargs, error, name):
    # each of these reached numpy (SeedSequence, OverflowError, "Maximum allowed size
    # exceeded", a broadcast error) or was taken silently
    with pytest.raises(error, match=rf"^{name}") as err:
        track(plan, **({"truth": Truth(modes=6), "margins": False} | kwargs))
    assert "Traceback" not in str(err.value)
