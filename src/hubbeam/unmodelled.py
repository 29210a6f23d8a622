"""The dynamic share of the unmodelled modes in the root moment and the tip deflection.

``HubBeam.root_moment(x, v)`` and ``HubBeam.tip_deflection(x, v)`` add the quasi-static
share of the modes above ``N`` (the mode-acceleration method, docs/theory.md section 12.6).
What that leaves is the dynamic response of those modes, and most of it is not smooth: a
plan whose hub acceleration ``v`` (or ``v'``, ``v''``) jumps where it starts or ends (the
paper's minimal polynomial jumps by ``v(t0) = 0.196`` rad/s^2 at ``N = 1``) sets the
unmodelled modes ringing, and no quasi-static term holds that. This module adds it
(docs/theory.md section 12.8):

- for every jump of the plan's ``v`` and its derivatives at a time ``t_k``, the free
  vibration of each mode ``N < j <= M`` that the jump sets off,
  ``-exp(-zeta_j omega_j s) (dQ_j cos(w_j s) + (dQ_j' + zeta_j omega_j dQ_j) sin(w_j s) / w_j)``
  with ``s = t - t_k``, ``w_j = omega_j sqrt(1 - zeta_j^2)`` and ``dQ_j``, ``dQ_j'`` the
  jumps of the mode's particular (slowly varying) response
  ``Q_j = b_j sum_i e_i v^(i) / omega_j^(i+2)``;
- the smooth part of ``Q_j`` beyond the quasi-static term: ``sum_{j>N} g_j b_j
  (e_1 v'/omega_j^3 + e_2 v''/omega_j^4)``, ``e_1 = -2 zeta_j``, ``e_2 = 4 zeta_j^2 - 1``.

Each is weighted by ``g_j = EI u_j''(0)`` (root moment) or ``u_j(l)`` (tip deflection). The
number of modes ``M`` is chosen per plan from the size of the jumps, so that the modes left
out contribute less than ``rtol`` of the output's static scale; :meth:`UnmodelledShare.bound`
states what is left.

The modes above ``N`` are taken at rest before the plan starts (a vibrating start describes
the modelled modes only), with the beam's damping ratio (for a per-mode sequence, the last
ratio given for the modes beyond it).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import _validate as val

__all__ = ["Jump", "UnmodelledShare", "series_derivatives", "unmodelled_share"]

#: Quantities this module corrects.
QUANTITIES = ("root_moment", "tip_deflection")
#: Modal data used at most (float64-stable far beyond: beam.py).
MAX_MODES = 2000
#: Derivatives of ``v`` whose jumps enter the transients (``v, v', ..., v^(5)``).
JUMP_ORDERS = 6
#: Derivatives of ``v`` in the smooth part (``v', ..., v^(4)``).
SMOOTH_ORDERS = 4
#: The transients take modes until the rest is below this share of the static scale.
RTOL = 1e-7
#: Smooth terms below this many ``rtol`` of the scale are not evaluated.
_NEGLIGIBLE = 1e-3
#: Modes whose transients together stay below this many ``rtol`` are summed in float32.
_FLOAT32_SHARE = 100.0
#: Points per chunk of the transient sum (a ``modes x points`` block stays a few MiB).
_CHUNK = 2048


@dataclass(frozen=True)
class Jump:
    """A jump of the hub acceleration and its derivatives at ``time``.

    ``steps[i]`` is ``v^(i)(time+) - v^(i)(time-)`` [rad/s^(2+i)], ``i = 0..3``.
    """

    time: float
    steps: tuple[float, ...]


def _series_coefficients(zeta: np.ndarray, order: int) -> np.ndarray:
    """``e_0..e_order`` of ``1/(1 + 2 zeta s + s^2) = sum_i e_i s^i``, one row per mode."""
    e = np.zeros((order + 1, zeta.size))
    e[0] = 1.0
    if order >= 1:
        e[1] = -2.0 * zeta
    for i in range(2, order + 1):
        e[i] = -2.0 * zeta * e[i - 1] - e[i - 2]
    return e


@dataclass(frozen=True, eq=False)
class UnmodelledShare:
    """What the modes ``N < j <= modes_used`` add beyond their quasi-static share.

    Build it with :func:`unmodelled_share`; call it with a quantity and times.

    Attributes
    ----------
    n_modes : int
        ``N``, the modes of the model (already in the state).
    modes_used : int
        ``M``: the transients are summed over the modes ``N < j <= M``.
    jumps : tuple of Jump
        The plan's jumps.
    smooth : dict
        ``quantity -> (k1, k2)``: the output gains ``k1 v' + k2 v''`` (the smooth part of
        the unmodelled modes' response beyond the quasi-static term, modes up to
        :data:`MAX_MODES`).
    left : dict
        ``quantity -> bound`` of what is still missing [N m or m] (:meth:`bound`).
    """

    n_modes: int
    modes_used: int
    jumps: tuple[Jump, ...]
    smooth: dict
    left: dict
    _rates: np.ndarray = field(repr=False)  # (K,) decay rates zeta_j omega_j
    _freqs: np.ndarray = field(repr=False)  # (K,) damped frequencies
    _cos: dict = field(repr=False)  # quantity -> (J, K) amplitudes of cos
    _sin: dict = field(repr=False)  # quantity -> (J, K) amplitudes of sin
    _split: int = 0  # modes [0, split) summed in float64, the rest in float32

    def transient(self, quantity: str, t: object) -> np.ndarray:
        """The free vibration the jumps set off, at times of any shape [N m or m]."""
        q = _quantity(quantity)
        tt = val.finite_times("t", t)
        flat = tt.ravel()
        out = np.zeros(flat.size)
        if not self.jumps or self._freqs.size == 0:
            return out.reshape(tt.shape)
        damped = bool(np.any(self._rates > 0.0))
        split = self._split
        for k, jump in enumerate(self.jumps):
            # the jump at t0 acts from t0 on; a later one (the end) just after it
            after = flat >= jump.time if k == 0 else flat > jump.time
            idx = np.flatnonzero(after)
            ca, sa = self._cos[q][k], self._sin[q][k]
            ca32, sa32 = ca[split:].astype(np.float32), sa[split:].astype(np.float32)
            for a in range(0, idx.size, _CHUNK):
                sel = idx[a : a + _CHUNK]
                s = flat[sel] - jump.time
                ph = np.outer(self._freqs, s)
                if damped:
                    env = np.exp(-np.outer(self._rates, s))
                # the leading modes in float64; the small rest (each mode's whole
                # transient below 1e-5 of the scale) in float32, to about 3e-7 of itself
                c, sn = np.cos(ph[:split]), np.sin(ph[:split])
                if damped:
                    c *= env[:split]
                    sn *= env[:split]
                acc = ca[:split] @ c + sa[:split] @ sn
                if split < ph.shape[0]:
                    low = ph[split:]
                    low -= np.round(low * (0.5 / np.pi)) * (2.0 * np.pi)
                    low = low.astype(np.float32)
                    c32, s32 = np.cos(low), np.sin(low)
                    if damped:
                        e32 = env[split:].astype(np.float32)
                        c32 *= e32
                        s32 *= e32
                    acc += (ca32 @ c32 + sa32 @ s32).astype(float)
                out[sel] += acc
        return out.reshape(tt.shape)

    def __call__(self, quantity: str, t: object, derivatives: object = None) -> np.ndarray:
        """The transients plus, with ``derivatives`` (rows ``v', v'', ..., v^(S)``,
        ``S <= SMOOTH_ORDERS``, at the times ``t``), the smooth part ``sum_i k_i v^(i)``."""
        out = self.transient(quantity, t)
        if derivatives is None or np.size(derivatives) == 0:
            return out
        d = np.asarray(derivatives, dtype=float).reshape(-1, out.size)
        flat = out.ravel()
        for k, row in zip(self.smooth[_quantity(quantity)], d, strict=False):
            if k != 0.0:
                flat += k * row
        return flat.reshape(out.shape)

    def bound(self, quantity: str) -> float:
        """What the corrected output still misses [N m or m], to leading order.

        The transients of the modes ``j > M`` (the sum of their amplitudes) plus the next
        smooth terms, ``sum_{j>N} |g_j b_j| (|e_3| |v'''| / omega_j^5 + |e_4| |v''''| /
        omega_j^6)``, and the transients' own truncation (the jumps of ``v^(4)``,
        ``v^(5)``), bounded with the plan's derivative bounds given to
        :func:`unmodelled_share`.
        """
        return float(self.left[_quantity(quantity)])


def _quantity(quantity: str) -> str:
    if quantity not in QUANTITIES:
        raise ValueError(f"quantity must be 'root_moment' or 'tip_deflection', got {quantity!r}")
    return quantity


def _extra_modes(model, total: int):
    """Modal data of the first ``total`` modes of the model's beam (damping aside)."""
    beam = dataclasses.replace(model.beam, damping=0.0, hub_friction=(0.0, 0.0))
    return _modes_cached(beam, int(total))


