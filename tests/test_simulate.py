"""Tests of hubbeam.simulate, the independent simulator of (2.1).

No expected value here comes from hubbeam. The references are

* ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-12, atol 1e-14) on ``x' = A x + b v``
  built from the defining equations (2.1) written out here, not from ``HubBeam.A``;
* closed forms derived by hand in the physical coordinates ``q_j'' + omega_j^2 q_j = b_j v``
  (``xi_j = omega_j q_j``, ``eta_j = q_j'``) for constant, cosine and zero inputs;
* for polynomial inputs, repeated integration by parts evaluated in mpmath at 40 digits:
  ``int_{t0}^{t1} e^{-i w (t1-s)} p(s) ds = sum_k (-1)^k (p^(k)(t1) - e^{-i w T} p^(k)(t0))
  / (i w)^(k+1)``, exact and insensitive to the size of ``w``;
* Beta-function integrals of degree-800 polynomials.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import itertools
import math
from pathlib import Path

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.special import gammaln

from hubbeam.beam import Beam
from hubbeam.model import HubBeam
from hubbeam.simulate import Simulation, free_response, simulate, terminal_error

sim_module = importlib.import_module("hubbeam.simulate")

EPS = np.finfo(float).eps


def beam_model(n: int) -> HubBeam:
    return HubBeam(Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5), n)


def modal_model() -> HubBeam:
    return HubBeam.from_modal([2.0, 7.5, 19.0, 40.0], [0.8, -0.45, 0.3, 0.12])


#: Frequencies up to 1e5 rad/s.
FAST = HubBeam.from_modal([1.0, 10.0, 1.0e3, 3.0e4, 1.0e5], [0.9, -0.3, 0.1, 0.05, 0.02])


# -- independent references ----------------------------------------------------------------


def system_matrices(model: HubBeam) -> tuple[np.ndarray, np.ndarray]:
    """(2.1) written out from its definition."""
    n = 2 * model.n_modes + 2
    a = np.zeros((n, n))
    bvec = np.zeros(n)
    a[0, 1] = 1.0
    bvec[1] = 1.0
    for j, (w, b) in enumerate(zip(model.omega, model.b, strict=True)):
        a[2 + 2 * j, 3 + 2 * j] = w
        a[3 + 2 * j, 2 + 2 * j] = -w
        bvec[3 + 2 * j] = b
    return a, bvec


def ode_reference(model, v, x0, t0, t1, t_eval=None, breaks=()):
    """solve_ivp at tight tolerance, restarted at the control's break points."""
    a, bvec = system_matrices(model)

    def rhs(t, x):
        return a @ x + bvec * float(v(np.array([t]))[0])

    edges = [t0, *breaks, t1]
    x = np.asarray(x0, dtype=float)
    out = {}
    for lo, hi in itertools.pairwise(edges):
        sol = solve_ivp(
            rhs, (lo, hi), x, method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True
        )
        assert sol.success
        if t_eval is not None:
            for t in t_eval:
                if lo <= t <= hi:
                    out[float(t)] = sol.sol(t)
        x = sol.y[:, -1]
    if t_eval is None:
        return x
    return x, np.column_stack([out[float(t)] for t in t_eval])


def exact_polynomial(model, coeffs, x0, t0, t1, dps=40):
    """Exact state at t1 for v(t) = sum_k c_k t^k, in mpmath."""
    with mpmath.workdps(dps):
        c = [mpmath.mpf(float(ci)) for ci in coeffs]
        a, b = mpmath.mpf(float(t0)), mpmath.mpf(float(t1))
        span = b - a

        def deriv(k, t):
            return sum(ci * mpmath.ff(i, k) * t ** (i - k) for i, ci in enumerate(c) if i >= k)

        def anti(order, t):
            return sum(
                ci * t ** (i + order) / mpmath.ff(i + order, order) for i, ci in enumerate(c)
            )

        x0m = [mpmath.mpf(float(v)) for v in x0]
        int_v = anti(1, b) - anti(1, a)
        int_moment = anti(2, b) - anti(2, a) - span * anti(1, a)  # int (t1 - s) v(s) ds
        out = [x0m[0] + x0m[1] * span + int_moment, x0m[1] + int_v]
        for j, (w, bj) in enumerate(zip(model.omega, model.b, strict=True)):
            w = mpmath.mpf(float(w))
            rot = mpmath.exp(-1j * w * span)
            s = mpmath.mpf(0)
            for k in range(len(c)):
                s += (-1) ** k * (deriv(k, b) - rot * deriv(k, a)) / (1j * w) ** (k + 1)
            z = rot * (x0m[2 + 2 * j] + 1j * x0m[3 + 2 * j]) + 1j * mpmath.mpf(float(bj)) * s
            out += [z.real, z.imag]
        return np.array([float(v) for v in out])


def exact_cosine_from_rest(model, mu, t):
    """v = cos(mu t) from rest at t = 0 (no resonance): the textbook particular solution."""
    w, b = model.omega, model.b
    q = b * (np.cos(mu * t) - np.cos(w * t)) / (w**2 - mu**2)
    qd = b * (w * np.sin(w * t) - mu * np.sin(mu * t)) / (w**2 - mu**2)
    return interleave((1 - np.cos(mu * t)) / mu**2, np.sin(mu * t) / mu, w * q, qd)


