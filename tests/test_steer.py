"""Steering (Theorem 2): every plan is checked by integrating (2.1) independently.

The library verifies each plan with :func:`hubbeam.simulate`; these tests check again with
scipy's DOP853 on the matrices of the model, which shares nothing with either.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import hubbeam
from hubbeam import (
    Beam,
    FreeMotionBlend,
    HubBeam,
    MinimalPolynomial,
    MinimalTransition,
    PrecisionError,
    SmoothTransition,
    rest_to_rest,
    simulate,
    steer,
)
from hubbeam.gramian import minimum_energy

BEAM = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5, hub_inertia=0.3)


def dop853(model: HubBeam, control, x0, t0, t1, times=None) -> np.ndarray:
    """The state at ``t1`` (or at ``times``) by scipy's DOP853 on x' = A x + b v."""
    a, b = model.A, model.b_vector

    def rhs(t, x):
        return a @ x + b * float(control(np.array([t]))[0])

    fast = float(np.max(model.omega))
    sol = solve_ivp(
        rhs,
        (t0, t1),
        np.asarray(x0, float),
        method="DOP853",
        rtol=1e-12,
        atol=1e-13,
        max_step=0.5 / fast,
        t_eval=times,
        dense_output=False,
    )
    assert sol.success
    return sol.y[:, -1] if times is None else sol.y


def rel_error(x, target, x0) -> float:
    scale = max(np.linalg.norm(x0), np.linalg.norm(target))
    return float(np.linalg.norm(x - target) / scale)


def vibrating_start(model: HubBeam) -> np.ndarray:
    """Every mode excited: q_j = 0.01/j^2, q_j' = 0.01 omega_j/j^2 (docs/theory.md section 7.1)."""
    j = np.arange(1, model.n_modes + 1)
    return model.state(0.0, 0.0, 0.01 / j**2, 0.01 * model.omega / j**2)


# -- rest to rest -------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
@pytest.mark.parametrize("duration", [1.0, 2.5])
def test_rest_to_rest_reaches_target(n, duration):
    model = HubBeam(BEAM, n)
    m = rest_to_rest(model, 1.0, duration, t0=0.7)
    assert m.verification.passed
    assert m.verification.terminal_error <= 1e-9
    x1 = np.zeros(model.n_states)
    x1[0] = 1.0
    assert (
        rel_error(dop853(model, m.control, np.zeros(model.n_states), 0.7, 0.7 + duration), x1, x1)
        < 1e-9
    )
    assert m.trajectory.name == "minimal-polynomial"


def test_rest_to_rest_control_is_polynomial_of_the_paper():
    """For rest-to-rest data the control is v = D^2 prod(1 + D^2/w^2) [Theta I_tau(2N+2, 2N+2)].

    Checked against the regularized incomplete beta function and its derivatives computed
    by mpmath, independently of the Bernstein machinery.
    """
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    model = HubBeam(BEAM, 2)
    T, theta = 1.5, 0.8
    m = rest_to_rest(model, theta, T)
    a = 2 * model.n_modes + 2
    w = [mpmath.mpf(float(x)) for x in model.omega]

    def s(t):  # the transition in time t
        return mpmath.betainc(a, a, 0, t / T, regularized=True)

    # operator D^2 (1 + D^2/w1^2)(1 + D^2/w2^2) = D^2 + e1 D^4 + e2 D^6
    e1 = 1 / w[0] ** 2 + 1 / w[1] ** 2
    e2 = 1 / (w[0] ** 2 * w[1] ** 2)
    for t in (0.1, 0.4, 0.75, 1.3):
        tt = mpmath.mpf(t)
        ref = theta * (
            mpmath.diff(s, tt, 2) + e1 * mpmath.diff(s, tt, 4) + e2 * mpmath.diff(s, tt, 6)
        )
        assert abs(m.control(np.array([t]))[0] - float(ref)) <= 1e-9 * m.peak_control


def test_rest_to_rest_needs_multiprecision_for_many_modes():
    model = HubBeam(BEAM, 40)
    m = rest_to_rest(model, 1.0, 1.0)
    assert m.verification.terminal_error <= 1e-9
    assert m.precision.startswith("arb")  # float64 alone does not reach 1e-9 here
    assert m.verification.attempts[0][0] == "float64"
    assert m.verification.attempts[0][1] > 1e-9


# -- general boundary data -----------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
def test_vibrating_start_to_rest(n):
    model = HubBeam(BEAM, n)
    x0 = vibrating_start(model)
    x1 = model.state(1.0, 0.0)
    m = steer(model, x0, x1, 0.5, 2.5)
    assert m.trajectory.name.startswith("free-motion-blend")
    assert m.verification.terminal_error <= 1e-9
    if n <= 3:
        assert rel_error(dop853(model, m.control, x0, 0.5, 2.5), x1, x0) < 1e-9


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_end_with_hub_moving(n):
    model = HubBeam(BEAM, n)
    x0 = model.state(0.2, 0.0)
    x1 = model.state(1.0, 0.8)
    m = steer(model, x0, x1, -1.0, 1.0)
    assert m.verification.terminal_error <= 1e-9
    if n <= 2:
        assert rel_error(dop853(model, m.control, x0, -1.0, 1.0), x1, x0) < 1e-9


