"""The Brunovsky canonical form of the hub-beam model (2.1): Theorem 1, corrected.

For the model ``x' = A x + b v`` of :mod:`hubbeam.model` (``n = 2N + 2`` states, state order
``(xi_0, eta_0, xi_1, eta_1, ..., xi_N, eta_N)``) a row vector ``h`` with ``h A^k b = 0`` for
``k = 0..2N`` and ``alpha = h A^{2N+1} b != 0`` gives the transformation

    x~ = Phi x,   Phi = [h; h A; ...; h A^{2N+1}],   v~ = alpha v + beta xi,

that turns (2.1) into a chain of ``2N + 2`` integrators, ``x~_k' = x~_{k+1}``,
``x~_{n-1}' = v~``. Equivalently ``Phi A Phi^{-1} = A_c`` and ``Phi b = alpha e_n`` with the
companion matrix ``A_c`` of the characteristic polynomial of ``A``,

    p(s) = det(s I - A) = s^2 prod_j (s^2 + omega_j^2) = s^{2N+2} + sum_{p=1}^N gamma_p s^{2p},

so ``gamma_p = e_{N+1-p}(omega_1^2, ..., omega_N^2)`` (elementary symmetric). Convention: ``A_c``
has ones on the superdiagonal and last row ``(-a_0, -a_1, ..., -a_{n-1})`` where
``p(s) = s^n + sum_k a_k s^k``; for (2.1) ``a_{2p} = gamma_p`` and every other ``a_k`` is zero,
so the last row of ``A_c`` is ``-gamma_p`` in column ``2p`` (0-based) and zero elsewhere. These
``gamma_p`` are the coefficients of the steering formula (3.11),
``v = alpha^{-1} (D^{2N+2} + sum_p gamma_p D^{2p}) y``.

Errata of the source paper (A. L. Zuev, "Control of elastic vibrations using the canonical
form"), all verified here in exact rational arithmetic:

1. **(3.6), the coefficients c_j: sign error (-1)^N.** The printed
   ``c_j = c_0/(omega_j b_j) prod_{i!=j} omega_i^2/(omega_j^2 - omega_i^2)`` solves the
   Vandermonde system of the proof only for even ``N``. For odd ``N`` it gives
   ``h A b = 2 c_0 != 0``, so ``Phi b`` is not ``alpha e_n`` and the transformation does not
   produce the Brunovsky form (a rest-to-rest maneuver built on it lands on ``-x1``). Correct:
   ``c_j = -c_0/(omega_j b_j) prod_{i!=j} omega_i^2/(omega_i^2 - omega_j^2)``.
2. **(3.4), alpha: the same sign error (-1)^N**, consistent with the printed c_j; the formula
   must also be read with ``omega_j^{2N}`` outside the product over ``i != j``. Correct:
   ``alpha = c_0 prod_j omega_j^2``.
3. **(3.13), gamma_p: notation only**: read with ``omega_k^{2N}`` outside the product over
   ``l != k``; the value is then ``e_{N+1-p}(omega^2)``, which is correct.
4. **(3.12), the boundary value of y': typo** ``eta_j^0`` for ``eta_0^i``:
   ``y'(t_i) = c_0 eta_0^i + sum_j c_j omega_j eta_j^i``.

(3.3), (3.8), ``beta`` in (3.4) and ``det Phi`` are correct as printed.

Arithmetic. Float64 model data are exact binary rationals, so every quantity is evaluated
*exactly* with :class:`flint.fmpq` (``precision="exact"``), or in :class:`flint.arb` ball
arithmetic with a given number of bits. Entries of ``Phi`` leave the float64 range from about
``N = 38`` for the unit beam; the form therefore keeps them exact or multiprecision and the
``*_float64()`` accessors raise :class:`Float64RangeError` instead of returning inf, nan or a
silent zero.
"""

from __future__ import annotations

import contextlib
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Union

import numpy as np
from flint import arb, arb_mat, fmpq, fmpq_mat, fmpz

from . import _validate as val
from .errors import PrecisionError, UncontrollableError
from .numerics import working_precision
from .policy import parse_precision

__all__ = [
    "BrunovskyForm",
    "Float64RangeError",
    "Residuals",
    "brunovsky",
    "estimate_bits",
]

Scalar = Union[fmpq, arb]  # noqa: UP007 - flint types, kept readable in signatures
Matrix = Union[fmpq_mat, arb_mat]  # noqa: UP007

#: ``precision="auto"`` uses exact rationals up to this many modes (explicit method). The
#: exact form costs about 0.3 s at N = 100 and 2.5 s at N = 200 (the entries of Phi have
#: about 23 000 bits at N = 100).
AUTO_EXACT_EXPLICIT_MAX_MODES = 120
#: ``precision="auto"`` uses exact rationals up to this many modes (generic method): the
#: exact solve with the controllability matrix costs about 0.9 s at N = 30, 3 s at N = 50.
AUTO_EXACT_GENERIC_MAX_MODES = 30
#: How often ``precision="auto"`` doubles the working precision of the generic method when
#: the controllability matrix is numerically singular before giving up.
_AUTO_RETRIES = 3

_FLOAT_MAX = np.finfo(float).max
_FLOAT_TINY = np.finfo(float).tiny  # smallest normal float64
_SMALLEST = math.ldexp(1.0, -1074)  # smallest positive float64


class Float64RangeError(PrecisionError, OverflowError):
    """A value of the canonical form cannot be represented in float64.

    Raised by the ``*_float64`` accessors when an entry overflows (``|x| > 1.8e308``), would
    underflow to zero or a subnormal, or (for ball arithmetic) is not known to float64
    accuracy. Subclass of both :class:`~hubbeam.errors.PrecisionError` and
    :class:`OverflowError`.
    """


# -- scalar helpers ------------------------------------------------------------------------


