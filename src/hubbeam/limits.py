"""Torque and stress limits: the fastest verified slew that stays within them.

A rest-to-rest plan over a longer time needs less torque and bends the beam less. Given a
motor's torque limit, a bound on the hub acceleration, and the beam's allowed root bending
moment (or tip deflection), :func:`fastest_slew` finds the shortest slew whose verified plan
respects every limit:

- for a fixed family (the paper's polynomial, a smooth blend, ...), by bisection on the
  duration of the plan's own peaks;
- for :class:`hubbeam.optimal.Optimal`, by a root finder (``scipy.optimize.brentq``) on the
  least achievable ``max_k peak_k / limit_k`` over the family, a continuous function of the
  duration that falls as the slew gets slower, after bracketing its crossing of 1. The plan
  at the root is then made with the limits imposed (and checked densely on the truth model
  by the independent simulator, see :mod:`hubbeam.optimal`); if that dense check needs a
  little more time, the duration is raised by ``duration_tol``, then twice, four times as
  much, and so on.
"""

from __future__ import annotations

import math

from . import _validate as val
from .errors import PrecisionError
from .model import HubBeam
from .steer import DEFAULT_BUDGET, Maneuver, predicted_plan_seconds, rest_to_rest

__all__ = ["fastest_slew", "on_grid", "peaks", "rigid_lower_bound"]


_PEAKS = {
    "acceleration": ("max_acceleration", "peak_control"),
    "torque": ("max_torque", "peak_torque"),
    "root_moment": ("max_root_moment", "peak_root_moment"),
    "tip_deflection": ("max_tip_deflection", "peak_tip_deflection"),
}


def peaks(
    maneuver: Maneuver, which=("torque", "root_moment", "tip_deflection")
) -> dict[str, float]:
    """The limited quantities of a plan: peak torque, root moment and tip deflection (and,
    when asked for, ``"acceleration"``: the peak ``|v|``)."""
    names = (which,) if isinstance(which, str) else tuple(which)
    unknown = [k for k in names if k not in _PEAKS]
    if unknown:
        raise ValueError(f"which must name quantities among {tuple(_PEAKS)}, got {unknown}")
    return {k: getattr(maneuver, _PEAKS[k][1]) for k in names}


def rigid_lower_bound(model: HubBeam, angle: float, limits: dict[str, float]) -> float:
    """The least duration any rest-to-rest slew by ``angle`` within ``limits`` can take [s].

    The mean angle ``phi = theta - (rho / J) sum_j b_j q_j``, ``J = J_r + rho sum_j b_j^2``
    (``J_r`` the model's rigid inertia), obeys ``J phi'' = tau`` exactly and goes from rest
    to rest by ``angle``; with ``|tau| <= tau_max`` the bang-bang time
    ``2 sqrt(J |angle| / tau_max)`` is a lower bound. A limit ``|v| <= a`` on the hub itself
    gives ``2 sqrt(|angle| / a)``.

    The beam's own limits have a bound too. For a rest-to-rest slew of duration ``T``, each
    modal equation ``q_j'' + 2 zeta_j omega_j q_j' + omega_j^2 q_j = b_j v`` weighted by
    ``T - t`` and integrated over the slew gives ``omega_j^2 int (T - t) q_j dt = b_j angle``
    (the ``q_j''`` and ``q_j'`` terms integrate to end values, zero at rest, and ``int q_j dt
    = 0`` from the equation integrated once, since ``int v dt = 0``), and ``int (T - t) v dt =
    angle``. An output ``g = sum_j g_j q_j`` (with or without the mode-acceleration term ``v
    (S - S_N)``) therefore has ``int (T - t) g dt = S angle`` exactly, ``S`` its static
    response per unit hub acceleration (``S_N = sum_{j<=N} g_j b_j / omega_j^2``, or the
    beam's ``S`` with the correction; docs/theory.md 12.6), while ``|int (T - t) g dt| <=
    max |g| T^2 / 2``. So ``max |g| <= g_max`` needs ``T >= sqrt(2 |S| |angle| / g_max)``,
    with the smaller ``|S|`` of the two: the root moment (``g_j = EI u_j''(0)``) and the tip
    deflection (``g_j = u_j(l)``).
    """
    val.hub_beam(model)
    angle = val.real_float("angle", angle)
    if not isinstance(limits, dict):
        raise TypeError(f"limits must be a dict of quantity -> limit, got {type(limits).__name__}")
    for key, value in limits.items():
        if key not in _PEAKS:
            raise ValueError(f"limits: unknown quantity {key!r} (one of {tuple(_PEAKS)})")
        val.positive_float(f"limits[{key!r}]", value)
    bound = 0.0
    if "acceleration" in limits:
        bound = max(bound, 2.0 * (abs(angle) / limits["acceleration"]) ** 0.5)
    if "torque" in limits and model.rigid_inertia is not None:
        J = model.rigid_inertia + model.rho * float((model.b**2).sum())
        bound = max(bound, 2.0 * (J * abs(angle) / limits["torque"]) ** 0.5)
    for quantity in ("root_moment", "tip_deflection"):
        if quantity in limits:
            static = _static_response(model, quantity)
            if static > 0.0:
                bound = max(bound, (2.0 * static * abs(angle) / limits[quantity]) ** 0.5)
    return bound


