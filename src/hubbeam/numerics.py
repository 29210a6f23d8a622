"""Numerical helpers shared by the planners and the analyses, written once.

In the manner of ``numpy.polynomial.polyutils``: small pure functions that several modules
need. The independent simulator (:mod:`hubbeam.simulate`) deliberately keeps its own copies
(its quadrature and free motion), so that the check of a plan shares no code with the plan;
``tests/test_simulate.py`` enforces that it imports nothing from here.

- :func:`gauss_legendre`: a composite Gauss-Legendre rule on given panel edges;
- :func:`panel_edges`: uniform panels, refined to respect break points;
- :func:`peak_abs`: ``max |f|`` on an interval by dense sampling and local refinement;
- :func:`free_motion`: ``exp(A (t - t0)) x0`` of (2.1) in closed form (docs/theory.md
  section 3.2);
- :func:`flat_ratios`: ``chat_j = c_j / c0``, the corrected (3.6) divided by ``c0``
  (docs/theory.md section 4.2), in any scalar arithmetic;
- :func:`working_precision`: python-flint's working precision for a block.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from functools import lru_cache
from typing import Any

import numpy as np

__all__ = [
    "flat_ratios",
    "free_motion",
    "gauss_legendre",
    "panel_edges",
    "peak_abs",
    "working_precision",
]


@lru_cache(maxsize=32)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes (increasing) and weights on ``[-1, 1]``, correctly rounded
    (python-flint's ``arb.legendre_p_root`` at 128 bits; numpy's ``leggauss`` weights are
    off by up to 1e-12 relative from about 36 nodes)."""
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


def gauss_legendre(edges: Sequence[float] | np.ndarray, nodes: int = 16):
    """Composite Gauss-Legendre rule with ``nodes`` points on each panel ``[e_k, e_{k+1}]``.

    Parameters
    ----------
    edges : array_like, shape (P + 1,)
        Increasing panel edges.
    nodes : int
        Points per panel; the rule integrates polynomials of degree ``2 nodes - 1`` on each
        panel exactly.

    Returns
    -------
    x, w : ndarray, shape (P, nodes)
        Nodes and weights, panel by panel (``ravel()`` them for a flat rule).
    """
    e = np.asarray(edges, dtype=float)
    g, w = _gauss(int(nodes))
    half = 0.5 * np.diff(e)
    mid = 0.5 * (e[:-1] + e[1:])
    return mid[:, None] + half[:, None] * g, half[:, None] * w


def panel_edges(
    t0: float, t1: float, width: float, breakpoints: object = None, minimum: int = 1
) -> np.ndarray:
    """Edges of panels of at most ``width`` covering ``[t0, t1]``, aligned to break points.

    Each interval between consecutive break points (those strictly inside ``(t0, t1)``) is
    split into equal panels no wider than ``width``; at least ``minimum`` panels in all.
    """
    cuts = [t0, t1]
    if breakpoints is not None:
        b = np.asarray(breakpoints, dtype=float).ravel()
        cuts = np.concatenate(([t0], b[(b > t0) & (b < t1)], [t1]))
    cuts = np.unique(np.asarray(cuts, dtype=float))
    width = min(float(width), (t1 - t0) / max(int(minimum), 1))
    pieces = []
    for a, c in itertools.pairwise(cuts):
        m = max(1, math.ceil((c - a) / width))
        pieces.append(np.linspace(a, c, m + 1)[:-1])
    pieces.append(cuts[-1:])
    return np.concatenate(pieces)