def interleave(theta, rate, xi, eta):
    x = np.empty(2 * len(xi) + 2)
    x[0], x[1], x[2::2], x[3::2] = theta, rate, xi, eta
    return x


def polynomial(coeffs):
    return lambda t: np.polynomial.polynomial.polyval(t, coeffs)


def mode_scale(model, x0, vmax):
    """Natural size of each state component: what the input and x0 can produce in it."""
    z0 = np.hypot(x0[2::2], x0[3::2])
    per_mode = np.abs(model.b) * vmax / model.omega * 2 + z0
    return np.concatenate(
        ([abs(x0[0]) + abs(x0[1]) + vmax, abs(x0[1]) + vmax], np.repeat(per_mode, 2))
    )


# -- controls used against solve_ivp --------------------------------------------------------

CONTROLS = {
    "sin": (lambda t: 2.0 * np.sin(3.0 * t + 0.4), ()),
    "polynomial": (polynomial([0.5, -1.0, 0.3, 0.25, -0.05]), ()),
    "bump": (
        lambda t: (
            np.where(
                np.abs(t - 1.2) < 0.9,
                np.exp(-1.0 / np.maximum(1e-300, 1.0 - ((t - 1.2) / 0.9) ** 2)),
                0.0,
            )
            * 5.0
        ),
        (),
    ),
    "piecewise": (lambda t: np.where(t < 1.1, np.cos(2.0 * t), -0.5 + 0.2 * t), (1.1,)),
}


@pytest.mark.parametrize("name", sorted(CONTROLS))
@pytest.mark.parametrize(
    "model", [beam_model(1), beam_model(3), beam_model(5), modal_model()], ids=str
)
def test_matches_solve_ivp(model, name):
    v, breaks = CONTROLS[name]
    rng = np.random.default_rng(sorted(CONTROLS).index(name) + 10 * model.n_modes)
    x0 = rng.standard_normal(model.n_states)
    t0, t1 = 0.3, 2.1
    times = np.array([0.3, 0.75, 1.1, 1.6, 2.1])
    sim = simulate(model, v, x0, (t0, t1), times=times, breakpoints=breaks or None)
    ref_final, ref_states = ode_reference(model, v, x0, t0, t1, t_eval=times, breaks=breaks)
    scale = np.max(np.abs(ref_states))
    assert np.max(np.abs(sim.x_final - ref_final)) <= 1e-10 * scale
    assert np.max(np.abs(sim.x - ref_states)) <= 1e-10 * scale
    assert sim.error_estimate <= 1e-13 * scale
    np.testing.assert_array_equal(sim.t, times)
    np.testing.assert_array_equal(sim.x[:, -1], sim.x_final)


# -- closed forms ---------------------------------------------------------------------------


@pytest.mark.parametrize("model", [beam_model(5), modal_model()], ids=str)
@pytest.mark.parametrize("t0", [0.0, -1.25, 4.0])  # t0 + span exact
def test_constant_input(model, t0):
    a, span = 0.7, 2.5
    sim = simulate(model, lambda t: np.full_like(t, a), np.zeros(model.n_states), (t0, t0 + span))
    w, b = model.omega, model.b
    q = b * a * (1 - np.cos(w * span)) / w**2
    qd = b * a * np.sin(w * span) / w
    expected = interleave(a * span**2 / 2, a * span, w * q, qd)
    assert np.max(np.abs(sim.x_final - expected)) <= 20 * EPS * np.max(np.abs(expected))


@pytest.mark.parametrize("model", [beam_model(4), modal_model()], ids=str)
@pytest.mark.parametrize("mu", [0.37, 5.0, 33.0])
def test_cosine_input(model, mu):
    assert np.min(np.abs(model.omega - mu)) > 1.0  # resonance-free
    times = np.linspace(0.0, 3.0, 7)
    sim = simulate(model, lambda t: np.cos(mu * t), np.zeros(model.n_states), (0.0, 3.0), times)
    for k, t in enumerate(times):
        expected = exact_cosine_from_rest(model, mu, t)
        assert np.max(np.abs(sim.x[:, k] - expected)) <= 1e-14 * max(1.0, 1.0 / mu**2)


@pytest.mark.parametrize("model", [beam_model(5), modal_model(), FAST], ids=str)
def test_zero_input_is_free_rotation(model):
    rng = np.random.default_rng(7)
    x0 = rng.standard_normal(model.n_states)
    t0, t1 = -0.4, 3.3  # t1 - t0 is not a float: the simulator must use the exact span
    sim = simulate(model, np.zeros_like, x0, (t0, t1))
    with mpmath.workdps(40):
        span = mpmath.mpf(t1) - mpmath.mpf(t0)
        cos = np.array([float(mpmath.cos(mpmath.mpf(w) * span)) for w in model.omega])
        sin = np.array([float(mpmath.sin(mpmath.mpf(w) * span)) for w in model.omega])
        theta = float(mpmath.mpf(x0[0]) + mpmath.mpf(x0[1]) * span)
    xi0, eta0 = x0[2::2], x0[3::2]
    expected = interleave(theta, x0[1], xi0 * cos + eta0 * sin, -xi0 * sin + eta0 * cos)
    assert np.max(np.abs(sim.x_final - expected)) <= 1e-14 * np.max(np.abs(x0))
    assert sim.error_estimate == 0.0
    free = free_response(model, x0, t1, t0)
    assert np.max(np.abs(free - expected)) <= 1e-14 * np.max(np.abs(x0))
    if model.omega[-1] < 1e3:  # expm loses ~eps * |A| (t1 - t0) itself
        a, _ = system_matrices(model)
        np.testing.assert_allclose(free, expm(a * (t1 - t0)) @ x0, rtol=0, atol=1e-12)