@lru_cache(maxsize=8)
def _modes_cached(beam, total: int):
    return beam.modes(total)


def _extra_damping(model, total: int) -> np.ndarray:
    """Damping ratios of modes ``1..total``: the beam's, the last given repeated beyond."""
    d = model.beam.damping
    if isinstance(d, tuple):
        z = np.full(total, float(d[-1]) if d else 0.0)
        given = np.array(d[:total], dtype=float)
        z[: given.size] = given
        return z
    return np.full(total, float(d))


def unmodelled_share(
    model,
    jumps: tuple[Jump, ...],
    v_peak: float,
    *,
    derivative_peaks: tuple[float, ...] = (),
    smooth_peaks: tuple[float, ...] | None = None,
    rtol: float = RTOL,
    max_modes: int = MAX_MODES,
) -> UnmodelledShare | None:
    """The dynamic share of the modes above ``N`` for a plan with these jumps.

    Parameters
    ----------
    model : HubBeam
        Built from a :class:`~hubbeam.Beam` (None is returned for modal data: the modes
        above ``N`` are unknown).
    jumps : tuple of Jump
        The jumps of the plan's ``v`` and its derivatives ``0..JUMP_ORDERS-1`` (at its
        start, its end, any interior breakpoint), in time order.
    v_peak : float
        ``max |v|`` of the plan: with the static coefficient it sets the scale of each
        output, against which ``rtol`` chooses how many modes the transients need.
    derivative_peaks : tuple of float, optional
        For :meth:`UnmodelledShare.bound`: bounds of ``|v^(k)|`` along the plan for
        ``k = SMOOTH_ORDERS + 1, SMOOTH_ORDERS + 2`` and of the jumps of ``v^(k)`` for
        ``k = JUMP_ORDERS, JUMP_ORDERS + 1`` (missing ones count as 0).
    smooth_peaks : tuple of float, optional
        Bounds of ``|v'|, ..., |v^(SMOOTH_ORDERS)|``: smooth terms that stay below
        ``1e-3 rtol`` of the scale are left out (and counted in the bound).
    rtol : float, optional
        Modes are added to the transients until the rest is below ``rtol`` times the
        output's static scale ``|S| v_peak``.
    max_modes : int, optional
        At most this many modes in all.
    """
    if model.beam is None:
        return None
    n = model.n_modes
    total = max(val.count("max_modes", max_modes), n + 1)
    big = _extra_modes(model, total)
    sl = slice(n, total)
    w = big.frequencies[sl]
    bj = big.coupling[sl]
    zeta = _extra_damping(model, total)[sl]
    top = max(JUMP_ORDERS + 1, SMOOTH_ORDERS + 2)
    e = _series_coefficients(zeta, top)
    wd = w * np.sqrt(1.0 - zeta * zeta)
    gains = {
        "root_moment": model.beam.EI * big.root_curvature[sl],
        "tip_deflection": big.tip[sl],
    }
    statics = {
        "root_moment": abs(model.beam.EI * model.beam.root_moment_static),
        "tip_deflection": abs(model.beam.tip_deflection_static),
    }
    steps = np.zeros((len(jumps), JUMP_ORDERS))
    for k, jump in enumerate(jumps):
        s = np.asarray(jump.steps, dtype=float)[:JUMP_ORDERS]
        steps[k, : s.size] = s
    # jumps of Q_j = b_j sum_i e_i v^(i) / w^(i+2) and of Q_j' (docs/theory.md 12.8)
    inv = 1.0 / w
    dq = np.zeros((len(jumps), w.size))
    dq1 = np.zeros((len(jumps), w.size))
    for i in range(JUMP_ORDERS):
        dq += np.outer(steps[:, i], bj * e[i] * inv ** (i + 2))
        if i >= 1:
            dq1 += np.outer(steps[:, i], bj * e[i - 1] * inv ** (i + 1))
    a_cos = -dq
    a_sin = -(dq1 + zeta * w * dq) / wd
    peaks = np.zeros(4)
    given = np.abs(np.asarray(derivative_peaks, dtype=float))[:4]
    peaks[: given.size] = given
    scale_v = abs(float(v_peak))
    keep = split = 0
    envelopes = {}
    for q, g in gains.items():
        env = np.sum(np.abs(a_cos) + np.abs(a_sin), axis=0) * np.abs(g)  # per mode
        tail = np.concatenate([np.cumsum(env[::-1])[::-1], [0.0]])  # tail[i] = sum_{m>=i}
        tol = rtol * statics[q] * scale_v
        need = int(np.argmax(tail <= tol))  # the first count whose rest is within tol
        keep = max(keep, need)
        split = max(split, int(np.argmax(tail <= _FLOAT32_SHARE * tol)))
        envelopes[q] = (env, tail)
    cos_amp, sin_amp, smooth, left = {}, {}, {}, {}
    s1, s2 = SMOOTH_ORDERS + 1, SMOOTH_ORDERS + 2
    for q, g in gains.items():
        gb = g * bj
        ks = [float(np.sum(gb * e[i] * inv ** (i + 2))) for i in range(1, SMOOTH_ORDERS + 1)]
        dropped = 0.0
        if smooth_peaks is not None:  # orders too small to matter are left out (and counted)
            for i, peak in enumerate(smooth_peaks[:SMOOTH_ORDERS]):
                if abs(ks[i]) * peak <= _NEGLIGIBLE * rtol * statics[q] * scale_v:
                    dropped += abs(ks[i]) * peak
                    ks[i] = 0.0
        smooth[q] = tuple(ks)
        cos_amp[q] = a_cos[:, :keep] * g[:keep]
        sin_amp[q] = a_sin[:, :keep] * g[:keep]
        env, tail = envelopes[q]
        rest = float(tail[keep])
        # modes beyond max_modes: the envelope falls at least like j^-3 (a j^-2 tail)
        if env.size:
            rest += float(env[-1]) * total / 2.0
        nxt = np.abs(gb) * (
            np.abs(e[s1]) * peaks[0] * inv ** (s1 + 2) + np.abs(e[s2]) * peaks[1] * inv ** (s2 + 2)
        )
        j1, j2 = JUMP_ORDERS, JUMP_ORDERS + 1
        njump = np.abs(gb) * (
            (np.abs(e[j1]) * inv ** (j1 + 2) + np.abs(e[j1 - 1]) * inv ** (j1 + 1)) * peaks[2]
            + (np.abs(e[j2]) * inv ** (j2 + 2) + np.abs(e[j2 - 1]) * inv ** (j2 + 1)) * peaks[3]
        )
        left[q] = dropped + rest + float(np.sum(nxt)) + 2.0 * len(jumps) * float(np.sum(njump))
    return UnmodelledShare(
        n_modes=n,
        modes_used=n + keep,
        jumps=tuple(jumps),
        smooth=smooth,
        left=left,
        _rates=(zeta * w)[:keep],
        _freqs=wd[:keep],
        _cos=cos_amp,
        _sin=sin_amp,
        _split=min(split, keep),
    )


