"""Two-point steering of (2.1) through the flat output (Theorem 2), self-verified.

:func:`steer` plans the control that takes the model from ``x0`` at ``t0`` to ``x1`` at
``t1``; :func:`rest_to_rest` is the common slew. Every plan is checked by an independent
simulation (:func:`hubbeam.simulate.simulate`, which shares no code with the flat-output
formulas) before it is returned, and the working precision is raised until the verified
terminal error meets ``rtol``. The result is a :class:`Maneuver`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _validate as val
from .errors import PrecisionError
from .family import check_family, prepare
from .flat import ModalSeries
from .model import HubBeam
from .numerics import free_motion, gauss_legendre, peak_abs
from .plan import PhysicalOutputs, zero_outside
from .policy import MAX_BITS as POLICY_MAX_BITS
from .policy import bit_schedule, parse_precision
from .precision import ArbBackend, Float64Backend, InsufficientPrecision, make_backend
from .trajectory import Problem, default_family

__all__ = [
    "DEFAULT_BUDGET",
    "Maneuver",
    "Timing",
    "Verification",
    "predicted_plan_seconds",
    "rest_to_rest",
    "steer",
]

#: Largest working precision (bits) tried by ``precision="auto"`` (hubbeam.policy).
MAX_BITS = POLICY_MAX_BITS
#: Default planning budget [s] of :func:`steer` (``budget=``) and ``hubbeam --max-seconds``.
DEFAULT_BUDGET = 600.0
#: Measured planning time of a rest-to-rest plan of 100 modes on a 2-core machine [s], and
#: the growth exponent of the plan time with N (32 s at N = 100, 219 s at N = 200).
_COST_AT_100, _COST_EXPONENT = 32.0, 2.8
#: Seconds of verification per unit of ``N omega_max (t1 - t0)`` (the simulator's panels
#: follow the fastest mode; measured 2.6e-7 s for 3 modes over 1e4 s).
_COST_PER_CYCLE = 3e-7
#: Above this many modes ``"auto"`` goes straight to multiprecision (measured: the float64
#: Bernstein route stays below 1e-9 only up to about this size; see benchmarks/).
FLOAT64_MAX_MODES = 60


@dataclass(frozen=True)
class Verification:
    """How a plan was checked.

    Attributes
    ----------
    terminal_error : float
        An upper bound of ``|x(t1) - x1| / scale`` for an accurate simulation of the
        returned control: ``(absolute_error + simulator_error) / scale``, the plan accepted
        only if it is ``<= rtol``.
    absolute_error : float
        ``|x(t1) - x1|`` (2-norm, normalized state) of the independent simulation (its
        48-node Gauss-Legendre rule).
    scale : float
        ``max(|x0 - theta0 e|, |x1 - theta0 e|)``: the size of the boundary data, with the
        start angle ``theta0`` taken off both (the model does not see the absolute angle).
    simulator_error : float
        The simulation's own error estimate on ``x(t1)`` (absolute): the distance between
        the ``x(t1)`` of its two rules (48 and 36 nodes on the same panels, no node in
        common), plus what the control's float64 evaluation noise can do.
    precision : str
        ``"float64"`` or ``"arbNNN"`` (NNN bits of ball arithmetic).
    rtol : float
        The tolerance that was asked for.
    attempts : tuple of (str, float)
        Each precision tried and the relative error it reached (``inf`` if it could not
        produce a plan). A float64 plan that was not simulated because its own rounding was
        predicted to miss ``rtol`` (when a multiprecision plan follows) shows that
        prediction.
    method : str
        How the returned control was simulated: ``"exact"`` (a piecewise re-expansion on
        equal panels, integrated from its coefficients by
        :func:`hubbeam.simulate.simulate_piecewise`), ``"quadrature"`` (sampled by
        :func:`hubbeam.simulate.simulate` with two Gauss-Legendre rules) or ``"none"`` (not
        simulated: ``steer(..., verify=False)``; the errors are then NaN).
    """

    terminal_error: float
    absolute_error: float
    scale: float
    simulator_error: float
    precision: str
    rtol: float
    attempts: tuple[tuple[str, float], ...] = ()
    method: str = "quadrature"

    @property
    def passed(self) -> bool:
        """Whether ``terminal_error <= rtol``."""
        return self.terminal_error <= self.rtol


@dataclass(frozen=True)
class Timing:
    """Where a plan's time went [s].

    Attributes
    ----------
    synthesis : float
        Forming the control series, over every precision tried, the family's preparation
        included (:class:`hubbeam.Optimal`'s convex program).
    verification : float
        The independent simulations and the evaluation-noise estimate, over every attempt.
    total : float
        ``plan_time``: everything, argument checks and the choice of precision included.
    """

    synthesis: float
    verification: float
    total: float


@dataclass(frozen=True, eq=False)
class Maneuver(PhysicalOutputs):
    """A steering plan, in the spirit of scipy's ``OdeResult``: verified, unless planned
    with ``verify=False`` (then ``verification.method == "none"``).

    It satisfies the result contract of every planner (:class:`hubbeam.plan.Plan`). All
    functions of time take an array of times of any shape and are vectorized float64;
    outside ``[t0, t1]`` the control is 0 and the state is the free motion.

    Attributes
    ----------
    model : HubBeam
        The model the plan was made for.
    x0, x1 : ndarray
        Boundary states (normalized, the paper's order).
    t0, t1 : float
        The interval.
    trajectory : object
        The flat-output family used (``.name`` says which).
    verification : Verification
        The independent check (``method == "none"``: none was made).
    plan_time : float
        Seconds spent planning, including verification.
    timing : Timing
        ``plan_time`` split into synthesis and verification (every attempt counted).
    """

    model: HubBeam
    x0: np.ndarray
    x1: np.ndarray
    t0: float
    t1: float
    trajectory: object
    verification: Verification
    plan_time: float
    _control: ModalSeries = field(repr=False)
    _problem: Problem = field(repr=False)
    _precision: object = field(repr=False)
    timing: Timing | None = field(default=None, repr=False)

    @property
    def precision(self) -> str:
        """The working precision of the plan (``"float64"`` or ``"arbNNN"``)."""
        return self.verification.precision

    @property
    def report(self) -> object:
        """The family's own report where it has one (:class:`hubbeam.optimal.OptimalReport`).

        For an optimal plan: its peaks, energies and the worst residual over its band, each
        measured by the independent simulator on a grid denser than the optimizer's. None
        for the other families.
        """
        return getattr(self.trajectory, "report", None)

    def sensitivity(self, band: float = 0.10, points: int = 201, truth_modes: int = 60):
        """Residuals on the truth model with every frequency scaled by ``1 + e``, ``|e| <= band``.

        :func:`hubbeam.sensitivity.sensitivity` of this plan (the independent simulator).
        """
        from .sensitivity import sensitivity

        return sensitivity(self, band, points, truth_modes)

    @cached_property
    def worst_residual_energy(self) -> float:
        """Worst residual energy [J] over +-10% frequency errors on a 60-mode truth.

        The optimal family's own simulated report where it has one, otherwise
        :meth:`sensitivity` on 201 errors.
        """
        rep = self.report
        value = getattr(rep, "worst_residual_energy", None)
        if value is not None and getattr(rep, "band", None) == 0.10:
            return float(value)
        return self.sensitivity().worst_residual_energy

    @cached_property
    def nonlinear(self):
        """The consistent nonlinear check of this plan (:func:`hubbeam.nonlinear_check`).

        Computed on first access (``steer`` does not pay for it): the servo-driven tip
        vibration, the open-loop angle miss, the peak tip deflection relative to the length
        and the documented thresholds crossed. ``None`` for a model from modal data.
        """
        from .nonlinear import nonlinear_check

        return nonlinear_check(self)

    @property
    def duration(self) -> float:
        """``t1 - t0`` [s]."""
        return self.t1 - self.t0

    def control(self, t: object) -> np.ndarray:
        """The hub acceleration ``v(t) = theta''(t)`` [rad/s^2]; 0 outside ``[t0, t1]``.

        ``t`` may have any shape; so has the result (hubbeam.plan: one behaviour outside
        the interval for every plan).
        """
        return zero_outside(_first(self._control), self.t0, self.t1, t)

    __call__ = control

    def torque(self, t: object) -> np.ndarray:
        """Hub torque [N m] along the plan (needs the hub inertia); in chunks of time.

        The modes of the model (``HubBeam.torque(v, x)``, whose rigid inertia holds the
        quasi-static share of the modes above ``N``) and the dynamic share of those modes
        (:meth:`unmodelled_response`, docs/theory.md section 12.8): a plan whose ``v`` jumps
        at its ends (an optimal, near bang-bang plan) makes them ring, which the torque
        feels (``-rho b_j q_j''`` from mode ``j``).
        """
        return _in_chunks(self, "torque", t)

    def tip_deflection(self, t: object) -> np.ndarray:
        """Tip deflection ``w(l, t)`` [m] along the plan (needs mode shapes); in chunks.

        The modes of the model, the quasi-static share of the modes above ``N``
        (``HubBeam.tip_deflection(x, v)``, docs/theory.md section 12.6) and their dynamic
        share (:meth:`unmodelled_response`, section 12.8).
        """
        return _in_chunks(self, "tip_deflection", t)

    def root_moment(self, t: object) -> np.ndarray:
        """Root bending moment ``EI w_xx(0, t)`` [N m] (needs mode shapes); in chunks.

        The modes of the model, the quasi-static share of the modes above ``N``
        (``HubBeam.root_moment(x, v)``, docs/theory.md section 12.6) and their dynamic
        share (:meth:`unmodelled_response`, section 12.8): within 1e-7 of the converged
        value on the default slew for every ``N`` (:meth:`truncation_bound` says what is
        left for this plan).
        """
        return _in_chunks(self, "root_moment", t)

    @cached_property
    def _unmodelled(self):
        from .unmodelled import series_share

        if getattr(self.model, "beam", None) is None:
            return None, None
        return series_share(self.model, self._control)

    @property
    def unmodelled(self):
        """The dynamic share of the modes above ``N`` (``hubbeam.unmodelled.UnmodelledShare``).

        The free vibration that the jumps of ``v`` and its derivatives at ``t0`` and ``t1``
        set off in the modes above ``N``, and the smooth part of their response beyond the
        quasi-static term (docs/theory.md section 12.8). None for a model from modal data.
        """
        return self._unmodelled[0]

    def unmodelled_response(self, quantity: str, t: object) -> np.ndarray:
        """What the modes above ``N`` add to ``quantity`` beyond their quasi-static share.

        ``quantity``: ``"root_moment"`` [N m], ``"tip_deflection"`` [m] or ``"torque"``
        [N m]; ``t`` of any shape. :meth:`root_moment`, :meth:`tip_deflection` and
        :meth:`torque` include it; so do the exported samples (:mod:`hubbeam.export`).
        Zeros for a model from modal data.
        """
        from .unmodelled import _quantity

        q = _quantity(quantity)
        tt = val.finite_times("t", t)
        share, smooth = self._unmodelled
        if share is None:
            return np.zeros(tt.shape)
        flat = tt.ravel()
        out = np.empty(flat.size)
        for a in range(0, flat.size, _OUTPUT_CHUNK):
            part = flat[a : a + _OUTPUT_CHUNK]
            out[a : a + part.size] = share(q, part, smooth(part))
        return out.reshape(tt.shape)

    def truncation_bound(self, quantity: str) -> float:
        """What :meth:`root_moment`, :meth:`tip_deflection` or :meth:`torque` still misses
        (``quantity``: ``"root_moment"``, ``"tip_deflection"`` or ``"torque"``) [N m or m].

        The leading-order estimate of :meth:`hubbeam.unmodelled.UnmodelledShare.bound`:
        the transients of the modes left out and the next terms of the asymptotic series
        (docs/theory.md section 12.8). ``nan`` for a model from modal data.
        """
        share = self.unmodelled
        if share is None:
            return float("nan")
        return share.bound(quantity)

    @property
    def _zeta(self):
        """The model's damping ratios (None for an undamped model)."""
        z = getattr(self.model, "zeta", None)
        return z if z is not None and np.any(z != 0.0) else None

    @cached_property
    def _state_series(self) -> tuple[ModalSeries, bool]:
        return _in_backend(self._precision, self.trajectory, self._problem, "state")

    def state(self, t: object) -> np.ndarray:
        """Planned state, shape ``(n_states,) + t.shape``, from the flat parametrization.

        Outside ``[t0, t1]`` the free motion of (2.1): from ``x0`` before ``t0``, from ``x1``
        after ``t1`` (the plan reaches ``x1``; see :attr:`verification`).
        """
        tt = val.finite_times("t", t)
        flat = tt.ravel()
        out = np.empty((self.model.n_states, flat.size))
        before, after = flat < self.t0, flat > self.t1
        inside = ~(before | after)
        if np.any(inside):
            series, free = self._state_series
            s = flat[inside]
            x = series(s)
            if free:
                x = x + free_motion(self.model.omega, self._problem.x0, self.t0, s, self._zeta)
            x[0] += self.x0[0]  # the plan is made for the angle measured from theta(t0)
            out[:, inside] = x
        if np.any(before):
            out[:, before] = free_motion(
                self.model.omega, self.x0, self.t0, flat[before], self._zeta
            )
        if np.any(after):
            out[:, after] = free_motion(
                self.model.omega, self.x1, self.t1, flat[after], self._zeta
            )
        return out.reshape((self.model.n_states, *tt.shape))

    def flat_output(self, t: object, derivative: int = 0) -> np.ndarray:
        """The normalized flat output ``Y = y / c0`` (or its ``derivative``-th derivative).

        ``Y = theta + sum_j chat_j xi_j`` with ``chat_j = c_j / c0`` (see
        :func:`hubbeam.flat.flat_coefficients`); evaluated in float64, so for many modes
        the high derivatives may overflow. Only inside ``[t0, t1]``.
        """
        k = val.count("derivative", derivative, minimum=0, maximum=self._problem.n_modes * 4 + 4)
        tt = val.finite_times("t", t)
        span = self.t1 - self.t0
        if np.any(tt < self.t0 - 1e-12 * span) or np.any(tt > self.t1 + 1e-12 * span):
            raise ValueError(f"t must lie in [t0, t1] = [{self.t0}, {self.t1}]")
        be = Float64Backend(self.trajectory.degree(self._problem.n_modes))
        series, free = self.trajectory.flat_output(be, self._problem, k)
        y = series(tt)[0]
        if free:
            y = y + _free_flat(self._problem, tt, k)
        return y + self.x0[0] if k == 0 else y

    @cached_property
    def _quadrature(self) -> tuple[np.ndarray, np.ndarray]:
        return _fine_rule(self.model, self.t0, self.t1, self.trajectory.degree(self.model.n_modes))

    @cached_property
    def peak_control(self) -> float:
        """``max |v(t)|`` on ``[t0, t1]``, sampled densely [rad/s^2]."""
        nodes, _ = self._quadrature
        grid = np.concatenate([[self.t0], nodes, [self.t1]])
        control = _first(self._control)
        return _refined_peak(lambda t: np.abs(control(t)), grid)

    def _peak_of(self, f) -> float:
        """Peak of ``|f|``: 8 samples a period of the fastest mode (and of the polynomial's
        own wiggles), then local zooms at the highest local maxima."""
        cycles = float(np.max(self.model.omega)) * (self.t1 - self.t0) / (2 * np.pi)
        degree = self.trajectory.degree(self.model.n_modes)
        n = int(min(max(2001, 8 * cycles, 10 * degree), 400_000))
        grid = np.linspace(self.t0, self.t1, n)
        return _refined_peak(lambda t: np.abs(f(t)), grid)

    @cached_property
    def peak_torque(self) -> float:
        """``max |tau(t)|`` [N m] (needs the hub inertia)."""
        return self._peak_of(self.torque)

    @cached_property
    def peak_root_moment(self) -> float:
        """``max |EI w_xx(0, t)|`` [N m] along the plan (needs mode shapes)."""
        return self._peak_of(self.root_moment)

    @cached_property
    def peak_tip_deflection(self) -> float:
        """``max |w(l, t)|`` [m] along the plan (needs mode shapes)."""
        return self._peak_of(self.tip_deflection)

    def sample(self, rate: float, hold: str = "zoh", **kwargs):
        """The plan at a fixed rate for a drive: :func:`hubbeam.export.sample`."""
        from .export import sample

        return sample(self, rate, hold, **kwargs)

    @cached_property
    def control_energy(self) -> float:
        """``int_{t0}^{t1} v(t)^2 dt`` [rad^2/s^3]."""
        nodes, weights = self._quadrature
        return float(weights @ _first(self._control)(nodes) ** 2)


#: Times per chunk of the physical outputs: the state of one chunk (``n_states`` rows)
#: stays small however many times are asked for.
_OUTPUT_CHUNK = 16384


def _in_chunks(plan, quantity: str, t: object) -> np.ndarray:
    """:func:`hubbeam.plan.physical` over chunks of the (flattened) times."""
    from .plan import physical

    tt = val.finite_times("t", t)
    flat = tt.ravel()
    extra = plan.unmodelled is not None  # torque, tip deflection and root moment alike
    out = np.empty(flat.size)
    for a in range(0, flat.size, _OUTPUT_CHUNK):
        part = flat[a : a + _OUTPUT_CHUNK]
        out[a : a + part.size] = physical(plan, quantity, part)
        if extra:  # the dynamic share of the modes above N (docs/theory.md section 12.8)
            share, smooth = plan._unmodelled
            out[a : a + part.size] += share(quantity, part, smooth(part))
    return out.reshape(tt.shape)


def _refined_peak(f, grid: np.ndarray) -> float:
    """``max f`` on the span of ``grid`` (:func:`hubbeam.numerics.peak_abs`; ``f >= 0``)."""
    return peak_abs(f, grid)


def _free_flat(problem: Problem, t: np.ndarray, k: int) -> np.ndarray:
    """k-th derivative of the flat output of the free motion from ``x0``."""
    from .flat import flat_coefficients

    chat = flat_coefficients(problem.omega, problem.b, problem.zeta)
    x0, w = problem.x0, problem.omega
    dt = t - problem.t0
    rigid = {0: x0[0] + x0[1] * dt, 1: np.full_like(dt, x0[1])}.get(k, np.zeros_like(dt))
    if problem.damped:  # docs/theory.md section 12.4
        zeta = np.asarray(problem.zeta, dtype=float)
        if k == 0:
            rigid = rigid - float(np.sum(2.0 * zeta / w)) * x0[1]
        lam = problem.exponents
        z = x0[2::2] - 1j * (x0[3::2] + zeta * x0[2::2]) / np.sqrt(1.0 - zeta * zeta)
        with np.errstate(over="ignore", invalid="ignore"):
            modal = ((chat * z * lam**k)[:, None] * np.exp(np.outer(lam, dt))).real
        return rigid + modal.sum(axis=0)
    z = x0[2::2] - 1j * x0[3::2]
    with np.errstate(over="ignore", invalid="ignore"):
        modal = ((chat * z * (1j * w) ** k)[:, None] * np.exp(1j * np.outer(w, dt))).real
    return rigid + modal.sum(axis=0)


def _fine_rule(model: HubBeam, t0: float, t1: float, degree: int):
    """Composite Gauss-Legendre rule resolving both the polynomial degree and the modes."""
    span = t1 - t0
    cycles = float(np.max(model.omega)) * span / (2 * np.pi)
    panels = int(min(max(4, degree // 8, 2 * cycles), 200_000))
    nodes, weights = gauss_legendre(np.linspace(t0, t1, panels + 1), 16)
    return nodes.ravel(), weights.ravel()


def _in_backend(precision, family, problem: Problem, method: str):
    """``family.<method>(backend, problem)`` in the backend of ``precision``."""
    be = make_backend(precision, family.degree(problem.n_modes))
    if isinstance(be, ArbBackend):
        with be:
            return getattr(family, method)(be, problem)
    return getattr(family, method)(be, problem)


def _norm(x: np.ndarray) -> float:
    """2-norm without overflow for entries up to the float64 limit."""
    big = float(np.max(np.abs(x))) if x.size else 0.0
    if big == 0.0 or not np.isfinite(big):
        return big
    return big * float(np.linalg.norm(x / big))


#: Uniform times at which the control's float64 evaluation noise is measured (its RMS to
#: about 6%; the margin taken is 2x). Not ``2^k + 1``: at those times ``x = 2 tau - 1`` is a
#: dyadic fraction, where the Chebyshev evaluation is unusually accurate (4x below its RMS
#: elsewhere, measured) and the noise would be underestimated.
NOISE_SAMPLES = 130
#: Gauss-Legendre nodes per panel of the verifying simulation; its embedded coarse rule has
#: ``3/4`` as many (36), on the same panels and at other nodes.
VERIFY_NODES = 48
#: Nodes (panels times 48) above which a float64 plan that another precision may replace is
#: checked with the fine rule alone first, the coarse rule run only if it is not refused:
#: below, the second call's fixed cost outweighs what a refusal saves.
EARLY_SPLIT_NODES = 8192
#: Half the phase (radians) the verifying panels sweep of the integrand's fastest part. The
#: coarse 36-node rule integrates ``e^{i a x}`` on ``[-1, 1]`` to below 1e-13 for ``a`` up to
#: about 38 (the 48-node rule up to 58); at 28 both are at rounding, so their difference is
#: the quadrature error only where the control is not resolved.
VERIFY_HALF_SWING = 28.0


def _verify_panels(model: HubBeam, series: ModalSeries, span: float) -> int:
    """Panels of the verifying simulation: enough for the integrand's fastest part.

    The integrand ``e^{-i w_k (t1 - s)} v(s)`` of the fastest mode oscillates at ``w_max``
    plus the fastest oscillating part of the control (its decay counted as a rate), and a
    polynomial part of degree ``d`` adds, on the end panels of width ``h``, the phase
    ``d arccos(1 - 2 h / T) ~ 2 d sqrt(h / T)``; each panel sweeps at most
    ``2 VERIFY_HALF_SWING`` of either, so ``(d / VERIFY_HALF_SWING)^2`` panels at least. An
    end panel where both reach that sweeps at most ``4 VERIFY_HALF_SWING = 112`` rad, within
    the 48-node rule's reach (about 116 rad at 1e-13) though beyond the 36-node rule's: the
    difference of the two is then pessimistic, never low.

    Raises
    ------
    ValueError
        If that needs more than the simulator's ``MAX_PANELS``.
    """
    from .simulate import MAX_PANELS

    rate = float(np.max(model.omega))
    decay = getattr(model, "zeta", None)
    if decay is not None:
        rate += float(np.max(decay * model.omega))
    if series.modal is not None and series.modal.shape[1]:
        rate += float(np.max(np.abs(series.omega)))
        if series.decay is not None:
            rate += float(np.max(series.decay))
    degree = series.rigid.shape[0] - 1
    a = VERIFY_HALF_SWING
    wanted = max(2.0, rate * span / (2.0 * a), (degree / a) ** 2)
    if not wanted <= MAX_PANELS:
        raise ValueError(
            f"verifying this plan needs {wanted:.3g} panels (more than {MAX_PANELS}): the "
            "fastest mode times the duration is too large; use fewer modes or a shorter "
            "maneuver"
        )
    return math.ceil(wanted)


def _verify(model, series: ModalSeries, x0, x1, t0, t1, tolerance: float, early: bool = False):
    """Simulate the plan; ``(error, simulator_error, noise, method)``.

    A control that is a re-expansion on equal panels is integrated exactly from its
    coefficients (:func:`_verify_exact`, ``method = "exact"``) where that applies.
    Otherwise (``method = "quadrature"``) the independent simulator
    (:func:`hubbeam.simulate.simulate`, which shares no code with the flat-output formulas)
    integrates the control with a 48-node Gauss-Legendre rule on
    panels that resolve the integrand (:func:`_verify_panels`) and, on the same panels, with
    its embedded 36-node rule: no node in common. ``error`` is the distance of the 48-node
    ``x(t1)`` to ``x1``; ``simulator_error`` is the distance between the two terminal states
    (the coarse rule's error, hence a pessimistic one for the fine rule; it also covers
    what either node set sees of the control's float64 noise), plus :func:`_noise_effect`
    once the plan passes. Panels are refined (4x, twice at most) while that distance
    exceeds ``0.1 tolerance``. ``tolerance`` is the absolute error allowed on ``x(t1)``.

    ``early``: when another precision would follow, a plan that misses ``x1`` by more than
    ``10 tolerance`` is refused at once (a refusal costs at most a slower plan, never a
    wrong one): ``(error, 0, 0, method)``. For a large simulation the fine rule then runs alone
    first and the coarse one (the same 36-node rule on the same panels) only after it, so
    that a refusal costs 48 nodes a panel instead of 84.
    """
    from .simulate import MAX_PANELS, simulate

    control = _first(series)
    floor = 1e-13 * max(float(np.max(np.abs(x0))), 1.0)  # rounding: more panels cannot help
    exact = _verify_exact(model, series, control, x0, x1, t1 - t0, tolerance, floor, early)
    if exact is not None:
        return exact
    panels = _verify_panels(model, series, t1 - t0)
    for _ in range(3):
        # a large check that another precision may replace runs the fine rule alone first:
        # a doomed plan then costs 48 nodes a panel, not 84
        split = early and panels * VERIFY_NODES > EARLY_SPLIT_NODES
        sim = simulate(
            model,
            control,
            x0,
            (t0, t1),
            panels=panels,
            nodes_per_panel=VERIFY_NODES,
            error_estimate=not split,
        )
        err = _norm(sim.x_final - x1)
        if early and err > 10.0 * tolerance:
            return err, 0.0, 0.0, "quadrature"
        if split:  # the embedded rule: 36 nodes on the same panels
            coarse = simulate(
                model,
                control,
                x0,
                (t0, t1),
                panels=panels,
                nodes_per_panel=(3 * VERIFY_NODES) // 4,
                error_estimate=False,
            )
            spread = _norm(coarse.x_final - sim.x_final)
        else:
            spread = sim.error_estimate
        if not spread > max(0.1 * tolerance, floor) or sim.panels >= MAX_PANELS // 4:
            break
        panels = 4 * sim.panels
    noise = 0.0
    if err + spread <= tolerance:
        noise = _noise_effect(model, series, t1 - t0)
    return err, spread + noise, noise, "quadrature"


def _verify_exact(model, series, control, x0, x1, span, tolerance: float, floor: float, early):
    """:func:`_verify` for a piecewise re-expansion on equal panels: integrated exactly
    from its coefficients (:func:`hubbeam.simulate.simulate_piecewise`), no sampling. None
    where that does not apply (another control, or one it refuses:
    :func:`hubbeam.simulate.piecewise_obstacle`) or
    its own error estimate exceeds ``max(0.1 tolerance, floor)``: the quadrature then
    decides."""
    from .simulate import piecewise_obstacle, simulate_piecewise

    half = getattr(control, "half", None)
    if half is None or not np.all(half == half[0]):
        return None
    if piecewise_obstacle(model, control) is not None or not _evaluator_agrees(control):
        return None
    sim = simulate_piecewise(model, control, x0)
    err = _norm(sim.x_final - x1)
    if early and err > 10.0 * tolerance:
        return err, 0.0, 0.0, "exact"
    spread = sim.error_estimate
    if not spread <= max(0.1 * tolerance, floor):
        return None
    noise = 0.0
    if err + spread <= tolerance:
        noise = _noise_effect(model, series, span)
    return err, spread + noise, noise, "exact"


def _evaluator_agrees(control) -> bool:
    """Whether the re-expansion's evaluator (what :meth:`Maneuver.control` returns) gives,
    at one time inside every panel (a quarter width off the centre, alternately left and
    right), its panel's own series summed directly (``numpy``'s Chebyshev basis): to within
    ``8 (m + 1) eps sum_k |c_pk|``. The exact integration reads the coefficients, not the
    evaluator; this ties the two, panel by panel."""
    mid, half, coef = control.mid, control.half, control.coef
    side = np.where(np.arange(mid.size) % 2 == 0, -0.5, 0.5)
    t = mid + side * half
    u = (t - mid) / half
    ref = np.sum(np.polynomial.chebyshev.chebvander(u, coef.shape[1] - 1) * coef, axis=1)
    room = 8.0 * coef.shape[1] * np.finfo(float).eps * np.sum(np.abs(coef), axis=1)
    return bool(np.all(np.abs(control(t) - ref) <= room + np.finfo(float).tiny))


#: A float64 plan whose predicted error (:func:`_predicted_effect`) exceeds this many times
#: the tolerance is not verified when a multiprecision plan would follow: measured on the
#: plans of benchmarks/bench_speed.py, the verified error is 0.07 to 4.2 times the
#: prediction, so 2 skips the plans that fail there (unit beam, T = 1, N = 26-29 and from
#: 31) and some that would pass (N = 30: 4.9e-10 against a prediction of 2.5e-9), at the
#: cost of a slower plan, never a wrong one. Should no multiprecision plan form, the
#: skipped one is verified after all.
SKIP_FACTOR = 2.0


def _predicted_effect(model: HubBeam, series: ModalSeries, T: float) -> float:
    """What the float64 synthesis's own rounding is predicted to do to ``x(t1)``.

    ``conversion_rounding`` (the rounding of the Bernstein-to-Chebyshev conversion, which
    dominates the error of float64 plans: :meth:`hubbeam.precision.Float64Backend.
    conversion_rounding`) moves ``v`` by about that much; over ``T`` that moves the
    rates by ``T`` times it and the angle by ``T^2`` times it, through ``b`` as in
    :func:`_noise_effect`. 0 where the series carries no estimate.
    """
    if series.conversion_rounding is None:
        return 0.0
    return T * _gain(model, T) * float(series.conversion_rounding)


def _gain(model: HubBeam, T: float) -> float:
    """``max(1, T) sqrt(1 + |b|^2)``: how a disturbance of ``v`` over ``T``, times ``T``,
    bounds the change of ``x(t1)`` (the rates by ``T``, the angle by ``T^2``, through ``b``)."""
    return max(1.0, T) * math.sqrt(1.0 + float(np.sum(np.asarray(model.b) ** 2)))


def _relative(err: float, sim_err: float, scale: float) -> float:
    """The verified bound relative to the data: the simulator's own error counts against
    the plan; ``inf`` where the simulation did not give a finite one."""
    bound = err + sim_err
    return bound / scale if np.isfinite(bound) else float("inf")


def _tried(attempts: list, predicted_at: int | None) -> str:
    """``"float64: 2.5e-09 (predicted, not simulated), arb448: 3.1e-12"``."""
    return ", ".join(
        f"{p}: {e:.1e}" + (" (predicted, not simulated)" if i == predicted_at else "")
        for i, (p, e) in enumerate(attempts)
    )


def _noise_effect(model: HubBeam, series: ModalSeries, T: float) -> float:
    """What the float64 evaluation noise of the control can do to ``x(t1)`` (absolute).

    The noise (RMS, :meth:`ModalSeries.rounding_noise`, or that of the piecewise
    re-expansion where the plan's control is one: :func:`_first`) enters (2.1) through
    ``b``; over ``T`` it moves the rates by at most ``T |noise|`` and the angle by
    ``T^2 |noise|``. A quadrature on other nodes sees other samples of it: twice the RMS
    effect is the margin.
    """
    fast = getattr(series, "piecewise", None)
    source = series if fast is None else fast
    return 2.0 * T * _gain(model, T) * source.rounding_noise(NOISE_SAMPLES)


def predicted_plan_seconds(n_modes: int, omega_max: float = 0.0, duration: float = 0.0) -> float:
    """A rough prediction of the time :func:`steer` needs [s].

    ``32 s (N / 100)^2.8`` for the plan, fitted to rest-to-rest plans on a 2-core machine
    (N = 100: 32 s, N = 200: 219 s), plus ``3e-7 s N omega_max T`` for its verification,
    whose panels follow the fastest mode over the duration ``T`` (a 1e6 s slew of the lab
    arm would take hours). A vibrating start costs more, a fast machine less. It exists to
    refuse, before any work, a request that would run for hours.
    """
    n = max(int(n_modes), 1)
    cycles = n * max(float(omega_max), 0.0) * max(float(duration), 0.0)
    return _COST_AT_100 * (n / 100.0) ** _COST_EXPONENT + _COST_PER_CYCLE * cycles


def _check_budget(budget: object, model: HubBeam, duration: float) -> None:
    if budget is None:
        return
    b = val.positive_float("budget", budget)
    n, w = model.n_modes, float(np.max(model.omega))
    cost = predicted_plan_seconds(n, w, duration)
    if cost > b:
        raise ValueError(
            f"planning {n} modes over {duration:g} s is predicted to take about {cost:.0f} s "
            f"(about {_COST_AT_100:g} s at N = 100, growing like N^{_COST_EXPONENT:g}, plus the "
            "verification, which grows with the duration times the fastest frequency), more "
            f"than budget={b:g} s: use fewer modes or a shorter maneuver, or raise the budget "
            "(budget=None, or hubbeam --max-seconds) to run it anyway"
        )


def _check_rtol(rtol: object) -> float:
    r = val.real_float("rtol", rtol)
    if not 0.0 < r < 1.0:
        raise ValueError(f"rtol must lie in (0, 1), got {rtol!r}")
    return r


def _precisions(precision: object, n_modes: int, degree: int) -> list:
    """The working precisions to try, in order (``"float64"`` or a number of bits)."""
    p = parse_precision(precision)
    if p.mode == "float64":
        return ["float64"]
    if p.mode == "bits":
        return [p.bits]
    bits = bit_schedule(2 * degree + 192)
    if p.mode == "auto" and n_modes <= FLOAT64_MAX_MODES:
        return ["float64", *bits]
    return bits


def steer(
    model: HubBeam,
    x0: object,
    x1: object,
    t0: float,
    t1: float,
    *,
    rtol: float = 1e-9,
    precision: object = "auto",
    trajectory: object = None,
    budget: float | None = DEFAULT_BUDGET,
    verify: bool = True,
) -> Maneuver:
    """Plan and verify the control that steers (2.1) from ``x0`` at ``t0`` to ``x1`` at ``t1``.

    Parameters
    ----------
    model : HubBeam
        The linear model (2.1).
    x0, x1 : array_like
        Start and target states, length ``model.n_states``, in the paper's order
        ``(theta, theta', omega_1 q_1, q_1', ...)``; build them with ``model.state(...)``.
    t0, t1 : float
        Start and end times, ``t1 > t0``.
    rtol : float, optional
        Required terminal accuracy, relative to ``max(|x0|, |x1|)`` with the start angle
        taken off both states, verified by an independent simulation. In ``(0, 1)``;
        default 1e-9.
    precision : {"auto", "float64", "exact"} or int, optional
        Working precision of the plan, in the vocabulary of :mod:`hubbeam.policy`:
        ``"auto"`` tries float64 and then ball arithmetic with more and more bits until the
        verified error meets ``rtol``; ``"exact"`` skips float64; an int (or ``"arbNNN"``)
        forces that many bits. The returned functions always evaluate in float64.
    trajectory : object, optional
        A flat-output family (:class:`~hubbeam.trajectory.MinimalPolynomial`,
        :class:`~hubbeam.trajectory.FreeMotionBlend` or your own). Default: the paper's
        minimal polynomial for rest-to-rest data, the free-motion blend otherwise.
    budget : float or None, optional
        Refuse at once (``ValueError``) a plan whose predicted time
        (:func:`predicted_plan_seconds`) exceeds this many seconds; default
        :data:`DEFAULT_BUDGET` (600 s, reached near N = 290). ``None``: no limit.
    verify : bool, optional
        Verify the plan by the independent simulation (default True). ``False`` returns the
        plan unverified, for a quick search over many plans: the precision is then chosen by
        the float64 synthesis's predicted rounding alone, ``verification.method`` is
        ``"none"``, its errors are NaN and ``verification.passed`` is False; such a plan
        cannot be written as a record. Plan the chosen one again with ``verify=True``.

    Returns
    -------
    Maneuver

    Raises
    ------
    ValueError
        For bad arguments (wrong state lengths, non-finite values, ``t1 <= t0``, ``rtol``
        outside (0, 1)); the message names the argument.
    PrecisionError
        If no precision reaches ``rtol``; the message says what was reached and what to
        change.
    """
    start = time.perf_counter()
    val.hub_beam(model)
    xa = model.check_state(x0, "x0").copy()
    xb = model.check_state(x1, "x1").copy()
    xa.setflags(write=False)
    xb.setflags(write=False)
    ta = val.real_float("t0", t0)
    tb = val.real_float("t1", t1)
    val.plan_duration(model.omega, ta, tb)
    rtol = _check_rtol(rtol)
    _check_budget(budget, model, tb - ta)
    verify = val.flag("verify", verify)
    # (2.1) does not see the absolute angle: plan and verify from theta(t0) = 0, so that
    # neither the arithmetic nor the tolerance depends on how far the hub has turned before.
    pa, pb = xa.copy(), xb.copy()
    pa[0], pb[0] = 0.0, xb[0] - xa[0]
    if not np.isfinite(pb[0]):
        raise ValueError("x1[0] - x0[0] (the hub angle to travel) is not finite")
    # before any family is prepared: Optimal's convex program would meet the overflow first
    scale = max(_norm(pa), _norm(pb))
    val.data_scale(scale)
    scale = max(scale, np.finfo(float).tiny)
    problem = Problem(model.omega, model.b, pa, pb, ta, tb, getattr(model, "zeta", None))
    family = default_family(problem) if trajectory is None else trajectory
    check_family(family)
    tick = time.perf_counter()
    family = prepare(family, model, problem)  # Optimal's convex program: part of synthesis
    preparation = time.perf_counter() - tick
    degree = family.degree(problem.n_modes)

    attempts: list[tuple[str, float]] = []
    best = None
    skipped = None  # a float64 plan not simulated (its predicted error), kept as a last resort
    synthesis, verifying = preparation, 0.0
    schedule = _precisions(precision, problem.n_modes, degree)
    for prec in schedule:
        label = "float64" if prec == "float64" else f"arb{prec}"
        tick = time.perf_counter()
        try:
            series = _in_backend(prec, family, problem, "control")
        except InsufficientPrecision:
            attempts.append((label, float("inf")))
            synthesis += time.perf_counter() - tick
            continue
        tock = time.perf_counter()
        synthesis += tock - tick
        early = prec == "float64" and len(schedule) > 1
        predicted = _predicted_effect(model, series, tb - ta) if early else 0.0
        if predicted > (SKIP_FACTOR if verify else 1.0) * rtol * scale:
            attempts.append((label, predicted / scale))  # not simulated: its prediction
            skipped = (prec, label, series, len(attempts) - 1)
            continue
        if not verify:  # the first plan formed (and predicted to meet rtol) is returned
            attempts.append((label, predicted / scale if early else float("nan")))
            best = (float("nan"), float("nan"), prec, label, series, float("nan"), 0.0, "none")
            break
        err, sim_err, noise, method = _verify(model, series, pa, pb, ta, tb, rtol * scale, early)
        verifying += time.perf_counter() - tock
        rel = _relative(err, sim_err, scale)
        attempts.append((label, rel))
        if best is None or rel < best[0]:
            best = (rel, err, prec, label, series, sim_err, noise, method)
        if rel <= rtol:
            break
        previous = [e for p, e in attempts[:-1] if p != "float64" and np.isfinite(e)]
        if prec != "float64" and previous and rel > 0.5 * min(previous):
            break  # more bits no longer help: the limit is elsewhere (simulator, float64 output)
    if best is None and skipped is not None and not verify:
        raise PrecisionError(
            f"no plan is predicted to meet rtol={rtol:.1e} (tried "
            f"{_tried(attempts, skipped[3])}) and verify=False leaves the prediction "
            "unchecked: plan with verify=True, which simulates the float64 plan",
            float(attempts[skipped[3]][1]),
            rtol,
        )
    if best is None and skipped is not None:  # no multiprecision plan formed: verify it
        prec, label, series, at = skipped
        tock = time.perf_counter()
        err, sim_err, noise, method = _verify(model, series, pa, pb, ta, tb, rtol * scale)
        verifying += time.perf_counter() - tock
        rel = _relative(err, sim_err, scale)
        attempts[at] = (label, rel)
        skipped = None
        best = (rel, err, prec, label, series, sim_err, noise, method)
    predicted_at = None if skipped is None else skipped[3]
    if best is None:
        tried = ", ".join(p for p, _ in attempts)
        need = bit_schedule(2 * degree + 192)[0]
        if parse_precision(precision).mode == "bits":
            msg = (
                f"no plan could be formed at {tried} (precision={precision!r} forces that many "
                f"bits); a plan of {problem.n_modes} modes needs about {need} bits: use "
                f"precision='auto' or at least {need} bits"
            )
        else:
            msg = (
                f"no plan could be formed within {MAX_BITS} bits for {problem.n_modes} modes "
                f"(tried {tried}); use fewer modes"
            )
        raise PrecisionError(msg, None, rtol)
    rel, err, prec, label, series, sim_err, noise, method = best
    if verify and not rel <= rtol:
        hint = ""
        if noise > 0.25 * rtol * scale:
            hint += (
                f" The float64 evaluation noise of the control alone can move x(t1) by "
                f"{noise / scale:.1e} (relative): the control cancels between large parts, "
                "which more bits in the plan cannot fix."
            )
        if abs(ta) > 1e6 * (tb - ta):
            hint += (
                f" The start time t0={ta:g} is large against the duration: float64 resolves "
                "absolute times only to about 1e-16 |t0|; measure time from a nearer origin."
            )
        raise PrecisionError(
            f"the verified terminal error {rel:.2e} (relative, best at {label}) does not meet "
            f"rtol={rtol:.1e}; tried {_tried(attempts, predicted_at)}. "
            "Use fewer modes, a longer maneuver, or a looser rtol (the simulator that "
            f"verifies the plan is itself accurate to about {sim_err / scale:.0e}).{hint}",
            rel,
            rtol,
        )
    verification = Verification(
        terminal_error=rel,
        absolute_error=err,
        scale=scale,
        simulator_error=sim_err,
        precision=label,
        rtol=rtol,
        attempts=tuple(attempts),
        method=method,
    )
    elapsed = time.perf_counter() - start
    return Maneuver(
        model=model,
        x0=xa,
        x1=xb,
        t0=ta,
        t1=tb,
        trajectory=family,
        verification=verification,
        plan_time=elapsed,
        _control=series,
        _problem=problem,
        _precision=prec,
        timing=Timing(synthesis, verifying, elapsed),
    )


def _first(series: ModalSeries):
    """The control of a plan: the series' piecewise re-expansion where it has one
    (:attr:`ModalSeries.piecewise`), else its first column evaluated directly. The same
    function is verified (:func:`_verify`) and returned (:meth:`Maneuver.control`)."""
    fast = getattr(series, "piecewise", None)
    if fast is not None:
        return fast

    def control(t):
        return series(t)[0]

    return control


def rest_to_rest(
    model: HubBeam, angle: float, duration: float, t0: float = 0.0, **kwargs
) -> Maneuver:
    """Slew the hub by ``angle`` [rad] in ``duration`` [s], beam at rest at both ends.

    Starts from ``theta = 0`` at ``t0``. Keyword arguments go to :func:`steer`.
    """
    val.hub_beam(model)
    a = val.real_float("angle", angle)
    d = val.positive_float("duration", duration)
    ta = val.real_float("t0", t0)
    x0 = np.zeros(model.n_states)
    x1 = np.zeros(model.n_states)
    x1[0] = a
    return steer(model, x0, x1, ta, ta + d, **kwargs)
