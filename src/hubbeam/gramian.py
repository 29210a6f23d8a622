"""The minimum-energy control through the controllability Gramian: the classic baseline.

For ``x' = A x + b v`` on ``[t0, t1]``, ``T = t1 - t0``, the control of least ``int v^2`` that
steers ``x0`` to ``x1`` is

    v(t) = b^T e^{A^T (t1 - t)} lambda,     W lambda = x1 - e^{A T} x0,
    W = int_0^T e^{A s} b b^T e^{A^T s} ds                     (the controllability Gramian).

Two routes compute ``W``:

* **float64, Van Loan** (:func:`gramian_van_loan`): ``scipy.linalg.expm`` of the block matrix
  ``[[-A, b b^T], [0, A^T]] T``; its upper-right block ``G`` and lower-right block
  ``F = e^{A^T T}`` give ``W = F^T G``. This is what an engineer would write, and it is the
  baseline whose plan time hubbeam's steering is compared against.
* **closed form** (:func:`gramian_closed_form`): the model (2.1) is block diagonal (a rigid
  double integrator and 2x2 rotations of frequency ``omega_j``), so
  ``e^{A s} b = (s, 1, b_1 sin omega_1 s, b_1 cos omega_1 s, ...)`` and every entry of ``W``
  is an elementary integral of products of ``s``, ``1``, ``sin`` and ``cos``. Written as
  ``W = D G D`` with ``D = diag(1, 1, b_1, b_1, ..., b_N, b_N)``, the Gram matrix ``G`` of the
  functions ``f(s) = (s, 1, sin omega_j s, cos omega_j s)`` is evaluated in float64 (for the
  accuracy check) or in arb ball arithmetic (python-flint) at as many bits as the solve needs.

Either way the result is returned as the coefficient vector ``mu = D lambda`` of

    v(t) = mu_0 s + mu_1 + sum_j [mu_{2j} sin(omega_j s) + mu_{2j+1} cos(omega_j s)],  s = t1 - t,

which is evaluated in this closed form in float64 (never through ``expm`` per point), and
whose energy is exactly ``int v^2 dt = mu^T G mu``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize

from . import _validate as val
from .errors import PrecisionError
from .model import HubBeam
from .numerics import free_motion, peak_abs, working_precision
from .plan import SimulatedState
from .policy import MAX_BITS as POLICY_MAX_BITS
from .policy import bit_schedule, parse_precision

__all__ = [
    "MinimumEnergyControl",
    "gramian_closed_form",
    "gramian_van_loan",
    "minimum_energy",
]

_EPS = np.finfo(float).eps
#: Highest working precision tried by the multiprecision route [bits] (hubbeam.policy).
MAX_BITS = POLICY_MAX_BITS
#: Largest phase ``(t1 - t0) max(omega)`` [rad] of a minimum-energy plan: float64 times
#: near ``t1`` carry a phase error of about ``eps`` times it, 1e-3 rad at this limit.
MAX_PHASE = 1e-3 / _EPS


# -- the Gramian: Van Loan (float64) and closed form ---------------------------------------


def gramian_van_loan(model: HubBeam, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Controllability Gramian over ``[0, T]`` by Van Loan's block exponential (float64).

    Parameters
    ----------
    model : HubBeam
        The model (2.1).
    T : float
        Horizon, > 0 [s].

    Returns
    -------
    W : ndarray, shape (n_states, n_states)
        ``int_0^T e^{A s} b b^T e^{A^T s} ds``.
    Phi : ndarray, shape (n_states, n_states)
        ``e^{A T}``, from the same exponential.

    Notes
    -----
    ``expm([[-A, b b^T], [0, A^T]] T) = [[., G], [0, F]]`` with ``F = e^{A^T T}`` and
    ``G = int_0^T e^{-A (T - s)} b b^T e^{A^T s} ds``, so ``W = F^T G``. This is the textbook
    route and the baseline of the plan-time comparison; in float64 its small entries (those of
    the weakly coupled high modes) carry only the absolute accuracy of the large ones.
    """
    _check_model(model)
    T = val.positive_float("T", T)
    A = model.A
    b = model.b_vector
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = np.outer(b, b)
    M[n:, n:] = A.T
    E = scipy.linalg.expm(M * T)
    F = E[n:, n:]
    W = F.T @ E[:n, n:]
    W = 0.5 * (W + W.T)
    return W, F.T


