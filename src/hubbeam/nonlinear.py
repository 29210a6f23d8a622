"""The consistent nonlinear hub-beam model: how far a linear plan lands when the hub turns fast.

The linear model (2.1) neglects every term of order ``theta'^2 w``. docs/theory.md section 10.6
derives, from the Lagrangian of an inextensible beam on a spinning hub (with the tip body,
modal damping and hub friction), the modal equations kept here:

    q'' + 2 Z Omega q' + Omega^2 q = b theta'' + theta'^2 E q,        E = (G - C) / rho
    d/dt [ (J + rho q.E q) theta' - rho b.q' ] = tau - c_v theta' - f sign(theta')

with ``G_jk = int rho u_j u_k dx + M_t u_j(l) u_k(l)`` (centrifugal *softening*) and
``C_jk = int Q u_j' u_k' dx``, ``Q(x) = rho int_x^l (s + d) ds + M_t (l + d)`` (the centrifugal
tension of the foreshortened beam: geometric *stiffening*). ``q.E q`` is the change of the
hub's inertia with the deflection, ``2 theta' q.E q'`` the Coriolis coupling.

The hub is driven either by a torque (``hub="torque"``) or by an ideal servo that imposes
``theta(t)`` (``hub="servo"``); with a servo the beam equations are linear time-varying.

``terms="softening"`` keeps only ``G`` (``C = 0``): the incomplete model of earlier releases,
kept only to show what the stiffening term changes (it reverses the sign of the lab arm's miss).

Tip body (``Beam.tip_mass``, ``Beam.tip_inertia``), damping (``Beam.damping``, one ratio or one
per mode) and hub friction (``Beam.hub_friction = (viscous, coulomb)``) are read when the beam
has them and are zero otherwise.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _validate as val
from .model import HubBeam

__all__ = [
    "HUBS",
    "TERMS",
    "THRESHOLDS",
    "NonlinearCheck",
    "NonlinearMiss",
    "NonlinearModel",
    "nonlinear_check",
    "nonlinear_miss",
    "simulate_nonlinear",
    "spinning_frequencies",
]

#: How the hub is driven.
HUBS = ("torque", "servo")
#: Which centrifugal terms are kept: both (the consistent model) or the softening alone.
TERMS = ("consistent", "softening")
#: Documented limits of what a linear plan can claim (docs/theory.md section 10.7):
#: nonlinear tip vibration above 1% of the plan's peak tip deflection, an open-loop angle miss
#: above 1% of the slew, a peak tip deflection beyond a tenth of the length.
THRESHOLDS = {"tip_vibration": 0.01, "angle": 0.01, "deflection": 0.1}


# -- the model ---------------------------------------------------------------------------------


def _per_mode(name: str, value: object, n: int) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    elif arr.size >= n:
        arr = arr[:n].copy()
    else:
        raise ValueError(f"{name} gives {arr.size} values for {n} modes")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be finite and >= 0, got {arr}")
    return arr


def _damping(model: HubBeam) -> np.ndarray:
    """Modal damping ratios of the model's modes (0 where the model or beam has none)."""
    n = model.n_modes
    for owner, attr in ((model, "zeta"), (model, "damping"), (model.beam, "damping")):
        value = getattr(owner, attr, None)
        if value is not None and not callable(value):
            return _per_mode("damping", value, n)
    return np.zeros(n)


def _friction(beam) -> tuple[float, float]:
    value = getattr(beam, "hub_friction", None)
    if value is None:
        return 0.0, 0.0
    pair = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
    if pair.size == 1:
        pair = np.array([pair[0], 0.0])
    if pair.size != 2 or not np.all(np.isfinite(pair)) or np.any(pair < 0):
        raise ValueError(f"hub_friction must be (viscous, coulomb) >= 0, got {value!r}")
    return float(pair[0]), float(pair[1])


