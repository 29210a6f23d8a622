"""The clamped-free Euler-Bernoulli beam on a hub: physical parameters and exact modal data.

The eigenproblem is ``u'''' = lambda u`` on ``(0, l)`` with ``u(0) = u'(0) = 0`` (clamped to
the hub) and ``u''(l) = u'''(l) = 0`` (free tip). Its eigenvalues are ``lambda_j = (B_j/l)^4``
where ``B_j`` is the j-th positive root of ``cos B cosh B = -1``.

Everything here is evaluated in float64 without the cancellation of the textbook formula
``cosh kx - cos kx - sigma (sinh kx - sin kx)``, which is useless from mode 12 on: the
growing and decaying exponentials are separated and the tiny factor ``1 - sigma`` is
carried as ``r = (1 - sigma) e^B``, an O(1) number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _validate as v

__all__ = ["Beam", "Modes", "lab_arm"]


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
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")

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
        offset, hub_inertia, name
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
    def total_inertia(self) -> float | None:
        """``J = J0 + rho int_0^l (x + d)^2 dx`` [kg m^2], or ``None`` without ``hub_inertia``."""
        if self.hub_inertia is None:
            return None
        return self.hub_inertia + self.rho * self.second_moment

    # -- modal data -----------------------------------------------------------------------

    def roots(self, n: int) -> np.ndarray:
        """First ``n`` roots ``B_j`` of ``cos B cosh B = -1`` (dimensionless)."""
        return _roots(v.count("n", n))

    def eigenvalues(self, n: int) -> np.ndarray:
        """``lambda_j = (B_j / l)^4`` for ``j = 1..n`` [1/m^4]."""
        return (self.roots(n) / self.length) ** 4

    def frequencies(self, n: int) -> np.ndarray:
        """Natural frequencies ``omega_j = sqrt(EI/rho) (B_j/l)^2`` [rad/s]."""
        return self.wave_speed * (self.roots(n) / self.length) ** 2

    def coupling(self, n: int) -> np.ndarray:
        """``b_j = -int_0^l (x + d) u_j dx = -(2/k_j^2 + 2 d sigma_j / k_j) / sqrt(l)``.

        The closed form follows from integrating ``u'''' = lambda u`` by parts; it is never
        zero for ``d >= 0``.
        """
        B = self.roots(n)
        return self._coupling(B)

    def _coupling(self, B: np.ndarray) -> np.ndarray:
        k = B / self.length
        sigma = 1.0 - _r_factor(B) * np.exp(-B)
        return -(2.0 / k**2 + 2.0 * self.offset * sigma / k) / math.sqrt(self.length)

    def mode_shape(self, j: int, x: object, derivative: int = 0) -> np.ndarray:
        """The L2-normalized shape ``u_j`` or one of its derivatives at positions ``x``.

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
            ``d^m u_j / dx^m`` at ``x``, same shape as ``x``; ``int_0^l u_j^2 dx = 1`` and
            ``u_j''(0) > 0``.
        """
        j = v.count("j", j)
        m = v.count("derivative", derivative, minimum=0, maximum=4)
        xs = self._positions(x)
        B = float(_roots(j)[-1])
        return _shape(B, self.length, xs, m)

    def _positions(self, x: object) -> np.ndarray:
        xs = v.finite_times("x", x)
        tol = 1e-12 * self.length
        if np.any(xs < -tol) or np.any(xs > self.length + tol):
            raise ValueError(f"x must lie in [0, length] = [0, {self.length}]")
        return xs

    def modes(self, n: int) -> Modes:
        """All modal data of the first ``n`` modes, computed once."""
        n = v.count("n", n)
        B = _roots(n)
        l = self.length
        k = B / l
        r = _r_factor(B)
        sigma = 1.0 - r * np.exp(-B)
        tip = np.array([_shape(b, l, np.array([l]), 0)[0] for b in B])
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            omega = self.wave_speed * k**2
            coupling = self._coupling(B)
        if not (
            np.all(np.isfinite(omega)) and np.all(omega > 0) and np.all(np.isfinite(coupling))
        ):
            raise ValueError(
                f"the parameters of this beam (length={self.length!r}, EI={self.EI!r}, "
                f"rho={self.rho!r}) give frequencies or couplings outside float64 for {n} "
                "modes; use SI units of ordinary size"
            )
        return Modes(
            beam=self,
            roots=B,
            wavenumbers=k,
            eigenvalues=k**4,
            frequencies=omega,
            coupling=coupling,
            sigma=sigma,
            tip=tip,
            root_curvature=2.0 * k**2 / math.sqrt(l),
        )

    def shapes(self, n: int, x: object, derivative: int = 0) -> np.ndarray:
        """Shapes of modes ``1..n`` at ``x``: an array of shape ``(n,) + x.shape``."""
        n = v.count("n", n)
        m = v.count("derivative", derivative, minimum=0, maximum=4)
        xs = self._positions(x)
        B = _roots(n)
        return np.stack([_shape(b, self.length, xs, m) for b in B])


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
