"""The python-control baseline: ``control.flatsys.point_to_point`` on the same model.

python-control's flat systems are the tool a control engineer reaches for first. On (2.1)
its ``LinearFlatSystem`` (flat output ``theta``, default polynomial basis) works for a few
modes and then raises or returns an input that misses the target (docs/compare.md); this
module runs it and wraps the result in hubbeam's result contract (:class:`hubbeam.plan.Plan`),
so that it is measured exactly like every other plan. python-control is optional: it is
imported only when :func:`point_to_point` is called.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import _validate as val
from .model import HubBeam
from .plan import SimulatedState, zero_outside

__all__ = ["PythonControlPlan", "point_to_point"]


@dataclass(frozen=True, eq=False)
class PythonControlPlan(SimulatedState):
    """A plan of python-control's ``flatsys.point_to_point`` (a :class:`hubbeam.plan.Plan`).

    Attributes
    ----------
    model : HubBeam
        The model it was planned for; ``x0``, ``x1``, ``t0``, ``t1`` the boundary data.
    plan_time : float
        Wall-clock seconds python-control took [s].
    precision : str
        ``"float64"``.
    claimed_error : float
        The relative terminal error python-control's own trajectory claims at ``t1``.
    message : str
        Its own claim, the warnings it gave, and how well its input was resampled.
    """

    model: HubBeam = field(repr=False)
    x0: np.ndarray = field(repr=False)
    x1: np.ndarray = field(repr=False)
    t0: float
    t1: float
    plan_time: float
    claimed_error: float
    message: str = ""
    precision: str = "float64"
    _input: Callable[[np.ndarray], np.ndarray] = field(default=None, repr=False)

    #: python-control does not verify its plan independently; hubbeam.compare measures it.
    verification = None

    def control(self, t: object) -> np.ndarray:
        """python-control's input ``u = v`` (0 outside ``[t0, t1]``)."""
        return zero_outside(self._input, self.t0, self.t1, t)

    __call__ = control


def point_to_point(
    model: HubBeam, x0: object, x1: object, t0: float, t1: float
) -> PythonControlPlan:
    """Plan with ``control.flatsys.point_to_point`` (output ``theta``, default basis).

    Its input is a polynomial of degree below ``2 n`` (a ``PolyFamily`` basis of ``2 n``
    elements); a Chebyshev interpolant at more nodes than that reproduces it and is
    vectorized (python-control's ``eval`` loops in Python). The agreement is checked at
    random points and reported in ``message``.

    Raises
    ------
    ImportError
        If python-control is not installed (``pip install "hubbeam[control]"``).
    Exception
        Whatever python-control raises (for example "not controllable to working
        precision" from about 4 modes): the caller decides how to report it.
    """
    import control as ct
    import control.flatsys as fs
    from numpy.polynomial import Chebyshev

    val.hub_beam(model)
    n = model.n_states
    x0 = model.check_state(x0, "x0").copy()
    x1 = model.check_state(x1, "x1").copy()
    t0, t1 = val.real_float("t0", t0), val.real_float("t1", t1)
    if not t1 > t0:
        raise ValueError(f"t1 must be greater than t0, got t0={t0}, t1={t1}")
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sys = ct.ss(model.A, model.B, C, np.zeros((1, 1)))
        fsys = fs.LinearFlatSystem(sys)
        traj = fs.point_to_point(fsys, np.array([t0, t1]), x0, 0.0, x1, 0.0)
    plan_time = time.perf_counter() - start

    def u_eval(t):
        return np.asarray(traj.eval(np.atleast_1d(t))[1], dtype=float)[0]

    cheb = Chebyshev.interpolate(u_eval, 2 * n + 8, domain=[t0, t1])
    check = np.random.default_rng(0).uniform(t0, t1, 64)
    ref = u_eval(check)
    mismatch = float(np.max(np.abs(cheb(check) - ref)) / max(np.max(np.abs(ref)), 1e-300))
    x_end = np.asarray(traj.eval(np.array([t0, t1]))[0], dtype=float)[:, -1]
    claim = float(np.linalg.norm(x_end - x1) / max(np.linalg.norm(x1), np.linalg.norm(x0)))
    notes = [f"its own trajectory claims error {claim:.1e} at t1"]
    if mismatch > 1e-10:
        notes.append(f"interpolation of its input differs by {mismatch:.1e}")
    notes += [f"warning: {w.message}" for w in caught][:2]
    for x in (x0, x1):
        x.setflags(write=False)
    return PythonControlPlan(
        model=model,
        x0=x0,
        x1=x1,
        t0=t0,
        t1=t1,
        plan_time=plan_time,
        claimed_error=claim,
        message="; ".join(notes),
        _input=cheb,
    )
