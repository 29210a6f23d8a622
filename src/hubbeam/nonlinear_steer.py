"""Plans that the nonlinear arm meets: the flat output's free coefficients, corrected.

Theorem 2 fixes only the derivatives ``0..2N+1`` of the flat output at both ends. Writing it as
the blend ``Y = Y_a + s(tau) (Y_b - Y_a)`` (docs/theory.md section 7) with a Bernstein
transition ``s`` whose first and last ``2N + 2`` control points are 0 and 1, *every* value of
the interior points steers the linear model (2.1) exactly. :func:`nonlinear_steer` raises the
degree of a plan's transition (which changes nothing) and then moves the new interior points
by Newton's method until the consistent nonlinear model of :mod:`hubbeam.nonlinear` also ends
at the target:

The unknowns are ``2N`` interior points, the residual the beam's state at ``t1`` with the hub
angle imposed by an ideal servo (``2N`` numbers). Given ``theta(t)`` the beam equations are
linear time-varying, so the residual is smooth in the points; its Jacobian comes from the
variational equations, integrated with the beam, and Newton converges in a few steps.

- ``truth="servo"``: the plan is that hub angle (an ideal servo follows it).
- ``truth="torque"``: the hub is driven open loop by a torque. Moving the interior points does
  not make the *linear* plan's torque land the nonlinear arm (measured: Newton on the
  ``2N + 2`` end values stalls near 8e-6 relative, the open-loop angle miss being nearly
  sign-definite in the points), so the plan is corrected as for the servo and the torque is
  the nonlinear arm's own along it: the hub equation of docs/theory.md section 10.6 evaluated
  on the servo-driven solution (:attr:`NonlinearSteer.torque`). Applied open loop to the
  torque-driven nonlinear model, it ends at the target (the miss is measured again).

The result is an ordinary :class:`hubbeam.Maneuver` (verified on the linear model by
:func:`hubbeam.steer`, as every plan is) whose family, :class:`NonlinearCorrected`, records
what it was corrected for; its nonlinear miss, measured once more at the end by the nonlinear
simulator, is in :attr:`NonlinearSteer.miss` (``maneuver.trajectory.report``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import _validate as val
from . import bernstein as bz
from .nonlinear import HUBS, NonlinearMiss, NonlinearModel, _run, nonlinear_miss
from .precision import Float64Backend
from .trajectory import BlendFamily, Problem, blend_parts

__all__ = ["NonlinearCorrected", "NonlinearSteer", "nonlinear_steer"]

#: Newton corrections tried before giving up.
MAX_CORRECTIONS = 12
#: Least ``tol`` accepted: a relative error float64 can reach (a few ulps, about 1e-15).
MIN_TOL = 1e-15


@dataclass(frozen=True, eq=False)
class NonlinearCorrected(BlendFamily):
    """A blend ``Y = Y_a + s (Y_b - Y_a)`` with a fixed Bernstein transition ``s``.

    ``points`` are all control points of ``s``; the first and last ``order`` are exactly 0
    and 1, so the plan is exact for (2.1) whatever the interior ones are.
    """

    points: np.ndarray = field(repr=False)
    order: int
    truth: str = "servo"
    #: How the points were found (:class:`NonlinearSteer`), set once by :func:`nonlinear_steer`.
    report: object = field(default=None, repr=False)

    @property
    def name(self) -> str:
        """``nonlinear-corrected(truth=..., degree=...)``."""
        return f"nonlinear-corrected(truth={self.truth},degree={self.points.size - 1})"

    def degree(self, n_modes: int) -> int:
        """The transition's degree plus one (the rigid part multiplies it by a line)."""
        return int(self.points.size)

    def _parts(self, be, problem: Problem):
        return blend_parts(be, problem, be.bernstein(self.points))


