"""Families of flat-output trajectories: the pluggable part of a steering plan.

A family turns boundary data into the normalized flat output ``Y`` and, through the
factored operators of :mod:`hubbeam.flat`, into float64 series for the control, the state
and ``Y`` itself. Its interface is three methods (``degree``, ``control``, ``state``) and a
``name``; :func:`hubbeam.steer` works with any object that has them, so smooth (Gevrey)
transitions can be added without touching it.

- :class:`MinimalPolynomial` is the paper's choice (Theorem 2): the unique polynomial of
  degree ``4N + 3`` with the ``4N + 4`` endpoint values ``y^(k)(t_i) = (Phi x_i)_k``, in the
  Bernstein basis with exact endpoint control points. Exact for any data, but for a
  vibrating start or end its control is absurdly large (it grows like ``omega_N^(2N)``).
- :class:`FreeMotionBlend` blends the flat outputs of the free motions through ``x0`` and
  ``x1``: ``Y = Y_a + s(tau) (Y_b - Y_a)`` with a rest-to-rest transition ``s``
  (:class:`MinimalTransition` or :class:`SmoothTransition`). The control scales with the
  physical state. With the minimal transition and rest-to-rest data both families coincide.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _validate as val
from . import flat
from .family import _require, check_transition
from .flat import ModalSeries
from .numerics import flat_ratios, free_motion
from .precision import InsufficientPrecision

__all__ = [
    "FreeMotionBlend",
    "MinimalPolynomial",
    "MinimalTransition",
    "Problem",
    "RobustPolynomial",
    "SmoothTransition",
    "family_from_name",
    "free_motion",
]


#: Largest ``SmoothTransition.spread`` and ``RobustPolynomial.order`` accepted: far beyond
#: what improves a plan, small enough that no request can exhaust memory.
MAX_SPREAD = 64.0
MAX_ORDER = 16


@dataclass(frozen=True)
class Problem:
    """Two-point boundary data for the model: reach ``x1`` at ``t1`` from ``x0`` at ``t0``."""

    omega: np.ndarray
    b: np.ndarray
    x0: np.ndarray
    x1: np.ndarray
    t0: float
    t1: float
    zeta: np.ndarray | None = None  # modal damping ratios; None or zeros: undamped

    @property
    def damped(self) -> bool:
        """Whether any mode is damped (docs/theory.md section 12.4)."""
        return self.zeta is not None and bool(np.any(np.asarray(self.zeta) != 0.0))

    @property
    def exponents(self) -> np.ndarray:
        """``lambda_j``: the free motion of mode ``j`` goes like ``e^{lambda_j t}``."""
        if not self.damped:
            return 1j * self.omega
        return flat.damped_exponents(self.omega, np.asarray(self.zeta, dtype=float))

    @property
    def n_modes(self) -> int:
        """Number of modes ``N``."""
        return int(self.omega.size)

    @property
    def T(self) -> float:
        """Duration ``t1 - t0`` [s]."""
        return self.t1 - self.t0

    @property
    def is_rest_to_rest(self) -> bool:
        """Whether the hub and the beam are at rest at both ends."""
        return bool(np.all(self.x0[1:] == 0.0) and np.all(self.x1[1:] == 0.0))


def _series(be, problem: Problem, rigid: list, modal: dict[int, list] | None) -> ModalSeries:
    """Float64 series from backend polynomials (``modal[j]`` already excludes ``E_j``).

    From the float64 backend the series also carries ``conversion_rounding``
    (:meth:`~hubbeam.precision.Float64Backend.conversion_rounding` of its first column,
    each oscillating part weighted by ``|E_j|``): :func:`hubbeam.steer.steer` skips the
    verification of a float64 plan that it predicts to miss ``rtol``."""
    r = be.chebyshev(rigid)
    estimate = getattr(be, "conversion_rounding", None)
    if not modal:
        rounding = None if estimate is None else estimate(rigid[:1])
        return ModalSeries(problem.t0, problem.t1, r, conversion_rounding=rounding)
    m, k = r.shape
    g = np.zeros((m, problem.n_modes, k), dtype=complex)
    weights = _mode_weights(problem)
    js = list(modal)
    coef = be.chebyshev([p for j in js for p in modal[j]]).reshape(m, len(js), k)
    g[:, js, :] = coef * weights[js][None, :, None]
    rounding = None
    if estimate is not None:
        first = [rigid[0], *(modal[j][0] for j in js)]
        rounding = estimate(first, [1.0, *np.abs(weights[js])])
    if problem.damped:
        lam = problem.exponents
        return ModalSeries(
            problem.t0, problem.t1, r, g, lam.imag.copy(), -lam.real, conversion_rounding=rounding
        )
    return ModalSeries(problem.t0, problem.t1, r, g, problem.omega, conversion_rounding=rounding)


def _mode_weights(problem: Problem) -> np.ndarray:
    """``E_j``: ``xi_j^b(t) - xi_j^a(t) = Re[E_j e^{i w_j (t - t0)}]``.

    With damping, ``z = xi - i (eta + zeta xi)/sqrt(1 - zeta^2)`` and the exponent is
    ``lambda_j`` (docs/theory.md section 12.4): ``E_j = z_1 e^{-lambda_j T} - z_0``. A
    vibrating end state of a mode so damped that ``e^{zeta w T}`` overflows is refused.
    """
    w, T = problem.omega, problem.T
    if not problem.damped:
        z0 = problem.x0[2::2] - 1j * problem.x0[3::2]
        z1 = problem.x1[2::2] - 1j * problem.x1[3::2]
        return z1 * np.exp(-1j * w * T) - z0
    zeta = np.asarray(problem.zeta, dtype=float)
    s = np.sqrt(1.0 - zeta * zeta)

    def z(x):
        xi, eta = x[2::2], x[3::2]
        return xi - 1j * (eta + zeta * xi) / s

    z0, z1 = z(problem.x0), z(problem.x1)
    moving = z1 != 0
    with np.errstate(over="ignore", invalid="ignore"):
        grow = np.where(moving, np.exp(-problem.exponents * T), 0.0)
        e = np.where(moving, z1 * grow, 0.0) - z0
    bad = np.flatnonzero(~np.isfinite(e))
    if bad.size:
        j = int(bad[0])
        raise ValueError(
            f"x1 sets mode {j + 1} vibrating, but its damping over the plan "
            f"(zeta w T = {zeta[j] * w[j] * T:.3g}) is beyond float64 for the free-motion "
            "blend: give that mode's amplitude 0 in x1, or plan over a shorter time"
        )
    return e


@dataclass(frozen=True)
class MinimalPolynomial:
    """The paper's flat output: the polynomial of least degree ``4N + 3`` (Theorem 2)."""

    name = "minimal-polynomial"

    def degree(self, n_modes: int) -> int:
        """``4 n_modes + 3``, the least degree meeting the ``4N + 4`` endpoint values."""
        return 4 * n_modes + 3

    def _poly(self, be, problem: Problem, sc):
        n = problem.n_modes
        if problem.is_rest_to_rest:  # the Hermite data reduce to theta0 + (theta1 - theta0) s
            s = be.transition(2 * n + 2)
            th0, th1 = problem.x0[0], problem.x1[0]
            return s * be.real(th1 - th0) + be.real(th0)
        d0 = _endpoint_derivatives(be, problem, sc, problem.x0)
        d1 = _endpoint_derivatives(be, problem, sc, problem.x1)
        return be.hermite(d0, d1, self.degree(n))

    def control(self, be, problem: Problem) -> ModalSeries:
        """The control of Theorem 2 for this polynomial, in backend ``be``."""
        sc = flat.scalars(be, problem.omega, problem.b, problem.T, problem.zeta)
        p = self._poly(be, problem, sc)
        return _series(be, problem, [flat.rigid_control(be, sc, p)], None)

    def state(self, be, problem: Problem) -> tuple[ModalSeries, bool]:
        """Series of the state; the flag says whether the free motion must be added."""
        sc = flat.scalars(be, problem.omega, problem.b, problem.T, problem.zeta)
        p = self._poly(be, problem, sc)
        return _series(be, problem, flat.rigid_state(be, sc, p), None), False

    def flat_output(self, be, problem: Problem, derivative: int) -> tuple[ModalSeries, bool]:
        """``Y`` or one of its derivatives, in backend ``be``."""
        sc = flat.scalars(be, problem.omega, problem.b, problem.T, problem.zeta)
        p = self._poly(be, problem, sc)
        return _series(be, problem, [flat.rigid_flat(be, sc, p, derivative)], None), False