@dataclass(frozen=True, eq=False)
class NonlinearModel:
    """The modal coefficients of the consistent nonlinear model of a :class:`HubBeam`.

    Build it with :meth:`of`. All matrices are ``N x N``, in the model's modes.

    Attributes
    ----------
    model : HubBeam
        The linear model whose modes are used.
    omega, b, zeta : ndarray
        Frequencies, couplings and damping ratios of the modes.
    rho : float
        Mass per unit length [kg/m].
    inertia : float or None
        ``J = J0 + rho int (x+d)^2 dx + M_t (l+d)^2 + J_t`` [kg m^2] (None without ``J0``).
    softening : ndarray
        ``G / rho``, ``G_jk = int rho u_j u_k dx + M_t u_j(l) u_k(l)``.
    stiffening : ndarray
        ``C / rho``, ``C_jk = int Q u_j' u_k' dx`` (zero for ``terms="softening"``).
    friction : (float, float)
        Hub friction ``(viscous [N m s/rad], coulomb [N m])``.
    tip : ndarray
        ``u_j(l)``: the tip deflection is ``tip . q``.
    """

    model: HubBeam
    omega: np.ndarray
    b: np.ndarray
    zeta: np.ndarray
    rho: float
    inertia: float | None
    softening: np.ndarray
    stiffening: np.ndarray
    friction: tuple[float, float]
    tip: np.ndarray
    terms: str = "consistent"

    @classmethod
    def of(cls, model: HubBeam, terms: str = "consistent") -> NonlinearModel:
        """The nonlinear coefficients of ``model`` (needs a model built from a Beam)."""
        val.hub_beam(model)
        if terms not in TERMS:
            raise ValueError(f"terms must be one of {TERMS}, got {terms!r}")
        beam = model.beam
        if beam is None or model.modes is None:
            raise ValueError(
                "the nonlinear model needs mode shapes: build the model from a Beam, not from "
                "modal data"
            )
        n = model.n_modes
        l, d, rho = beam.length, beam.offset, beam.rho
        mt = float(getattr(beam, "tip_mass", 0.0) or 0.0)
        jt = float(getattr(beam, "tip_inertia", 0.0) or 0.0)
        from .numerics import gauss_legendre

        panels = max(8, 2 * n)
        x, w = gauss_legendre(np.linspace(0.0, l, panels + 1), 16)
        x, w = x.ravel(), w.ravel()
        u = beam.shapes(n, x)
        du = beam.shapes(n, x, 1)
        tip = beam.shapes(n, np.array([l]))[:, 0]
        g = (u * w) @ u.T + (mt / rho) * np.outer(tip, tip)
        if terms == "consistent":
            q = 0.5 * (l - x) * (l + x + 2.0 * d) + (mt / rho) * (l + d)
            c = (du * (w * q)) @ du.T
        else:
            c = np.zeros((n, n))
        g, c = 0.5 * (g + g.T), 0.5 * (c + c.T)
        inertia = None
        if beam.hub_inertia is not None:
            inertia = beam.hub_inertia + rho * beam.second_moment + mt * (l + d) ** 2 + jt
        for arr in (g, c, tip):
            arr.setflags(write=False)
        return cls(
            model=model,
            omega=model.omega,
            b=model.b,
            zeta=_damping(model),
            rho=rho,
            inertia=inertia,
            softening=g,
            stiffening=c,
            friction=_friction(beam),
            tip=tip,
            terms=terms,
        )

    @cached_property
    def centrifugal(self) -> np.ndarray:
        """``E = (G - C) / rho``: ``q'' + ... = b theta'' + theta'^2 E q``."""
        e = self.softening - self.stiffening
        e.setflags(write=False)
        return e

    @property
    def n(self) -> int:
        """Number of modes."""
        return int(self.omega.size)

    def beam_acceleration(self, rate, acc, q, qd) -> np.ndarray:
        """``q''`` given the hub's rate and acceleration (the beam equations)."""
        w = self.omega
        return (
            self.b * acc - 2.0 * self.zeta * w * qd - w * w * q + rate**2 * (self.centrifugal @ q)
        )

    def hub_acceleration(self, tau, rate, q, qd) -> float:
        """``theta''`` under the net hub torque ``tau`` (friction already taken off)."""
        if self.inertia is None:
            raise ValueError(
                "the torque-driven hub needs the hub inertia: Beam(..., hub_inertia=)"
            )
        rho, b, e = self.rho, self.b, self.centrifugal
        eq = e @ q
        free = self.beam_acceleration(rate, 0.0, q, qd)  # q'' without the hub acceleration
        mass = self.inertia + rho * (q @ eq) - rho * (b @ b)
        return (tau - 2.0 * rho * rate * (eq @ qd) + rho * (b @ free)) / mass

    def servo_torque(self, rate, acc, q, qd) -> np.ndarray:
        """The motor torque that gives the hub ``(rate, acc)`` with the beam in ``(q, q')``.

        The hub equation solved for the torque, friction added; ``q, q'`` of shape ``(N,)`` or
        ``(N, M)`` with ``rate, acc`` of shape ``()`` or ``(M,)``.
        """
        if self.inertia is None:
            raise ValueError("the hub torque needs the hub inertia: Beam(..., hub_inertia=)")
        rho, b, e = self.rho, self.b, self.centrifugal
        w = self.omega[:, None] if np.ndim(q) == 2 else self.omega
        z = self.zeta[:, None] if np.ndim(q) == 2 else self.zeta
        bb = b[:, None] if np.ndim(q) == 2 else b
        eq = e @ q
        qdd = bb * acc - 2.0 * z * w * qd - w * w * q + rate**2 * eq
        quad = np.sum(q * eq, axis=0)
        net = (self.inertia + rho * quad) * acc + 2.0 * rho * rate * np.sum(eq * qd, axis=0)
        net = net - rho * np.sum(bb * qdd, axis=0)
        cv, cf = self.friction
        return net + cv * rate + cf * np.sign(rate)

    def momentum(self, rate, q, qd) -> float:
        """Angular momentum about the axis ``(J + rho q.E q) theta' - rho b.q'`` [kg m^2/s]."""
        return float(
            (self.inertia + self.rho * q @ (self.centrifugal @ q)) * rate - self.rho * self.b @ qd
        )

    def energy(self, rate, q, qd) -> float:
        """Kinetic plus elastic energy [J] (conserved in free, undamped, frictionless motion)."""
        rho = self.rho
        kin = 0.5 * (self.inertia + rho * q @ (self.centrifugal @ q)) * rate**2
        kin += -rho * rate * (self.b @ qd) + 0.5 * rho * (qd @ qd)
        return float(kin + 0.5 * rho * np.sum((self.omega * q) ** 2))


