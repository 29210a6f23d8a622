"""Sensitivity of a plan to frequency errors, measured by the independent simulator.

A plan is exact for the frequencies it was made for. :func:`sensitivity` applies its
control to the truth model (``truth_modes`` modes of the same beam, or the model's own modes
for modal data) with **every** frequency scaled by ``1 + e`` (couplings kept), for ``e`` on a
uniform grid in ``[-band, band]``, using :func:`hubbeam.simulate.simulate` (which shares no
code with any planner), and reports what is left after ``t1``: the residual vibration
energy, and the tip and root-moment amplitudes of the free vibration that follows.

It works for any plan with ``control(t)``, ``t0`` and ``t1``: a :class:`hubbeam.Maneuver`
(which also carries ``model``, ``x0``, ``x1``), the Gramian's
:class:`~hubbeam.gramian.MinimumEnergyControl` or a shaped
:class:`~hubbeam.shaping.ShapedControl` (pass ``model=``; their boundary states default to
rest; a shaped plan's ``breakpoints`` are used as panel edges).

Cost: the scaled truths are simulated together, grouped by frequency (each group's panels
fit its fastest mode), so the work is about ``points * sum_j omega_j (t1 - t0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _validate as val
from .errors import UncontrollableError
from .model import HubBeam
from .simulate import simulate

__all__ = ["Sensitivity", "sensitivity"]

#: Largest ratio of the fastest to the slowest frequency simulated together.
GROUP_RATIO = 1.5
#: Most modes simulated together.
GROUP_SIZE = 4096
#: A plan's own ``breakpoints`` are used as panel edges only up to this many (the ZVD train
#: for ten modes has 59049 impulses; its smooth profile jumps only in the third derivative).
MAX_BREAKPOINTS = 2048


@dataclass(frozen=True)
class Sensitivity:
    """Residual vibration after a maneuver on truth models with scaled frequencies.

    Attributes
    ----------
    errors : ndarray, shape (P,)
        The relative frequency errors ``e`` (every truth frequency times ``1 + e``).
    residual_energy : ndarray, shape (P,)
        Elastic energy left at ``t1`` [J]: ``sum_j (rho/2) |z_j(t1) - z_j^1|^2`` with
        ``z_j = xi_j + i eta_j`` and ``z^1`` the target's modal part (zero beyond the
        plan's modes).
    tip_amplitude : ndarray, shape (P,)
        ``sum_j |u_j(l)| |z_j - z_j^1| / omega_j'`` [m] (NaN without mode shapes).
    root_moment_amplitude : ndarray, shape (P,)
        ``EI sum_j |u_j''(0)| |z_j - z_j^1| / omega_j'`` [N m] (NaN without mode shapes).
    truth_modes : int
        Modes of the truth model.
    simulator_error : float
        Largest error estimate of the simulations (absolute, normalized state).
    """

    errors: np.ndarray
    residual_energy: np.ndarray
    tip_amplitude: np.ndarray
    root_moment_amplitude: np.ndarray
    truth_modes: int
    simulator_error: float

    @property
    def worst_residual_energy(self) -> float:
        """``max residual_energy`` over the grid [J]."""
        return float(np.max(self.residual_energy))

    @property
    def worst_error(self) -> float:
        """The ``e`` of the worst residual energy."""
        return float(self.errors[int(np.argmax(self.residual_energy))])

    @property
    def worst_tip_amplitude(self) -> float:
        return float(np.max(self.tip_amplitude))

    @property
    def worst_root_moment_amplitude(self) -> float:
        return float(np.max(self.root_moment_amplitude))


def _truth(model: HubBeam, truth_modes: int) -> HubBeam:
    if model.beam is None:
        return model
    return HubBeam(model.beam, max(truth_modes, model.n_modes))


def _groups(omega: np.ndarray) -> list[np.ndarray]:
    """Indices into ``omega`` (sorted by frequency) in groups of bounded spread and size."""
    order = np.argsort(omega, kind="stable")
    groups, start = [], 0
    for pos in range(1, order.size + 1):
        if (
            pos == order.size
            or omega[order[pos]] > GROUP_RATIO * omega[order[start]]
            or pos - start >= GROUP_SIZE
        ):
            groups.append(order[start:pos])
            start = pos
    return groups


def sensitivity(
    maneuver,
    band: float = 0.10,
    points: int = 201,
    truth_modes: int = 60,
    *,
    model: HubBeam | None = None,
    x0: object = None,
    x1: object = None,
    breakpoints: object = None,
) -> Sensitivity:
    """Residual vibration of a plan on truth models with every frequency scaled by ``1 + e``.

    Parameters
    ----------
    maneuver : object
        Any plan with ``control(t)`` (vectorized), ``t0`` and ``t1``; ``model``, ``x0`` and
        ``x1`` are taken from it when it has them (a :class:`hubbeam.Maneuver`).
    band : float
        Largest relative frequency error, in ``[0, 1)``. Default 0.10.
    points : int
        Number of errors on the uniform grid ``[-band, band]`` (1 gives ``e = 0`` only).
    truth_modes : int
        Modes of the truth model of the same beam (ignored for a model from modal data,
        whose own modes are the truth). Default 60.
    model : HubBeam, optional
        The plan's model, for plans that do not carry one (Gramian, shaped).
    x0, x1 : array_like, optional
        Boundary states of the plan's model; default the plan's own, else rest (``x1``'s
        angle is irrelevant here).
    breakpoints : array_like, optional
        Times where the control jumps (default: the plan's ``breakpoints``, if any).

    Returns
    -------
    Sensitivity

    Raises
    ------
    ValueError
        For a bad ``band``, ``points`` or ``truth_modes``, or a plan without ``control``,
        ``t0``, ``t1`` or a model.
    """
    mdl = model if model is not None else getattr(maneuver, "model", None)
    if not isinstance(mdl, HubBeam):
        raise ValueError(
            "sensitivity needs the plan's model: pass model=HubBeam(...) for a plan that "
            "does not carry one"
        )
    if not callable(getattr(maneuver, "control", None)):
        raise ValueError("maneuver must have a vectorized control(t)")
    t0 = val.real_float("t0", getattr(maneuver, "t0", None))
    t1 = val.real_float("t1", getattr(maneuver, "t1", None))
    if not t1 > t0:
        raise ValueError(f"the plan must have t1 > t0, got t0={t0}, t1={t1}")
    b = val.real_float("band", band)
    if not 0.0 <= b < 1.0:
        raise ValueError(f"band must lie in [0, 1), got {band!r}")
    p = val.count("points", points, maximum=100_001)
    m_truth = val.count("truth_modes", truth_modes)
    xa = x0 if x0 is not None else getattr(maneuver, "x0", None)
    xb = x1 if x1 is not None else getattr(maneuver, "x1", None)
    xa = np.zeros(mdl.n_states) if xa is None else mdl.check_state(xa, "x0")
    xb = np.zeros(mdl.n_states) if xb is None else mdl.check_state(xb, "x1")
    if breakpoints is None:
        breakpoints = getattr(maneuver, "breakpoints", None)
        if breakpoints is not None and np.size(breakpoints) > MAX_BREAKPOINTS:
            breakpoints = None  # e.g. a smooth shaped profile: only its third derivative jumps
    brk = None
    if breakpoints is not None:
        bb = val.finite_times("breakpoints", breakpoints).ravel()
        bb = np.unique(bb[(bb > t0) & (bb < t1)])
        brk = bb if bb.size else None

    truth = _truth(mdl, m_truth)
    M, n = truth.n_modes, mdl.n_modes
    errors = np.linspace(-b, b, p) if p > 1 else np.zeros(1)
    # a zero band repeats one error: simulate each distinct error once
    errors, repeat = np.unique(errors, return_inverse=True)
    z0 = np.zeros(M, dtype=complex)
    z1 = np.zeros(M, dtype=complex)
    z0[:n] = xa[2::2] + 1j * xa[3::2]
    z1[:n] = xb[2::2] + 1j * xb[3::2]
    omega = np.outer(1.0 + errors, truth.omega).ravel()  # (P * M,), error-major
    coupling = np.tile(truth.b, errors.size)
    zeta = np.tile(truth.zeta, errors.size)  # modal damping travels with each mode
    start = np.tile(z0, errors.size)
    final = np.empty(omega.size, dtype=complex)
    worst = 0.0
    for idx in _groups(omega):
        for sub in _distinct(omega, idx):
            try:
                part = HubBeam.from_modal(
                    omega[sub], coupling[sub], rho=truth.rho, damping=tuple(zeta[sub])
                )
            except UncontrollableError:  # equal frequencies: simulate them one by one
                for k in sub:
                    zf, err = _run(
                        maneuver, omega[[k]], coupling[[k]], start[[k]], t0, t1, brk, zeta[k]
                    )
                    final[k] = zf[0]
                    worst = max(worst, err)
                continue
            zf, err = _run_model(maneuver, part, start[sub], t0, t1, brk)
            final[sub] = zf
            worst = max(worst, err)
    dz = np.abs(final.reshape(errors.size, M) - z1[None, :])
    energy = 0.5 * truth.rho * np.sum(dz**2, axis=1)
    amp = dz / omega.reshape(errors.size, M)
    if truth.modes is not None:
        tip = amp @ np.abs(np.asarray(truth.modes.tip, dtype=float))
        root = truth.beam.EI * (amp @ np.abs(np.asarray(truth.modes.root_curvature, dtype=float)))
    else:
        tip = np.full(errors.size, np.nan)
        root = np.full(errors.size, np.nan)
    errors, energy, tip, root = (arr[repeat] for arr in (errors, energy, tip, root))
    for arr in (errors, energy, tip, root):
        arr.setflags(write=False)
    return Sensitivity(
        errors=errors,
        residual_energy=energy,
        tip_amplitude=tip,
        root_moment_amplitude=root,
        truth_modes=M,
        simulator_error=worst,
    )


def _distinct(omega: np.ndarray, idx: np.ndarray) -> list[np.ndarray]:
    """``idx`` itself, or split so that no two frequencies in a part nearly coincide."""
    w = np.sort(omega[idx])
    if w.size < 2 or np.all(np.diff(w) > 1e-11 * w[1:]):
        return [idx]
    parts: list[list[int]] = []
    for k in idx[np.argsort(omega[idx], kind="stable")].tolist():
        for part in parts:
            if abs(omega[part[-1]] - omega[k]) > 1e-11 * omega[k]:
                part.append(k)
                break
        else:
            parts.append([k])
    return [np.array(p_) for p_ in parts]


def _run_model(maneuver, part: HubBeam, z_start, t0, t1, brk):
    x = np.zeros(part.n_states)
    x[2::2] = z_start.real
    x[3::2] = z_start.imag
    sim = simulate(part, maneuver.control, x, (t0, t1), breakpoints=brk)
    xf = sim.x_final
    return xf[2::2] + 1j * xf[3::2], float(sim.error_estimate)


def _run(maneuver, omega, coupling, z_start, t0, t1, brk, zeta=0.0):
    part = HubBeam.from_modal(omega, coupling, damping=float(zeta))
    return _run_model(maneuver, part, z_start, t0, t1, brk)
