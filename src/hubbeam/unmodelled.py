"""The dynamic share of the unmodelled modes in the root moment, the tip deflection and the
hub torque.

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
- the smooth part of ``Q_j`` beyond the quasi-static term, ``sum_{j>N} g_j b_j
  sum_{i=1..4} e_i v^(i) / omega_j^(i+2)`` (``e_1 = -2 zeta_j``, ``e_2 = 4 zeta_j^2 - 1``);
- for the modes this series does not reach (a plan that varies as fast as they ring, such
  as a near bang-bang optimal plan), their exact response to ``v`` (:func:`exact_block`).

Each is weighted by ``g_j = EI u_j''(0)`` (root moment) or ``u_j(l)`` (tip deflection); the
torque weighs ``q_j`` by ``rho b_j omega_j^2`` and ``q_j'`` by ``2 rho zeta_j omega_j b_j``
(mode ``j`` adds ``-rho b_j q_j''`` to it, whose quasi-static share the model's rigid inertia
already holds: docs/theory.md section 12.8, "The hub torque"). The
number of modes ``M`` is chosen per plan from the size of the jumps, so that the modes left
out contribute less than ``RTOL`` of the output's static scale; :meth:`UnmodelledShare.bound`
states what is left.

The modes above ``N`` are taken at rest before the plan starts (a vibrating start describes
the modelled modes only), with the beam's damping ratio (for a per-mode sequence, the last
ratio given for the modes beyond it).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import _validate as val

__all__ = [
    "ExactBlock",
    "Jump",
    "UnmodelledShare",
    "exact_block",
    "series_derivatives",
    "series_share",
    "unmodelled_share",
]

#: Quantities this module corrects (the torque where the model has a hub inertia).
QUANTITIES = ("root_moment", "tip_deflection", "torque")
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
        ``M``: the modes ``N < j <= M`` have a dynamic share (the exact block's modes first,
        if any, then those of the transients); the smooth terms run to :data:`MAX_MODES`.
    jumps : tuple of Jump
        The plan's jumps.
    smooth : dict
        ``quantity -> (k_1, ..., k_4)``: the output gains ``sum_i k_i v^(i)`` (the smooth
        part of the unmodelled modes' response beyond the quasi-static term, modes up to
        :data:`MAX_MODES`; 0 where too small to matter).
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
    block: object = None  # ExactBlock of the modes the series does not reach, or None

    def transient(self, quantity: str, t: object) -> np.ndarray:
        """The free vibration the jumps set off, at times of any shape [N m or m]."""
        q = _held(self, quantity)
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
        if self.block is not None:
            out = out + self.block(_held(self, quantity), t).reshape(out.shape)
        if derivatives is None or np.size(derivatives) == 0:
            return out
        d = np.asarray(derivatives, dtype=float).reshape(-1, out.size)
        flat = out.ravel()
        for k, row in zip(self.smooth[_held(self, quantity)], d, strict=False):
            if k != 0.0:
                flat += k * row
        return flat.reshape(out.shape)

    def bound(self, quantity: str) -> float:
        """What the corrected output still misses [N m or m], to leading order.

        The transients of the modes ``j > M`` (the sum of their amplitudes), the next smooth
        terms ``sum_j |g_j b_j| |e_i| max|v^(i)| / omega_j^(i+2)`` (``i = 5, 6``), the
        transients of the jumps of ``v^(6)``, ``v^(7)`` and the smooth terms too small to be
        evaluated, bounded with the plan's derivative bounds given to
        :func:`unmodelled_share` (docs/theory.md section 12.8).
        """
        return float(self.left[_held(self, quantity)])


def _quantity(quantity: str) -> str:
    if quantity not in QUANTITIES:
        raise ValueError(
            f"quantity must be 'root_moment', 'tip_deflection' or 'torque', got {quantity!r}"
        )
    return quantity


def _held(share, quantity: str) -> str:
    """``quantity``, checked, and held by ``share`` (the torque needs the hub inertia)."""
    q = _quantity(quantity)
    if q not in share._cos:
        raise ValueError("the torque needs the hub inertia J0: give Beam(..., hub_inertia=J0)")
    return q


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
    start: int | None = None,
    block: ExactBlock | None = None,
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
    start : int, optional
        The series covers the modes ``start < j <= max_modes`` (default ``N``); the modes
        ``N < j <= start`` are then those of ``block``, their exact response.
    block : ExactBlock, optional
        Added to the output (:func:`exact_block`).
    """
    if model.beam is None:
        return None
    n = model.n_modes if start is None else int(start)
    total = max(val.count("max_modes", max_modes), n + 1)
    big = _extra_modes(model, total)
    sl = slice(n, total)
    w = big.frequencies[sl]
    bj = big.coupling[sl]
    zeta = _extra_damping(model, total)[sl]
    top = max(JUMP_ORDERS + 1, SMOOTH_ORDERS + 2)
    e = _series_coefficients(zeta, top)
    wd = w * np.sqrt(1.0 - zeta * zeta)
    gains = _gains(model, big, n, total)
    statics = _statics(model)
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
    # an output sum_j g_j q_j + gd_j q_j': the transients' rates from the same amplitudes
    alpha = zeta * w
    amplitudes = {
        q: (
            g * a_cos + gd * (wd * a_sin - alpha * a_cos),
            g * a_sin - gd * (wd * a_cos + alpha * a_sin),
        )
        for q, (g, gd) in gains.items()
    }
    peaks = np.zeros(4)
    given = np.abs(np.asarray(derivative_peaks, dtype=float))[:4]
    peaks[: given.size] = given
    scale_v = abs(float(v_peak))
    keep = split = 0
    envelopes = {}
    for q in gains:
        ac, asn = amplitudes[q]
        env = np.sum(np.abs(ac) + np.abs(asn), axis=0)  # per mode
        tail = np.concatenate([np.cumsum(env[::-1])[::-1], [0.0]])  # tail[i] = sum_{m>=i}
        tol = rtol * statics[q] * scale_v
        need = int(np.argmax(tail <= tol))  # the first count whose rest is within tol
        keep = max(keep, need)
        split = max(split, int(np.argmax(tail <= _FLOAT32_SHARE * tol)))
        envelopes[q] = (env, tail)
    cos_amp, sin_amp, smooth, left = {}, {}, {}, {}
    s1, s2 = SMOOTH_ORDERS + 1, SMOOTH_ORDERS + 2
    for q, (g, gd) in gains.items():
        gb, gdb = g * bj, gd * bj
        # Q_j = b_j sum_i e_i v^(i) / w^(i+2) beyond its quasi-static term, and Q_j'
        ks = [
            float(np.sum(gb * e[i] * inv ** (i + 2) + gdb * e[i - 1] * inv ** (i + 1)))
            for i in range(1, SMOOTH_ORDERS + 1)
        ]
        dropped = 0.0
        if smooth_peaks is not None:  # orders too small to matter are left out (and counted)
            for i, peak in enumerate(smooth_peaks[:SMOOTH_ORDERS]):
                if abs(ks[i]) * peak <= _NEGLIGIBLE * rtol * statics[q] * scale_v:
                    dropped += abs(ks[i]) * peak
                    ks[i] = 0.0
        smooth[q] = tuple(ks)
        cos_amp[q] = amplitudes[q][0][:, :keep]
        sin_amp[q] = amplitudes[q][1][:, :keep]
        env, tail = envelopes[q]
        gb = (np.abs(g) + np.abs(gd) * w) * np.abs(bj)  # the rate term's size, for the bounds
        rest = float(tail[keep])
        # modes beyond max_modes: the envelope of the root moment and the tip falls at least
        # like j^-3 (a j^-2 tail); the torque's, rho b_j^2 [v], only like j^-2: its jumps of v
        # take the exact rest of sum_j rho b_j^2 (Parseval: J - J0), and the other orders,
        # which fall faster, a j^-1 tail
        if env.size:
            rest += float(env[-1]) * total / (1.0 if q == "torque" else 2.0)
        if q == "torque":
            beyond = float(model.beam.total_inertia - model.beam.hub_inertia)
            beyond -= model.rho * float(np.sum(big.coupling**2))
            rest += max(beyond, 0.0) * float(np.sum(np.abs(steps[:, 0])))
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
        n_modes=model.n_modes,
        modes_used=n + keep,
        jumps=tuple(jumps),
        smooth=smooth,
        left=left,
        _rates=(zeta * w)[:keep],
        _freqs=wd[:keep],
        _cos=cos_amp,
        _sin=sin_amp,
        _split=min(split, keep),
        block=block,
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
    ``t0`` (by ``v^(i)(t0)``) and at ``t1`` (by ``-v^(i)(t1)``). The modes for which the
    asymptotic series would leave more than ``rtol / 10`` of the scale (a plan that varies
    as fast as they ring, such as a near bang-bang optimal plan) get their exact response
    instead (:func:`exact_block`); the series covers the rest. Returns
    ``(share, derivatives)``: the share (None for a model without mode shapes) and the
    evaluator of ``v', ..., v^(SMOOTH_ORDERS)`` for its smooth part.
    """
    if model.beam is None:
        return None, None
    n = model.n_modes
    top = max(JUMP_ORDERS + 1, SMOOTH_ORDERS + 2)
    d = series_derivatives(series, top)
    t0, t1 = series.t0, series.t1
    ends = np.array([t0, t1])
    v = series(ends)[0]
    at = np.vstack([v[None, :], d(ends)])  # orders 0..top at t0, t1
    grid = np.linspace(t0, t1, 4001)
    vals = np.abs(np.vstack([series(grid)[:1], d(grid)]))
    if v_peak is None:
        v_peak = float(np.max(vals[0]))
    # bounds of |v^(i)| along the plan (the grid's largest value with a margin, the ends)
    peaks_all = np.maximum(1.25 * np.max(vals, axis=1), np.max(np.abs(at), axis=1))
    jump_all = np.max(np.abs(at), axis=1)
    # which modes the series reaches: its first omitted terms, per mode
    total = max(MAX_MODES, n + 1)
    big = _extra_modes(model, total)
    w = big.frequencies[n:]
    zeta = _extra_damping(model, total)[n:]
    e = _series_coefficients(zeta, top)
    bj = big.coupling[n:]
    s1, s2, j1, j2 = SMOOTH_ORDERS + 1, SMOOTH_ORDERS + 2, JUMP_ORDERS, JUMP_ORDERS + 1
    with np.errstate(over="ignore"):
        terms = (
            np.abs(e[s1]) * peaks_all[s1] / w ** (s1 + 2)
            + np.abs(e[s2]) * peaks_all[s2] / w ** (s2 + 2)
            + 4.0
            * (np.abs(e[j1]) / w ** (j1 + 2) + np.abs(e[j1 - 1]) / w ** (j1 + 1))
            * jump_all[j1]
            + 4.0
            * (np.abs(e[j2]) / w ** (j2 + 2) + np.abs(e[j2 - 1]) / w ** (j2 + 1))
            * jump_all[j2]
        )
    gains = _gains(model, big, n, total)
    scales = _scales(model, v_peak)
    reach = 0
    for q, (g, gd) in gains.items():
        est = (np.abs(g) + np.abs(gd) * w) * np.abs(bj) * terms
        tail = np.concatenate([np.cumsum(est[::-1])[::-1], [0.0]])
        reach = max(reach, int(np.argmax(tail <= 0.1 * rtol * scales[q])))
    span = t1 - t0
    limit = int(np.searchsorted(w, MAX_PANELS * math.pi / span))  # the block's cost
    reach = min(reach, limit)
    block = None
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        ratios = (peaks_all[1:] / peaks_all[0]) ** (1.0 / np.arange(1, top + 1))
    rate = max(
        float(np.max(ratios)) if peaks_all[0] > 0 else 0.0, 2.0 * series.rigid.shape[0] / span
    )
    if not rate * span <= MAX_PANELS * math.pi:  # v too fast to resolve: the bound says so
        reach = 0
    while reach > 0 and reach * _block_panels(span, max(w[reach - 1], rate)) > MAX_BLOCK_WORK:
        reach = int(0.8 * reach)  # the block's cost is bounded; the bound counts the rest
    if reach > 0:
        block = exact_block(
            lambda t: series(t)[0],
            t0,
            t1,
            w[:reach],
            bj[:reach],
            zeta[:reach],
            {q: (g[:reach], gd[:reach]) for q, (g, gd) in gains.items()},
            rate,
        )
    start = n + reach
    jumps = (
        Jump(float(t0), tuple(float(x) for x in at[:JUMP_ORDERS, 0])),
        Jump(float(t1), tuple(float(-x) for x in at[:JUMP_ORDERS, 1])),
    )
    peaks = (peaks_all[s1], peaks_all[s2], jump_all[j1], jump_all[j2])
    smooth_peaks = tuple(float(x) for x in peaks_all[1 : SMOOTH_ORDERS + 1])
    share = unmodelled_share(
        model,
        jumps,
        v_peak,
        derivative_peaks=peaks,
        smooth_peaks=smooth_peaks,
        rtol=rtol,
        start=start,
        block=block,
    )
    orders = max((i + 1 for ks in share.smooth.values() for i, k in enumerate(ks) if k), default=0)
    smooth = ModalSeriesColumns(series_derivatives(series, orders) if orders else None, orders)
    return share, smooth


def _gains(model, big, n: int, total: int) -> dict:
    """``quantity -> (g, gd)``: each output is ``sum_j g_j q_j + gd_j q_j'`` over the modes
    ``n < j <= total``, beyond its quasi-static share ``sum_j g_j b_j v / omega_j^2``.

    The root moment and the tip deflection weigh ``q_j`` alone. Mode ``j`` adds
    ``rho b_j (omega_j^2 q_j + 2 zeta_j omega_j q_j' - b_j v) = -rho b_j q_j''`` to the hub
    torque (:meth:`hubbeam.HubBeam.torque` with every mode): ``g_j = rho b_j omega_j^2``,
    ``gd_j = 2 rho zeta_j omega_j b_j``, whose quasi-static share ``rho b_j^2 v`` is the
    term the model's rigid inertia already holds (docs/theory.md section 12.8).
    """
    sl = slice(n, total)
    none = np.zeros(total - n)
    out = {
        "root_moment": (model.beam.EI * big.root_curvature[sl], none),
        "tip_deflection": (big.tip[sl], none),
    }
    if model.rigid_inertia is not None:
        w, b = big.frequencies[sl], big.coupling[sl]
        zeta = _extra_damping(model, total)[sl]
        out["torque"] = (model.rho * b * w**2, 2.0 * model.rho * zeta * w * b)
    return out


def _statics(model) -> dict:
    """The static coefficient ``S`` of each output (its scale is ``|S| max|v|``): the
    beam's static responses, and for the torque the arm's whole inertia."""
    out = {
        "root_moment": abs(model.beam.EI * model.beam.root_moment_static),
        "tip_deflection": abs(model.beam.tip_deflection_static),
    }
    if model.rigid_inertia is not None:
        out["torque"] = abs(float(model.beam.total_inertia))
    return out


def _scales(model, v_peak: float) -> dict:
    """The static scale of each output, ``|S| max|v|``."""
    return {q: s * abs(v_peak) for q, s in _statics(model).items()}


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


# -- the exact response of the modes the asymptotic series does not reach -------------------

#: Chebyshev-Lobatto nodes per panel of the exact block.
_NODES = 24
#: Most panels the exact block may use (its cost grows with its fastest frequency).
MAX_PANELS = 200_000


#: Most (modes x panels) of the exact block (about a second of work).
MAX_BLOCK_WORK = 2_000_000


def _block_panels(span: float, fastest: float) -> int:
    """Panels of the exact block: ``fastest * h <= pi``, at least 4."""
    return int(min(max(4, math.ceil(span * fastest / math.pi)), MAX_PANELS))


@lru_cache(maxsize=2)
def _panel_matrices(n: int):
    """Lobatto nodes on [-1, 1], values -> Chebyshev coefficients, and cumulative integral."""
    from numpy.polynomial import chebyshev as C

    x = -np.cos(np.pi * np.arange(n) / (n - 1))
    vand = C.chebvander(x, n - 1)
    inv = np.linalg.inv(vand)
    integ = np.empty((n, n))
    for i in range(n):
        unit = np.zeros(n)
        unit[i] = 1.0
        integ[:, i] = C.chebval(x, C.chebint(unit, lbnd=-1.0))
    return x, inv, integ @ inv


@dataclass(frozen=True, eq=False)
class ExactBlock:
    """The response of the modes ``first < j <= last`` to the plan's ``v``, beyond their
    quasi-static share, exact to the interpolation (docs/theory.md section 12.8).

    On ``[t0, t1]`` a piecewise Chebyshev interpolant (``panels`` panels, 24 Lobatto nodes
    each) of ``sum_j g_j (q_j - b_j v / omega_j^2) + gd_j q_j'``; after ``t1`` the free
    vibration of those modes from their state at ``t1``.
    """

    first: int
    last: int
    t0: float
    t1: float
    panels: int
    _coef: dict = field(repr=False)
    _lam: np.ndarray = field(repr=False)
    _z1: np.ndarray = field(repr=False)
    _gain: dict = field(repr=False)  # quantity -> weights of Im z
    _gain_re: dict = field(repr=False)  # quantity -> weights of Re z

    def __call__(self, quantity: str, t: np.ndarray) -> np.ndarray:
        flat = np.asarray(t, dtype=float).ravel()
        out = np.zeros(flat.size)
        inside = (flat >= self.t0) & (flat <= self.t1)
        h = (self.t1 - self.t0) / self.panels
        coef = self._coef[quantity]
        idx = np.flatnonzero(inside)
        for a in range(0, idx.size, 8 * _CHUNK):
            sel = idx[a : a + 8 * _CHUNK]
            s = (flat[sel] - self.t0) / h
            p = np.minimum(np.floor(s).astype(int), self.panels - 1)
            x = np.clip(2.0 * (s - p) - 1.0, -1.0, 1.0)
            c = coef[p]  # (points, n)
            b1 = np.zeros(sel.size)
            b2 = np.zeros(sel.size)
            x2 = 2.0 * x
            for i in range(c.shape[1] - 1, 0, -1):
                b1, b2 = c[:, i] + x2 * b1 - b2, b1
            out[sel] = c[:, 0] + x * b1 - b2
        late = np.flatnonzero(flat > self.t1)
        gain, gain_re = self._gain[quantity], self._gain_re[quantity]
        for a in range(0, late.size, _CHUNK):
            sel = late[a : a + _CHUNK]
            z = self._z1[:, None] * np.exp(np.outer(self._lam, flat[sel] - self.t1))
            out[sel] = gain @ z.imag + gain_re @ z.real
        return out


def exact_block(control, t0: float, t1: float, omega, b, zeta, gains: dict, rate: float):
    """Build the :class:`ExactBlock` of the modes given (``omega``, ``b``, ``zeta``, and the
    output weights ``gains[quantity]``: ``g`` on ``q``, or ``(g, gd)`` on ``q`` and ``q'``)
    for the control ``v = control(t)`` on ``[t0, t1]``.

    Each mode in first-order form: ``z = q' - conj(lambda) q``, ``z' = lambda z + b v``,
    ``q = Im z / Im lambda``, ``q' = Re z + Re(lambda) q``, from rest at ``t0``. On a panel
    ``[a, a + h]``, ``z(a + s) = e^{lambda s} (z(a) + b int_0^s e^{-lambda r} v(a + r) dr)``;
    the integrand is interpolated at 24 Chebyshev-Lobatto nodes and integrated spectrally,
    with ``|lambda| h`` and ``rate h`` at most pi (``rate``: how fast ``v`` itself varies).
    """
    w = np.asarray(omega, dtype=float)
    z_ = np.asarray(zeta, dtype=float)
    lam = -z_ * w + 1j * w * np.sqrt(1.0 - z_ * z_)
    span = t1 - t0
    panels = _block_panels(span, max(float(np.max(w)), float(rate)))
    h = span / panels
    x, inv, integ = _panel_matrices(_NODES)
    s = 0.5 * h * (x + 1.0)  # offsets of the nodes in a panel
    decay = np.exp(-np.outer(lam, s))  # (K, n): e^{-lambda s}
    grow = np.exp(np.outer(lam, s))
    step = np.exp(lam * h)
    pairs = {q: g if isinstance(g, tuple) else (g, np.zeros_like(g)) for q, g in gains.items()}
    qs = {q: np.empty((panels, _NODES)) for q in pairs}
    static = {q: np.sum(g * b / w**2) for q, (g, _) in pairs.items()}
    weight = {q: (g + gd * lam.real) / lam.imag for q, (g, gd) in pairs.items()}
    weight_re = {q: np.asarray(gd, dtype=float) for q, (_, gd) in pairs.items()}
    z = np.zeros(w.size, dtype=complex)
    chunk = max(1, 4096 // max(1, w.size))
    for a in range(0, panels, chunk):
        pc = min(chunk, panels - a)
        starts = t0 + h * np.arange(a, a + pc)
        tn = np.minimum(starts[:, None] + s[None, :], t1)  # (pc, n)
        vn = np.asarray(control(tn.ravel()), dtype=float).reshape(pc, _NODES)
        # U[k, p, i] = int_0^{s_i} e^{-lambda_k r} v(a_p + r) dr
        u = decay[:, None, :] * vn[None, :, :]
        U = (0.5 * h) * np.einsum("kpj,ij->kpi", u, integ)
        zn = np.empty((w.size, pc, _NODES), dtype=complex)
        for p in range(pc):
            base = z[:, None] + b[:, None] * U[:, p, :]
            zn[:, p, :] = grow * base
            z = step * (z + b * U[:, p, -1])
        for q in pairs:
            part = np.einsum("k,kpi->pi", weight[q], zn.imag) - static[q] * vn
            if np.any(weight_re[q]):
                part += np.einsum("k,kpi->pi", weight_re[q], zn.real)
            qs[q][a : a + pc] = part
    coef = {q: qs[q] @ inv.T for q in pairs}
    return ExactBlock(
        first=0,
        last=w.size,
        t0=float(t0),
        t1=float(t1),
        panels=panels,
        _coef=coef,
        _lam=lam,
        _z1=z,
        _gain=weight,
        _gain_re=weight_re,
    )
