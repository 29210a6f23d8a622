"""One result contract for every planner: what a plan is, whoever made it.

The flat-output plans (:class:`hubbeam.Maneuver`), the minimum-energy control
(:class:`hubbeam.MinimumEnergyControl`), the shaped maneuvers
(:class:`hubbeam.ShapedControl`) and the python-control baseline of :mod:`hubbeam.compare`
all satisfy :class:`Plan`, so that the analyses (spillover, sensitivity, limits), the
comparison, the figures and the files take any of them the same way.

A plan has

- ``model``, ``x0``, ``x1``, ``t0``, ``t1``: what it was made for;
- ``control(t)``: the hub acceleration ``v`` [rad/s^2], vectorized over an array of any
  shape;
- ``state(t)``: the state of (2.1) along the plan (from the plan's own parametrization
  where it has one, otherwise from the independent simulator);
- ``torque(t)``, ``tip_deflection(t)``, ``root_moment(t)``: physical quantities from it;
- ``verification``: how it was checked by the independent simulator, or ``None`` where it
  was not (the baselines are measured by their users, e.g. :mod:`hubbeam.compare`).

**Outside** ``[t0, t1]`` every plan behaves the same way: the control is ``0`` (the hub
coasts) and the state is the free motion of (2.1), from ``x0`` before ``t0`` and from the
plan's final state after ``t1``. A plan is thus a signal on the whole time axis, which is
what a drive or a simulator sampling at a fixed rate needs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from . import _validate as val

if TYPE_CHECKING:  # pragma: no cover
    from .model import HubBeam

__all__ = [
    "PhysicalOutputs",
    "Plan",
    "SimulatedState",
    "check_plan",
    "physical",
    "zero_outside",
]


@runtime_checkable
class Plan(Protocol):
    """What every planner returns (module docstring)."""

    t0: float
    t1: float

    def control(self, t: object) -> np.ndarray:
        """Hub acceleration ``v(t)`` [rad/s^2]; 0 outside ``[t0, t1]``."""
        ...

    def state(self, t: object) -> np.ndarray:
        """State of (2.1), shape ``(n_states,) + t.shape``; free motion outside."""
        ...

    def torque(self, t: object) -> np.ndarray:
        """Hub torque [N m] realizing the plan (0-acceleration torque outside)."""
        ...


_PLAN_ATTRIBUTES = ("model", "x0", "x1", "t0", "t1", "verification")
_PLAN_METHODS = ("control", "state", "torque", "tip_deflection", "root_moment")


def check_plan(plan: object) -> None:
    """Raise ``TypeError`` unless ``plan`` has every attribute and method of the contract."""
    missing = [a for a in _PLAN_ATTRIBUTES if not hasattr(plan, a)]
    missing += [m for m in _PLAN_METHODS if not callable(getattr(plan, m, None))]
    if missing:
        raise TypeError(
            f"{type(plan).__name__} is not a hubbeam plan (hubbeam.plan.Plan): it lacks "
            f"{', '.join(repr(m) for m in missing)}"
        )


def zero_outside(
    f: Callable[[np.ndarray], np.ndarray], t0: float, t1: float, t: object
) -> np.ndarray:
    """``f`` on the times of ``t`` inside ``[t0, t1]``, 0 elsewhere; the shape of ``t`` kept.

    ``f`` is called once, on a 1-D array of the inside times (never with an empty one).
    """
    tt = val.finite_times("t", t)
    flat = tt.ravel()
    out = np.zeros(flat.shape)
    inside = (flat >= t0) & (flat <= t1)
    if np.any(inside):
        out[inside] = np.asarray(f(flat[inside]), dtype=float)
    return out.reshape(tt.shape)


class PhysicalOutputs:
    """Mixin: torque, tip deflection and root moment of a plan from its ``state``.

    The class using it provides ``model``, ``state`` and ``control``; times may have any
    shape (:func:`physical`).
    """

    def torque(self, t: object) -> np.ndarray:
        """Hub torque [N m] along the plan (needs the hub inertia)."""
        return physical(self, "torque", t)

    def tip_deflection(self, t: object) -> np.ndarray:
        """Tip deflection ``w(l, t)`` [m] along the plan (needs mode shapes), with the
        quasi-static share of the unmodelled modes (``HubBeam.tip_deflection``)."""
        return physical(self, "tip_deflection", t)

    def root_moment(self, t: object) -> np.ndarray:
        """Root bending moment ``EI w_xx(0, t)`` [N m] along the plan (needs mode shapes),
        with the quasi-static share of the unmodelled modes (``HubBeam.root_moment``)."""
        return physical(self, "root_moment", t)


class SimulatedState(PhysicalOutputs):
    """Mixin: ``state`` and the physical quantities of a plan that has only a control.

    The class using it provides ``model``, ``x0``, ``t0``, ``t1`` and ``control``. The state
    inside ``[t0, t1]`` comes from the independent simulator (:func:`hubbeam.simulate`,
    exact variation of constants per mode, to quadrature accuracy), with the plan's
    ``breakpoints`` (if it has them) as panel edges; outside it is the free motion.
    """

    model: HubBeam
    x0: Any
    t0: float
    t1: float

    def control(self, t: object) -> np.ndarray:  # pragma: no cover - provided by the class
        """Provided by the class using the mixin."""
        raise NotImplementedError

    def state(self, t: object) -> np.ndarray:
        """State of (2.1) along the plan, shape ``(n_states,) + t.shape`` (simulated)."""
        from .simulate import free_response, simulate

        if self.model is None or self.x0 is None:
            raise ValueError(
                f"this {type(self).__name__} was made without its model and start state; "
                "plan it again with this version of hubbeam to get its state"
            )
        tt = val.finite_times("t", t)
        flat = tt.ravel()
        n = self.model.n_states
        out = np.empty((n, flat.size))
        before, after = flat < self.t0, flat > self.t1
        inside = ~(before | after)
        x0 = np.asarray(self.x0, dtype=float)
        brk = getattr(self, "breakpoints", None)
        brk = None if brk is None else np.clip(np.asarray(brk, dtype=float), self.t0, self.t1)
        if np.any(inside) or np.any(after):
            times = np.unique(np.concatenate([flat[inside], [self.t1]]))
            sim = simulate(
                self.model, self.control, x0, (self.t0, self.t1), times, breakpoints=brk
            )
            if np.any(inside):
                out[:, inside] = sim.x[:, np.searchsorted(times, flat[inside])]
            if np.any(after):
                out[:, after] = free_response(self.model, sim.x_final, flat[after], self.t1)
        if np.any(before):
            out[:, before] = free_response(self.model, x0, flat[before], self.t0)
        return out.reshape((n, *tt.shape))


def physical(plan: Any, quantity: str, t: object) -> np.ndarray:
    """``torque``, ``tip_deflection`` or ``root_moment`` of ``plan`` at times of any shape.

    The model's functions take states of shape ``(n_states, M)``; this flattens ``t``,
    evaluates the plan's ``state`` (and ``control`` for the torque) once, and gives the
    result the shape of ``t``.
    """
    tt = val.finite_times("t", t)
    flat = tt.ravel()
    x = plan.state(flat)
    model = plan.model
    if quantity == "torque":
        out = model.torque(plan.control(flat), x)
    elif quantity == "tip_deflection":  # with the mode-acceleration correction
        out = model.tip_deflection(x, plan.control(flat))
    elif quantity == "root_moment":  # with the mode-acceleration correction
        out = model.root_moment(x, plan.control(flat))
    else:  # pragma: no cover - internal use only
        raise ValueError(f"unknown quantity {quantity!r}")
    return np.asarray(out, dtype=float).reshape(tt.shape)