def _static_response(model: HubBeam, quantity: str) -> float:
    """The smaller ``|S|`` of :func:`rigid_lower_bound` (0 without mode shapes)."""
    import numpy as np

    modes = getattr(model, "modes", None)
    if model.beam is None or modes is None:
        return 0.0
    g = modes.root_curvature if quantity == "root_moment" else modes.tip
    s_n = float(np.sum(model.b * g / model.omega**2))
    s_full = s_n + model.static_correction(quantity)
    scale = model.beam.EI if quantity == "root_moment" else 1.0
    return scale * min(abs(s_n), abs(s_full))


def _refuse_unreachable(model, angle, limits, t_max, budget) -> None:
    """Refuse at once limits that no slew up to ``t_max`` (or within the budget) can meet."""
    bound = rigid_lower_bound(model, angle, limits)
    rigid = {k: v for k, v in limits.items() if k in ("torque", "acceleration")}
    names = ", ".join(f"max_{k}={v:g}" for k, v in limits.items())
    if rigid and rigid_lower_bound(model, angle, rigid) > t_max:
        names = ", ".join(f"max_{k}={v:g}" for k, v in rigid.items())
        raise ValueError(
            f"no slew of {angle:g} rad within max_duration={t_max:g} s can meet {names}: even "
            f"the rigid body needs {rigid_lower_bound(model, angle, rigid):.4g} s (bang-bang)"
        )
    if bound > t_max:
        raise ValueError(
            f"no slew of {angle:g} rad within max_duration={t_max:g} s can meet {names}: any "
            f"rest-to-rest slew needs at least {bound:.4g} s (the beam's static response "
            "weighted over the slew, hubbeam.limits.rigid_lower_bound)"
        )
    if budget is not None and bound > 0.0:
        cost = predicted_plan_seconds(model.n_modes, float(model.omega.max()), bound)
        if cost > float(budget):
            raise ValueError(
                f"{names}: the slew needs at least {bound:.4g} s "
                "(hubbeam.limits.rigid_lower_bound), which is predicted to take about "
                f"{cost:.0f} s to plan and verify, more "
                f"than budget={float(budget):g} s: raise the limit, or the budget "
                "(budget=None, or hubbeam --max-seconds)"
            )


#: Finest ``duration_tol`` of :func:`fastest_slew` (relative; float64 spaces durations by
#: 2.2e-16 of themselves, and the bisection must be able to halve its bracket).
MIN_DURATION_TOL = 1e-12