@dataclass(frozen=True)
class NonlinearSteer:
    """How :func:`nonlinear_steer` corrected a plan.

    Attributes
    ----------
    corrections : int
        Newton corrections applied.
    residuals : tuple of float
        The residual's norm (normalized state) before each correction and after the last.
    miss : NonlinearMiss
        The corrected plan on the nonlinear model, measured again at the end.
    plan_time : float
        Seconds, including the final linear verification by :func:`hubbeam.steer`.
    torque : callable or None
        For ``truth="torque"``: ``tau(t)`` [N m], the motor torque that makes the nonlinear
        arm follow the plan (the plan's own ``torque`` is that of the linear model); ``miss``
        is the torque-driven nonlinear arm under it.
    """

    corrections: int
    residuals: tuple[float, ...]
    miss: NonlinearMiss
    plan_time: float
    torque: object = field(default=None, repr=False)


def _base_points(maneuver, n: int) -> np.ndarray:
    fam = maneuver.trajectory
    if hasattr(fam, "s_points") and getattr(fam, "p_points", lambda: None)() is None:
        return np.asarray(fam.s_points(), dtype=float)
    if isinstance(fam, NonlinearCorrected):
        return np.asarray(fam.points, dtype=float)
    tr = getattr(fam, "transition", None)
    if tr is not None:
        return np.asarray(tr.points(n), dtype=float)
    m = 2 * n + 2  # the paper's polynomial: for rest-to-rest data the minimal transition
    return np.concatenate([np.zeros(m), np.ones(m)])


def _signals(family, problem: Problem, model, x0, t: np.ndarray, hub: str = "servo") -> np.ndarray:
    """The plan's hub motion ``(theta, theta', v)`` or torque on ``t`` (float64 family)."""
    from .numerics import free_motion

    be = Float64Backend(family.degree(problem.n_modes))
    series, free = family.state(be, problem)
    x = series(t)
    if free:
        x = x + free_motion(model.omega, problem.x0, problem.t0, t)
    x[0] += x0[0]
    v = family.control(be, problem)(t)[0]
    if hub == "torque":
        return np.asarray(model.torque(v, x), dtype=float)
    return np.stack([x[0], x[1], v])


def _drive(values: np.ndarray, t: np.ndarray):
    from .nonlinear import _spline

    return _spline(t, np.atleast_2d(values))


