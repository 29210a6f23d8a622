"""Independent simulation of the hub-beam model (2.1) under a given control.

This module is the project's *verifier*: every control the library plans is checked by
integrating (2.1) here. It therefore shares no code with the flat-output or steering
formulas; it uses only the modal data ``omega_j, b_j`` of a :class:`~hubbeam.model.HubBeam`.

Method
------
Each block of (2.1) is integrated exactly by variation of constants. For the rigid mode

    theta(t) = theta(t0) + eta_0(t0) (t - t0) + int_{t0}^{t} (t - s) v(s) ds,
    eta_0(t) = eta_0(t0) + int_{t0}^{t} v(s) ds,

and for mode ``j``, with ``z_j = xi_j + i eta_j`` (so that ``z_j' = -i omega_j z_j + i b_j v``),

    z_j(t) = exp(-i omega_j (t - t0)) z_j(t0) + i b_j int_{t0}^{t} exp(-i omega_j (t - s)) v(s) ds.

With a modal damping ratio ``zeta_j`` (``eta_j' = -omega_j xi_j - 2 zeta_j omega_j eta_j + b_j v``)
the same holds for ``z_j = (s_j + i zeta_j) xi_j + i eta_j``, ``s_j = sqrt(1 - zeta_j^2)``, with
``exp(-i omega_j (t - s))`` replaced by the damped kernel
``exp(-(zeta_j omega_j + i omega_j s_j)(t - s))`` (docs/theory.md section 12.4); the phase
keeps its double-double form and the decay is a real factor.

The free part is exact whatever ``omega_j (t - t0)`` is. The integrals are computed with
composite Gauss-Legendre rules on uniform panels whose width keeps the phase swept by the
fastest mode within one panel at most ``nodes_per_panel / 2`` radians (about 12 nodes per
period of the fastest mode for 16 nodes), with at least ``MIN_PANELS`` panels over the
whole span so that smooth controls of high polynomial degree (a degree-800 Bernstein
polynomial with random coefficients is resolved to rounding) are also integrated to
rounding.

Phases. Within an interval ending at ``tau`` the panels (width ``h``) are numbered
``m = 0, 1, ...`` backwards from ``tau`` and grouped in blocks of ``B`` panels,
``m = q B + r``. For the node ``s`` at offset ``u = (1 - g) / 2`` of its panel,
``tau - s = h (q B + r + u)`` and

    exp(-i omega (tau - s)) = exp(-i omega h B q) * exp(-i omega h (r + u)).

Both phases are formed directly in double-double arithmetic (never by powers of a
one-step factor), so each factor, and their product, is accurate to a few units in the
last place even when ``omega (t1 - t0)`` is ``1e6`` rad (plain float64
``omega * (t1 - s)`` would carry an error of ``1e-16 * omega (t1 - t0)``). The second
factor is the same for every block (and for intervals of equal panel width), so the
per-node work is a real matrix product, and complex exponentials are evaluated only per
mode and block (about ``2 sqrt(K n)`` per mode for ``K`` panels instead of ``K n``).
Sums over blocks use numpy's pairwise summation; the state is propagated exactly between
consecutive grid times (output times and break points).

Error estimate: the same panels are integrated again with a coarser Gauss-Legendre rule
(``3/4`` of the nodes); :attr:`Simulation.error_estimate` is the 2-norm of the difference of
the two terminal states. It bounds the error of the coarse rule, hence (the fine rule
converging faster) is a pessimistic estimate for the returned fine result.

Controls with kinks or jumps are integrated to rounding only if their break points are
panel edges: pass them as ``breakpoints`` (or as output ``times``). An unaligned jump shows
up in ``error_estimate``.

A control given as Chebyshev series on panels of equal width (a plan's piecewise
re-expansion) is integrated without sampling by :func:`simulate_piecewise`: the integrals
above become the panels' coefficients times moments ``int e^{a u} T_k(u) du`` shared by all
panels (docs/theory.md section 11.2a).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import _validate as val
from .model import HubBeam

__all__ = [
    "MIN_PANELS",
    "Simulation",
    "free_response",
    "piecewise_obstacle",
    "simulate",
    "simulate_piecewise",
    "terminal_error",
]

#: Minimum number of panels over ``[t0, t1]`` when ``panels`` is not given.
MIN_PANELS = 192

#: Largest phase ``omega_max * h`` swept on one panel, per Gauss node of the fine rule.
PHASE_PER_NODE = 0.5

#: Elements (modes x panels) processed at once; bounds memory to ~ 10 x 8 B x this.
_CHUNK_ELEMENTS = 1 << 20

#: Intervals whose panel widths agree to this relative difference share in-block phases.
_SAME_WIDTH = 4 * np.finfo(float).eps

#: Largest number of panels accepted (a guard against absurd spans or frequencies).
MAX_PANELS = 200_000_000

Control = Callable[[np.ndarray], object]


# -- result ---------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Simulation:
    """The exact state of (2.1) along a simulated trajectory.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Output times.
    x : ndarray, shape (n_states, M)
        State at each output time (read-only).
    x_final : ndarray, shape (n_states,)
        State at ``t1`` (read-only), whether or not ``t1`` is an output time.
    error_estimate : float
        Absolute 2-norm estimate of the integration error in ``x_final``: the difference from
        the same panels integrated with a coarser Gauss-Legendre rule. Rounding (about
        ``1e-16 |x|``, more for very long spans) is not included. NaN for a simulation run
        with ``error_estimate=False``.
    panels : int
        Number of Gauss-Legendre panels used over ``[t0, t1]``.
    nodes_per_panel : int
        Gauss-Legendre nodes per panel of the returned (fine) rule.
    """

    t: np.ndarray
    x: np.ndarray
    x_final: np.ndarray
    error_estimate: float
    panels: int
    nodes_per_panel: int

    def terminal_error(self, x1: object) -> float:
        """``|x_final - x1|`` (2-norm); see :func:`terminal_error`."""
        return terminal_error(self, x1)


def terminal_error(sim: Simulation, x1: object) -> float:
    """2-norm distance of the simulated terminal state from a target ``x1``.

    Parameters
    ----------
    sim : Simulation
        A result of :func:`simulate`.
    x1 : array_like, shape (n_states,)
        Target state.

    Raises
    ------
    ValueError
        If ``x1`` has the wrong length or non-finite entries.
    """
    if not isinstance(sim, Simulation):
        raise TypeError(f"sim must be a Simulation, got {type(sim).__name__}")
    target = val.finite_vector("x1", x1, sim.x_final.shape[0])
    return float(np.linalg.norm(sim.x_final - target))


# -- public functions -----------------------------------------------------------------------


def simulate(
    model: HubBeam,
    control: Control,
    x0: object,
    t_span: object,
    times: object = None,
    *,
    panels: int | None = None,
    nodes_per_panel: int = 16,
    breakpoints: object = None,
    error_estimate: bool = True,
) -> Simulation:
    """Integrate (2.1) exactly (to quadrature accuracy) under the input ``v = control(t)``.

    Parameters
    ----------
    model : HubBeam
        The model; only ``model.omega`` and ``model.b`` are used.
    control : callable
        The hub acceleration ``v(t)``, **vectorized**: called with a float64 ndarray of times
        (any shape) it must return real finite values of the same shape. A constant ``a`` is
        ``lambda t: np.full_like(t, a)``. It is called on batches of quadrature nodes.
    x0 : array_like, shape (n_states,)
        State at ``t0``, in the order ``(xi_0, eta_0, xi_1, eta_1, ..., xi_N, eta_N)``.
    t_span : (float, float)
        ``(t0, t1)`` with ``t1 > t0``.
    times : array_like, optional
        Strictly increasing output times in ``[t0, t1]``; default ``(t0, t1)``.
    panels : int, optional
        Number of panels over ``[t0, t1]`` (their width; every interval between output
        times and break points gets at least one). Default: enough for the fastest mode and
        at least :data:`MIN_PANELS`. Fewer panels than the default may under-resolve; the
        ``error_estimate`` then says so.
    nodes_per_panel : int, optional
        Gauss-Legendre nodes per panel (2..64), default 16.
    breakpoints : array_like, optional
        A vector of times in ``[t0, t1]`` (any order, repeats allowed) where the control may have a
        kink or jump; panels are aligned to them. They are not output times.
    error_estimate : bool, optional
        Integrate again with the coarser rule for :attr:`Simulation.error_estimate`
        (default). ``False`` skips it (``error_estimate`` is then NaN): for a caller that
        estimates the error otherwise, for instance by a second simulation on other nodes,
        at about 40% fewer evaluations of ``control``.

    Returns
    -------
    Simulation

    Raises
    ------
    ValueError
        For a bad ``x0``, ``t_span``, ``times``, ``panels``, ``nodes_per_panel`` or
        ``breakpoints``, or if ``control`` returns values of the wrong shape, complex,
        boolean, string or non-finite values; the message names the argument.
    TypeError
        If ``model`` is not a :class:`HubBeam`, ``control`` is not callable or
        ``error_estimate`` is not a bool.
    """
    _check_model(model)
    if not callable(control):
        raise TypeError(f"control must be a callable v(t), got {type(control).__name__}")
    error_estimate = val.flag("error_estimate", error_estimate)
    x0 = model.check_state(x0, "x0")
    t0, t1 = _check_span(t_span)
    out_t = _check_times(times, t0, t1)
    brk = _check_breakpoints(breakpoints, t0, t1)
    n = val.count("nodes_per_panel", nodes_per_panel, minimum=2, maximum=64)
    if panels is not None:
        panels = val.count("panels", panels, maximum=MAX_PANELS)
    if out_t is None:
        out_t = np.array([t0, t1])

    grid = np.unique(np.concatenate(([t0, t1], out_t, brk)))
    h_target = _panel_width(model, t1 - t0, n, panels)
    counts = _panel_counts(grid, h_target)
    n_coarse = max(1, (3 * n) // 4)

    rules = (_gauss(n), _gauss(n_coarse)) if error_estimate else (_gauss(n),)
    # the blocks are sized for both rules either way, so the fine result does not depend on
    # whether the coarse one is computed
    integrals = _interval_integrals(model, control, grid, counts, rules, n + n_coarse)
    fine = _propagate(model, x0, grid, integrals[0])

    pick = np.searchsorted(grid, out_t)
    x = np.ascontiguousarray(fine[:, pick])
    x_final = fine[:, -1].copy()
    est = float("nan")
    if error_estimate:
        coarse = _propagate(model, x0, grid, integrals[1])
        est = float(np.linalg.norm(x_final - coarse[:, -1]))
    t_out = out_t.copy()
    for arr in (t_out, x, x_final):
        arr.setflags(write=False)
    return Simulation(
        t=t_out,
        x=x,
        x_final=x_final,
        error_estimate=est,
        panels=int(counts.sum()),
        nodes_per_panel=n,
    )


def free_response(model: HubBeam, x0: object, t: object, t0: float = 0.0) -> np.ndarray:
    """The unforced motion ``exp(A (t - t0)) x0`` in closed form.

    The hub rotates uniformly (``theta = theta0 + eta0 (t - t0)``) and each pair
    ``(xi_j, eta_j)`` rotates clockwise by the angle ``omega_j (t - t0)``, computed in
    double-double arithmetic so that large angles keep full accuracy.

    Parameters
    ----------
    model : HubBeam
    x0 : array_like, shape (n_states,)
        State at ``t0``.
    t : float or array_like
        Times (any shape, any sign of ``t - t0``).
    t0 : float, optional
        Time of ``x0``; default 0.

    Returns
    -------
    ndarray, shape (n_states,) + shape(t)
    """
    _check_model(model)
    x0 = model.check_state(x0, "x0")
    t0 = val.real_float("t0", t0)
    tt = val.finite_times("t", t)
    d_hi, d_lo = _two_sum(tt, -t0)
    out = np.empty((model.n_states, *tt.shape))
    out[0] = x0[0] + x0[1] * d_hi + x0[1] * d_lo
    out[1] = x0[1]
    shape = (-1,) + (1,) * tt.ndim
    wd, decay, _ = _rates(model)
    w = wd.reshape(shape)
    rot = _expmi(*_dd_times(w, d_hi, d_lo))
    if decay is not None:
        with np.errstate(over="ignore", under="ignore"):
            rot = rot * np.exp(-decay.reshape(shape) * (d_hi + d_lo))
    z = rot * _to_z(model, x0[2::2], x0[3::2]).reshape(w.shape)
    out[2::2], out[3::2] = _from_z(model, z, shape)
    return out


def simulate_piecewise(
    model: HubBeam, control: object, x0: object, *, error_estimate: bool = True
) -> Simulation:
    """Integrate (2.1) exactly under a piecewise Chebyshev control on panels of equal width.

    The control is ``v(t) = sum_k c[p, k] T_k((t - mid[p]) / half[p])`` on the panel
    ``edges[p] <= t < edges[p + 1]`` (the last panel closed): a
    :class:`hubbeam.piecewise.PiecewiseChebyshev`, or any object with those four arrays.
    Every panel's integral is formed from its coefficients, without sampling ``v``: with
    ``s = mid + half u`` and the kernel ``e^{-lambda (t1 - s)}`` of a mode (``lambda = i
    omega_j``, damped ``zeta_j omega_j + i omega_j s_j``: see the module docstring),

        int e^{-lambda (t1 - s)} v(s) ds = half e^{-lambda (t1 - mid)} sum_k c_k M_k(lambda half),
        M_k(a) = int_{-1}^{1} e^{a u} T_k(u) du,

    and ``M`` is the same for every panel, so the whole integral is one matrix product
    (panels x degree x modes) and one phase per panel and mode (double-double, as in
    :func:`simulate`). The moments come from a Gauss-Legendre rule with enough nodes for
    ``T_k`` times ``e^{a u}`` (exact to rounding; ``a`` itself in double-double); the
    rigid mode takes ``int T_k`` and ``int u T_k``. The float64 panel edges and centres do
    not bisect exactly: the few ``1e-16 |t|`` by which ``[mid - half, mid + half]`` misses
    ``[edges[p], edges[p + 1]]`` are added to second order (exactly, by two-sum); panels
    that miss by more than :data:`MAX_EDGE_MISS` half widths are refused
    (:func:`piecewise_obstacle`). The free motion is exact.

    Parameters
    ----------
    model : HubBeam
        The model; only ``omega``, ``b`` (and ``zeta``) are used.
    control : PiecewiseChebyshev or object
        With attributes ``edges`` (P + 1, increasing), ``mid`` and ``half`` (P, every
        ``half`` equal) and ``coef`` (P, m + 1), all finite.
    x0 : array_like, shape (n_states,)
        State at ``edges[0]``.
    error_estimate : bool, optional
        Compute the moments again with a rule of other nodes (more of them); the distance
        between the two terminal states (the moments' truncation) plus the typical
        rounding of the sums over panels (:func:`_summation_rounding`) is
        :attr:`Simulation.error_estimate` (default).

    Returns
    -------
    Simulation
        Output times ``(edges[0], edges[-1])``; ``panels`` is P, ``nodes_per_panel`` the
        moment rule's nodes.

    Raises
    ------
    ValueError
        For a bad ``x0``; non-finite, complex, boolean, string or ill-shaped arrays;
        panels of unequal width, or edges and centres that miss equal centred panels (far
        from ``t = 0`` float64 cannot place short panels); or panels so wide against the
        fastest mode (``omega_max half`` above :data:`MAX_EXACT_SWING`) that the moment
        rule would need too many nodes. Use :func:`simulate` for those; the message names
        the attribute.
    TypeError
        If ``model`` is not a :class:`HubBeam`, ``control`` lacks the attributes or
        ``error_estimate`` is not a bool.
    """
    _check_model(model)
    error_estimate = val.flag("error_estimate", error_estimate)
    pieces = _check_pieces(control)
    x0 = model.check_state(x0, "x0")
    obstacle = _obstacle(model, pieces)
    if obstacle is not None:
        raise ValueError(obstacle)
    edges, mid, half, coef, geo = pieces
    t0, t1 = float(edges[0]), float(edges[-1])
    h = float(half[0])
    wd, decay, _ = _rates(model)
    lam = 1j * wd if decay is None else decay + 1j * wd
    m = coef.shape[1] - 1
    q = _moment_nodes(m, float(np.max(model.omega)) * h)
    rules = (q, q + 8) if error_estimate else (q,)
    moments = [_moments(wd, decay, h, m, n) for n in rules]

    # the panels [edges_p, edges_p+1] against [mid - h, mid + h]: to second order in the
    # misses, with g = K v and g' = K (lambda v + v' / h) at the ends (K' = lambda K)
    k = np.arange(m + 1, dtype=float)
    v_up, dv_up = coef.sum(axis=1), coef @ (k * k)
    sign = (-1.0) ** np.arange(m + 1)
    v_down, dv_down = coef @ sign, -(coef @ (sign * k * k))
    d_up, d_down, lag = geo.up, geo.down, geo.lag
    up1 = d_up * v_up + 0.5 * d_up * d_up * dv_up / h  # the parts without lambda
    up2 = 0.5 * d_up * d_up * v_up  # times lambda
    down1 = d_down * v_down + 0.5 * d_down * d_down * dv_down / h
    down2 = 0.5 * d_down * d_down * v_down
    end_rate = float(np.sum(up1 - down1))
    end_angle = float(  # kernel t1 - s: g' = -v + (t1 - s) v' / h
        np.sum(up1 * (lag - h) - up2 - down1 * (lag + h) + down2)
    )
    h_hi, h_lo = _two_prod(wd, h)
    edge_up, edge_down = _expmi(-h_hi, -h_lo), _expmi(h_hi, h_lo)  # e^{+-i w h}
    if decay is not None:
        edge_up, edge_down = edge_up * np.exp(decay * h), edge_down * np.exp(-decay * h)

    # sum_p K[j, p] c[p, k] (once, for every rule's moments) and the end terms, in chunks
    weighted = np.zeros((m + 1, wd.size), dtype=complex)
    ends = np.zeros(wd.size, dtype=complex)
    per = max(1, _CHUNK_ELEMENTS // (4 * wd.size))
    for a in range(0, mid.size, per):
        kern = _panel_kernel(wd, decay, h, geo.r[a : a + per], geo.off[a : a + per])
        weighted.real += coef[a : a + per].T @ kern.real.T
        weighted.imag += coef[a : a + per].T @ kern.imag.T
        ends += edge_up * (kern @ up1[a : a + per] + lam * (kern @ up2[a : a + per]))
        ends -= edge_down * (kern @ down1[a : a + per] + lam * (kern @ down2[a : a + per]))
    col = coef.sum(axis=0)  # sum_p c[p, k]
    lag_col = lag @ coef  # sum_p (t1 - mid_p) c[p, k]

    free = free_response(model, x0, t1, t0)
    z_free = _to_z(model, free[2::2], free[3::2])
    ib = 1j * np.asarray(model.b, dtype=float)
    finals = []
    for rigid, modal in moments:
        x = free.copy()
        x[1] += h * float(col @ rigid[:, 0]) + end_rate
        x[0] += h * float(lag_col @ rigid[:, 0] - h * (col @ rigid[:, 1])) + end_angle
        z = z_free + ib * (h * np.sum(modal * weighted, axis=0) + ends)
        x[2::2], x[3::2] = _from_z(model, z)
        finals.append(x)
    x_final = finals[0]
    est = float("nan")
    if error_estimate:
        sums = (col, lag_col, weighted)
        est = float(np.linalg.norm(finals[1] - x_final)) + _summation_rounding(
            model, coef, h, moments[0], t1 - t0, sums
        )
    x = np.stack([x0, x_final], axis=1)
    t_out = np.array([t0, t1])
    for arr in (t_out, x, x_final):
        arr.setflags(write=False)
    return Simulation(
        t=t_out, x=x, x_final=x_final, error_estimate=est, panels=mid.size, nodes_per_panel=q
    )


def piecewise_obstacle(model: HubBeam, control: object) -> str | None:
    """Why :func:`simulate_piecewise` would refuse ``control`` for ``model``, or None.

    It refuses panels sweeping more than :data:`MAX_EXACT_SWING` radians of the fastest
    mode, and panels whose float64 edges miss ``mid +- half`` by more than
    :data:`MAX_EDGE_MISS` half widths (far from ``t = 0`` on short panels, where the ends of
    a panel are not resolved by float64 times: :func:`simulate` then samples the control
    itself). Malformed arrays raise as in :func:`simulate_piecewise`.
    """
    _check_model(model)
    return _obstacle(model, _check_pieces(control))


def _obstacle(model: HubBeam, pieces) -> str | None:
    half, geo = pieces[2], pieces[4]
    h = float(half[0])
    swing = float(np.max(model.omega)) * h
    if not swing <= MAX_EXACT_SWING:
        return (
            f"control panels of half width {h:.3g} sweep {swing:.3g} rad of the fastest mode "
            f"(more than {MAX_EXACT_SWING:g}): too wide for the exact moments; use simulate()"
        )
    miss = max(float(np.max(np.abs(geo.up))), float(np.max(np.abs(geo.down))), 0.0) / h
    miss = max(miss, float(np.max(np.abs(geo.off))) / h)
    if not miss <= MAX_EDGE_MISS:
        return (
            f"control.edges and control.mid miss the panels mid +- half by up to {miss:.2g} "
            f"half widths (more than {MAX_EDGE_MISS:g}): the panels are not equal and "
            "centred, or too short for float64 times this far from 0; use simulate()"
        )
    return None


#: Largest miss, in half widths, of the float64 panel edges and centres against equal
#: centred panels that :func:`simulate_piecewise` accepts (its end terms are exact to second
#: order in it, and the evaluator of a re-expansion does not clip within it).
MAX_EDGE_MISS = 1e-9


def _summation_rounding(model: HubBeam, coef, h: float, moments, span: float, sums):
    """What rounding typically does to the sums over the ``P`` panels, which both moment
    rules share. A sum of ``P`` terms rounds by about ``eps sqrt(P)`` times the 2-norm of
    its terms (partial sums of a random walk grow like ``sqrt(p)``) plus ``eps sqrt(P)``
    times the sum itself (a drift: terms of one sign); per coefficient ``k`` that is
    ``eps sqrt(P) (|c_k|_2 + |S_k|)`` for each sum ``S_k`` (the kernels have modulus at
    most 1), carried to ``z_j`` by ``h |b_j| |M_kj|``, to the rate by ``h |int T_k|`` and to
    the angle through ``int (t1 - s) v``. Measured 2 to 200 times the actual rounding
    (against the same sums in ``numpy.longdouble``: plans of benchmarks/bench_speed.py, and
    controls of one sign on up to 2e5 panels)."""
    rigid, modal = moments
    col, lag_col, weighted = sums
    eps = np.finfo(float).eps
    root = eps * math.sqrt(coef.shape[0])
    norm = np.sqrt(np.sum(coef * coef, axis=0))  # (m + 1,)
    rate = h * root * float(np.abs(rigid[:, 0]) @ (norm + np.abs(col)))
    angle = (
        h
        * root
        * float(
            np.abs(rigid[:, 0]) @ (span * norm + np.abs(lag_col))
            + h * (np.abs(rigid[:, 1]) @ (norm + np.abs(col)))
        )
    )
    z = h * root * np.abs(np.asarray(model.b, dtype=float))
    z = z * np.sum(np.abs(modal) * (norm[:, None] + np.abs(weighted)), axis=0)
    return math.hypot(angle, rate, float(np.linalg.norm(z)))


def _panel_kernel(wd: np.ndarray, decay, h: float, r: np.ndarray, off: np.ndarray):
    """``e^{-lambda_j (t1 - mid_p)}`` (shape (N, c)) for consecutive panels of equal half
    width ``h``, numbered ``r`` (decreasing by one) from the end: ``t1 - mid_p = (2 r + 1) h
    + e_p`` with the float64 centres' offsets ``e_p = off`` (formed exactly).

    ``r = r_0 + q B + s`` splits ``e^{-lambda (2 r + 1) h}`` into ``e^{-lambda 2 (r_0 + q B)
    h}`` and ``e^{-lambda (2 s + 1) h}`` (phases in double-double, as in
    :func:`_interval_integrals`), so that only ``2 sqrt(c)`` exponentials per mode are
    evaluated; ``e^{-lambda e_p}`` is its Taylor polynomial of degree 3 (``|lambda e_p|``
    is at most ``MAX_EXACT_SWING MAX_EDGE_MISS``, 2.6e-7: the rest is below 1e-27)."""
    n_pan = r.size
    r0 = float(r[-1])  # the smallest
    bsz = max(1, math.isqrt(n_pan))
    n_q = -(-n_pan // bsz)
    k_in = 2.0 * np.arange(bsz) + 1.0
    k_out = 2.0 * (r0 + bsz * np.arange(n_q, dtype=float))
    inner = _expmi(*_outer_phase(wd, np.full(bsz, h), k_in))  # (N, B)
    outer = _expmi(*_outer_phase(wd, np.full(n_q, h), k_out))  # (N, nq)
    if decay is not None:
        with np.errstate(under="ignore"):
            inner = inner * np.exp(-np.outer(decay, h * k_in))
            outer = outer * np.exp(-np.outer(decay, h * k_out))
    kern = (outer[:, :, None] * inner[:, None, :]).reshape(wd.size, -1)[:, n_pan - 1 :: -1]
    lam = 1j * wd if decay is None else decay + 1j * wd
    z = -np.outer(lam, off)
    return kern * (1.0 + z * (1.0 + z * (0.5 + z / 6.0)))


#: Largest phase (radians) ``omega_max half`` a control panel may sweep in
#: :func:`simulate_piecewise` (its moment rule then has a few hundred nodes).
MAX_EXACT_SWING = 256.0


def _moment_nodes(m: int, swing: float) -> int:
    """Gauss-Legendre nodes integrating ``T_k(u) e^{a u}`` (``k <= m``, ``|a| <= swing``) on
    ``[-1, 1]`` to rounding: exact for degree ``2 n - 1``, which covers ``m`` plus the
    degree beyond which the Taylor terms of ``e^{a u}`` fall below ``1e-18`` of ``e^{|a|}``
    (``1.2 |a| + 10 |a|^(1/3) + 12``), plus 8, rounded up to a multiple of 8 (the rules
    are cached)."""
    degree = m + 1.2 * swing + 10.0 * swing ** (1.0 / 3.0) + 20.0
    return 8 * math.ceil((degree + 1.0) / 16.0)


def _moments(wd: np.ndarray, decay, h: float, m: int, n: int):
    """``(rigid, modal)``: ``rigid[k] = (int T_k, int u T_k)`` (shape (m + 1, 2)) and
    ``modal[k, j] = int e^{lambda_j h u} T_k(u) du`` on ``[-1, 1]`` (shape (m + 1, N)),
    by the ``n``-node Gauss-Legendre rule, ``lambda_j h`` in double-double."""
    g, w = _gauss(n)
    vander = np.polynomial.chebyshev.chebvander(g, m)  # (n, m + 1)
    rigid = vander.T @ np.stack([w, w * g], axis=1)
    a_hi, a_lo = _two_prod(wd, h)
    p_hi, p_lo = _two_prod(a_hi[None, :], g[:, None])
    rot = _expmi(-p_hi, -(p_lo + a_lo[None, :] * g[:, None]))  # e^{+i omega h u}, (n, N)
    if decay is not None:
        rot = rot * np.exp(np.outer(g, decay * h))
    modal = vander.T @ (w[:, None] * rot)
    return rigid, modal


def _check_pieces(control: object):
    """``(edges, mid, half, coef, geometry)`` of a piecewise Chebyshev control, its arrays
    checked (real, finite, shapes, one positive half width); the geometry (:class:`_Geometry`)
    is what :func:`_obstacle` judges."""
    try:
        raw = [control.edges, control.mid, control.half, control.coef]  # type: ignore[attr-defined]
    except AttributeError:
        raise TypeError(
            "control must be a piecewise Chebyshev control with edges, mid, half and coef, "
            f"got {type(control).__name__}"
        ) from None
    names = ("edges", "mid", "half", "coef")
    arrs = []
    for name, a in zip(names, raw, strict=True):
        arr = val.real_array(f"control.{name}", a)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"control.{name} must be finite")
        arrs.append(arr)
    edges, mid, half, coef = arrs
    p = mid.size
    if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0):
        raise ValueError("control.edges must be an increasing vector of at least 2 times")
    if mid.shape != (edges.size - 1,) or half.shape != mid.shape:
        raise ValueError("control.mid and control.half must have one entry per panel")
    if coef.ndim != 2 or coef.shape[0] != p or coef.shape[1] < 1:
        raise ValueError("control.coef must have shape (panels, degree + 1)")
    if not (half[0] > 0 and np.all(half == half[0])):
        raise ValueError("control.half must be one positive width for every panel")
    return edges, mid, half, coef, _geometry(edges, mid, float(half[0]))


@dataclass(frozen=True)
class _Geometry:
    """Exact misses of float64 panels against equal centred ones of half width ``h``:
    ``up = edges[p+1] - (mid_p + h)``, ``down = edges[p] - (mid_p - h)``, ``lag = t1 -
    mid_p`` (rounded), ``r = P - 1 - p`` and ``off = (t1 - mid_p) - (2 r + 1) h``."""

    up: np.ndarray
    down: np.ndarray
    lag: np.ndarray
    r: np.ndarray
    off: np.ndarray


def _geometry(edges: np.ndarray, mid: np.ndarray, h: float) -> _Geometry:
    s_hi, s_lo = _two_sum(edges[1:], -mid)
    up = (s_hi - h) + s_lo
    s_hi, s_lo = _two_sum(edges[:-1], -mid)
    down = (s_hi + h) + s_lo
    d_hi, d_lo = _two_sum(edges[-1], -mid)  # t1 - mid, exactly
    r = np.arange(mid.size - 1, -1, -1, dtype=float)
    p_hi, p_lo = _two_prod(2.0 * r + 1.0, h)  # (2 r + 1) h exactly
    off = (d_hi - p_hi) + (d_lo - p_lo)
    return _Geometry(up, down, d_hi + d_lo, r, off)


def _rates(model: HubBeam):
    """``(omega_j s_j, zeta_j omega_j, s_j)``; ``(omega, None, None)`` without damping."""
    zeta = getattr(model, "zeta", None)
    if zeta is None or not np.any(zeta != 0.0):
        return model.omega, None, None
    s = np.sqrt(1.0 - zeta * zeta)
    return model.omega * s, zeta * model.omega, s


def _to_z(model: HubBeam, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """``z = (s + i zeta) xi + i eta`` (``xi + i eta`` without damping)."""
    _, decay, s = _rates(model)
    if decay is None:
        return xi + 1j * eta
    return (s + 1j * model.zeta) * xi + 1j * eta


def _from_z(model: HubBeam, z: np.ndarray, shape=(-1,)):
    """``(xi, eta)`` from ``z``."""
    _, decay, s = _rates(model)
    if decay is None:
        return z.real, z.imag
    xi = z.real / s.reshape(shape)
    return xi, z.imag - model.zeta.reshape(shape) * xi


# -- argument checks ------------------------------------------------------------------------


def _check_model(model: object) -> None:
    val.hub_beam(model)


def _check_span(t_span: object) -> tuple[float, float]:
    try:
        t0, t1 = t_span  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ValueError(f"t_span must be a pair (t0, t1), got {t_span!r}") from None
    vals = []
    for v in (t0, t1):
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise ValueError(f"t_span must hold two finite real numbers, got {t_span!r}")
        vals.append(float(v))
    if not vals[1] > vals[0]:
        raise ValueError(f"t_span must have t1 > t0, got {t_span!r}")
    return vals[0], vals[1]


def _check_times(value: object, t0: float, t1: float) -> np.ndarray | None:
    if value is None:
        return None
    arr = val.finite_vector("times", value)
    if arr.size == 0:
        raise ValueError("times must not be empty")
    if np.any(np.diff(arr) <= 0):
        raise ValueError("times must be strictly increasing")
    if arr[0] < t0 or arr[-1] > t1:
        raise ValueError(f"times must lie in [t0, t1] = [{t0!r}, {t1!r}]")
    return arr


def _check_breakpoints(value: object, t0: float, t1: float) -> np.ndarray:
    if value is None:
        return np.empty(0)
    raw = np.asarray(value, dtype=object)
    if raw.ndim > 1:
        raise ValueError(f"breakpoints must be one-dimensional, got shape {raw.shape}")
    arr = val.finite_vector("breakpoints", np.ravel(raw))
    if arr.size and (arr.min() < t0 or arr.max() > t1):
        raise ValueError(f"breakpoints must lie in [t0, t1] = [{t0!r}, {t1!r}]")
    return arr


# -- panels and quadrature ------------------------------------------------------------------


@lru_cache(maxsize=16)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre rule on ``[-1, 1]``: increasing nodes, weights (read-only), correctly
    rounded: python-flint's enclosures of the roots of ``P_n`` and of their weights
    (``arb.legendre_p_root``) at 128 bits. numpy's ``leggauss`` weights are off by up to
    7e-14 (20 nodes) and 1.3e-12 (48 nodes) relative, measured against mpmath; a control
    that cancels over the span (large ``v``, small net ``int v``) shows that error."""
    import flint

    saved = flint.ctx.prec
    flint.ctx.prec = 128
    try:
        roots = [flint.arb.legendre_p_root(n, k, weight=True) for k in range(n)]
    finally:
        flint.ctx.prec = saved
    g = np.array([float(x.mid()) for x, _ in reversed(roots)])
    w = np.array([float(v.mid()) for _, v in reversed(roots)])
    g.setflags(write=False)
    w.setflags(write=False)
    return g, w


def _panel_width(model: HubBeam, span: float, n: int, panels: int | None) -> float:
    """Target panel width over a span of length ``span``."""
    if panels is not None:
        return span / panels
    h_freq = PHASE_PER_NODE * n / float(np.max(model.omega))
    return min(span / MIN_PANELS, h_freq)


def _panel_counts(grid: np.ndarray, h_target: float) -> np.ndarray:
    """Panels per interval of ``grid``: at least one, width at most ~``h_target``."""
    d = np.diff(grid)
    wanted = np.maximum(1.0, np.ceil(d / h_target * (1.0 - 1e-12)))
    total = float(np.sum(wanted))  # compared as a float: the count may not fit an int64
    if not total <= MAX_PANELS:
        raise ValueError(
            f"the simulation needs {total:.3g} panels (more than {MAX_PANELS}): shorten t_span, "
            "use fewer modes, or pass a smaller panels="
        )
    return wanted.astype(np.int64)


@dataclass(frozen=True)
class _Integrals:
    """Per interval ``[tau_i, tau_{i+1}]``: ``int v``, ``int (tau_{i+1} - s) v`` and, per
    mode, ``int exp(-i omega_j (tau_{i+1} - s)) v(s) ds`` (shape (N, intervals))."""

    rate: np.ndarray
    angle: np.ndarray
    modal: np.ndarray


@dataclass(frozen=True)
class _Unit:
    """Blocks ``q0 <= q < q1`` of interval ``interval``.

    Panels of an interval are numbered ``m = 0, 1, ..., K - 1`` backwards from its end and
    grouped in blocks of ``B`` consecutive panels, ``m = q B + r`` with ``0 <= r < B``.
    """

    interval: int
    q0: int
    q1: int


def _block_size(k: int, panels: int, n: int) -> int:
    """Panels per block for intervals of ``k`` panels, ``panels`` in all sharing the block
    phase matrix: balances that matrix (``B n`` columns) against the per-block factors
    (``panels / B`` columns), and splits ``k`` into blocks of nearly equal size."""
    b = int(min(k, 256, max(1, round(math.sqrt(panels / n)))))
    return -(-k // -(-k // b))


@dataclass(frozen=True)
class _Plan:
    """How the panels are processed.

    ``blocks[i]`` is the block size of interval ``i``; intervals with the same panel count
    and panel widths equal to within a few units in the last place share ``group[i]``
    (whose representative width is ``width[group[i]]``) and so one matrix of in-block
    phase factors. ``batches`` lists units of bounded total size; the control is called
    once per batch.
    """

    blocks: np.ndarray
    group: np.ndarray
    width: np.ndarray
    batches: list[list[_Unit]]


def _plan(h_int: np.ndarray, counts: np.ndarray, n_modes: int, nodes: int) -> _Plan:
    """Block sizes, sharing groups and batches of units."""
    group = np.empty(counts.size, dtype=np.int64)
    width: list[float] = []
    members: list[int] = []
    last_k, last_h = -1, 0.0
    for i in np.lexsort((h_int, counts)).tolist():
        if counts[i] != last_k or h_int[i] - last_h > _SAME_WIDTH * last_h:
            last_k, last_h = int(counts[i]), float(h_int[i])
            width.append(last_h)
            members.append(0)
        group[i] = len(width) - 1
        members[-1] += 1
    sizes = np.array(members)
    blocks = np.array(
        [
            _block_size(int(k), int(k * sizes[g]), nodes)
            for k, g in zip(counts, group, strict=True)
        ],
        dtype=np.int64,
    )
    batches: list[list[_Unit]] = []
    batch: list[_Unit] = []
    size = 0
    for i, (k, bsz) in enumerate(zip(counts.tolist(), blocks.tolist(), strict=True)):
        n_blocks = -(-k // bsz)
        per_block = max(n_modes, bsz * nodes)
        step = max(1, _CHUNK_ELEMENTS // per_block)
        for q0 in range(0, n_blocks, step):
            q1 = min(n_blocks, q0 + step)
            batch.append(_Unit(i, q0, q1))
            size += (q1 - q0) * per_block
            if size >= _CHUNK_ELEMENTS:
                batches.append(batch)
                batch, size = [], 0
    if batch:
        batches.append(batch)
    return _Plan(blocks, group, np.array(width), batches)


def _interval_integrals(
    model: HubBeam,
    control: Control,
    grid: np.ndarray,
    counts: np.ndarray,
    rules: tuple[tuple[np.ndarray, np.ndarray], ...],
    plan_nodes: int | None = None,
) -> list[_Integrals]:
    """The integrals of every interval for each Gauss rule (same panels, shared phases).

    ``plan_nodes`` (default: the rules' nodes per panel together) sizes the blocks.

    For the node ``s`` at offset ``u_g = (1 - g) / 2`` in panel ``m = q B + r`` of an
    interval ending at ``tau`` with panel width ``h``, ``tau - s = h (q B + r + u_g)``, so

        exp(-i omega (tau - s)) = exp(-i omega h B q) * exp(-i omega h (r + u_g)).

    The second factor (a matrix over modes and the ``B n`` nodes of a block) is the same for
    every block of the interval (and of intervals of the same panel width to a few ulps,
    which changes that phase by a few ulps); the sum over a block's nodes is a real matrix
    product. Only the first factor is formed per block.
    """
    omega, decay, _ = _rates(model)
    n_modes = omega.size
    n_int = counts.size
    h_int = np.diff(grid) / counts
    ends = grid[1:]
    if plan_nodes is None:
        plan_nodes = sum(g.size for g, _ in rules)
    plan = _plan(h_int, counts, n_modes, plan_nodes)
    acc = [
        _Integrals(np.zeros(n_int), np.zeros(n_int), np.zeros((n_modes, n_int), dtype=complex))
        for _ in rules
    ]
    inner: dict[tuple[int, int], np.ndarray] = {}
    for batch in plan.batches:
        samples = _sample_control(control, batch, ends, h_int, plan.blocks, counts, rules)
        groups: dict[int, list[int]] = {}
        for k, unit in enumerate(batch):
            groups.setdefault(int(plan.group[unit.interval]), []).append(k)
        for grp, members in groups.items():
            units = [batch[k] for k in members]
            bsz = int(plan.blocks[units[0].interval])
            iv = np.array([u.interval for u in units])
            sizes = np.array([u.q1 - u.q0 for u in units])
            q = np.concatenate([np.arange(u.q0, u.q1, dtype=float) for u in units])
            k_col = bsz * q
            h_col = np.repeat(h_int[iv], sizes)
            starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
            outer = _expmi(*_outer_phase(omega, h_col, k_col))  # (N, Q)
            if decay is not None:
                with np.errstate(under="ignore"):
                    outer = outer * np.exp(-np.outer(decay, h_col * k_col))
            for r, ((g, _), out) in enumerate(zip(rules, acc, strict=True)):
                vw = np.concatenate([samples[k][r] for k in members])  # (Q, B n)
                key = (r, grp)
                if key not in inner:
                    if len(inner) >= 4 * len(rules):
                        inner.clear()
                    inner[key] = _expmi(*_block_phase(omega, plan.width[grp], bsz, g))
                    if decay is not None:
                        lag = plan.width[grp] * _offsets(bsz, g)
                        with np.errstate(under="ignore"):
                            inner[key] = inner[key] * np.exp(-np.outer(decay, lag))
                pm = inner[key]  # (N, B n)
                vsum = vw.sum(axis=1)
                moment = h_col * (k_col * vsum + vw @ _offsets(bsz, g))
                modal = np.empty((n_modes, q.size), dtype=complex)
                modal.real = pm.real @ vw.T
                modal.imag = pm.imag @ vw.T
                np.add.at(out.rate, iv, _segment_sums(vsum, starts))
                np.add.at(out.angle, iv, _segment_sums(moment, starts))
                np.add.at(out.modal.T, iv, _segment_sums(outer * modal, starts).T)
    return acc


def _segment_sums(a: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Sums of ``a`` along its last axis over segments beginning at ``starts``
    (pairwise summation when there are few segments)."""
    if starts.size <= 16:
        stops = [*starts[1:].tolist(), a.shape[-1]]
        return np.stack(
            [a[..., i:j].sum(axis=-1) for i, j in zip(starts.tolist(), stops, strict=True)],
            axis=-1,
        )
    return np.add.reduceat(a, starts, axis=-1)


def _offsets(bsz: int, g: np.ndarray) -> np.ndarray:
    """``r + (1 - g) / 2`` for ``r < B``, flattened in (r, node) order."""
    return (np.arange(bsz, dtype=float)[:, None] + (1.0 - g) / 2.0).ravel()


def _sample_control(
    control: Control,
    batch: list[_Unit],
    ends: np.ndarray,
    h_int: np.ndarray,
    blocks: np.ndarray,
    counts: np.ndarray,
    rules: tuple[tuple[np.ndarray, np.ndarray], ...],
) -> list[list[np.ndarray]]:
    """Weighted samples ``(h/2) w v(s)`` shaped (Q, B n) per unit and rule, zero on the
    padding panels ``m >= K``. The control is called once for the whole batch."""
    nodes, masks = [], []
    for unit in batch:
        i = unit.interval
        h, bsz, k = float(h_int[i]), int(blocks[i]), int(counts[i])
        m = np.arange(unit.q0 * bsz, unit.q1 * bsz).reshape(-1, bsz)
        valid = m < k
        masks.append(valid)
        for g, _ in rules:
            s = ends[i] - h * (m[valid][:, None] + (1.0 - g) / 2.0)
            nodes.append(s.ravel())
    flat = np.concatenate(nodes)
    v = _call_control(control, flat)
    out: list[list[np.ndarray]] = []
    pos = 0
    for unit, valid in zip(batch, masks, strict=True):
        h = float(h_int[unit.interval])
        per_rule = []
        for g, w in rules:
            vw = np.zeros((*valid.shape, g.size))
            cnt = int(valid.sum()) * g.size
            vw[valid] = v[pos : pos + cnt].reshape(-1, g.size) * (0.5 * h * w)
            pos += cnt
            per_rule.append(vw.reshape(valid.shape[0], -1))
        out.append(per_rule)
    return out


def _call_control(control: Control, t: np.ndarray) -> np.ndarray:
    """``control(t)`` checked: real, finite, same shape as ``t``."""
    out = control(t)
    try:
        raw = np.asarray(out)
        if raw.dtype.kind == "c":
            raise TypeError("got a complex array")
        if raw.dtype.kind in "bUSVMm":  # numpy would make True 1.0 and parse "1"
            raise TypeError(f"got {raw.dtype} values")
        v = np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"control must return an array of real numbers: {exc}") from None
    if v.shape != t.shape:
        raise ValueError(
            f"control must be vectorized: called with an array of shape {t.shape} it "
            f"returned shape {v.shape} (for a constant a use lambda t: np.full_like(t, a))"
        )
    bad = ~np.isfinite(v)
    if bad.any():
        raise ValueError(f"control returned non-finite values, e.g. at t = {t[bad][0]!r}")
    return v


def _propagate(model: HubBeam, x0: np.ndarray, grid: np.ndarray, it: _Integrals) -> np.ndarray:
    """States at every grid time from the interval integrals (exact free motion between)."""
    states = np.empty((model.n_states, grid.size))
    states[:, 0] = x0
    theta, rate = x0[0], x0[1]
    z = _to_z(model, x0[2::2], x0[3::2])
    ib = 1j * model.b
    wd, decay, _ = _rates(model)
    for i in range(grid.size - 1):
        d_hi, d_lo = _two_sum(grid[i + 1], -grid[i])
        theta = theta + rate * d_hi + rate * d_lo + it.angle[i]
        rate = rate + it.rate[i]
        rot = _expmi(*_dd_times(wd, d_hi, d_lo))
        if decay is not None:
            with np.errstate(under="ignore"):
                rot = rot * np.exp(-decay * (d_hi + d_lo))
        z = rot * z + ib * it.modal[:, i]
        states[0, i + 1] = theta
        states[1, i + 1] = rate
        states[2::2, i + 1], states[3::2, i + 1] = _from_z(model, z)
    return states


# -- accurate phases ------------------------------------------------------------------------

_SPLITTER = 134217729.0  # 2**27 + 1


def _split(a):
    """Dekker's split of ``a`` into two halves with 26 significant bits each."""
    c = _SPLITTER * a
    hi = c - (c - a)
    return hi, a - hi


def _two_prod(a, b):
    """``a * b = p + e`` exactly (Dekker), elementwise."""
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


def _two_sum(a, b):
    """``a + b = s + e`` exactly (Knuth), elementwise."""
    s = a + b
    bb = s - a
    e = (a - (s - bb)) + (b - bb)
    return s, e


def _dd_times(w, d_hi, d_lo):
    """``w * (d_hi + d_lo)`` as an unevaluated sum ``hi + lo``."""
    p, e = _two_prod(w, d_hi)
    return p, e + w * d_lo


def _outer_phase(omega: np.ndarray, h: np.ndarray, k: np.ndarray):
    """``omega_j h_q k_q`` (shape (N, Q)) for integers ``k_q`` as ``hi + lo``."""
    c_hi, c_lo = _two_prod(omega[:, None], h[None, :])
    p, e = _two_prod(c_hi, k[None, :])
    return p, e + c_lo * k[None, :]


def _block_phase(omega: np.ndarray, h: float, bsz: int, g: np.ndarray):
    """``omega_j h (r + (1 - g_l) / 2)`` (shape (N, B n), (r, l) order) as ``hi + lo``."""
    c_hi, c_lo = _two_prod(omega, h)
    r = np.repeat(np.arange(bsz, dtype=float), g.size)
    ug = np.tile((1.0 - g) / 2.0, bsz)
    p, e = _two_prod(c_hi[:, None], r[None, :])
    hi, lo = _two_sum(p, c_hi[:, None] * ug[None, :])
    return hi, lo + e + c_lo[:, None] * (r + ug)[None, :]


def _expmi(hi, lo):
    """``exp(-i (hi + lo))`` for ``|lo| << 1`` (first order in ``lo`` suffices)."""
    c = np.cos(hi)
    s = np.sin(hi)
    out = np.empty(np.broadcast(c, lo).shape, dtype=complex)
    out.real = c - s * lo
    out.imag = -(s + c * lo)
    return out