def test_free_response_shapes_and_large_angles():
    model = HubBeam.from_modal([1.0, 3.0e5], [0.5, 0.01])
    x0 = np.array([0.1, -0.2, 0.3, 0.4, 0.5, -0.6])
    t = np.array([[0.0, 1.0], [2.5, 10.0]])
    out = free_response(model, x0, t)
    assert out.shape == (6, 2, 2)
    np.testing.assert_array_equal(out[:, 0, 0], x0)
    with mpmath.workdps(40):
        phase = mpmath.mpf(3.0e5) * mpmath.mpf(10.0)
        xi = float(mpmath.mpf(0.5) * mpmath.cos(phase) + mpmath.mpf(-0.6) * mpmath.sin(phase))
        eta = float(-mpmath.mpf(0.5) * mpmath.sin(phase) + mpmath.mpf(-0.6) * mpmath.cos(phase))
    assert abs(out[4, 1, 1] - xi) <= 4 * EPS
    assert abs(out[5, 1, 1] - eta) <= 4 * EPS


# -- large frequencies ----------------------------------------------------------------------


@pytest.mark.parametrize("t_span", [(0.0, 1.0), (0.5, 3.7), (-2.0, 8.0)])
@pytest.mark.parametrize("rest", [True, False])
def test_large_frequencies_polynomial(t_span, rest):
    coeffs = [0.3, -1.0, 2.0, 0.7]
    rng = np.random.default_rng(3)
    x0 = np.zeros(FAST.n_states) if rest else rng.standard_normal(FAST.n_states)
    sim = simulate(FAST, polynomial(coeffs), x0, t_span)
    expected = exact_polynomial(FAST, coeffs, x0, *t_span)
    err = np.abs(sim.x_final - expected)
    assert np.max(err) <= 1e-15 * np.linalg.norm(expected) + 4 * EPS
    # also relative to what the input can produce in each component (tiny for fast modes)
    tt = np.linspace(*t_span, 1001)
    scale = mode_scale(FAST, x0, np.max(np.abs(polynomial(coeffs)(tt))))
    assert np.max(err / scale) <= 1e-12
    assert sim.error_estimate <= 1e-14 * np.linalg.norm(expected)


def test_two_hundred_beam_modes():
    model = beam_model(200)
    assert model.omega[-1] > 3.9e5
    coeffs = [0.0, 1.0, -1.5, 0.6]
    x0 = np.zeros(model.n_states)
    sim = simulate(model, polynomial(coeffs), x0, (0.0, 1.0))
    expected = exact_polynomial(model, coeffs, x0, 0.0, 1.0, dps=30)
    err = np.abs(sim.x_final - expected)
    assert np.max(err) <= 1e-15 * np.linalg.norm(expected)
    scale = mode_scale(model, x0, 1.0)
    assert np.max(err / scale) <= 1e-11
    assert sim.error_estimate <= 1e-15 * np.linalg.norm(expected)


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(1, 4),
    seed=st.integers(0, 2**32 - 1),
    t0=st.floats(-5.0, 5.0),
    span=st.floats(0.05, 6.0),
    log_w=st.floats(-1.0, 4.0),
)
def test_polynomial_property(n, seed, t0, span, log_w):
    rng = np.random.default_rng(seed)
    omega = 10.0 ** (log_w + np.sort(rng.uniform(0.0, 1.0, n)) + np.arange(n) * 0.1)
    b = rng.choice([-1.0, 1.0], n) * rng.uniform(0.05, 2.0, n)
    model = HubBeam.from_modal(omega, b)
    coeffs = rng.standard_normal(rng.integers(1, 6))
    x0 = rng.standard_normal(model.n_states)
    sim = simulate(model, polynomial(coeffs), x0, (t0, t0 + span))
    expected = exact_polynomial(model, coeffs, x0, t0, t0 + span)
    tt = np.linspace(t0, t0 + span, 501)
    scale = mode_scale(model, x0, np.max(np.abs(polynomial(coeffs)(tt))))
    assert np.max(np.abs(sim.x_final - expected) / scale) <= 1e-12
    assert sim.error_estimate <= 1e-13 * np.max(scale)


# -- high polynomial degree -----------------------------------------------------------------


def test_degree_800_bump():
    p = 400
    model = beam_model(3)
    sim = simulate(model, lambda t: (4.0 * t * (1.0 - t)) ** p, np.zeros(8), (0.0, 1.0))
    with mpmath.workdps(30):
        area = float(mpmath.beta(p + 1, p + 1) * mpmath.mpf(4) ** p)
    assert abs(sim.x_final[1] - area) <= 1e-14 * area
    assert abs(sim.x_final[0] - area / 2) <= 1e-14 * area  # int (1 - s) v, v symmetric
    assert sim.error_estimate <= 1e-15


