"""A stand-in beam with a tip body, for testing the nonlinear model's tip terms.

Until :class:`hubbeam.Beam` carries ``tip_mass`` and ``tip_inertia`` itself, this subclass adds
them with the exact clamped modes of a beam with a tip body (docs/theory.md section 10.1),
computed here from the textbook form ``u = A (cosh kx - cos kx) + B (sinh kx - sin kx)``
(adequate in float64 for the first few modes): the roots of the 2 x 2 boundary determinant,
shapes normalized in ``int u^2 + (M_t/rho) u(l)^2 + (J_t/rho) u'(l)^2 = 1``, the couplings with
the tip's terms, and the total inertia with ``M_t (l + d)^2 + J_t``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from hubbeam import Beam
from hubbeam.beam import Modes

HAS_TIP = "tip_mass" in {f.name for f in dataclasses.fields(Beam)}


def _parts(k: float, x: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """m-th derivatives of ``cosh kx - cos kx`` and ``sinh kx - sin kx``."""
    kx = k * x
    ch, sh, c, s = np.cosh(kx), np.sinh(kx), np.cos(kx), np.sin(kx)
    hyp = (ch, sh)[m % 2]
    hyp2 = (sh, ch)[m % 2]
    trig_c = (c, -s, -c, s)[m % 4]
    trig_s = (s, c, -s, -c)[m % 4]
    return k**m * (hyp - trig_c), k**m * (hyp2 - trig_s)


@dataclasses.dataclass(frozen=True)
class TipBeam(Beam):
    """:class:`hubbeam.Beam` with a tip body (a test stand-in)."""

    tip_mass: float = 0.0
    tip_inertia: float = 0.0

    def _rows(self, k: float) -> np.ndarray:
        l, rho = self.length, self.rho
        xl = np.array([l])
        a2, b2 = _parts(k, xl, 2)
        a1, b1 = _parts(k, xl, 1)
        a3, b3 = _parts(k, xl, 3)
        a0, b0 = _parts(k, xl, 0)
        jt, mt = self.tip_inertia / rho, self.tip_mass / rho
        return np.array(
            [
                [a2[0] - jt * k**4 * a1[0], b2[0] - jt * k**4 * b1[0]],
                [a3[0] + mt * k**4 * a0[0], b3[0] + mt * k**4 * b0[0]],
            ]
        )

    def _det(self, k: float) -> float:
        r = self._rows(k)
        return float(np.linalg.det(r)) / math.cosh(k * self.length) ** 2

    def _wavenumbers(self, n: int) -> np.ndarray:
        l = self.length
        ks = np.linspace(1e-3, (n + 1.5) * math.pi / l, 4000 * (n + 2))
        vals = np.array([self._det(k) for k in ks])
        out = []
        for i in np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:])):
            out.append(brentq(self._det, ks[i], ks[i + 1], xtol=1e-15, rtol=1e-15))
            if len(out) == n:
                break
        return np.array(out)

    def _coeffs(self, k: float) -> tuple[float, float]:
        r = self._rows(k)
        a, b = -r[0, 1], r[0, 0]  # the first row's null vector
        x, w = np.polynomial.legendre.leggauss(80)
        xs = 0.5 * self.length * (x + 1.0)
        ws = 0.5 * self.length * w
        pa, pb = _parts(k, xs, 0)
        u = a * pa + b * pb
        ua, ub = _parts(k, np.array([self.length]), 0)
        da, db = _parts(k, np.array([self.length]), 1)
        ul, dl = a * ua[0] + b * ub[0], a * da[0] + b * db[0]
        norm = (
            ws @ u**2 + (self.tip_mass / self.rho) * ul**2 + (self.tip_inertia / self.rho) * dl**2
        )
        c2a, c2b = _parts(k, np.array([0.0]), 2)
        sign = math.copysign(1.0, a * c2a[0] + b * c2b[0])
        s = sign / math.sqrt(norm)
        return a * s, b * s

    def shapes(self, n: int, x: object, derivative: int = 0) -> np.ndarray:
        xs = np.asarray(x, dtype=float)
        out = []
        for k in self._wavenumbers(n):
            a, b = self._coeffs(k)
            pa, pb = _parts(k, xs, derivative)
            out.append(a * pa + b * pb)
        return np.stack(out)

    def modes(self, n: int) -> Modes:
        k = self._wavenumbers(n)
        l, d, rho = self.length, self.offset, self.rho
        x, w = np.polynomial.legendre.leggauss(80)
        xs = 0.5 * l * (x + 1.0)
        ws = 0.5 * l * w
        u = self.shapes(n, xs)
        tip = self.shapes(n, np.array([l]))[:, 0]
        slope = self.shapes(n, np.array([l]), 1)[:, 0]
        b = -(u @ (ws * (xs + d)) + (self.tip_mass / rho) * (l + d) * tip)
        b -= (self.tip_inertia / rho) * slope
        return Modes(
            beam=self,
            roots=k * l,
            wavenumbers=k,
            eigenvalues=k**4,
            frequencies=self.wave_speed * k**2,
            coupling=b,
            sigma=np.zeros(n),
            tip=tip,
            root_curvature=self.shapes(n, np.array([0.0]), 2)[:, 0],
        )

    @property
    def total_inertia(self) -> float | None:
        if self.hub_inertia is None:
            return None
        l, d = self.length, self.offset
        tip = self.tip_mass * (l + d) ** 2 + self.tip_inertia
        return self.hub_inertia + self.rho * self.second_moment + tip


def tip_lab_arm(tip_mass: float = 0.1, tip_inertia: float = 2e-4):
    """The lab arm with a tip body: the real Beam if it has the fields, else the stand-in."""
    from hubbeam import lab_arm

    arm = lab_arm()
    cls = Beam if HAS_TIP else TipBeam
    fields = {
        f.name: getattr(arm, f.name)
        for f in dataclasses.fields(Beam)
        if f.name not in ("tip_mass", "tip_inertia")
    }
    return cls(**fields, tip_mass=tip_mass, tip_inertia=tip_inertia)
