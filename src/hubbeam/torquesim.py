"""The torque-driven arm: linear simulation under a sampled hub torque.

The planners steer the hub *acceleration* ``v``; a motor drive applies a *torque*. With the
torque as the input the hub is free on its axis (:meth:`hubbeam.HubBeam.torque_matrices`,
``x' = A_tau x + B_tau tau``) and the arm rings at the free-hub frequencies
(:meth:`hubbeam.HubBeam.free_hub_frequencies`) instead of the hub-locked ones.

A drive holds each torque sample over one step ``dt = 1 / rate``: zero-order hold
(``hold="zoh"``, constant over the step) or first-order hold (``hold="linear"``, linear
between consecutive samples). Either way the input is a polynomial on each step, so the
step map is exact: ``x_{k+1} = Phi x_k + G0 u_k + G1 (u_{k+1} - u_k)``, with ``Phi``, ``G0``
and ``G1`` from one matrix exponential of the augmented system (``scipy.linalg.expm``,
Van Loan's construction). Nothing here uses the flat-output formulas or
:mod:`hubbeam.simulate`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _validate as val
from .model import HubBeam

__all__ = ["HOLDS", "TorqueSimulation", "discretize", "simulate_torque"]

#: The hold of a sampled torque between samples.
HOLDS = ("zoh", "linear")

#: Most steps :func:`simulate_torque` accepts (a guard against absurd rates or spans).
MAX_STEPS = 50_000_000
#: Most phase [rad] the fastest mode may turn in one step of :func:`discretize` (beyond,
#: ``expm`` of the step meets overflow: ``dt = 1e300`` gave matrices of NaN).
MAX_STEP_PHASE = 1e12
#: Most states it keeps (steps times state size: 2e8 float64 values are 1.6 GB).
MAX_VALUES = 200_000_000


@dataclass(frozen=True, eq=False)
class TorqueSimulation:
    """A torque-driven run: the state at every sample time.

    Attributes
    ----------
    t : ndarray, shape (K,)
        Sample times ``t0 + k dt``.
    x : ndarray, shape (n_states, K)
        The state of (2.1) (normalized, the paper's order) at those times.
    """

    t: np.ndarray
    x: np.ndarray

    @property
    def x_final(self) -> np.ndarray:
        """The state at the last sample time."""
        return self.x[:, -1]


def _check_hold(hold: str) -> str:
    if hold not in HOLDS:
        raise ValueError(f"hold must be one of {', '.join(map(repr, HOLDS))}, got {hold!r}")
    return hold


def discretize(
    model: HubBeam, dt: float, hold: str = "zoh", damping: object = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exact step map ``(Phi, G0, G1)`` of the torque-driven model over ``dt``.

    ``x(t + dt) = Phi x(t) + G0 u_k + G1 (u_{k+1} - u_k)`` for a torque that is ``u_k`` at
    the start of the step and (``hold="linear"``) ``u_{k+1}`` at its end; ``G1 = 0`` for a
    zero-order hold. ``damping`` (a modal damping ratio, scalar or per mode) overrides the
    model's own (:meth:`hubbeam.HubBeam.torque_matrices`).
    """
    from scipy.linalg import expm

    step = val.positive_float("dt", dt)
    _check_hold(hold)
    val.hub_beam(model)
    phase = step * float(np.max(model.omega))
    if not phase <= MAX_STEP_PHASE:
        raise ValueError(
            f"dt = {step:g} s turns the fastest mode by {phase:.3g} rad in one step (more than "
            f"{MAX_STEP_PHASE:g}): its step map is not resolvable in float64; use a shorter dt"
        )
    a, b = model.torque_matrices(damping)
    n = model.n_states
    big = np.zeros((n + 2, n + 2))
    big[:n, :n] = a * step
    big[:n, n] = b[:, 0] * step
    big[n, n + 1] = 1.0  # the ramp (u_{k+1} - u_k) s / dt, s in [0, dt]
    e = expm(big)
    phi, g0, g1 = e[:n, :n], e[:n, n], e[:n, n + 1]
    if hold == "zoh":
        g1 = np.zeros(n)
    return phi, g0, g1


def simulate_torque(
    model: HubBeam,
    torque: object,
    rate: float,
    x0: object = None,
    t0: float = 0.0,
    hold: str = "zoh",
    *,
    extra_steps: int = 0,
    damping: object = None,
) -> TorqueSimulation:
    """Run the torque-driven model under torque samples held at a fixed rate.

    Parameters
    ----------
    model : HubBeam
        The model (with its hub inertia).
    torque : array_like, shape (K,)
        Torque samples [N m] at ``t0 + k / rate``, ``k = 0..K-1``. The last one is held
        (``zoh``) or kept (``linear``) over the ``extra_steps`` steps after it.
    rate : float
        Samples per second [Hz].
    x0 : array_like, optional
        The state at ``t0`` (default: rest at angle 0).
    t0 : float, optional
        The time of the first sample [s] (default 0); the step ``1 / rate`` must be
        resolvable in float64 next to it (larger than ``1e-12 |t|``).
    hold : {"zoh", "linear"}
        How the drive holds a sample over a step.
    extra_steps : int, optional
        Further steps after the last sample (default 0).
    damping : float or array_like, optional
        A modal damping ratio for every mode (or per mode), replacing the model's.

    Returns
    -------
    TorqueSimulation
        The state at the ``K + extra_steps`` sample times.
    """
    val.hub_beam(model)
    u = val.finite_vector("torque", torque)
    if u.size < 1:
        raise ValueError("torque must have at least one sample")
    hz = val.positive_float("rate", rate)
    start = val.real_float("t0", t0)
    extra = val.count("extra_steps", extra_steps, minimum=0, maximum=MAX_STEPS)
    steps = u.size - 1 + extra
    if steps > MAX_STEPS:
        raise ValueError(f"{steps} steps is more than {MAX_STEPS}: lower the rate")
    kept = (steps + 1) * model.n_states
    if kept > MAX_VALUES:
        raise ValueError(
            f"{steps} steps of {model.n_states} states would keep {kept:.3g} values (more "
            f"than {MAX_VALUES:g}, {8 * MAX_VALUES / 1e9:g} GB): lower the rate, shorten the "
            "run or use fewer modes"
        )
    end = start + steps / hz
    if steps > 0 and not 1.0 / hz > 1e-12 * max(abs(start), abs(end)):
        raise ValueError(
            f"t0 = {start:g} is too far from 0 for steps of 1/rate = {1.0 / hz:g} s: the "
            "sample times are not resolvable in float64; measure time from a nearer origin"
        )
    x = np.zeros(model.n_states) if x0 is None else model.check_state(x0, "x0")
    phi, g0, g1 = discretize(model, 1.0 / hz, hold, damping)
    uu = np.concatenate([u, np.full(extra + 1, u[-1])])
    du = np.diff(uu)
    out = np.empty((model.n_states, steps + 1))
    out[:, 0] = x
    for k in range(steps):
        x = phi @ x + g0 * uu[k] + g1 * du[k]
        out[:, k + 1] = x
    return TorqueSimulation(t=start + np.arange(steps + 1) / hz, x=out)