def test_degree_800_bernstein():
    deg = 800
    rng = np.random.default_rng(11)
    c = rng.standard_normal(deg + 1)
    k = np.arange(deg + 1)
    logc = gammaln(deg + 1) - gammaln(k + 1) - gammaln(deg - k + 1)

    def v(t):
        s = np.clip(t.ravel(), 1e-300, 1 - 1e-16)[:, None]
        return (np.exp(logc + k * np.log(s) + (deg - k) * np.log1p(-s)) @ c).reshape(t.shape)

    sim = simulate(beam_model(2), v, np.zeros(6), (0.0, 1.0))
    assert abs(sim.x_final[1] - c.sum() / (deg + 1)) <= 1e-12
    assert abs(sim.x_final[0] - np.sum(c * (deg + 1 - k)) / ((deg + 1) * (deg + 2))) <= 1e-12
    assert sim.error_estimate <= 1e-13


# -- output times, panels, error estimate ---------------------------------------------------


@pytest.mark.parametrize(
    "times",
    [
        [0.5, 0.9, 1.7, 2.0, 3.2],
        np.linspace(0.2, 3.5, 23),  # equal widths up to rounding: shared phase matrices
        [0.5, 0.8 * (1 + 1e-7), 1.1 * (1 + 1e-7), 1.4],  # same panel count, widths differ
    ],
    ids=["uneven", "linspace", "near-equal"],
)
def test_times_match_subinterval_runs(times):
    model = beam_model(4)
    v = CONTROLS["sin"][0]
    x0 = np.random.default_rng(5).standard_normal(model.n_states)
    times = np.asarray(times)
    sim = simulate(model, v, x0, (0.2, 3.5), times=times)
    edges = np.unique([0.2, *times, 3.5])
    x = x0
    expected = {0.2: x0}
    for lo, hi in itertools.pairwise(edges):
        x = simulate(model, v, x, (lo, hi)).x_final
        expected[float(hi)] = x
    for k, t in enumerate(times):
        want = expected[float(t)]
        np.testing.assert_allclose(sim.x[:, k], want, rtol=0, atol=1e-14 * np.max(np.abs(want)))
    np.testing.assert_allclose(sim.x_final, x, rtol=0, atol=1e-14 * np.max(np.abs(x)))
    assert sim.x.shape == (model.n_states, times.size)


def test_default_times_are_the_span():
    model = beam_model(2)
    sim = simulate(model, np.cos, np.ones(6), (1.0, 2.0))
    np.testing.assert_array_equal(sim.t, [1.0, 2.0])
    np.testing.assert_array_equal(sim.x[:, 0], np.ones(6))
    assert isinstance(sim, Simulation)
    assert sim.panels >= sim_module.MIN_PANELS
    assert sim.nodes_per_panel == 16


def test_chunking_does_not_change_the_result(monkeypatch):
    model = beam_model(6)
    v = CONTROLS["piecewise"][0]
    x0 = np.random.default_rng(2).standard_normal(model.n_states)
    times = np.linspace(0.0, 2.0, 9)
    big = simulate(model, v, x0, (0.0, 2.0), times=times, breakpoints=[1.1])
    monkeypatch.setattr(sim_module, "_CHUNK_ELEMENTS", 97)
    small = simulate(model, v, x0, (0.0, 2.0), times=times, breakpoints=[1.1])
    np.testing.assert_allclose(small.x, big.x, rtol=0, atol=1e-14 * np.max(np.abs(big.x)))
    assert small.panels == big.panels


def test_error_estimate_flags_under_resolution():
    model = beam_model(5)
    v = lambda t: np.sin(3.0 * t) + np.cos(50.0 * t)  # noqa: E731
    x0 = np.zeros(model.n_states)
    ref = simulate(model, v, x0, (0.0, 2.0), panels=5000)
    assert ref.error_estimate <= 1e-15
    for panels in (1, 2, 4, 8, 16):
        sim = simulate(model, v, x0, (0.0, 2.0), panels=panels)
        actual = np.linalg.norm(sim.x_final - ref.x_final)
        assert actual > 1e-12
        assert sim.error_estimate >= actual
        assert sim.panels == panels


def test_unaligned_jump_is_flagged_and_breakpoints_fix_it():
    model = beam_model(3)
    v = lambda t: np.where(t < 0.7701, 1.0, -0.5)  # noqa: E731
    x0 = np.zeros(model.n_states)
    aligned = simulate(model, v, x0, (0.0, 2.0), breakpoints=[0.7701])
    ref = ode_reference(model, v, x0, 0.0, 2.0, breaks=(0.7701,))
    assert np.max(np.abs(aligned.x_final - ref)) <= 1e-10 * np.max(np.abs(ref))
    assert aligned.error_estimate <= 1e-14
    blind = simulate(model, v, x0, (0.0, 2.0))
    actual = np.linalg.norm(blind.x_final - aligned.x_final)
    assert actual > 1e-6
    assert blind.error_estimate >= 0.5 * actual