# -- the drives --------------------------------------------------------------------------------


class _Signal:
    """Densely sampled plan signals, interpolated locally by degree-7 polynomials.

    On each interval of the uniform grid the interpolant is the polynomial through the eight
    nearest samples (shifted inward at the ends), error ``O(h^8)``; its coefficients in the
    local variable are formed once, so a call costs one small matrix-vector product. Called
    with an array of times it returns ``(channels,) + t.shape``; :meth:`at` is the scalar fast
    path of the integrators. Times outside the grid are clamped to it.
    """

    def __init__(self, t: np.ndarray, values: np.ndarray) -> None:
        y = np.atleast_2d(np.asarray(values, dtype=float))
        m = t.size
        if m < 8:
            raise ValueError("a sampled signal needs at least 8 samples")
        self.t0, self.t1 = float(t[0]), float(t[-1])
        self.h = (self.t1 - self.t0) / (m - 1)
        i = np.arange(m - 1)
        start = np.clip(i - 3, 0, m - 8)
        shift = start - i  # -3 inside, up to 0 at the start and -6 at the end
        powers = np.arange(7, -1, -1)
        coef = np.empty((m - 1, y.shape[0], 8))
        for sh in np.unique(shift):
            nodes = sh + np.arange(8.0)
            inv = np.linalg.inv(nodes[:, None] ** powers[None, :])  # (powers, nodes)
            rows = np.flatnonzero(shift == sh)
            win = y[:, start[rows][:, None] + np.arange(8)]  # (channels, rows, 8)
            coef[rows] = np.einsum("pk,crk->rcp", inv, win)
        self.coef = coef
        self.last = m - 2
        self.powers = powers.astype(float)

    def _index(self, u):
        return np.minimum(np.floor(u).astype(int), self.last)

    def __call__(self, s) -> np.ndarray:
        ss = np.clip(np.asarray(s, dtype=float), self.t0, self.t1)
        u = (ss - self.t0) / self.h
        i = self._index(u)
        local = (u - i)[..., None] ** self.powers  # (..., 8)
        out = np.einsum("...cp,...p->...c", self.coef[i], local)
        return np.moveaxis(out, -1, 0)

    def at(self, s: float) -> np.ndarray:
        """All channels at one time (a 1-D array)."""
        u = (min(max(s, self.t0), self.t1) - self.t0) / self.h
        i = min(int(u), self.last)
        return self.coef[i] @ (u - i) ** self.powers


def _spline(t: np.ndarray, values: np.ndarray) -> _Signal:
    """A fast interpolant of densely sampled plan signals (local degree-7 polynomials)."""
    return _Signal(t, values)


