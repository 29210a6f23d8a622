"""Spillover: what a plan for N modes leaves in the modes it did not model.

A plan is exact for the N modes of its model. The real beam has more; :func:`spillover`
applies the planned control to a truth model of the same beam with ``truth_modes`` modes
(the unmodelled ones at rest at the start) using the independent simulator, and reports
the vibration left after the maneuver.

For a plan whose control is one polynomial on ``[t0, t1]`` (the paper's plan, the robust
polynomial; :class:`hubbeam.Maneuver` holds it as a Chebyshev series) the final state is
computed in closed form per mode, so that the cost does not grow with the duration: with
``x = 2 (s - t0) / T - 1``, ``alpha = omega T / 2`` and ``v = p(x)`` of degree ``d``,

    int_{t0}^{t1} e^{-i omega (t1 - s)} v(s) ds = (T/2) int_{-1}^{1} e^{i alpha (x - 1)} p(x) dx,

which is ``(T/2) sum_k (-1)^k [e^{i alpha (x - 1)} p^(k)(x)]_{-1}^{1} / (i alpha)^{k+1}`` (a
finite sum, integrating by parts) when ``alpha > 2 d^2 + 100`` (then its terms fall at least
geometrically, by Markov's inequality), and a composite 16-point Gauss-Legendre rule with
panels of at most 4 radians of phase or polynomial wiggle (``(alpha + d) / 4`` panels)
otherwise, accurate to rounding. The rigid mode is integrated exactly (Chebyshev
antiderivatives). The phase ``omega T`` is formed in float64 (a relative error of about
``1e-16 omega T`` in the rotation of the start state's part). Other plans go through the
independent simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _validate as val
from .model import HubBeam
from .simulate import simulate

__all__ = ["DEFAULT_TRUTH_MODES", "Spillover", "default_truth_modes", "spillover"]


@dataclass(frozen=True)
class Spillover:
    """Residual vibration after a maneuver, on a truth model with more modes.

    Attributes
    ----------
    planned_modes, truth_modes : int
        ``N`` of the plan and ``M`` of the truth model.
    amplitudes : ndarray, shape (M,)
        Free-vibration amplitude of each truth mode after ``t1``,
        ``a_j = sqrt(xi_j^2 + eta_j^2) / omega_j`` (in modal units, m^{3/2}).
    energy : float
        Elastic (vibration) energy left in all ``M`` modes [J].
    energy_unmodelled : float
        The part of ``energy`` in modes ``N+1..M`` [J].
    tip_amplitude : float
        ``sup_{t > t1} |w(l, t)| = sum_j |u_j(l)| a_j`` [m] (the modes' frequencies are
        rationally independent, so the supremum of the free vibration is this sum).
    root_moment_amplitude : float
        ``sup_{t > t1} |EI w_xx(0, t)| = EI sum_j |u_j''(0)| a_j`` [N m].
    terminal_error_planned : float
        ``|x(t1) - x1|`` restricted to the planned modes of the truth model (the plan's own
        accuracy, seen through the bigger model).
    """

    planned_modes: int
    truth_modes: int
    amplitudes: np.ndarray
    energy: float
    energy_unmodelled: float
    tip_amplitude: float
    root_moment_amplitude: float
    terminal_error_planned: float


#: Least number of truth modes of the default spillover check.
DEFAULT_TRUTH_MODES = 60


def default_truth_modes(n_modes: int) -> int:
    """The default truth model for a plan of ``n_modes`` modes: ``max(60, n_modes + 20)``."""
    return max(DEFAULT_TRUTH_MODES, int(n_modes) + 20)


def spillover(maneuver, truth_modes: int | None = None) -> Spillover:
    """Residual vibration of a maneuver on a truth model of the same beam with more modes.

    Parameters
    ----------
    maneuver : hubbeam.plan.Plan
        Any plan (:func:`hubbeam.steer`, the Gramian, a shaped maneuver, ...) for a model
        built from a :class:`~hubbeam.Beam`.
    truth_modes : int, optional
        Number of modes ``M`` of the truth model, more than the plan's ``N``. Default
        :func:`default_truth_modes`: ``max(60, N + 20)``, so plans of 60 modes and more get a
        truth model too.

    Returns
    -------
    Spillover

    Raises
    ------
    ValueError
        If the model has no beam (modal data only) or ``truth_modes <= N``.
    """
    from .plan import check_plan

    check_plan(maneuver)
    model = maneuver.model
    if model.beam is None:
        raise ValueError("spillover needs a model built from a Beam (the truth model's modes)")
    n = model.n_modes
    if truth_modes is None:
        truth_modes = default_truth_modes(n)
    m = val.count("truth_modes", truth_modes, minimum=n + 1)
    truth = HubBeam(model.beam, m)
    x0 = _embed(maneuver.x0, truth.n_states)
    x1 = _embed(maneuver.x1, truth.n_states)
    brk = getattr(maneuver, "breakpoints", None)  # kinks of a shaped control: panel edges
    if brk is not None:
        brk = np.clip(np.asarray(brk, dtype=float), maneuver.t0, maneuver.t1)
    x = polynomial_final_state(maneuver, truth, x0)
    if x is None:
        sim = simulate(truth, maneuver.control, x0, (maneuver.t0, maneuver.t1), breakpoints=brk)
        x = np.asarray(sim.x_final)
    xi, eta = x[2::2], x[3::2]
    amp = np.hypot(xi, eta) / truth.omega
    modes = truth.modes
    energy_per_mode = 0.5 * truth.rho * (xi**2 + eta**2)
    planned = slice(0, 2 * n + 2)
    return Spillover(
        planned_modes=n,
        truth_modes=m,
        amplitudes=amp,
        energy=float(energy_per_mode.sum()),
        energy_unmodelled=float(energy_per_mode[n:].sum()),
        tip_amplitude=float(np.abs(modes.tip) @ amp),
        root_moment_amplitude=float(model.beam.EI * (np.abs(modes.root_curvature) @ amp)),
        terminal_error_planned=float(np.linalg.norm(x[planned] - x1[planned])),
    )


def _embed(x: np.ndarray, n_states: int) -> np.ndarray:
    out = np.zeros(n_states)
    out[: x.size] = x
    return out


def _chebyshev_control(maneuver) -> np.ndarray | None:
    """The Chebyshev coefficients of a plan's control on ``[t0, t1]`` if it is one
    polynomial there (a :class:`hubbeam.Maneuver` with no oscillating parts), else None."""
    series = getattr(maneuver, "_control", None)
    rigid = getattr(series, "rigid", None)
    if rigid is None or getattr(series, "modal", None) is not None:
        return None
    if (series.t0, series.t1) != (maneuver.t0, maneuver.t1):
        return None
    return np.asarray(rigid, dtype=float)[:, 0]


#: Largest work (polynomial terms evaluated) of the quadrature branch of the closed form;
#: beyond it (plans of high degree on slow modes) the simulator is cheaper.
MAX_QUADRATURE_WORK = 2e8


def polynomial_final_state(maneuver, truth: HubBeam, x0: np.ndarray) -> np.ndarray | None:
    """The state of ``truth`` at ``t1`` under a polynomial plan's control, in closed form
    per mode (module docstring); None if the plan's control is not one polynomial (or the
    quadrature branch would cost more than :data:`MAX_QUADRATURE_WORK`, or the truth is
    damped: the closed form is for undamped modes, the simulator handles damping)."""
    from .numerics import gauss_legendre

    c = _chebyshev_control(maneuver)
    if c is None or truth.is_damped:  # the closed form is for undamped modes
        return None
    cheb = np.polynomial.chebyshev
    T = maneuver.t1 - maneuver.t0
    d = max(c.size - 1, 0)
    x = np.array(x0, dtype=float)
    # rigid mode: eta_0 += int v, theta += eta_0 T + int (t1 - s) v ds (exact antiderivatives)
    v_int = cheb.chebint(c, lbnd=-1) * (T / 2)  # int_{t0}^{s} v, as a series in x
    v_int2 = cheb.chebint(v_int, lbnd=-1) * (T / 2)
    x[0] = x[0] + x[1] * T + float(cheb.chebval(1.0, v_int2))
    x[1] = x[1] + float(cheb.chebval(1.0, v_int))
    w, b = truth.omega, truth.b
    alphas = 0.5 * w * T
    by_quadrature = alphas <= 2.0 * d * d + 100.0
    if 16.0 * d * float(np.sum(alphas[by_quadrature] + d)) > MAX_QUADRATURE_WORK:
        return None  # the simulator is cheaper for this plan
    z = x[2::2] + 1j * x[3::2]
    integral = np.empty(w.size, dtype=complex)
    for j, wj in enumerate(w):
        alpha = 0.5 * wj * T
        if alpha > 2.0 * d * d + 100.0:
            # sum_k (-1)^k [e^{i alpha (x - 1)} p^(k)]_{-1}^{1} / (i alpha)^{k+1}, with the
            # k-th derivative carried as p^(k) / alpha^k (no overflow: each step shrinks it)
            q, total, phase = c, 0.0j, np.exp(-2j * alpha)
            for k in range(d + 1):
                ends = cheb.chebval(1.0, q) - phase * cheb.chebval(-1.0, q)
                total += (-1.0) ** k * ends / (1j**k * (1j * alpha))
                if k < d:
                    q = cheb.chebder(q) / alpha
            integral[j] = total
        else:
            panels = math.ceil((alpha + d) / 4.0) + 1  # at most 4 rad of phase or wiggle
            nodes, weights = gauss_legendre(np.linspace(-1.0, 1.0, panels + 1), 16)
            nodes, weights = nodes.ravel(), weights.ravel()
            integral[j] = np.sum(
                weights * np.exp(1j * alpha * (nodes - 1.0)) * cheb.chebval(nodes, c)
            )
    # z' = -i omega z + i b v  =>  z(t1) = e^{-i omega T} z(t0) + i b int e^{-i omega (t1 - s)} v
    z1 = np.exp(-1j * w * T) * z + 1j * b * (T / 2) * integral
    x[2::2], x[3::2] = z1.real, z1.imag
    return x if np.all(np.isfinite(x)) else None