def test_random_pairs_many_modes():
    rng = np.random.default_rng(7)
    model = HubBeam(BEAM, 12)
    for _ in range(3):
        x0 = rng.normal(size=model.n_states) * 0.1
        x1 = rng.normal(size=model.n_states) * 0.1
        m = steer(model, x0, x1, 3.0, 5.0)
        assert m.verification.terminal_error <= 1e-9
        again = simulate(model, m.control, x0, (3.0, 5.0)).x_final
        assert rel_error(again, x1, x0) <= 1e-9


def test_minimal_polynomial_for_general_data():
    """The paper's polynomial stays available by name for any data, and is exact."""
    model = HubBeam(BEAM, 2)
    rng = np.random.default_rng(3)
    x0 = rng.normal(size=model.n_states) * 0.1
    x1 = rng.normal(size=model.n_states) * 0.1
    m = steer(model, x0, x1, 0.0, 2.0, trajectory=MinimalPolynomial())
    assert m.trajectory.name == "minimal-polynomial"
    assert rel_error(dop853(model, m.control, x0, 0.0, 2.0), x1, x0) < 1e-9
    for tr in (MinimalTransition(), SmoothTransition(1.5), SmoothTransition(3.0)):
        blend = steer(model, x0, x1, 0.0, 2.0, trajectory=FreeMotionBlend(tr))
        assert rel_error(dop853(model, blend.control, x0, 0.0, 2.0), x1, x0) < 1e-9


def test_blend_control_scales_with_the_state():
    """Minimal polynomial control explodes for a vibrating start; the blend does not."""
    model = HubBeam(BEAM, 5)
    x0 = vibrating_start(model)
    x1 = model.state(0.0, 0.0)
    blend = steer(model, x0, x1, 0.0, 2.0)
    poly = steer(model, x0, x1, 0.0, 2.0, trajectory=MinimalPolynomial(), rtol=1e-6)
    assert poly.peak_control > 100 * blend.peak_control
    # halving the data halves the blend's control (linearity in the boundary data)
    half = steer(model, 0.5 * x0, x1, 0.0, 2.0)
    t = np.linspace(0.0, 2.0, 101)
    np.testing.assert_allclose(
        half.control(t), 0.5 * blend.control(t), atol=1e-9 * blend.peak_control
    )


# -- the planned state and the physical outputs ---------------------------------------------


def _check_state_solves_ode(model: HubBeam, m) -> None:
    """x(tb) - x(ta) = int_ta^tb (A x + b v) dt on interior intervals (Gauss-Legendre)."""
    g, w = np.polynomial.legendre.leggauss(40)
    edges = np.linspace(m.t0, m.t1, 9)
    panels = 400
    for ta, tb in itertools.pairwise(edges):
        sub = np.linspace(ta, tb, panels + 1)
        h = np.diff(sub)
        nodes = (sub[:-1, None] + 0.5 * h[:, None] * (g + 1)).ravel()
        weights = (0.5 * h[:, None] * w).ravel()
        rhs = model.A @ m.state(nodes) + np.outer(model.b_vector, m.control(nodes))
        lhs = m.state(np.array([tb]))[:, 0] - m.state(np.array([ta]))[:, 0]
        scale = np.max(np.abs(rhs)) * (tb - ta) + np.max(np.abs(m.x0)) + np.max(np.abs(m.x1))
        assert np.max(np.abs(rhs @ weights - lhs)) <= 1e-10 * scale


@pytest.mark.parametrize("kind", ["rest", "vibrating", "random"])
def test_planned_state(kind):
    model = HubBeam(BEAM, 4)
    rng = np.random.default_rng(11)
    if kind == "rest":
        x0, x1 = model.state(0.0), model.state(1.0)
    elif kind == "vibrating":
        x0, x1 = vibrating_start(model), model.state(0.5, 0.2)
    else:
        x0, x1 = rng.normal(size=model.n_states) * 0.1, rng.normal(size=model.n_states) * 0.1
    m = steer(model, x0, x1, 1.0, 3.0)
    ends = m.state(np.array([1.0, 3.0]))
    np.testing.assert_allclose(ends[:, 0], x0, atol=1e-11 * np.max(np.abs(x0)) + 1e-13)
    np.testing.assert_allclose(ends[:, 1], x1, atol=1e-9 * max(np.max(np.abs(x1)), 1e-3))
    times = np.linspace(1.0, 3.0, 9)
    sim = simulate(model, m.control, x0, (1.0, 3.0), times=times)
    np.testing.assert_allclose(m.state(times), sim.x, atol=1e-9 * np.max(np.abs(sim.x)))
    _check_state_solves_ode(model, m)


def test_flat_output_endpoints_are_phi_x():
    """y^(k)(t_i) = (Phi x_i)_k / c0 with h = (1, 0, chat_1, 0, ...), in float64 for N = 2."""
    model = HubBeam(BEAM, 2)
    w, b = model.omega, model.b
    chat = np.array(
        [
            -1
            / (w[j] * b[j])
            * np.prod([w[i] ** 2 / (w[i] ** 2 - w[j] ** 2) for i in range(2) if i != j])
            for j in range(2)
        ]
    )
    h = np.zeros(model.n_states)
    h[0] = 1.0
    h[2::2] = chat
    rng = np.random.default_rng(5)
    x0 = rng.normal(size=model.n_states) * 0.1
    x1 = rng.normal(size=model.n_states) * 0.1
    m = steer(model, x0, x1, 0.0, 1.5)
    row = h.copy()
    for k in range(2 * model.n_modes + 2):
        got = m.flat_output(np.array([0.0, 1.5]), derivative=k)
        want = np.array([row @ x0, row @ x1])
        assert np.allclose(got, want, rtol=1e-8, atol=1e-9 * np.max(np.abs(want))), k
        row = row @ model.A


