"""The flat parametrization of (2.1) in factored, normalized form.

With the normalized flat output ``Y = y / c0`` (so that ``alpha = 1`` and ``Y = theta +
sum_j chat_j xi_j``), every quantity of the model is a differential operator applied to
``Y`` (``D = d/dt``, ``F(D) = prod_j (1 + D^2/omega_j^2)``, ``F_k`` the same without
factor ``k``):

    v      = D^2 F(D) Y
    theta  = F(D) Y
    xi_k   = (b_k / omega_k) D^2 F_k(D) Y,        eta_k = D xi_k / omega_k.

For the part of ``Y`` that oscillates like ``e^{i omega_j t}`` (a free motion of mode ``j``
multiplied by a transition ``s``), ``P(D)[s e^{i w t}] = e^{i w t} P(D + i w) s``, and the
huge coefficient ``chat_j`` cancels analytically against the factors of ``F(D + i w_j)``:

    chat_j F(D + i w_j) = -L_j Q_j / (w_j^3 b_j),   L_j = D (D + 2 i w_j),
    Q_j = prod_{i != j} (1 + L_j / (w_i^2 - w_j^2)).

Only these normalized factors are ever applied, so nothing overflows and the control scales
with the physical boundary data. The functions here are written once for any backend of
:mod:`hubbeam.precision`.

With modal damping (docs/theory.md section 12.4) every factor ``1 + D^2/w^2`` becomes
``1 + 2 zeta D/w + D^2/w^2``, the free motions oscillate like ``e^{lambda_j t}`` with
``lambda_j = -zeta_j w_j + i w_j sqrt(1 - zeta_j^2)``, and the shift rule is applied with
``lambda_j`` in place of ``i w_j``: ``L_j = D (D + lambda_j - conj(lambda_j))``, the factors of
``Q_j`` are ``1 + (D^2 + (2 lambda_j + 2 zeta_i w_i) D)/delta_ij`` with
``delta_ij = lambda_j^2 + 2 zeta_i w_i lambda_j + w_i^2``, and ``-1/w_j^2`` (that is
``1/(i w_j)^2``) becomes ``1/lambda_j^2``. Without damping the code below is unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["ModalSeries", "flat_coefficients"]


def flat_coefficients(omega: np.ndarray, b: np.ndarray, zeta: object = None) -> np.ndarray:
    """``chat_j = c_j / c0 = -1/(omega_j b_j) prod_{i != j} omega_i^2 / (omega_i^2 - omega_j^2)``.

    These are the corrected coefficients of (3.6) divided by ``c0`` (float64; they under-
    or overflow for many modes, where the normalized operators must be used instead).
    """
    from .numerics import flat_ratios

    w, c = np.asarray(omega, dtype=float), np.asarray(b, dtype=float)
    if zeta is not None and np.any(np.asarray(zeta) != 0.0):
        return damped_flat_coefficients(w, c, np.asarray(zeta, dtype=float))
    with np.errstate(over="ignore", under="ignore"):
        return np.array(flat_ratios(w, c))


def damped_flat_coefficients(omega: np.ndarray, b: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """``chat_j = w_j / (b_j lambda_j^2 prod_{i != j} p_i(lambda_j))``, complex (damped).

    The mode-``j`` part of the flat output of a free motion is ``Re[chat_j z_j
    e^{lambda_j (t - t0)}]`` with ``z_j = xi_j - i (eta_j + zeta_j xi_j)/sqrt(1 - zeta_j^2)``
    (docs/theory.md section 12.4); without damping this is the real ``chat_j`` above.
    """
    lam = damped_exponents(omega, zeta)
    out = np.empty(omega.size, dtype=complex)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        for j in range(omega.size):
            acc = omega[j] / (b[j] * lam[j] * lam[j])
            for i in range(omega.size):
                if i != j:
                    wi2 = omega[i] * omega[i]
                    acc = acc * (wi2 / (lam[j] * lam[j] + 2 * zeta[i] * omega[i] * lam[j] + wi2))
            out[j] = acc
    return out


# -- operator factors, in scaled time tau = (t - t0)/T ---------------------------------------


def _apply(be, p, a1, a2):
    """``p + a1 p' + a2 p''`` (derivatives in tau)."""
    d1 = be.deriv(p)
    out = p + a2 * be.deriv(d1)
    if a1 is not None:
        out = out + a1 * d1
    return out


