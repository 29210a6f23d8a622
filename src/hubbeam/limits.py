"""Torque and stress limits: the fastest verified slew that stays within them.

A rest-to-rest plan over a longer time needs less torque and bends the beam less. Given a
motor's torque limit and the beam's allowed root bending moment (or tip deflection),
:func:`fastest_slew` finds, by bisection on the duration, the shortest slew whose verified
plan respects every limit.
"""

from __future__ import annotations

from . import _validate as val
from .model import HubBeam
from .steer import Maneuver, rest_to_rest

__all__ = ["fastest_slew", "peaks"]


def peaks(maneuver: Maneuver) -> dict[str, float]:
    """The limited quantities of a plan: peak torque, root moment and tip deflection."""
    return {
        "torque": maneuver.peak_torque,
        "root_moment": maneuver.peak_root_moment,
        "tip_deflection": maneuver.peak_tip_deflection,
    }


def _within(m: Maneuver, limits: dict[str, float]) -> bool:
    p = peaks(m)
    return all(p[k] <= v for k, v in limits.items())


def fastest_slew(
    model: HubBeam,
    angle: float,
    *,
    max_torque: float | None = None,
    max_root_moment: float | None = None,
    max_tip_deflection: float | None = None,
    duration_tol: float = 1e-3,
    max_duration: float = 1e4,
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
        Limits on ``max |tau|`` [N m], ``max |EI w_xx(0)|`` [N m] and ``max |w(l)|`` [m]; at
        least one.
    duration_tol : float, optional
        Relative accuracy of the duration found. Default 1e-3.
    max_duration : float, optional
        Give up beyond this duration [s].
    **kwargs
        Passed to :func:`hubbeam.rest_to_rest` (``trajectory``, ``rtol``, ``precision``).

    Returns
    -------
    Maneuver
        The verified plan; its duration is within ``duration_tol`` of the shortest one that
        meets the limits (the peaks are sampled densely).

    Raises
    ------
    ValueError
        For bad arguments, or if no duration up to ``max_duration`` meets the limits.
    """
    a = val.real_float("angle", angle)
    if a == 0.0:
        raise ValueError("angle must be nonzero")
    limits = {}
    for key, value in (
        ("torque", max_torque),
        ("root_moment", max_root_moment),
        ("tip_deflection", max_tip_deflection),
    ):
        if value is not None:
            limits[key] = val.positive_float(f"max_{key}", value)
    if not limits:
        raise ValueError("give at least one of max_torque, max_root_moment, max_tip_deflection")
    tol = val.positive_float("duration_tol", duration_tol)
    t_max = val.positive_float("max_duration", max_duration)

    def plan(duration: float) -> Maneuver:
        return rest_to_rest(model, a, duration, **kwargs)

    hi = 1.0
    m_hi = plan(hi)
    while not _within(m_hi, limits):
        hi *= 2.0
        if hi > t_max:
            raise ValueError(f"no slew of up to {t_max:g} s meets the limits {limits}")
        m_hi = plan(hi)
    lo = hi / 2.0
    while _within(plan(lo), limits):
        hi, lo = lo, lo / 2.0
        if lo < 1e-6:
            raise ValueError("the limits are met by arbitrarily fast slews; check their values")
    m_hi = plan(hi)
    while (hi - lo) > tol * hi:
        mid = 0.5 * (lo + hi)
        m_mid = plan(mid)
        if _within(m_mid, limits):
            hi, m_hi = mid, m_mid
        else:
            lo = mid
    return m_hi