def _scalar(drive):
    """``drive`` at one time as a 1-D array (the fast path of a :class:`_Signal`)."""
    if isinstance(drive, _Signal):
        return drive.at
    return lambda t: np.atleast_1d(np.asarray(drive(np.array([t])), dtype=float)[..., 0])


def _samples(duration: float, omega_max: float, degree: int = 0) -> int:
    """Samples of a plan's signals: 40 a period of the fastest mode, 40 per polynomial degree."""
    cycles = omega_max * duration / (2.0 * np.pi)
    return int(min(max(4001, 40 * cycles, 40 * degree), 400_001))


def _integrate(rhs, y0, t0, t1, omega_max, rtol, atol, dense=False, events=None):
    from scipy.integrate import solve_ivp

    sol = solve_ivp(
        rhs,
        (t0, t1),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        max_step=2.0 / omega_max,  # measured: results to 1e-11 at 2.5x fewer steps than pi/4
        dense_output=dense,
        events=events,
    )
    if not sol.success:
        raise RuntimeError(f"the nonlinear integration failed: {sol.message}")
    return sol


def simulate_nonlinear(
    model: HubBeam,
    drive: Callable,
    x0: object,
    t_span: tuple[float, float],
    *,
    hub: str = "torque",
    terms: str = "consistent",
    rtol: float = 1e-11,
    atol: float | None = None,
) -> np.ndarray:
    """Integrate the nonlinear model; return the normalized state at ``t1``.

    Parameters
    ----------
    model : HubBeam
        Built from a :class:`~hubbeam.Beam` (the shapes are needed; the torque-driven hub
        needs ``hub_inertia`` too).
    drive : callable
        ``hub="torque"``: the motor torque ``tau(t)`` [N m], vectorized like a control.
        ``hub="servo"``: ``t -> (theta, theta', theta'')`` of the prescribed hub motion, an
        array of shape ``(3,) + t.shape``.
    x0 : array_like
        Normalized start state (the paper's order).
    t_span : (float, float)
        Start and end times.
    hub : {"torque", "servo"}
        How the hub is driven. With a servo the hub follows ``drive`` exactly and the
        returned angle and rate are the prescribed ones.
    terms : {"consistent", "softening"}
        ``"softening"`` drops the geometric stiffening (only to show what it changes).
    rtol, atol : float
        Tolerances of scipy's DOP853; ``atol`` defaults to ``1e-13`` times the state's scale.

    Returns
    -------
    ndarray
        The normalized state ``(theta, theta', omega_j q_j, q_j', ...)`` at ``t1``.
    """
    if hub not in HUBS:
        raise ValueError(f"hub must be one of {HUBS}, got {hub!r}")
    val.hub_beam(model)
    if hub == "torque" and (model.beam is None or model.beam.hub_inertia is None):
        raise ValueError("the torque-driven nonlinear model needs a Beam with hub_inertia")
    if not callable(drive):
        raise TypeError(f"drive must be a callable of time, got {type(drive).__name__}")
    nm = NonlinearModel.of(model, terms)
    xs = model.check_state(x0, "x0")
    t0, t1 = _span(t_span)
    rtol = val.real_float("rtol", rtol)
    if not MIN_RTOL <= rtol < 1.0:
        raise ValueError(f"rtol must be in [{MIN_RTOL:g}, 1) (the solver's reach), got {rtol!r}")
    if atol is not None:
        atol = val.positive_float("atol", atol)
    steps = (t1 - t0) * float(np.max(nm.omega)) / 2.0  # the solver's steps at least
    if not steps <= MAX_NONLINEAR_STEPS:
        raise ValueError(
            f"t_span of {t1 - t0:g} s needs at least {steps:.2g} solver steps for the fastest "
            f"mode (at most {MAX_NONLINEAR_STEPS:g}): shorten it or use fewer modes"
        )
    probe = np.asarray(drive(np.array([t0, t1])), dtype=float)
    if not np.all(np.isfinite(probe)):
        raise ValueError("drive must return finite values (it gave NaN or infinity at t0 or t1)")
    return _run(nm, drive, xs, t0, t1, hub, rtol, atol)