def test_physical_outputs_along_the_plan():
    model = HubBeam(BEAM, 3)
    m = rest_to_rest(model, 0.5, 2.0)
    t = np.linspace(0.0, 2.0, 201)
    x = m.state(t)
    v = m.control(t)  # the mode-acceleration corrected outputs and the dynamic share
    torque = model.torque(v, x) + m.unmodelled_response("torque", t)
    np.testing.assert_allclose(m.torque(t), torque)
    tip = model.tip_deflection(x, v) + m.unmodelled_response("tip_deflection", t)
    np.testing.assert_allclose(m.tip_deflection(t), tip)
    np.testing.assert_allclose(
        m.root_moment(t), model.root_moment(x, v) + (m.unmodelled_response("root_moment", t))
    )
    # the hub rate at the end is zero and theta reaches the angle
    assert abs(x[0, -1] - 0.5) < 1e-9 and abs(x[1, -1]) < 1e-9


def test_peak_and_energy_against_dense_sampling():
    model = HubBeam(BEAM, 3)
    m = steer(model, vibrating_start(model), model.state(1.0), 0.0, 2.0)
    t = np.linspace(0.0, 2.0, 200_001)
    v = m.control(t)
    assert m.peak_control >= np.max(np.abs(v)) * (1 - 1e-6)
    assert m.peak_control <= np.max(np.abs(v)) * (1 + 1e-3)
    assert m.control_energy == pytest.approx(np.trapezoid(v**2, t), rel=1e-6)


# -- property tests on random controllable systems -----------------------------------------


@st.composite
def systems(draw):
    n = draw(st.integers(1, 6))
    # well-posed problems: the slowest mode turns at least ~1/2 period and the modes are
    # distinguishable within the interval (otherwise the exact control is legitimately
    # enormous and float64 cannot verify it; that case raises PrecisionError, tested below)
    gaps = draw(st.lists(st.floats(1.0, 6.0), min_size=n, max_size=n))
    omega = 1.0 + np.cumsum(gaps)
    signs = draw(st.lists(st.sampled_from([-1.0, 1.0]), min_size=n, max_size=n))
    mags = draw(st.lists(st.floats(0.05, 2.0), min_size=n, max_size=n))
    b = np.array(signs) * np.array(mags)
    model = HubBeam.from_modal(omega, b)
    seed = draw(st.integers(0, 2**31 - 1))
    t0 = draw(st.floats(-5.0, 5.0))
    T = draw(st.floats(1.5, 4.0))
    return model, seed, t0, T


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(systems())
def test_random_systems_random_data(case):
    model, seed, t0, T = case
    rng = np.random.default_rng(seed)
    x0 = rng.normal(size=model.n_states)
    x1 = rng.normal(size=model.n_states)
    try:
        m = steer(model, x0, x1, t0, t0 + T)
    except PrecisionError as exc:
        # Refusing is right only when the problem itself is extreme: even the
        # minimum-energy control is enormous for this O(1) data, or the returned control's
        # own float64 evaluation noise could move x(t1) by more than rtol (a plan whose
        # verified error would not bound what another accurate simulation finds).
        try:
            g = minimum_energy(model, x0, x1, t0, t0 + T)
            extreme = g.peak_control > 1e5 * max(np.linalg.norm(x0), np.linalg.norm(x1))
        except PrecisionError:  # not even the minimum-energy control can be represented
            extreme = True
        assert extreme or "evaluation noise" in str(exc), str(exc)
        return
    assert m.verification.terminal_error <= 1e-9
    if model.n_modes <= 3:
        assert rel_error(dop853(model, m.control, x0, t0, t0 + T), x1, x0) < 1e-8


# -- precision and errors -----------------------------------------------------------------


def test_smooth_transition_keeps_the_peak_down():
    """With many modes the minimal transition sharpens; the smooth one does not."""
    model = HubBeam(BEAM, 12)
    x0, x1 = model.state(0.0), model.state(1.0, 0.5)
    smooth = steer(model, x0, x1, 0.0, 2.0)
    minimal = steer(model, x0, x1, 0.0, 2.0, trajectory=FreeMotionBlend(MinimalTransition()))
    assert smooth.trajectory.name.startswith("free-motion-blend(smooth")
    assert smooth.peak_control < 0.7 * minimal.peak_control
    with pytest.raises(ValueError, match="spread"):
        SmoothTransition(1.0)


def test_forced_precision_agrees_with_float64():
    model = HubBeam(BEAM, 6)
    x0 = vibrating_start(model)
    x1 = model.state(1.0)
    a = steer(model, x0, x1, 0.0, 2.0, precision="float64")
    b = steer(model, x0, x1, 0.0, 2.0, precision=512)
    assert a.precision == "float64" and b.precision == "arb512"
    t = np.linspace(0.0, 2.0, 333)
    np.testing.assert_allclose(a.control(t), b.control(t), atol=1e-10 * b.peak_control)


def test_unreachable_tolerance_raises_with_advice():
    model = HubBeam(BEAM, 3)
    with pytest.raises(PrecisionError) as info:
        rest_to_rest(model, 1.0, 1.0, rtol=1e-17)
    msg = str(info.value)
    assert "rtol" in msg and "fewer modes" in msg
    assert info.value.reached is not None and info.value.reached > 1e-17


