"""Optimal members of Theorem 2's family: convex plans (docs/theory.md section 9).

Theorem 2 fixes only the boundary derivatives ``0..2N+1`` of the flat output. :class:`Optimal`
writes the flat output as

    Y = Y_a + s(tau) (Y_b - Y_a)

where ``Y_a``, ``Y_b`` are the flat outputs of the free motions through ``x0`` and ``x1``
(docs/theory.md section 7; ``Y = Theta s`` for rest-to-rest data) and ``s`` is a Bernstein
polynomial whose first and last ``m = 2N + 2 + smooth`` control points are exactly 0 and 1.
Every value of the interior control points gives a flat output with the required boundary
derivatives, hence an exact steering control (and ``v, v', ..., v^(smooth-1)`` vanish at both
ends). The interior points are the variables of a convex program. (:class:`OptimalPlan` can
also add a polynomial ``p`` with zero end points; the optimizer does not use it: for general
data it cancels against ``s`` and the plans lose accuracy in float64.)

Everything an engineer measures is affine in those points: ``v`` on a time grid, the planned
modal state (hence the hub torque, the root moment, the tip deflection on the truth model)
and each truth mode's residual at any frequency. :func:`Optimal.prepare` builds these linear
maps numerically (float64 Bernstein arithmetic of :mod:`hubbeam.flat` applied to unit
vectors), optimizes in an orthonormalized basis (an SVD of the control's columns; the
Bernstein basis itself is far too ill-conditioned to hand to a solver), maps the solution
back to Bernstein points, and returns an :class:`OptimalPlan`: a concrete family that
:func:`hubbeam.steer` evaluates in float64 or ball arithmetic and verifies like any other.

Limits (``max_acceleration``, ``max_torque``, ``max_root_moment``, ``max_tip_deflection``)
are imposed on a time grid; the plan is then re-checked densely with the independent
simulator on the truth model and, if a limit is exceeded anywhere, re-solved with the
limit tightened by the measured excess and a finer grid, until the dense check passes. A
plan that breaks a limit is never returned (an :class:`InfeasibleError` is raised).

Damped models (modal damping ratios ``zeta_j``) are planned the same way: the columns use
the damped operators and exponents ``lambda_j`` of :mod:`hubbeam.flat`, the truth keeps the
beam's damping (the band scales the frequencies and keeps the ratios), and residuals are
taken through the damped kernel (:func:`_damped_residual_maps`; docs/optimal.md, "Damping").

cvxpy (with its Clarabel solver) is imported only inside :meth:`Optimal.prepare`.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import ClassVar

import numpy as np

from . import _validate as val
from . import bernstein as bz
from . import flat
from .model import HubBeam
from .precision import Float64Backend
from .trajectory import (
    BlendFamily,
    Problem,
    _mode_weights,
    blend_parts,
)

__all__ = [
    "LIMITS",
    "OBJECTIVES",
    "InfeasibleError",
    "Optimal",
    "OptimalPlan",
    "OptimalReport",
]

#: What :class:`Optimal` can minimize.
OBJECTIVES = ("peak", "energy", "torque", "root_moment", "residual")
#: The peak limits, with the quantity each bounds.
LIMITS = {
    "max_acceleration": "acceleration",
    "max_torque": "torque",
    "max_root_moment": "root_moment",
    "max_tip_deflection": "tip_deflection",
}
#: Free interior Bernstein points of ``s`` when ``degree`` is not given.
DEFAULT_FREE = 160
#: The same for ``objective="energy"`` (measured, lab arm N = 10, 2 s: int v^2 = 4.29 with
#: 160 free points, 4.11 with 240; the Gramian's minimum over all controls is 3.70).
DEFAULT_FREE_ENERGY = 240
#: Refinements of a limit after the dense check before giving up.
MAX_REFINEMENTS = 4
#: A limit counts as met when the dense peak is below ``limit * (1 - LIMIT_MARGIN)``.
LIMIT_MARGIN = 1e-7

#: Singular values of the control columns kept, relative to the largest (below it the
#: float64 columns are rounding noise; measured: 1e-11 lets the solver exploit that noise).
SVD_CUTOFF = 1e-9

_SOLVER_OPTIONS: dict = {}
#: Weight of the normalized ``int v^2`` added to least-peak objectives to pick one optimum.
TIE_BREAK = 1e-4
#: Least worst residual the residual objective aims for, relative to its rows' unit (an
#: energy 1e-20 of it): below, the residual is rounding noise.
RESIDUAL_FLOOR = 1e-10
_SOLVER_OK = ("optimal", "optimal_inaccurate")


class InfeasibleError(ValueError):
    """No member of the family meets the request; ``limits`` names the binding limits.

    Attributes
    ----------
    limits : tuple of str
        The parameters (``"max_torque"``, ``"max_residual_energy"``, ...) that cannot be met.
    least : dict
        For each binding limit alone, the least value the family reaches (same units), when
        it could be computed.
    """

    def __init__(self, message: str, limits: tuple[str, ...] = (), least: dict | None = None):
        super().__init__(message)
        self.limits = tuple(limits)
        self.least = dict(least or {})


# -- the public family ---------------------------------------------------------------------


@dataclass(frozen=True, init=False)
class Optimal:
    """The member of Theorem 2's family that is best for a convex criterion.

    Parameters
    ----------
    objective : {"peak", "energy", "torque", "root_moment", "residual"}
        Minimize ``max |v|``, ``int v^2 dt``, ``max |tau|`` on the truth model,
        ``max |EI w_xx(0)|`` on the truth model, or the worst residual energy over the
        band. Default ``"peak"``.
    robust : float, optional
        Relative frequency error of the truth model, in (0, 1): every truth frequency scaled
        by ``1 + e``, ``|e| <= robust``, couplings kept. It is imposed through
        ``max_residual_energy`` or the ``"residual"`` objective; with neither, the band only
        sets the range of the plan's :attr:`OptimalPlan.report`. Default: nominal only.
    max_residual_energy : float, optional
        Bound [J] on the residual vibration energy left on the truth model (over the band, or
        nominal without ``robust``), imposed on a grid of frequency errors; the simulator's
        worst case on a twice denser grid is in :attr:`OptimalPlan.report`.
    smooth : int
        ``v`` and its first ``smooth - 1`` derivatives vanish at ``t0`` and ``t1`` (0 allows
        jumps). Default 2.
    max_acceleration, max_torque, max_root_moment, max_tip_deflection : float, optional
        Limits on ``max |v|`` [rad/s^2], ``max |tau|`` [N m], ``max |EI w_xx(0)|`` [N m] and
        ``max |w(l)|`` [m] along the whole maneuver on the truth model.
    truth_modes : int
        Modes of the truth model (of the same beam; a model from modal data is its own truth).
        Default 60.
    degree : int, optional
        Degree of the flat output's polynomial; default ``4N + 4 + 2 smooth`` plus
        :data:`DEFAULT_FREE` free interior points (:data:`DEFAULT_FREE_ENERGY` for the
        energy objective, a single cheap quadratic program that profits most from them).
    band_points : int
        Least number of frequency errors on which the band is imposed (more are used when the
        truth's low modes need them). Default 21.
    grid : int, optional
        Least number of time intervals on which peaks are imposed (default from the degree).
    """

    objective: str = "peak"
    robust: float | None = None
    max_residual_energy: float | None = None
    smooth: int = 2
    max_acceleration: float | None = None
    max_torque: float | None = None
    max_root_moment: float | None = None
    max_tip_deflection: float | None = None
    truth_modes: int = 60
    flat_degree: int | None = None
    band_points: int = 21
    grid: int | None = None

    def __init__(
        self,
        objective: str = "peak",
        robust: float | None = None,
        max_residual_energy: float | None = None,
        smooth: int = 2,
        max_acceleration: float | None = None,
        max_torque: float | None = None,
        max_root_moment: float | None = None,
        max_tip_deflection: float | None = None,
        truth_modes: int = 60,
        degree: int | None = None,
        *,
        band_points: int = 21,
        grid: int | None = None,
    ) -> None:
        if objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
        values = {
            "objective": objective,
            "robust": _opt_float("robust", robust, upper=1.0),
            "max_residual_energy": _opt_float("max_residual_energy", max_residual_energy),
            "smooth": _int("smooth", smooth, 0, 16),
            "max_acceleration": _opt_float("max_acceleration", max_acceleration),
            "max_torque": _opt_float("max_torque", max_torque),
            "max_root_moment": _opt_float("max_root_moment", max_root_moment),
            "max_tip_deflection": _opt_float("max_tip_deflection", max_tip_deflection),
            "truth_modes": _int("truth_modes", truth_modes, 1, 10_000),
            "flat_degree": None if degree is None else _int("degree", degree, 3, 4000),
            "band_points": _int("band_points", band_points, 2, 2001),
            "grid": None if grid is None else _int("grid", grid, 8, 10**6),
        }
        for key, value in values.items():
            object.__setattr__(self, key, value)

    # -- names ------------------------------------------------------------------------------
    _NAME_KEYS: ClassVar[tuple] = (
        ("objective", "objective"),
        ("robust", "robust"),
        ("max_residual_energy", "max_residual_energy"),
        ("smooth", "smooth"),
        ("max_acceleration", "max_acceleration"),
        ("max_torque", "max_torque"),
        ("max_root_moment", "max_root_moment"),
        ("max_tip_deflection", "max_tip_deflection"),
        ("truth_modes", "truth_modes"),
        ("degree", "flat_degree"),
        ("band_points", "band_points"),
        ("grid", "grid"),
    )
    _DEFAULTS: ClassVar[dict] = {
        "smooth": 2,
        "truth_modes": 60,
        "band_points": 21,
    }

    @property
    def name(self) -> str:
        """``optimal(objective=peak,robust=0.1,...)``: the options that differ from the defaults.

        :meth:`from_name` inverts it exactly (floats are written with ``repr``).
        """
        parts = []
        for key, attr in self._NAME_KEYS:
            value = getattr(self, attr)
            if key != "objective" and (value is None or value == self._DEFAULTS.get(key)):
                continue
            parts.append(f"{key}={value if isinstance(value, str | int) else repr(value)}")
        return f"optimal({','.join(parts)})"

    @classmethod
    def from_name(cls, name: str) -> Optimal:
        """The :class:`Optimal` whose :attr:`name` is ``name``.

        Raises
        ------
        ValueError
            If ``name`` is not of that form.
        """
        match = re.fullmatch(r"optimal\((.*)\)", str(name))
        if not match:
            raise ValueError(f"not an optimal family name: {name!r}")
        kwargs: dict = {}
        keys = {k for k, _ in cls._NAME_KEYS}
        for item in filter(None, match.group(1).split(",")):
            key, sep, text = item.partition("=")
            if not sep or key not in keys or key in kwargs:
                raise ValueError(f"bad option {item!r} in optimal family name {name!r}")
            if key == "objective":
                kwargs[key] = text
            elif key in ("smooth", "truth_modes", "degree", "band_points", "grid"):
                kwargs[key] = int(text)
            else:
                kwargs[key] = float(text)
        return cls(**kwargs)

    def replace(self, **changes) -> Optimal:
        """A copy with some options changed (``degree`` by that name)."""
        kwargs = {key: getattr(self, attr) for key, attr in self._NAME_KEYS}
        kwargs.update(changes)
        return Optimal(**kwargs)

    # -- the family contract ------------------------------------------------------------------
    def order(self, n_modes: int) -> int:
        """``m = 2N + 2 + smooth``: the control points fixed at each end."""
        return 2 * int(n_modes) + 2 + self.smooth

    def degree(self, n_modes: int) -> int:
        """Degree of the flat output's polynomial for ``n_modes`` modes."""
        m = self.order(n_modes)
        if self.flat_degree is None:
            free = DEFAULT_FREE_ENERGY if self.objective == "energy" else DEFAULT_FREE
            return 2 * m + free
        if self.flat_degree < 2 * m + 2:
            raise ValueError(
                f"degree must be at least {2 * m + 2} for {n_modes} modes and smooth="
                f"{self.smooth} (4N + 6 + 2 smooth), got {self.flat_degree}"
            )
        return self.flat_degree

    def _unprepared(self, *_args, **_kwargs):
        raise TypeError(
            "Optimal must be prepared for a model first (hubbeam.steer does it): "
            "use family.prepare(model, problem)"
        )

    control = state = flat_output = _unprepared

    def prepare(self, model: HubBeam, problem: Problem) -> OptimalPlan:
        """Solve the convex program for ``model`` and ``problem``; the concrete family.

        Raises
        ------
        InfeasibleError
            If no member meets the limits (the message names the binding one).
        ValueError
            If a limit or objective needs data the model lacks (hub inertia, mode shapes).
        """
        return _prepare(self, model, problem)


# -- the concrete family -------------------------------------------------------------------


@dataclass(frozen=True)
class OptimalReport:
    """What the plan measures about itself, by the independent simulator.

    Attributes
    ----------
    peak_control, control_energy : float
        ``max |v|`` (dense samples, refined) and ``int v^2 dt``.
    peaks : dict
        Dense peaks of the limited quantities on the truth model (``"torque"``, ...).
    band : float
        Half-width of the frequency band (0 for nominal).
    band_points : int
        Frequency errors on which the report's worst residual was measured (twice as dense
        as the optimizer's grid, minus one).
    worst_residual_energy : float
        Largest residual energy [J] over those errors (:func:`hubbeam.sensitivity.sensitivity`).
    nominal_residual_energy : float
        Residual energy on the nominal truth [J].
    predicted : float
        The optimizer's own value of the objective (its formulas, its grids).
    """

    peak_control: float
    control_energy: float
    peaks: dict
    band: float
    band_points: int
    worst_residual_energy: float
    nominal_residual_energy: float
    predicted: float


@dataclass(frozen=True, eq=False)
class OptimalPlan(BlendFamily):
    """A prepared :class:`Optimal`: ``Y = Y_a + s (Y_b - Y_a) + p`` with fixed control points.

    ``s`` has ``flat_degree`` control points (degree ``flat_degree - 1``): ``m`` zeros,
    ``s_interior``, ``m`` ones. ``p`` (``None`` for rest-to-rest data) has ``flat_degree + 1``:
    ``m`` zeros, ``p_interior``, ``m`` zeros. Both are exact in every backend (the ball
    backend converts the float64 points exactly), so the plan is exact for any values.
    """

    name: str
    optimal: Optimal
    flat_degree: int
    order: int
    s_interior: np.ndarray = field(repr=False)
    p_interior: np.ndarray | None = field(default=None, repr=False)
    predicted: float = float("nan")
    model: HubBeam | None = field(default=None, repr=False)
    problem: Problem | None = field(default=None, repr=False)
    band_grid: np.ndarray | None = field(default=None, repr=False)
    checked_peaks: dict = field(default_factory=dict, repr=False)

    def degree(self, n_modes: int) -> int:
        return self.flat_degree

    def s_points(self) -> np.ndarray:
        m = self.order
        return np.concatenate([np.zeros(m), self.s_interior, np.ones(m)])

    def p_points(self) -> np.ndarray | None:
        if self.p_interior is None:
            return None
        m = self.order
        return np.concatenate([np.zeros(m), self.p_interior, np.zeros(m)])

    def _parts(self, be, problem: Problem):
        pp = self.p_points()
        extra = None if pp is None else be.fit(be.bernstein(pp))
        return blend_parts(be, problem, be.bernstein(self.s_points()), extra)

    @cached_property
    def report(self) -> OptimalReport:
        """The plan's figures by the independent simulator (computed on first access).

        The worst residual is measured by :func:`hubbeam.sensitivity.sensitivity` on
        ``2 n - 1`` frequency errors where the optimizer used ``n``.
        """
        from .sensitivity import sensitivity

        if self.model is None or self.problem is None:
            raise ValueError("this plan was not made by Optimal.prepare: no model to report on")
        pr = self.problem
        plan = _PlanView.build(self, self.model, pr)
        n_opt = 1 if self.band_grid is None else int(self.band_grid.size)
        band = float(self.optimal.robust or 0.0)
        points = max(2 * n_opt - 1, 3) if band > 0 else 1
        sens = sensitivity(plan, band=band, points=points, truth_modes=self.optimal.truth_modes)
        nominal = sensitivity(plan, band=0.0, points=1, truth_modes=self.optimal.truth_modes)
        return OptimalReport(
            peak_control=plan.peak_control,
            control_energy=plan.control_energy,
            peaks=dict(self.checked_peaks),
            band=band,
            band_points=points,
            worst_residual_energy=sens.worst_residual_energy,
            nominal_residual_energy=float(nominal.residual_energy[0]),
            predicted=self.predicted,
        )


@dataclass(frozen=True, eq=False)
class _PlanView:
    """A plan-like view (``control``, ``t0``, ``t1``, ``model``, ``x0``, ``x1``) of a family."""

    model: HubBeam
    x0: np.ndarray
    x1: np.ndarray
    t0: float
    t1: float
    series: object
    degree: int

    @classmethod
    def build(cls, family, model: HubBeam, problem: Problem) -> _PlanView:
        from .steer import steer

        m = steer(model, problem.x0, problem.x1, problem.t0, problem.t1, trajectory=family)
        return cls(model, problem.x0, problem.x1, problem.t0, problem.t1, m, family.flat_degree)

    def control(self, t):
        return self.series.control(t)

    @property
    def peak_control(self) -> float:
        return float(self.series.peak_control)

    @property
    def control_energy(self) -> float:
        return float(self.series.control_energy)


# -- checks --------------------------------------------------------------------------------


def _opt_float(name: str, value, upper: float | None = None) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a positive number or None, got {value!r}")
    # real_float names the parameter of an integer beyond float64's range (10**400)
    v = val.real_float(name, value) if isinstance(value, int | np.integer) else float(value)
    if not (math.isfinite(v) and v > 0.0) or (upper is not None and not v < upper):
        rng = f"in (0, {upper:g})" if upper is not None else "positive and finite"
        raise ValueError(f"{name} must be {rng}, got {value!r}")
    return v


def _int(name: str, value, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if not lo <= v <= hi:
        raise ValueError(f"{name} must lie in [{lo}, {hi}], got {value!r}")
    return v


# -- the truth model -----------------------------------------------------------------------


def truth_model(model: HubBeam, truth_modes: int) -> HubBeam:
    """``HubBeam(model.beam, truth_modes)`` (at least the model's modes); the model itself
    when it comes from modal data."""
    if model.beam is None:
        return model
    return HubBeam(model.beam, max(int(truth_modes), model.n_modes))


def embed(x: np.ndarray, n_states: int) -> np.ndarray:
    """A model state padded with zeros (unmodelled modes at rest)."""
    out = np.zeros(n_states)
    out[: x.size] = x
    return out


# -- the linear maps -----------------------------------------------------------------------


def _fourier(a: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``int_0^1 e^{i a tau} P(tau) dtau`` for Bernstein polynomials ``P`` (rows), shape (a, rows).

    Gauss-Legendre for ``|a| <= 6 K + 30`` (enough nodes for the degree and the phase);
    above, the exact integration by parts ``sum_k (-1)^k (e^{ia} P^(k)(1) - P^(k)(0)) /
    (ia)^(k+1)`` with endpoint derivatives from forward differences of the control points
    (each term at most ``3^-k`` of the first: no cancellation).

    ``a`` may be complex with ``Im a >= 0`` (a kernel that decays along ``tau``, as a damped
    mode's; :func:`_exp_integral` arranges it): both branches then hold as they stand. The
    integration by parts is an identity for any ``a != 0``, and its term bound uses only
    ``|e^{ia}| <= 1`` and ``|ia| = |a|``; the Gauss-Legendre rule integrates ``e^{i a tau}
    P(tau)``, an entire function, to rounding with the node count set by ``|a|`` (on the
    Bernstein ellipse ``|e^{i a tau}|`` grows no faster for complex ``a`` than for real
    ``a`` of the same modulus).
    """
    a = np.asarray(a)
    a = a.astype(complex if np.iscomplexobj(a) else float).ravel()
    if np.iscomplexobj(a) and np.any(a.imag < 0.0):
        raise ValueError("_fourier needs Im a >= 0 (a non-growing kernel)")
    P = np.atleast_2d(P)
    K = P.shape[-1] - 1
    out = np.zeros((a.size, P.shape[0]), dtype=complex)
    big = np.abs(a) > 6 * K + 30
    small_idx = np.flatnonzero(~big)
    if small_idx.size:
        mags = np.abs(a[small_idx])
        edges = [0.0, 64.0, 256.0, 1024.0, np.inf]
        for lo, hi in itertools.pairwise(edges):
            sel = small_idx[(mags >= lo) & (mags < hi)]
            if not sel.size:
                continue
            amax = float(np.max(np.abs(a[sel])))
            n = math.ceil(0.5 * K + 0.4 * amax) + 40
            g, w = _gauss(n)
            x = 0.5 * (g + 1.0)
            vals = bz.basis_matrix(K, x) @ P.T  # (n, rows)
            ph = np.exp(1j * np.outer(a[sel], x)) * (0.5 * w)
            out[sel] = ph @ vals
    big_idx = np.flatnonzero(big)
    if big_idx.size:
        ab = a[big_idx]
        # the k-th term is at most (2K/|a|)^k of the first (|Delta^k| <= 2^k max|P|), and
        # 2K/|a| < 1/3: stop when that falls below 2^-60
        ratio = 2.0 * K / float(np.min(np.abs(ab)))
        kmax = min(K + 1, max(1, math.ceil(60.0 * math.log(2.0) / -math.log(ratio))))
        d = np.array(P, dtype=complex)
        d0 = np.empty((kmax, P.shape[0]), dtype=complex)
        d1 = np.empty_like(d0)
        for k in range(kmax):
            d0[k] = d[:, 0]
            d1[k] = d[:, -1]
            d = d[:, 1:] - d[:, :-1]
        inv = 1.0 / (1j * ab)
        f = np.empty((kmax, ab.size), dtype=complex)  # rows contiguous
        f[0] = inv
        for k in range(kmax - 1):
            f[k + 1] = f[k] * inv * (-(K - k))
        out[big_idx] = np.exp(1j * ab)[:, None] * (f.T @ d1) - f.T @ d0
    return out


@lru_cache(maxsize=32)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1] (scipy's O(n) roots, cached)."""
    from scipy.special import roots_legendre

    g, w = roots_legendre(n)
    g.setflags(write=False)
    w.setflags(write=False)
    return g, w


@dataclass
class _Maps:
    """Affine maps ``q = q0 + A c`` (``c``: the free control points) for one problem."""

    n_free_s: int
    n_free_p: int
    s_ref: np.ndarray
    quad_w: np.ndarray
    v_quad: tuple[np.ndarray, np.ndarray]
    grid_t: np.ndarray
    outputs: dict  # name -> (q0, A) on the grid
    polys: tuple  # (rigid_v, modal_v, e): the control's polynomials, for residuals
    truth: HubBeam
    problem: Problem
    fine_band: np.ndarray
    scales: dict
    basis: np.ndarray | None = None
    model: HubBeam | None = None
    #: ``band -> (n_e, M)``: the measured minus the predicted residual of a reference member
    correction: object = None

    def residual_rows(self, band: np.ndarray) -> np.ndarray:
        """``z_k(t1) - z_k^1`` at the band errors: (n_e, M, rows), reference in column 0."""
        rigid_v, modal_v, e = self.polys
        z = _residual_maps(self.problem, self.truth, rigid_v, modal_v, e, band)
        if self.correction is not None:
            z[:, :, 0] += self.correction(band)
        return z

    def solution_z(self, c: np.ndarray, band: np.ndarray) -> np.ndarray:
        """``z(t1) - z^1`` of the member ``c`` by the optimizer's formulas, (n_e, M)."""
        rigid_v, modal_v, e = self.polys
        r = rigid_v[:1] + c @ rigid_v[1:]
        g = {j: gj[:1] + c @ gj[1:] for j, gj in modal_v.items()}
        return _residual_maps(self.problem, self.truth, r, g, e, band)[:, :, 0]

    def solution_residual(self, c: np.ndarray, band: np.ndarray) -> np.ndarray:
        """Residual energy [J] of the member ``c`` at the band errors (the optimizer's
        formulas, used to choose where to impose the band; the plan's report uses the
        simulator)."""
        z = self.solution_z(c, band)
        if self.correction is not None:
            z = z + self.correction(band)
        return 0.5 * self.truth.rho * np.sum(np.abs(z) ** 2, axis=1)


def _ref_interior(K_s: int, m: int) -> np.ndarray:
    """Interior points of the minimal transition ``I(m, m)`` elevated to degree ``K_s``."""
    c = np.concatenate([np.zeros(m), np.ones(m)])
    while c.size - 1 < K_s:
        c = bz.elevate(c)
    return c[m : K_s + 1 - m]


def _column_polys(problem: Problem, K: int, m: int, with_p: bool, need_state: bool):
    """Bernstein polynomials (degree K) of v and the model state for the reference and every
    unit free point, rows ``[reference, s-columns..., p-columns...]``.

    Returns ``(rigid_v, modal_v, rigid_x, modal_x, active, n_s, n_p)``: ``rigid_v`` (rows, K+1),
    ``modal_v[j]`` (rows, K+1) complex for active mode ``j`` (to be multiplied by ``E_j``);
    ``rigid_x`` (2N+2, rows, K+1), ``modal_x[j]`` (2N+2, rows, K+1) or ``None``.
    """
    be = Float64Backend(K)
    sc = flat.scalars(be, problem.omega, problem.b, problem.T, problem.zeta)
    n = problem.n_modes
    K_s = K - 1
    n_s = K_s + 1 - 2 * m
    n_p = (K + 1 - 2 * m) if with_p else 0
    S = np.zeros((1 + n_s, K_s + 1))
    S[0, m : K_s + 1 - m] = _ref_interior(K_s, m)
    S[0, K_s + 1 - m :] = 1.0
    S[1:, m : K_s + 1 - m] = np.eye(n_s)
    r0, r1 = _rigid_line(problem)
    sr = bz.multiply_linear(S, r0, r1)
    s_fit = bz.elevate(S)
    if n_p:
        Pp = np.zeros((n_p, K + 1))
        Pp[:, m : K + 1 - m] = np.eye(n_p)
        sr = np.concatenate([sr, Pp])
        s_fit = np.concatenate([s_fit, np.zeros((n_p, K + 1))])
    e = _mode_weights(problem)
    active = [j for j in range(n) if e[j] != 0]
    rigid_v = flat.rigid_control(be, sc, sr)
    s_c = s_fit.astype(complex)
    modal_v = {j: flat.modal_control(be, sc, j, s_c) for j in active}
    rigid_x = modal_x = None
    if need_state:
        rigid_x = np.array(flat.rigid_state(be, sc, sr))
        modal_x = {j: np.array(flat.modal_state(be, sc, j, s_c)) for j in active}
    return rigid_v, modal_v, rigid_x, modal_x, active, n_s, n_p


def _rigid_line(problem: Problem) -> tuple[float, float]:
    """``(r0, r1)``: the rigid part ``r0 + r1 tau`` of ``Y_b - Y_a`` (as
    :func:`hubbeam.trajectory.blend_parts`: with damping the rigid flat output of a coasting
    hub is ``theta - F'(0) theta'``, ``F'(0) = sum_j 2 zeta_j / omega_j``)."""
    x0, x1, T = problem.x0, problem.x1, problem.T
    r0 = x1[0] - x1[1] * T - x0[0]
    if problem.damped:
        f1 = float(np.sum(2.0 * np.asarray(problem.zeta) / problem.omega))
        r0 = r0 - f1 * (x1[1] - x0[1])
    return r0, (x1[1] - x0[1]) * T


def _eval_polys(rigid: np.ndarray, modal: dict, e: np.ndarray, problem: Problem, t: np.ndarray):
    """Values at times ``t`` of ``R(tau) + Re sum_j E_j e^{lambda_j (t - t0)} G_j(tau)``.

    ``lambda_j = i w_j`` without damping, ``-zeta_j w_j + i w_j sqrt(1 - zeta_j^2)`` with it
    (the phase of :class:`hubbeam.flat.ModalSeries`, which evaluates the plan).
    ``rigid``: (..., rows, K+1); returns (..., len(t), rows).
    """
    K = rigid.shape[-1] - 1
    tau = (t - problem.t0) / problem.T
    B = bz.basis_matrix(K, tau)  # (nt, K+1)
    out = np.einsum("tk,...rk->...tr", B, rigid)
    lam = problem.exponents if problem.damped else None
    for j, g in modal.items():
        if lam is None:
            ph = e[j] * np.exp(1j * problem.omega[j] * (t - problem.t0))
        else:
            ph = e[j] * np.exp(lam[j] * (t - problem.t0))
        vals = np.einsum("tk,...rk->...tr", B, g)
        out = out + (ph[:, None] * vals).real
    return out


def _eval_derivative(rigid, modal, e, problem: Problem, t: np.ndarray, order: int):
    """The ``order``-th time derivative of :func:`_eval_polys`'s function, by
    ``D [e^{lambda (t - t0)} G(tau)] = e^{lambda (t - t0)} (lambda G + G'/T)`` (degrees kept
    by elevation)."""
    lam = problem.exponents
    T = problem.T
    r, g = rigid, dict(modal)
    for _ in range(order):
        r = bz.derivative_same_degree(r) / T
        g = {j: lam[j] * gj + bz.derivative_same_degree(gj) / T for j, gj in g.items()}
    return _eval_polys(r, g, e, problem, t)


def _need(opt: Optimal) -> set:
    need = {"acceleration"}
    for key, q in LIMITS.items():
        if getattr(opt, key) is not None:
            need.add(q)
    if opt.objective in ("torque", "root_moment"):
        need.add(opt.objective)
    return need


def _fine_band(opt: Optimal, truth: HubBeam, T: float, K: int) -> np.ndarray:
    """Frequency errors on which the optimizer checks its own band: the phase
    ``omega (1 + e) T`` of every truth mode whose residual can matter moves by at most
    0.5 rad between neighbours (at least 101 and at most 2001 points)."""
    if not opt.robust:
        return np.zeros(1)
    r = opt.robust
    w = truth.omega * (1 + r)
    rel = w[w * T <= 10 * K + 60]
    need = math.ceil(2 * r * float(np.max(rel, initial=0.0)) * T / 0.5) + 1
    return np.linspace(-r, r, min(max(101, need, opt.band_points), 2001))


def _initial_band(opt: Optimal, maps=None) -> np.ndarray:
    """``band_points`` uniform errors, or 1 in :data:`BAND_START` of the fine band if more."""
    if not opt.robust:
        return np.zeros(1)
    n = opt.band_points
    if maps is not None:
        n = max(n, math.ceil(maps.fine_band.size / BAND_START))
    return np.linspace(-opt.robust, opt.robust, n)


def _build_maps(opt: Optimal, model: HubBeam, problem: Problem, grid_factor: int = 1) -> _Maps:
    n = problem.n_modes
    K = opt.degree(n)
    m = opt.order(n)
    T = problem.T
    general = not problem.is_rest_to_rest
    need = _need(opt)
    state_needed = bool(need & {"torque", "root_moment", "tip_deflection"})
    rigid_v, modal_v, rigid_x, modal_x, _, n_s, n_p = _column_polys(
        problem, K, m, False, state_needed
    )
    e = _mode_weights(problem)
    truth = truth_model(model, opt.truth_modes)
    M = truth.n_modes
    # scales
    x0, x1 = problem.x0, problem.x1
    r0 = x1[0] - x1[1] * T - x0[0]
    r1 = (x1[1] - x0[1]) * T
    amp = max(abs(r0), abs(r1), float(np.max(np.abs(e), initial=0.0)), 1e-300)
    v_scale = amp / T**2
    # truth modes beyond the model: dynamic (resolved) or quasi-static
    w_model = float(np.max(model.omega)) if general else 0.0
    w_cut = w_model + (8 * K + 40) / T
    extra = np.arange(n, M)
    dyn = extra[truth.omega[extra] <= w_cut]
    qs = extra[truth.omega[extra] > w_cut]
    # the fastest oscillation on the grid: the model's modes in a general control, the
    # resolved truth modes in the state (a rest-to-rest v is a polynomial)
    w_dyn = float(np.max(truth.omega[dyn], initial=0.0)) if state_needed else 0.0
    w_res = max(w_model, w_dyn)
    # Chebyshev points (a polynomial of degree K exceeds its maximum on 2K Chebyshev
    # extrema by at most 1/cos(pi/4)) and, for oscillating parts, uniform points
    n_c = 2 * K * grid_factor
    cheb = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_c + 1) / n_c))
    if general or state_needed or opt.grid:
        base_grid = opt.grid or max(128, K)
        G = int(max(base_grid * grid_factor, math.ceil(w_res * T / 4.0)))
        G = min(G, 200_000)
        tau = np.concatenate([np.linspace(0.0, 1.0, G + 1), cheb])
    else:
        tau = cheb
    tau = np.unique(np.round(tau, 15))
    edges = problem.t0 + T * tau
    edges[-1] = problem.t1
    G = edges.size - 1
    g8, w8 = np.polynomial.legendre.leggauss(8)
    h = np.diff(edges)
    nodes = (edges[:-1, None] + 0.5 * h[:, None] * (g8 + 1.0)).ravel()
    weights = (0.5 * h[:, None] * w8).ravel()
    v_nodes = None
    if general or (state_needed and dyn.size):
        v_nodes = _eval_polys(rigid_v, modal_v, e, problem, nodes)  # (n_nodes, rows)
    v_grid = _eval_polys(rigid_v, modal_v, e, problem, edges)
    outputs = {"acceleration": (v_grid[:, 0], v_grid[:, 1:])}
    if state_needed:
        xs = _eval_polys(rigid_x, {j: g for j, g in modal_x.items()}, e, problem, edges)
        # xs: (2N+2, nt, rows); add the free motion through x0 to the reference
        from .trajectory import free_motion

        fm = free_motion(problem.omega, x0, problem.t0, edges, problem.zeta)
        xs[:, :, 0] += fm
        xi_model = xs[2::2]  # (N, nt, rows)
        eta_model = xs[3::2]
        damped = truth.is_damped
        zt = np.asarray(truth.zeta, dtype=float)
        # forced response of the dynamic extra truth modes by cumulative quadrature
        xi_dyn = np.zeros((dyn.size, G + 1, v_grid.shape[1]))
        eta_dyn = np.zeros_like(xi_dyn) if damped else None
        if damped and dyn.size:
            xi_dyn, eta_dyn = _damped_forced(truth, dyn, edges, nodes, weights, v_nodes)
        for pos, k in enumerate([] if damped else dyn):
            wk = truth.omega[k]
            ph = (np.exp(1j * wk * (nodes - problem.t0)) * weights).reshape(G, 8)
            part = np.einsum("gq,gqr->gr", ph, v_nodes.reshape(G, 8, -1))
            cum = np.concatenate([np.zeros((1, part.shape[1])), np.cumsum(part, axis=0)])
            z = 1j * truth.b[k] * np.exp(-1j * wk * (edges - problem.t0))[:, None] * cum
            xi_dyn[pos] = z.real
        vpp = vp = None
        if qs.size and not general:
            d1 = bz.derivative(rigid_v) / T
            vp = _eval_polys(d1, {}, e, problem, edges)
            vpp = _eval_polys(bz.derivative(d1) / T, {}, e, problem, edges)
        elif qs.size and damped:  # v' and v'' of the oscillating control (its modal parts)
            vp = _eval_derivative(rigid_v, modal_v, e, problem, edges, 1)
            vpp = _eval_derivative(rigid_v, modal_v, e, problem, edges, 2)
        elif qs.size:  # general data: the quasi-static share keeps v alone
            vpp = vp = np.zeros_like(v_grid)
        bq, wq, zq = truth.b[qs], truth.omega[qs], zt[qs]
        if "torque" in need:
            jr = truth.rigid_inertia
            if jr is None:
                raise ValueError(
                    "a torque limit or objective needs the hub inertia: give "
                    "Beam(..., hub_inertia=J0) or HubBeam.from_modal(..., hub_inertia=J0)"
                )
            coup = truth.rho * truth.b * truth.omega
            tq = jr * v_grid + np.einsum("j,jtr->tr", coup[:n], xi_model)
            tq = tq + np.einsum("j,jtr->tr", coup[dyn], xi_dyn)
            if damped:  # rho b omega 2 zeta eta (HubBeam.torque); its quasi-static share
                # cancels: xi + 2 zeta eta = (b/omega)(v - v''/omega^2) + O(D^3)
                cd = 2.0 * zt * coup
                tq = tq + np.einsum("j,jtr->tr", cd[:n], eta_model)
                tq = tq + np.einsum("j,jtr->tr", cd[dyn], eta_dyn)
            viscous = float(truth.hub_friction[0]) if truth.hub_friction else 0.0
            if viscous:  # c_v theta' (Coulomb friction is left to the dense check)
                tq = tq + viscous * xs[1]
            if qs.size:
                tq = tq + truth.rho * np.sum(bq**2) * v_grid
                tq = tq - truth.rho * np.sum(bq**2 / wq**2) * vpp
            outputs["torque"] = (tq[:, 0], tq[:, 1:])
        for name in ("root_moment", "tip_deflection"):
            if name not in need:
                continue
            if truth.modes is None:
                raise ValueError(
                    f"a {name.replace('_', ' ')} limit or objective needs mode shapes"
                )
            if name == "root_moment":
                gain = truth.beam.EI * np.asarray(truth.modes.root_curvature, dtype=float)
            else:
                gain = np.asarray(truth.modes.tip, dtype=float)
            gq = gain / truth.omega  # multiplies xi
            q = np.einsum("j,jtr->tr", gq[:n], xi_model)
            q = q + np.einsum("j,jtr->tr", gq[dyn], xi_dyn)
            if qs.size:  # xi = (b/w)(v - 2 zeta v'/w + (4 zeta^2 - 1) v''/w^2) + O(D^3)
                c0 = np.sum(gq[qs] * bq / wq)
                c2 = np.sum(gq[qs] * bq * (1.0 - 4.0 * zq**2) / wq**3)
                q = q + c0 * v_grid - c2 * vpp
                if damped:
                    q = q - np.sum(gq[qs] * bq * 2.0 * zq / wq**2) * vp
            outputs[name] = (q[:, 0], q[:, 1:])
    if general:
        q_nodes, q_weights = nodes, weights
        v_q = v_nodes
    else:  # v is a polynomial of degree K: K + 8 Gauss nodes integrate v^2 exactly
        g, w = _gauss(K + 8)
        q_nodes = problem.t0 + 0.5 * T * (g + 1.0)
        q_weights = 0.5 * T * w
        v_q = _eval_polys(rigid_v, modal_v, e, problem, q_nodes)
    # the reference member's rms is the program's unit of acceleration when it is larger
    # (slow modes in a short time: then the reference, and every plan, is far above
    # amp / T^2, and a unit of amp / T^2 leaves the solver's data badly scaled)
    rms_ref = math.sqrt(float(np.sum(q_weights * v_q[:, 0] ** 2)) / T)
    v_scale = max(v_scale, rms_ref)
    scales = {
        "acceleration": v_scale,
        "torque": v_scale * (truth.rigid_inertia or 1.0) if "torque" in need else 1.0,
    }
    for name in ("root_moment", "tip_deflection"):
        if name in outputs:
            scales[name] = max(float(np.max(np.abs(outputs[name][0]))), 1e-300)
    return _Maps(
        n_free_s=n_s,
        n_free_p=n_p,
        s_ref=_ref_interior(K - 1, m),
        quad_w=q_weights,
        v_quad=(v_q[:, 0], v_q[:, 1:]),
        grid_t=edges,
        outputs=outputs,
        polys=(rigid_v, modal_v, e),
        truth=truth,
        problem=problem,
        fine_band=_fine_band(opt, truth, T, K),
        scales=scales,
        model=model,
    )


def _damped_forced(truth, dyn, edges, nodes, weights, v_nodes):
    """``(xi, eta)`` of the damped truth modes ``dyn`` at ``edges`` under ``v_nodes`` (8
    Gauss nodes per interval, rows of columns), from rest at ``edges[0]``.

    In :func:`_sim_coordinate`'s ``w`` (``w' = mu w + i b v``) interval by interval:
    ``w(t_{g+1}) = e^{mu h_g} w(t_g) + i b sum_q w_q e^{mu (t_{g+1} - s_q)} v(s_q)``, every
    factor at most 1 in modulus (a cumulative sum of ``e^{-mu s}`` would grow like
    ``e^{zeta w T}``).
    """
    G = edges.size - 1
    rows = v_nodes.shape[-1]
    vn = v_nodes.reshape(G, 8, rows)
    zeta = np.asarray(truth.zeta, dtype=float)[dyn]
    w = truth.omega[dyn]
    mu = -(zeta * w) - 1j * (w * np.sqrt(1.0 - zeta * zeta))  # (D,)
    lag = (edges[1:, None] - nodes.reshape(G, 8)) * 1.0  # (G, 8)
    with np.errstate(under="ignore"):
        ker = np.exp(mu[:, None, None] * lag[None]) * weights.reshape(G, 8)[None]  # (D, G, 8)
        step = np.exp(mu[:, None] * np.diff(edges)[None, :])  # (D, G)
    part = 1j * truth.b[dyn][:, None, None] * np.einsum("dgq,gqr->dgr", ker, vn)
    cur = np.zeros((dyn.size, rows), dtype=complex)
    out = np.zeros((dyn.size, G + 1, rows), dtype=complex)
    for g in range(G):
        cur = step[:, g, None] * cur + part[:, g]
        out[:, g + 1] = cur
    z = _state_of(zeta[:, None, None], out)
    return z.real, z.imag


def _residual_maps(problem, truth, rigid_v, modal_v, e, band):
    """``z_k(t1) - z_k^1`` for every truth mode and band error: (n_e, M, rows) complex, the
    reference in column 0 (with the free motion and the target), the free columns after.

    ``z = xi + i eta``, so that ``rho/2 |z_k(t1) - z_k^1|^2`` is mode ``k``'s residual energy
    (as :func:`hubbeam.sensitivity.sensitivity` measures it); damped truths:
    :func:`_damped_residual_maps`.
    """
    if problem.damped or truth.is_damped:
        return _damped_residual_maps(problem, truth, rigid_v, modal_v, e, band)
    T = problem.T
    M = truth.n_modes
    n = problem.n_modes
    w = np.outer(1.0 + band, truth.omega)  # (n_e, M)
    a = (w * T).ravel()
    acc = _fourier(a, rigid_v)
    for j, g in modal_v.items():
        aj = problem.omega[j] * T
        acc = (
            acc
            + 0.5 * e[j] * _fourier(a + aj, g)
            + 0.5 * np.conj(e[j]) * _fourier(a - aj, np.conj(g))
        )
    acc = acc.reshape(band.size, M, -1)
    ph = np.exp(-1j * w * T)
    z = 1j * truth.b[None, :, None] * T * ph[:, :, None] * acc
    z0 = np.zeros(M, dtype=complex)
    z1 = np.zeros(M, dtype=complex)
    z0[:n] = problem.x0[2::2] + 1j * problem.x0[3::2]
    z1[:n] = problem.x1[2::2] + 1j * problem.x1[3::2]
    z[:, :, 0] += ph * z0[None, :] - z1[None, :]
    return z


def _sim_coordinate(zeta: np.ndarray, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """``w = (s + i zeta) xi + i eta``, ``s = sqrt(1 - zeta^2)``: the damped mode's complex
    coordinate with ``w' = mu w + i b v``, ``mu = -zeta w - i w s`` (docs/theory.md 12.4)."""
    return (np.sqrt(1.0 - zeta * zeta) + 1j * zeta) * xi + 1j * eta


def _state_of(zeta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``xi + i eta`` from :func:`_sim_coordinate`'s ``w`` (real-linear: ``xi = Re w / s``,
    ``eta = Im w - zeta xi``); the identity without damping. Broadcasts ``zeta`` on the
    leading axes of ``w``."""
    xi = w.real / np.sqrt(1.0 - zeta * zeta)
    return xi + 1j * (w.imag - zeta * xi)


def _exp_integral(c0: np.ndarray, alpha: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``e^{c0} int_0^1 e^{alpha tau} P(tau) dtau`` for ``Re c0 <= 0`` and
    ``Re (c0 + alpha) <= 0``, shape (alpha, rows).

    The integral is taken in the direction in which its kernel does not grow: as it stands
    when ``Re alpha <= 0`` (``_fourier(-i alpha)``), else with ``u = 1 - tau`` and the
    reversed control points, ``e^{c0 + alpha} int_0^1 e^{-alpha u} P(1 - u) du``. Either
    way the prefactor and the kernel are at most 1 in modulus: nothing overflows, and a
    factor that underflows multiplies a bounded integral.
    """
    c0 = np.broadcast_to(np.asarray(c0, dtype=complex), np.shape(alpha)).ravel()
    alpha = np.asarray(alpha, dtype=complex).ravel()
    P = np.atleast_2d(P)
    out = np.empty((alpha.size, P.shape[0]), dtype=complex)
    fwd = alpha.real <= 0.0
    i = np.flatnonzero(fwd)
    if i.size:
        out[i] = np.exp(c0[i])[:, None] * _fourier(-1j * alpha[i], P)
    i = np.flatnonzero(~fwd)
    if i.size:
        with np.errstate(under="ignore"):
            pre = np.exp(c0[i] + alpha[i])
        out[i] = pre[:, None] * _fourier(1j * alpha[i], P[:, ::-1])
    return out


def _damped_residual_maps(problem, truth, rigid_v, modal_v, e, band):
    """:func:`_residual_maps` for a damped truth (each ratio ``zeta_k`` kept over the band).

    In :func:`_sim_coordinate`'s ``w_k`` (the simulator's variable) a mode of frequency
    ``w' = omega_k (1 + e)`` obeys ``w' = mu w + i b v`` with ``mu = -zeta w' - i w' s``:

        w(t1) = e^{mu T} w(t0) + i b T int_0^1 e^{mu T (1 - tau)} v(tau) dtau,

    and ``v = R + Re sum_j E_j e^{lambda_j T tau} G_j`` (the model's exponents ``lambda_j``)
    makes the integral a sum of :func:`_exp_integral` terms: ``c0 = mu T`` and
    ``alpha = -mu T`` (rigid part), ``(lambda_j - mu) T`` and ``(conj(lambda_j) - mu) T``
    (mode ``j``). ``w(t1) - w^1`` is then mapped to ``xi + i eta`` (:func:`_state_of`),
    column by column (the map is real-linear, so the affine structure is kept).
    """
    T = problem.T
    M = truth.n_modes
    n = problem.n_modes
    zeta = np.asarray(truth.zeta, dtype=float)
    s = np.sqrt(1.0 - zeta * zeta)
    w = np.outer(1.0 + band, truth.omega)  # (n_e, M)
    mu = (-(zeta * w) - 1j * (w * s)).ravel() * T
    acc = _exp_integral(mu, -mu, rigid_v)
    lam = problem.exponents * T
    for j, g in modal_v.items():
        acc = (
            acc
            + 0.5 * e[j] * _exp_integral(mu, lam[j] - mu, g)
            + 0.5 * np.conj(e[j]) * _exp_integral(mu, np.conj(lam[j]) - mu, np.conj(g))
        )
    acc = acc.reshape(band.size, M, -1)
    with np.errstate(under="ignore"):
        ph = np.exp(mu.reshape(band.size, M))
    z = 1j * truth.b[None, :, None] * T * acc
    w0 = np.zeros(M, dtype=complex)
    w1 = np.zeros(M, dtype=complex)
    w0[:n] = _sim_coordinate(zeta[:n], problem.x0[2::2], problem.x0[3::2])
    w1[:n] = _sim_coordinate(zeta[:n], problem.x1[2::2], problem.x1[3::2])
    z[:, :, 0] += ph * w0[None, :] - w1[None, :]
    return _state_of(zeta[None, :, None], z)


# -- the convex program --------------------------------------------------------------------


@dataclass
class _Solution:
    c: np.ndarray
    value: float
    band: np.ndarray


def _basis(maps: _Maps):
    """An orthonormal basis of the control's free directions (SVD of the quadrature columns).

    Returns ``Q`` (free points x rank): ``c = Q d`` with ``int (v - v_ref)^2 = |d|^2 v_scale^2 T``.
    Directions below ``SVD_CUTOFF`` of the largest are dropped: there the float64 columns
    are rounding noise, which a solver would exploit.
    """
    if maps.basis is not None:
        return maps.basis
    _, A = maps.v_quad
    X = np.sqrt(maps.quad_w)[:, None] * A
    _, s, vt = np.linalg.svd(X, full_matrices=False)
    keep = s > SVD_CUTOFF * s[0]
    scale = maps.scales["acceleration"] * math.sqrt(maps.grid_t[-1] - maps.grid_t[0])
    maps.basis = vt[keep].T / s[keep] * scale
    return maps.basis


def _solve_once(maps, Q, limits, objective, cap, band):
    """:func:`_solve_program`; for the residual objective retried with the residual rows
    scaled by 1e3, 1e-3 and 1e6 when the solver fails (its optimum can lie many orders
    below the rows' unit)."""
    out = _solve_program(maps, Q, limits, objective, cap, band, 1.0)
    if objective == "residual" and cap is None:
        for boost in (1e3, 1e-3, 1e6):
            if out is not None:
                break
            out = _solve_program(maps, Q, limits, objective, cap, band, boost)
    return out


def _solve_program(maps, Q, limits, objective, cap, band, boost):
    """One convex program on the band errors ``band``; ``None`` if infeasible.

    ``cap``: bound on the residual vector ``|z(t1) - z1|`` (``sqrt(2 E / rho)``) or ``None``.
    Returns ``(c, value)`` with ``value`` in the objective's units (the residual objective:
    the worst ``|z(t1) - z1|``).

    Each band error's residual rows are compressed to the few directions that matter
    (:func:`_compressed`) and enter through an auxiliary vector (measured on the lab arm,
    N = 4 and 10: half the interior-point iterations of the direct cone).
    """
    import cvxpy as cp

    r = Q.shape[1]
    cones = None
    if cap is not None or objective == "residual":
        z = maps.residual_rows(band)  # (n_e, M, rows)
        zq = np.concatenate([z.real, z.imag], axis=1)  # (n_e, 2M, rows)
        # the least residual's unit: the larger of the reference member's residual and
        # what a unit step in the free directions changes (the reference can be near-exact
        # on the truth already, or far off over the band; either alone scales badly)
        free = float(np.max(np.abs(zq[:, :, 1:]))) if zq.shape[2] > 1 else 0.0
        unit = cap if cap is not None else max(float(np.max(np.abs(zq[:, :, 0]))), free, 1e-300)
        unit = unit / boost
        b0 = zq[:, :, 0] / unit
        AQ = np.einsum("emr,rk->emk", zq[:, :, 1:], Q) / unit
        # rows that cannot reach 1e-6 of the bound for any plausible |d| are left out
        size = np.abs(b0) + 100.0 * np.linalg.norm(AQ, axis=2)
        tol = COMPRESS_TOL if cap is not None else None  # a least residual needs all rows
        rows = enumerate(size > 1e-6)
        cones = [_compressed(b0[i, keep], AQ[i, keep], tol) for i, keep in rows]
        cones = [(b, A) for b, A in cones if b.size]
    delta = cp.Variable(r)
    value_of = None
    cons = [cp.norm(delta, 2) <= TRUST_RADIUS] if TRUST_RADIUS else []
    exprs = {}
    for name, (q0, A) in maps.outputs.items():
        sc = maps.scales[name]
        AQ_out = (A @ Q) / sc
        exprs[name] = (q0 / sc, AQ_out, sc)
    if objective != "minmax":
        for name, bound in limits.items():
            q0, AQo, sc = exprs[name]
            cons.extend(_two_sided(q0 + AQo @ delta, bound / sc))
    if cap is not None:
        for b, A in cones:
            cons.extend(_cone(cp, b, A, delta, 1.0))
    v0, Av = maps.v_quad
    vs = maps.scales["acceleration"]
    span = maps.grid_t[-1] - maps.grid_t[0]
    wq = np.sqrt(maps.quad_w) / (vs * math.sqrt(span))
    wAvQ = (wq[:, None] * Av) @ Q
    energy = cp.sum_squares(wq * v0 + wAvQ @ delta)
    if objective == "energy":
        goal = energy
        unit_goal = vs**2 * span
    elif objective == "residual":
        u = cp.Variable()
        for b, A in cones:
            cons.extend(_cone(cp, b, A, delta, u))
        # a residual that can be driven to zero leaves the cones without interior at the
        # optimum (the solver then fails once peak limits are added): stop at a floor far
        # below any measurable residual (RESIDUAL_FLOOR of the rows' unit)
        cons.append(u >= RESIDUAL_FLOOR)
        goal = u
        unit_goal = unit
    elif objective == "minmax":  # the largest peak relative to its limit
        # in units of the reference member's (far below 1 the solver's absolute tolerance
        # would otherwise decide the value)
        unit_goal = max(
            max(float(np.max(np.abs(exprs[n][0]))) * exprs[n][2] / b for n, b in limits.items()),
            1e-300,
        )
        tvar = cp.Variable()
        for name, bound in limits.items():
            q0, AQo, sc = exprs[name]
            cons.extend(_two_sided((q0 + AQo @ delta) * (sc / bound / unit_goal), tvar))
        goal = tvar
    else:
        name = "acceleration" if objective == "peak" else objective
        q0, AQo, sc = exprs[name]
        tvar = cp.Variable()
        cons.extend(_two_sided(q0 + AQo @ delta, tvar))
        # a least-peak program has many optima (the peak is attained at a few instants);
        # a tiny share of int v^2 picks the smoothest of them (less spillover, unique)
        goal = tvar + TIE_BREAK * energy
        unit_goal = sc
        value_of = tvar
    prob = cp.Problem(cp.Minimize(goal), cons)
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prob.solve(solver=cp.CLARABEL, **_SOLVER_OPTIONS)
    except cp.error.SolverError:
        return None
    if prob.status not in _SOLVER_OK or delta.value is None:
        return None
    value = float(prob.value if value_of is None else value_of.value)
    return Q @ delta.value, value * unit_goal


#: Bound on ``|d|`` in the program (the free directions are normalized so that
#: ``int (v - v_ref)^2 = |d|^2 v_scale^2 T``): far outside any useful plan, it keeps
#: degenerate programs (a residual driven to zero) bounded.
TRUST_RADIUS = 1e3
#: The part of a band error's residual map dropped by :func:`_compressed`, in units of the
#: bound, per unit of ``|(1, d)|``: at most ``COMPRESS_TOL (1 + TRUST_RADIUS)`` = 1e-3 of the
#: bound, well inside :data:`RESIDUAL_MARGIN`; every member is then checked on the full map.
COMPRESS_TOL = 1e-6


def _compressed(b: np.ndarray, A: np.ndarray, tol: float | None) -> tuple[np.ndarray, np.ndarray]:
    """``(b', A')`` with ``|b' + A' d| <= |b + A d| <= |b' + A' d| + tol |(1, d)|``.

    ``S V^T`` of the SVD of ``[b A]`` (an orthogonal change of rows), without the trailing
    directions whose singular values have a root sum of squares below ``tol`` (measured on
    the lab arm with :data:`COMPRESS_TOL`: 120 rows become 6-15); ``tol=None``: only those
    below 1e-13 of the largest.
    """
    if not b.size:
        return b, A
    _, sv, vt = np.linalg.svd(np.column_stack([b, A]), full_matrices=False)
    tail = np.sqrt(np.cumsum((sv**2)[::-1]))[::-1]  # tail[k]: rss of sv[k:]
    keep = max(1, int(np.sum(tail > (1e-13 * sv[0] if tol is None else tol))))
    R = sv[:keep, None] * vt[:keep]
    return R[:, 0], R[:, 1:]


def _cone(cp, b: np.ndarray, A: np.ndarray, d, bound) -> list:
    """``|b + A d| <= bound`` through an auxiliary vector ``y = b + A d``."""
    y = cp.Variable(b.size)
    return [y == b + A @ d, cp.norm(y, 2) <= bound]


def _two_sided(expr, bound) -> list:
    """``|expr| <= bound`` elementwise as two linear inequalities (no auxiliary variables,
    unlike ``cp.abs``)."""
    return [expr <= bound, -expr <= bound]


def _exchange(opt, maps, Q, limits, objective, cap, pts, start=None):
    """Solve, adding band errors where the fine band exceeds the bound (at most 8 rounds).

    ``start``: a member ``c`` whose excess on the fine band is added before the first solve.
    """
    uses_band = cap is not None or objective == "residual"
    if start is not None and uses_band and opt.robust:
        pts = _worst_band_points(maps, start, cap, pts)
    for _ in range(8):
        out = _solve_once(maps, Q, limits, objective, cap, pts)
        if out is None:
            return None
        c, value = out
        if not uses_band or not opt.robust:
            break
        grown = _worst_band_points(maps, c, cap if cap is not None else value, pts)
        if grown.size == pts.size:
            break
        pts = grown
    return c, value, pts


#: The imposed band starts with at least 1 in ``BAND_START`` of the fine band's errors.
BAND_START = 8
#: At most this many fine-band errors join the imposed band in one exchange round.
BAND_ADD = 16
#: A fine-band error joins the imposed band where the member's residual exceeds this share
#: of the bound.
BAND_EXCESS = 1.02


def _worst_band_points(maps, c, cap, pts) -> np.ndarray:
    """``pts`` with up to 8 of the fine band's local maxima where the member ``c`` exceeds
    the bound ``0.5 rho cap^2`` by more than 2% (the optimizer's formulas)."""
    fine = maps.fine_band
    energy = maps.solution_residual(c, fine)
    over = energy > 0.5 * maps.truth.rho * cap**2 * BAND_EXCESS
    if not np.any(over):
        return pts
    inner = np.flatnonzero(
        over
        & (energy >= np.concatenate([[-np.inf], energy[:-1]]))
        & (energy >= np.concatenate([energy[1:], [-np.inf]]))
    )
    inner = inner[np.argsort(energy[inner])[::-1][:BAND_ADD]]
    return np.unique(np.concatenate([pts, fine[inner]]))


def _measured_correction(opt, maps, c, pts):
    """``band -> z_measured - z_predicted`` for the member ``c`` (low truth modes).

    The member is evaluated exactly (the concrete family, verified by :func:`hubbeam.steer`)
    and each truth mode that the residual can reach (``omega (1 + r) T <= 6 K + 30``) is
    integrated by Gauss-Legendre quadrature of that control. The float64 columns of the
    optimizer carry relative errors of about 1e-8 per unit of the free points, which
    matter for residual bounds of 1e-10 J; this offset removes them near ``c``.
    """
    problem, truth = maps.problem, maps.truth
    sol = _Solution(c=c, value=float("nan"), band=pts)
    plan = _plan_from(opt, maps, sol, maps.model, problem)
    view = _PlanView.build(plan, maps.model, problem)
    K = plan.flat_degree
    T = problem.T
    r = float(opt.robust or 0.0)
    low = np.flatnonzero(truth.omega * (1 + r) * T <= 6 * K + 30)
    a_max = float(np.max(truth.omega[low], initial=0.0)) * (1 + r) * T
    g, w = _gauss(math.ceil(0.5 * K + 0.4 * a_max) + 40)
    nodes = problem.t0 + 0.5 * T * (g + 1.0)
    v = view.control(nodes) * (0.5 * T * w)
    n = problem.n_modes
    z0 = np.zeros(truth.n_modes, dtype=complex)
    z1 = np.zeros(truth.n_modes, dtype=complex)
    z0[:n] = problem.x0[2::2] + 1j * problem.x0[3::2]
    z1[:n] = problem.x1[2::2] + 1j * problem.x1[3::2]
    c_ref = np.array(c)
    memo: dict = {}

    def correction(band):
        band = np.asarray(band, dtype=float)
        key = band.tobytes()
        if key not in memo:
            memo[key] = offset(band)
            memo[key].setflags(write=False)
        return memo[key]

    zeta_all = np.asarray(truth.zeta, dtype=float)
    zeta = zeta_all[low]
    damped = problem.damped or truth.is_damped
    if damped:  # the simulator's coordinate (docs/theory.md 12.4), mapped back below
        w0 = np.zeros(truth.n_modes, dtype=complex)
        w1 = np.zeros(truth.n_modes, dtype=complex)
        w0[:n] = _sim_coordinate(zeta_all[:n], problem.x0[2::2], problem.x0[3::2])
        w1[:n] = _sim_coordinate(zeta_all[:n], problem.x1[2::2], problem.x1[3::2])

    def offset(band):
        wk = np.outer(1.0 + band, truth.omega[low])  # (n_e, L)
        if damped:
            mu = -(zeta * wk) - 1j * (wk * np.sqrt(1.0 - zeta * zeta))
            with np.errstate(under="ignore"):
                ph = np.exp(mu[:, :, None] * (problem.t1 - nodes)[None, None, :])
                z = 1j * truth.b[low] * (ph @ v) + np.exp(mu * T) * w0[low] - w1[low]
            z = _state_of(zeta[None, :], z)
        else:
            ph = np.exp(-1j * wk[:, :, None] * (problem.t1 - nodes)[None, None, :])
            z = 1j * truth.b[low] * (ph @ v) + np.exp(-1j * wk * T) * z0[low] - z1[low]
        out = np.zeros((band.size, truth.n_modes), dtype=complex)
        out[:, low] = z - maps.solution_z(c_ref, band)[:, low]
        return out

    return correction


def _solve(opt, maps, limits, objective, cap, band=None) -> _Solution | None:
    """Solve, imposing the band on a growing set of errors (an exchange method).

    The band starts as ``band`` (default: ``band_points`` uniform errors). After each solve
    the member's residual is evaluated on the fine band (:func:`_fine_band`); errors where it
    exceeds the bound (or, for the residual objective, the optimum) by more than 2% are
    added at the local maxima, and the program is solved again (at most 8 rounds). With a
    residual bound, the member's residual is then measured on its exact control and the
    program re-solved with the predictions corrected by the difference (at most
    :data:`CORRECTION_ROUNDS` rounds, :func:`_measured_correction`; from the second round a
    member still over the bound lowers the aim by its excess).
    """
    Q = _basis(maps)
    rho = maps.truth.rho
    pts = _initial_band(opt, maps) if band is None else np.asarray(band, dtype=float)
    exact = cap is not None and maps.model is not None
    if exact:  # one solve, then exchange rounds on predictions corrected by a measurement
        first = _solve_once(maps, Q, limits, objective, cap, pts)
        out = None if first is None else (*first, pts)
    else:
        out = _exchange(opt, maps, Q, limits, objective, cap, pts)
    if out is None:
        return None
    c, value, pts = out
    if exact:
        bound = 0.5 * rho * cap**2
        aim = cap
        for k in range(CORRECTION_ROUNDS):
            maps.correction = None
            corr = _measured_correction(opt, maps, c, pts)
            maps.correction = corr
            worst = float(np.max(maps.solution_residual(c, maps.fine_band)))
            if worst <= bound * 1.05:
                break
            if k:  # solved on corrected predictions and still over: aim below by the excess
                aim = aim * math.sqrt(bound / worst)
            out = _exchange(opt, maps, Q, limits, objective, aim, pts, start=c)
            if out is None:
                if k:  # the tightened aim is out of reach: keep the member (reported)
                    break
                return None
            c, value, pts = out
        maps.correction = None
    if objective == "residual":
        value = 0.5 * rho * value**2
    return _Solution(c=c, value=value, band=pts)


#: Rounds of :func:`_measured_correction` in :func:`_solve` (each re-solves with the
#: predictions corrected by the last member's measured residual; from the second on, a
#: member still over the bound lowers the program's aim by its excess). Measured, lab arm
#: N = 10, zeta = 0.02, +-10%, 1e-10 J: the members' residuals were 1.5e-9, 1.66e-10,
#: 1.25e-10, 1.09e-10 J, and the plan 6.9e-11 J (without the lowered aim the rounds crept
#: from 1.66e-10 to 1.20e-10 J in eight rounds); undamped, the second round meets it.
CORRECTION_ROUNDS = 4


def _limits(opt: Optimal) -> dict:
    return {LIMITS[k]: getattr(opt, k) for k in LIMITS if getattr(opt, k) is not None}


#: Fraction of ``max_residual_energy`` the program imposes: the band is imposed on a grid
#: of errors and the residual between grid points (and the simulator's exact evaluation)
#: can exceed the grid's values slightly (measured: by 1% at 1e-10 J without a margin), so
#: the program aims 10% below the bound and the independent check on a denser grid stays
#: under it.
RESIDUAL_MARGIN = 0.9


def _residual_cap(opt: Optimal, truth: HubBeam) -> float | None:
    if opt.max_residual_energy is None:
        return None
    return math.sqrt(2.0 * RESIDUAL_MARGIN * opt.max_residual_energy / truth.rho)


def _plan_from(opt, maps, sol, model, problem, peaks=None) -> OptimalPlan:
    n = problem.n_modes
    ns = maps.n_free_s
    s_int = np.array(maps.s_ref + sol.c[:ns])
    p_int = np.array(sol.c[ns:]) if maps.n_free_p else None
    for arr in (s_int, p_int):
        if arr is not None:
            arr.setflags(write=False)
    return OptimalPlan(
        name=opt.name,
        optimal=opt,
        flat_degree=opt.degree(n),
        order=opt.order(n),
        s_interior=s_int,
        p_interior=p_int,
        predicted=sol.value,
        model=model,
        problem=problem,
        band_grid=sol.band if opt.robust else None,
        checked_peaks=dict(peaks or {}),
    )


_KEY_OF = {v: k for k, v in LIMITS.items()}


def _diagnose(opt, maps, limits, cap, T) -> InfeasibleError:
    """Name the binding limits of an infeasible request (each tried alone)."""
    if cap is not None and _solve(opt, maps, {}, "residual", cap) is None:
        least = _solve(opt, maps, {}, "residual", None)
        value = None if least is None else least.value
        txt = "" if value is None else f" (the least worst residual is {value:.3g} J)"
        return InfeasibleError(
            f"max_residual_energy={opt.max_residual_energy:g} J cannot be met in {T:g} s{txt}",
            ("max_residual_energy",),
            {} if value is None else {"max_residual_energy": value},
        )
    if not limits and cap is None:  # nothing to be infeasible against: the solver failed
        return InfeasibleError(
            f"the convex program for a plan of {T:g} s failed numerically with no limit set "
            "(the solver reported it infeasible); the reference member is badly scaled for "
            "these modes and duration: try a longer duration, another objective, or the "
            "default trajectory",
            (),
            {},
        )
    binding, least = [], {}
    for name, bound in limits.items():
        if _solve(opt, maps, {name: bound}, "peak", cap) is None:
            binding.append(_KEY_OF[name])
            sol = _solve(opt, maps, {}, {"acceleration": "peak"}.get(name, name), cap)
            if sol is not None:
                least[_KEY_OF[name]] = sol.value
    if not binding:
        binding = [_KEY_OF[nm] for nm in limits]
    parts = []
    for k in binding:
        extra = f" (the least is {least[k]:.4g})" if k in least else ""
        parts.append(f"{k}={getattr(opt, k):g}{extra}")
    joint = " together" if len(binding) > 1 else ""
    extra = " with max_residual_energy" if cap is not None else ""
    return InfeasibleError(
        f"no plan of {T:g} s meets {', '.join(parts)}{joint}{extra}", tuple(binding), least
    )


def _check_problem(model: HubBeam, problem: Problem) -> None:
    """The problem must carry the model's damping ratios (its maps use them), and data
    float64 can steer (before the program meets their overflow)."""
    val.data_scale(float(max(np.max(np.abs(problem.x0)), np.max(np.abs(problem.x1)))))
    zp = np.zeros(problem.n_modes) if problem.zeta is None else np.asarray(problem.zeta, float)
    if zp.shape != model.zeta.shape or not np.array_equal(zp, model.zeta):
        raise ValueError(
            "the problem's damping ratios (zeta) must be the model's: build it with "
            "Problem(..., zeta=model.zeta) (hubbeam.steer does)"
        )


def _prepare(opt: Optimal, model: HubBeam, problem: Problem) -> OptimalPlan:
    val.hub_beam(model)
    _check_problem(model, problem)
    truth = truth_model(model, opt.truth_modes)
    cap = _residual_cap(opt, truth)
    wanted = _limits(opt)
    effective = dict(wanted)
    T = problem.T
    peaks: dict = {}
    band = None
    for attempt in range(MAX_REFINEMENTS + 1):
        maps = _build_maps(opt, model, problem, grid_factor=2**attempt)
        sol = _solve(opt, maps, effective, opt.objective, cap, band)
        if sol is None:
            err = _diagnose(opt, maps, effective, cap, T)
            raise _after_refinement(err, wanted, effective) if attempt else err
        band = sol.band
        plan = _plan_from(opt, maps, sol, model, problem)
        if not wanted:
            return plan
        peaks = dense_peaks(plan, model, problem, truth, tuple(wanted))
        over = {
            k: peaks[k] / wanted[k] for k in wanted if peaks[k] > wanted[k] * (1 - LIMIT_MARGIN)
        }
        if not over:
            return _plan_from(opt, maps, sol, model, problem, peaks)
        for k, ratio in over.items():
            effective[k] = effective[k] / ratio * (1 - 1e-4)
    names = ", ".join(f"{_KEY_OF[k]}={wanted[k]:g} (dense peak {peaks[k]:.6g})" for k in over)
    raise InfeasibleError(
        f"the plan of {T:g} s could not be brought within {names} after "
        f"{MAX_REFINEMENTS} refinements",
        tuple(_KEY_OF[k] for k in over),
    )


def _after_refinement(err: InfeasibleError, wanted: dict, effective: dict) -> InfeasibleError:
    """``err`` of a program whose limits the dense check had tightened (``effective``
    below ``wanted``): its least values are on the optimizer's grid, where the plans peak
    lower than between its points, so they may lie below the limits they cannot meet."""
    aims = ", ".join(
        f"{_KEY_OF[k]} to {effective[k]:.6g}" for k in wanted if effective[k] < wanted[k]
    )
    return InfeasibleError(
        f"{err} once checked densely: between the optimizer's grid points the plans peak "
        f"higher than on them (where the least values are taken), and the program with "
        f"the limits tightened for that ({aims}) has no solution",
        err.limits,
        err.least,
    )


def least_scaled_peak(opt: Optimal, model: HubBeam, problem: Problem) -> float:
    """``min max_k peak_k / limit_k`` over the family (on the optimizer's grid), with the
    residual bound and the smoothness imposed; ``inf`` if the residual bound cannot be met.

    Below 1 a plan within the limits exists (up to the dense check); the fastest slew is
    where it crosses 1 (:func:`hubbeam.limits.fastest_slew`).
    """
    limits = _limits(opt)
    if not limits:
        raise ValueError("least_scaled_peak needs at least one limit")
    _check_problem(model, problem)
    truth = truth_model(model, opt.truth_modes)
    maps = _build_maps(opt, model, problem)
    maps.model = None  # no exact re-evaluation of the band here: the final plan does it
    sol = _solve(opt, maps, limits, "minmax", _residual_cap(opt, truth))
    return math.inf if sol is None else float(sol.value)


def _quantity(truth: HubBeam, name: str, v: np.ndarray, x: np.ndarray) -> np.ndarray:
    if name == "torque":
        return truth.torque(v, x)
    if name == "root_moment":
        return truth.root_moment(x)
    return truth.tip_deflection(x)


def dense_peaks(plan, model: HubBeam, problem: Problem, truth: HubBeam, which) -> dict:
    """Peaks of the limited quantities, by the independent simulator on the truth model.

    ``v`` from the verified plan (dense samples with local zooms); the truth state from
    :func:`hubbeam.simulate.simulate` at 20001 uniform output times, then, around the 12
    largest local maxima of each quantity, simulated again from the state at the start of
    the neighbouring interval on 257 output times (as fine as 100000 samples a second for a
    one-second slew; the quantities vary on the scale of the fastest truth mode only through
    its quasi-static share, which the zooms resolve).
    """
    from .simulate import simulate

    view = _PlanView.build(plan, model, problem)
    out = {}
    if "acceleration" in which:
        out["acceleration"] = view.peak_control
    rest = [w for w in which if w != "acceleration"]
    if not rest:
        return out
    times = np.linspace(problem.t0, problem.t1, 20001)
    x0 = embed(problem.x0, truth.n_states)
    span = (problem.t0, problem.t1)
    sim = simulate(truth, view.control, x0, span, times=times)
    v = view.control(times)
    for name in rest:
        q = np.abs(_quantity(truth, name, v, sim.x))
        best = float(np.max(q))
        inner = np.flatnonzero((q[1:-1] >= q[:-2]) & (q[1:-1] >= q[2:])) + 1
        cand = np.concatenate([[0, q.size - 1], inner])
        for i in cand[np.argsort(q[cand])[-12:]]:
            lo, hi = max(i - 1, 0), min(i + 1, q.size - 1)
            fine = np.linspace(times[lo], times[hi], 257)
            zoom = simulate(truth, view.control, sim.x[:, lo], (fine[0], fine[-1]), times=fine)
            qz = np.abs(_quantity(truth, name, view.control(fine), zoom.x))
            best = max(best, float(np.max(qz)))
        out[name] = best
    return out
