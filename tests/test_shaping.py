"""Input shaping reaches its own claims on the nominal model (so that the comparison is fair)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hubbeam.beam import lab_arm
from hubbeam.model import HubBeam
from hubbeam.shaping import (
    Shaper,
    convolve_shapers,
    rigid_profile,
    shaped_rest_to_rest,
    zv_shaper,
    zvd_shaper,
)
from hubbeam.simulate import simulate

ARM = lab_arm()


def _sim(model, ctrl):
    bp = ctrl.breakpoints[(ctrl.breakpoints > ctrl.t0) & (ctrl.breakpoints < ctrl.t1)]
    bp = bp if bp.size else None
    return simulate(
        model, ctrl.control, np.zeros(model.n_states), (ctrl.t0, ctrl.t1), breakpoints=bp
    )


def test_zv_and_zvd_impulses():
    w = 7.0
    zv = zv_shaper(w)
    assert np.allclose(zv.amplitudes, [0.5, 0.5])
    assert np.allclose(zv.times, [0.0, math.pi / w])
    zvd = zvd_shaper(w)
    assert np.allclose(zvd.amplitudes, [0.25, 0.5, 0.25])
    assert np.allclose(zvd.times, [0.0, math.pi / w, 2 * math.pi / w])
    both = convolve_shapers(zv, zv)
    assert np.allclose(both.amplitudes, zvd.amplitudes) and np.allclose(both.times, zvd.times)
    for s in (zv, zvd):
        assert s.amplitudes.sum() == pytest.approx(1.0)
        assert s.residual(w) <= 1e-15
    # damped ZV cancels a damped mode: sum A_i e^{zeta w t_i} e^{i w_d t_i} = 0
    z = 0.05
    d = zv_shaper(w, zeta=z)
    wd = w * math.sqrt(1 - z * z)
    assert abs(np.sum(d.amplitudes * np.exp((z * w + 1j * wd) * d.times))) <= 1e-14


def test_convolution_cancels_every_mode():
    model = HubBeam(ARM, 4)
    train = convolve_shapers(*(zv_shaper(w) for w in model.omega))
    assert train.n_impulses == 16
    assert train.length == pytest.approx(sum(math.pi / w for w in model.omega))
    assert np.all(train.residual(model.omega) <= 1e-13)
    assert train.residual(1.5 * model.omega[0]) > 0.1


@pytest.mark.parametrize("profile", ["bang-bang", "smooth"])
def test_rigid_profile_reaches_the_angle(profile):
    D, theta = 1.7, 0.9
    v = rigid_profile(theta, D, profile)
    g, w = np.polynomial.legendre.leggauss(30)
    edges = np.linspace(0.0, D, 201)  # breakpoint D/2 is an edge
    lo, hi = edges[:-1, None], edges[1:, None]
    s = 0.5 * (lo + hi) + 0.5 * (hi - lo) * g
    wt = 0.5 * (hi - lo) * w
    assert abs(np.sum(wt * v(s))) <= 1e-13  # ends at rest
    assert np.sum(wt * (D - s) * v(s)) == pytest.approx(theta, rel=1e-13)
    assert v(np.array([-0.1, D + 0.1])).tolist() == [0.0, 0.0]


@pytest.mark.parametrize("profile", ["bang-bang", "smooth"])
@pytest.mark.parametrize("kind", ["zv", "zvd"])
def test_single_mode_zero_residual(profile, kind):
    """Shaped for mode 1 of a one-mode model: that mode ends at rest, to rounding."""
    model = HubBeam(ARM, 1)
    theta = math.pi / 2
    shaped = shaped_rest_to_rest(model, theta, 2.0, shaper=kind, profile=profile)
    plain = shaped_rest_to_rest(model, theta, 2.0, shaper="none", profile=profile)
    e_shaped = model.elastic_energy(_sim(model, shaped).x_final)
    e_plain = model.elastic_energy(_sim(model, plain).x_final)
    assert e_plain > 1e-8
    assert e_shaped <= 1e-20 * e_plain
    x = _sim(model, shaped).x_final
    assert x[0] == pytest.approx(theta, rel=1e-13) and abs(x[1]) <= 1e-13


@pytest.mark.parametrize("kind", ["zv", "zvd"])
def test_multi_mode_rest_to_rest(kind):
    model = HubBeam(ARM, 3)
    s = shaped_rest_to_rest(model, 1.0, 2.0, t0=0.5, shaper=kind, profile="smooth")
    factor = 1 if kind == "zv" else 2
    assert s.shaper_length == pytest.approx(factor * sum(math.pi / w for w in model.omega))
    assert s.t1 == pytest.approx(0.5 + 2.0 + s.shaper_length)
    assert s.n_impulses == (2 if kind == "zv" else 3) ** 3
    x1 = model.state(theta=1.0)
    x = _sim(model, s).x_final
    assert np.linalg.norm(x - x1) <= 1e-12


def _amplitude(model, ctrl, e):
    m = HubBeam.from_modal(model.omega * (1 + e), model.b)
    return math.sqrt(m.elastic_energy(_sim(m, ctrl).x_final))


def test_zvd_flat_sensitivity_zv_linear():
    """Residual vs frequency error, relative to the unshaped profile at the same error.

    For an undamped mode the ratio is exactly ``|sum_i A_i e^{i omega t_i}|``:
    ``|cos(pi (1 + e) / 2)| = O(|e|)`` for ZV and its square ``O(e^2)`` for ZVD, whose
    derivative at ``e = 0`` vanishes.
    """
    model = HubBeam(ARM, 1)
    plain = shaped_rest_to_rest(model, 1.0, 2.0, shaper="none", profile="smooth")
    zv = shaped_rest_to_rest(model, 1.0, 2.0, shaper="zv", profile="smooth")
    zvd = shaped_rest_to_rest(model, 1.0, 2.0, shaper="zvd", profile="smooth")
    h = 0.02

    def ratio(ctrl, e):
        return _amplitude(model, ctrl, e) / _amplitude(model, plain, e)

    r_zv = {e: ratio(zv, e) for e in (h, h / 2)}
    r_zvd = {e: ratio(zvd, e) for e in (-h, h, h / 2)}
    for e, r in r_zv.items():
        assert r == pytest.approx(abs(math.cos(math.pi * (1 + e) / 2)), rel=1e-8)
    for e, r in r_zvd.items():
        assert r == pytest.approx(math.cos(math.pi * (1 + e) / 2) ** 2, rel=1e-8)
    assert r_zv[h] / r_zv[h / 2] == pytest.approx(2.0, rel=0.01)  # first order
    assert r_zvd[h] / r_zvd[h / 2] == pytest.approx(4.0, rel=0.01)  # second order
    slope_zv = r_zv[h] / h
    slope_zvd = (r_zvd[h] - r_zvd[-h]) / (2 * h)  # central difference at e = 0
    assert abs(slope_zvd) <= 1e-3 * slope_zv
    assert r_zvd[h] / h <= 0.05 * slope_zv


@pytest.mark.parametrize("profile", ["bang-bang", "smooth"])
def test_control_equals_direct_convolution(profile):
    model = HubBeam(ARM, 3)
    s = shaped_rest_to_rest(model, 0.7, 1.5, t0=0.2, shaper="zvd", profile=profile)
    base = rigid_profile(0.7, 1.5, profile)
    t = np.random.default_rng(1).uniform(0.2, s.t1, 500)
    direct = sum(
        a * base(t - 0.2 - ti)
        for a, ti in zip(s.impulses.amplitudes, s.impulses.times, strict=True)
    )
    assert np.allclose(s.control(t), direct, rtol=0, atol=1e-12)
    # energy and peak against a dense evaluation
    edges = np.unique(np.concatenate(([s.t0], s.breakpoints, [s.t1])))
    g, w = np.polynomial.legendre.leggauss(20)
    lo, hi = edges[:-1, None], edges[1:, None]
    nodes = 0.5 * (lo + hi) + 0.5 * (hi - lo) * g
    e = float(np.sum(0.5 * (hi - lo) * w * s.control(nodes) ** 2))
    assert s.control_energy == pytest.approx(e, rel=1e-8)
    dense = np.abs(s.control(np.linspace(s.t0, s.t1, 40001)))
    assert s.peak_control == pytest.approx(dense.max(), rel=1e-4)


def test_bad_input():
    model = HubBeam(ARM, 2)
    with pytest.raises(ValueError, match="omega"):
        zv_shaper(0.0)
    with pytest.raises(ValueError, match="zeta"):
        zvd_shaper(1.0, zeta=1.0)
    with pytest.raises(ValueError, match="duration"):
        shaped_rest_to_rest(model, 1.0, -2.0)
    with pytest.raises(ValueError, match="shaper"):
        shaped_rest_to_rest(model, 1.0, 2.0, shaper="zvdd")
    with pytest.raises(ValueError, match="modes"):
        shaped_rest_to_rest(model, 1.0, 2.0, modes=[3])
    with pytest.raises(ValueError, match="profile"):
        shaped_rest_to_rest(model, 1.0, 2.0, profile="trapezoid")
    with pytest.raises(ValueError, match="shapers"):
        convolve_shapers()
    with pytest.raises(TypeError, match="model"):
        shaped_rest_to_rest(None, 1.0, 2.0)
    with pytest.raises(ValueError, match="times"):
        Shaper([1.0], [-1.0])


def test_selected_modes_only():
    model = HubBeam(ARM, 3)
    s = shaped_rest_to_rest(model, 1.0, 2.0, shaper="zv", modes=[2])
    assert s.n_impulses == 2
    assert s.shaper_length == pytest.approx(math.pi / model.omega[1])
    assert np.allclose(s.shaped_frequencies, [model.omega[1]])


def test_start_times_float64_cannot_resolve_are_refused_naming_t0():
    # at t0 = 1e16 the plan ended at [-0.25, -0.75] instead of [1, 0]; at 1e300, t1 == t0
    model = HubBeam(ARM, 3)
    s = shaped_rest_to_rest(model, 1.0, 2.0, t0=1e9)  # resolvable: still reaches the target
    assert np.allclose(s.state(s.t1)[:2], [1.0, 0.0], rtol=0, atol=1e-6)
    for t0 in (1e12, 1e16, 1e300, -1e300, 1.7e308):
        with pytest.raises(ValueError, match=r"t0=.*too far from 0"):
            shaped_rest_to_rest(model, 1.0, 2.0, t0=t0)


@pytest.mark.parametrize("duration", [1e151, 1e300])
def test_durations_beyond_float64_are_refused_naming_duration(duration):
    model = HubBeam(ARM, 3)
    with pytest.raises(ValueError, match="duration must be at most"):
        shaped_rest_to_rest(model, 1.0, duration)