def test_ill_posed_problem_raises_instead_of_returning_garbage():
    """Two slow, close modes and a short interval: the exact control is ~1e8, and float64
    cannot verify its effect to 1e-9. The plan is refused, with the numbers."""
    model = HubBeam.from_modal([0.8125, 1.3125], [-0.5, -1.0])
    rng = np.random.default_rng(0)
    x0, x1 = rng.normal(size=6), rng.normal(size=6)
    with pytest.raises(PrecisionError, match="does not meet"):
        steer(model, x0, x1, 0.0, 0.5)
    loose = steer(model, x0, x1, 0.0, 0.5, rtol=1e-6)
    assert loose.peak_control > 1e6
    assert rel_error(dop853(model, loose.control, x0, 0.0, 0.5), x1, x0) < 1e-6


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"x0": np.zeros(3)}, "x0"),
        ({"x1": np.zeros(9)}, "x1"),
        ({"x0": np.full(6, np.nan)}, "x0"),
        ({"t1": 0.0}, "t1"),
        ({"t1": -1.0}, "t1"),
        ({"t0": np.inf}, "t0"),
        ({"t1": np.nan}, "t1"),
        ({"rtol": 0.0}, "rtol"),
        ({"rtol": 1.0}, "rtol"),
        ({"rtol": np.nan}, "rtol"),
        ({"precision": "quad"}, "precision"),
        ({"precision": 10}, "precision"),
    ],
)
def test_bad_arguments(kwargs, name):
    model = HubBeam(BEAM, 2)
    args = {"x0": np.zeros(6), "x1": model.state(1.0), "t0": 0.0, "t1": 1.0}
    args.update(kwargs)
    extra = {k: args.pop(k) for k in ("rtol", "precision") if k in args}
    with pytest.raises(ValueError, match=name):
        steer(model, args["x0"], args["x1"], args["t0"], args["t1"], **extra)


def test_bad_rest_to_rest_arguments():
    model = HubBeam(BEAM, 2)
    with pytest.raises(ValueError, match="duration"):
        rest_to_rest(model, 1.0, 0.0)
    with pytest.raises(ValueError, match="angle"):
        rest_to_rest(model, float("nan"), 1.0)
    with pytest.raises(TypeError, match="HubBeam"):
        rest_to_rest(BEAM, 1.0, 1.0)
    with pytest.raises(TypeError, match="trajectory"):
        steer(model, np.zeros(6), model.state(1.0), 0.0, 1.0, trajectory=object())


def test_outside_the_interval_the_hub_coasts():
    # one behaviour for every plan (hubbeam.plan): v = 0 outside [t0, t1], and the state is
    # the free motion, checked against the simulator's own closed form (free_response)
    from hubbeam.simulate import free_response

    model = HubBeam(BEAM, 2)
    x0 = model.state(theta=0.2, rate=0.1, q=[1e-3, 0.0])
    x1 = model.state(theta=1.0, rate=-0.3)
    m = steer(model, x0, x1, 1.0, 2.5)
    t = np.array([[0.0, 0.5], [3.0, 9.0]])
    assert np.all(m.control(t) == 0.0) and m.control(t).shape == t.shape
    x = m.state(t)
    assert x.shape == (model.n_states, 2, 2)
    np.testing.assert_allclose(x[:, 0, :], free_response(model, x0, t[0], 1.0), atol=1e-15)
    np.testing.assert_allclose(x[:, 1, :], free_response(model, x1, t[1], 2.5), atol=1e-14)
    # continuous through the endpoints: the planned state reaches x0 and x1 there
    eps = 1e-9
    for te in (1.0, 2.5):
        np.testing.assert_allclose(m.state(te - eps), m.state(te + eps), atol=1e-7)
    # the endpoints themselves are inside (the minimal polynomial's v jumps there)
    r = rest_to_rest(HubBeam(BEAM, 1), 1.0, 1.0)
    assert np.all(r.control(np.array([0.0, 1.0])) != 0.0)
    assert r.torque(t).shape == t.shape and r.tip_deflection(t).shape == t.shape


def test_public_api_is_exported():
    for name in ("steer", "rest_to_rest", "Maneuver", "simulate", "HubBeam", "Beam"):
        assert hasattr(hubbeam, name)


class _Scaled:
    """A deliberately wrong family: the paper's polynomial with its control 1% too large."""

    name = "scaled"

    def __init__(self):
        self.inner = MinimalPolynomial()

    def degree(self, n):
        return self.inner.degree(n)

    def control(self, be, problem):
        s = self.inner.control(be, problem)
        return type(s)(s.t0, s.t1, 1.01 * s.rigid, s.modal, s.omega)

    def state(self, be, problem):
        return self.inner.state(be, problem)

    def flat_output(self, be, problem, k):
        return self.inner.flat_output(be, problem, k)


@pytest.mark.parametrize("theta0", [0.0, 1e8])
def test_a_wrong_plan_is_refused_whatever_the_start_angle(theta0):
    """The tolerance is relative to the motion, not to how far the hub had turned."""
    model = HubBeam(BEAM, 3)
    x0, x1 = model.state(theta0), model.state(theta0 + np.pi / 2)
    with pytest.raises(PrecisionError):
        steer(model, x0, x1, 0.0, 2.0, trajectory=_Scaled())
    good = steer(model, x0, x1, 0.0, 2.0)
    assert good.verification.terminal_error <= 1e-9
    t = np.linspace(0.0, 2.0, 5)
    assert good.state(t)[0, 0] == pytest.approx(theta0, abs=1e-12) and good.state(t)[
        0, -1
    ] == pytest.approx(x1[0])
    assert good.flat_output(np.array([0.0]))[0] == pytest.approx(theta0, abs=1e-9)
    shifted = steer(
        model,
        x0 - x0[0] * np.eye(model.n_states)[0],
        x1 - x0[0] * np.eye(model.n_states)[0],
        0.0,
        2.0,
    )
    np.testing.assert_allclose(
        good.control(t), shifted.control(t), rtol=0, atol=1e-12 * good.peak_control
    )