def _to_fmpq(x: object) -> fmpq:
    """An exact rational from a float (exact binary value), int, Fraction or fmpq."""
    if isinstance(x, fmpq):
        return x
    if isinstance(x, bool):
        raise TypeError("a boolean is not a number here")
    if isinstance(x, numbers.Integral):
        return fmpq(int(x))
    if isinstance(x, Fraction):
        return fmpq(x.numerator, x.denominator)
    if isinstance(x, numbers.Real):
        xf = float(x)
        if not math.isfinite(xf):
            raise ValueError(f"not a finite number: {x!r}")
        f = Fraction(xf)
        return fmpq(f.numerator, f.denominator)
    raise TypeError(f"expected a real number, got {type(x).__name__}")


def _arb_mid_fmpq(x: arb) -> fmpq:
    """The midpoint of a ball as an exact rational."""
    m, e = x.mid().man_exp()
    m, e = int(m), int(e)
    return fmpq(m * 2**e) if e >= 0 else fmpq(m, 2 ** (-e))


def _exact(x: Scalar) -> fmpq:
    """``x`` itself if rational, else the midpoint of the ball, exactly."""
    return x if isinstance(x, fmpq) else _arb_mid_fmpq(x)


def _is_zero(x: Scalar) -> bool:
    return x == 0 if isinstance(x, fmpq) else bool(x.is_zero())


def _upper_float(x: Scalar) -> float:
    """An upper bound of ``|x|`` as a float: tiny nonzero values become the smallest float."""
    if isinstance(x, fmpq):
        if x == 0:
            return 0.0
        with _working_precision(64):
            u = abs(arb(x)).upper()
    else:
        u = abs(x).upper()
    if u.is_zero():
        return 0.0
    if not u.is_finite() or u > arb(_FLOAT_MAX):
        return math.inf
    f = float(u)
    # round up to be an upper bound; keep nonzero values visible
    return max(math.nextafter(f, math.inf), _SMALLEST)


def _to_float64(x: Scalar, what: str) -> float:
    """``x`` as a float64, or :class:`Float64RangeError` if it does not fit (never inf/nan)."""
    if isinstance(x, arb):
        if not x.is_finite():
            raise Float64RangeError(f"{what} is not finite at the working precision")
        mid = x.mid()
        if not x.rad().is_zero():
            if mid.is_zero() or x.rad() > abs(mid) * arb(2.0**-53):
                raise Float64RangeError(
                    f"{what} = {x.str(5)} is not known to float64 accuracy; use more bits"
                )
        q = _arb_mid_fmpq(x)
    else:
        q = x
    return _fmpq_to_float64(q, x, what)


def _fmpq_to_float64(q: fmpq, x: Scalar, what: str) -> float:
    """An exact rational as a float64; overflow and underflow of a nonzero are errors."""
    if q == 0:
        return 0.0
    try:
        f = float(Fraction(int(q.p), int(q.q)))
    except OverflowError:
        f = math.inf
    if math.isinf(f):
        raise Float64RangeError(
            f"{what} = {_fmt(x)} overflows float64 (max 1.8e308); keep the exact or "
            "multiprecision value (fewer modes, or rescale time/frequencies)"
        )
    if abs(f) < _FLOAT_TINY:
        raise Float64RangeError(
            f"{what} = {_fmt(x)} underflows float64 (min normal 2.2e-308); keep the exact or "
            "multiprecision value"
        )
    return f


def _fmt(x: Scalar) -> str:
    with _working_precision(64):
        return (arb(x) if isinstance(x, fmpq) else x).str(5, radius=False)


def _working_precision(bits: int):
    """python-flint's working precision for a block (:mod:`hubbeam.numerics`)."""
    return working_precision(bits)


# -- the linear system as exact sparse data ------------------------------------------------


@dataclass(frozen=True)
class _System:
    """``A`` (sparse, by columns) and ``b`` of a single-input system, exact rationals."""

    n: int
    cols: tuple[tuple[tuple[int, fmpq], ...], ...]  # cols[j] = ((k, A[k, j]), ...)
    rows: tuple[tuple[tuple[int, fmpq], ...], ...]  # rows[i] = ((j, A[i, j]), ...)
    b: tuple[fmpq, ...]
    dense: fmpq_mat

    @classmethod
    def from_model(cls, model: Any) -> _System:
        if not (hasattr(model, "A") and hasattr(model, "B")):
            raise TypeError(
                "method='generic' needs a model with A and B (a HubBeam or a python-control "
                f"StateSpace), got {type(model).__name__}"
            )
        a = np.asarray(model.A, dtype=float)
        bb = np.asarray(model.B, dtype=float).reshape(-1)
        n = a.shape[0]
        if a.shape != (n, n) or bb.shape != (n,) or n < 1:
            raise ValueError(
                f"need a square A and a single input b, got A {a.shape}, b {np.shape(model.B)}"
            )
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(bb))):
            raise UncontrollableError("A and b must be finite")
        qa = [[_to_fmpq(v) if v != 0 else fmpq(0) for v in row] for row in a]
        cols = tuple(tuple((k, qa[k][j]) for k in range(n) if qa[k][j] != 0) for j in range(n))
        rows = tuple(tuple((j, qa[i][j]) for j in range(n) if qa[i][j] != 0) for i in range(n))
        return cls(n, cols, rows, tuple(_to_fmpq(v) for v in bb), fmpq_mat(qa))

    def row_times_a(self, row: Sequence[Scalar]) -> list[Scalar]:
        """``row A`` for a row vector (exact or ball entries)."""
        zero = row[0] * 0
        out = []
        for col in self.cols:
            s = zero
            for k, akj in col:
                if not _is_zero(row[k]):
                    s = s + row[k] * akj
            out.append(s)
        return out

    def a_times_vec(self, vec: Sequence[fmpq]) -> list[fmpq]:
        """``A v`` for a column vector of exact rationals."""
        out = []
        for r in self.rows:
            s = fmpq(0)
            for j, aij in r:
                if vec[j] != 0:
                    s += aij * vec[j]
            out.append(s)
        return out


