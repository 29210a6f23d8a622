"""The clamped-free Euler-Bernoulli beam on a hub: physical parameters and exact modal data.

The eigenproblem is ``u'''' = lambda u`` on ``(0, l)`` with ``u(0) = u'(0) = 0`` (clamped to
the hub) and ``u''(l) = u'''(l) = 0`` (free tip). Its eigenvalues are ``lambda_j = (B_j/l)^4``
where ``B_j`` is the j-th positive root of ``cos B cosh B = -1``.

Everything here is evaluated in float64 without the cancellation of the textbook formula
``cosh kx - cos kx - sigma (sinh kx - sin kx)``, which is useless from mode 12 on: the
growing and decaying exponentials are separated and the tiny factor ``1 - sigma`` is
carried as ``r = (1 - sigma) e^B``, an O(1) number.

A tip body (a payload of mass ``M_t`` and rotary inertia ``J_t`` fixed at the free end)
changes the tip conditions to ``u''(l) = (J_t/rho) k^4 u'(l)`` and
``u'''(l) = -(M_t/rho) k^4 u(l)``. The roots then solve the frequency equation of
docs/theory.md section 12.1, and the shapes are orthonormal in the mass inner product that
includes the tip body (section 12.2). The same separation of the exponentials keeps these
data float64-stable to mode 1000 and beyond.

Modal damping ratios ``zeta_j`` and hub friction (viscous, Coulomb) are carried by the beam
for the model (:class:`hubbeam.model.HubBeam`); they do not change the modes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import _validate as v

__all__ = ["Beam", "Modes", "lab_arm", "rotary_flexible_link"]

#: Smallest normal float64: a beam's mass ``rho l`` and ``rho l^3`` must be at least this,
#: so that the tip ratios (and everything divided by them) stay finite and exact.
_NORMAL_MIN = float(np.finfo(float).tiny)


def _roots(n: int) -> np.ndarray:
    """First ``n`` positive roots of ``cos B cosh B = -1``, to float64 accuracy.

    Writing ``B_j = beta_j + delta_j`` with ``beta_j = (2j - 1) pi / 2`` turns the equation
    into ``sin(delta) = (-1)^(j+1) / cosh(beta_j + delta)`` exactly, which Newton's method
    solves from ``delta = 0`` with no loss of accuracy (``delta_j`` is ~2 e^-beta_j).
    """
    j = np.arange(1, n + 1, dtype=float)
    beta = (2.0 * j - 1.0) * (math.pi / 2.0)
    sign = np.where(j % 2 == 1, 1.0, -1.0)
    delta = np.zeros(n)
    for _ in range(60):
        b = beta + delta
        sech = _sech(b)
        g = np.sin(delta) - sign * sech
        dg = np.cos(delta) + sign * sech * np.tanh(b)
        step = g / dg
        delta = delta - step
        if np.all(np.abs(step) <= 1e-17 * (1.0 + np.abs(delta))):
            break
    return beta + delta


def _sech(b: np.ndarray) -> np.ndarray:
    e = np.exp(-b)
    return 2.0 * e / (1.0 + e * e)


def _r_factor(roots: np.ndarray) -> np.ndarray:
    """``r_j = (1 - sigma_j) e^{B_j}``, computed without cancellation (an O(1) number)."""
    e = np.exp(-roots)
    s, c = np.sin(roots), np.cos(roots)
    return 2.0 * (s - c - e) / (1.0 - e * e + 2.0 * e * s)


@dataclass(frozen=True)
class Modes:
    """Modal data of the first ``n`` clamped-free modes of a :class:`Beam`.

    Attributes
    ----------
    beam : Beam
        The beam these modes belong to.
    roots : ndarray
        ``B_j``, the roots of ``cos B cosh B = -1`` (dimensionless).
    wavenumbers : ndarray
        ``k_j = B_j / l`` [1/m].
    eigenvalues : ndarray
        ``lambda_j = k_j^4`` [1/m^4].
    frequencies : ndarray
        ``omega_j = sqrt(EI/rho) k_j^2`` [rad/s].
    coupling : ndarray
        ``b_j = -int_0^l (x + d) u_j dx`` [m^{3/2}], from the exact closed form.
    sigma : ndarray
        ``sigma_j = (cosh B_j + cos B_j) / (sinh B_j + sin B_j)``.
    tip : ndarray
        ``u_j(l)``, the normalized tip deflection of each shape [m^{-1/2}].
    root_curvature : ndarray
        ``u_j''(0)`` [m^{-5/2}]; the root bending moment is ``EI sum_j q_j u_j''(0)``.
    tip_slope : ndarray or None
        ``u_j'(l)`` [m^{-3/2}], the slope of each shape at the tip (a tip body's rotary
        inertia couples to it).
    damping : ndarray or None
        ``zeta_j``, the modal damping ratio of each mode (zeros for an undamped beam).
    """

    beam: Beam
    roots: np.ndarray
    wavenumbers: np.ndarray
    eigenvalues: np.ndarray
    frequencies: np.ndarray
    coupling: np.ndarray
    sigma: np.ndarray
    tip: np.ndarray
    root_curvature: np.ndarray
    tip_slope: np.ndarray | None = None
    damping: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of modes."""
        return int(self.roots.shape[0])

    @property
    def frequencies_hz(self) -> np.ndarray:
        """``omega_j / (2 pi)`` [Hz]."""
        return self.frequencies / (2.0 * math.pi)