@pytest.mark.parametrize("trajectory", [None, hubbeam.Optimal(objective="torque")])
@pytest.mark.parametrize(("angle", "words"), [(1e200, "too large"), (1e-200, "too small")])
def test_huge_or_tiny_boundary_data_are_refused(trajectory, angle, words):
    """With Optimal, 1e200 reached the convex program first, which failed with "Problem
    data contains NaN or Inf"."""
    model = HubBeam(BEAM, 2)
    x1 = model.state(angle)
    with pytest.raises(ValueError, match=f"^x0 and x1 are {words} to be steered in float64"):
        steer(model, np.zeros(6), x1, 0.0, 1.0, trajectory=trajectory)


def test_maneuver_does_not_alias_the_callers_arrays():
    model = HubBeam(BEAM, 2)
    x0 = vibrating_start(model)
    x1 = model.state(1.0)
    m = steer(model, x0, x1, 0.0, 2.0)
    before = m.state(np.array([0.0]))[:, 0].copy()
    x0[:] = 0.0
    np.testing.assert_array_equal(m.state(np.array([0.0]))[:, 0], before)
    assert not m.x0.flags.writeable


def test_precision_by_its_reported_name():
    model = HubBeam(BEAM, 2)
    a = rest_to_rest(model, 1.0, 1.0, precision=256)
    b = rest_to_rest(model, 1.0, 1.0, precision=a.precision)
    assert a.precision == b.precision == "arb256"


def test_reported_error_bounds_any_accurate_simulation():
    # Short, strongly cancelling plans between random vibrating states (the kind the
    # fuzzing found reported below what other simulations measured): every returned
    # plan's terminal_error must bound a simulation of its control on 60x more nodes of
    # another rule; a refusal (PrecisionError) is an honest outcome.
    from hubbeam.simulate import simulate

    rng = np.random.default_rng(5185)
    accepted = 0
    for k in range(24):
        w = np.sort(rng.uniform(0.3, 9.0, 2))
        b = -rng.uniform(0.03, 0.8, 2)
        model = HubBeam.from_modal(w, b)
        T = rng.uniform(0.08, 0.5)
        x0, x1 = rng.normal(size=6), rng.normal(size=6)
        tr = SmoothTransition(rng.uniform(1.2, 3.0)) if k % 2 else MinimalTransition()
        fam = FreeMotionBlend(tr)
        try:
            m = steer(model, x0, x1, 0.0, T, rtol=1e-9, trajectory=fam)
        except PrecisionError:
            continue
        accepted += 1
        shift = np.r_[m.x0[0], np.zeros(5)]
        ref = simulate(model, m.control, m.x0 - shift, (0.0, T), panels=20000, nodes_per_panel=24)
        measured = np.linalg.norm(ref.x_final - (m.x1 - shift)) / m.verification.scale
        assert measured <= m.verification.terminal_error <= 1e-9, k
    assert accepted >= 8  # the check is not vacuous


def test_absurd_sizes_are_refused_before_any_work(monkeypatch):
    import importlib

    steer_mod = importlib.import_module("hubbeam.steer")

    def no_work(*a, **k):  # pragma: no cover - reached only if the refusal comes too late
        raise AssertionError("planning started")

    monkeypatch.setattr(steer_mod, "_in_backend", no_work)
    with pytest.raises(ValueError, match=r"predicted to take about .* budget=600"):
        rest_to_rest(HubBeam(BEAM, 1000), 1.0, 2.0)
    monkeypatch.undo()
    with pytest.raises(ValueError, match="budget"):
        rest_to_rest(HubBeam(BEAM, 2), 1.0, 2.0, budget=-1.0)
    assert rest_to_rest(HubBeam(BEAM, 2), 1.0, 2.0, budget=None).verification.passed


class _OnePercentOff:
    """A family whose control is 1% off in its rigid and its oscillating parts."""

    def __init__(self, part: str) -> None:
        self.inner = FreeMotionBlend(SmoothTransition(2.0))
        self.part = part
        self.name = f"one-percent-off({part})"

    def degree(self, n):
        return self.inner.degree(n)

    def control(self, be, problem):
        s = self.inner.control(be, problem)
        rigid = 1.01 * s.rigid if self.part == "rigid" else s.rigid
        modal = 1.01 * s.modal if self.part == "modal" else s.modal
        return type(s)(s.t0, s.t1, rigid, modal, s.omega)

    def state(self, be, problem):
        return self.inner.state(be, problem)

    def flat_output(self, be, problem, k):
        return self.inner.flat_output(be, problem, k)


def _vibrating(model):
    j = np.arange(1, model.n_modes + 1)
    return model.state(0.0, 0.0, 0.01 / j**2, 0.01 * model.omega / j**2)