def series_derivatives(series, orders: int, column: int = 0):
    """The derivatives ``f', f'', ..., f^(orders)`` of column ``column`` of a
    :class:`hubbeam.flat.ModalSeries`, as one ModalSeries with ``orders`` columns.

    ``f = R(x) + Re sum_j e^{mu_j (t - t0)} G_j(x)``, ``x = 2 (t - t0)/T - 1``,
    ``mu_j = -decay_j + i omega_j``: ``f' = (2/T) R'(x) + Re sum_j e^{mu_j (t - t0)}
    (mu_j G_j + (2/T) G_j')(x)``, the Chebyshev derivatives by ``numpy.polynomial``.
    """
    from numpy.polynomial import chebyshev as C

    from .flat import ModalSeries

    scale = 2.0 / (series.t1 - series.t0)
    r = series.rigid[:, column]
    m = r.size
    g = None if series.modal is None else series.modal[:, :, column]  # (m, N)
    mu = None
    if g is not None:
        decay = np.zeros(series.omega.size) if series.decay is None else series.decay
        mu = -decay + 1j * series.omega
    rig, mod = [], []
    for _ in range(orders):
        dr = np.zeros(m)
        if m > 1:
            dr[: m - 1] = scale * C.chebder(r)
        r = dr
        rig.append(r)
        if g is not None:
            dg = np.zeros_like(g)
            if m > 1:
                dg[: m - 1] = scale * C.chebder(g, axis=0)
            g = mu[None, :] * g + dg
            mod.append(g)
    rigid = np.stack(rig, axis=1)
    modal = None if g is None else np.stack(mod, axis=2)
    return ModalSeries(series.t0, series.t1, rigid, modal, series.omega, series.decay)


