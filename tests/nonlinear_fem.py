"""An independent discretization of the consistent nonlinear hub-beam model, for the tests.

Hermite-cubic finite elements in physical coordinates (deflection and slope at the nodes),
built from the energies of docs/theory.md section 10.6 with nothing taken from hubbeam but the
beam's parameters: consistent mass, bending stiffness, centrifugal tension
``Q(x) = rho ((l + d)^2 - (x + d)^2)/2 + M_t (l + d)``, the rigid-rotation load and a tip body.
The lowest ``k`` modes of the element model are kept (mass-normalized) and the Lagrangian

    L = J th'^2/2 + th' r.u' + u'.M u'/2 + th'^2 u.(G - K_g) u / 2 - u.K u / 2

is integrated with the plan's torque, sampled and splined here.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.linalg import eigh


def element_model(beam, elements: int = 40, tip_mass: float = 0.0, tip_inertia: float = 0.0):
    """Mass, stiffness, softening and tension matrices, rigid load and total inertia."""
    l, d, rho, ei = beam.length, beam.offset, beam.rho, beam.EI
    h = l / elements
    ndof = 2 * (elements + 1)
    M = np.zeros((ndof, ndof))
    K = np.zeros((ndof, ndof))
    Kg = np.zeros((ndof, ndof))
    r = np.zeros(ndof)
    g, wg = np.polynomial.legendre.leggauss(6)
    for e in range(elements):
        a = e * h
        xs = a + 0.5 * h * (g + 1.0)
        ws = 0.5 * h * wg
        s = (xs - a) / h
        N = np.stack(
            [
                1 - 3 * s**2 + 2 * s**3,
                h * (s - 2 * s**2 + s**3),
                3 * s**2 - 2 * s**3,
                h * (s**3 - s**2),
            ]
        )
        dN = np.stack(
            [
                (-6 * s + 6 * s**2) / h,
                1 - 4 * s + 3 * s**2,
                (6 * s - 6 * s**2) / h,
                3 * s**2 - 2 * s,
            ]
        )
        ddN = np.stack(
            [(-6 + 12 * s) / h**2, (-4 + 6 * s) / h, (6 - 12 * s) / h**2, (6 * s - 2) / h]
        )
        Q = 0.5 * rho * ((l + d) ** 2 - (xs + d) ** 2) + tip_mass * (l + d)
        idx = slice(2 * e, 2 * e + 4)
        M[idx, idx] += rho * (N * ws) @ N.T
        K[idx, idx] += ei * (ddN * ws) @ ddN.T
        Kg[idx, idx] += (dN * (ws * Q)) @ dN.T
        r[idx] += rho * (N * ws) @ (xs + d)
    G = M.copy()
    M[-2, -2] += tip_mass
    M[-1, -1] += tip_inertia
    G[-2, -2] += tip_mass
    r[-2] += tip_mass * (l + d)
    r[-1] += tip_inertia
    j = beam.hub_inertia + rho * ((l + d) ** 3 - d**3) / 3 + tip_mass * (l + d) ** 2 + tip_inertia
    keep = slice(2, None)  # clamped at the hub
    return M[keep, keep], K[keep, keep], G[keep, keep], Kg[keep, keep], r[keep], j


def reduced(beam, modes: int, elements: int = 40, **tip):
    """The lowest ``modes`` element modes: (frequencies, r, G - K_g, J) in modal coordinates."""
    M, K, G, Kg, r, j = element_model(beam, elements, **tip)
    lam, phi = eigh(K, M)
    phi = phi[:, :modes]
    return np.sqrt(lam[:modes]), phi.T @ r, phi.T @ (G - Kg) @ phi, j, phi


def angle_miss(plan, modes: int, elements: int = 40, samples: int = 20001) -> float:
    """``theta(t1) - theta1`` of the element model driven by the plan's torque from rest."""
    beam = plan.model.beam
    tip = {k: float(getattr(beam, k, 0.0) or 0.0) for k in ("tip_mass", "tip_inertia")}
    w, r, E, j, _ = reduced(beam, modes, elements, **tip)
    t = np.linspace(plan.t0, plan.t1, samples)
    tau = CubicSpline(t, plan.torque(t))
    n = modes

    def f(time, y):
        rate, u, ud = y[1], y[2 : 2 + n], y[2 + n :]
        # u'' = -r th'' + th'^2 E u - w^2 u;  (J + u.E u) th'' + 2 th' u.E u' + r.u'' = tau
        eu = E @ u
        free = rate**2 * eu - w**2 * u
        acc = (tau(time) - 2 * rate * (eu @ ud) - r @ free) / (j + u @ eu - r @ r)
        return np.concatenate(([rate, acc], ud, free - r * acc))

    sol = solve_ivp(
        f, (plan.t0, plan.t1), np.zeros(2 + 2 * n), method="DOP853", rtol=1e-11, atol=1e-14
    )
    return float(sol.y[0, -1] - plan.x1[0])