#: Tightest ``rtol`` of :func:`simulate_nonlinear` (scipy's DOP853 raises lower ones to
#: ``100 eps``).
MIN_RTOL = 1e-13
#: Most solver steps (``(t1 - t0) omega_max / 2`` at least) of one :func:`simulate_nonlinear`.
MAX_NONLINEAR_STEPS = 1e8


def _span(t_span) -> tuple[float, float]:
    try:
        t0, t1 = t_span
    except (TypeError, ValueError):
        raise ValueError(f"t_span must be a pair (t0, t1), got {t_span!r}") from None
    t0, t1 = val.real_float("t_span[0]", t0), val.real_float("t_span[1]", t1)
    if not t1 > t0:
        raise ValueError(f"t_span must have t1 > t0, got {t_span!r}")
    return t0, t1


def _run(
    nm: NonlinearModel, drive, xs, t0, t1, hub, rtol, atol, scale=0.0, times=None
) -> np.ndarray:
    model = nm.model
    n = nm.n
    theta, rate, q, qd = model.physical(xs)
    wmax = float(np.max(nm.omega))
    scale = max(float(np.max(np.abs(xs[1:]))), scale)
    at = _scalar(drive)
    w = nm.omega
    w2, damp, b, e = w * w, 2.0 * nm.zeta * w, nm.b, nm.centrifugal
    if hub == "servo":
        y0 = np.concatenate((q, qd))
        out = np.empty(2 * n)

        def f(t, y):
            th = at(t)
            r, a = th[1], th[2]
            qq, qv = y[:n], y[n:]
            out[:n] = qv
            out[n:] = b * a - damp * qv - w2 * qq + (r * r) * (e @ qq)
            return out.copy()

        probe = np.asarray(drive(np.array([t0, t1])), dtype=float)
        scale = max(scale, float(np.max(np.abs(probe[1]))))
        sol = _integrate(f, y0, t0, t1, wmax, rtol, atol or _atol(scale), times is not None)
        if times is not None:  # (q, q') along the way, from the solver's dense output
            return sol.sol(times)
        y = sol.y[:, -1]
        end = np.asarray(drive(np.array([t1])), dtype=float)
        return model.state(end[0][0], end[1][0], y[:n], y[n:])
    y0 = np.concatenate(([theta, rate], q, qd))

    rho, jr = nm.rho, (nm.inertia or 0.0) - nm.rho * float(b @ b)
    cv, cf = nm.friction
    out2 = np.empty(2 * n + 2)

    def rhs(side):
        """The right-hand side while the hub slides in direction ``side`` (its Coulomb
        friction ``-cf side``), or, for ``side = 0`` without Coulomb friction, slides
        freely; ``side = None``: the hub sticks (held by friction, ``theta' = 0``)."""

        def g(t, y):
            r = 0.0 if side is None else y[1]
            qq, qv = y[2 : 2 + n], y[2 + n :]
            eq = e @ qq
            free = (r * r) * eq - damp * qv - w2 * qq
            if side is None:
                acc = 0.0
            else:
                tau = float(at(t)[0]) - cv * r - cf * side
                acc = (tau - 2.0 * rho * r * (eq @ qv) + rho * (b @ free)) / (jr + rho * (qq @ eq))
            out2[0], out2[1] = r, acc
            out2[2 : 2 + n] = qv
            out2[2 + n :] = free + b * acc
            return out2.copy()

        return g

    tol = atol or _atol(scale)
    if cf == 0.0:
        sol = _integrate(rhs(0.0), y0, t0, t1, wmax, rtol, tol)
        y = sol.y[:, -1]
        return model.state(y[0], y[1], y[2 : 2 + n], y[2 + n :])
    y = _stick_slip(rhs, y0, t0, t1, wmax, rtol, tol, at, rho, b, damp, w2, cf)
    return model.state(y[0], y[1], y[2 : 2 + n], y[2 + n :])


#: Most stick and slip phases of one Coulomb-friction integration (:func:`_stick_slip`).
MAX_FRICTION_PHASES = 10_000
#: A resting hub breaks away once the torque asked of its Coulomb friction exceeds ``f``
#: by this share (``f (1 + FRICTION_MARGIN)``): at ``f`` exactly (a constant torque equal
#: to it, a free vibration touching it) the hub would start a slide of zero length, over
#: and over; the margin moves the breakaway torque by 1e-9 of ``f``.
FRICTION_MARGIN = 1e-9