@pytest.mark.parametrize("part", ["rigid", "modal"])
@pytest.mark.parametrize(("n", "method"), [(3, "quadrature"), (12, "exact")])
def test_the_verifier_refuses_a_vibrating_start_plan_one_percent_wrong(part, n, method):
    """Both verifiers see a 1% error of either part of the control: the two rules on
    disjoint nodes (a control evaluated directly) and the exact integration of the
    piecewise re-expansion (which is then the control)."""
    model = HubBeam(BEAM, n)
    x0, x1 = _vibrating(model), model.state(1.0)
    with pytest.raises(PrecisionError, match="does not meet"):
        steer(model, x0, x1, 0.0, 2.0, trajectory=_OnePercentOff(part), precision="float64")
    good = steer(model, x0, x1, 0.0, 2.0, precision="float64")
    assert good.verification.passed
    assert good.verification.method == method


def test_the_exact_verifier_bounds_the_error_of_a_wrong_control():
    """The exact verifier's bound for a 1% wrong re-expansion covers its error in a
    converged quadrature (the same control sampled at 64 nodes on 4x the panels)."""
    from hubbeam import simulate
    from hubbeam.steer import _first, _verify, _verify_panels

    model = HubBeam(BEAM, 12)
    x0, x1 = _vibrating(model), model.state(1.0)
    s = steer(model, x0, x1, 0.0, 2.0)._control
    wrong = type(s)(s.t0, s.t1, s.rigid, 1.01 * s.modal, s.omega)
    assert wrong.piecewise is not None
    err, sim_err, _, method = _verify(model, wrong, x0, x1, 0.0, 2.0, 1e-9)
    assert method == "exact"
    panels = 4 * _verify_panels(model, wrong, 2.0)
    ref = simulate(model, _first(wrong), x0, (0.0, 2.0), panels=panels, nodes_per_panel=64)
    actual = np.linalg.norm(ref.x_final - x1)
    assert actual > 1e-5  # the perturbation matters
    assert abs(err - actual) <= sim_err + ref.error_estimate
    assert err + sim_err >= actual - ref.error_estimate


def test_the_verifier_bounds_the_error_of_a_wrong_control():
    """The reported error of a 1% wrong control is at least its actual error (DOP853)."""
    from hubbeam.steer import _verify

    model = HubBeam(BEAM, 4)
    x0, x1 = _vibrating(model), model.state(1.0)
    good = steer(model, x0, x1, 0.0, 2.0)
    s = good._control
    wrong = type(s)(s.t0, s.t1, s.rigid, 1.01 * s.modal, s.omega)
    err, sim_err, _, method = _verify(model, wrong, x0, x1, 0.0, 2.0, 1e-9)
    assert method == "quadrature"
    actual = np.linalg.norm(dop853(model, lambda t: wrong(t)[0], x0, 0.0, 2.0) - x1)
    assert actual > 1e-5  # the perturbation matters
    assert err + sim_err >= 0.999 * actual


def test_timing_splits_the_plan_time():
    model = HubBeam(BEAM, 5)
    m = steer(model, _vibrating(model), model.state(1.0), 0.0, 2.0)
    tm = m.timing
    assert tm.synthesis > 0 and tm.verification > 0
    assert tm.synthesis + tm.verification <= tm.total
    assert tm.total == m.plan_time


def test_timing_counts_the_familys_preparation_as_synthesis(monkeypatch):
    """Optimal's convex program (its ``prepare``) was counted in neither part: a robust plan
    of 3 s showed synthesis 0.013 s and verification 0.010 s. A fake clock that the
    preparation advances by 100 s shows where it is counted."""
    import sys

    steer_module = sys.modules["hubbeam.steer"]
    clock = [0.0]

    class FakeTime:
        @staticmethod
        def perf_counter():
            clock[0] += 1e-6
            return clock[0]

    original = steer_module.prepare

    def slow_prepare(family, model, problem):
        clock[0] += 100.0
        return original(family, model, problem)

    monkeypatch.setattr(steer_module, "time", FakeTime)
    monkeypatch.setattr(steer_module, "prepare", slow_prepare)
    tm = rest_to_rest(HubBeam(BEAM, 2), 1.0, 2.0).timing
    assert 100.0 < tm.synthesis < 100.001
    assert tm.synthesis + tm.verification <= tm.total < 100.001


def test_unverified_plan_is_marked_and_is_the_verified_plan():
    """``verify=False`` (the issue's ``steer(..., verify=True)`` stays the default): the same
    control, unsimulated, marked as such, and refused as a record."""
    from hubbeam.io import verification_document

    model = HubBeam(BEAM, 4)
    x0, x1 = _vibrating(model), model.state(1.0)
    checked = steer(model, x0, x1, 0.0, 2.0, verify=True)
    quick = steer(model, x0, x1, 0.0, 2.0, verify=False)
    ver = quick.verification
    assert ver.method == "none" and not ver.passed
    assert np.isnan(ver.terminal_error) and np.isnan(ver.absolute_error)
    assert quick.timing.verification == 0.0
    assert quick.precision == checked.precision == "float64"
    t = np.linspace(0.0, 2.0, 2001)
    np.testing.assert_array_equal(quick.control(t), checked.control(t))
    assert rel_error(dop853(model, quick.control, x0, 0.0, 2.0), x1, x0) < 1e-9
    with pytest.raises(ValueError, match="not verified"):
        verification_document(quick)
    with pytest.raises(TypeError, match="verify"):
        steer(model, x0, x1, 0.0, 2.0, verify="no")