def _scale(model: HubBeam) -> np.ndarray:
    d = np.ones(model.n_states)
    d[2::2] = model.b
    d[3::2] = model.b
    return d


def _gram_float(omega: np.ndarray, T: float) -> np.ndarray:
    """Gram matrix ``G`` of ``f(s) = (s, 1, sin w_j s, cos w_j s)`` on ``[0, T]`` (float64)."""
    w = np.asarray(omega, dtype=float)
    n = w.size
    G = np.empty((2 * n + 2, 2 * n + 2))
    G[0, 0] = T**3 / 3.0
    G[0, 1] = G[1, 0] = T**2 / 2.0
    G[1, 1] = T
    s, c = np.sin(w * T), np.cos(w * T)
    G[0, 2::2] = G[2::2, 0] = (s - w * T * c) / w**2
    G[0, 3::2] = G[3::2, 0] = (c + w * T * s - 1.0) / w**2
    G[1, 2::2] = G[2::2, 1] = 2.0 * np.sin(0.5 * w * T) ** 2 / w
    G[1, 3::2] = G[3::2, 1] = s / w

    diff = w[:, None] - w[None, :]
    summ = w[:, None] + w[None, :]
    eye = np.eye(n, dtype=bool)
    safe = np.where(eye, 1.0, diff)
    s_diff = np.where(eye, T, np.sin(diff * T) / safe)
    c_diff = np.where(eye, 0.0, 2.0 * np.sin(0.5 * diff * T) ** 2 / safe)
    s_sum = np.sin(summ * T) / summ
    c_sum = 2.0 * np.sin(0.5 * summ * T) ** 2 / summ
    # rows: function of omega_a, columns: of omega_b
    G[2::2, 2::2] = 0.5 * (s_diff - s_sum)  # sin a sin b
    G[3::2, 3::2] = 0.5 * (s_diff + s_sum)  # cos a cos b
    G[2::2, 3::2] = 0.5 * (c_sum + c_diff)  # sin a cos b
    G[3::2, 2::2] = G[2::2, 3::2].T
    return G


def gramian_closed_form(model: HubBeam, T: float) -> np.ndarray:
    """Controllability Gramian over ``[0, T]`` from its closed-form entries (float64).

    Every entry is an elementary integral (``s sin omega s``, ``sin a s cos b s``, ...) written
    without cancellation (``1 - cos x = 2 sin^2(x/2)``); each is accurate to a few ulps
    relative, whatever the conditioning of the matrix.

    Parameters
    ----------
    model : HubBeam
        The model (2.1).
    T : float
        Horizon, > 0 [s].

    Returns
    -------
    ndarray, shape (n_states, n_states)
    """
    _check_model(model)
    T = val.positive_float("T", T)
    d = _scale(model)
    return d[:, None] * _gram_float(model.omega, T) * d[None, :]


def _free_float(model: HubBeam, x0: np.ndarray, T: float) -> np.ndarray:
    """``e^{A T} x0`` in closed form."""
    return free_motion(model.omega, x0, 0.0, T)


# -- multiprecision (arb) ---------------------------------------------------------------------