@dataclass(frozen=True)
class RobustPolynomial:
    """Rest-to-rest plans insensitive to frequency errors (the flat analogue of ZVD shaping).

    The flat output is ``p = F(D)^(order-1) [Theta s]`` with ``s = I_tau(m, m)``,
    ``m = 2 order N + 2``, so that ``v = D^2 F(D)^order [Theta s]``. The Fourier transform of
    ``v`` then has zeros of multiplicity ``order`` at every ``+-omega_j``: the residual
    vibration of mode ``j`` and its first ``order - 1`` derivatives with respect to
    ``omega_j`` vanish, so an error ``e`` in the frequencies leaves a residual of order
    ``e^order`` in amplitude (``order = 1`` is the paper's minimal polynomial). The price
    is a longer transition polynomial (degree ``4 order N + 3``) and a larger peak.

    Only for rest-to-rest data (the hub at rest, the beam straight, at both ends).

    Parameters
    ----------
    order : int
        Multiplicity of the zeros, >= 1. Default 2.
    """

    order: int = 2

    def __post_init__(self) -> None:
        if isinstance(self.order, bool) or not isinstance(self.order, int) or self.order < 1:
            raise ValueError(f"order must be an integer >= 1, got {self.order!r}")
        if self.order > MAX_ORDER:
            raise ValueError(f"order must be at most {MAX_ORDER}, got {self.order!r}")

    @property
    def name(self) -> str:
        """``robust-polynomial(order=K)``."""
        return f"robust-polynomial(order={self.order})"

    def degree(self, n_modes: int) -> int:
        """``4 order N + 3``."""
        return 2 * (2 * self.order * n_modes + 2) - 1

    def _poly(self, be, problem: Problem, sc):
        if not problem.is_rest_to_rest:
            raise ValueError(
                "RobustPolynomial is for rest-to-rest data (hub and beam at rest at both ends)"
            )
        s = be.transition(2 * self.order * problem.n_modes + 2)
        th0, th1 = problem.x0[0], problem.x1[0]
        p = s * be.real(th1 - th0) + be.real(th0)
        for _ in range(self.order - 1):
            for f in flat.rigid_factors(be, sc):
                p = f(p)
        return p

    def control(self, be, problem: Problem) -> ModalSeries:
        """``v = D^2 F(D)^order [Theta s]``, in backend ``be``."""
        sc = flat.scalars(be, problem.omega, problem.b, problem.T, problem.zeta)
        return _series(
            be, problem, [flat.rigid_control(be, sc, self._poly(be, problem, sc))], None
        )

    def state(self, be, problem: Problem) -> tuple[ModalSeries, bool]:
        """The planned state (the free motion is not added: rest-to-rest)."""
        sc = flat.scalars(be, problem.omega, problem.b, problem.T, problem.zeta)
        return _series(
            be, problem, flat.rigid_state(be, sc, self._poly(be, problem, sc)), None
        ), False

    def flat_output(self, be, problem: Problem, derivative: int) -> tuple[ModalSeries, bool]:
        """``Y`` or one of its derivatives, in backend ``be``."""
        sc = flat.scalars(be, problem.omega, problem.b, problem.T, problem.zeta)
        p = self._poly(be, problem, sc)
        return _series(be, problem, [flat.rigid_flat(be, sc, p, derivative)], None), False