def test_unverified_plan_takes_more_bits_where_float64_is_predicted_to_miss():
    model = HubBeam(Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5), 30)
    quick = rest_to_rest(model, 1.0, 1.0, verify=False)
    assert quick.precision.startswith("arb")
    assert quick.verification.attempts[0][0] == "float64"
    assert quick.verification.attempts[0][1] > 1e-9  # its prediction, not simulated
    x0, x1 = model.state(0.0), model.state(1.0)
    assert rel_error(simulate(model, quick.control, x0, (0.0, 1.0)).x_final, x1, x0) < 1e-9


def test_physical_outputs_in_chunks_match_one_call(monkeypatch):
    """Torque, tip and root moment over many times equal the unchunked evaluation."""
    import sys

    import hubbeam.plan as plan_module

    steer_module = sys.modules["hubbeam.steer"]
    model = HubBeam(BEAM, 4)
    m = steer(model, _vibrating(model), model.state(1.0), 0.0, 2.0)
    t = np.linspace(-0.1, 2.1, 3 * 101).reshape(3, 101)
    whole = {q: plan_module.physical(m, q, t) for q in ("torque", "tip_deflection", "root_moment")}
    for q in whole:  # and the dynamic share (theory.md 12.8)
        whole[q] = whole[q] + m.unmodelled_response(q, t)
    monkeypatch.setattr(steer_module, "_OUTPUT_CHUNK", 37)
    for q, ref in whole.items():
        got = getattr(m, q)(t)
        assert got.shape == t.shape
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_the_verifier_panels_resolve_the_integrand():
    """The verifying panels follow the fastest mode plus the control's own oscillation, and
    the polynomial's degree; two rules on them agree to rounding on a resolved plan, and a
    plan refined 4x gives the same terminal state."""
    from hubbeam import simulate
    from hubbeam.steer import VERIFY_HALF_SWING, VERIFY_NODES, _first, _verify_panels

    model = HubBeam(BEAM, 6)
    x0, x1 = _vibrating(model), model.state(1.0)
    m = steer(model, x0, x1, 0.0, 2.0)
    s = m._control
    panels = _verify_panels(model, s, 2.0)
    rate = float(np.max(model.omega)) + float(np.max(s.omega))
    assert panels >= rate * 2.0 / (2.0 * VERIFY_HALF_SWING)
    rest = steer(model, model.state(0.0), x1, 0.0, 2.0)._control
    assert _verify_panels(model, rest, 2.0) < panels  # no oscillating parts
    one = simulate(model, _first(s), x0, (0.0, 2.0), panels=panels, nodes_per_panel=VERIFY_NODES)
    fine = simulate(model, _first(s), x0, (0.0, 2.0), panels=4 * panels, error_estimate=False)
    assert one.error_estimate < 1e-13
    assert np.linalg.norm(one.x_final - fine.x_final) < 1e-13


def test_an_early_check_refuses_with_the_fine_rule_alone(monkeypatch):
    """A large float64 check that another precision may replace runs the 48-node rule alone;
    a wrong plan stops there, a right one then gets the 36-node rule on the same panels and
    the same verdict as the embedded pair."""
    import importlib

    steer_module = importlib.import_module("hubbeam.steer")
    sim_module = importlib.import_module("hubbeam.simulate")
    # the control evaluated directly (a re-expansion would be integrated exactly, 11.2a)
    monkeypatch.setattr(importlib.import_module("hubbeam.piecewise"), "_DIRECT_SWEEP_WORK", np.inf)
    model = HubBeam(BEAM, 8)
    x0, x1 = _vibrating(model), model.state(1.0)
    good = steer(model, x0, x1, 0.0, 2.0)._control
    wrong = type(good)(good.t0, good.t1, 1.01 * good.rigid, good.modal, good.omega)
    monkeypatch.setattr(steer_module, "EARLY_SPLIT_NODES", 1000)  # a small model stands in
    assert steer_module._verify_panels(model, good, 2.0) * 48 > 1000
    calls = []
    original = sim_module.simulate

    def spy(*args, **kw):
        calls.append((kw.get("nodes_per_panel"), kw.get("error_estimate", True), kw["panels"]))
        return original(*args, **kw)

    monkeypatch.setattr(sim_module, "simulate", spy)
    err, sim_err, noise, _ = steer_module._verify(model, wrong, x0, x1, 0.0, 2.0, 1e-9, early=True)
    assert err > 1e-8 and sim_err == noise == 0.0
    assert [c[:2] for c in calls] == [(48, False)]
    calls.clear()
    split = steer_module._verify(model, good, x0, x1, 0.0, 2.0, 1e-9, early=True)
    assert [c[:2] for c in calls] == [(48, False), (36, False)] and calls[0][2] == calls[1][2]
    calls.clear()
    embedded = steer_module._verify(model, good, x0, x1, 0.0, 2.0, 1e-9)
    assert [c[:2] for c in calls] == [(48, True)]
    assert split[0] == embedded[0]  # the same fine rule on the same panels
    assert split[1] < 1e-11 and embedded[1] < 1e-11


def test_a_float64_plan_predicted_to_miss_is_not_simulated(monkeypatch):
    """In "auto", a float64 plan whose conversion rounding is predicted to miss rtol by more
    than SKIP_FACTOR goes straight to multiprecision; forced float64 is still simulated."""
    import importlib

    steer_module = importlib.import_module("hubbeam.steer")
    calls = []
    original = steer_module._verify

    def spy(model, series, *args, **kw):
        calls.append(type(series).__name__)
        return original(model, series, *args, **kw)

    monkeypatch.setattr(steer_module, "_verify", spy)
    model = HubBeam(BEAM, 40)
    m = rest_to_rest(model, 1.0, 1.0)
    label, predicted = m.verification.attempts[0]
    assert label == "float64" and predicted > steer_module.SKIP_FACTOR * 1e-9
    assert len(calls) == len(m.verification.attempts) - 1  # the float64 plan was not simulated
    calls.clear()
    with pytest.raises(PrecisionError):
        rest_to_rest(model, 1.0, 1.0, precision="float64")
    assert len(calls) == 1