def test_breakpoints_are_forgiving():
    """Order, repeats, end points and output times among the break points do not matter."""
    model = beam_model(3)
    v = CONTROLS["piecewise"][0]
    x0 = np.ones(model.n_states)
    times = [0.5, 1.1, 2.0]
    ref = simulate(model, v, x0, (0.0, 2.0), times=times, breakpoints=[1.1])
    for bp in ([1.1, 0.0, 2.0], [1.1, 1.1], (1.1,), 1.1, []):
        sim = simulate(model, v, x0, (0.0, 2.0), times=times, breakpoints=bp)
        np.testing.assert_array_equal(sim.x, ref.x)
        assert sim.panels == ref.panels


def test_terminal_error():
    model = beam_model(2)
    sim = simulate(model, np.sin, np.zeros(6), (0.0, 1.0))
    x1 = sim.x_final + np.array([3.0, 4.0, 0, 0, 0, 0])
    assert terminal_error(sim, x1) == pytest.approx(5.0, abs=1e-12)
    assert sim.terminal_error(sim.x_final) == 0.0
    with pytest.raises(ValueError, match="x1"):
        terminal_error(sim, np.zeros(5))


def test_result_is_frozen():
    sim = simulate(beam_model(1), np.sin, np.zeros(4), (0.0, 1.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        sim.panels = 3  # type: ignore[misc]
    for arr in (sim.t, sim.x, sim.x_final):
        with pytest.raises(ValueError):
            arr[0] = 1.0


# -- bad input ------------------------------------------------------------------------------

MODEL = beam_model(2)
X0 = np.zeros(6)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"x0": np.zeros(5)}, "x0"),
        ({"x0": [0, 0, np.nan, 0, 0, 0]}, "x0"),
        ({"x0": np.zeros((2, 3))}, "x0"),
        ({"t_span": (1.0, 0.0)}, "t_span"),
        ({"t_span": (1.0, 1.0)}, "t_span"),
        ({"t_span": (0.0, np.inf)}, "t_span"),
        ({"t_span": (0.0, np.nan)}, "t_span"),
        ({"t_span": (0.0, 1.0, 2.0)}, "t_span"),
        ({"t_span": 3.0}, "t_span"),
        ({"t_span": ("a", "b")}, "t_span"),
        ({"times": [0.5, 0.2]}, "times"),
        ({"times": [0.5, 0.5]}, "times"),
        ({"times": [-0.1, 0.5]}, "times"),
        ({"times": [0.5, 1.5]}, "times"),
        ({"times": [np.nan]}, "times"),
        ({"times": []}, "times"),
        ({"panels": 0}, "panels"),
        ({"panels": 2.5}, "panels"),
        ({"nodes_per_panel": 1}, "nodes_per_panel"),
        ({"nodes_per_panel": 65}, "nodes_per_panel"),
        ({"breakpoints": [-0.1]}, "breakpoints"),
        ({"breakpoints": [0.5, 1.5]}, "breakpoints"),
        ({"breakpoints": [np.nan]}, "breakpoints"),
        ({"breakpoints": ["a"]}, "breakpoints"),
        ({"control": lambda t: 1.0}, "control"),
        ({"control": lambda t: t[:-1]}, "control"),
        ({"control": lambda t: np.full_like(t, np.nan)}, "control"),
        ({"control": lambda t: np.where(t > 0.5, np.inf, 0.0)}, "control"),
        ({"control": lambda t: t + 1j}, "control"),
        ({"control": lambda t: np.array(["a"] * t.size)}, "control"),
    ],
)
def test_bad_input_names_argument(kwargs, name):
    args = {"model": MODEL, "control": np.sin, "x0": X0, "t_span": (0.0, 1.0), **kwargs}
    with pytest.raises(ValueError, match=name):
        simulate(**args)


def test_bad_types():
    with pytest.raises(TypeError, match="model"):
        simulate("beam", np.sin, X0, (0.0, 1.0))
    with pytest.raises(TypeError, match="control"):
        simulate(MODEL, 1.0, X0, (0.0, 1.0))
    with pytest.raises(ValueError, match="x0"):
        free_response(MODEL, np.zeros(3), 1.0)
    with pytest.raises(ValueError, match="t"):
        free_response(MODEL, X0, [1.0, np.nan])


def test_simulator_is_independent_of_the_steering_code():
    """The verifier may use only the model, argument checks and errors."""
    source = Path(sim_module.__file__).read_text()
    allowed = {"_validate", "model", "errors"}
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            assert node.module in allowed or (
                node.module is None and all(a.name in allowed for a in node.names)
            ), ast.dump(node)
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            assert not node.module.startswith("hubbeam") or node.module in {
                f"hubbeam.{m}" for m in allowed
            }
        if isinstance(node, ast.Import):
            assert all(not a.name.startswith("hubbeam") for a in node.names)
    assert math.isfinite(EPS)


