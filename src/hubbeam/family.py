"""The extension contract of the planner: flat-output families and their transitions.

Theorem 2 (docs/theory.md section 5.1) leaves the flat output free
between its boundary values: every ``Y`` with the prescribed derivatives ``0..2N+1`` at
``t0`` and ``t1`` steers (2.1) exactly. A **family** is one rule for choosing that ``Y``;
:func:`hubbeam.steer` takes any object that satisfies :class:`Family`, evaluates it in the
backend of each working precision it tries, and verifies the result with the independent
simulator. A **transition** is the most common thing to plug in: the rest-to-rest shape
``s(tau)`` that :class:`~hubbeam.trajectory.FreeMotionBlend` uses to blend the free motions
through ``x0`` and ``x1``. It is just a list of Bernstein control points; see
:class:`Transition`.

The contract, in the manner of ``scipy.integrate.OdeSolver``:

``Family``
    ``name`` (str)
        Identifies the family and its options; :func:`hubbeam.trajectory.family_from_name`
        inverts it (``maneuver.json`` records it).
    ``degree(n_modes) -> int``
        Degree of the flat output's polynomial part for a model of ``n_modes`` modes; the
        backends size their arithmetic (bits, Chebyshev nodes) from it.
    ``control(be, problem) -> ModalSeries``
        The control ``v`` as float64 series (:class:`hubbeam.flat.ModalSeries`), computed in
        backend ``be`` (:mod:`hubbeam.precision`) for the data ``problem``
        (:class:`hubbeam.trajectory.Problem`). Raise
        :class:`hubbeam.precision.InsufficientPrecision` if the backend cannot represent a
        result; the planner then tries more bits.
    ``state(be, problem) -> (ModalSeries, bool)``
        The planned state along the maneuver; the flag says whether the free motion through
        ``x0`` must be added to the series.
    ``flat_output(be, problem, derivative) -> (ModalSeries, bool)``
        The normalized flat output ``Y`` or one of its derivatives, with the same flag.

    Optionally:

    ``prepare(model, problem) -> Family``
        Called once by :func:`hubbeam.steer` before any backend is built, with the model
        and the data. A family that must choose its member from physical data (the
        optimal plans of :mod:`hubbeam.optimal` solve a convex program there) returns the
        concrete family to evaluate; every other family omits it.

``Transition``
    ``name`` (str), ``degree(n_modes) -> int`` and ``points(n_modes) -> ndarray``: the
    ``degree + 1`` Bernstein control points of ``s`` on ``[0, 1]``. The first and last
    ``2 n_modes + 2`` must be exactly 0 and 1 (then ``s`` and its derivatives ``1..2N+1``
    take the values a rest-to-rest transition needs); the planner checks that.

:func:`check_family` and :func:`check_transition` test an object against the contract and
raise ``TypeError`` naming what is missing, so a mistake shows at the call, not deep
inside a backend.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .flat import ModalSeries
    from .model import HubBeam
    from .trajectory import Problem

__all__ = ["Family", "Transition", "check_family", "check_transition"]


@runtime_checkable
class Transition(Protocol):
    """A rest-to-rest transition ``s(tau)``, ``tau in [0, 1]``, as Bernstein control points."""

    @property
    def name(self) -> str:
        """Identifies the transition and its options (``"smooth(spread=2)"``)."""
        ...

    def degree(self, n_modes: int) -> int:
        """Polynomial degree of ``s`` for a model of ``n_modes`` modes (``>= 4 n_modes + 3``)."""
        ...

    def points(self, n_modes: int) -> np.ndarray:
        """The ``degree(n_modes) + 1`` Bernstein control points; see the module docstring."""
        ...


@runtime_checkable
class Family(Protocol):
    """A rule choosing the flat output between its boundary values (module docstring)."""

    @property
    def name(self) -> str:
        """Identifies the family and its options; recorded in ``maneuver.json``."""
        ...

    def degree(self, n_modes: int) -> int:
        """Degree of the flat output's polynomial part for ``n_modes`` modes."""
        ...

    def control(self, be: Any, problem: Problem) -> ModalSeries:
        """The control ``v(t)`` as float64 series, computed in backend ``be``."""
        ...

    def state(self, be: Any, problem: Problem) -> tuple[ModalSeries, bool]:
        """The planned state; the flag says whether the free motion must be added."""
        ...

    def flat_output(self, be: Any, problem: Problem, derivative: int) -> tuple[ModalSeries, bool]:
        """``Y`` or its ``derivative``-th derivative; the flag as for :meth:`state`."""
        ...


_FAMILY_METHODS = ("degree", "control", "state", "flat_output")


def _require(obj: object, methods: tuple[str, ...], what: str) -> None:
    """Raise ``TypeError`` naming the methods (and ``name``) that ``obj`` lacks."""
    missing = [m for m in methods if not callable(getattr(obj, m, None))]
    if not isinstance(getattr(obj, "name", None), str):
        missing.append("name")
    if missing:
        raise TypeError(f"{what}; {obj!r} lacks {', '.join(repr(m) for m in missing)}")


def check_family(family: object) -> None:
    """Raise ``TypeError`` unless ``family`` satisfies :class:`Family` (names what is missing)."""
    if isinstance(family, type):
        raise TypeError(
            f"trajectory must be a family instance, got the class {family.__name__}: "
            f"pass {family.__name__}()"
        )
    _require(
        family, _FAMILY_METHODS, "trajectory must be a flat-output family (hubbeam.family.Family)"
    )


def check_transition(transition: object, n_modes: int) -> np.ndarray:
    """The control points of ``transition`` for ``n_modes`` modes, checked against the contract.

    Raises
    ------
    TypeError
        If ``transition`` lacks ``name``, ``degree`` or ``points``.
    ValueError
        If the points have the wrong number, are not finite, or do not start with
        ``2 n_modes + 2`` zeros and end with as many ones.
    """
    _require(transition, ("degree", "points"), "transition must be a hubbeam.family.Transition")
    degree = int(transition.degree(n_modes))
    m = 2 * n_modes + 2
    if degree < 2 * m - 1:
        raise ValueError(
            f"transition {transition.name}: degree {degree} is below the least possible, "
            f"{2 * m - 1} (4N + 3 for N = {n_modes})"
        )
    pts = np.asarray(transition.points(n_modes), dtype=float)
    if pts.shape != (degree + 1,):
        raise ValueError(
            f"transition {transition.name}: points() must give {degree + 1} values "
            f"(degree + 1), got shape {pts.shape}"
        )
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"transition {transition.name}: points() are not all finite")
    if np.any(pts[:m] != 0.0) or np.any(pts[-m:] != 1.0):
        raise ValueError(
            f"transition {transition.name}: the first and last {m} points must be exactly 0 "
            "and 1 (a rest-to-rest transition)"
        )
    return pts


def prepare(family: object, model: HubBeam, problem: Problem) -> object:
    """``family.prepare(model, problem)`` where the family has it, else ``family`` itself."""
    hook = getattr(family, "prepare", None)
    if hook is None:
        return family
    concrete = hook(model, problem)
    check_family(concrete)
    return concrete