def _all_but_one(p, factors: Sequence[Callable]) -> list:
    """``[prod_{i != k} f_i (p) for k]`` with O(n log n) factor applications."""
    n = len(factors)
    if n == 0:
        return []
    if n == 1:
        return [p]
    half = n // 2
    left, right = factors[:half], factors[half:]
    p_right = p
    for f in right:
        p_right = f(p_right)
    p_left = p
    for f in left:
        p_left = f(p_left)
    return _all_but_one(p_right, left) + _all_but_one(p_left, right)


@dataclass(frozen=True)
class Scalars:
    """Model data as backend scalars."""

    omega: list
    b: list
    T: object
    i: object
    zeta: list | None = None  # None: undamped (the original code paths)
    lam: list | None = None  # lambda_j = -zeta_j w_j + i w_j sqrt(1 - zeta_j^2)


def _sqrt(x):
    return x.sqrt() if hasattr(x, "sqrt") else x**0.5


def scalars(be, omega: np.ndarray, b: np.ndarray, T: float, zeta=None) -> Scalars:
    w = [be.real(x) for x in omega]
    i = be.imag_unit()
    if zeta is None or not np.any(np.asarray(zeta) != 0.0):
        return Scalars(w, [be.real(c) for c in b], be.real(T), i)
    z = [be.real(x) for x in zeta]
    lam = [-(zj * wj) + i * (wj * _sqrt(1 - zj * zj)) for zj, wj in zip(z, w, strict=True)]
    return Scalars(w, [be.real(c) for c in b], be.real(T), i, z, lam)


def _lam(sc: Scalars, j: int):
    """``lambda_j`` (``i w_j`` without damping)."""
    return sc.i * sc.omega[j] if sc.lam is None else sc.lam[j]


def _inv_lam2(sc: Scalars, j: int):
    """``1 / lambda_j^2`` (``-1/w_j^2`` without damping)."""
    if sc.lam is None:
        return -1 / (sc.omega[j] * sc.omega[j])
    return 1 / (sc.lam[j] * sc.lam[j])


def rigid_factors(be, sc: Scalars) -> list[Callable]:
    """The factors ``1 + D^2/omega_i^2`` of ``F(D)`` as functions of a polynomial."""
    return [lambda p, a1=a1, a2=a2: _apply(be, p, a1, a2) for a1, a2 in _rigid_pairs(sc)]


def shifted_factors(be, sc: Scalars, j: int) -> list[Callable]:
    """The factors ``1 + (D^2 + 2 i w_j D)/(w_i^2 - w_j^2)``, ``i != j``, of ``Q_j``."""
    return [lambda p, a1=a1, a2=a2: _apply(be, p, a1, a2) for a1, a2 in _shifted_pairs(sc, j)]


def _rigid_pairs(sc: Scalars) -> list:
    """``(a1, a2)`` of the factors ``1 + a1 D + a2 D^2`` of :func:`rigid_factors`."""
    out = []
    for k, w in enumerate(sc.omega):
        a2 = 1 / (sc.T * sc.T * w * w)
        a1 = None if sc.zeta is None else 2 * sc.zeta[k] / (sc.T * w)
        out.append((a1, a2))
    return out


def _shifted_pairs(sc: Scalars, j: int) -> list:
    """``(a1, a2)`` of the factors ``1 + a1 D + a2 D^2`` of :func:`shifted_factors`."""
    wj = sc.omega[j]
    out = []
    for i, wi in enumerate(sc.omega):
        if i == j:
            continue
        if sc.lam is None:
            delta = wi * wi - wj * wj
            a1 = 2 * sc.i * wj / (sc.T * delta)
        else:
            lj, two_zw = sc.lam[j], 2 * sc.zeta[i] * wi
            delta = lj * lj + two_zw * lj + wi * wi
            a1 = (2 * lj + two_zw) / (sc.T * delta)
        a2 = 1 / (sc.T * sc.T * delta)
        out.append((a1, a2))
    return out