# -- results -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Residuals:
    """How well a :class:`BrunovskyForm` satisfies its definition (all relative, >= 0).

    Every value is a rigorous upper bound, evaluated on the stored numbers themselves (exactly
    for rational forms; for ball forms on the exact midpoints), so ``0.0`` means *exactly*
    zero. Nonzero values below the float64 range are reported as ``5e-324``.

    Attributes
    ----------
    similarity : float
        ``max_ij |Phi A Phi^{-1} - A_c|_ij / w_ij`` with ``w_ij = |A_c[i, j]|`` where that is
        nonzero and the largest ``|A_c[i, :]|`` of the row otherwise (entrywise relative for
        the ``gamma_p``, row-relative for the zeros).
    input : float
        ``max_k |(Phi b - alpha e_n)_k| / sum_i |Phi_ki b_i|`` (relative to the terms that
        cancel; the last row relative to ``max(|alpha|, sum_i |Phi_ki b_i|)``).
    conditions : float
        ``max_{k=0..2N} |h A^k b| / sum_i |h_i (A^k b)_i|``, computed from ``h`` alone.
    exact : bool
        True if every value was computed in exact rational arithmetic.
    similarity_bits : int or None
        Bits of ball arithmetic used to apply ``Phi^{-1}`` (None when ``Phi A - A_c Phi`` was
        exactly zero, so no inverse was needed).
    """

    similarity: float
    input: float
    conditions: float
    exact: bool
    similarity_bits: int | None = None

    @property
    def worst(self) -> float:
        """The largest of the three residuals."""
        return max(self.similarity, self.input, self.conditions)