@pytest.mark.parametrize("kind", ["rest", "vibrating"])
def test_the_prediction_tracks_the_float64_error(kind):
    """The predicted effect of a float64 plan's own rounding and its verified error agree to
    within the band measured on the benchmark plans (0.07-4.2), widened 3x."""
    import importlib

    from hubbeam.trajectory import Problem, default_family

    steer_module = importlib.import_module("hubbeam.steer")
    for n in (10, 20, 30):
        model = HubBeam(BEAM, n)
        x0 = model.state(0.0) if kind == "rest" else _vibrating(model)
        x1 = model.state(1.0)
        problem = Problem(model.omega, model.b, x0, x1, 0.0, 1.0)
        series = steer_module._in_backend("float64", default_family(problem), problem, "control")
        err = steer_module._verify(model, series, x0, x1, 0.0, 1.0, 1.0)[0]
        predicted = steer_module._predicted_effect(model, series, 1.0)
        assert 0.02 < err / predicted < 13.0, (n, err, predicted)


@pytest.mark.parametrize(("n", "spread", "T"), [(3, 10, 10.0), (4, 12, 10.0), (2, 40, 5.0)])
def test_the_verifier_bound_covers_a_high_degree_plan(n, spread, T):
    """Where the polynomial's degree, not the modes, sets the panels, the verifier's bound
    (48-node error plus the distance to the 36-node rule) still covers the error of a
    converged simulation (64 nodes on 1000-3000 panels)."""
    import importlib

    from hubbeam import simulate
    from hubbeam.trajectory import SmoothTransition

    steer_module = importlib.import_module("hubbeam.steer")
    model = HubBeam.from_modal(np.linspace(1.0, 3.0, n), 0.3 * np.ones(n))
    x0, x1 = model.state(0.0), model.state(1.0)
    family = FreeMotionBlend(SmoothTransition(spread))
    m = steer(model, x0, x1, 0.0, T, trajectory=family)
    s = m._control
    err, sim_err, noise, _ = steer_module._verify(model, s, x0, x1, 0.0, T, 1e-9)
    converged = [
        np.linalg.norm(
            simulate(model, m.control, x0, (0.0, T), panels=p, nodes_per_panel=64).x_final - x1
        )
        for p in (1000, 3000)
    ]
    assert abs(converged[0] - converged[1]) < 0.01 * converged[1]  # converged
    assert err + (sim_err - noise) >= 0.99 * converged[1]


def test_a_skipped_float64_plan_is_verified_when_no_other_forms(monkeypatch):
    """If no multiprecision plan forms, the float64 plan skipped on its prediction is
    simulated after all, and the error names what it verified to."""
    import importlib

    from hubbeam.precision import InsufficientPrecision

    steer_module = importlib.import_module("hubbeam.steer")
    real = steer_module._in_backend

    def no_bits(precision, family, problem, method):
        if precision != "float64":
            raise InsufficientPrecision("stand-in: no ball plan forms")
        return real(precision, family, problem, method)

    monkeypatch.setattr(steer_module, "_in_backend", no_bits)
    with pytest.raises(PrecisionError, match="does not meet") as info:
        rest_to_rest(HubBeam(BEAM, 40), 1.0, 1.0)
    assert "predicted" not in str(info.value) and "float64: " in str(info.value)


def test_a_plan_too_long_to_verify_is_refused_by_name():
    """Panels beyond the simulator's MAX_PANELS are refused with a message, not clamped."""
    import importlib

    steer_module = importlib.import_module("hubbeam.steer")
    model = HubBeam(BEAM, 4)
    s = steer(model, _vibrating(model), model.state(1.0), 0.0, 2.0)._control
    with pytest.raises(ValueError, match=r"verifying this plan needs .* panels"):
        steer_module._verify_panels(model, s, 1e12)
    assert steer_module._verify_panels(model, s, 2.0) >= 2


def test_an_evaluator_that_misplaces_panels_is_not_verified_exactly(monkeypatch):
    """The exact verifier reads the coefficients; an evaluator that looks up the wrong panel
    is caught panel by panel, and the plan then goes to the quadrature, which samples that
    evaluator (and refuses the plan)."""
    import importlib

    steer_module = importlib.import_module("hubbeam.steer")
    pw = importlib.import_module("hubbeam.piecewise")
    model = HubBeam(BEAM, 12)
    x0, x1 = _vibrating(model), model.state(1.0)
    good = steer(model, x0, x1, 0.0, 2.0)
    assert good.verification.method == "exact"
    assert steer_module._evaluator_agrees(good._control.piecewise)
    real_local = pw.PiecewiseChebyshev._local

    def shifted(self, t):
        idx, x = real_local(self, t)
        return np.minimum(idx + (idx == 7), self.mid.size - 1), x  # panel 7 reads panel 8

    monkeypatch.setattr(pw.PiecewiseChebyshev, "_local", shifted)
    assert not steer_module._evaluator_agrees(good._control.piecewise)
    with pytest.raises(PrecisionError, match="does not meet"):
        steer(model, x0, x1, 0.0, 2.0)