@pytest.mark.parametrize("nodes", [2, 3, 4])
def test_convergence_order_of_the_verifier(nodes):
    # The simulator verifies every plan: its composite n-point Gauss-Legendre rule must
    # converge at order 2n. Reference: the exact state by mpmath quadrature at 40 digits
    # of the variation-of-constants integrals (independent of the simulator's code).
    import mpmath

    mpmath.mp.dps = 40
    model = HubBeam.from_modal([3.0, 7.5], [-0.6, -0.2])
    a, T = 2.3, 2.0

    def v(t):
        return np.sin(a * t) + 0.3 * t**2

    def vm(s):
        return mpmath.sin(a * s) + mpmath.mpf(3) / 10 * s**2

    ref = [mpmath.quad(lambda s: (T - s) * vm(s), [0, T]), mpmath.quad(vm, [0, T])]
    for w, b in zip(model.omega, model.b, strict=True):
        z = 1j * b * mpmath.quad(lambda s, w=w: mpmath.exp(-1j * w * (T - s)) * vm(s), [0, T])
        ref += [z.real, z.imag]
    exact = np.array([float(r) for r in ref])
    errs = [
        np.linalg.norm(
            simulate(model, v, np.zeros(6), (0.0, T), panels=p, nodes_per_panel=nodes).x_final
            - exact
        )
        for p in (16, 32)
    ]
    order = math.log2(errs[0] / errs[1])
    assert abs(order - 2 * nodes) < 0.25, (order, errs)


@pytest.mark.parametrize("n", [12, 16, 20, 36, 48])
def test_gauss_rules_are_correctly_rounded(n):
    """Nodes and weights against mpmath (roots of P_n refined at 40 digits, weights
    2 / ((1 - x^2) P_n'(x)^2)): within an ulp or two, where numpy's leggauss weights are off
    by up to 1e-12 at 48 nodes."""
    sim_module = importlib.import_module("hubbeam.simulate")
    g, w = sim_module._gauss(n)
    assert np.all(np.diff(g) > 0)
    with mpmath.workdps(40):
        for x, wt in zip(g, w, strict=True):
            r = mpmath.findroot(lambda t: mpmath.legendre(n, t), mpmath.mpf(float(x)))
            d = mpmath.diff(lambda t: mpmath.legendre(n, t), r)
            assert abs(float(r) - x) <= 2 * np.spacing(abs(float(r)) + 1e-300)
            ref = 2 / ((1 - r * r) * d * d)
            assert abs(float((wt - ref) / ref)) < 4e-16


# -- exact integration of a piecewise Chebyshev control ------------------------------------


@dataclasses.dataclass(frozen=True)
class _Pieces:
    """A piecewise Chebyshev control on equal panels (the attributes simulate_piecewise
    reads), evaluable for the references."""

    edges: np.ndarray
    mid: np.ndarray
    half: np.ndarray
    coef: np.ndarray


def _pieces(t0, t1, panels, degree, seed, edge_shift=0.0):
    """Random coefficients decaying like a smooth function's; float64 centres as a plan
    forms them (``t0 + (2 p + 1) h``), edges moved by ``edge_shift`` half widths."""
    rng = np.random.default_rng(seed)
    h = (t1 - t0) / (2 * panels)
    mid = t0 + (2.0 * np.arange(panels) + 1.0) * h
    edges = np.concatenate((t0 + 2.0 * np.arange(panels) * h, [t1]))
    edges[1:-1] += edge_shift * h * rng.uniform(-1.0, 1.0, panels - 1)
    coef = rng.normal(size=(panels, degree + 1)) * 0.5 ** np.arange(degree + 1)
    return _Pieces(edges, mid, np.full(panels, h), coef)


def _augmented_reference(model, pieces, x0, dps=40):
    """``x(t1)`` in mpmath: on each panel the control is a polynomial in ``s - edges[p]``,
    generated by a chain of integrators appended to (2.1) written from ``model.A``; the
    augmented system's exponential (mpmath ``expm``) carries the state across the panel."""
    a = model.A
    n = a.shape[0]
    bvec = model.b_vector
    with mpmath.workdps(dps):
        x = mpmath.matrix([mpmath.mpf(float(v)) for v in x0])
        deg = pieces.coef.shape[1] - 1
        # monomial coefficients of T_k(u) (integers)
        cheb = [[1], [0, 1]]
        for k in range(2, deg + 1):
            prev, cur = cheb[k - 2], cheb[k - 1]
            cheb.append([2 * c for c in [0, *cur]])
            for i, c in enumerate(prev):
                cheb[k][i] -= c
        for p in range(pieces.mid.size):
            lo, hi = mpmath.mpf(float(pieces.edges[p])), mpmath.mpf(float(pieces.edges[p + 1]))
            mid, h = mpmath.mpf(float(pieces.mid[p])), mpmath.mpf(float(pieces.half[p]))
            beta = [mpmath.mpf(0)] * (deg + 1)  # v = sum beta_i u^i
            for k in range(deg + 1):
                for i, c in enumerate(cheb[k]):
                    beta[i] += mpmath.mpf(float(pieces.coef[p, k])) * c
            u0 = (lo - mid) / h
            # derivatives in s at lo: h^-i sum_l beta_l l!/(l-i)! u0^(l-i)
            ders = [
                sum(beta[ll] * mpmath.ff(ll, i) * u0 ** (ll - i) for ll in range(i, deg + 1))
                / h**i
                for i in range(deg + 1)
            ]
            size = n + deg + 1
            big = mpmath.zeros(size, size)
            for i in range(n):
                for j in range(n):
                    big[i, j] = mpmath.mpf(float(a[i, j]))
                big[i, n] = mpmath.mpf(float(bvec[i]))
            for i in range(deg):
                big[n + i, n + i + 1] = 1
            state = mpmath.matrix([*x, *ders])
            x = (mpmath.expm(big * (hi - lo)) * state)[:n]
        return np.array([float(v) for v in x])


