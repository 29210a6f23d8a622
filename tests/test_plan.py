"""Every planner returns a plan of one contract (hubbeam.plan), checked the same way.

Each plan is simulated by the independent simulator (hubbeam.simulate, which shares no code
with the planners) and its reported state, torque and physical outputs are compared with
what the simulator and the model's own formulas give; outside [t0, t1] every plan coasts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hubbeam import (
    FreeMotionBlend,
    HubBeam,
    MinimalTransition,
    RobustPolynomial,
    SmoothTransition,
    free_response,
    lab_arm,
    minimum_energy,
    rest_to_rest,
    shaped_rest_to_rest,
    simulate,
    steer,
)
from hubbeam.plan import Plan, check_plan

MODEL = HubBeam(lab_arm(), 2)
X0 = MODEL.state()
X1 = MODEL.state(theta=math.radians(45))


def _python_control():
    pytest.importorskip("control")
    from hubbeam.pycontrol import point_to_point

    return point_to_point(MODEL, X0, X1, 0.0, 2.0)


def _optimal():
    from hubbeam.optimal import Optimal

    return Optimal(objective="energy")


PLANNERS = {
    "paper": lambda: rest_to_rest(MODEL, math.radians(45), 2.0),
    "smooth-blend": lambda: rest_to_rest(
        MODEL, math.radians(45), 2.0, trajectory=FreeMotionBlend(SmoothTransition(2.0))
    ),
    "minimal-blend": lambda: steer(
        MODEL,
        MODEL.state(q=[1e-3, 0.0]),
        X1,
        0.0,
        2.0,
        trajectory=FreeMotionBlend(MinimalTransition()),
    ),
    "robust": lambda: rest_to_rest(MODEL, math.radians(45), 2.0, trajectory=RobustPolynomial(2)),
    "gramian": lambda: minimum_energy(MODEL, X0, X1, 0.0, 2.0),
    "zvd-bang-bang": lambda: shaped_rest_to_rest(MODEL, math.radians(45), 1.5, shaper="zvd"),
    "zv-smooth": lambda: shaped_rest_to_rest(
        MODEL, math.radians(45), 1.5, shaper="zv", profile="smooth"
    ),
    "python-control": _python_control,
    "optimal": lambda: rest_to_rest(MODEL, math.radians(45), 2.0, trajectory=_optimal()),
}


@pytest.fixture(scope="module", params=sorted(PLANNERS))
def plan(request):
    return PLANNERS[request.param]()


def test_contract_attributes(plan):
    check_plan(plan)
    assert isinstance(plan, Plan)
    assert plan.t1 > plan.t0
    assert plan.verification is None or plan.verification.passed


def test_control_is_zero_outside_and_keeps_the_shape(plan):
    t = np.array([[plan.t0 - 1.0, plan.t0 - 1e-6], [plan.t1 + 1e-6, plan.t1 + 5.0]])
    v = plan.control(t)
    assert v.shape == t.shape and np.all(v == 0.0)
    inside = np.linspace(plan.t0, plan.t1, 7).reshape(7, 1)
    assert plan.control(inside).shape == (7, 1)


def test_state_agrees_with_the_independent_simulator(plan):
    t = np.linspace(plan.t0, plan.t1, 9)
    brk = getattr(plan, "breakpoints", None)
    sim = simulate(plan.model, plan.control, plan.x0, (plan.t0, plan.t1), t, breakpoints=brk)
    x = plan.state(t)
    scale = max(np.linalg.norm(plan.x0), np.linalg.norm(plan.x1))
    assert x.shape == (plan.model.n_states, t.size)
    assert np.max(np.abs(x - sim.x)) <= 1e-8 * scale


def test_state_outside_is_the_free_motion(plan):
    before = np.array([plan.t0 - 2.0, plan.t0 - 0.1])
    np.testing.assert_allclose(
        plan.state(before), free_response(plan.model, plan.x0, before, plan.t0), atol=1e-15
    )
    after = np.array([plan.t1 + 0.1, plan.t1 + 3.0])
    end = plan.state(np.array([plan.t1]))[:, 0]
    np.testing.assert_allclose(
        plan.state(after), free_response(plan.model, end, after, plan.t1), atol=1e-12
    )


def test_physical_outputs_follow_from_the_state(plan):
    t = np.linspace(plan.t0, plan.t1, 11).reshape(11, 1)
    x = plan.state(t.ravel())
    m = plan.model
    v = plan.control(t.ravel())  # plans report the mode-acceleration corrected values
    torque, tip, moment = m.torque(v, x), m.tip_deflection(x, v), m.root_moment(x, v)
    extra = getattr(plan, "unmodelled_response", None)
    if extra is not None:  # and a Maneuver their dynamic share (docs/theory.md 12.8)
        torque = torque + extra("torque", t.ravel())
        tip = tip + extra("tip_deflection", t.ravel())
        moment = moment + extra("root_moment", t.ravel())
    np.testing.assert_allclose(plan.torque(t).ravel(), torque, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(plan.tip_deflection(t).ravel(), tip, atol=1e-15)
    np.testing.assert_allclose(plan.root_moment(t).ravel(), moment, atol=1e-12)
    assert plan.torque(t).shape == t.shape


def test_check_plan_names_what_is_missing():
    class Half:
        t0, t1 = 0.0, 1.0

        def control(self, t):
            return np.zeros_like(t)

    with pytest.raises(TypeError, match=r"'model'.*'state'"):
        check_plan(Half())


def _model_entry_points():
    """Every public entry point that takes a model first, called with valid other arguments."""
    import hubbeam
    from hubbeam.gramian import gramian_closed_form

    zero = np.zeros(4)
    return {
        "steer": lambda m: hubbeam.steer(m, zero, zero, 0.0, 1.0),
        "rest_to_rest": lambda m: hubbeam.rest_to_rest(m, 1.0, 1.0),
        "minimum_energy": lambda m: hubbeam.minimum_energy(m, zero, zero, 0.0, 1.0),
        "gramian_closed_form": lambda m: gramian_closed_form(m, 1.0),
        "shaped_rest_to_rest": lambda m: hubbeam.shaped_rest_to_rest(m, 1.0, 1.0),
        "fastest_slew": lambda m: hubbeam.fastest_slew(m, 1.0, max_torque=1.0),
        "simulate": lambda m: hubbeam.simulate(m, lambda t: 0.0 * t, zero, (0.0, 1.0)),
        "simulate_torque": lambda m: hubbeam.simulate_torque(m, [0.0, 0.0], 100.0, zero),
        "simulate_nonlinear": lambda m: hubbeam.simulate_nonlinear(
            m, lambda t: 0.0 * t, zero, (0.0, 1.0)
        ),
        "free_response": lambda m: hubbeam.free_response(m, zero, [0.0, 1.0]),
    }


@pytest.mark.parametrize("name", sorted(_model_entry_points()))
@pytest.mark.parametrize("wrong", ["model", None, 3.0])
def test_a_model_of_the_wrong_type_is_one_type_error(name, wrong):
    """fastest_slew, simulate_torque and simulate_nonlinear failed with an AttributeError,
    minimum_energy and shaped_rest_to_rest with a ValueError."""
    with pytest.raises(TypeError, match=r"^model must be a hubbeam\.HubBeam, got "):
        _model_entry_points()[name](wrong)