def series_share(model, series, v_peak: float | None = None, *, rtol: float = RTOL):
    """:func:`unmodelled_share` of a plan whose control is one ModalSeries on ``[t0, t1]``.

    The plan's ``v`` is the series inside ``[t0, t1]`` and 0 outside, so it jumps at
    ``t0`` (by ``v^(i)(t0)``) and at ``t1`` (by ``-v^(i)(t1)``). Returns
    ``(share, derivatives)``: the share (None for a model without mode shapes) and the
    ModalSeries of ``v', ..., v^(SMOOTH_ORDERS)`` for its smooth part.
    """
    if model.beam is None:
        return None, None
    top = max(JUMP_ORDERS + 1, SMOOTH_ORDERS + 2)
    d = series_derivatives(series, top)
    t0, t1 = series.t0, series.t1
    ends = np.array([t0, t1])
    v = series(ends)[0]
    dv = d(ends)  # (top, 2)
    at = np.vstack([v[None, :], dv])  # orders 0..top at t0, t1
    jumps = (
        Jump(float(t0), tuple(float(x) for x in at[:JUMP_ORDERS, 0])),
        Jump(float(t1), tuple(float(-x) for x in at[:JUMP_ORDERS, 1])),
    )
    grid = np.linspace(t0, t1, 4001)
    vals = np.abs(d(grid))
    if v_peak is None:
        v_peak = float(np.max(np.abs(series(grid)[0])))
    s1, s2 = SMOOTH_ORDERS + 1, SMOOTH_ORDERS + 2
    peaks = (
        1.25 * float(np.max(vals[s1 - 1])),
        1.25 * float(np.max(vals[s2 - 1])),
        float(np.max(np.abs(at[JUMP_ORDERS]))),
        float(np.max(np.abs(at[JUMP_ORDERS + 1]))),
    )
    smooth_peaks = tuple(1.25 * float(np.max(vals[i])) for i in range(SMOOTH_ORDERS))
    share = unmodelled_share(
        model, jumps, v_peak, derivative_peaks=peaks, smooth_peaks=smooth_peaks, rtol=rtol
    )
    orders = max(
        (i + 1 for q in QUANTITIES for i, k in enumerate(share.smooth[q]) if k), default=0
    )
    smooth = ModalSeriesColumns(series_derivatives(series, orders) if orders else None, orders)
    return share, smooth


@dataclass(frozen=True)
class ModalSeriesColumns:
    """The first ``count`` columns of a ModalSeries, 0 outside its interval."""

    series: object
    count: int

    def __call__(self, t: np.ndarray) -> np.ndarray:
        flat = np.asarray(t, dtype=float).ravel()
        out = np.zeros((self.count, flat.size))
        if self.series is None:
            return out
        inside = (flat >= self.series.t0) & (flat <= self.series.t1)
        if np.any(inside):
            out[:, inside] = self.series(flat[inside])[: self.count]
        return out