@dataclass(frozen=True, eq=False)
class BrunovskyForm:
    """The Brunovsky canonical form ``x~ = Phi x``, ``v~ = alpha v + beta xi`` of (2.1).

    Build it with :func:`brunovsky`. The numbers are exact rationals (:class:`flint.fmpq`,
    ``precision == "exact"``) or :class:`flint.arb` balls (``precision`` = bits); use the
    ``*_float64()`` accessors for numpy arrays. Arithmetic on ball values rounds to the
    global ``flint.ctx.prec`` (53 bits by default): raise it to ``precision`` first.

    Attributes
    ----------
    h : tuple
        ``(c_0, 0, c_1, 0, ..., c_N, 0)`` (explicit method), length ``n = 2N + 2``.
    Phi : fmpq_mat or arb_mat
        ``[h; h A; ...; h A^{n-1}]``, shape ``(n, n)``.
    alpha : fmpq or arb
        ``h A^{n-1} b``; ``c_0 prod omega_j^2`` (corrected formulas).
    beta : tuple
        ``beta_j = (-1)^{N+1} c_j omega_j^{2N+2}``, ``j = 1..N``: the coefficients of
        ``xi_1..xi_N`` in ``v~ = alpha v + beta xi``. (For the generic method these are read
        off ``h A^n`` at the ``xi_j`` positions; :attr:`feedback` is the full row.)
    gamma : tuple
        ``gamma_1..gamma_N`` of (3.11)/(3.13): ``det(sI - A) = s^n + sum_p gamma_p s^{2p}``;
        ``gamma_p = e_{N+1-p}(omega^2)``. The last row of the companion matrix ``A_c`` is
        ``-gamma_p`` in column ``2p``. For a damped model (always the generic method) these
        are only the even coefficients; :attr:`charpoly` has them all.
    charpoly : tuple
        ``a_0..a_{n-1}`` with ``det(sI - A) = s^n + sum_k a_k s^k``.
    c0 : fmpq or arb
        The free constant ``c_0 = h_0``.
    n_modes : int
    precision : str or int
        ``"exact"`` or the number of bits of the ball arithmetic.
    method : str
        ``"explicit"`` or ``"generic"``.
    formulas : str
        ``"corrected"`` or ``"paper"`` (the printed (3.4)/(3.6)/(3.13), with their errata).
    """

    h: tuple[Scalar, ...]
    Phi: Matrix = field(repr=False)
    alpha: Scalar
    beta: tuple[Scalar, ...] = field(repr=False)
    gamma: tuple[Scalar, ...] = field(repr=False)
    charpoly: tuple[Scalar, ...] = field(repr=False)
    c0: Scalar
    n_modes: int
    precision: str | int
    method: str
    formulas: str
    _system: _System = field(repr=False)

    # -- shapes and derived matrices --------------------------------------------------------

    @property
    def n_states(self) -> int:
        """``n = 2N + 2``."""
        return len(self.h)

    @property
    def is_exact(self) -> bool:
        """True for exact rational forms."""
        return self.precision == "exact"

    def _ctx(self) -> contextlib.AbstractContextManager[None]:
        return contextlib.nullcontext() if self.is_exact else _working_precision(self.precision)

    def _phi_rows(self) -> list[list[Scalar]]:
        n = self.n_states
        return [[self.Phi[i, j] for j in range(n)] for i in range(n)]

    def companion(self) -> Matrix:
        """The companion matrix ``A_c``: ones on the superdiagonal, last row ``-a_k``."""
        n = self.n_states
        with self._ctx():
            m = fmpq_mat(n, n) if self.is_exact else arb_mat(n, n)
            for i in range(n - 1):
                m[i, i + 1] = 1
            for k in range(n):
                m[n - 1, k] = -self.charpoly[k]
        return m

    @property
    def feedback(self) -> tuple[Scalar, ...]:
        """``h A^n``, the full-state row with ``v~ = alpha v + (h A^n) x``."""
        with self._ctx():
            last = [self.Phi[self.n_states - 1, j] for j in range(self.n_states)]
            return tuple(self._system.row_times_a(last))

    def markov_parameters(self) -> tuple[Scalar, ...]:
        """``Phi b = (h b, h A b, ..., h A^{n-1} b)``; ``alpha e_n`` for a correct form."""
        with self._ctx():
            rows = self._phi_rows()
            out = []
            for r in rows:
                s = r[0] * 0
                for x, bi in zip(r, self._system.b, strict=True):
                    if bi != 0:
                        s = s + x * bi
                out.append(s)
        return tuple(out)

    # -- float64 views ------------------------------------------------------------------------

    def h_float64(self) -> np.ndarray:
        """``h`` as float64. Raises :class:`Float64RangeError` if it does not fit."""
        return np.array([_to_float64(x, f"h[{i}]") for i, x in enumerate(self.h)])

    def Phi_float64(self) -> np.ndarray:
        """``Phi`` as float64. Raises :class:`Float64RangeError` if an entry does not fit.

        The entries ``c_j (-omega_j^2)^m`` leave the float64 range from N = 38 for the unit
        beam (l = 1, c = 1, d = 0.5; with ``alpha = 1`` the ``c_j`` underflow, with ``c0 = 1``
        ``Phi`` overflows from N = 44). Even below that, a float64 ``Phi`` no longer satisfies
        ``Phi A Phi^{-1} = A_c`` to 1e-6 from N = 5 (see ``docs/canonical.md``).
        """
        n = self.n_states
        return np.array(
            [[_to_float64(self.Phi[i, j], f"Phi[{i}, {j}]") for j in range(n)] for i in range(n)]
        )

    def alpha_float64(self) -> float:
        """``alpha`` as a float. Raises :class:`Float64RangeError` if it does not fit."""
        return _to_float64(self.alpha, "alpha")

    def beta_float64(self) -> np.ndarray:
        """``beta`` as float64. Raises :class:`Float64RangeError` if it does not fit."""
        return np.array([_to_float64(x, f"beta[{j + 1}]") for j, x in enumerate(self.beta)])

    def gamma_float64(self) -> np.ndarray:
        """``gamma_1..gamma_N`` as float64; :class:`Float64RangeError` if they do not fit."""
        return np.array([_to_float64(x, f"gamma[{p + 1}]") for p, x in enumerate(self.gamma)])

    def fits_float64(self) -> bool:
        """Whether ``h``, ``Phi``, ``alpha``, ``beta`` and ``gamma`` all fit in float64."""
        try:
            self.h_float64()
            self.Phi_float64()
            self.alpha_float64()
            self.beta_float64()
            self.gamma_float64()
        except Float64RangeError:
            return False
        return True

    def rounded_float64(self) -> BrunovskyForm:
        """The form with every number rounded to float64 (kept as exact rationals).

        Its :meth:`residuals` show what storing the form in float64 costs.

        Raises
        ------
        Float64RangeError
            If a number does not fit in float64.
        """

        def r(x: Scalar, what: str) -> fmpq:
            return _to_fmpq(_to_float64(x, what))

        n = self.n_states
        phi = fmpq_mat([[r(self.Phi[i, j], "Phi") for j in range(n)] for i in range(n)])
        return BrunovskyForm(
            h=tuple(r(x, "h") for x in self.h),
            Phi=phi,
            alpha=r(self.alpha, "alpha"),
            beta=tuple(r(x, "beta") for x in self.beta),
            gamma=tuple(r(x, "gamma") for x in self.gamma),
            charpoly=tuple(r(x, "charpoly") for x in self.charpoly),
            c0=r(self.c0, "c0"),
            n_modes=self.n_modes,
            precision="exact",
            method=self.method,
            formulas=self.formulas,
            _system=self._system,
        )

    # -- using the transformation ---------------------------------------------------------------

    def transform(self, x: object) -> np.ndarray:
        """``x~ = Phi x`` for states of shape ``(n,)`` or ``(n, M)``, as float64.

        The product is formed exactly (or in ball arithmetic) and rounded once.

        Raises
        ------
        Float64RangeError
            If an entry of ``x~`` does not fit in float64.
        """
        xs = np.asarray(x, dtype=float)
        if xs.ndim not in (1, 2) or xs.shape[0] != self.n_states or not np.all(np.isfinite(xs)):
            raise ValueError(f"x must be finite with shape ({self.n_states},) or (n, M)")
        cols = xs.reshape(self.n_states, -1)
        with self._ctx():
            rows = self._phi_rows()
            out = np.empty(cols.shape)
            for m in range(cols.shape[1]):
                v = [_to_fmpq(c) for c in cols[:, m]]
                for i, r in enumerate(rows):
                    s = r[0] * 0
                    for a, vi in zip(r, v, strict=True):
                        if vi != 0 and not _is_zero(a):
                            s = s + a * vi
                    out[i, m] = _mid_float(s, f"x~[{i}]")
        return out.reshape(xs.shape)

    def inverse_transform(self, xt: object) -> np.ndarray:
        """``x = Phi^{-1} x~`` for ``x~`` of shape ``(n,)`` or ``(n, M)``, as float64.

        Solved in ball arithmetic with the precision raised until every entry is known to
        float64 accuracy (``Phi`` is extremely ill-conditioned: about 2^2900 at N = 100).

        Raises
        ------
        PrecisionError
            If that accuracy is not reached within 64 times the starting precision.
        """
        xs = np.asarray(xt, dtype=float)
        n = self.n_states
        if xs.ndim not in (1, 2) or xs.shape[0] != n or not np.all(np.isfinite(xs)):
            raise ValueError(f"x~ must be finite with shape ({n},) or (n, M)")
        rhs = xs.reshape(n, -1)
        phi = self._exact_phi_rows()
        bits = max(self._start_bits(), 0 if self.is_exact else int(self.precision))
        for _ in range(7):
            with _working_precision(bits):
                a = arb_mat([[arb(v) for v in r] for r in phi])
                b = arb_mat([[arb(_to_fmpq(v)) for v in r] for r in rhs])
                try:
                    sol = a.solve(b, algorithm="precond")
                except ZeroDivisionError:
                    bits *= 2
                    continue
                ents = [[sol[i, m] for m in range(rhs.shape[1])] for i in range(n)]
                scale = max((abs(x.mid()) for r in ents for x in r), default=arb(0))
                tol = scale * arb(2.0**-60)
                if all(x.is_finite() and x.rad() <= tol for r in ents for x in r):
                    out = np.array(
                        [[_mid_float(x, f"x[{i}]") for x in r] for i, r in enumerate(ents)]
                    )
                    return out.reshape(xs.shape)
                bits *= 2
        raise PrecisionError("inverse_transform: Phi could not be inverted to float64 accuracy")

    # -- residuals --------------------------------------------------------------------------------

    def _exact_phi_rows(self) -> list[list[fmpq]]:
        n = self.n_states
        return [[_exact(self.Phi[i, j]) for j in range(n)] for i in range(n)]

    def _start_bits(self) -> int:
        return _bits_for_system(self._system)

    def residuals(self) -> Residuals:
        """Measure ``Phi A Phi^{-1} = A_c``, ``Phi b = alpha e_n`` and ``h A^k b = 0``.

        The stored numbers are taken as exact (ball forms: their midpoints), so the residuals
        measure the form itself, not the evaluation: an exact form has exactly zero residuals.
        ``Phi A - A_c Phi`` is formed exactly; only if it is nonzero is ``Phi^{-1}`` applied,
        in ball arithmetic with the precision raised until the bound is meaningful.

        Returns
        -------
        Residuals
        """
        sysm = self._system
        n = self.n_states
        h = [_exact(x) for x in self.h]
        alpha = _exact(self.alpha)
        a = [_exact(x) for x in self.charpoly]
        phi = self._exact_phi_rows()

        # h A^k b = 0, k = 0..n-2, from h alone
        krylov = [list(sysm.b)]
        for _ in range(n - 2):
            krylov.append(sysm.a_times_vec(krylov[-1]))
        cond = _max_cancellation(krylov, h)

        # Phi b = alpha e_n
        extra = [fmpq(0)] * (n - 1) + [-alpha]
        inp = _max_cancellation(phi, list(sysm.b), extra)

        # Phi A Phi^{-1} = A_c  <=>  R = Phi A - A_c Phi = 0
        r_rows = []
        for i in range(n):
            pa = sysm.row_times_a(phi[i])
            if i < n - 1:
                ac_phi = phi[i + 1]
            else:
                ac_phi = [fmpq(0)] * n
                for k in range(n):
                    if a[k] != 0:
                        ac_phi = [s - a[k] * p for s, p in zip(ac_phi, phi[k], strict=True)]
            r_rows.append([x - y for x, y in zip(pa, ac_phi, strict=True)])
        if all(x == 0 for row in r_rows for x in row):
            sim, bits_used = 0.0, None
        else:
            sim, bits_used = self._similarity_from(r_rows, phi, a)

        return Residuals(
            similarity=sim,
            input=_upper_float(inp),
            conditions=_upper_float(cond),
            exact=self.is_exact,
            similarity_bits=bits_used,
        )

    def _similarity_from(
        self, r_rows: list[list[fmpq]], phi: list[list[fmpq]], a: list[fmpq]
    ) -> tuple[float, int]:
        """``max |R Phi^{-1}|_ij / w_ij`` in ball arithmetic, raising the precision as needed."""
        n = self.n_states
        row_scale = [fmpq(1)] * (n - 1) + [max([abs(x) for x in a] + [fmpq(0)]) or fmpq(1)]
        bits = max(self._start_bits(), 0 if self.is_exact else 2 * int(self.precision))
        for _ in range(7):
            with _working_precision(bits):
                pt = arb_mat([[arb(phi[j][i]) for j in range(n)] for i in range(n)])
                rt = arb_mat([[arb(r_rows[j][i]) for j in range(n)] for i in range(n)])
                try:
                    y = pt.solve(rt, algorithm="precond")  # y = (R Phi^{-1})^T
                except ZeroDivisionError:
                    bits *= 2
                    continue
                worst = arb(0)
                worst_mid = arb(0)
                ok = True
                for i in range(n):
                    for j in range(n):
                        ac = (1 if j == i + 1 else 0) if i < n - 1 else -a[j]
                        w = abs(arb(ac)) if ac != 0 else arb(row_scale[i])
                        e = abs(y[j, i]) / w
                        if not e.is_finite():
                            ok = False
                            break
                        worst = max(worst, e.upper())
                        worst_mid = max(worst_mid, abs(e.mid()))
                    if not ok:
                        break
                # meaningful: a bound below 1e-30, or one within a factor 2 of the value
                if ok and (worst < arb(1e-30) or worst <= 2 * worst_mid):
                    return _upper_float(worst), bits
                bits *= 2
        raise PrecisionError(
            "residuals: Phi could not be inverted at up to "
            f"{bits} bits; Phi is singular or the form is far from correct"
        )