def _stick_slip(rhs, y0, t0, t1, wmax, rtol, atol, at, rho, b, damp, w2, cf) -> np.ndarray:
    """Integrate the torque-driven hub with Coulomb friction ``cf`` as stick and slip.

    ``sign(theta')`` jumps where the hub stops; integrated as one right-hand side, the
    solver meets that jump at every step near rest (a plan ends at rest) and crawls. Here
    each phase is smooth: while the hub slides its friction has one sign, and the phase
    ends where ``theta'`` reaches 0 (an event); at rest the hub sticks while the friction
    can hold it, ``|tau + rho b.q''_free| <= cf (1 + FRICTION_MARGIN)`` (the torque that
    keeps ``theta'' = 0``), and breaks away (an event) in the direction of that torque once
    it cannot. A slide that ends where it began (a tie at the threshold) is followed by a
    stick phase.
    """
    held = cf * (1.0 + FRICTION_MARGIN)

    def holding(t, y):  # the friction torque that keeps a resting hub at rest
        qq, qv = y[2 : 2 + len(b)], y[2 + len(b) :]
        return float(at(t)[0]) + rho * float(b @ (-damp * qv - w2 * qq))

    t, y = t0, np.array(y0, dtype=float)
    stuck = False  # the last slide made no progress: stick
    for _ in range(MAX_FRICTION_PHASES):
        if t >= t1:
            return y
        side = float(np.sign(y[1]))
        if side == 0.0:
            need = holding(t, y)
            if stuck or abs(need) <= held:  # stick until the friction cannot hold the hub
                up = lambda tt, yy: holding(tt, yy) - held  # noqa: E731
                down = lambda tt, yy: holding(tt, yy) + held  # noqa: E731
                up.terminal, up.direction = True, 1.0
                down.terminal, down.direction = True, -1.0
                sol = _integrate(rhs(None), y, t, t1, wmax, rtol, atol, events=[up, down])
                t, y = float(sol.t[-1]), sol.y[:, -1].copy()
                y[1] = 0.0
                if sol.status != 1:
                    return y
                side = 1.0 if sol.t_events[0].size else -1.0
            else:
                side = float(np.sign(need))
        stop = lambda tt, yy: yy[1]  # noqa: E731
        stop.terminal, stop.direction = True, -side
        start = t
        sol = _integrate(rhs(side), y, t, t1, wmax, rtol, atol, events=[stop])
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if sol.status != 1:
            return y
        y[1] = 0.0  # at rest: stick or slide again, decided at the top
        stuck = not t > start
    raise RuntimeError(
        f"the hub stopped and started more than {MAX_FRICTION_PHASES} times under Coulomb "
        "friction: the torque hovers at the friction level; check the plan's torque"
    )


def _atol(scale: float) -> float:
    """Absolute tolerance: 1e-13 of the data's scale (1e-14 for data that are all zero)."""
    return 1e-13 * scale if scale > 0 else 1e-14


def spinning_frequencies(model: HubBeam, rate: float, terms: str = "consistent") -> np.ndarray:
    """Natural frequencies [rad/s] of small vibrations about a steady spin, hub held by a servo.

    The undamped beam equations at constant ``theta' = rate`` are ``q'' + (Omega^2 - rate^2 E)
    q = 0``; the frequencies are the square roots of the eigenvalues of that matrix, measured in
    the rotating frame (the classical rotating-cantilever problem, docs/theory.md section 10.6).
    """
    r = val.real_float("rate", rate)
    nm = NonlinearModel.of(model, terms)
    k = np.diag(nm.omega**2) - r * r * nm.centrifugal
    if not np.all(np.isfinite(k)):
        raise ValueError(f"rate={r:g} rad/s is too large: rate^2 times the stiffening overflows")
    lam = np.linalg.eigvalsh(0.5 * (k + k.T))
    if np.any(lam <= 0):
        raise ValueError(
            f"at rate={r:g} rad/s the centrifugal softening exceeds the beam's stiffness "
            "(a mode has no positive frequency)"
        )
    return np.sqrt(lam)


# -- a plan on the nonlinear arm ---------------------------------------------------------------