def peak_abs(
    f: Callable[[np.ndarray], np.ndarray],
    grid: np.ndarray,
    *,
    zooms: int = 3,
    candidates: int = 16,
) -> float:
    """``max |f|`` on the span of ``grid``: sampled there, then zoomed at the local maxima.

    Every local maximum of ``|f|`` on ``grid`` (and both ends) within :data:`PEAK_SHARE` of
    the largest sample is refined, together with the ``candidates`` highest ones: ``zooms``
    times on 65 points between its neighbours, all of them in one evaluation of ``f`` per
    zoom. A plan with many maxima of nearly equal height (a least-peak plan is
    equiripple) has its true maximum among them whatever order the samples rank them in.
    ``grid`` must resolve every peak (a few samples per oscillation of ``f``); the
    refinement then finds its height to a relative ``(1/32)^(2 zooms)`` of the grid's
    curvature error.
    """
    grid = np.asarray(grid, dtype=float)
    vals = np.abs(np.asarray(f(grid), dtype=float))
    best = float(np.max(vals))
    inner = np.flatnonzero((vals[1:-1] >= vals[:-2]) & (vals[1:-1] >= vals[2:])) + 1
    cand = np.concatenate([[0, grid.size - 1], inner])
    order = np.argsort(vals[cand])
    near = cand[vals[cand] >= (1.0 - PEAK_SHARE) * best]
    top = np.union1d(cand[order[-candidates:]], near)
    lo = grid[np.maximum(top - 1, 0)]
    hi = grid[np.minimum(top + 1, grid.size - 1)]
    steps = np.linspace(0.0, 1.0, 65)
    rows = np.arange(top.size)
    for _ in range(zooms):
        fine = lo[:, None] + (hi - lo)[:, None] * steps[None, :]
        fine[:, -1] = hi
        fv = np.abs(np.asarray(f(fine.ravel()), dtype=float)).reshape(fine.shape)
        k = np.argmax(fv, axis=1)
        best = max(best, float(np.max(fv[rows, k])))
        lo = fine[rows, np.maximum(k - 1, 0)]
        hi = fine[rows, np.minimum(k + 1, 64)]
    return best


#: Local maxima of the samples within this share of the largest are all refined by
#: :func:`peak_abs`: eight samples a period of a sinusoid miss its crest by at most
#: ``1 - cos(pi / 8)``, 7.6%.
PEAK_SHARE = 0.1


def free_motion(
    omega: np.ndarray, x0: np.ndarray, t0: float, t: object, zeta: object = None
) -> np.ndarray:
    """``exp(A (t - t0)) x0``: the hub coasts, each mode rotates in its ``(xi, eta)`` plane.

    With damping ratios ``zeta`` each mode decays (docs/theory.md section 12.4):
    ``xi = e^{-zeta w dt} [xi0 cos + (eta0 + zeta xi0)/s sin]``,
    ``eta = e^{-zeta w dt} [eta0 cos - (xi0 + zeta eta0)/s sin]`` with the phase
    ``w s dt``, ``s = sqrt(1 - zeta^2)``.

    Returns shape ``(2N + 2,) + t.shape``.
    """
    t = np.asarray(t, dtype=float)
    dt = t - t0
    out = np.empty((x0.size, *t.shape))
    out[0] = x0[0] + x0[1] * dt
    out[1] = x0[1]
    xi, eta = x0[2::2], x0[3::2]
    shape = (-1,) + (1,) * dt.ndim
    if zeta is not None and np.any(np.asarray(zeta) != 0.0):
        z = np.asarray(zeta, dtype=float)
        sq = np.sqrt(1.0 - z * z)
        phase = np.multiply.outer(omega * sq, dt)
        with np.errstate(over="ignore", under="ignore"):
            env = np.exp(-np.multiply.outer(z * omega, dt))
        c, s = np.cos(phase) * env, np.sin(phase) * env
        a = ((eta + z * xi) / sq).reshape(shape)
        bb = ((xi + z * eta) / sq).reshape(shape)
        out[2::2] = xi.reshape(shape) * c + a * s
        out[3::2] = eta.reshape(shape) * c - bb * s
        return out
    phase = np.multiply.outer(omega, dt)
    c, s = np.cos(phase), np.sin(phase)
    out[2::2] = xi.reshape(shape) * c + eta.reshape(shape) * s
    out[3::2] = eta.reshape(shape) * c - xi.reshape(shape) * s
    return out


def flat_ratios(omega: Sequence[Any], b: Sequence[Any]) -> list[Any]:
    """``chat_j = c_j / c0 = -1/(omega_j b_j) prod_{i != j} omega_i^2 / (omega_i^2 - omega_j^2)``.

    The corrected (3.6) divided by ``c0`` (docs/theory.md section 4.2), in the arithmetic
    of the inputs: floats, ``Fraction``, python-flint ``fmpq`` or ``arb``. In float64 the
    products under- or overflow for many modes, where the normalized operators of
    :mod:`hubbeam.flat` are used instead.
    """
    n = len(omega)
    out = []
    for j in range(n):
        w2 = omega[j] * omega[j]
        acc = -1 / (omega[j] * b[j])
        for i in range(n):
            if i != j:
                wi2 = omega[i] * omega[i]
                acc = acc * (wi2 / (wi2 - w2))
        out.append(acc)
    return out


@contextmanager
def working_precision(bits: int) -> Iterator[None]:
    """Run a block with python-flint's working precision set to ``bits`` (restored after)."""
    import flint

    with flint.ctx.workprec(int(bits)):
        yield