@dataclass(frozen=True)
class Beam:
    """A uniform Euler-Bernoulli beam clamped to a rotating hub, free at its tip.

    Parameters
    ----------
    length : float
        Beam length ``l`` [m], > 0.
    EI : float
        Bending stiffness [N m^2], > 0.
    rho : float
        Mass per unit length [kg/m], > 0.
    offset : float, optional
        Distance ``d`` from the rotation axis to the clamped end [m], >= 0. Default 0.
    hub_inertia : float or None, optional
        Moment of inertia ``J0`` of the hub alone about the axis [kg m^2], > 0. Needed only for
        torques; ``None`` means unknown.
    name : str, optional
        A label used in reports and output paths.
    tip_mass : float, optional
        Mass ``M_t`` of a payload fixed at the free end [kg], >= 0. Default 0.
    tip_inertia : float, optional
        Rotary inertia ``J_t`` of that payload about its own center, which sits on the tip
        [kg m^2], >= 0. Default 0.
    damping : float or sequence of float, optional
        Modal damping ratio ``zeta_j``, ``0 <= zeta_j < 1``: one number for every mode, or
        one per mode (then at least as many as the modes asked for). Default 0. Each modal
        equation gets ``-2 zeta_j omega_j q_j'`` (docs/theory.md section 12.4). A
        stiffness-proportional law (``zeta_j ~ omega_j``) is not offered: it exceeds 1 from
        a few modes on, and an overdamped mode is outside the flat parametrization used here.
    hub_friction : (float, float), optional
        ``(viscous [N m s/rad], coulomb [N m])``, both >= 0. Friction at the hub enters only
        the torque the motor must supply (the plan prescribes the hub acceleration).
        Default ``(0, 0)``.

    Raises
    ------
    ValueError
        If a parameter is non-finite or out of range; the message names it.

    Examples
    --------
    >>> beam = Beam(length=1.0, EI=1.0, rho=1.0, offset=0.5)
    >>> beam.frequencies(2)
    array([ 3.51601527, 22.03449156])
    """

    length: float
    EI: float
    rho: float
    offset: float = 0.0
    hub_inertia: float | None = None
    name: str = field(default="beam", compare=False)
    tip_mass: float = 0.0
    tip_inertia: float = 0.0
    damping: float | tuple[float, ...] = 0.0
    hub_friction: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", v.positive_float("length", self.length))
        object.__setattr__(self, "EI", v.positive_float("EI", self.EI))
        object.__setattr__(self, "rho", v.positive_float("rho", self.rho))
        object.__setattr__(self, "offset", v.nonnegative_float("offset", self.offset))
        if self.hub_inertia is not None:
            object.__setattr__(
                self, "hub_inertia", v.positive_float("hub_inertia", self.hub_inertia)
            )
        if not math.isfinite(self.rho * self.second_moment):
            raise ValueError(
                f"length={self.length!r} and offset={self.offset!r} give a beam inertia "
                "outside float64; use SI units of ordinary size"
            )
        l3 = self.length * self.length * self.length
        for what, value in (
            ("rho length", self.rho * self.length),
            ("rho length^3", self.rho * l3),
        ):
            if not value >= _NORMAL_MIN:  # the tip ratios divide by both
                raise ValueError(
                    f"length={self.length!r} (with rho={self.rho!r}) gives {what} = {value:.3g}, "
                    "below float64's normal range; use SI units of ordinary size"
                )
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "tip_mass", v.nonnegative_float("tip_mass", self.tip_mass))
        object.__setattr__(
            self, "tip_inertia", v.nonnegative_float("tip_inertia", self.tip_inertia)
        )
        if not math.isfinite(self.tip_mass * (self.length + self.offset) ** 2 + self.tip_inertia):
            raise ValueError(
                f"tip_mass={self.tip_mass!r} and tip_inertia={self.tip_inertia!r} give an "
                "inertia outside float64; use SI units of ordinary size"
            )
        mu, kappa = self.tip_ratios
        if mu > 1e6 or kappa > 1e6:
            raise ValueError(
                f"the tip body is more than 1e6 times the beam (tip_mass / (rho length) = "
                f"{mu:.3g}, tip_inertia / (rho length^3) = {kappa:.3g}): model it as a "
                "rigid body on a massless spring instead"
            )
        object.__setattr__(self, "damping", damping_ratios("damping", self.damping))
        object.__setattr__(self, "hub_friction", hub_friction("hub_friction", self.hub_friction))

    # -- construction ---------------------------------------------------------------------

    @classmethod
    def from_material(
        cls,
        *,
        length: float,
        E: float,
        density: float,
        width: float,
        thickness: float,
        offset: float = 0.0,
        hub_inertia: float | None = None,
        name: str = "beam",
        tip_mass: float = 0.0,
        tip_inertia: float = 0.0,
        damping: float | tuple[float, ...] = 0.0,
        hub_friction: tuple[float, float] = (0.0, 0.0),
    ) -> Beam:
        """Build a beam of rectangular cross-section from its material.

        Parameters
        ----------
        length : float
            Beam length [m].
        E : float
            Young's modulus [Pa].
        density : float
            Mass density [kg/m^3].
        width, thickness : float
            Cross-section [m]; bending happens across the thickness, so
            ``I = width * thickness^3 / 12``.
        offset, hub_inertia, name, tip_mass, tip_inertia, damping, hub_friction
            As for :class:`Beam`.
        """
        E = v.positive_float("E", E)
        density = v.positive_float("density", density)
        width = v.positive_float("width", width)
        thickness = v.positive_float("thickness", thickness)
        with np.errstate(over="ignore", under="ignore"):
            EI = np.float64(E) * width * np.float64(thickness) ** 3 / 12.0
            rho = np.float64(density) * width * thickness
        for what, value in (("EI = E width thickness^3 / 12", EI), ("rho", rho)):
            if not (np.isfinite(value) and 1e-300 < value < 1e300):
                raise ValueError(
                    f"{what} = {float(value):g} from E={E:g}, density={density:g}, "
                    f"width={width:g}, thickness={thickness:g} is out of range: give SI units "
                    "(Pa, kg/m^3, m; a thickness in millimetres must be divided by 1000)"
                )
        return cls(
            length=length,
            EI=float(EI),
            rho=float(rho),
            offset=offset,
            hub_inertia=hub_inertia,
            name=name,
            tip_mass=tip_mass,
            tip_inertia=tip_inertia,
            damping=damping,
            hub_friction=hub_friction,
        )

    # -- derived physical quantities ------------------------------------------------------

    @property
    def wave_speed(self) -> float:
        """``c = sqrt(EI / rho)`` [m^2/s]; ``omega_j = c k_j^2``."""
        return math.sqrt(self.EI / self.rho)

    @property
    def mass(self) -> float:
        """Beam mass ``rho l`` [kg]."""
        return self.rho * self.length

    @property
    def second_moment(self) -> float:
        """``int_0^l (x + d)^2 dx`` [m^3]; by Parseval, the limit of ``sum_j b_j^2``."""
        d, l = self.offset, self.length
        return l * (l * l / 3.0 + l * d + d * d)  # ((l + d)^3 - d^3) / 3 without cancellation

    @property
    def has_tip_body(self) -> bool:
        """Whether a tip mass or a tip inertia is attached."""
        return self.tip_mass > 0.0 or self.tip_inertia > 0.0

    @property
    def tip_ratios(self) -> tuple[float, float]:
        """``(mu, kappa) = (M_t / (rho l), J_t / (rho l^3))``, the dimensionless tip body."""
        return (
            self.tip_mass / (self.rho * self.length),
            self.tip_inertia / (self.rho * self.length**3),
        )

    @property
    def rigid_second_moment(self) -> float:
        """``int (x + d)^2 dx + (M_t (l + d)^2 + J_t) / rho`` [m^3].

        The squared norm of the rigid rotation in the inner product of the shapes; by
        Parseval the limit of ``sum_j b_j^2`` (equal to :attr:`second_moment` without a
        tip body).
        """
        l, d = self.length, self.offset
        return self.second_moment + (self.tip_mass * (l + d) ** 2 + self.tip_inertia) / self.rho

    @property
    def total_inertia(self) -> float | None:
        """``J = J0 + rho int (x + d)^2 dx + M_t (l + d)^2 + J_t`` [kg m^2] (or ``None``)."""
        if self.hub_inertia is None:
            return None
        return self.hub_inertia + self.rho * self.rigid_second_moment

    def damping_ratios(self, n: int) -> np.ndarray:
        """``zeta_1..zeta_n`` (read-only); refuses ``n`` beyond a per-mode sequence."""
        n = v.count("n", n)
        if isinstance(self.damping, tuple):
            if len(self.damping) < n:
                raise ValueError(
                    f"damping gives {len(self.damping)} ratios (one per mode) but {n} modes "
                    "were asked for; give one ratio per mode, or a single number for all"
                )
            z = np.array(self.damping[:n], dtype=float)
        else:
            z = np.full(n, float(self.damping))
        z.setflags(write=False)
        return z

    @property
    def root_moment_static(self) -> float:
        """``S_M = M_static(0) / (EI v)``: the static root curvature per unit hub acceleration.

        The load is the inertia of the rigid rotation: ``-rho (x + d) v`` along the beam and
        ``-M_t (l + d) v``, ``-J_t v`` at the tip, so
        ``EI S_M = -(rho (l^3/3 + d l^2/2) + M_t (l + d) l + J_t)`` (docs/theory.md section
        12.6). By the modal expansion of the static deflection it equals
        ``sum_{j>=1} b_j u_j''(0) / omega_j^2``.
        """
        l, d = self.length, self.offset
        m = self.rho * (l**3 / 3.0 + d * l * l / 2.0) + self.tip_mass * (l + d) * l
        return -(m + self.tip_inertia) / self.EI

    @property
    def tip_deflection_static(self) -> float:
        """``S_w``: the static tip deflection per unit hub acceleration [m s^2/rad].

        ``EI S_w = -(rho (11 l^5/120 + d l^4/8) + M_t (l + d) l^3/3 + J_t l^2/2)``, equal to
        ``sum_{j>=1} b_j u_j(l) / omega_j^2`` (docs/theory.md section 12.6).
        """
        l, d = self.length, self.offset
        m = self.rho * (11.0 * l**5 / 120.0 + d * l**4 / 8.0)
        m += self.tip_mass * (l + d) * l**3 / 3.0 + self.tip_inertia * l * l / 2.0
        return -m / self.EI

    # -- modal data -----------------------------------------------------------------------

    def roots(self, n: int) -> np.ndarray:
        """First ``n`` roots ``B_j = k_j l`` of the frequency equation (dimensionless).

        ``cos B cosh B = -1`` without a tip body; with one, the equation of docs/theory.md
        section 12.1.
        """
        n = v.count("n", n)
        if not self.has_tip_body:
            return _roots(n)
        return _tip_roots(n, *self.tip_ratios).copy()

    def eigenvalues(self, n: int) -> np.ndarray:
        """``lambda_j = (B_j / l)^4`` for ``j = 1..n`` [1/m^4]."""
        return (self.roots(n) / self.length) ** 4

    def frequencies(self, n: int) -> np.ndarray:
        """Natural frequencies ``omega_j = sqrt(EI/rho) (B_j/l)^2`` [rad/s]."""
        return self.wave_speed * (self.roots(n) / self.length) ** 2

    def coupling(self, n: int) -> np.ndarray:
        """``b_j = (d u_j'''(0) - u_j''(0)) / k_j^4``, the exact closed form of
        ``-(int_0^l (x + d) u_j dx + (M_t/rho)(l + d) u_j(l) + (J_t/rho) u_j'(l))``.

        Without a tip body this is ``-(2/k_j^2 + 2 d sigma_j / k_j) / sqrt(l)``. It follows
        from integrating ``u'''' = k^4 u`` by parts (the tip terms cancel against the tip
        conditions; docs/theory.md section 12.3); it is never zero for ``d >= 0``.
        """
        return self.modes(n).coupling

    def _coupling(self, B: np.ndarray) -> np.ndarray:
        k = B / self.length
        sigma = 1.0 - _r_factor(B) * np.exp(-B)
        return -(2.0 / k**2 + 2.0 * self.offset * sigma / k) / math.sqrt(self.length)

    def mode_shape(self, j: int, x: object, derivative: int = 0) -> np.ndarray:
        """The normalized shape ``u_j`` or one of its derivatives at positions ``x``.

        Parameters
        ----------
        j : int
            Mode number, ``j >= 1``.
        x : array_like
            Positions along the beam, ``0 <= x <= l`` [m].
        derivative : int
            Order of the x-derivative, 0..4.

        Returns
        -------
        ndarray
            ``d^m u_j / dx^m`` at ``x``, same shape as ``x``; ``int_0^l u_j^2 dx +
            (M_t u_j(l)^2 + J_t u_j'(l)^2)/rho = 1`` and ``u_j''(0) > 0``.
        """
        j = v.count("j", j)
        m = v.count("derivative", derivative, minimum=0, maximum=4)
        xs = self._positions(x)
        return self._shape_rows(j, xs, m)[-1]

    def _positions(self, x: object) -> np.ndarray:
        xs = v.finite_times("x", x)
        tol = 1e-12 * self.length
        if np.any(xs < -tol) or np.any(xs > self.length + tol):
            raise ValueError(f"x must lie in [0, length] = [0, {self.length}]")
        return xs

    def _shape_rows(self, n: int, xs: np.ndarray, m: int) -> np.ndarray:
        if not self.has_tip_body:
            B = _roots(n)
            return np.stack([_shape(b, self.length, xs, m) for b in B])
        B = _tip_roots(n, *self.tip_ratios)
        a, bb, r, norm = _tip_coefficients(B, *self.tip_ratios)
        return np.stack(
            [_tip_shape(B[i], a[i], bb[i], r[i], norm[i], self.length, xs, m) for i in range(n)]
        )

    def modes(self, n: int) -> Modes:
        """All modal data of the first ``n`` modes, computed once."""
        n = v.count("n", n)
        l = self.length
        zeta = self.damping_ratios(n)
        if self.has_tip_body:
            mu, kappa = self.tip_ratios
            B = _tip_roots(n, mu, kappa).copy()
            a, bb, r, norm = _tip_coefficients(B, mu, kappa)
            k = B / l
            sigma = -bb / a
            e = np.exp(-B)
            s, c = np.sin(B), np.cos(B)
            scale = 1.0 / (math.sqrt(l) * norm)
            tip = (0.5 * r + 0.5 * (a - bb) * e - a * c - bb * s) * scale
            slope = k * (0.5 * r - 0.5 * (a - bb) * e + a * s - bb * c) * scale
            curvature = 2.0 * a * k**2 * scale
            with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                omega = self.wave_speed * k**2
                eigenvalues = k**4
                coupling = -(2.0 * a / k**2 - 2.0 * self.offset * bb / k) * scale
        else:
            B = _roots(n)
            k = B / l
            r = _r_factor(B)
            sigma = 1.0 - r * np.exp(-B)
            tip = np.array([_shape(b, l, np.array([l]), 0)[0] for b in B])
            slope = np.array([_shape(b, l, np.array([l]), 1)[0] for b in B])
            curvature = 2.0 * k**2 / math.sqrt(l)
            with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                omega = self.wave_speed * k**2
                eigenvalues = k**4
                coupling = self._coupling(B)
        if not (
            np.all(np.isfinite(omega))
            and np.all(omega > 0)
            and np.all(np.isfinite(coupling))
            and np.all(np.isfinite(eigenvalues))
            and np.all(eigenvalues > 0)
        ):
            raise ValueError(
                f"the parameters of this beam (length={self.length!r}, EI={self.EI!r}, "
                f"rho={self.rho!r}) give frequencies, eigenvalues (B_j/length)^4 or "
                f"couplings outside float64 for {n} modes; use SI units of ordinary size"
            )
        return Modes(
            beam=self,
            roots=B,
            wavenumbers=k,
            eigenvalues=eigenvalues,
            frequencies=omega,
            coupling=coupling,
            sigma=sigma,
            tip=tip,
            root_curvature=curvature,
            tip_slope=slope,
            damping=zeta,
        )

    def shapes(self, n: int, x: object, derivative: int = 0) -> np.ndarray:
        """Shapes of modes ``1..n`` at ``x``: an array of shape ``(n,) + x.shape``."""
        n = v.count("n", n)
        m = v.count("derivative", derivative, minimum=0, maximum=4)
        xs = self._positions(x)
        return self._shape_rows(n, xs, m)