@pytest.mark.parametrize(
    ("damping", "panels", "degree", "shift"),
    [(0.0, 3, 6, 0.0), (0.0, 5, 9, 1e-9), (0.05, 4, 7, 0.0), (0.2, 3, 8, 1e-9)],
)
def test_simulate_piecewise_is_exact(damping, panels, degree, shift):
    """Against the augmented-exponential reference in mpmath: the exact integration of the
    panels' polynomials (with the edges off the centres by up to 1e-9 half widths, which the
    first-order edge terms take up), within its error estimate."""
    model = HubBeam.from_modal([2.0, 7.5], [0.8, -0.45], damping=damping)
    pieces = _pieces(0.0, 1.5, panels, degree, seed=panels + degree, edge_shift=shift)
    x0 = np.array([0.1, -0.2, 0.01, 0.02, -0.03, 0.005])
    sim = sim_module.simulate_piecewise(model, pieces, x0)
    ref = _augmented_reference(model, pieces, x0)
    err = np.linalg.norm(sim.x_final - ref)
    assert err < 1e-14 * np.linalg.norm(ref)
    assert err <= sim.error_estimate + 8 * EPS * np.linalg.norm(ref)
    assert sim.panels == panels and sim.t[0] == 0.0 and sim.t[1] == 1.5
    if shift:  # the edge terms matter: ignoring the shifts misses by about shift * h * |v|
        moved = dataclasses.replace(pieces, edges=_pieces(0.0, 1.5, panels, degree, 0).edges)
        off = sim_module.simulate_piecewise(model, moved, x0).x_final
        assert np.linalg.norm(off - ref) > 1e3 * err


def test_simulate_piecewise_agrees_with_the_quadrature_on_fast_modes():
    """Many panels against fast modes (1e5 rad/s): the exact result and the sampled one
    (48 nodes, panels that resolve the modes) agree within the quadrature's estimate."""
    pieces = _pieces(0.0, 0.02, 400, 30, seed=7)
    x0 = np.zeros(FAST.n_states)
    exact = sim_module.simulate_piecewise(FAST, pieces, x0)

    def v(t):
        idx = np.clip(np.searchsorted(pieces.edges, t, side="right") - 1, 0, 399)
        u = (t - pieces.mid[idx]) / pieces.half[idx]
        vander = np.polynomial.chebyshev.chebvander(u, 30)
        return np.sum(vander * pieces.coef[idx], axis=1)

    sampled = simulate(FAST, v, x0, (0.0, 0.02), breakpoints=pieces.edges, nodes_per_panel=48)
    gap = np.linalg.norm(exact.x_final - sampled.x_final)
    assert gap <= sampled.error_estimate + exact.error_estimate + 1e-13 * np.linalg.norm(
        sampled.x_final
    )


def test_simulate_piecewise_bad_input():
    pieces = _pieces(0.0, 1.0, 4, 5, seed=1)
    model = HubBeam.from_modal([2.0, 7.5], [0.8, -0.45])
    x0 = np.zeros(model.n_states)
    with pytest.raises(TypeError, match="piecewise Chebyshev"):
        sim_module.simulate_piecewise(model, lambda t: t, x0)
    with pytest.raises(TypeError, match="HubBeam"):
        sim_module.simulate_piecewise("beam", pieces, x0)
    uneven = dataclasses.replace(pieces, half=pieces.half * np.array([1.0, 1.0, 1.0, 1.1]))
    with pytest.raises(ValueError, match="half"):
        sim_module.simulate_piecewise(model, uneven, x0)
    nan = pieces.coef.copy()
    nan[1, 2] = np.nan
    with pytest.raises(ValueError, match="coef"):
        sim_module.simulate_piecewise(model, dataclasses.replace(pieces, coef=nan), x0)
    with pytest.raises(ValueError, match="coef"):
        sim_module.simulate_piecewise(model, dataclasses.replace(pieces, coef=nan[0]), x0)
    with pytest.raises(ValueError, match="edges"):
        sim_module.simulate_piecewise(
            model, dataclasses.replace(pieces, edges=pieces.edges[::-1]), x0
        )
    with pytest.raises(ValueError, match="x0"):
        sim_module.simulate_piecewise(model, pieces, np.zeros(3))
    with pytest.raises(ValueError, match="simulate"):
        sim_module.simulate_piecewise(FAST, _pieces(0.0, 1.0, 2, 5, seed=1), np.zeros(12))
    with pytest.raises(ValueError, match="real"):
        sim_module.simulate_piecewise(
            model, dataclasses.replace(pieces, coef=pieces.coef * (1 + 1j)), x0
        )
    with pytest.raises(ValueError, match=r"control\.mid must be real"):
        sim_module.simulate_piecewise(model, dataclasses.replace(pieces, mid=pieces.mid + 0j), x0)
    # panels that are not equal and centred: refused, not integrated as if they were
    uneven = pieces.edges.copy()
    uneven[2] += 0.3 * pieces.half[0]
    bad = [
        dataclasses.replace(pieces, edges=uneven),
        dataclasses.replace(pieces, mid=pieces.edges[:-1]),
        dataclasses.replace(pieces, half=2 * pieces.half),
        dataclasses.replace(pieces, edges=pieces.edges + 1e-3 * pieces.half[0]),
    ]
    for b in bad:
        assert "edges" in sim_module.piecewise_obstacle(model, b)
        with pytest.raises(ValueError, match="mid"):
            sim_module.simulate_piecewise(model, b, x0)
    assert sim_module.piecewise_obstacle(model, pieces) is None


