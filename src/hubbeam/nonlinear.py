"""The nonlinear hub-beam model: how far a linear plan lands when the hub turns fast.

The linear model (2.1) neglects the centrifugal and Coriolis terms. From the energies of
docs/theory.md section 1.1
(``T = J0 theta'^2/2 + (rho/2) int ((x+d) theta' + w_t)^2 + theta'^2 w^2 dx``,
``V = (EI/2) int w_xx^2 dx``) with ``w = sum_j q_j u_j``, Lagrange's equations are

    q_j'' + omega_j^2 q_j = b_j theta'' + theta'^2 q_j
    (J + rho |q|^2) theta'' + 2 rho (q . q') theta' - rho b . q'' = tau

(``J = J0 + rho int (x + d)^2 dx``; geometric stiffening is not modelled). Driven by the
*torque* a linear plan asks for, this model drifts from the plan by terms of order
``theta'^2 q``: cubic in the slew angle, so the relative miss grows like its square.
:func:`nonlinear_miss` measures it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from . import _validate as val
from .model import HubBeam

__all__ = ["NonlinearMiss", "nonlinear_miss", "simulate_nonlinear"]


def _rhs(model: HubBeam, torque: Callable) -> Callable:
    """Right-hand side of the nonlinear model in physical coordinates ``(theta, rate, q, q')``."""
    n = model.n_modes
    w2 = model.omega**2
    b = model.b
    rho = model.rho
    j_total = model.beam.total_inertia

    def f(t: float, y: np.ndarray) -> np.ndarray:
        rate = y[1]
        q, qd = y[2 : 2 + n], y[2 + n :]
        tau = float(torque(np.array([t]))[0])
        mass = j_total + rho * (q @ q) - rho * (b @ b)
        rhs = tau - 2.0 * rho * (q @ qd) * rate + rho * rate**2 * (b @ q) - rho * (b @ (w2 * q))
        acc = rhs / mass
        qdd = -w2 * q + b * acc + rate**2 * q
        return np.concatenate(([rate, acc], qd, qdd))

    return f


def simulate_nonlinear(
    model: HubBeam,
    torque: Callable,
    x0: object,
    t_span: tuple[float, float],
    *,
    rtol: float = 1e-11,
    atol: float = 1e-14,
) -> np.ndarray:
    """Integrate the nonlinear model under a hub torque; return the normalized state at ``t1``.

    Parameters
    ----------
    model : HubBeam
        Built from a :class:`~hubbeam.Beam` with ``hub_inertia`` (the inertia matters here).
    torque : callable
        ``tau(t)`` [N m], vectorized like a control.
    x0 : array_like
        Normalized start state (the paper's order).
    t_span : (float, float)
        Start and end times.
    rtol, atol : float
        Tolerances of scipy's DOP853.

    Returns
    -------
    ndarray
        The normalized state ``(theta, theta', omega_j q_j, q_j', ...)`` at ``t1``.
    """
    if model.beam is None or model.beam.hub_inertia is None:
        raise ValueError("the nonlinear model needs a Beam with hub_inertia")
    xs = model.check_state(x0, "x0")
    theta, rate, q, qd = model.physical(xs)
    y0 = np.concatenate(([theta, rate], q, qd))
    try:
        t0, t1 = t_span
    except (TypeError, ValueError):
        raise ValueError(f"t_span must be a pair (t0, t1), got {t_span!r}") from None
    t0, t1 = val.real_float("t_span[0]", t0), val.real_float("t_span[1]", t1)
    if not t1 > t0:
        raise ValueError(f"t_span must have t1 > t0, got {t_span!r}")
    sol = solve_ivp(
        _rhs(model, torque),
        (t0, t1),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        max_step=0.25 * np.pi / float(np.max(model.omega)),
    )
    if not sol.success:
        raise RuntimeError(f"the nonlinear integration failed: {sol.message}")
    y = sol.y[:, -1]
    n = model.n_modes
    return model.state(y[0], y[1], y[2 : 2 + n], y[2 + n :])


@dataclass(frozen=True)
class NonlinearMiss:
    """Where the linear plan's torque takes the nonlinear model.

    Attributes
    ----------
    final_state : ndarray
        Normalized state at ``t1`` on the nonlinear model.
    terminal_error : float
        ``|x(t1) - x1|`` relative to the plan's scale (``maneuver.verification.scale``).
    angle_error : float
        ``theta(t1) - theta1`` [rad].
    residual_energy : float
        Vibration energy left at ``t1`` [J].
    """

    final_state: np.ndarray
    terminal_error: float
    angle_error: float
    residual_energy: float


def nonlinear_miss(maneuver) -> NonlinearMiss:
    """Apply a plan's hub torque to the nonlinear model and measure the miss.

    The linear plan is exact for (2.1); the miss measures what the neglected centrifugal
    and Coriolis terms do to it (open loop).
    """
    model = maneuver.model
    x = simulate_nonlinear(model, maneuver.torque, maneuver.x0, (maneuver.t0, maneuver.t1))
    err = float(np.linalg.norm(x - maneuver.x1)) / maneuver.verification.scale
    return NonlinearMiss(
        final_state=x,
        terminal_error=err,
        angle_error=float(x[0] - maneuver.x1[0]),
        residual_energy=float(model.elastic_energy(x)),
    )