def _mid_float(x: Scalar, what: str) -> float:
    """The (midpoint) value as a float; overflow and underflow of a nonzero value are errors.

    A nonzero value flushed to zero (or to a subnormal) would silently break round trips
    such as ``inverse_transform(transform(x))``.
    """
    return _fmpq_to_float64(_exact(x), x, what)


def _lcm(a: fmpz, b: fmpz) -> fmpz:
    return a // a.gcd(b) * b


def _lcm_all(xs: list[fmpz]) -> fmpz:
    xs = list(xs) or [fmpz(1)]
    while len(xs) > 1:
        xs = [_lcm(xs[i], xs[i + 1]) if i + 1 < len(xs) else xs[i] for i in range(0, len(xs), 2)]
    return xs[0]


def _max_cancellation(
    rows: list[list[fmpq]], vec: list[fmpq], extra: list[fmpq] | None = None
) -> fmpq:
    """``max_k |sum_j rows[k][j] vec[j] + extra[k]| / (sum_j |rows[k][j] vec[j]| + |extra[k]|)``.

    Exact. The terms are brought to one common denominator (a common multiple of the
    column denominators), so each row costs integer products only; summing rationals with
    unrelated denominators one by one (the c_j of Theorem 1) would be far slower.
    """
    n_rows = len(rows)
    cols = [j for j, v in enumerate(vec) if v != 0]
    # each term: rows[k][j] * vec[j]; column j's entries share (mostly) one denominator
    col_den = []
    for j in cols:
        d = fmpz(1)
        for k in range(n_rows):
            x = rows[k][j]
            if x != 0 and d % x.q != 0:
                d = _lcm(d, x.q)
        col_den.append(d * vec[j].q)
    if extra is not None:
        d = _lcm_all([x.q for x in extra if x != 0])
        col_den.append(d)
    big = _lcm_all(col_den)
    mult = [big // d for d in col_den]
    worst = fmpq(0)
    for k in range(n_rows):
        total = fmpz(0)
        size = fmpz(0)
        for c, j in enumerate(cols):
            x = rows[k][j]
            if x == 0:
                continue
            v = vec[j]
            t = x.p * v.p * (col_den[c] // (x.q * v.q)) * mult[c]
            total += t
            size += abs(t)
        if extra is not None and extra[k] != 0:
            x = extra[k]
            t = x.p * (col_den[-1] // x.q) * mult[-1]
            total += t
            size += abs(t)
        if total != 0:
            worst = max(worst, fmpq(abs(total), size))
    return worst


# -- precision policy ------------------------------------------------------------------------


def estimate_bits(omega: Sequence[float]) -> int:
    """Bits of ball arithmetic that make ``Phi`` of the model with these frequencies
    invertible to about 30 digits.

    ``128 + 1.15 (2N + 2) log2(1 + omega_max / omega_min)``. Calibrated on the unit beam
    (``Phi`` has condition number about 2^900 at N = 40, 2^2900 at N = 100; the estimate
    gives 1121 and 3560 bits).
    """
    w = np.abs(val.real_array("omega", omega)).ravel()
    if not (np.all(np.isfinite(w)) and np.all(w > 0)):
        raise ValueError("omega must be finite nonzero frequencies")
    n = 2 * w.size + 2
    ratio = float(w.max() / w.min()) if w.size else 1.0
    return 128 + math.ceil(1.15 * n * math.log2(1.0 + ratio))


def _bits_for_system(sysm: _System) -> int:
    """:func:`estimate_bits` from the nonzero entries of ``A`` (any single-input system)."""
    vals = [abs(x) for col in sysm.cols for _, x in col]
    if not vals:
        return 128
    lo, hi = min(vals), max(vals)
    ratio = float(hi / lo)
    return 128 + math.ceil(1.15 * sysm.n * math.log2(1.0 + ratio))


def _check_precision(precision: object) -> str | int:
    """``"auto"``, ``"exact"`` or a number of bits, in the vocabulary of :mod:`hubbeam.policy`.

    The form has no float64 route (``Phi`` leaves the float64 range from about 38 modes,
    and its float64 image is :attr:`BrunovskyForm.Phi_float64`), so ``"float64"`` is refused
    with that reason.
    """
    p = parse_precision(precision)
    if p.mode == "float64":
        raise ValueError(
            "precision='float64' is not a route of the Brunovsky form (its entries leave "
            "float64's range from about 38 modes); use 'auto', 'exact' or a number of bits, "
            "and BrunovskyForm.Phi_float64 for a float64 copy"
        )
    return p.bits if p.mode == "bits" else p.mode


# -- the two routes ----------------------------------------------------------------------------


def brunovsky(
    model: Any,
    c0: object = None,
    precision: str | int = "auto",
    *,
    method: str = "explicit",
    formulas: str = "corrected",
) -> BrunovskyForm:
    """The Brunovsky canonical form of the model (2.1) (Theorem 1 of the paper, corrected).

    Parameters
    ----------
    model : HubBeam
        The model. ``method="explicit"`` uses ``model.omega`` and ``model.b``;
        ``method="generic"`` uses only ``model.A`` and ``model.B`` (any controllable
        single-input system with those attributes, e.g. a python-control ``StateSpace``).
    c0 : real, optional
        The free constant ``c_0 = h_0 != 0`` (float, int, Fraction or fmpq; floats are taken
        at their exact binary value). Default: ``c_0 = 1 / prod omega_j^2``, so ``alpha = 1``
        (generic method: ``alpha = 1``).
    precision : {"auto", "exact"} or int
        ``"exact"``: rational arithmetic (:class:`flint.fmpq`), residuals exactly zero. An
        int: that many bits of :class:`flint.arb` ball arithmetic. ``"auto"``: exact up to
        :data:`AUTO_EXACT_EXPLICIT_MAX_MODES` modes (explicit) or
        :data:`AUTO_EXACT_GENERIC_MAX_MODES` (generic), otherwise :func:`estimate_bits` bits.
    method : {"explicit", "generic"}
        ``"explicit"``: the closed formulas of Theorem 1. ``"generic"``: ``h`` is
        ``alpha`` times the last row of the inverse controllability matrix
        ``[b, A b, ..., A^{n-1} b]``, and ``gamma`` comes from the characteristic polynomial
        of ``A``; no formula of the paper is used.
    formulas : {"corrected", "paper"}
        ``"paper"`` evaluates (3.6), (3.4) and (3.13) exactly as printed (with the sign error
        ``(-1)^N``; ``omega^{2N}`` read outside the products), so that the errata can be seen:
        for odd ``N`` the result has ``h A b = 2 c_0``. Explicit method only.

    Returns
    -------
    BrunovskyForm

    Raises
    ------
    UncontrollableError
        If the generic method finds the controllability matrix singular (exactly, or at the
        working precision). Degenerate modal data are already rejected by ``HubBeam``.
    ValueError
        For an unknown option, ``c0 = 0`` or a non-finite ``c0``.
    TypeError
        For a ``c0`` that is not a real number (a string, complex, boolean or arb ball).

    Examples
    --------
    >>> from hubbeam import Beam
    >>> from hubbeam.model import HubBeam
    >>> form = brunovsky(HubBeam(Beam(length=1, EI=1, rho=1, offset=0.5), 3))
    >>> form.alpha, form.residuals().worst
    (1, 0.0)
    """
    if method not in ("explicit", "generic"):
        raise ValueError(f"method must be 'explicit' or 'generic', got {method!r}")
    if formulas not in ("corrected", "paper"):
        raise ValueError(f"formulas must be 'corrected' or 'paper', got {formulas!r}")
    if method == "generic" and formulas == "paper":
        raise ValueError("formulas='paper' applies to the explicit method only")
    prec = _check_precision(precision)
    c0q = None
    if c0 is not None:
        if isinstance(c0, arb):
            raise TypeError("give c0 as a float, int, Fraction or fmpq (it is used exactly)")
        try:
            c0q = _to_fmpq(c0)
        except TypeError:
            raise TypeError(
                f"c0 must be a real number (float, int, Fraction or fmpq), got {c0!r}"
            ) from None
        except ValueError:
            raise ValueError(f"c0 must be a finite number, got {c0!r}") from None
        if c0q == 0:
            raise ValueError("c0 must be nonzero (c0 = 0 gives h = 0)")
    zeta = getattr(model, "zeta", None)
    damped = zeta is not None and bool(np.any(np.asarray(zeta, dtype=float) != 0.0))
    if damped and formulas == "paper":
        raise ValueError(
            "formulas='paper' is for the undamped model; this model has modal damping "
            "(its form is built by method='generic')"
        )
    if damped:
        # The closed formulas of Theorem 1 are for the undamped model; with damping the
        # form is built from (A, b) alone (docs/theory.md section 12.4).
        method = "generic"
    if method == "explicit" and not (hasattr(model, "omega") and hasattr(model, "b")):
        raise TypeError(
            "method='explicit' needs modal data (a HubBeam with omega and b); use "
            "method='generic' for a general single-input (A, B)"
        )
    sysm = _System.from_model(model)
    if method == "explicit":
        n_modes = int(model.n_modes)
        if prec == "auto":
            prec = (
                "exact" if n_modes <= AUTO_EXACT_EXPLICIT_MAX_MODES else estimate_bits(model.omega)
            )
        return _explicit(model, sysm, c0q, prec, formulas)
    n_modes = int(getattr(model, "n_modes", (sysm.n - 2) // 2))
    auto = prec == "auto"
    if auto:
        prec = "exact" if n_modes <= AUTO_EXACT_GENERIC_MAX_MODES else _bits_for_system(sysm)
    return _generic(sysm, n_modes, c0q, prec, retries=_AUTO_RETRIES if auto else 0)


def _elementary_symmetric(xs: Sequence[Scalar], one: Scalar) -> list[Scalar]:
    """``[e_0, e_1, ..., e_N]`` of ``xs`` (coefficients of ``prod (1 + x t)``)."""
    e = [one]
    for x in xs:
        e = [e[0]] + [e[k] + x * e[k - 1] for k in range(1, len(e))] + [x * e[-1]]
    return e


def _without(e: list[Scalar], x: Scalar, exact: bool) -> list[Scalar]:
    """Elementary symmetric functions with ``x`` removed: ``prod(1 + x t) / (1 + x t)``."""
    m = len(e) - 1  # degree; result has degree m-1
    if exact or abs(x) <= 1:
        q = [e[0]]
        for k in range(1, m):
            q.append(e[k] - x * q[k - 1])
        return q
    q = [e[0] * 0] * m
    q[m - 1] = e[m] / x
    for k in range(m - 1, 0, -1):
        q[k - 1] = (e[k] - q[k]) / x
    return q


def _explicit(
    model: Any, sysm: _System, c0q: fmpq | None, prec: str | int, formulas: str
) -> BrunovskyForm:
    exact = prec == "exact"
    cm = contextlib.nullcontext() if exact else _working_precision(int(prec))
    with cm:

        def num(x: object) -> Scalar:
            q = _to_fmpq(x)
            return q if exact else arb(q)

        w = [num(x) for x in np.asarray(model.omega, dtype=float)]
        bq = [num(x) for x in np.asarray(model.b, dtype=float)]
        nm = len(w)
        one, zero = num(1), num(0)
        w2 = [x * x for x in w]
        prod_w2 = one
        for x in w2:
            prod_w2 = prod_w2 * x
        c0 = one / prod_w2 if c0q is None else num(c0q)
        paper = formulas == "paper"

        # (3.6): c_j
        c = []
        for j in range(nm):
            pr = one
            for i in range(nm):
                if i != j:
                    # corrected: omega_i^2/(omega_i^2 - omega_j^2); printed: .../(w_j^2 - w_i^2)
                    pr = pr * (w2[i] / ((w2[j] - w2[i]) if paper else (w2[i] - w2[j])))
            c.append((c0 if paper else -c0) / (w[j] * bq[j]) * pr)

        # (3.3): Phi from c via -W C Omega^2 and -W C Omega^3, W[k, j] = (-omega_j^2)^k
        n = 2 * nm + 2
        phi = [[zero] * n for _ in range(n)]
        phi[0][0] = c0
        phi[1][1] = c0
        for j in range(nm):
            phi[0][2 + 2 * j] = c[j]
            phi[1][3 + 2 * j] = c[j] * w[j]
            # rows 2m, 2m+1 (m = 1..N): -(W C Omega^2)_{m j} = c_j (-omega_j^2)^m on xi_j and
            # -(W C Omega^3)_{m j} = c_j omega_j (-omega_j^2)^m on eta_j
            t = c[j]
            for m in range(1, nm + 1):
                t = -t * w2[j]
                phi[2 * m][2 + 2 * j] = t
                phi[2 * m + 1][3 + 2 * j] = t * w[j]

        # (3.4): alpha and beta
        w2n = [x**nm for x in w2]  # omega_j^{2N}
        if paper:
            alpha = zero
            for j in range(nm):
                pr = one
                for i in range(nm):
                    if i != j:
                        pr = pr * (w2[i] / (w2[i] - w2[j]))
                alpha = alpha + w2n[j] * pr
            alpha = -c0 * alpha
        else:
            alpha = c0 * prod_w2
        sign = one if nm % 2 == 1 else -one  # (-1)^{N+1}
        beta = tuple(sign * c[j] * w2n[j] * w2[j] for j in range(nm))

        # (3.13): gamma_p, p = 1..N
        e_all = _elementary_symmetric(w2, one)
        if paper:
            gamma = []
            e_wo = [_without(e_all, w2[k], exact) for k in range(nm)]
            for p in range(1, nm + 1):
                g = zero
                for k in range(nm):
                    pr = one
                    for l_ in range(nm):
                        if l_ != k:
                            pr = pr / (w2[k] - w2[l_])
                    g = g + w2n[k] * pr * e_wo[k][nm - p]
                gamma.append(g)
            gamma = tuple(gamma)
        else:
            gamma = tuple(e_all[nm + 1 - p] for p in range(1, nm + 1))

        charpoly = [zero] * n
        for p in range(1, nm + 1):
            charpoly[2 * p] = gamma[p - 1]
        h = [zero] * n
        h[0] = c0
        for j in range(nm):
            h[2 + 2 * j] = c[j]
        phim = fmpq_mat(phi) if exact else arb_mat(phi)

    return BrunovskyForm(
        h=tuple(h),
        Phi=phim,
        alpha=alpha,
        beta=beta,
        gamma=gamma,
        charpoly=tuple(charpoly),
        c0=c0,
        n_modes=nm,
        precision=prec,
        method="explicit",
        formulas=formulas,
        _system=sysm,
    )


def _generic(
    sysm: _System, n_modes: int, c0q: fmpq | None, prec: str | int, retries: int
) -> BrunovskyForm:
    n = sysm.n
    # the columns A^k b of the controllability matrix, exactly
    krylov = [list(sysm.b)]
    for _ in range(n - 1):
        krylov.append(sysm.a_times_vec(krylov[-1]))
    ct_rows = krylov  # row k of C^T is (A^k b)^T
    e_n = [[0] for _ in range(n - 1)] + [[1]]

    if prec == "exact":
        try:
            y = fmpq_mat(ct_rows).solve(fmpq_mat(e_n), algorithm="dixon")
        except ZeroDivisionError:
            raise UncontrollableError(
                "the controllability matrix [b, Ab, ..., A^(n-1) b] is singular: the system "
                "is not controllable"
            ) from None
        last = [y[i, 0] for i in range(n)]
        bits = None
    else:
        bits = int(prec)
        for attempt in range(retries + 1):
            with _working_precision(bits):
                try:
                    y = arb_mat([[arb(v) for v in r] for r in ct_rows]).solve(
                        arb_mat(e_n), algorithm="precond"
                    )
                    last = [y[i, 0] for i in range(n)]
                    break
                except ZeroDivisionError:
                    if attempt == retries:
                        raise UncontrollableError(
                            "the controllability matrix [b, Ab, ..., A^(n-1) b] is singular at "
                            f"{bits} bits: the system is not controllable, or it needs more "
                            "precision (precision='exact' or more bits)"
                        ) from None
                    bits *= 2
        prec = bits

    cm = contextlib.nullcontext() if prec == "exact" else _working_precision(int(prec))
    with cm:
        if c0q is None:
            scale = last[0] * 0 + 1  # alpha = 1
        else:
            if _is_zero(last[0]) or (isinstance(last[0], arb) and last[0].contains(0)):
                raise ValueError(
                    "h_0 = 0 for this system, so c0 cannot be prescribed; use c0=None"
                )
            scale = (c0q if prec == "exact" else arb(c0q)) / last[0]
        h = [scale * x for x in last]
        rows = [h]
        for _ in range(n - 1):
            rows.append(sysm.row_times_a(rows[-1]))
        alpha = scale  # h C = scale * e_n^T
        feedback = sysm.row_times_a(rows[-1])
        cp = sysm.dense.charpoly().coeffs()  # exact, a_0..a_n (monic)
        charpoly = tuple((x if prec == "exact" else arb(x)) for x in cp[:n])
        gamma = tuple(charpoly[2 * p] for p in range(1, n_modes + 1) if 2 * p < n)
        beta = tuple(feedback[2 + 2 * j] for j in range(n_modes) if 2 + 2 * j < n)
        phim = fmpq_mat(rows) if prec == "exact" else arb_mat(rows)
    return BrunovskyForm(
        h=tuple(h),
        Phi=phim,
        alpha=alpha,
        beta=beta,
        gamma=gamma,
        charpoly=charpoly,
        c0=h[0],
        n_modes=n_modes,
        precision=prec,
        method="generic",
        formulas="corrected",
        _system=sysm,
    )