def nonlinear_steer(
    maneuver,
    truth: str = "servo",
    *,
    tol: float = 1e-10,
    max_corrections: int = MAX_CORRECTIONS,
):
    """Correct a plan so that the consistent nonlinear model ends at its target.

    Parameters
    ----------
    maneuver : Maneuver
        A plan of :func:`hubbeam.steer` (its model, boundary data and transition are reused).
    truth : {"servo", "torque"}
        The nonlinear arm to meet: hub angle imposed by an ideal servo, or the plan's torque
        applied open loop.
    tol : float
        Stop when the nonlinear terminal error, relative to the plan's scale, is below this;
        finite and at least :data:`MIN_TOL` (1e-15, float64's reach).
    max_corrections : int
        Newton corrections allowed, an integer >= 1.

    Returns
    -------
    Maneuver
        The corrected plan, verified on the linear model like any other; its trajectory is a
        :class:`NonlinearCorrected` and ``maneuver.trajectory.report`` is a
        :class:`NonlinearSteer`.

    Raises
    ------
    ValueError
        For an unknown ``truth``, a bad ``tol`` or ``max_corrections``, or a model without
        shapes (or without hub inertia for ``truth="torque"``).
    RuntimeError
        If Newton's method does not reach ``tol`` (the message gives the residuals).
    """
    from .steer import Maneuver, steer

    start = time.perf_counter()
    if truth not in HUBS:
        raise ValueError(f"truth must be one of {HUBS}, got {truth!r}")
    if not isinstance(maneuver, Maneuver):
        raise TypeError(f"maneuver must be a hubbeam.Maneuver, got {type(maneuver).__name__}")
    tol = val.positive_float("tol", tol)
    if not tol >= MIN_TOL:
        raise ValueError(
            f"tol must be at least {MIN_TOL:g} (float64 cannot reach a smaller relative "
            f"error), got {tol!r}"
        )
    max_corrections = val.count("max_corrections", max_corrections, maximum=1000)
    model = maneuver.model
    if truth == "torque" and (model.beam is None or model.beam.hub_inertia is None):
        raise ValueError("truth='torque' needs a Beam with hub_inertia")
    nm = NonlinearModel.of(model)
    n = model.n_modes
    x0 = np.asarray(maneuver.x0, dtype=float)
    x1 = np.asarray(maneuver.x1, dtype=float)
    t0, t1 = float(maneuver.t0), float(maneuver.t1)
    problem = maneuver._problem
    scale = float(maneuver.verification.scale)

    m = 2 * n + 2
    free = 2 * n
    pts = _base_points(maneuver, n)
    for _ in range(free):
        pts = bz.elevate(pts)
    pts[:m], pts[-m:] = 0.0, 1.0
    idx = m + np.round(np.linspace(0, pts.size - 2 * m - 1, free)).astype(int)
    grid = np.linspace(t0, t1, _grid_size(model, t1 - t0, pts.size))

    # the hub motion is affine in the points: its derivative along each free point
    zero = _signals(NonlinearCorrected(np.zeros_like(pts), m), problem, model, x0, grid)
    cols = []
    for i in idx:
        e = np.zeros_like(pts)
        e[i] = 1.0
        sig = _signals(NonlinearCorrected(e, m), problem, model, x0, grid)
        cols.append(sig[1:] - zero[1:])
    dsig = np.stack(cols)  # (free, 2, M): d theta', d theta''

    def newton_step(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _servo_jacobian(nm, problem, model, x0, p, m, grid, dsig, scale)

    r, jac = newton_step(pts)
    history = [float(np.linalg.norm(r))]
    corrections = 0
    while history[-1] > tol and corrections < max_corrections:
        step = np.linalg.lstsq(jac, -r, rcond=1e-7)[
            0
        ]  # directions the arm does not feel are left alone
        pts = pts.copy()
        pts[idx] += step
        corrections += 1
        r, jac = newton_step(pts)
        history.append(float(np.linalg.norm(r)))
        if len(history) > 3 and history[-1] > 0.5 * history[-2] > 0.25 * history[-3]:
            break
    if not history[-1] <= tol:
        raise RuntimeError(
            f"nonlinear_steer did not converge: the relative nonlinear terminal error went "
            f"{', '.join(f'{e:.1e}' for e in history)} in {corrections} corrections "
            f"(tol {tol:.0e}); a longer or smaller slew is closer to the linear plan"
        )
    pts.setflags(write=False)
    fam = NonlinearCorrected(pts, m, truth)
    plan = steer(model, x0, x1, t0, t1, trajectory=fam, rtol=maneuver.verification.rtol)
    torque = None
    if truth == "torque":
        torque = _nonlinear_torque(nm, plan, scale)
        miss = _torque_miss(nm, plan, torque, scale)
    else:
        miss = nonlinear_miss(plan, truth)
    report = NonlinearSteer(
        corrections=corrections,
        residuals=tuple(history),
        miss=miss,
        plan_time=time.perf_counter() - start,
        torque=torque,
    )
    object.__setattr__(fam, "report", report)
    object.__setattr__(plan, "plan_time", report.plan_time)
    return plan


def _nonlinear_torque(nm, plan, scale: float):
    """The motor torque that makes the nonlinear arm follow the plan's hub angle.

    The servo-driven beam is integrated along the plan (dense output); the hub equation then
    gives the torque at every sample, interpolated by local degree-7 polynomials.
    """
    from .nonlinear import _samples, _spline, plan_drive

    t0, t1 = float(plan.t0), float(plan.t1)
    model = plan.model
    m = _samples(t1 - t0, float(np.max(model.omega)), plan.trajectory.degree(model.n_modes))
    t = np.linspace(t0, t1, m)
    drive = plan_drive(plan, "servo")
    y = _run(nm, drive, np.asarray(plan.x0, dtype=float), t0, t1, "servo", 1e-12, None, scale, t)
    n = nm.n
    hub = np.asarray(drive(t), dtype=float)
    tau = nm.servo_torque(hub[1], hub[2], y[:n], y[n:])
    return _spline(t, tau[None, :])


def _torque_miss(nm, plan, torque, scale: float) -> NonlinearMiss:
    """The torque-driven nonlinear arm under ``torque``, from the plan's start."""
    from .nonlinear import _rigid, tip_vibration

    x1 = np.asarray(plan.x1, dtype=float)
    x = _run(
        nm,
        torque,
        np.asarray(plan.x0, dtype=float),
        plan.t0,
        plan.t1,
        "torque",
        1e-11,
        None,
        scale,
    )
    return NonlinearMiss(
        final_state=x,
        terminal_error=float(np.linalg.norm(x - x1)) / scale,
        angle_error=float(x[0] - x1[0]),
        residual_energy=float(plan.model.elastic_energy(x - _rigid(x1))),
        hub="torque",
        rate_error=float(x[1] - x1[1]),
        tip_vibration=tip_vibration(nm, x, x1),
    )


def _servo_jacobian(nm, problem, model, x0, p, m, grid, dsig, scale):
    """Residual and Jacobian of the servo-driven beam's end state, from the variational
    equations ``dq'' + 2 Z Omega dq' + (Omega^2 - theta'^2 E) dq = b dtheta'' + 2 theta'
    dtheta' E q`` integrated with the beam itself."""
    from .nonlinear import _atol, _integrate

    n, k = nm.n, dsig.shape[0]
    fam = NonlinearCorrected(p, m, "servo")
    sig = _signals(fam, problem, model, x0, grid, "servo")
    drive = _drive(np.concatenate([sig[1:], dsig.transpose(1, 0, 2).reshape(2 * k, -1)]), grid)
    w, z, b, e = nm.omega, nm.zeta, nm.b, nm.centrifugal
    _, _, q0, qd0 = model.physical(x0)
    y0 = np.concatenate([q0, qd0, np.zeros(2 * n * k)])

    at = drive.at

    def f(t, y):
        d = at(t)
        r, a = d[0], d[1]
        dr, da = d[2 : 2 + k], d[2 + k :]
        q, qd = y[:n], y[n : 2 * n]
        dq = y[2 * n : 2 * n + n * k].reshape(n, k)
        dqd = y[2 * n + n * k :].reshape(n, k)
        qdd = nm.beam_acceleration(r, a, q, qd)
        eq = e @ q
        dqdd = (
            np.outer(b, da)
            - (2.0 * z * w)[:, None] * dqd
            - (w * w)[:, None] * dq
            + r * r * (e @ dq)
            + 2.0 * r * np.outer(eq, dr)
        )
        return np.concatenate([qd, qdd, dqd.ravel(), dqdd.ravel()])

    sol = _integrate(f, y0, problem.t0, problem.t1, float(np.max(w)), 1e-11, _atol(scale))
    y = sol.y[:, -1]
    q, qd = y[:n], y[n : 2 * n]
    dq = y[2 * n : 2 * n + n * k].reshape(n, k)
    dqd = y[2 * n + n * k :].reshape(n, k)
    xt = problem.x1
    r = np.empty(2 * n)
    r[0::2], r[1::2] = w * q - xt[2::2], qd - xt[3::2]
    jac = np.empty((2 * n, k))
    jac[0::2], jac[1::2] = w[:, None] * dq, dqd
    return r / scale, jac / scale


def _grid_size(model, duration: float, degree: int) -> int:
    from .nonlinear import _samples

    return _samples(duration, float(np.max(model.omega)), degree)