def _endpoint_derivatives(be, problem: Problem, sc, x: np.ndarray) -> list:
    """``T^k Y^(k)`` at a boundary state, ``k = 0..2N+1`` (normalized, backend scalars).

    ``Y^(2m) = [m = 0] xi_0 + sum_j chat_j (-w_j^2)^m xi_j`` and
    ``Y^(2m+1) = [m = 0] eta_0 + sum_j chat_j w_j (-w_j^2)^m eta_j`` (the corrected (3.12)).
    """
    n = problem.n_modes
    if sc.lam is not None:
        return _damped_endpoint_derivatives(be, problem, sc, x)
    chat = _chat(be, sc)
    xi = [be.real(v) for v in x[2::2]]
    eta = [be.real(v) for v in x[3::2]]
    moving = [j for j in range(n) if x[2 + 2 * j] != 0 or x[3 + 2 * j] != 0]
    out = []
    try:
        with np.errstate(over="raise", invalid="raise"):
            for k in range(2 * n + 2):
                m, odd = divmod(k, 2)
                acc = be.real(x[1] if odd else x[0]) if m == 0 else be.real(0.0)
                for j in moving:
                    w2 = sc.omega[j] * sc.omega[j]
                    term = chat[j] * (-w2) ** m * (sc.omega[j] * eta[j] if odd else xi[j])
                    acc = acc + term
                out.append(acc * sc.T**k)
    except (OverflowError, FloatingPointError, ZeroDivisionError) as exc:
        raise InsufficientPrecision(f"endpoint data of the flat output: {exc}") from None
    if be.name == "float64" and not np.all(np.isfinite(np.asarray(out, dtype=float))):
        raise InsufficientPrecision("endpoint derivatives of the flat output overflow float64")
    return out