def test_simulate_piecewise_refuses_panels_float64_cannot_place():
    """Far from t = 0 short panels' float64 edges miss mid +- half by more than 1e-9 half
    widths: refused (a plan there is verified by the quadrature, which samples the
    control's own evaluator)."""
    model = HubBeam.from_modal([2.0, 7.5], [0.8, -0.45])
    near = _pieces(0.0, 2.0, 100, 6, seed=2)
    far = _pieces(3.7e7, 3.7e7 + 2.0, 100, 6, seed=2)
    assert sim_module.piecewise_obstacle(model, near) is None
    reason = sim_module.piecewise_obstacle(model, far)
    assert reason is not None and "far from 0" in reason
    with pytest.raises(ValueError, match="far from 0"):
        sim_module.simulate_piecewise(model, far, np.zeros(model.n_states))


def test_simulate_piecewise_estimate_covers_sums_of_one_sign():
    """A control of one sign on many panels (the panel sums drift instead of cancelling):
    the error estimate still covers the actual error of int v and of the modes (reference:
    the same control's exact integral, v = 1 + u / 4 on every panel, in closed form)."""
    model = HubBeam.from_modal([3.0], [0.7])
    panels = 20_000
    pieces = _pieces(0.0, 2.0, panels, 1, seed=4)
    coef = np.tile([1.0, 0.25], (panels, 1))
    pieces = dataclasses.replace(pieces, coef=coef)
    sim = sim_module.simulate_piecewise(model, pieces, np.zeros(model.n_states))
    with mpmath.workdps(40):
        h = mpmath.mpf(float(pieces.half[0]))
        rate = mpmath.mpf(0)
        angle = mpmath.mpf(0)
        z = mpmath.mpc(0)
        w = mpmath.mpf(3.0)
        t1 = mpmath.mpf(2.0)
        # v(s) = 1 + (s - mid_p) / (4 h) on [edges_p, edges_p+1], exact float64 edges
        for p in range(0, panels, 1):
            lo, hi = mpmath.mpf(float(pieces.edges[p])), mpmath.mpf(float(pieces.edges[p + 1]))
            mid = mpmath.mpf(float(pieces.mid[p]))
            a0, a1 = 1 - mid / (4 * h), 1 / (4 * h)  # v = a0 + a1 s
            rate += a0 * (hi - lo) + a1 * (hi**2 - lo**2) / 2
            angle += (t1 * a0) * (hi - lo) + (t1 * a1 - a0) * (hi**2 - lo**2) / 2
            angle -= a1 * (hi**3 - lo**3) / 3
            # int e^{-i w (t1 - s)} (a0 + a1 s) ds
            e_hi, e_lo = mpmath.exp(1j * w * (hi - t1)), mpmath.exp(1j * w * (lo - t1))
            z += (a0 + a1 * hi) * e_hi / (1j * w) - (a0 + a1 * lo) * e_lo / (1j * w)
            z -= a1 * (e_hi - e_lo) / (1j * w) ** 2
        z *= 1j * mpmath.mpf(0.7)
        ref = np.array([float(angle), float(rate), float(z.real), float(z.imag)])
    err = np.linalg.norm(sim.x_final - ref)
    assert err <= sim.error_estimate


@pytest.mark.parametrize(
    ("kwargs", "error", "name"),
    [
        ({"control": lambda t: t > 0.5}, ValueError, "control"),
        ({"control": lambda t: np.full(t.shape, "1.0")}, ValueError, "control"),
        ({"error_estimate": "yes"}, TypeError, "error_estimate"),
        ({"error_estimate": 1}, TypeError, "error_estimate"),
        ({"breakpoints": [[0.2, 0.4], [0.6, 0.8]]}, ValueError, "breakpoints"),
    ],
)
def test_bad_control_values_and_flags_are_named(kwargs, error, name):
    args = {"model": MODEL, "control": np.sin, "x0": X0, "t_span": (0.0, 1.0), **kwargs}
    with pytest.raises(error, match=name):
        simulate(**args)


def test_simulate_piecewise_refuses_bool_and_string_coefficients():
    pieces = _pieces(0.0, 1.0, 4, 5, seed=1)
    model = HubBeam.from_modal([2.0, 7.5], [0.8, -0.45])
    x0 = np.zeros(model.n_states)
    for coef in (pieces.coef > 0, pieces.coef.astype(str)):
        with pytest.raises(ValueError, match=r"control\.coef"):
            sim_module.simulate_piecewise(model, dataclasses.replace(pieces, coef=coef), x0)
    with pytest.raises(TypeError, match="error_estimate"):
        sim_module.simulate_piecewise(model, pieces, x0, error_estimate="yes")