def damping_ratios(name: str, value: object) -> float | tuple[float, ...]:
    """A modal damping ratio, or a sequence of them, each finite and in ``[0, 1)``."""
    if isinstance(value, (list, tuple, np.ndarray)):
        arr = v.real_array(name, value)
        if arr.ndim != 1 or arr.size == 0:
            raise ValueError(f"{name} must be a number or a non-empty sequence of numbers")
        if arr.size > v.MAX_MODES:
            raise ValueError(f"{name} must have at most {v.MAX_MODES} entries")
        out = tuple(float(z) for z in arr)
    else:
        out = (v.real_float(name, value),) if not isinstance(value, str) else None
        if out is None:
            raise ValueError(f"{name} must be a real number, got {value!r}")
    for j, z in enumerate(out):
        where = (
            ""
            if len(out) == 1 and not isinstance(value, (list, tuple, np.ndarray))
            else (f" (mode {j + 1})")
        )
        if not math.isfinite(z):
            raise ValueError(f"{name} must be finite{where}, got {z!r}")
        if not 0.0 <= z < 1.0:
            raise ValueError(
                f"{name} must satisfy 0 <= zeta < 1 (an underdamped mode){where}, got {z!r}"
            )
    if isinstance(value, (list, tuple, np.ndarray)):
        return out
    return out[0]