@dataclass(frozen=True)
class NonlinearMiss:
    """Where a plan takes the nonlinear model.

    Attributes
    ----------
    final_state : ndarray
        Normalized state at ``t1`` on the nonlinear model.
    terminal_error : float
        ``|x(t1) - x1|`` relative to the plan's scale (``maneuver.verification.scale``).
    angle_error : float
        ``theta(t1) - theta1`` [rad] (0 for the servo-driven hub).
    residual_energy : float
        Vibration energy left at ``t1`` [J].
    hub : str
        ``"torque"`` (the plan's torque applied open loop) or ``"servo"`` (the plan's hub
        angle imposed).
    rate_error : float
        ``theta'(t1) - theta'1`` [rad/s].
    tip_vibration : float
        Largest tip deflection of the vibration left at ``t1`` [m]:
        ``sum_j |u_j(l)| sqrt(q_j^2 + (q_j'/omega_j)^2)`` relative to the target's beam state.
    """

    final_state: np.ndarray
    terminal_error: float
    angle_error: float
    residual_energy: float
    hub: str = "torque"
    rate_error: float = 0.0
    tip_vibration: float = float("nan")


def plan_drive(plan, hub: str, samples: int | None = None):
    """The plan's torque (``hub="torque"``) or hub motion (``"servo"``) as a fast callable.

    The plan's signals are sampled once (vectorized, by the plan's own evaluation) on a grid
    of 40 samples a period of the fastest mode and interpolated by local degree-7 polynomials.
    """
    model = plan.model
    t0, t1 = float(plan.t0), float(plan.t1)
    deg = 0
    traj = getattr(plan, "trajectory", None)
    if traj is not None and hasattr(traj, "degree"):
        deg = int(traj.degree(model.n_modes))
    m = samples or _samples(t1 - t0, float(np.max(model.omega)), deg)
    t = np.linspace(t0, t1, m)
    if hub == "torque":
        return _spline(t, np.asarray(plan.torque(t), dtype=float)[None, :])
    x = np.asarray(plan.state(t), dtype=float)
    v = np.asarray(plan.control(t), dtype=float)
    return _spline(t, np.stack([x[0], x[1], v]))


def _check_plan(name: str, plan: object) -> None:
    """``TypeError`` naming ``name`` unless ``plan`` looks like a plan: a model, its
    interval and its boundary states (the signals each check reads are its own)."""
    if not all(hasattr(plan, a) for a in ("t0", "t1", "x0", "x1")) or not isinstance(
        getattr(plan, "model", None), HubBeam
    ):
        raise TypeError(
            f"{name} must be a plan (a hubbeam.Maneuver or another plan with model, t0, t1, "
            f"x0 and x1), got {type(plan).__name__}"
        )


def tip_vibration(nm: NonlinearModel, x: np.ndarray, target: np.ndarray) -> float:
    """Largest tip deflection [m] the free vibration from ``x`` (about ``target``) can reach."""
    dx = x - target
    amp = np.hypot(dx[2::2], dx[3::2]) / nm.omega
    return float(np.abs(nm.tip) @ amp)


def nonlinear_miss(maneuver, hub: str = "torque", terms: str = "consistent") -> NonlinearMiss:
    """Drive the nonlinear model by a plan and measure the miss.

    Parameters
    ----------
    maneuver : Maneuver or another plan
        The plan (exact for the linear model (2.1)).
    hub : {"torque", "servo"}
        ``"torque"``: the plan's hub torque applied open loop (the angle drifts);
        ``"servo"``: an ideal servo imposes the plan's hub angle (the beam alone misses).
    terms : {"consistent", "softening"}
        See :func:`simulate_nonlinear`.
    """
    if hub not in HUBS:
        raise ValueError(f"hub must be one of {HUBS}, got {hub!r}")
    _check_plan("maneuver", maneuver)
    model = maneuver.model
    if hub == "torque" and (model.beam is None or model.beam.hub_inertia is None):
        raise ValueError("the torque-driven nonlinear model needs a Beam with hub_inertia")
    nm = NonlinearModel.of(model, terms)
    drive = plan_drive(maneuver, hub)
    x1 = np.asarray(maneuver.x1, dtype=float)
    x0 = np.asarray(maneuver.x0, dtype=float)
    ver = getattr(maneuver, "verification", None)
    scale = getattr(ver, "scale", None) or max(
        float(np.linalg.norm(x1 - x0[0] * _e0(x1))), float(np.linalg.norm(x0 - x0[0] * _e0(x0)))
    )
    x = _run(nm, drive, x0, maneuver.t0, maneuver.t1, hub, 1e-11, None, scale)
    scale = max(scale, 1e-300)
    return NonlinearMiss(
        final_state=x,
        terminal_error=float(np.linalg.norm(x - x1)) / scale,
        angle_error=float(x[0] - x1[0]),
        residual_energy=float(model.elastic_energy(x - _rigid(x1))),
        hub=hub,
        rate_error=float(x[1] - x1[1]),
        tip_vibration=tip_vibration(nm, x, x1),
    )