def _solve_arb(
    omega: np.ndarray, scale: np.ndarray, x0: np.ndarray, x1: np.ndarray, T: float, bits: int
) -> tuple[np.ndarray, float, int] | None:
    """Solve ``G mu = D^{-1} (x1 - e^{AT} x0)`` in arb at ``bits``; ``None`` if too imprecise.

    Returns ``(mu, relative_terminal_error_bound, bits)`` where the bound is the error of the
    float64-rounded ``mu`` as a steering control, evaluated in arb.
    """
    from flint import arb, arb_mat

    with working_precision(bits):
        n = omega.size
        m = 2 * n + 2
        Ta = arb(T)
        w = [arb(float(x)) for x in omega]

        def S(c):  # int_0^T cos(c s) ds
            return (c * Ta).sin() / c

        def C(c):  # int_0^T sin(c s) ds
            return 2 * ((c * Ta) / 2).sin() ** 2 / c

        G = [[arb(0)] * m for _ in range(m)]
        G[0][0] = Ta**3 / 3
        G[0][1] = G[1][0] = Ta**2 / 2
        G[1][1] = Ta
        for j, wj in enumerate(w):
            sj, cj = (wj * Ta).sin_cos()
            i_s, i_c = 2 + 2 * j, 3 + 2 * j
            G[0][i_s] = G[i_s][0] = (sj - wj * Ta * cj) / wj**2
            G[0][i_c] = G[i_c][0] = (cj + wj * Ta * sj - 1) / wj**2
            G[1][i_s] = G[i_s][1] = C(wj)
            G[1][i_c] = G[i_c][1] = sj / wj
        for a in range(n):
            for bb in range(a, n):
                wa, wb = w[a], w[bb]
                s_sum, c_sum = S(wa + wb), C(wa + wb)
                if a == bb:
                    s_diff, c_diff = Ta, arb(0)
                else:
                    s_diff, c_diff = S(wa - wb), C(wa - wb)
                ss = (s_diff - s_sum) / 2
                cc = (s_diff + s_sum) / 2
                sc = (c_sum + c_diff) / 2  # sin(wa s) cos(wb s)
                cs = (c_sum - c_diff) / 2  # cos(wa s) sin(wb s)
                ia, ib = 2 + 2 * a, 2 + 2 * bb
                G[ia][ib] = G[ib][ia] = ss
                G[ia + 1][ib + 1] = G[ib + 1][ia + 1] = cc
                G[ia][ib + 1] = G[ib + 1][ia] = sc
                G[ia + 1][ib] = G[ib][ia + 1] = cs
        # right-hand side: D^{-1} (x1 - e^{AT} x0), in arb
        r = [arb(0)] * m
        r[0] = arb(float(x1[0])) - arb(float(x0[0])) - Ta * arb(float(x0[1]))
        r[1] = arb(float(x1[1])) - arb(float(x0[1]))
        for j, wj in enumerate(w):
            sj, cj = (wj * Ta).sin_cos()
            xi, eta = arb(float(x0[2 + 2 * j])), arb(float(x0[3 + 2 * j]))
            r[2 + 2 * j] = arb(float(x1[2 + 2 * j])) - (cj * xi + sj * eta)
            r[3 + 2 * j] = arb(float(x1[3 + 2 * j])) - (-sj * xi + cj * eta)
        rhs = [r[k] / arb(float(scale[k])) for k in range(m)]
        Gm = arb_mat(G)
        try:
            sol = Gm.solve(arb_mat([[x] for x in rhs]))
        except ZeroDivisionError:
            return None
        mids = []
        for k in range(m):
            e = sol[k, 0]
            if not e.is_finite():
                return None
            mid = float(e.mid())
            mids.append(mid)
        mu = np.array(mids)
        big = max(1e-300, float(np.max(np.abs(mu))))
        if any(float(sol[k, 0].rad()) > 1e-3 * _EPS * big for k in range(m)):
            return None
        # terminal error of the float64 coefficients: D (G mu_f64) - r, in arb
        mu_a = arb_mat([[arb(float(x))] for x in mu])
        res = Gm * mu_a
        err2 = arb(0)
        size2 = arb(0)
        for k in range(m):
            e = (res[k, 0] - rhs[k]) * arb(float(scale[k]))
            err2 += e**2
            size2 += r[k] ** 2
        err = float(err2.sqrt().upper())
        size = float(size2.sqrt().mid())
        return mu, err / max(size, 1e-300), bits