def _product_apply(be, p, pairs: list):
    """``prod_i (1 + a1_i D + a2_i D^2) p`` for the pairs ``(a1_i, a2_i)``.

    In ball arithmetic (a backend with ``flint``) the operator is composed first, as the
    polynomial ``q(z) = prod_i (1 + a1_i z + a2_i z^2)`` (a product tree of ``acb_poly``),
    and applied at once: with ``p = sum_m c_m tau^m`` and ``S_m = m! c_m``,
    ``(q(D) p)_n = (1/n!) sum_k q_k S_{n+k}``, the coefficients ``d - n`` of the product of
    ``q`` with the reversed ``S`` (``d = deg p``; ``D^k p = 0`` for ``k > d``). Two
    polynomial products per mode instead of ``2 N`` passes over ``p``; the balls carry the
    rounding as before. Elsewhere the factors are applied one by one.
    """
    flint = getattr(be, "flint", None)
    if flint is None or not pairs:
        for a1, a2 in pairs:
            p = _apply(be, p, a1, a2)
        return p
    d = p.degree()
    if d < 0:
        return p
    real = isinstance(p, flint.arb_poly) and all(
        isinstance(a2, flint.arb) and (a1 is None or isinstance(a1, flint.arb)) for a1, a2 in pairs
    )
    kind = flint.arb_poly if real else flint.acb_poly
    zero = flint.arb(0) if real else flint.acb(0)
    if not real and _rotatable(flint, pairs):
        # 1 + i a z + b z^2 = 1 + a w - b w^2 in w = i z: a product tree of real factors,
        # then q_k = Q_k i^k
        q = _real_tree(flint, pairs)
    else:
        q = _tree([kind([1, zero if a1 is None else a1, a2]) for a1, a2 in pairs])
    if isinstance(q, flint.arb_poly) and not real:
        turn = (flint.acb(1), flint.acb(0, 1), flint.acb(-1), flint.acb(0, -1))
        q = flint.acb_poly([c * turn[k % 4] for k, c in enumerate(q.coeffs())])
    if q.degree() > d:
        q = kind(q.coeffs()[: d + 1])
    rev, fact = _borel_reversed(be, flint, p, d, kind)
    prod = (q * rev).coeffs()
    prod += [zero] * (d + 1 - len(prod))
    return kind([prod[d - n] / fact[n] for n in range(d + 1)])


def _rotatable(flint, pairs: list) -> bool:
    """Whether every factor is ``1 + i a z + b z^2`` with ``a, b`` real (the undamped modal
    factors): exact zeros where the imaginary unit puts them."""
    for a1, a2 in pairs:
        if not (isinstance(a2, flint.arb) or (isinstance(a2, flint.acb) and a2.imag.is_zero())):
            return False
        if a1 is not None and (not isinstance(a1, flint.acb) or not a1.real.is_zero()):
            return False
    return True


def _borel_reversed(be, flint, p, d: int, kind):
    """``(sum_i S_{d-i} z^i, [0!, ..., d!])`` with ``S_m = m! c_m``, as ``kind``; the last
    one is kept on the backend (every mode applies its operator to the same ``p``)."""
    cached = getattr(be, "_borel_cache", None)
    if cached is not None and cached[0] is p and cached[1] is kind:
        return cached[2], cached[3]
    coeffs = p.coeffs()
    fact = [flint.fmpz(1)]
    for m in range(1, d + 1):
        fact.append(fact[-1] * m)
    rev = kind([coeffs[d - i] * fact[d - i] for i in range(d + 1)])
    be._borel_cache = (p, kind, rev, fact)
    return rev, fact


def _delta(sc: Scalars, k: int, j: int):
    """``delta_kj = p_k(lambda_j) w_k^2`` (``w_k^2 - w_j^2`` without damping)."""
    wk = sc.omega[k]
    if sc.lam is None:
        wj = sc.omega[j]
        return wk * wk - wj * wj
    lj = sc.lam[j]
    return lj * lj + 2 * sc.zeta[k] * wk * lj + wk * wk