def _damped_endpoint_derivatives(be, problem: Problem, sc, x: np.ndarray) -> list:
    """``T^k Y^(k)`` at a boundary state of the damped model (docs/theory.md 12.4):
    ``Y^(k) = [k = 0] (theta - F'(0) theta') + [k = 1] theta' + sum_j Re[chat_j z_j
    lambda_j^k]`` with the complex ``chat_j`` of :func:`_chat`."""
    n = problem.n_modes
    chat = _chat(be, sc)
    zs = []
    for j in range(n):
        xi, eta = be.real(x[2 + 2 * j]), be.real(x[3 + 2 * j])
        zj = sc.zeta[j]
        zs.append(xi - sc.i * ((eta + zj * xi) / flat._sqrt(1 - zj * zj)))
    f1 = be.real(0.0)
    for j in range(n):
        f1 = f1 + 2 * sc.zeta[j] / sc.omega[j]
    moving = [j for j in range(n) if x[2 + 2 * j] != 0 or x[3 + 2 * j] != 0]
    out = []
    try:
        with np.errstate(over="raise", invalid="raise"):
            powers = [chat[j] * zs[j] for j in moving]
            for k in range(2 * n + 2):
                acc = be.real(0.0)
                if k == 0:
                    acc = be.real(x[0]) - f1 * be.real(x[1])
                elif k == 1:
                    acc = be.real(x[1])
                for idx in range(len(moving)):
                    acc = acc + powers[idx].real
                    powers[idx] = powers[idx] * sc.lam[moving[idx]]
                out.append(acc * sc.T**k)
    except (OverflowError, FloatingPointError, ZeroDivisionError) as exc:
        raise InsufficientPrecision(f"endpoint data of the flat output: {exc}") from None
    if be.name == "float64" and not np.all(np.isfinite(np.asarray(out, dtype=float))):
        raise InsufficientPrecision("endpoint derivatives of the flat output overflow float64")
    return out


def _chat(be, sc) -> list:
    """``chat_j = c_j / c0`` as backend scalars (may under/overflow in float64).

    Damped: the complex ``w_j / (b_j lambda_j^2 prod_{i != j} delta_ij / w_i^2)``."""
    if sc.lam is None:
        return flat_ratios(sc.omega, sc.b)
    out = []
    for j in range(len(sc.omega)):
        acc = sc.omega[j] * flat._inv_lam2(sc, j) / sc.b[j]
        for i in range(len(sc.omega)):
            if i != j:
                wi2 = sc.omega[i] * sc.omega[i]
                acc = acc * (wi2 / flat._delta(sc, i, j))
        out.append(acc)
    return out


@dataclass(frozen=True)
class MinimalTransition:
    """``s = I_tau(2N+2, 2N+2)``: the rest-to-rest transition of least degree, ``4N + 3``.

    Its Bernstein coefficients are ``0`` (``2N + 2`` times) then ``1``; it gets steeper as
    ``N`` grows (its width shrinks like ``1/sqrt(N)``).
    """

    name = "minimal"
    #: ``s`` is the regularized incomplete beta ``I_tau(m, m)``, which the multiprecision
    #: backends build in exact rationals (``be.transition``) instead of from ``points``.
    exact_beta = True

    def degree(self, n_modes: int) -> int:
        """``4 n_modes + 3``."""
        return 4 * n_modes + 3

    def points(self, n_modes: int) -> np.ndarray:
        """``2N + 2`` zeros, then ``2N + 2`` ones."""
        m = 2 * n_modes + 2
        return np.concatenate([np.zeros(m), np.ones(m)])