def _e0(x: np.ndarray) -> np.ndarray:
    e = np.zeros_like(x)
    e[0] = 1.0
    return e


def _rigid(x: np.ndarray) -> np.ndarray:
    r = np.zeros_like(x)
    r[2:] = x[2:]
    return r


# -- the honest verification of a plan ---------------------------------------------------------


@dataclass(frozen=True)
class NonlinearCheck:
    """What the consistent nonlinear model says about a linear plan (docs/theory.md 10.7).

    Attributes
    ----------
    servo : NonlinearMiss or None
        The plan's hub angle imposed by an ideal servo.
    torque : NonlinearMiss or None
        The plan's torque applied open loop (None without the hub inertia).
    tip_vibration : float
        Tip vibration left with the servo [m].
    angle_error : float
        Open-loop angle miss [rad] (nan without the hub inertia).
    peak_tip_deflection : float
        The plan's largest tip deflection [m].
    deflection_ratio : float
        ``peak_tip_deflection / length``.
    slew : float
        The largest hub excursion of the plan from its start angle [rad].
    reasons : tuple of str
        Each documented threshold the plan crosses, in words; empty when it is within them.
    """

    servo: NonlinearMiss | None
    torque: NonlinearMiss | None
    tip_vibration: float
    angle_error: float
    peak_tip_deflection: float
    deflection_ratio: float
    slew: float
    reasons: tuple[str, ...] = field(default=())

    @property
    def within(self) -> bool:
        """Whether the plan stays inside every threshold."""
        return not self.reasons


def nonlinear_check(plan) -> NonlinearCheck | None:
    """The consistent nonlinear miss of a plan and its documented thresholds.

    ``None`` for a model from modal data (no shapes: no nonlinear model).
    """
    _check_plan("plan", plan)
    model = plan.model
    if model is None or model.beam is None or model.modes is None:
        return None
    l = model.beam.length
    peak = getattr(plan, "peak_tip_deflection", None)
    if peak is None:  # a plan without its own peak: sample it densely
        ts = np.linspace(plan.t0, plan.t1, 20001)
        peak = float(np.max(np.abs(plan.tip_deflection(ts))))
    peak = float(peak)
    ratio = peak / l
    reasons = []
    servo = None
    try:
        servo = nonlinear_miss(plan, "servo")
    except RuntimeError as exc:  # the integrator gave up: say so instead of a figure
        reasons.append(f"the nonlinear simulation failed ({exc})")
    torque = None
    if model.beam.hub_inertia is not None:
        try:
            torque = nonlinear_miss(plan, "torque")
        except RuntimeError as exc:
            reasons.append(f"the open-loop nonlinear simulation failed ({exc})")
    t = np.linspace(plan.t0, plan.t1, 2001)
    slew = float(np.max(np.abs(np.asarray(plan.state(t))[0] - plan.x0[0])))
    vib = servo.tip_vibration if servo is not None else float("nan")
    ang = torque.angle_error if torque is not None else float("nan")
    lim = THRESHOLDS
    if servo is not None and not vib <= lim["tip_vibration"] * max(peak, 1e-300):
        reasons.append(
            f"nonlinear tip vibration {vib:.2g} m is above {lim['tip_vibration']:.0%} of the "
            f"plan's peak tip deflection ({peak:.2g} m)"
        )
    if torque is not None and slew > 0 and not abs(ang) <= lim["angle"] * slew:
        reasons.append(
            f"open-loop angle miss {ang:.2g} rad is above {lim['angle']:.0%} of the slew "
            f"({slew:.3g} rad)"
        )
    if not ratio <= lim["deflection"]:
        reasons.append(
            f"peak tip deflection {peak:.3g} m is {ratio:.0%} of the length: beyond "
            f"small-deflection theory ({lim['deflection']:.0%})"
        )
    return NonlinearCheck(
        servo=servo,
        torque=torque,
        tip_vibration=vib,
        angle_error=ang,
        peak_tip_deflection=peak,
        deflection_ratio=ratio,
        slew=slew,
        reasons=tuple(reasons),
    )