def _dt(be, sc, p):
    return be.deriv(p) * (1 / sc.T)


def _shift(be, sc, j, p):
    """``(D + lambda_j) p`` (``lambda_j = i w_j`` without damping)."""
    return be.deriv(p) * (1 / sc.T) + _lam(sc, j) * p


def _L(be, sc, j, p):
    """``L_j p = D (D + 2 i w_j) p`` (``2 i w_j sqrt(1 - zeta_j^2)`` with damping)."""
    d = be.deriv(p)
    two_iw = 2 * sc.i * sc.omega[j] if sc.lam is None else sc.lam[j] - sc.lam[j].conjugate()
    return be.deriv(d) * (1 / (sc.T * sc.T)) + (two_iw / sc.T) * d


# -- the pipelines -----------------------------------------------------------------------------


def rigid_control(be, sc: Scalars, p):
    """``v = D^2 F(D) p`` for a real polynomial ``p`` (the whole flat output, or ``s r``)."""
    p = _product_apply(be, p, _rigid_pairs(sc))
    return _dt(be, sc, _dt(be, sc, p))


def rigid_state(be, sc: Scalars, p) -> list:
    """State polynomials ``(theta, eta_0, xi_1, eta_1, ...)`` generated by ``p``."""
    factors = rigid_factors(be, sc)
    theta = p
    for f in factors:
        theta = f(theta)
    out = [theta, _dt(be, sc, theta)]
    for k, fk in enumerate(_all_but_one(p, factors)):
        d2 = _dt(be, sc, _dt(be, sc, fk))
        xi = d2 * (sc.b[k] / sc.omega[k])
        out += [xi, _dt(be, sc, xi) * (1 / sc.omega[k])]
    return out


def modal_control(be, sc: Scalars, j: int, s):
    """The control polynomial ``g`` of mode ``j``: ``v_j(t) = Re[E_j e^{i w_j (t-t0)} g(tau)]``.

    ``g = chat_j P(D + i w_j) s = -(D + i w_j)^2 L_j Q_j s / (w_j^3 b_j)``.
    """
    q = _product_apply(be, s, _shifted_pairs(sc, j))
    g = _shift(be, sc, j, _shift(be, sc, j, _L(be, sc, j, q)))
    wj = sc.omega[j]
    if sc.lam is None:
        return g * (-1 / (wj * wj * wj * sc.b[j]))
    return g * (_inv_lam2(sc, j) / (wj * sc.b[j]))


def _real_tree(flint, pairs: list):
    """``Q(w) = prod (1 + a w - b w^2)`` for factors ``1 + i a z + b z^2`` (``w = i z``)."""
    if not pairs:
        return flint.arb_poly([1])
    return _tree(
        [
            flint.arb_poly(
                [1, 0 if a1 is None else a1.imag, -(a2 if isinstance(a2, flint.arb) else a2.real)]
            )
            for a1, a2 in pairs
        ]
    )


def _tree(layer: list):
    """The product of the polynomials of ``layer`` (not empty), pairwise (a product tree)."""
    while len(layer) > 1:
        nxt = [layer[i] * layer[i + 1] for i in range(0, len(layer) - 1, 2)]
        if len(layer) % 2:
            nxt.append(layer[-1])
        layer = nxt
    return layer[0]


def modal_controls_float64(
    be, omega: np.ndarray, b: np.ndarray, T: float, js, s, zeta: np.ndarray | None = None
) -> list:
    """:func:`modal_control` for several modes at once (float64 backend, vectorized).

    Row ``j`` of the stack goes through the same factors as in :func:`modal_control`; the
    factor ``i = j`` is the identity for that row. ``zeta``: modal damping ratios.
    """
    js = np.asarray(js, dtype=int)
    if js.size == 0:
        return []
    if zeta is not None and np.any(np.asarray(zeta) != 0.0):
        return _damped_controls_float64(be, omega, b, T, js, s, np.asarray(zeta, dtype=float))
    wj = omega[js][:, None]
    q = np.repeat(np.asarray(s)[None, :], js.size, axis=0)
    for i, wi in enumerate(omega):
        delta = wi * wi - wj * wj
        same = js[:, None] == i
        delta = np.where(same, 1.0, delta)
        a1 = np.where(same, 0.0, 2j * wj / (T * delta))
        a2 = np.where(same, 0.0, 1.0 / (T * T * delta))
        d1 = be.deriv(q)
        q = q + a1 * d1 + a2 * be.deriv(d1)

    def shift(p):
        return be.deriv(p) / T + 1j * wj * p

    d = be.deriv(q)
    lq = be.deriv(d) / (T * T) + (2j * wj / T) * d
    g = shift(shift(lq)) * (-1.0 / (wj**3 * b[js][:, None]))
    return list(g)