@dataclass(frozen=True)
class SmoothTransition:
    """A rest-to-rest transition whose shape does not sharpen with ``N``.

    A Bernstein polynomial of degree ``ceil(spread (4N + 4)) - 1``: its first and last
    ``2N + 2`` coefficients are exactly 0 and 1 (so derivatives ``1..2N+1`` vanish at both
    ends), and the coefficients between follow the C-infinity step
    ``r(u) = e^{-1/u} / (e^{-1/u} + e^{-1/(1-u)})``. As ``N`` grows the polynomial tends to
    a fixed smooth function on the middle ``1 - 1/spread`` of the interval, so the control
    it produces stays of the size the physics needs.

    Parameters
    ----------
    spread : float
        Degree multiplier over the minimal one, > 1. Default 2.
    """

    spread: float = 2.0

    def __post_init__(self) -> None:
        spread = val.real_float("spread", self.spread)
        if not spread > 1.0:
            raise ValueError(f"spread must be a finite number > 1, got {self.spread!r}")
        if spread > MAX_SPREAD:
            raise ValueError(
                f"spread must be at most {MAX_SPREAD:g} (the degree grows like spread x 4N; "
                f"spread={self.spread!r} would allocate beyond any useful plan)"
            )
        object.__setattr__(self, "spread", spread)

    @property
    def name(self) -> str:
        """``smooth(spread=S)``."""
        return f"smooth(spread={self.spread:g})"

    def degree(self, n_modes: int) -> int:
        """``ceil(spread (4N + 4)) - 1``."""
        return int(np.ceil(self.spread * (4 * n_modes + 4))) - 1

    def points(self, n_modes: int) -> np.ndarray:
        """The Bernstein control points: ``2N + 2`` zeros, the smooth step, ``2N + 2`` ones."""
        n = self.degree(n_modes)
        m = 2 * n_modes + 2
        c = np.zeros(n + 1)
        c[n - m + 1 :] = 1.0
        k = np.arange(m, n - m + 1)
        u = (k - m + 1) / (n - 2 * m + 2)
        with np.errstate(divide="ignore", over="ignore"):
            a = np.exp(-1.0 / u)
            b = np.exp(-1.0 / (1.0 - u))
        c[m : n - m + 1] = a / (a + b)
        return c


class BlendFamily:
    """The family methods of every blend ``Y = Y_a + s (Y_b - Y_a) (+ p)``: subclasses give
    ``_parts(be, problem)`` (:func:`blend_parts` of their transition)."""

    def control(self, be, problem: Problem) -> ModalSeries:
        """``v = P(D)[s (Y_b - Y_a)]``, per mode with the shifted operators."""
        return blend_control(be, problem, self._parts(be, problem))

    def state(self, be, problem: Problem) -> tuple[ModalSeries, bool]:
        """The planned state minus the free motion from ``x0`` (flag True)."""
        return blend_state(be, problem, self._parts(be, problem))

    def flat_output(self, be, problem: Problem, derivative: int) -> tuple[ModalSeries, bool]:
        """``Y - Y_a`` or its derivative (flag True: add ``Y_a``)."""
        return blend_flat_output(be, problem, self._parts(be, problem), derivative)


@dataclass(frozen=True)
class FreeMotionBlend(BlendFamily):
    """``Y = Y_a + s(tau) (Y_b - Y_a)``: the free motions through ``x0`` and ``x1``, blended.

    ``Y_a`` is the flat output of the free motion from ``x0`` at ``t0``, ``Y_b`` that of the
    free motion arriving at ``x1`` at ``t1``; ``s`` is the minimal polynomial rest-to-rest
    transition ``I_tau(2N+2, 2N+2)`` (all derivatives ``1..2N+1`` vanish at both ends). Then
    ``Y`` has exactly the required endpoint derivatives and, as ``P(D) Y_a = 0``,
    ``v = P(D)[s (Y_b - Y_a)]``, evaluated per mode with the shifted normalized operators.
    """

    transition: object = MinimalTransition()

    def __post_init__(self) -> None:
        if isinstance(self.transition, type):
            raise TypeError(
                f"transition must be a transition instance, got the class "
                f"{self.transition.__name__}: pass {self.transition.__name__}()"
            )
        _require(
            self.transition, ("degree", "points"), "transition must be a hubbeam.family.Transition"
        )

    @property
    def name(self) -> str:
        """``free-motion-blend(<transition name>)``."""
        return f"free-motion-blend({self.transition.name})"

    def degree(self, n_modes: int) -> int:
        """The transition's degree plus one (the rigid part multiplies it by a line)."""
        return self.transition.degree(n_modes) + 1

    def _parts(self, be, problem: Problem):
        n = problem.n_modes
        if getattr(self.transition, "exact_beta", False):
            s = be.transition(2 * n + 2)  # exact rationals in the multiprecision backend
        else:
            s = be.bernstein(check_transition(self.transition, n))
        return blend_parts(be, problem, s)


