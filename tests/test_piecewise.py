"""The piecewise re-expansion of a plan's control (hubbeam.piecewise).

References come from mpmath (the series evaluated term by term at 40 digits) and from
numpy's bisection (``searchsorted``) for the panel lookup; the steering tests check that the
re-expansion is what the verifier simulates and what a plan returns, so that a wrong one is
refused.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

import hubbeam.piecewise as pw
from hubbeam import Beam, HubBeam, PrecisionError, steer
from hubbeam.flat import ModalSeries

BEAM = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5, hub_inertia=0.3)


def _vibrating(model: HubBeam) -> np.ndarray:
    j = np.arange(1, model.n_modes + 1)
    return model.state(0.0, 0.0, 0.01 / j**2, 0.01 * model.omega / j**2)


def _mp_value(series: ModalSeries, t: float) -> float:
    """Column 0 of the series at ``t``, term by term in mpmath (40 digits)."""
    with mpmath.workdps(40):
        t0, t1 = mpmath.mpf(series.t0), mpmath.mpf(series.t1)
        x = 2 * (mpmath.mpf(t) - t0) / (t1 - t0) - 1
        m = series.rigid.shape[0]
        cheb = [mpmath.chebyt(k, x) for k in range(m)]
        val = mpmath.fsum(mpmath.mpf(series.rigid[k, 0]) * cheb[k] for k in range(m))
        if series.modal is not None:
            for j, w in enumerate(series.omega):
                g = mpmath.fsum(
                    mpmath.mpc(complex(series.modal[k, j, 0])) * cheb[k] for k in range(m)
                )
                val += mpmath.re(mpmath.exp(1j * mpmath.mpf(w) * (mpmath.mpf(t) - t0)) * g)
        return float(val)


def _size(series: ModalSeries) -> float:
    """``sum |coefficients|`` of column 0: the scale of its float64 rounding."""
    out = float(np.abs(series.rigid[:, 0]).sum())
    if series.modal is not None:
        out += float(np.abs(series.modal[:, :, 0]).sum())
    return out


@pytest.mark.parametrize("kind", ["rest", "vibrating"])
def test_reexpansion_matches_the_series_to_rounding(kind):
    model = HubBeam(BEAM, 16)
    x1 = model.state(1.0)
    x0 = model.state(0.0) if kind == "rest" else _vibrating(model)
    m = steer(model, x0, x1, 0.0, 1.5)
    series = m._control
    p = series.piecewise
    assert isinstance(p, pw.PiecewiseChebyshev)
    rng = np.random.default_rng(1)
    t = np.concatenate([[0.0, 1.5], p.edges[1:-1], rng.uniform(0.0, 1.5, 40)])
    ref = np.array([_mp_value(series, float(s)) for s in t])
    assert np.max(np.abs(p(t) - ref)) <= 1e-14 * _size(series)
    assert p.tail <= pw.MAX_TAIL * np.max(np.abs(p.coef))


def test_the_lookup_finds_the_panel_of_every_time():
    series = steer(
        HubBeam(BEAM, 10), _vibrating(HubBeam(BEAM, 10)), HubBeam(BEAM, 10).state(1.0), 0.0, 2.0
    )._control
    p = series.piecewise
    assert p.lut is not None
    e = p.edges
    t = np.concatenate(
        [
            e,
            np.nextafter(e, -np.inf),
            np.nextafter(e, np.inf),
            np.random.default_rng(2).uniform(0, 2, 5000),
        ]
    )
    t = np.clip(t, e[0], e[-1])
    idx, x = p._local(t)
    ref = np.clip(np.searchsorted(e, t, side="right") - 1, 0, e.size - 2)
    assert np.array_equal(idx, ref)
    assert np.all(np.abs(x) <= 1.0 + 1e-12)


@pytest.mark.parametrize("kind", ["rest", "vibrating"])
def test_a_low_degree_series_is_not_reexpanded(kind):
    """Where the direct evaluation is cheap it is kept, and it is the plan's control."""
    model = HubBeam(BEAM, 2)
    x0 = model.state(0.0) if kind == "rest" else _vibrating(model)
    m = steer(model, x0, model.state(1.0), 0.0, 1.0)
    assert m._control.piecewise is None
    t = np.linspace(0.0, 1.0, 7)
    assert np.array_equal(m.control(t), m._control(t)[0])


