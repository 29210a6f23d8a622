"""Root moment and tip deflection of a plan: the quasi-static and the dynamic share of the
unmodelled modes (docs/theory.md sections 12.6 and 12.8).

Reference: the plan's control simulated on a truth model of the same beam with many more
modes (the independent simulator), its root moment and tip deflection taken with the truth's
own quasi-static correction (``HubBeam.root_moment(x, v)``, which does not use the dynamic
share under test). What the truth itself leaves out is the dynamic share of its modes above
200 (measured: 200 and 400 modes agree to 9.4e-9 of the peak at N = 1, docs/theory.md
section 12.8); :func:`test_reference_is_converged` checks 100 against 200 modes here.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hubbeam import Beam, lab_arm
from hubbeam.model import HubBeam
from hubbeam.simulate import simulate
from hubbeam.steer import steer
from hubbeam.unmodelled import Jump, series_derivatives, unmodelled_share

T = np.linspace(0.0, 2.0, 2001)
#: Limits of the issue: relative to the reference's peak, for every N.
MOMENT_LIMIT, TIP_LIMIT = 1e-4, 1e-6


@pytest.fixture(scope="module")
def truth():
    return HubBeam(lab_arm(), 200)


def _slew(beam, n, x0=None, angle=math.pi / 2):
    m = HubBeam(beam, n)
    start = np.zeros(m.n_states) if x0 is None else x0
    x1 = np.zeros(m.n_states)
    x1[0] = angle
    return m, steer(m, start, x1, 0.0, 2.0)


def _reference(truth, man, times=T, x0=None):
    start = np.zeros(truth.n_states)
    if x0 is not None:  # the modes above N start at rest
        start[: x0.size] = x0
    brk = [2.0] if times[-1] > 2.0 else None
    ts = simulate(truth, man.control, start, (times[0], times[-1]), times=times, breakpoints=brk)
    v = man.control(times)
    return truth.root_moment(ts.x, v), truth.tip_deflection(ts.x, v)


def _errors(man, ref, ref_tip, times=T):
    scale, tip_scale = np.max(np.abs(ref)), np.max(np.abs(ref_tip))
    err = np.max(np.abs(man.root_moment(times) - ref)) / scale
    tip = np.max(np.abs(man.tip_deflection(times) - ref_tip)) / tip_scale
    return err, tip, scale, tip_scale


@pytest.mark.parametrize("n", range(1, 9))
def test_root_moment_and_tip_against_converged_reference(truth, n):
    m, man = _slew(lab_arm(), n)
    ref, ref_tip = _reference(truth, man)
    err, tip, scale, tip_scale = _errors(man, ref, ref_tip)
    x, v = man.state(T), man.control(T)
    quasi = np.max(np.abs(m.root_moment(x, v) - ref)) / scale
    raw = np.max(np.abs(m.root_moment(x) - ref)) / scale
    assert err <= MOMENT_LIMIT
    assert tip <= TIP_LIMIT
    assert err < raw / 10  # the uncorrected moment is 3.5% low at N = 1, 0.58% at N = 2
    if n <= 2:  # the jumps of the minimal polynomial: the quasi-static share alone is off
        assert err < quasi / 20  # 2.2e-3 at N = 1, 2.0e-6 at N = 2
    # what the plan says it still misses covers what it misses (the reference's own
    # truncation, about 2e-8 of the peak, and the simulator's rounding aside)
    assert err * scale <= man.truncation_bound("root_moment") + 5e-8 * scale
    assert tip * tip_scale <= man.truncation_bound("tip_deflection") + 1e-11 * tip_scale
    assert abs(man.peak_root_moment / scale - 1) <= MOMENT_LIMIT
    # the grid's largest value is below the peak by up to its sampling error (1.7e-6 at N = 2)
    assert 1 - TIP_LIMIT <= man.peak_tip_deflection / tip_scale <= 1 + 1e-5


@pytest.mark.parametrize("n", [1, 2])
def test_optimal_plan(truth, n):
    """The CLI's default family (smooth=2, near bang-bang): no jumps of v or v', but it
    varies as fast as the low unmodelled modes ring (the quasi-static share alone is 2.3%
    off at N = 1): those modes get their exact response."""
    from hubbeam.optimal import Optimal

    m = HubBeam(lab_arm(), n)
    x1 = np.zeros(m.n_states)
    x1[0] = math.pi / 2
    man = steer(m, np.zeros(m.n_states), x1, 0.0, 2.0, trajectory=Optimal())
    ref, ref_tip = _reference(truth, man)
    err, tip, scale, _ = _errors(man, ref, ref_tip)
    quasi = np.max(np.abs(m.root_moment(man.state(T), man.control(T)) - ref)) / scale
    assert err <= MOMENT_LIMIT
    assert tip <= TIP_LIMIT
    assert quasi > 1e-3 and err < quasi / 1000
    assert man.unmodelled.block is not None
    assert err * scale <= man.truncation_bound("root_moment") + 5e-8 * scale


def test_exact_block_against_the_simulator():
    """The exact response of a block of modes (spectral panels) against the simulator, on
    and after the plan, undamped and damped."""
    from hubbeam.unmodelled import exact_block

    beam = lab_arm()
    _, man = _slew(beam, 1)
    modes = beam.modes(8)
    w, b = modes.frequencies[1:], modes.coupling[1:]
    g = beam.EI * modes.root_curvature[1:]
    times = np.linspace(0.0, 2.5, 1251)
    for zeta in (0.0, 0.03):
        blk = exact_block(man.control, 0.0, 2.0, w, b, np.full(w.size, zeta), {"m": g}, 6.0)
        block_model = HubBeam.from_modal(w, b, damping=zeta)
        ts = simulate(
            block_model,
            man.control,
            np.zeros(block_model.n_states),
            (0.0, 2.5),
            times,
            breakpoints=[2.0],
        )
        q = ts.x[2::2] / w[:, None]
        ref = g @ (q - np.outer(b / w**2, man.control(times)))
        assert np.max(np.abs(blk("m", times) - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_reference_is_converged(truth):
    """The 200-mode reference against a 100-mode one, at N = 1 (the largest jumps)."""
    _, man = _slew(lab_arm(), 1)
    ref, ref_tip = _reference(truth, man)
    half, half_tip = _reference(HubBeam(lab_arm(), 100), man)
    scale, tip_scale = np.max(np.abs(ref)), np.max(np.abs(ref_tip))
    # the share the truths leave out falls like M^-2: 200 modes are 4x closer than 100
    assert np.max(np.abs(half - ref)) <= 1e-6 * scale
    assert np.max(np.abs(half_tip - ref_tip)) <= 1e-9 * tip_scale


def test_after_the_end(truth):
    """After t1 the hub coasts and the unmodelled modes ring from both jumps."""
    _, man = _slew(lab_arm(), 1)
    times = np.linspace(0.0, 2.5, 2501)
    ref, ref_tip = _reference(truth, man, times)
    err, tip, _, _ = _errors(man, ref, ref_tip, times)
    late = times > 2.0
    scale = np.max(np.abs(ref))
    assert err <= MOMENT_LIMIT and tip <= TIP_LIMIT
    assert np.max(np.abs(man.root_moment(times[late]) - ref[late])) <= MOMENT_LIMIT * scale
    quasi_late = np.max(np.abs(man.model.root_moment(man.state(times[late])) - ref[late]))
    assert quasi_late > 1e-4 * scale  # there is something to get right after t1


@pytest.mark.parametrize(
    "beam",
    [
        dataclasses.replace(lab_arm(), damping=0.02),
        dataclasses.replace(lab_arm(), tip_mass=0.1),
        dataclasses.replace(lab_arm(), tip_mass=0.05, tip_inertia=1e-4, damping=0.005),
    ],
    ids=["damped", "tip-mass", "tip-body-damped"],
)
@pytest.mark.parametrize("n", [1, 2, 4])
def test_damped_and_tip_body_models(beam, n):
    truth = HubBeam(beam, 100)
    m, man = _slew(beam, n)
    ref, ref_tip = _reference(truth, man)
    err, tip, scale, _ = _errors(man, ref, ref_tip)
    assert err <= MOMENT_LIMIT
    assert tip <= TIP_LIMIT
    quasi = np.max(np.abs(m.root_moment(man.state(T), man.control(T)) - ref)) / scale
    if n == 1:
        assert err < quasi / 20


def test_vibrating_start():
    """The free-motion blend from a vibrating start: the modes above N start at rest."""
    beam = lab_arm()
    truth = HubBeam(beam, 100)
    m = HubBeam(beam, 2)
    x0 = m.state(0.1, 0.2, q=[2e-3, -3e-4], qdot=[0.05, 0.1])
    _, man = _slew(beam, 2, x0=x0)
    assert man.control(np.array([0.0]))[0] != 0.0  # the blend jumps at t0
    ref, ref_tip = _reference(truth, man, x0=x0)
    err, tip, _, _ = _errors(man, ref, ref_tip)
    assert err <= MOMENT_LIMIT
    assert tip <= TIP_LIMIT


def test_export_samples_the_same_corrected_values():
    from hubbeam.export import sample

    _, man = _slew(dataclasses.replace(lab_arm(), hub_inertia=0.1), 1)
    s = sample(man, 500.0, thickness=0.004)
    assert np.allclose(s.root_moment, man.root_moment(s.t), rtol=0, atol=1e-12)
    assert np.allclose(s.tip_deflection, man.tip_deflection(s.t), rtol=0, atol=1e-15)
    ei = man.model.beam.EI
    assert np.allclose(s.root_strain, 0.002 * man.root_moment(s.t) / ei, rtol=1e-12)


def test_series_derivatives_against_the_polynomial():
    """The derivative series of a plan's control against numpy's polynomial derivatives."""
    from numpy.polynomial import chebyshev as C

    _, man = _slew(lab_arm(), 2)
    series = man._control
    d = series_derivatives(series, 3)
    t = np.linspace(0.0, 2.0, 7)
    x = 2.0 * t / 2.0 - 1.0
    c = series.rigid[:, 0]
    for k in range(1, 4):
        assert np.allclose(d(t)[k - 1], C.chebval(x, C.chebder(c, k)), rtol=1e-12, atol=0)


def test_single_jump_is_the_exact_step_response():
    """A step of v (one jump, nothing smooth): each mode's exact response is
    b v (1 - cos(omega t)) / omega^2, so the modes above N add -b g v cos(omega t)/omega^2."""
    beam = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.0)
    model = HubBeam(beam, 1)
    share = unmodelled_share(model, (Jump(0.0, (1.0,)),), 1.0, rtol=1e-12, max_modes=40)
    big = beam.modes(share.modes_used)
    t = np.linspace(0.0, 3.0, 301)
    w, b, g = big.frequencies[1:], big.coupling[1:], big.root_curvature[1:]
    expect = -(g * b / w**2) @ np.cos(np.outer(w, t))
    assert np.allclose(share("root_moment", t), expect, rtol=0, atol=1e-9 * np.abs(expect).max())
    assert np.all(share("root_moment", np.array([-1.0])) == 0.0)  # nothing before the jump


def test_modal_data_models_and_bad_quantity():
    model = HubBeam.from_modal([3.0, 9.0], [1.0, 0.5])
    x1 = np.zeros(model.n_states)
    x1[0] = 1.0
    man = steer(model, np.zeros(model.n_states), x1, 0.0, 2.0)
    assert man.unmodelled is None
    assert np.all(man.unmodelled_response("root_moment", T) == 0.0)
    assert math.isnan(man.truncation_bound("root_moment"))
    _, plan = _slew(lab_arm(), 2)
    with pytest.raises(ValueError, match="quantity"):
        plan.unmodelled_response("shear", T)
    no_hub = HubBeam(dataclasses.replace(lab_arm(), hub_inertia=None), 2)
    _, plan = _slew(no_hub.beam, 2)
    with pytest.raises(ValueError, match="hub inertia"):
        plan.unmodelled_response("torque", T)


def test_static_correction_vanishes_with_many_modes():
    beam = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.3, tip_mass=0.2)
    few, many = HubBeam(beam, 2), HubBeam(beam, 2000)
    assert abs(many.static_correction("root_moment")) < 1e-3 * abs(
        few.static_correction("root_moment")
    )
    assert abs(many.static_correction("tip_deflection")) < 1e-9
    assert few.truncation_bound("root_moment", 1.0, 1.0) > few.truncation_bound(
        "root_moment", 0.1, 0.1
    )
    # the free vibration of a jump counts when it is given
    assert few.truncation_bound("root_moment", 0.1, 0.1, jump=(1.0, 0.0)) > 10 * (
        few.truncation_bound("root_moment", 0.1, 0.1)
    )


def test_root_stress():
    m, man = _slew(lab_arm(), 3)
    x = man.state(T)
    v = man.control(T)
    z = 0.05 * 0.004**2 / 6
    assert np.allclose(m.root_stress(x, v, section_modulus=z), m.root_moment(x, v) / z)
    with pytest.raises(ValueError, match="section_modulus"):
        m.root_stress(x, v, section_modulus=-1.0)


# -- the torque: the dynamic share of the modes above N ----------------------------------


@pytest.mark.parametrize(
    ("arm", "family"),
    [
        (lab_arm(), None),
        (lab_arm(), "optimal"),
        (dataclasses.replace(lab_arm(), damping=0.3), "optimal"),
        (dataclasses.replace(lab_arm(), tip_mass=0.2, tip_inertia=1e-4), "optimal"),
    ],
    ids=["paper", "optimal", "damped", "tip-body"],
)
def test_torque_is_the_many_mode_arms_torque(arm, family):
    """The torque of a 1-mode plan against ``HubBeam.torque`` of a 150-mode arm simulated
    under the same control, during the slew and after it. The N-mode torque alone missed
    by 1.6e-3 (paper) to 8.6e-2 (optimal, tip body) of the peak: the modes above N ring
    where ``v`` jumps, and the hub torque feels ``-rho b_j q_j''`` from each."""
    from hubbeam import Optimal

    model = HubBeam(arm, 1)
    man = steer(
        model,
        np.zeros(model.n_states),
        model.state(math.pi / 2),
        0.0,
        2.0,
        trajectory=None if family is None else Optimal(objective="torque"),
    )
    many = HubBeam(arm, 150)
    t = np.linspace(0.0, 2.3, 23001)
    sim = simulate(
        many, man.control, np.zeros(many.n_states), (0.0, 2.3), times=t, breakpoints=[2.0]
    )
    reference = many.torque(man.control(t), sim.x)
    peak = float(np.max(np.abs(reference)))
    assert np.max(np.abs(man.torque(t) - reference)) <= 3e-6 * peak
    assert man.peak_torque == pytest.approx(peak, rel=3e-6)


@pytest.mark.parametrize("offset", [0.04, 1.0])
def test_torque_bound_covers_the_exact_torque_at_the_start(offset):
    """At ``t0+`` the modes above N are at rest, so the many-mode torque is exactly
    ``J0 v(t0)`` plus the modelled modes' coupling (Parseval: ``J - rho sum_j b_j^2 -> J0``).
    The bound took the modes beyond the 2000 summed as an envelope falling like ``j^-3``;
    the torque's falls like ``j^-2`` and the error was up to twice the bound."""
    from hubbeam import FreeMotionBlend, MinimalTransition

    beam = dataclasses.replace(lab_arm(), offset=offset)
    for n in (1, 2):
        m = HubBeam(beam, n)
        x0, x1 = m.state(rate=1.0), m.state(theta=1.0)
        p = steer(m, x0, x1, 0.0, 0.5, trajectory=FreeMotionBlend(MinimalTransition()))
        at = np.array([0.0])
        v0 = float(p.control(at)[0])
        exact = beam.hub_inertia * v0 + m.rho * float((m.b * m.omega) @ x0[2::2])
        error = abs(float(p.torque(at)[0]) - exact)
        assert error <= p.truncation_bound("torque")
        assert error <= 2e-4 * p.peak_torque  # what the 2000 modes summed leave
    single = unmodelled_share(HubBeam(beam, 1), (Jump(0.0, (1.0, 0, 0, 0, 0, 0)),), 1.0)
    model = HubBeam(beam, 1)
    exact = beam.hub_inertia - model.rigid_inertia  # the share at 0+ of a unit jump of v
    assert abs(float(single("torque", np.array([0.0]))[0]) - exact) <= single.bound("torque")