def fastest_slew(
    model: HubBeam,
    angle: float,
    *,
    max_torque: float | None = None,
    max_root_moment: float | None = None,
    max_tip_deflection: float | None = None,
    max_acceleration: float | None = None,
    duration_tol: float = 1e-3,
    max_duration: float = 1e4,
    time_step: float | None = None,
    **kwargs,
) -> Maneuver:
    """The shortest rest-to-rest slew by ``angle`` whose plan respects the given limits.

    Parameters
    ----------
    model : HubBeam
        Built from a :class:`~hubbeam.Beam` (with ``hub_inertia`` for a torque limit).
    angle : float
        Slew angle [rad], nonzero.
    max_torque, max_root_moment, max_tip_deflection : float, optional
        Limits on ``max |tau|`` [N m], ``max |EI w_xx(0)|`` [N m] and ``max |w(l)|`` [m]
        (the plan's peaks, with the quasi-static and the dynamic share of the unmodelled
        modes: docs/theory.md sections 12.6 and 12.8).
    max_acceleration : float, optional
        Limit on the hub acceleration ``max |v|`` [rad/s^2]. At least one limit is needed.
    duration_tol : float, optional
        Relative accuracy of the duration found, in [1e-12, 1) (:data:`MIN_DURATION_TOL`).
        Default 1e-3.
    max_duration : float, optional
        The longest slew considered [s].
    time_step : float, optional
        The drive's time grid [s] (e.g. 0.001): the duration is rounded up to a multiple of
        it (the peaks fall as the slew gets slower, so the limits still hold; they are
        checked again on the rounded plan).
    **kwargs
        Passed to :func:`hubbeam.rest_to_rest` (``trajectory``, ``rtol``, ``precision``).
        With ``trajectory=hubbeam.optimal.Optimal(...)`` the limits are imposed inside the
        family (they replace the family's own limits of the same name), on the truth model;
        without ``max_residual_energy`` the plan returned is the family's member of least
        residual on the truth within the limits (:func:`_quietest`, docs/optimal.md).

    Returns
    -------
    Maneuver
        The verified plan; its duration is within ``duration_tol`` of the shortest one that
        meets the limits and that can be verified to ``rtol``. The peaks fall as the slew
        gets slower, which the bisection relies on.

    Raises
    ------
    ValueError
        For bad arguments, or if no duration up to ``max_duration`` meets the limits.
    """
    val.hub_beam(model)
    a = val.real_float("angle", angle)
    if a == 0.0:
        raise ValueError("angle must be nonzero")
    for key in ("duration", "t0", "model"):
        if key in kwargs:
            raise ValueError(f"fastest_slew chooses the duration itself; do not pass {key!r}")
    limits = {}
    given = {
        "acceleration": max_acceleration,
        "torque": max_torque,
        "root_moment": max_root_moment,
        "tip_deflection": max_tip_deflection,
    }
    for key, value in given.items():
        if value is not None:
            limits[key] = val.positive_float(_PEAKS[key][0], value)
    if not limits:
        raise ValueError(
            "give at least one of max_torque, max_root_moment, max_tip_deflection, "
            "max_acceleration"
        )
    tol = val.positive_float("duration_tol", duration_tol)
    if not MIN_DURATION_TOL <= tol < 1.0:
        raise ValueError(
            f"duration_tol must lie in [{MIN_DURATION_TOL:g}, 1) (a finer relative duration is "
            f"below what float64 times and the plans' verification resolve), got {duration_tol!r}"
        )
    t_max = val.positive_float("max_duration", max_duration)
    step = None if time_step is None else val.positive_float("time_step", time_step)
    if step is not None and step > t_max:
        raise ValueError(f"time_step={step:g} s is longer than max_duration={t_max:g} s")
    if kwargs.get("budget") is not None:
        kwargs["budget"] = val.positive_float("budget", kwargs["budget"])
    _refuse_unreachable(model, a, limits, t_max, kwargs.get("budget", DEFAULT_BUDGET))
    from .optimal import Optimal

    if isinstance(kwargs.get("trajectory"), Optimal):
        family = kwargs["trajectory"]
        best = _fastest_optimal(model, a, limits, tol, t_max, dict(kwargs))
        if step is None:
            return best
        kwargs = {**kwargs, "trajectory": family}
        return _on_grid(model, a, best, step, t_max, limits, kwargs, best.trajectory)
    best = _fastest_fixed(model, a, limits, tol, t_max, kwargs)
    return best if step is None else _on_grid(model, a, best, step, t_max, limits, kwargs)


def on_grid(duration: float, time_step: float) -> float:
    """``duration`` rounded up to a multiple of ``time_step`` (exact multiples kept)."""
    duration = val.positive_float("duration", duration)
    time_step = val.positive_float("time_step", time_step)
    if not duration / time_step < 2.0**52:
        raise ValueError(
            f"time_step={time_step:g} s is too small for a duration of {duration:g} s (more "
            "than 2^52 steps)"
        )
    k = math.ceil(duration / time_step - 1e-9)
    return max(k, 1) * time_step


def _on_grid(model, angle, best, step, t_max, limits, kwargs, family=None) -> Maneuver:
    """The plan at ``best``'s duration rounded up to the grid (a step more if it must)."""
    duration = on_grid(best.duration, step)
    if duration == best.duration:
        return best
    opts = dict(kwargs)
    if family is not None:
        opts["trajectory"] = family
    for _ in range(8):
        if duration > t_max * (1 + 1e-12):
            break
        try:
            m = rest_to_rest(model, angle, duration, **opts)
        except PrecisionError:
            m = None
        if m is not None:
            p = peaks(m, tuple(limits))
            if all(p[k] <= v for k, v in limits.items()):
                return m
        duration += step
    names = ", ".join(f"{_PEAKS[k][0]}={v:g}" for k, v in limits.items())
    raise ValueError(
        f"no slew on the {step:g} s grid up to max_duration={t_max:g} s meets {names}"
    )