def test_an_unresolved_series_is_not_reexpanded(monkeypatch):
    """The measured tail decides: a degree far too low for the panels is refused."""
    model = HubBeam(BEAM, 12)
    series = steer(model, _vibrating(model), model.state(1.0), 0.0, 2.0)._control
    monkeypatch.setattr(pw, "panel_degree", lambda a: 4)
    assert pw.reexpand(series) is None


def test_the_plan_returns_the_function_it_verified():
    model = HubBeam(BEAM, 12)
    m = steer(model, _vibrating(model), model.state(1.0), 0.0, 2.0)
    p = m._control.piecewise
    assert p is not None
    t = np.linspace(0.0, 2.0, 1001)
    assert np.array_equal(m.control(t), p(t))
    assert m.peak_control >= np.max(np.abs(p(t)))


@pytest.mark.parametrize("kind", ["rest", "vibrating"])
def test_a_wrong_reexpansion_is_refused(monkeypatch, kind):
    """The verifier simulates the re-expansion: 1% off, the plan does not pass."""
    real = pw.reexpand

    def wrong(series, column=0):
        p = real(series, column)
        if p is None:
            return None
        return pw.PiecewiseChebyshev(p.edges, 1.01 * p.coef, p.tail, p.mid, p.half, p.lut)

    monkeypatch.setattr(pw, "reexpand", wrong)
    model = HubBeam(BEAM, 16)
    x0 = model.state(0.0) if kind == "rest" else _vibrating(model)
    with pytest.raises(PrecisionError, match="does not meet"):
        steer(model, x0, model.state(1.0), 0.0, 2.0)


def test_rounding_noise_is_measured_against_longdouble():
    model = HubBeam(BEAM, 12)
    p = steer(model, _vibrating(model), model.state(1.0), 0.0, 2.0)._control.piecewise
    noise = p.rounding_noise()
    peak = np.max(np.abs(p(np.linspace(0.0, 2.0, 1001))))
    assert 0.0 <= noise <= 1e-14 * peak


def test_a_damped_plan_is_reexpanded_to_rounding():
    beam = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5, hub_inertia=1.0, damping=0.02)
    model = HubBeam(beam, 10)
    m = steer(model, _vibrating(model), model.state(1.0), 0.0, 2.0)
    series = m._control
    assert series.decay is not None
    p = series.piecewise
    assert p is not None
    t = np.linspace(0.0, 2.0, 4001)
    assert np.max(np.abs(p(t) - series(t)[0])) <= 1e-14 * _size(series)


def test_panels_too_short_for_the_clock_are_not_built():
    """Far from t = 0, float64 times cannot resolve short panels: the direct evaluation."""
    model = HubBeam(BEAM, 10)
    s = steer(model, _vibrating(model), model.state(1.0), 0.0, 2.0)._control
    assert s.piecewise is not None
    far = ModalSeries(1e9, 1e9 + 2.0, s.rigid, s.modal, s.omega)
    assert far.piecewise is None


def test_the_parts_take_the_lowest_degree_that_resolves_them():
    """A plan's smooth parts get a low degree; a part as rough as ``T_d`` gets the worst case,
    and either way the local series match the parts to their rounding (numpy's chebval)."""
    cheb = np.polynomial.chebyshev
    model = HubBeam(BEAM, 16)
    series = steer(model, _vibrating(model), model.state(1.0), 0.0, 1.5)._control
    smooth = series._coefficients[:3]
    rough = np.zeros((1, smooth.shape[1]))
    rough[0, -1] = 1.0  # T_d itself: its phase d arccos(x) is what the panels are cut for
    xs = np.linspace(-1.0, 1.0, 4001)
    for parts, low in ((smooth, True), (rough, False)):
        edges, mid, half, local = pw._local_parts(parts, parts.shape[1] - 1)
        degree = local.shape[2] - 1
        worst = pw.panel_degree(pw.HALF_SWING_POLYNOMIAL)
        assert (degree < worst) if low else (degree == worst)
        g = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, mid.size - 1)
        got = np.array(
            [cheb.chebval((x - mid[i]) / half[i], local[i].T) for x, i in zip(xs, g, strict=True)]
        ).T
        want = cheb.chebval(xs, parts.T)
        # a float64 x is off by eps |x|: the reference moves by that times |p'(x)|
        slope = np.abs(cheb.chebval(xs, cheb.chebder(parts.T)))
        scale = np.abs(parts).sum(axis=1)[:, None]
        allowed = 1e-14 * scale + 4 * np.finfo(float).eps * np.abs(xs) * slope
        assert np.all(np.abs(got - want) <= allowed)