def damped_exponents(omega: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """``lambda_j = -zeta_j w_j + i w_j sqrt(1 - zeta_j^2)`` (float64)."""
    return -zeta * omega + 1j * omega * np.sqrt(1.0 - zeta * zeta)


def _damped_controls_float64(be, omega, b, T, js, s, zeta) -> list:
    """The damped counterpart of :func:`modal_controls_float64` (module docstring)."""
    lam_all = damped_exponents(omega, zeta)
    lj = lam_all[js][:, None]
    wj = omega[js][:, None]
    q = np.repeat(np.asarray(s, dtype=complex)[None, :], js.size, axis=0)
    for i, wi in enumerate(omega):
        two_zw = 2.0 * zeta[i] * wi
        delta = lj * lj + two_zw * lj + wi * wi
        same = js[:, None] == i
        delta = np.where(same, 1.0, delta)
        a1 = np.where(same, 0.0, (2.0 * lj + two_zw) / (T * delta))
        a2 = np.where(same, 0.0, 1.0 / (T * T * delta))
        d1 = be.deriv(q)
        q = q + a1 * d1 + a2 * be.deriv(d1)

    def shift(p):
        return be.deriv(p) / T + lj * p

    d = be.deriv(q)
    lq = be.deriv(d) / (T * T) + ((lj - lj.conj()) / T) * d
    g = shift(shift(lq)) * (1.0 / (lj * lj * wj * b[js][:, None]))
    return list(g)


def modal_state(be, sc: Scalars, j: int, s) -> list:
    """State polynomials of mode ``j``'s part (same convention as :func:`modal_control`)."""
    wj, bj = sc.omega[j], sc.b[j]
    factors = shifted_factors(be, sc, j)
    q = s
    for f in factors:
        q = f(q)
    inv_l2 = _inv_lam2(sc, j)  # -1/w_j^2 without damping
    theta = _L(be, sc, j, q) * (inv_l2 / (wj * bj))
    out = [theta, _shift(be, sc, j, theta)]
    rest = iter(_all_but_one(s, factors))
    for k in range(len(sc.omega)):
        wk = sc.omega[k]
        if k == j:
            xi = _shift(be, sc, j, _shift(be, sc, j, q)) * inv_l2
        else:
            qk = next(rest)
            coef = (sc.b[k] * wk) * inv_l2 / (wj * bj * _delta(sc, k, j))
            xi = _shift(be, sc, j, _shift(be, sc, j, _L(be, sc, j, qk))) * coef
        out += [xi, _shift(be, sc, j, xi) * (1 / wk)]
    return out


def modal_flat(be, sc: Scalars, j: int, s, derivative: int):
    """``(D + i w_j)^k s``: mode j's part of ``D^k Y`` (to be multiplied by chat_j E_j)."""
    p = s
    for _ in range(derivative):
        p = _shift(be, sc, j, p)
    return p


def rigid_flat(be, sc: Scalars, p, derivative: int):
    """``D^k p``."""
    for _ in range(derivative):
        p = _dt(be, sc, p)
    return p


# -- fast float64 evaluation -------------------------------------------------------------------


@dataclass(frozen=True)
class ModalSeries:
    """Functions ``f_k(t) = R_k(tau) + Re sum_j e^{i w_j (t - t0)} G_jk(tau)`` on ``[t0, t1]``.

    ``R_k`` and ``G_jk`` are Chebyshev series in ``2 tau - 1``. This is the float64 evaluator
    of every planned quantity: Clenshaw-stable, vectorized, O(degree) work per point and
    output (plus O(modes) for oscillating parts).

    Attributes
    ----------
    t0, t1 : float
        The interval.
    rigid : ndarray, shape (m, K)
        Chebyshev coefficients of the K non-oscillating parts.
    modal : ndarray, shape (m, N, K), complex, or None
        Chebyshev coefficients of the oscillating parts.
    omega : ndarray, shape (N,)
        Their frequencies.
    decay : ndarray, shape (N,), or None
        Decay rates ``zeta_j w_j`` of damped oscillating parts: the factor
        ``e^{i w_j (t - t0)}`` becomes ``e^{(-decay_j + i w_j)(t - t0)}``, ``w_j`` being
        the damped frequencies. None: undamped.
    conversion_rounding : float or None
        For a float64 plan, what the rounding of its Bernstein-to-Chebyshev conversion does
        to the values of the first output
        (:meth:`hubbeam.precision.Float64Backend.conversion_rounding`); None otherwise.
    """

    t0: float
    t1: float
    rigid: np.ndarray
    modal: np.ndarray | None = None
    omega: np.ndarray | None = None
    decay: np.ndarray | None = None
    conversion_rounding: float | None = None

    @cached_property
    def _modal_re(self) -> np.ndarray:
        m = self.modal.shape[0]
        return np.ascontiguousarray(self.modal.real.reshape(m, -1))

    @cached_property
    def _modal_im(self) -> np.ndarray:
        m = self.modal.shape[0]
        return np.ascontiguousarray(self.modal.imag.reshape(m, -1))

    @cached_property
    def _coefficients(self) -> np.ndarray:
        """All float64 coefficients as one matrix, shape ``(K + 2 N K, m)`` (cached once).

        Rows: the K rigid parts, then the real and the imaginary parts of ``G_jk`` (mode
        major), so that one matrix product gives every part at a chunk of points.
        """
        parts = [self.rigid]
        if self._n_modes:
            parts += [self._modal_re, self._modal_im]
        return np.ascontiguousarray(np.concatenate(parts, axis=1).T)

    @cached_property
    def piecewise(self):
        """Column 0 re-expanded on short panels (:func:`hubbeam.piecewise.reexpand`), built
        once; None where that does not pay or does not resolve the series."""
        from .piecewise import reexpand

        return reexpand(self)

    @property
    def _n_modes(self) -> int:
        return 0 if self.modal is None else int(self.modal.shape[1])

    def __call__(self, t: object) -> np.ndarray:
        """Values, shape ``(K,) + t.shape``.

        Evaluated in chunks of points (bounded memory, in cache): the Chebyshev polynomials
        ``T_0..T_{m-1}`` by their three-term recurrence, one matrix product with the cached
        coefficients for every part at once, then the phases ``e^{i w_j (t - t0)}``.
        """
        t = np.asarray(t, dtype=float)
        flat = t.ravel()
        m, k = self.rigid.shape
        n = self._n_modes
        out = np.empty((k, flat.size))
        span = self.t1 - self.t0  # x = 2 (t - t0) / span - 1: one rounding before the -1
        if not n and k <= 4:
            for a in range(0, flat.size, _CLENSHAW_CHUNK):
                x = flat[a : a + _CLENSHAW_CHUNK] - self.t0
                x *= 2.0
                x /= span
                x -= 1.0
                np.clip(x, -1.0, 1.0, out=x)
                out[:, a : a + x.size] = _clenshaw(self.rigid, x)
            return out.reshape((k, *t.shape))
        coef = self._coefficients
        chunk = _chunk_size(m, n * k)
        vand = np.empty((m, min(chunk, flat.size)))
        for a in range(0, flat.size, chunk):
            tt = flat[a : a + chunk]
            c = tt.size
            v = vand[:, :c]
            x = v[1] if m > 1 else np.empty(c)
            np.subtract(tt, self.t0, out=x)
            x *= 2.0
            x /= span
            x -= 1.0
            np.clip(x, -1.0, 1.0, out=x)
            _chebyshev_rows(v, x)
            parts = coef @ v  # (K + 2 N K, c)
            if not n:
                out[:, a : a + c] = parts
                continue
            phase = _reduced_phase(self.omega, tt, self.t0)  # (N, c), in [-pi, pi]
            cph, sph = np.cos(phase), np.sin(phase)
            if self.decay is not None:  # damped parts: e^{(-decay + i w)(t - t0)}
                env = np.exp(-np.outer(self.decay, tt - self.t0))
                cph *= env
                sph *= env
            g = parts[k:].reshape(2, n, k, c)
            val = parts[:k] + np.einsum("nc,nkc->kc", cph, g[0])
            val -= np.einsum("nc,nkc->kc", sph, g[1])
            out[:, a : a + c] = val
        return out.reshape((k, *t.shape))

    def rounding_noise(self, samples: int = 1001, column: int = 0) -> float:
        """RMS of the float64 evaluation error of output ``column`` on ``[t0, t1]``.

        The series is evaluated again in ``numpy.longdouble`` (64-bit mantissa on x86) at
        ``samples`` uniform times, from the same float64 coefficients; the RMS of the
        difference is the noise that :meth:`__call__` adds to the function it represents
        (cancellation between large rigid and oscillating parts). Where ``longdouble`` is
        no more precise than float64, a worst-case bound from the coefficient sizes is
        returned instead.
        """
        t = np.linspace(self.t0, self.t1, samples)
        v64 = self(t)[column]
        ld = np.longdouble
        coef = np.abs(self.rigid[:, column]).sum()
        if self.modal is not None and self.modal.shape[1]:
            coef += np.abs(self.modal[:, :, column]).sum()
        if np.finfo(ld).eps >= np.finfo(float).eps:  # pragma: no cover - no extended type
            return float(4 * np.finfo(float).eps * coef * (1 + self.rigid.shape[0]))
        tl = t.astype(ld)
        x = ld(2) * (tl - ld(self.t0)) / (ld(self.t1) - ld(self.t0)) - ld(1)
        rows = np.empty((self.rigid.shape[0], samples), dtype=ld)
        xc = np.clip(x, -1, 1)
        if rows.shape[0] > 1:
            rows[1] = xc
        _chebyshev_rows(rows, xc)
        vand = rows.T
        val = _extended_product(vand, self.rigid[:, column : column + 1])[:, 0]
        if self.modal is not None and self.modal.shape[1]:
            g = _extended_product(
                vand,
                np.concatenate([self.modal[:, :, column].real, self.modal[:, :, column].imag], 1),
            )
            g_re, g_im = g[:, : self.omega.size], g[:, self.omega.size :]
            phase = np.outer(tl - ld(self.t0), self.omega.astype(ld))
            cph, sph = np.cos(phase), np.sin(phase)
            if self.decay is not None:
                env = np.exp(-np.outer(tl - ld(self.t0), self.decay.astype(ld)))
                cph, sph = cph * env, sph * env
            val = val + np.sum(cph * g_re, axis=1) - np.sum(sph * g_im, axis=1)

        diff = (v64 - val).astype(float)
        return float(np.sqrt(np.mean(diff**2)))


def _extended_product(vand: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``vand @ c`` in ``longdouble``, accurate to about ``2^-74 sum |vand| |c|``.

    ``vand`` (``longdouble``, entries in ``[-1, 1]``) and ``c`` (float64) are split into a
    head of ``b`` bits and a tail, ``b = (52 - ceil(log2 m)) // 2``, so that the product of
    the heads is exact in float64 whatever the summation order (integers times one power of
    two, partial sums below ``2^53``); the three products with a tail carry a float64
    rounding of a size ``2^-b`` smaller. Four float64 BLAS products instead of one
    ``longdouble`` product (which numpy computes without BLAS, 50-100x slower).
    """
    m = vand.shape[1]
    b = (52 - max(1, math.ceil(math.log2(m)))) // 2
    vh = vand.astype(float)
    vl = (vand - vh).astype(float)
    v1 = np.round(vh * 2.0**b) / 2.0**b  # exact: at most b + 1 bits
    v2 = (vh - v1) + vl
    big = np.max(np.abs(c), axis=0)
    e = np.frexp(np.where(big > 0, big, 1.0))[1] - b
    c1 = np.ldexp(np.round(np.ldexp(c, -e)), e)
    c2 = c - c1
    ld = np.longdouble
    return ((v1 @ c1).astype(ld) + (v1 @ c2).astype(ld)) + ((v2 @ c1).astype(ld) + (v2 @ c2))


#: ``2 pi = _TWO_PI[0] + _TWO_PI[1] + _TWO_PI[2]`` to about 1e-32; the first two have 26
#: significant bits, so that ``k`` times them is exact for ``|k| < 2^27``.
_TWO_PI = (6.283185243606567, 6.357301884918343e-08, 2.4492935982947064e-16)
_SPLITTER = 134217729.0  # 2**27 + 1


def _two_prod(a, b):
    """``a * b = p + e`` exactly (Dekker), elementwise."""
    p = a * b
    c = _SPLITTER * a
    ah = c - (c - a)
    c = _SPLITTER * b
    bh = c - (c - b)
    al, bl = a - ah, b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _reduced_phase(omega: np.ndarray, t: np.ndarray, t0: float) -> np.ndarray:
    """``omega_j (t - t0)`` reduced to ``[-pi, pi]``, shape ``(N, t.size)``.

    The time difference and the product are formed exactly (two-sum, Dekker's product) and
    the multiple of ``2 pi`` is taken off in three exact steps (Cody-Waite), so the reduced
    phase is accurate to a few units of ``1e-16`` rad however large ``omega (t - t0)`` is
    (plain float64 carries ``1e-16 omega (t - t0)``), and ``cos``/``sin`` stay on their
    fast path for small arguments.
    """
    d = t - t0
    bb = d - t
    d_lo = (t - (d - bb)) + (-t0 - bb)
    p, e = _two_prod(omega[:, None], d[None, :])
    e += omega[:, None] * d_lo[None, :]
    k = np.round(p * (1.0 / (2.0 * math.pi)))
    c1, c2, c3 = _TWO_PI
    return ((p - k * c1) - k * c2) + (e - k * c3)


#: Points per chunk of the Clenshaw loop (a few arrays of this size stay in cache).
_CLENSHAW_CHUNK = 8192


def _chunk_size(m: int, modal_parts: int) -> int:
    """Points per chunk of the matrix route: the Chebyshev rows and the parts within ~4 MiB."""
    per_point = 8 * (m + 3 * modal_parts + 8)
    return int(min(max(256, (1 << 22) // per_point), 8192))


def _clenshaw(c: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``sum_i c[i, k] T_i(x)`` for each column ``k``, shape ``(K, x.size)``.

    Clenshaw's recurrence in exactly the form (and order of operations) of
    :func:`numpy.polynomial.chebyshev.chebval`, so the values are the same to the last
    bit; here on a chunk of points that stays in cache, with buffers reused.
    """
    m, k = c.shape
    out = np.empty((k, x.size))
    if m == 1:
        out[:] = c[0][:, None]
        return out
    x2 = 2.0 * x
    c0 = np.empty_like(x)
    c1 = np.empty_like(x)
    tmp = np.empty_like(x)
    for col in range(k):
        cc = c[:, col].tolist()
        c0.fill(cc[-2])
        c1.fill(cc[-1])
        for i in range(3, m + 1):
            # tmp = c0; c0 = c[-i] - c1; c1 = tmp + c1 * x2
            np.multiply(c1, x2, out=tmp)
            np.subtract(cc[-i], c1, out=c1)
            tmp += c0
            c0, c1, tmp = c1, tmp, c0
        np.multiply(c1, x, out=tmp)
        tmp += c0
        out[col] = tmp
    return out


def _chebyshev_rows(v: np.ndarray, x: np.ndarray) -> None:
    """Fill ``v[i] = T_i(x)`` in place; ``v[1]`` already holds ``x`` when there are 2 rows."""
    v[0] = 1.0
    if v.shape[0] > 1:
        twox = 2.0 * x
        for i in range(2, v.shape[0]):
            np.multiply(twox, v[i - 1], out=v[i])
            v[i] -= v[i - 2]