def hub_friction(name: str, value: object) -> tuple[float, float]:
    """``(viscous, coulomb)``, both finite and >= 0."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, np.ndarray)):
        raise ValueError(
            f"{name} must be a pair (viscous [N m s/rad], coulomb [N m]), got {value!r}"
        )
    if len(value) != 2:
        raise ValueError(
            f"{name} must be a pair (viscous [N m s/rad], coulomb [N m]), got {len(value)} values"
        )
    visc = v.nonnegative_float(f"{name}[0] (viscous)", value[0])
    coul = v.nonnegative_float(f"{name}[1] (coulomb)", value[1])
    return (visc, coul)


# -- a tip body --------------------------------------------------------------------------------


def _tip_equation(B: np.ndarray, mu: float, kappa: float) -> np.ndarray:
    """The frequency equation with a tip body, divided by ``cosh B (1 + mu B + kappa B^3 +
    mu kappa B^4)`` so that it is O(1) for every ``B`` (docs/theory.md section 12.1)."""
    sech = _sech(B)
    th = np.tanh(B)
    c, s = np.cos(B), np.sin(B)
    val = (
        sech
        + c
        + mu * B * (c * th - s)
        - kappa * B**3 * (c * th + s)
        + mu * kappa * B**4 * (sech - c)
    )
    return val / (1.0 + mu * B + kappa * B**3 + mu * kappa * B**4)


@lru_cache(maxsize=64)
def _tip_roots_cached(n: int, mu: float, kappa: float) -> np.ndarray:
    # The scaled equation oscillates with period 2 pi in B and has one root in every
    # interval of length pi asymptotically; a grid of pi/64 (geometric near 0, where a
    # heavy tip mass puts the first root at (3/mu)^(1/4)) brackets each root, which
    # vectorized bisection then refines to the last bit.
    first = min(1.0, (3.0 / max(mu, 1e-300)) ** 0.25, (1.0 / max(kappa, 1e-300)) ** (1 / 3))
    hi = (n + 2) * math.pi + 1.0
    grid = np.concatenate(
        [np.geomspace(1e-3 * first, 1.0, 400)[:-1], np.arange(1.0, hi, math.pi / 64.0)]
    )
    g = _tip_equation(grid, mu, kappa)
    idx = np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)
    if idx.size < n:  # pragma: no cover - the grid always holds n + 1 roots
        raise RuntimeError(f"found only {idx.size} roots of the tip-body frequency equation")
    idx = idx[:n]
    lo, up = grid[idx].copy(), grid[idx + 1].copy()
    glo = g[idx]
    for _ in range(80):
        mid = 0.5 * (lo + up)
        gm = _tip_equation(mid, mu, kappa)
        left = np.sign(gm) == np.sign(glo)
        lo = np.where(left, mid, lo)
        glo = np.where(left, gm, glo)
        up = np.where(left, up, mid)
        if np.all(up - lo <= 2.0 * np.spacing(up)):
            break
    out = 0.5 * (lo + up)
    out.setflags(write=False)
    return out


def _tip_roots(n: int, mu: float, kappa: float) -> np.ndarray:
    return _tip_roots_cached(int(n), float(mu), float(kappa))


def _tip_coefficients(B: np.ndarray, mu: float, kappa: float):
    """``(a, b, r, norm)`` of the shapes ``U(X) = (r/2) e^{X - B} + ((a - b)/2) e^{-X}
    - a cos X - b sin X`` (``X = k x``, ``a + b = r e^{-B}``), every number O(1).

    ``(a, b, r)`` is the null vector of the three conditions (the relation ``a + b = r
    e^{-B}`` and the two scaled tip conditions), taken as the largest of the three cross
    products of pairs of rows. ``norm^2 = (int_0^l U^2 dx + (M_t U(l)^2 + J_t k^2
    U'(l)^2)/rho) / l`` is the closed form of section 12.2, and the sign makes ``a > 0``
    (``u''(0) = 2 a k^2 > 0``).
    """
    e = np.exp(-B)
    c, s = np.cos(B), np.sin(B)
    kb3 = kappa * B**3
    mb = mu * B
    row0 = np.stack([np.ones_like(B), np.ones_like(B), -e], axis=-1)
    row1 = (
        np.stack(
            [
                0.5 * e + c - kb3 * (s - 0.5 * e),
                s - 0.5 * e - kb3 * (0.5 * e - c),
                0.5 - 0.5 * kb3,
            ],
            axis=-1,
        )
        / (1.0 + kb3)[:, None]
    )
    row2 = (
        np.stack(
            [
                -0.5 * e - s + mb * (0.5 * e - c),
                0.5 * e + c - mb * (0.5 * e + s),
                0.5 + 0.5 * mb,
            ],
            axis=-1,
        )
        / (1.0 + mb)[:, None]
    )
    crosses = np.stack([np.cross(row0, row1), np.cross(row0, row2), np.cross(row1, row2)])
    sizes = np.linalg.norm(crosses, axis=-1)  # (3, n)
    best = np.argmax(sizes, axis=0)
    vec = crosses[best, np.arange(B.size)]
    vec = vec / np.linalg.norm(vec, axis=-1)[:, None]
    a, b, r = vec[:, 0], vec[:, 1], vec[:, 2]
    # values at X = B
    p = a - b
    U = 0.5 * r + 0.5 * p * e - a * c - b * s
    U1 = 0.5 * r - 0.5 * p * e + a * s - b * c
    U2 = 0.5 * r + 0.5 * p * e + a * c + b * s
    U3 = 0.5 * r - 0.5 * p * e - a * s + b * c
    # int_0^l U^2 dx / l = (3 U U''' - U' U'')/(4 B) + (U''^2 - 2 U' U''' + U^2)/4
    integral = (3.0 * U * U3 - U1 * U2) / (4.0 * B) + (U2 * U2 - 2.0 * U1 * U3 + U * U) / 4.0
    norm = np.sqrt(integral + mu * U * U + kappa * B * B * U1 * U1)
    sign = np.where(a < 0, -1.0, 1.0)
    return a * sign, b * sign, r * sign, norm


def _tip_shape(
    B: float, a: float, b: float, r: float, norm: float, l: float, x: np.ndarray, m: int
) -> np.ndarray:
    """``d^m/dx^m u(x)`` of a tip-body mode from :func:`_tip_coefficients` (all terms O(1))."""
    k = B / l
    kx = k * x
    grow = 0.5 * r * np.exp(kx - B)
    decay = 0.5 * (a - b) * np.exp(-kx)
    cs, sn = np.cos(kx), np.sin(kx)
    cos_m = (cs, -sn, -cs, sn, cs)[m]
    sin_m = (sn, cs, -sn, -cs, sn)[m]
    val = grow + (-1.0) ** m * decay - a * cos_m - b * sin_m
    return k**m * val / (math.sqrt(l) * norm)


def _shape(B: float, l: float, x: np.ndarray, m: int) -> np.ndarray:
    """``d^m/dx^m u(x)`` for the mode with root ``B`` on a beam of length ``l``.

    ``u = [r e^{k x - B}/2 + (1 + sigma) e^{-k x}/2 - cos kx + sigma sin kx] / sqrt(l)``
    with ``r = (1 - sigma) e^B``; every term is O(1), so nothing cancels.
    """
    k = B / l
    r = float(_r_factor(np.array([B]))[0])
    sigma = 1.0 - r * math.exp(-B)
    kx = k * x
    grow = 0.5 * r * np.exp(kx - B)
    decay = 0.5 * (1.0 + sigma) * np.exp(-kx)
    c, s = np.cos(kx), np.sin(kx)
    # d^m cos = k^m cos(kx + m pi/2), d^m sin = k^m sin(kx + m pi/2), exact phase shifts
    cos_m = (c, -s, -c, s, c)[m]
    sin_m = (s, c, -s, -c, s)[m]
    val = grow + (-1.0) ** m * decay - cos_m + sigma * sin_m
    return k**m * val / math.sqrt(l)


def lab_arm() -> Beam:
    """The built-in default beam: a classic flexible-manipulator laboratory arm.

    A 1 m strip of aluminium (E = 69 GPa, density 2700 kg/m^3, the handbook values for
    6061-T6) with a 50 mm x 4 mm cross-section, bending in its flexible direction
    (I = w t^3 / 12 = 2.667e-10 m^4, so EI = 18.4 N m^2 and rho = 0.54 kg/m). It is clamped
    0.04 m from the motor axis, to a hub of inertia J0 = 0.1 kg m^2 (motor rotor, clamp and
    hub disk). These proportions are those of the single-link flexible arms used in control
    laboratories since the 1980s: a first mode of about 3.3 Hz well inside a motor's
    bandwidth, and a beam inertia (0.20 kg m^2 about the axis) twice the hub's.
    """
    return Beam.from_material(
        length=1.0,
        E=69e9,
        density=2700.0,
        width=0.05,
        thickness=0.004,
        offset=0.04,
        hub_inertia=0.1,
        name="lab-arm",
    )


#: First clamped-free root ``B_1`` (docs/theory.md section 2.4).
_B1 = 1.8751040687119612


def rotary_flexible_link() -> Beam:
    """A rotary flexible-link teaching rig, with its measured damping and hub friction.

    The numbers are those of the common rotary servo with a flexible-link module, as given
    in its public setup scripts: a 0.419 m aluminium link of 0.065 kg, a first mode of
    18.49 rad/s with a damping ratio of 0.034, a hub (servo load) inertia of
    2.087e-3 kg m^2 and a viscous hub friction of 0.015 N m s/rad (no Coulomb friction is
    given; none is assumed).

    A consistent uniform section is derived from them (docs/theory.md section 12.7):
    ``rho = m / l = 0.15513 kg/m``, and the clamped-free first mode
    ``omega_1 = (B_1/l)^2 sqrt(EI/rho)`` gives ``EI = rho (omega_1 l^2 / B_1^2)^2 =
    0.13223 N m^2``. (For aluminium, E = 69 GPa and 2700 kg/m^3, that is a strip about
    91 mm x 0.63 mm.) The link is taken clamped on the axis (``d = 0``), and the measured
    damping ratio is applied to every mode.
    """
    length, mass, omega1 = 0.419, 0.065, 18.49
    rho = mass / length
    EI = rho * (omega1 * length * length / (_B1 * _B1)) ** 2
    return Beam(
        length=length,
        EI=EI,
        rho=rho,
        offset=0.0,
        hub_inertia=2.087e-3,
        name="rotary-flexible-link",
        damping=0.034,
        hub_friction=(0.015, 0.0),
    )