# -- the result ------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MinimumEnergyControl(SimulatedState):
    """The minimum-energy steering control, in closed form (a :class:`hubbeam.plan.Plan`).

    ``v(t) = mu_0 (t1 - t) + mu_1 + sum_j [mu_{2j} sin omega_j (t1 - t) +
    mu_{2j+1} cos omega_j (t1 - t)]`` for ``t0 <= t <= t1`` (zero outside).

    Attributes
    ----------
    t0, t1 : float
        Start and end of the maneuver [s].
    model : HubBeam
        The model it was planned for; ``x0``, ``x1`` the boundary states.
    omega : ndarray
        Frequencies of the model it was planned for [rad/s].
    coefficients : ndarray
        ``mu``, shape ``(2 N + 2,)``, in the order of the state.
    precision : str
        ``"float64"`` (Van Loan expm) or ``"arbNNN"`` (closed form in NNN-bit ball arithmetic).
    plan_time : float
        Wall-clock time of the planning [s].
    peak_control : float
        ``max |v(t)|`` on ``[t0, t1]``.
    control_energy : float
        ``int v^2 dt``, exactly ``mu^T G mu``.
    terminal_error : float
        Predicted ``|x(t1) - x1| / |x1 - e^{AT} x0|`` of the returned float64 coefficients,
        from the closed-form Gramian (in arb on the multiprecision route). The independent
        check is :func:`hubbeam.simulate.simulate`.
    """

    t0: float
    t1: float
    omega: np.ndarray = field(repr=False)
    coefficients: np.ndarray = field(repr=False)
    precision: str
    plan_time: float
    peak_control: float
    control_energy: float
    terminal_error: float
    model: HubBeam | None = field(default=None, repr=False)
    x0: np.ndarray | None = field(default=None, repr=False)
    x1: np.ndarray | None = field(default=None, repr=False)

    #: Not verified by the planner (``terminal_error`` is predicted from the closed-form
    #: Gramian); :mod:`hubbeam.compare` measures it with the independent simulator.
    verification = None

    def control(self, t: object) -> np.ndarray:
        """``v(t)`` at an array of times (float64, vectorized; zero outside ``[t0, t1]``)."""
        tt = val.finite_times("t", t)
        flat = tt.ravel()
        out = np.zeros(flat.shape)
        inside = (flat >= self.t0) & (flat <= self.t1)
        idx = np.flatnonzero(inside)
        mu = self.coefficients
        w = self.omega
        chunk = max(1, 2_000_000 // max(1, w.size))
        for start in range(0, idx.size, chunk):
            sel = idx[start : start + chunk]
            s = self.t1 - flat[sel]
            ph = np.outer(s, w)
            out[sel] = mu[0] * s + mu[1] + np.sin(ph) @ mu[2::2] + np.cos(ph) @ mu[3::2]
        return out.reshape(tt.shape)

    __call__ = control

    def control_derivative(self, t: object) -> np.ndarray:
        """``v'(t)`` at an array of times (zero outside ``[t0, t1]``)."""
        tt = val.finite_times("t", t)
        flat = tt.ravel()
        out = np.zeros(flat.shape)
        inside = (flat >= self.t0) & (flat <= self.t1)
        s = self.t1 - flat[inside]
        mu, w = self.coefficients, self.omega
        ph = np.outer(s, w)
        # d/dt = -d/ds
        ds = mu[0] + np.cos(ph) @ (w * mu[2::2]) - np.sin(ph) @ (w * mu[3::2])
        out[inside] = -ds
        return out.reshape(tt.shape)


def _peak(ctrl: MinimumEnergyControl) -> float:
    """``max |v|``: 16 samples a period of the fastest mode, then local refinement."""
    T = ctrl.t1 - ctrl.t0
    wmax = float(np.max(ctrl.omega))
    n = int(min(2_000_000, max(2001, 16 * wmax * T / (2 * math.pi))))
    return peak_abs(ctrl.control, np.linspace(ctrl.t0, ctrl.t1, n))


def _check_model(model: object) -> None:
    val.hub_beam(model)
    if model.is_damped:
        raise ValueError(
            "the minimum-energy control is built for the undamped model (closed-form "
            "Gramian); this model has modal damping"
        )


def _check_horizon(model: HubBeam, T: float) -> None:
    """Refuse (``ValueError``) a duration ``T`` whose fastest phase float64 cannot resolve."""
    phase = T * float(np.max(model.omega))
    if not phase <= MAX_PHASE:
        raise ValueError(
            f"t1 - t0 = {T:g} s is too long: the fastest mode turns by {phase:.1e} rad (at most "
            f"{MAX_PHASE:.1e} is accepted; beyond it float64 times cannot resolve its phase)"
        )


def minimum_energy(
    model: HubBeam,
    x0: object,
    x1: object,
    t0: float,
    t1: float,
    *,
    precision: str | int = "auto",
    rtol: float = 1e-9,
) -> MinimumEnergyControl:
    """The control of least ``int v^2 dt`` steering from ``x0`` at ``t0`` to ``x1`` at ``t1``.

    Parameters
    ----------
    model : HubBeam
        The model (2.1).
    x0, x1 : array_like, shape (n_states,)
        Start and target states.
    t0, t1 : float
        Start and end times, ``t1 > t0`` [s], with the fastest mode turning by at most
        :data:`MAX_PHASE` radians in between (beyond it float64 times cannot resolve it).
    precision : {"auto", "float64", "exact"} or int
        In the vocabulary of :mod:`hubbeam.policy`. ``"float64"``: Van Loan ``expm`` and an LU
        solve, the textbook route (returned even if inaccurate; see ``terminal_error``).
        ``"exact"``: the closed-form Gramian in arb at as many bits as the solve needs (an
        int: that many bits, once). ``"auto"``: float64 if its predicted terminal error
        (from the closed-form Gramian, with a rounding bound) is below ``rtol``, else as
        ``"exact"``.
    rtol : float
        Relative terminal accuracy that ``"auto"`` asks of float64, in ``(0, 1)``.

    Returns
    -------
    MinimumEnergyControl

    Raises
    ------
    ValueError
        For bad arguments (each message names the parameter).
    PrecisionError
        If even ``MAX_BITS`` bits do not resolve the solve.
    """
    _check_model(model)
    n = model.n_states
    x0 = val.finite_vector("x0", x0, n)
    x1 = val.finite_vector("x1", x1, n)
    t0 = val.real_float("t0", t0)
    t1 = val.real_float("t1", t1)
    _check_horizon(model, val.plan_duration(model.omega, t0, t1))
    val.data_scale(max(float(np.max(np.abs(x0))), float(np.max(np.abs(x1)))))
    prec = parse_precision(precision)
    rtol = val.real_float("rtol", rtol)
    if not 0.0 < rtol < 1.0:
        raise ValueError(f"rtol must lie in (0, 1), got {rtol}")
    T = t1 - t0
    start = time.perf_counter()
    scale = _scale(model)

    mu = None
    prec_name = "float64"
    err = math.inf
    if prec.allows_float64:
        W, Phi = gramian_van_loan(model, T)
        if not (np.all(np.isfinite(W)) and np.all(np.isfinite(Phi))):
            # never handed to LAPACK ("SVD did not converge"); "auto" goes on to arb
            if prec.mode == "float64":
                raise ValueError(
                    f"t1 - t0 = {T:g} s is too long for float64: the Van Loan exponential of "
                    "the Gramian is not finite; use a shorter maneuver or precision='auto'"
                )
        else:
            r = x1 - Phi @ x0
            try:
                lam = scipy.linalg.solve(W, r, assume_a="sym")
            except (np.linalg.LinAlgError, ValueError):
                lam = np.linalg.lstsq(W, r, rcond=None)[0]
            mu = scale * lam
            if not np.all(np.isfinite(mu)):
                mu = np.zeros(n)
            # independent prediction of the terminal error from the closed-form Gramian
            G = _gram_float(model.omega, T)
            r_exact = x1 - _free_float(model, x0, T)
            res = scale * (G @ mu) - r_exact
            bound = 4 * n * _EPS * (np.abs(scale) * (np.abs(G) @ np.abs(mu)) + np.abs(r_exact))
            size = max(float(np.linalg.norm(r_exact)), 1e-300)
            err = float(np.linalg.norm(res) + np.linalg.norm(bound)) / size
            if prec.mode == "auto" and not err <= rtol:
                mu = None
    if mu is None:
        schedule = [prec.bits] if prec.mode == "bits" else bit_schedule(128)
        found = None
        for bits in schedule:
            found = _solve_arb(model.omega, scale, x0, x1, T, bits)
            if found is not None:
                break
        if found is None:
            raise PrecisionError(
                f"the Gramian solve was not resolved at {schedule[-1]} bits: use fewer modes "
                "or a longer maneuver",
                reached=None,
                requested=rtol,
            )
        mu, err, used = found
        prec_name = f"arb{used}"
        if not err <= rtol:  # never a silently inaccurate answer (float64 is the exception)
            raise PrecisionError(
                f"the minimum-energy control reaches only {err:.1e} (relative, {prec_name}) "
                f"against rtol={rtol:.1e}: its float64 coefficients cannot represent it; use a "
                "longer maneuver or fewer modes",
                reached=err,
                requested=rtol,
            )
    plan_time = time.perf_counter() - start
    omega = np.array(model.omega, dtype=float)
    omega.setflags(write=False)
    mu = np.array(mu, dtype=float)
    mu.setflags(write=False)
    G = _gram_float(omega, T)
    energy = float(mu @ G @ mu)
    x0, x1 = x0.copy(), x1.copy()  # never alias (or freeze) the caller's arrays
    for x in (x0, x1):
        x.setflags(write=False)
    ctrl = MinimumEnergyControl(
        model=model,
        x0=x0,
        x1=x1,
        t0=t0,
        t1=t1,
        omega=omega,
        coefficients=mu,
        precision=prec_name,
        plan_time=plan_time,
        peak_control=0.0,
        control_energy=energy,
        terminal_error=err,
    )
    object.__setattr__(ctrl, "peak_control", _peak(ctrl))
    return ctrl