def blend_parts(be, problem: Problem, s, rigid_extra=None) -> tuple:
    """``(scalars, s r [+ rigid_extra], s as a complex polynomial, active modes)``: what
    :func:`blend_control`, :func:`blend_state` and :func:`blend_flat_output` take, for the
    transition ``s`` (a backend polynomial) of a free-motion blend.

    ``r`` is the rigid part of ``Y_b - Y_a``, ``r0 + r1 tau`` (with damping the rigid flat
    output is ``theta - F'(0) theta' + theta' t``); ``rigid_extra``, a backend polynomial,
    is added to the rigid part (free rigid points of an optimized member).
    """
    sc = flat.scalars(be, problem.omega, problem.b, problem.T, problem.zeta)
    n = problem.n_modes
    x0, x1, T = problem.x0, problem.x1, problem.T
    r0 = x1[0] - x1[1] * T - x0[0]
    if problem.damped:  # the rigid part of Y is theta - F'(0) theta' + theta' t
        f1 = float(np.sum(2.0 * np.asarray(problem.zeta) / problem.omega))
        r0 = r0 - f1 * (x1[1] - x0[1])
    r1 = (x1[1] - x0[1]) * T
    sr = be.mul_linear(s, be.real(r0), be.real(r1))
    if rigid_extra is not None:
        sr = sr + rigid_extra
    s_modal = be.complex_poly(be.fit(s))
    e = _mode_weights(problem)
    active = [j for j in range(n) if e[j] != 0]
    return sc, sr, s_modal, active


def blend_control(be, problem: Problem, parts) -> ModalSeries:
    """The control of a blend from its ``(scalars, rigid part, modal s, active modes)``."""
    sc, sr, s, active = parts
    if be.name == "float64":
        gs = flat.modal_controls_float64(
            be, problem.omega, problem.b, problem.T, active, s, problem.zeta
        )

        modal = {j: [g] for j, g in zip(active, gs, strict=True)}
    else:
        modal = {j: [flat.modal_control(be, sc, j, s)] for j in active}
    return _series(be, problem, [flat.rigid_control(be, sc, sr)], modal)


def blend_state(be, problem: Problem, parts) -> tuple[ModalSeries, bool]:
    """The planned state of a blend minus the free motion from ``x0`` (flag True)."""
    sc, sr, s, active = parts
    modal = {j: flat.modal_state(be, sc, j, s) for j in active}
    return _series(be, problem, flat.rigid_state(be, sc, sr), modal), True


def blend_flat_output(be, problem: Problem, parts, derivative: int) -> tuple[ModalSeries, bool]:
    """``Y - Y_a`` of a blend or its derivative (flag True: add ``Y_a``)."""
    sc, sr, s, active = parts
    chat = np.array([complex(be.to_float(c)) for c in _chat(be, sc)])
    rigid = [flat.rigid_flat(be, sc, sr, derivative)]
    modal = {j: [flat.modal_flat(be, sc, j, s, derivative) * chat[j]] for j in active}
    return _series(be, problem, rigid, modal), True


def family_from_name(name: str):
    """The family whose ``name`` is ``name`` (the inverse of ``family.name``).

    Examples
    --------
    >>> family_from_name("free-motion-blend(smooth(spread=2))")
    FreeMotionBlend(transition=SmoothTransition(spread=2.0))
    """
    import re

    if name == MinimalPolynomial.name:
        return MinimalPolynomial()
    robust = re.fullmatch(r"robust-polynomial\(order=(\d+)\)", str(name))
    if robust:
        return RobustPolynomial(int(robust.group(1)))
    if name == "free-motion-blend(minimal)":
        return FreeMotionBlend(MinimalTransition())
    match = re.fullmatch(r"free-motion-blend\(smooth\(spread=([0-9.eE+-]+)\)\)", str(name))
    if match:
        return FreeMotionBlend(SmoothTransition(float(match.group(1))))
    if str(name).startswith("optimal("):
        from .optimal import Optimal  # cvxpy-backed: imported only when asked for

        return Optimal.from_name(str(name))
    raise ValueError(f"unknown trajectory family {name!r}")


def default_family(problem: Problem):
    """The paper's polynomial for rest-to-rest data, the free-motion blend otherwise.

    The blend uses :class:`SmoothTransition` (spread 2): measured on the beam l = c = 1,
    d = 0.5, T = 2, its peak control stays within 4-10x the minimum-energy control up to
    N = 30, where the minimal transition reaches 7-73x (``benchmarks/bench_steer.py``).
    """
    if problem.is_rest_to_rest:
        return MinimalPolynomial()
    return FreeMotionBlend(SmoothTransition(2.0))