def test_the_bessel_degree_is_where_the_coefficients_of_the_phase_end():
    """From bessel_degree(a) on, |J_k(a)| (half the Chebyshev coefficients of e^{i a x}) stays
    below 1e-17 (scipy's jv), and one degree less is not always enough."""
    from scipy.special import jv

    tight = 0
    for a in (2.0, 4.0, 8.0, 12.0, 16.0, 20.0, 24.0, 32.0):
        k = pw.bessel_degree(a)
        assert np.all(np.abs(jv(np.arange(k, k + 40), a)) < 1e-17), a
        tight += bool(np.abs(jv(k - 2, a)) >= 1e-17)
    assert tight >= 4


@pytest.mark.parametrize("damping", [0.0, 0.02])
def test_the_low_degree_parts_and_the_point_by_point_build_agree(monkeypatch, damping):
    """The parts taken at a low degree on each panel of t (the usual build) and evaluated at
    every point (where no low degree resolves them, forced here) give the same re-expansion,
    and both match the series to rounding (mpmath, term by term)."""
    beam = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5, hub_inertia=0.3, damping=damping)
    model = HubBeam(beam, 14)
    series = steer(model, _vibrating(model), model.state(1.0), 0.0, 1.5)._control
    calls = []
    real = pw._modal_values

    def spy(*args):
        calls.append(args[3].size)
        return real(*args)

    monkeypatch.setattr(pw, "_modal_values", spy)
    smooth = pw.reexpand(series)
    assert smooth is not None and not calls  # every chunk resolved at a low degree
    monkeypatch.setattr(pw, "_PANEL_PARTS_DEGREES", (2,))  # too low for any panel
    pointwise = pw.reexpand(series)
    assert sum(calls) == pointwise.mid.size  # every panel point by point
    rng = np.random.default_rng(3)
    t = np.concatenate([pointwise.edges, rng.uniform(0.0, 1.5, 30)])
    ref = np.array([_mp_value(series, float(s)) for s in t]) if damping == 0.0 else series(t)[0]
    for p in (smooth, pointwise):
        assert np.max(np.abs(p(t) - ref)) <= 1e-14 * _size(series)
    assert np.max(np.abs(smooth.coef - pointwise.coef)) <= 1e-14 * _size(series)


def test_the_panel_phases_are_those_of_the_centres():
    """The block-factored ``e^{(i w - decay)(mid_p - t0)}`` of the build against mpmath at
    the float64 centres themselves, far from t = 0 and deep into a span."""
    rng = np.random.default_rng(5)
    omega = np.sort(rng.uniform(1.0, 3e4, 5))
    for t0, span, panels, decay in (
        (0.0, 2.0, 7491, None),
        (3.7, 1.0, 1000, rng.uniform(0, 5, 5)),
        (3.7e7, 2.0, 110, None),  # half width 2.5e-10 of t: near MIN_RELATIVE_HALF
        (-2.45e8, 2.0, 16, rng.uniform(0, 5, 5)),
    ):
        h = span / (2 * panels)
        assert h >= pw.MIN_RELATIVE_HALF * abs(t0)
        mid = t0 + (2.0 * np.arange(panels) + 1.0) * h
        part = mid[panels // 5 : panels // 5 + 140]
        got = pw._panel_phases(omega, decay, h, part, t0)
        with mpmath.workdps(40):
            for i in (0, part.size // 3, part.size - 1):
                for j in range(omega.size):
                    lam = 1j * mpmath.mpf(omega[j])
                    if decay is not None:
                        lam -= mpmath.mpf(decay[j])
                    ref = complex(mpmath.exp(lam * (mpmath.mpf(part[i]) - mpmath.mpf(t0))))
                    assert abs(got[i, j] - ref) <= 1e-15 * abs(ref)
