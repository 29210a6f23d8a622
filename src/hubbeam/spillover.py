"""Spillover: what a plan for N modes leaves in the modes it did not model.

A plan is exact for the N modes of its model. The real beam has more; :func:`spillover`
applies the planned control to a truth model of the same beam with ``truth_modes`` modes
(the unmodelled ones at rest at the start) using the independent simulator, and reports
the vibration left after the maneuver.
"""

from __future__ import annotations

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