def _fastest_fixed(model, a, limits, tol, t_max, kwargs) -> Maneuver:
    """:func:`fastest_slew` for a fixed family: bisection on the duration."""

    last: dict[str, float] = {}

    def feasible(duration: float) -> Maneuver | None:
        """The verified plan if it meets the limits, else None (also if it cannot be verified)."""
        last.clear()
        try:
            m = rest_to_rest(model, a, duration, **kwargs)
        except PrecisionError:
            return None  # too fast to verify: treated as infeasible
        p = peaks(m, tuple(limits))
        last.update(p)
        return m if all(p[k] <= v for k, v in limits.items()) else None

    # bracket: hi feasible, lo infeasible
    hi = min(1.0, t_max)
    best = feasible(hi)
    lo = None
    while best is None:
        lo = hi
        if hi >= t_max:
            names = ", ".join(f"{_PEAKS[k][0]}={v:g}" for k, v in limits.items())
            raise ValueError(f"no slew of up to max_duration={t_max:g} s meets {names}")
        need = _refuse_beyond(model, hi, last, limits, t_max, kwargs.get("budget", DEFAULT_BUDGET))
        if need is not None and need > 2.0 * hi:  # jump to the quasi-static prediction
            guess = min(1.03 * need, t_max)
            best = feasible(guess)
            if best is not None:
                hi, below = guess, 0.97 * need
                if below > lo and feasible(below) is None:
                    lo = below
                break
        hi = min(2.0 * hi, t_max)
        best = feasible(hi)
    if lo is None:
        lo = hi / 2.0
        while (m := feasible(lo)) is not None:
            hi, best = lo, m
            lo /= 2.0
            if lo < 1e-9 * t_max:
                raise ValueError(
                    "the limits are met by arbitrarily fast slews; check their values"
                )
    if (hi - lo) > tol * hi and hi * float(model.omega.min()) >= _QUASI_STATIC_PHASE:
        # quasi-static: the peaks of the plan at hi fall like duration^-2, which predicts the
        # crossing; one plan just above it and one just below close the bracket (if the
        # prediction is off, the bisection goes on from wherever they leave it)
        p = peaks(best, tuple(limits))
        need = max(hi * math.sqrt(p[k] / v) for k, v in limits.items())
        above, below = need * (1.0 + 0.25 * tol), need * (1.0 - 0.25 * tol)
        if lo < above < hi and (m := feasible(above)) is not None:
            hi, best = above, m
            if lo < below and feasible(below) is None:
                lo = below
    while (hi - lo) > tol * hi:
        mid = 0.5 * (lo + hi)
        m = feasible(mid)
        if m is not None:
            hi, best = mid, m
        else:
            lo = mid
    return best


#: A slew this many periods of the first mode long is quasi-static: its peaks scale like
#: ``duration^-2`` (the inertial load of a rigid slew), which predicts the duration a limit
#: needs.
QUASI_STATIC_PERIODS = 20.0
_QUASI_STATIC_PHASE = 2 * math.pi * QUASI_STATIC_PERIODS


def _refuse_beyond(model, duration, found, limits, t_max, budget) -> float | None:
    """The duration the limits need, predicted from a quasi-static slew; refuse at once
    limits that need more than ``t_max`` or than the planning budget allows.

    Beyond :data:`QUASI_STATIC_PERIODS` periods of the first mode the peaks ``found`` of a
    plan of ``duration`` fall like ``duration^-2``; the duration a limit needs is then
    ``duration sqrt(peak / limit)`` (None when the slew is not yet quasi-static). Beyond
    ``2 t_max``, or when the about 8 plans of the search at that duration are predicted to
    exceed ``budget`` seconds, no longer slew is searched.
    """
    if not found or duration * float(model.omega.min()) < 2 * math.pi * QUASI_STATIC_PERIODS:
        return None
    need = max(duration * math.sqrt(found[k] / v) for k, v in limits.items())
    names = ", ".join(f"{_PEAKS[k][0]}={v:g}" for k, v in limits.items())
    if need > 2.0 * t_max:
        raise ValueError(
            f"{names} would need a slew of about {need:.3g} s (the peaks of a {duration:.3g} s "
            f"slew fall like duration^-2), beyond max_duration={t_max:g} s: raise the limits "
            "or max_duration"
        )
    cost = 8 * predicted_plan_seconds(model.n_modes, float(model.omega.max()), min(need, t_max))
    if budget is not None and cost > float(budget):
        raise ValueError(
            f"{names} would need a slew of about {need:.3g} s, whose search is predicted to "
            f"take about {cost:.0f} s, more than budget={float(budget):g} s: raise the limits, "
            "or the budget (budget=None, or hubbeam --max-seconds)"
        )
    return need


