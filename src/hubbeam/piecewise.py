"""Piecewise Chebyshev re-expansion of a planned control: a cheap evaluator per point.

A plan's control ``v(t) = R(tau) + Re sum_j e^{i w_j (t - t0)} G_j(tau)``
(:class:`hubbeam.flat.ModalSeries`) costs ``O(N degree)`` per point evaluated directly. On
short panels the same function is a Chebyshev series of low degree: :func:`reexpand` samples
the series once per plan at the Chebyshev points of every panel and keeps the interpolants
(:class:`PiecewiseChebyshev`), which cost ``O(m)`` per point (``m + 1`` coefficients a panel).

Panels. The local "phase rate" of the control is at most ``w_max + d_max`` (the fastest
oscillating part and its decay) plus, for a polynomial of degree ``d`` in
``x = 2 tau - 1``, ``d / sqrt(1 - x^2)`` per unit of ``x`` (``T_d(cos theta) = cos(d theta)``).
A polynomial alone gets panels that equidistribute its phase ``d (pi - arccos x)``, each
sweeping ``2 a`` radians; a series with oscillating parts gets equal panels sweeping
``2 a`` radians of the fastest part, their degree raised for the polynomial's phase on the
end panels, where it is largest. The degree per panel for a half swing ``a``,
``m = 1.05 a + 8 a^(1/3) + 16``, is where the Chebyshev coefficients ``2 J_k(a)`` of
``e^{i a x}`` on ``[-1, 1]`` have fallen below ``1e-17`` (checked for ``a`` in 4..64), with
a margin for the polynomial factors. That is the degree a worst-case polynomial (``T_d``
itself) needs; a polynomial alone, and the non-oscillating parts of a series with
oscillating ones, are far smoother, and take the lowest of a few lower degrees whose last
two coefficients lie within their own float64 rounding (``16 eps sum |c_k|``). The largest
of the last four coefficients over all panels is measured
(:attr:`PiecewiseChebyshev.tail`); above ``1e-12`` of the largest coefficient the
re-expansion is not used, nor where the direct evaluation is cheap (low degree, few
oscillating parts: :func:`_pays`).

Samples. Values at the Chebyshev points are formed as accurately as the direct evaluation
forms them: the points ``mid + h x_l`` are represented exactly (two-product, two-sum) and
the value moved to them with the interpolant's derivative, or, with oscillating parts, the
phase is factored exactly as ``e^{i w (mid - t0)} e^{i w h x_l}`` (the first reduced mod
``2 pi`` like the direct evaluation, the second in double-double) and the polynomial parts
come from their own re-expansion on a few panels of ``x``, taken on each panel of ``t`` as
a Chebyshev series of low degree (7-15, the lowest at their own rounding), to which the
oscillating factor is applied in one matrix product per chunk of panels.

The evaluator is *the* control of a plan that uses it: :class:`hubbeam.Maneuver` returns it
and the independent simulator verifies it (so a wrong evaluator is refused like a wrong
plan); its own float64 rounding is measured by :meth:`PiecewiseChebyshev.rounding_noise`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .flat import _two_prod  # a * b = p + e exactly (Dekker)

__all__ = ["PiecewiseChebyshev", "reexpand"]

#: Half the phase (radians) swept on one panel for a control with oscillating parts, and
#: for a polynomial alone. Longer panels would need fewer samples, but their higher degree
#: rounds more: at 12 the float64 evaluation noise of the re-expansion stays below that of
#: the direct evaluation on the plans of benchmarks/bench_steer.py (at 24 it does not).
HALF_SWING_MODAL = 12.0
HALF_SWING_POLYNOMIAL = 6.0
#: Largest accepted ``tail / max |coefficient|``.
MAX_TAIL = 1e-12
#: A series with oscillating parts keeps the Bessel degree (:func:`bessel_degree`) where its
#: last two coefficients stay below this of the largest (64 eps; measured at rounding, 1e-15
#: to 8e-15, on the plans of benchmarks/bench_speed.py), else takes :func:`panel_degree`.
MODAL_TAIL = 64 * 2.0**-52
#: Most panels built (beyond, the direct evaluation is used).
MAX_PANELS = 200_000
#: Shortest accepted panel half width relative to ``max(|t0|, |t1|)`` (below, float64
#: times resolve a panel in fewer than about a million steps).
MIN_RELATIVE_HALF = 2.0**-32
#: How far beyond ``[-1, 1]`` the local variable may reach (times on panel edges).
_REACH = 1.0 + 1e-9
#: Points per chunk of the evaluation.
_CHUNK = 4096


def panel_degree(a: float) -> int:
    """Chebyshev degree per panel for a half swing of ``a`` radians (module docstring)."""
    return math.ceil(1.05 * a + 8.0 * a ** (1.0 / 3.0) + 16.0)


def bessel_degree(a: float) -> int:
    """``ceil(1.1 a + 9 a^(1/3) + 6)``: from this ``k`` on, ``|J_k(a)| < 1e-17`` (checked
    against scipy's ``jv`` for ``a`` in 4..24), the degree ``e^{i a x}`` needs on ``[-1, 1]``
    without :func:`panel_degree`'s margin for the polynomial factors."""
    return math.ceil(1.1 * a + 9.0 * a ** (1.0 / 3.0) + 6.0)


@lru_cache(maxsize=8)
def _interpolation(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First-kind Chebyshev points ``x_l`` (``m + 1``), the matrix taking values there to
    Chebyshev coefficients (a discrete cosine transform) and the one taking them to the
    interpolant's derivative there, all read-only."""
    n = m + 1
    ang = np.pi * (np.arange(n) + 0.5) / n
    x = np.cos(ang)
    mat = (2.0 / n) * np.cos(np.outer(np.arange(n), ang))
    mat[0] *= 0.5
    cheb = np.polynomial.chebyshev
    deriv = cheb.chebder(np.eye(n), axis=0)  # (m, n): coefficients of T_k'
    dmat = cheb.chebvander(x, m - 1) @ deriv @ mat
    for a in (x, mat, dmat):
        a.setflags(write=False)
    return x, mat, dmat


def _two_sum(a, b):
    """``a + b = s + e`` exactly (Knuth), elementwise."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@dataclass(frozen=True, eq=False)
class PiecewiseChebyshev:
    """A scalar function on ``[t0, t1]`` as Chebyshev series on panels.

    Attributes
    ----------
    edges : ndarray, shape (P + 1,)
        Panel edges, ``edges[0] = t0``, ``edges[-1] = t1``, increasing.
    coef : ndarray, shape (P, m + 1)
        Chebyshev coefficients of each panel in its local variable ``(t - mid) / half``.
    tail : float
        The largest of the last four coefficients over all panels (the resolution check).
    mid, half : ndarray, shape (P,)
        Centre and half width of each panel (float64 numbers that define the local
        variable: ``t - mid`` is exact near the panel, so ``x`` is accurate to rounding).
    lut : ndarray or None
        The panel of the start of each of ``G`` equal cells of ``[t0, t1]``, cells at most a
        quarter of the narrowest panel (so a point's panel is the cell's or a neighbour);
        None: panels are found by bisection.
    """

    edges: np.ndarray
    coef: np.ndarray
    tail: float
    mid: np.ndarray
    half: np.ndarray
    lut: np.ndarray | None = None

    @property
    def t0(self) -> float:
        return float(self.edges[0])

    @property
    def t1(self) -> float:
        return float(self.edges[-1])

    def _local(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Panel index and local variable in ``[-1, 1]`` of the times ``t`` (1-D)."""
        e = self.edges
        if self.lut is None:
            idx = np.searchsorted(e, t, side="right") - 1
        else:
            cells = self.lut.size
            g = (t - e[0]) * (cells / (e[-1] - e[0]))
            np.clip(g, 0.0, cells - 1, out=g)
            idx = self.lut[g.astype(np.intp)]
            idx += t >= e[idx + 1]
            np.clip(idx, 0, e.size - 2, out=idx)
            idx -= t < e[idx]
        np.clip(idx, 0, e.size - 2, out=idx)
        x = (t - self.mid[idx]) / self.half[idx]
        # a time on a panel edge lands a few 1e-14 outside [-1, 1] (the float64 edges and
        # centres do not bisect exactly): evaluated there, not moved to the edge
        np.clip(x, -_REACH, _REACH, out=x)
        return idx, x

    @property
    def _rows(self) -> np.ndarray:
        """``coef`` transposed, contiguous: row ``k`` holds ``c_k`` of every panel."""
        rows = self.__dict__.get("_rows_cache")
        if rows is None:
            rows = np.ascontiguousarray(self.coef.T)
            object.__setattr__(self, "_rows_cache", rows)
        return rows

    def __call__(self, t: object) -> np.ndarray:
        """Values at ``t`` (any shape; times outside ``[t0, t1]`` are clamped to it).

        Clenshaw's recurrence per point, on the coefficients of its panel (gathered per
        step), in chunks that stay in cache.
        """
        tt = np.asarray(t, dtype=float)
        flat = tt.ravel()
        out = np.empty(flat.size)
        rows = self._rows
        m1 = rows.shape[0]
        for s in range(0, flat.size, _CHUNK):
            idx, x = self._local(flat[s : s + _CHUNK])
            if m1 == 1:
                out[s : s + x.size] = rows[0].take(idx)
                continue
            x2 = 2.0 * x
            b1 = np.zeros_like(x)  # b_{k+1}
            b2 = np.zeros_like(x)  # b_{k+2}
            tmp = np.empty_like(x)
            for k in range(m1 - 1, 0, -1):
                # b_k = c_k + 2 x b_{k+1} - b_{k+2}
                np.multiply(x2, b1, out=tmp)
                tmp -= b2
                tmp += rows[k].take(idx)
                b1, b2, tmp = tmp, b1, b2
            # f = c_0 + x b_1 - b_2
            np.multiply(x, b1, out=tmp)
            tmp -= b2
            tmp += rows[0].take(idx)
            out[s : s + x.size] = tmp
        return out.reshape(tt.shape)

    def rounding_noise(self, samples: int = 1001) -> float:
        """RMS of the float64 evaluation error at ``samples`` uniform times, measured
        against the same evaluation in ``numpy.longdouble`` from the same coefficients
        (where ``longdouble`` is no wider than float64: a bound from the coefficients)."""
        t = np.linspace(self.t0, self.t1, samples)
        v64 = self(t)
        ld = np.longdouble
        if np.finfo(ld).eps >= np.finfo(float).eps:  # pragma: no cover - no extended type
            return float(4 * np.finfo(float).eps * np.max(np.sum(np.abs(self.coef), axis=1)))
        idx = np.clip(np.searchsorted(self.edges, t, side="right") - 1, 0, self.mid.size - 1)
        x = (t.astype(ld) - self.mid[idx].astype(ld)) / self.half[idx].astype(ld)
        x = np.clip(x, -_REACH, _REACH)
        g = self.coef[idx].astype(ld)
        m1 = g.shape[1]
        acc = g[:, 0] + (g[:, 1] * x if m1 > 1 else 0)
        t_prev, t_cur = np.ones_like(x), x
        for k in range(2, m1):
            t_prev, t_cur = t_cur, ld(2) * x * t_cur - t_prev
            acc = acc + g[:, k] * t_cur
        diff = (v64 - acc).astype(float)
        return float(np.sqrt(np.mean(diff**2)))


def panel_edges(t0: float, t1: float, rate: float, degree: int, half_swing: float) -> np.ndarray:
    """Edges equidistributing ``Phi`` (module docstring) with ``2 half_swing`` per panel."""
    span = t1 - t0
    total = rate * span + degree * math.pi
    wanted = total / (2.0 * half_swing)
    if not wanted <= MAX_PANELS:
        raise ValueError("too many panels")
    n = max(1, math.ceil(wanted))
    xs = np.union1d(np.linspace(-1.0, 1.0, 8 * n + 1), -np.cos(np.linspace(0.0, np.pi, 8 * n + 1)))
    xs = np.clip(xs, -1.0, 1.0)
    phi = rate * span * (xs + 1.0) / 2.0 + degree * (np.pi - np.arccos(xs))
    levels = np.linspace(0.0, phi[-1], n + 1)
    ex = np.interp(levels, phi, xs)
    edges = t0 + (ex + 1.0) * (span / 2.0)
    edges[0], edges[-1] = t0, t1
    return np.maximum.accumulate(edges)


def reexpand(series, column: int = 0) -> PiecewiseChebyshev | None:
    """The piecewise re-expansion of column ``column`` of a ``ModalSeries``, or None where it
    would not pay (a polynomial of low degree) or does not resolve the series (its tail)."""
    t0, t1 = float(series.t0), float(series.t1)
    if not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
        return None
    degree = series.rigid.shape[0] - 1
    modal = series.modal is not None and series.modal.shape[1] > 0
    sweep = 0.0
    if modal:
        sweep = float(np.max(np.abs(series.omega)))
        if series.decay is not None:
            sweep += float(np.max(series.decay))
        sweep *= t1 - t0
    if not _pays(degree, series.modal.shape[1] if modal else 0, sweep):
        return None
    try:
        if modal:
            built = _modal_panels(series, column, t0, t1, degree)
        else:
            built = _polynomial_panels(series, column, t0, t1, degree)
    except ValueError:
        return None
    if built is None:
        return None
    edges, mid, half, coef = built
    if not np.all(np.isfinite(coef)):
        return None
    if float(np.min(half)) < MIN_RELATIVE_HALF * max(abs(t0), abs(t1)):
        return None  # panels too short for float64 times this far from 0
    scale = float(np.max(np.abs(coef)))
    tail = float(np.max(np.abs(coef[:, -4:])))
    if scale > 0.0 and tail > MAX_TAIL * scale:
        return None
    lut = _lookup(edges)
    for arr in (edges, coef, mid, half, lut):
        if arr is not None:
            arr.setflags(write=False)
    return PiecewiseChebyshev(edges, coef, tail, mid, half, lut)


#: Work per point (in multiply-adds, roughly) above which the re-expansion pays: measured
#: on the plans of benchmarks/bench_speed.py, at about 4 ``m`` operations a point against
#: ``3 d`` (a polynomial of degree ``d``) or ``(2 N + 1)(d + 1) / 2 + 40 N + 2 d`` (with
#: ``N`` oscillating parts) for the direct evaluation. A polynomial is sampled by the
#: verifying quadrature at several times as many points as the re-expansion needs.
_DIRECT_WORK_POLYNOMIAL = 190
_DIRECT_WORK_MODAL = 1500
#: With oscillating parts the re-expansion also pays where the direct work per point times
#: the phase the fastest part sweeps over the plan (``rate T``, radians) exceeds this: the
#: re-expansion is then verified exactly from its coefficients
#: (:func:`hubbeam.simulate.simulate_piecewise`), where the direct evaluation would be
#: sampled at about 3 points per radian. Measured, plan including verification, on the
#: unit beam and the lab arm (T = 1 and 2, N = 3-10): 1e6 is faster than 2e5 in all six
#: cases between them (by 0.3-0.8 ms of 2-5 ms) and the same elsewhere.
_DIRECT_SWEEP_WORK = 1e6


def _pays(degree: int, n_modes: int, sweep: float = 0.0) -> bool:
    """Whether the direct evaluation costs enough per point (or, with oscillating parts
    sweeping ``sweep`` radians, in all) for the re-expansion to pay."""
    if n_modes == 0:
        return 3 * degree > _DIRECT_WORK_POLYNOMIAL
    work = (2 * n_modes + 1) * (degree + 1) / 2 + 40 * n_modes + 2 * degree
    return work > _DIRECT_WORK_MODAL or work * sweep > _DIRECT_SWEEP_WORK


def _polynomial_panels(series, column: int, t0: float, t1: float, degree: int):
    """Panels equidistributing the polynomial's phase; values sampled directly, at the
    lowest of :data:`_PARTS_DEGREES` (else the worst case) whose last two coefficients lie
    within the series' own rounding (as for the parts, :func:`_local_parts`)."""
    m = panel_degree(HALF_SWING_POLYNOMIAL)
    if degree <= m:
        return None
    edges = panel_edges(t0, t1, 0.0, degree, HALF_SWING_POLYNOMIAL)
    mid = 0.5 * (edges[:-1] + edges[1:])
    half = 0.5 * (edges[1:] - edges[:-1])
    if not np.all(half > 0.0):
        return None
    noise = PARTS_NOISE * np.finfo(float).eps * float(np.sum(np.abs(series.rigid[:, column])))
    coef = _lowest_resolved(lambda t: series(t)[column], mid, half, t0, t1, m, noise)
    return edges, mid, half, np.ascontiguousarray(coef)


def _corrected_values(f, mid, half, x, dmat, lo: float, hi: float) -> np.ndarray:
    """``f`` at the Chebyshev points ``mid + half x_l`` of every panel, shape (P, m + 1).

    The float64 sample points miss ``mid + half x_l`` by about ``1e-16 |mid|`` (large against
    ``half``): the exact misses (two-product, two-sum) move each value to its Chebyshev
    point with the interpolant's derivative (a correction of relative size
    ``1e-16 |mid| / half``, so first order is exact to rounding). Leading axes of ``f``'s
    values (several functions at once) are kept: shape (..., P, m + 1).
    """
    p_hi, p_lo = _two_prod(half[:, None], x[None, :])
    t, s_lo = _two_sum(mid[:, None], p_hi)
    miss = (s_lo + p_lo) / half[:, None]  # (mid + half x_l) - t, in local units
    miss = np.where((t >= lo) & (t <= hi), miss, 0.0)
    t = np.clip(t, lo, hi)
    values = np.asarray(f(t.ravel()))
    values = values.reshape((*values.shape[:-1], *t.shape))
    return values + miss * (values @ dmat.T)


#: Values per chunk of the modal build (panels times ``2 N (L + 1)``), and points per chunk
#: where every part is evaluated at every point.
_BUILD_CHUNK = 262144
_POINT_CHUNK = 16384


def _modal_panels(series, column: int, t0: float, t1: float, degree: int):
    """Equal panels for a series with oscillating parts, values built without the direct
    evaluation's ``O(N degree)`` per point.

    The non-oscillating parts ``R``, ``Re G_j``, ``Im G_j`` (polynomials of degree ``d`` in
    ``x``) are first re-expanded on a few panels of ``x`` (the polynomial's own phase,
    :data:`HALF_SWING_POLYNOMIAL`) at the lowest degree ``m_c`` that resolves them to their own
    rounding (:func:`_local_parts`), which makes each of them ``O(m_c)`` per point. The
    points are visited in increasing order, so those of one panel of ``x`` are contiguous
    and each panel is one matrix product. All panels of ``t`` have the same half width
    ``h``, so that at the Chebyshev point ``mid_p + h x_l`` the oscillating factor is the
    product of ``e^{i w_j (mid_p - t0)}`` (per panel, phase reduced exactly as in the direct
    evaluation) and ``e^{i w_j h x_l}`` (one matrix, its phase in double-double); on each
    panel of ``t`` the parts are series of low degree (:func:`_smooth_values`). The degree
    is first the Bessel bound :func:`bessel_degree`, then :func:`panel_degree` if the last
    two coefficients are above :data:`MODAL_TAIL` of the largest.
    """
    span = t1 - t0
    omega = np.asarray(series.omega, dtype=float)
    decay = None if series.decay is None else np.asarray(series.decay, dtype=float)
    rate = float(np.max(np.abs(omega))) + (0.0 if decay is None else float(np.max(decay)))
    wanted = rate * span / (2.0 * HALF_SWING_MODAL)
    if not wanted <= MAX_PANELS:
        raise ValueError("too many panels")
    n_pan = max(1, math.ceil(wanted))
    h = span / (2 * n_pan)
    mid = t0 + (2.0 * np.arange(n_pan) + 1.0) * h
    edges = np.empty(n_pan + 1)
    edges[:-1] = t0 + 2.0 * np.arange(n_pan) * h
    edges[-1] = t1
    # the polynomial parts add their own phase, most on the end panels
    theta = np.arccos(np.clip(2.0 * (edges - t0) / span - 1.0, -1.0, 1.0))
    poly = 0.5 * degree * float(np.max(theta[:-1] - theta[1:]))
    worst = panel_degree(rate * h + poly)

    # non-oscillating parts of this column: rows R, Re G_j, Im G_j
    n_modes, k = omega.size, series.rigid.shape[1]
    coef = series._coefficients  # (K + 2 N K, degree + 1)
    pick = [column, *(k + j * k + column for j in range(n_modes))]
    pick += [k + n_modes * k + j * k + column for j in range(n_modes)]
    parts = coef[pick]
    built = _local_parts(parts, degree)
    if built is None:
        return None
    xe, xm, xh, local = built

    # the degree e^{i a x} needs (the Bessel bound), then the margin of panel_degree if the
    # last two coefficients are not yet at rounding (MODAL_TAIL of the largest)
    low = bessel_degree(rate * h + poly)
    noise = PARTS_NOISE * np.finfo(float).eps * np.sum(np.abs(parts), axis=1)
    for m in (low, worst) if low < worst else (worst,):
        x, mat, _ = _interpolation(m)
        values = _smooth_values(omega, decay, h, mid, t0, span, x, (xe, xm, xh, local), noise)
        coef = np.ascontiguousarray(values[:, ::-1] @ mat.T)
        if np.max(np.abs(coef[:, -2:])) <= MODAL_TAIL * np.max(np.abs(coef)):
            break
    half = np.full(n_pan, h)
    return edges, mid, half, coef


#: Degrees tried for the non-oscillating parts on each panel of ``t`` (:func:`_smooth_values`);
#: beyond, the parts are evaluated at every point (:func:`_modal_values`).
_PANEL_PARTS_DEGREES = (7, 11, 15)


def _inner_phases(omega, decay, h, xa):
    """``e^{i w_j h x_l}`` (and its decay) at the local points ``xa``, shape (N, len(xa)),
    the phase in double-double."""
    c_hi, c_lo = _two_prod(omega, h)
    p_hi, p_lo = _two_prod(c_hi[:, None], xa[None, :])
    lo = p_lo + c_lo[:, None] * xa[None, :]
    cs, sn = np.cos(p_hi), np.sin(p_hi)
    inner = (cs - sn * lo) + 1j * (sn + cs * lo)
    if decay is not None:
        with np.errstate(under="ignore"):
            inner = inner * np.exp(-decay[:, None] * (h * xa)[None, :])
    return inner


def _outer_phases(omega, decay, pm, t0):
    """``e^{i w_j (mid_p - t0)}`` (and its decay), shape (N, len(pm)), the phase reduced as
    in the direct evaluation."""
    from .flat import _reduced_phase

    phase = _reduced_phase(omega, pm, t0)
    outer = np.cos(phase) + 1j * np.sin(phase)
    if decay is not None:
        with np.errstate(under="ignore"):
            outer = outer * np.exp(-np.outer(decay, pm - t0))
    return outer


def _panel_phases(omega, decay, h, pm, t0):
    """``e^{i w_j (mid_p - t0)}`` (and its decay), shape (c, N), for centres ``pm`` that are
    ``t0 + (2 p + 1) h`` in float64, ``p`` consecutive.

    ``mid_p - t0 = (2 p + 1) h + e_p`` with ``e_p`` (a few ulps of ``t``) formed exactly;
    ``p = p_0 + q B + r`` splits the first term's factor into ``e^{i w (2 p_0 + 2 q B) h}``
    and ``e^{i w (2 r + 1) h}``, each phase formed in double-double and reduced mod
    ``2 pi`` like :func:`hubbeam.flat._reduced_phase`, so that only ``2 sqrt(c)``
    exponentials per mode are evaluated; ``e^{(i w - decay) e_p}`` is its Taylor polynomial
    of degree 3 (``|w e_p|`` is at most ``w h 2^-20`` for panels no shorter than
    :data:`MIN_RELATIVE_HALF` of ``|t|``, below ``1e-4``: the rest is below 1e-17)."""
    c = pm.size
    d_hi = pm - t0
    bb = d_hi - pm
    d_lo = (pm - (d_hi - bb)) + (-t0 - bb)  # mid_p - t0 = d_hi + d_lo exactly
    p0 = float(np.round((d_hi[0] / h - 1.0) / 2.0))
    k = 2.0 * (p0 + np.arange(c)) + 1.0
    k_hi, k_lo = _two_prod(k, h)
    off = (d_hi - k_hi) + (d_lo - k_lo)  # e_p
    bsz = max(1, math.isqrt(c))
    n_q = -(-c // bsz)
    blocks = _phase_factors(omega, decay, h, 2.0 * p0 + 2.0 * bsz * np.arange(n_q))  # (N, q)
    within = _phase_factors(omega, decay, h, 2.0 * np.arange(bsz) + 1.0)  # (N, B)
    rot = (blocks[:, :, None] * within[:, None, :]).reshape(omega.size, -1)[:, :c].T
    lam = 1j * omega if decay is None else 1j * omega - decay
    z = np.outer(off, lam)
    return rot * (1.0 + z * (1.0 + z * (0.5 + z / 6.0)))


def _phase_factors(omega, decay, h, k):
    """``e^{(i w_j - decay_j) h k}`` for float integers ``k``, shape (N, k.size), the phase
    ``w h k`` in double-double reduced mod ``2 pi`` (Cody-Waite) before ``cos`` and ``sin``."""
    from .flat import _TWO_PI

    c_hi, c_lo = _two_prod(omega, h)
    p, e = _two_prod(c_hi[:, None], k[None, :])
    e += c_lo[:, None] * k[None, :]
    n = np.round(p * (1.0 / (2.0 * math.pi)))
    c1, c2, c3 = _TWO_PI
    phase = ((p - n * c1) - n * c2) + (e - n * c3)
    out = np.cos(phase) + 1j * np.sin(phase)
    if decay is not None:
        with np.errstate(under="ignore"):
            out = out * np.exp(-np.outer(decay, h * k))
    return out


def _parts_at(pm, h, xa, t0, span, parts) -> np.ndarray:
    """The non-oscillating parts at ``pm_p + h xa_l`` (``xa`` increasing), shape
    (2 N + 1, len(pm), len(xa)), from their re-expansions on panels of ``x``: the points in
    increasing order, each panel of ``x`` one matrix product."""
    from .flat import _chebyshev_rows

    xe, xm, xh, local = parts
    tl = (pm[:, None] - t0) + h * xa[None, :]  # increasing: runs of equal gi
    xf = np.clip(tl * (2.0 / span) - 1.0, -1.0, 1.0).ravel()
    gi = np.clip(np.searchsorted(xe, xf, side="right") - 1, 0, xm.size - 1)
    bounds = np.searchsorted(gi, np.arange(xm.size + 1))
    ug = (xf - xm[gi]) / xh[gi]
    rows = np.empty((local.shape[2], xf.size))
    if rows.shape[0] > 1:
        rows[1] = ug
    _chebyshev_rows(rows, ug)
    at = np.empty((local.shape[1], xf.size))
    for g in np.flatnonzero(bounds[1:] > bounds[:-1]).tolist():
        j0, j1 = bounds[g], bounds[g + 1]
        np.matmul(local[g], rows[:, j0:j1], out=at[:, j0:j1])
    return at.reshape(local.shape[1], pm.size, xa.size)


def _smooth_values(omega, decay, h, mid, t0, span, x, parts, noise):
    """The control at the Chebyshev points ``mid_p + h x_l`` of every panel (shape
    (panels, m + 1), the points in increasing order), the non-oscillating parts taken as
    Chebyshev series of low degree on each panel of ``t``.

    A panel of ``t`` is a small piece of a panel of ``x``: the parts are far smoother there
    than the oscillating factor. Per chunk of panels they are sampled at ``L + 1`` points a
    panel (``L`` the lowest of :data:`_PANEL_PARTS_DEGREES` whose last two coefficients lie
    within ``noise``, the parts' own rounding, on every panel of the chunk) instead of the
    ``m + 1`` of :func:`_modal_values`; with ``g_jpk`` the coefficients of ``G_j`` on panel
    ``p``,

        v = R + Re sum_(j, k) [e^{i w_j (mid_p - t0)} g_jpk] [e^{i w_j h x_l} T_k(x_l)],

    one real matrix product per chunk (``2 N (L + 1)`` terms a point). A chunk that no
    such ``L`` resolves is evaluated point by point (:func:`_modal_values`).
    """
    n_modes = omega.size
    xa = x[::-1].copy()
    inner = _inner_phases(omega, decay, h, xa)  # (N, m + 1)
    rules = {}
    for deg in _PANEL_PARTS_DEGREES:
        y, mat, _ = _interpolation(deg)
        basis = np.polynomial.chebyshev.chebvander(xa, deg).T  # (L + 1, m + 1)
        w = inner[:, None, :] * basis[None, :, :]  # (N, L + 1, m + 1)
        # rows in the order of the interleaved (Re, Im) of g: Re(a b) = a_re b_re - a_im b_im
        w = np.stack([w.real, -w.imag], axis=2).reshape(-1, xa.size)
        rules[deg] = (y[::-1].copy(), mat[:, ::-1].T.copy(), basis, w)
    values = np.empty((mid.size, xa.size))
    per = max(1, _BUILD_CHUNK // (16 * n_modes + 8))
    for a in range(0, mid.size, per):
        pm = mid[a : a + per]
        c = pm.size
        for deg in _PANEL_PARTS_DEGREES:
            ya, dct, _, _ = rules[deg]
            at = _parts_at(pm, h, ya, t0, span, parts)  # (2 N + 1, c, L + 1)
            coef = (at.reshape(-1, deg + 1) @ dct).reshape(at.shape)
            if np.all(np.max(np.abs(coef[:, :, -2:]), axis=(1, 2)) <= noise):
                break
        else:
            values[a : a + c] = _modal_values(omega, decay, h, pm, t0, span, x, parts)
            continue
        _, _, basis, w = rules[deg]
        g = np.empty((c, n_modes, deg + 1), dtype=complex)
        g.real = coef[1 : 1 + n_modes].transpose(1, 0, 2)
        g.imag = coef[1 + n_modes :].transpose(1, 0, 2)
        g *= _panel_phases(omega, decay, h, pm, t0)[:, :, None]
        values[a : a + c] = coef[0] @ basis + g.view(float).reshape(c, -1) @ w
    return values


def _modal_values(omega, decay, h, mid, t0, span, x, parts):
    """The control at the Chebyshev points ``mid_p + h x_l`` of every panel, shape
    (panels, m + 1), the points of a panel in increasing order (``x`` reversed): every part
    evaluated at every point (where :func:`_smooth_values` finds no low degree)."""
    n_modes, m = omega.size, x.size - 1
    xa = x[::-1].copy()
    inner = _inner_phases(omega, decay, h, xa)  # (N, m + 1)
    values = np.empty((mid.size, m + 1))
    per = max(1, _POINT_CHUNK // (m + 1))
    for a in range(0, mid.size, per):
        pm = mid[a : a + per]
        at = _parts_at(pm, h, xa, t0, span, parts)  # (2 N + 1, c, m + 1)
        e = _outer_phases(omega, decay, pm, t0)[:, :, None] * inner[:, None, :]
        val = at[0] + np.einsum("ncl,ncl->cl", e.real, at[1 : 1 + n_modes])
        val -= np.einsum("ncl,ncl->cl", e.imag, at[1 + n_modes :])
        values[a : a + pm.size] = val
    return values


#: Degrees tried for the local re-expansions of the non-oscillating parts, in order; the
#: last is :func:`panel_degree` of their half swing (the worst case, a Chebyshev polynomial
#: of the full degree). The first whose last two coefficients lie within
#: :data:`PARTS_NOISE` ``eps sum_k |c_k|`` of each part (its float64 evaluation's own
#: rounding, where the coefficients of a resolved part end: measured 4-12) is kept; the parts
#: of a plan are far smoother than the worst case (degree 16-20 suffices on the plans of
#: benchmarks/bench_speed.py).
_PARTS_DEGREES = (16, 20, 24)
PARTS_NOISE = 16.0


def _local_parts(parts: np.ndarray, degree: int):
    """The parts ``parts`` (rows: Chebyshev series of degree ``degree`` in ``x``) re-expanded
    on panels of ``x`` sweeping ``2 HALF_SWING_POLYNOMIAL`` of their phase: ``(edges, mid,
    half, local)`` with ``local`` of shape (panels, rows, mc + 1), or None."""
    from .flat import _chebyshev_rows

    worst = panel_degree(HALF_SWING_POLYNOMIAL)
    if degree <= min(_PARTS_DEGREES[0], worst):
        return np.array([-1.0, 1.0]), np.zeros(1), np.ones(1), parts[None]
    xe = panel_edges(-1.0, 1.0, 0.0, degree, HALF_SWING_POLYNOMIAL)
    xm, xh = 0.5 * (xe[:-1] + xe[1:]), 0.5 * (xe[1:] - xe[:-1])
    if not np.all(xh > 0.0):
        return None

    def global_parts(xs):
        rows = np.empty((degree + 1, xs.size))
        rows[1] = xs
        _chebyshev_rows(rows, xs)
        return parts @ rows

    noise = PARTS_NOISE * np.finfo(float).eps * np.sum(np.abs(parts), axis=1)
    coef = _lowest_resolved(global_parts, xm, xh, -1.0, 1.0, worst, noise)  # (rows, P, mc+1)
    return xe, xm, xh, np.ascontiguousarray(np.moveaxis(coef, 1, 0))


def _lowest_resolved(f, mid, half, lo: float, hi: float, worst: int, noise):
    """Chebyshev coefficients of ``f`` on the panels ``mid +- half`` (shape ``(..., P, m +
    1)``, leading axes those of ``f``'s values) at the lowest of :data:`_PARTS_DEGREES`
    whose last two coefficients lie within ``noise`` (per leading row) on every panel, else
    at ``worst``."""
    for mc in (*(d for d in _PARTS_DEGREES if d < worst), worst):
        x, mat, dmat = _interpolation(mc)
        coef = _corrected_values(f, mid, half, x, dmat, lo, hi) @ mat.T
        if np.all(np.max(np.abs(coef[..., -2:]), axis=(-2, -1)) <= noise):
            break
    return coef


#: Most cells of the lookup table.
_MAX_CELLS = 1 << 20


def _lookup(edges: np.ndarray) -> np.ndarray | None:
    """The panel of the start of each cell (:attr:`PiecewiseChebyshev.lut`), or None."""
    span = edges[-1] - edges[0]
    narrowest = float(np.min(np.diff(edges)))
    cells = math.ceil(4.0 * span / narrowest) if narrowest > 0 else _MAX_CELLS + 1
    if cells > _MAX_CELLS:
        return None
    starts = edges[0] + np.arange(cells) * (span / cells)
    lut = np.searchsorted(edges, starts, side="right") - 1
    return np.clip(lut, 0, edges.size - 2).astype(np.intp)