#: How much tighter than the limits the fastest slew's duration is searched when its final
#: plan is the quietest member (:func:`_quietest`), which needs that room: about half of it
#: in duration (measured on the lab arm: 0.2% longer, the residual 1000x lower).
FINAL_SLACK = 1e-2


def _quietest(family, model: HubBeam):
    """The family of the fastest slew's final plan.

    At the shortest duration the limits bind, and the family's own objective (a peak or
    ``int v^2``) has nothing left to trade. Without a residual bound, the final plan is the
    member of least (worst-case) residual on the truth within the limits, at a duration
    searched with the limits ``FINAL_SLACK`` tighter. Measured on the lab arm (4 modes,
    90 deg, 1 N m): 1.4101 s and 1.0e-11 J on 60 modes, against 1.4071 s and 1.1e-8 J for
    the least-torque member at the shortest duration. With ``max_residual_energy`` the
    bound is kept and so is the objective.
    """
    if family.max_residual_energy is not None:
        return family
    if model.beam is None and not family.robust:  # the truth is the model: no residual
        return family
    return family.replace(objective="residual")


def _fastest_optimal(
    model: HubBeam, angle: float, limits: dict, tol: float, t_max: float, kwargs: dict
) -> Maneuver:
    """:func:`fastest_slew` for the optimal family: brentq on the least scaled peak."""
    import numpy as np
    import scipy.optimize

    from .optimal import InfeasibleError, least_scaled_peak
    from .trajectory import Problem

    family = kwargs.pop("trajectory").replace(**{_PEAKS[k][0]: v for k, v in limits.items()})
    names = ", ".join(f"{_PEAKS[k][0]}={v:g}" for k, v in limits.items())
    final = _quietest(family, model)
    # the quietest member needs room below the limits: search the duration for limits
    # FINAL_SLACK tighter, then plan it with the limits themselves
    slack = 0.0 if final is family else FINAL_SLACK
    search = family.replace(**{_PEAKS[k][0]: v * (1 - slack) for k, v in limits.items()})
    known: dict[float, float] = {}

    def excess(duration: float) -> float:
        """``least max_k peak_k / limit_k - 1`` (10 where the residual bound fails)."""
        if duration not in known:  # brentq evaluates the bracket's ends again
            x0 = np.zeros(model.n_states)
            x1 = np.zeros(model.n_states)
            x1[0] = angle
            value = least_scaled_peak(
                search, model, Problem(model.omega, model.b, x0, x1, 0.0, duration, model.zeta)
            )
            known[duration] = min(value, 11.0) - 1.0
        return known[duration]

    hi = min(1.0, t_max)
    f_hi = excess(hi)
    lo = None
    while f_hi > 0:
        if hi >= t_max:
            raise ValueError(f"no slew of up to max_duration={t_max:g} s meets {names}")
        lo, f_lo = hi, f_hi
        hi = min(2.0 * hi, t_max)
        f_hi = excess(hi)
    if lo is None:
        lo = hi / 2.0
        while (f_lo := excess(lo)) <= 0:
            hi, f_hi = lo, f_lo
            lo /= 2.0
            if lo < 1e-9 * t_max:
                raise ValueError(
                    "the limits are met by arbitrarily fast slews; check their values"
                )
    if f_hi == 0.0:
        root = hi
    else:
        root = scipy.optimize.brentq(excess, lo, hi, xtol=0.25 * tol * lo, rtol=0.25 * tol)
    duration = root
    last = None
    for k in range(16):  # steps of tol, 2 tol, 4 tol, ... above the root
        try:
            return rest_to_rest(model, angle, min(duration, t_max), trajectory=final, **kwargs)
        except (InfeasibleError, PrecisionError) as exc:
            last = exc
            if duration >= t_max:
                break
            duration *= 1.0 + tol * 2.0**k
    raise ValueError(f"no slew of up to max_duration={t_max:g} s meets {names}: {last}")
