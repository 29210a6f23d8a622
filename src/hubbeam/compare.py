"""Side by side with what engineers use today, measured by hubbeam's independent simulator.

:func:`compare` plans one rest-to-rest slew of ``angle`` in ``duration`` for an ``N``-mode
model with every method below, then measures all of them the same way.

Methods
-------
``hubbeam``
    The flat-output plan, :func:`hubbeam.steer.rest_to_rest` (its default family).
``hubbeam-smooth``, ``hubbeam-robust``
    The free-motion blend with ``SmoothTransition(3)``; ``RobustPolynomial(2)``.
``hubbeam-optimal``
    :class:`hubbeam.Optimal`: least peak acceleration with a residual energy below
    :data:`OPTIMAL_MAX_RESIDUAL` over +-10% frequency errors on the truth model.
``gramian``
    The minimum-energy control through the controllability Gramian,
    :func:`hubbeam.gramian.minimum_energy` (Van Loan ``expm`` in float64, closed-form
    Gramian in arb where float64 is not accurate enough).
``zv``, ``zvd``
    Input shaping (:func:`hubbeam.shaping.shaped_rest_to_rest`): a rigid-body rest-to-rest
    profile of the same duration convolved with one ZV (ZVD) shaper per planned mode. The
    maneuver is longer by the shaper length (column ``extension``).
``zv-fit``, ``zvd-fit``
    The same shapers with the rigid-body profile shortened by the shaper length, so that the
    shaped maneuver ends at ``t0 + duration`` like the others (at the price of a higher peak;
    ``status = "raised"`` if the shapers alone are longer than ``duration``).
``python-control``
    ``control.flatsys.point_to_point`` on ``LinearFlatSystem`` of the same model (output
    ``theta``, its default polynomial basis), when python-control is importable. Where it
    raises, the row records the exception (``status = "raised"``); where it returns, its input
    is simulated like every other and the error it actually reaches is reported.

Measurements (every row, same code)
-----------------------------------
``terminal_error``
    ``|x(t1) - x1| / max(|x0|, |x1|)`` on the ``N``-mode model, simulated.
``residual_energy``
    Elastic energy ``sum_j (rho/2)(xi_j^2 + eta_j^2)`` [J] left at ``t1`` on a truth model of
    ``M`` modes (default 60). The free motion after ``t1`` keeps it forever.
``residual_tip``
    ``sup_{t > t1} |w(l, t)|`` of that free motion [m]. Each mode then oscillates with
    amplitude ``a_j = sqrt(xi_j^2 + eta_j^2) / omega_j``, so
    ``w(l, t) = sum_j u_j(l) a_j cos(omega_j t + phi_j)`` and, the frequencies being rationally
    independent, the supremum is exactly ``sum_j |u_j(l)| a_j`` (approached, by Kronecker's
    theorem, in a long enough window). ``residual_tip_rms = sqrt(sum_j (u_j(l) a_j)^2 / 2)``
    is the long-time RMS.
``peak_control``, ``control_energy``
    ``max |v|`` and ``int v^2 dt`` from the same composite Gauss-Legendre rule for all methods.
``peak_torque``, ``peak_root_moment``
    ``max |tau|`` and ``max |M(0, t)|`` [N m] along the truth-model trajectory, sampled at
    ``samples`` uniform times (``model.torque(v, x)`` and ``model.root_moment(x)`` of the truth
    model). NaN when the model lacks hub inertia or mode shapes.
``plan_time``
    Wall-clock seconds of planning (hubbeam's includes its own verification).
``sensitivity``
    ``residual_energy`` when every truth frequency is scaled by ``1 + e`` (couplings kept),
    for each ``e`` in ``frequency_errors``; ``sensitivity_tip`` likewise for ``residual_tip``.
    The scaled truth models are simulated together, as one model holding all their modes
    (the blocks of (2.1) are independent, so this is the same computation, done once).

The command line ``hubbeam compare`` is :func:`compare_main` (or register the sub-command with
:func:`add_compare_parser`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import _validate as val
from .beam import Beam
from .errors import UncontrollableError
from .gramian import minimum_energy
from .io import jsonable
from .model import HubBeam
from .numerics import gauss_legendre, panel_edges
from .shaping import PROFILES, shaped_rest_to_rest
from .simulate import simulate

__all__ = [
    "METHODS",
    "METRICS",
    "Comparison",
    "MethodResult",
    "add_compare_parser",
    "compare",
    "compare_main",
]

#: The methods of a comparison, in table order.
METHODS = (
    "hubbeam",
    "hubbeam-smooth",
    "hubbeam-robust",
    "hubbeam-optimal",
    "gramian",
    "zv",
    "zvd",
    "zv-fit",
    "zvd-fit",
    "python-control",
)

_NAN = float("nan")

#: Metrics written to the table, CSV and JSON (besides the sensitivity curves).
METRICS = (
    "duration",
    "extension",
    "terminal_error",
    "residual_energy",
    "residual_tip",
    "residual_tip_rms",
    "peak_control",
    "control_energy",
    "peak_torque",
    "peak_root_moment",
    "plan_time",
    "simulator_error",
)


@dataclass(frozen=True, eq=False)
class MethodResult:
    """One method's measurements (see the module docstring for the definitions).

    Attributes
    ----------
    method : str
        One of :data:`METHODS`.
    status : str
        ``"ok"``; ``"raised"`` (the planner raised: ``message`` holds the exception);
        ``"unavailable"`` (python-control not installed).
    message : str
        Exception text or notes (precision, impulse count, python-control's own claim).
    precision : str
        Working precision of the plan (``"float64"``, ``"arb256"``, ...).
    t0, t1 : float
        The maneuver's interval [s].
    duration : float
        ``t1 - t0`` [s].
    extension : float
        ``duration`` minus the requested duration (the shaper length for ZV/ZVD) [s].
    terminal_error, residual_energy, residual_tip, residual_tip_rms, peak_control,
    control_energy, peak_torque, peak_root_moment, plan_time : float
        The measurements (NaN where not applicable).
    simulator_error : float
        The largest ``error_estimate`` of the simulations behind the row (absolute, on the
        normalized state; a residual energy ``E`` corresponds to a state of size
        ``sqrt(2 E / rho)``).
    sensitivity, sensitivity_tip : tuple of float
        Residual energy [J] and tip amplitude [m] for each frequency error.
    control : callable or None
        ``v(t)`` (vectorized, zero outside ``[t0, t1]``); not serialized.
    """

    method: str
    status: str
    message: str = ""
    precision: str = ""
    t0: float = _NAN
    t1: float = _NAN
    duration: float = _NAN
    extension: float = _NAN
    terminal_error: float = _NAN
    residual_energy: float = _NAN
    residual_tip: float = _NAN
    residual_tip_rms: float = _NAN
    peak_control: float = _NAN
    control_energy: float = _NAN
    peak_torque: float = _NAN
    peak_root_moment: float = _NAN
    plan_time: float = _NAN
    simulator_error: float = _NAN
    sensitivity: tuple[float, ...] = ()
    sensitivity_tip: tuple[float, ...] = ()
    control: Callable[[np.ndarray], np.ndarray] | None = field(
        default=None, repr=False, compare=False
    )

    @property
    def ok(self) -> bool:
        """Whether the method produced a control that was measured."""
        return self.status == "ok"

    def to_dict(self) -> dict:
        """The measurements as a JSON-ready dict (non-finite numbers become ``None``)."""
        d = asdict(self)
        d.pop("control")
        return jsonable(d)


@dataclass(frozen=True, eq=False)
class Comparison:
    """The result of :func:`compare`: one row per method.

    Attributes
    ----------
    beam : str
        Name of the beam.
    angle : float
        Slew angle [rad].
    duration : float
        Requested duration [s].
    n_modes : int
        ``N``, the modes every method plans for.
    truth_modes : int
        ``M``, the modes of the truth model.
    shaping_profile : str
        Rigid-body profile of the shaped maneuvers.
    frequency_errors : tuple of float
        The relative frequency errors of the sensitivity curves.
    rows : tuple of MethodResult
    """

    beam: str
    angle: float
    duration: float
    n_modes: int
    truth_modes: int
    shaping_profile: str
    frequency_errors: tuple[float, ...]
    rows: tuple[MethodResult, ...]

    def row(self, method: str) -> MethodResult:
        """The row of ``method``.

        Raises
        ------
        KeyError
            If the method was not run.
        """
        for r in self.rows:
            if r.method == method:
                return r
        raise KeyError(
            f"method {method!r} not in this comparison ({[r.method for r in self.rows]})"
        )

    def ratios(self, reference: str = "hubbeam") -> dict[str, dict[str, float]]:
        """Per method, ``metric / metric(reference)`` for the plan time, peak and energy."""
        ref = self.row(reference)
        out = {}
        for r in self.rows:
            out[r.method] = {
                k: _ratio(getattr(r, k), getattr(ref, k))
                for k in (
                    "plan_time",
                    "peak_control",
                    "control_energy",
                    "residual_energy",
                    "peak_torque",
                    "duration",
                )
            }
        return out

    def to_dict(self) -> dict:
        """A JSON-ready dict of the whole comparison."""
        return jsonable(
            {
                "beam": self.beam,
                "angle": self.angle,
                "duration": self.duration,
                "n_modes": self.n_modes,
                "truth_modes": self.truth_modes,
                "shaping_profile": self.shaping_profile,
                "frequency_errors": list(self.frequency_errors),
                "rows": [r.to_dict() for r in self.rows],
            }
        )

    def to_table(self) -> str:
        """A plain-text table for the terminal (:func:`hubbeam.report.comparison_table`)."""
        from .report import comparison_table

        return comparison_table(self)

    def to_json(self, path: str | os.PathLike) -> Path:
        """Write :meth:`to_dict` as JSON, atomically (:mod:`hubbeam.report`)."""
        from .report import write_comparison_json

        return write_comparison_json(self, path)

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write one row per method, atomically (:func:`hubbeam.report.write_comparison_csv`)."""
        from .report import write_comparison_csv

        return write_comparison_csv(self, path)

    def plot(self, directory: str | os.PathLike) -> list[Path]:
        """Write the figures into ``directory`` (:func:`hubbeam.report.comparison_figures`)."""
        from .report import comparison_figures

        return comparison_figures(self, directory)


# -- helpers ------------------------------------------------------------------------------------


def _ratio(a: float, b: float) -> float:
    if not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return _NAN
    return a / b


# -- planning each method ----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Plan:
    control: Callable[[np.ndarray], np.ndarray]
    t0: float
    t1: float
    plan_time: float
    precision: str
    breakpoints: np.ndarray | None = None
    message: str = ""
    plan: object = None  # the planner's own result (a hubbeam.plan.Plan)


#: The optimal row: least peak acceleration with a residual below this [J] over +-10%.
OPTIMAL_MAX_RESIDUAL = 1e-10


def _plan_hubbeam(
    model: HubBeam,
    angle: float,
    duration: float,
    t0: float,
    variant: str = "hubbeam",
    truth_modes: int = 60,
) -> _Plan:
    from .steer import rest_to_rest
    from .trajectory import FreeMotionBlend, RobustPolynomial, SmoothTransition

    if variant == "hubbeam-optimal":
        from .optimal import Optimal

        family = Optimal(
            objective="peak",
            robust=0.10,
            max_residual_energy=OPTIMAL_MAX_RESIDUAL,
            truth_modes=truth_modes,
        )
    else:
        family = {
            "hubbeam": None,
            "hubbeam-smooth": FreeMotionBlend(SmoothTransition(3.0)),
            "hubbeam-robust": RobustPolynomial(2),
        }[variant]
    m = rest_to_rest(model, angle, duration, t0=t0, trajectory=family)
    fam = getattr(m.trajectory, "name", type(m.trajectory).__name__)
    return _Plan(
        control=m.control,  # 0 outside [t0, t1], like every plan
        t0=m.t0,
        t1=m.t1,
        plan_time=m.plan_time,
        precision=str(m.verification.precision),
        message=f"family {fam}; self-verified error {m.verification.terminal_error:.1e}",
    )


def _plan_gramian(model: HubBeam, x0, x1, t0: float, t1: float) -> _Plan:
    g = minimum_energy(model, x0, x1, t0, t1)
    return _Plan(
        control=g.control,
        t0=g.t0,
        t1=g.t1,
        plan_time=g.plan_time,
        precision=g.precision,
        message=f"predicted error {g.terminal_error:.1e}" if g.terminal_error > 1e-9 else "",
    )


def _plan_shaped(model, angle, duration, t0, method: str, profile: str) -> _Plan:
    kind = method.removesuffix("-fit")
    base = duration
    if method.endswith("-fit"):
        # the train depends only on the frequencies: its length is known before the profile
        length = shaped_rest_to_rest(model, angle, duration, shaper=kind).shaper_length
        base = duration - length
        if not base > 1e-9 * duration:
            raise ValueError(
                f"the {kind.upper()} shapers last {length:.4g} s, longer than the duration "
                f"{duration:g} s: nothing is left for the rigid-body profile"
            )
    s = shaped_rest_to_rest(model, angle, base, t0=t0, shaper=kind, profile=profile)
    # a bang-bang command jumps at every breakpoint: the simulator needs them all as panel
    # edges. The smooth one only has jumps in v''' there; align them when they are few.
    bp = s.breakpoints if profile == "bang-bang" or s.breakpoints.size <= 2048 else None
    return _Plan(
        control=s.control,
        t0=s.t0,
        t1=s.t1,
        plan_time=s.plan_time,
        precision="float64",
        breakpoints=bp,
        message=(
            f"{s.n_impulses} impulses, shaper length {s.shaper_length:.4f} s, "
            f"rigid profile {s.duration:.4f} s"
        ),
    )


def _plan_python_control(model: HubBeam, x0, x1, t0: float, t1: float) -> _Plan:
    from .pycontrol import point_to_point

    p = point_to_point(model, x0, x1, t0, t1)
    return _Plan(
        control=p.control,
        t0=p.t0,
        t1=p.t1,
        plan_time=p.plan_time,
        precision=p.precision,
        message=p.message,
        plan=p,
    )


# -- measuring ---------------------------------------------------------------------------------


def _inner_breaks(bp, t0, t1):
    if bp is None:
        return None
    b = np.asarray(bp, dtype=float)
    b = np.unique(b[(b > t0) & (b < t1)])
    return b if b.size else None


def _control_stats(plan: _Plan, wmax: float) -> tuple[float, float]:
    """``(max |v|, int v^2)`` by composite Gauss-Legendre aligned to break points."""
    T = plan.t1 - plan.t0
    edges = panel_edges(plan.t0, plan.t1, min(T / 400.0, 4.0 / wmax), plan.breakpoints)
    energy = 0.0
    peak = 0.0
    step = 200_000
    for s in range(0, edges.size - 1, step):
        nodes, weights = gauss_legendre(edges[s : s + step + 1], 12)
        v = plan.control(nodes)
        energy += float(np.sum(weights * v**2))
        peak = max(peak, float(np.max(np.abs(v))))
    ends = plan.control(np.array([plan.t0, plan.t1]))
    peak = max(peak, float(np.max(np.abs(ends))))
    return peak, energy


def _residual(truth: HubBeam, x: np.ndarray, tip: np.ndarray | None):
    xi, eta = x[2::2], x[3::2]
    energy = 0.5 * truth.rho * float(np.sum(xi**2 + eta**2))
    if tip is None:
        return energy, _NAN, _NAN
    amp = np.hypot(xi, eta) / truth.omega
    c = np.abs(tip) * amp
    return energy, float(np.sum(c)), float(math.sqrt(0.5 * float(np.sum(c**2))))


def _tip_values(truth: HubBeam) -> np.ndarray | None:
    return None if truth.modes is None else np.asarray(truth.modes.tip, dtype=float)


def _sensitivity(truth: HubBeam, plan: _Plan, errors: np.ndarray, tip) -> tuple[list, list, float]:
    """Residual energy and tip amplitude on truths with frequencies scaled by ``1 + e``."""
    M = truth.n_modes
    x0 = None
    span = (plan.t0, plan.t1)
    bp = _inner_breaks(plan.breakpoints, plan.t0, plan.t1)
    groups = [np.arange(errors.size)]
    omega = np.concatenate([truth.omega * (1.0 + e) for e in errors])
    b = np.tile(truth.b, errors.size)
    try:
        big = HubBeam.from_modal(
            omega, b, rho=truth.rho, damping=tuple(np.tile(truth.zeta, errors.size))
        )
        models = [(big, groups[0])]
    except UncontrollableError:  # two scaled frequencies coincide: one model per error
        models = [
            (
                HubBeam.from_modal(
                    truth.omega * (1.0 + e), truth.b, rho=truth.rho, damping=tuple(truth.zeta)
                ),
                np.array([k]),
            )
            for k, e in enumerate(errors)
        ]
    energies = [0.0] * errors.size
    tips = [_NAN] * errors.size
    worst = 0.0
    for mdl, ks in models:
        x0 = np.zeros(mdl.n_states)
        res = simulate(mdl, plan.control, x0, span, breakpoints=bp)
        xf = res.x_final
        worst = max(worst, res.error_estimate)
        for pos, k in enumerate(ks):
            sl = slice(2 + 2 * M * pos, 2 + 2 * M * (pos + 1))
            xk = np.concatenate(([xf[0], xf[1]], xf[sl]))
            sub = _Scaled(truth.omega * (1.0 + errors[k]), truth.rho)
            e_k, tip_k, _ = _residual(sub, xk, tip)
            energies[k], tips[k] = e_k, tip_k
    return energies, tips, worst


@dataclass(frozen=True)
class _Scaled:
    omega: np.ndarray
    rho: float


def _measure(
    method: str,
    plan: _Plan,
    model: HubBeam,
    truth: HubBeam,
    x0: np.ndarray,
    x1: np.ndarray,
    duration: float,
    errors: np.ndarray,
    samples: int,
) -> MethodResult:
    span = (plan.t0, plan.t1)
    bp = _inner_breaks(plan.breakpoints, plan.t0, plan.t1)
    # terminal error on the N-mode model (the shaped maneuvers end later: target unchanged)
    sim = simulate(model, plan.control, x0, span, breakpoints=bp)
    scale = max(float(np.linalg.norm(x0)), float(np.linalg.norm(x1)), 1e-300)
    term = float(np.linalg.norm(sim.x_final - x1)) / scale
    # the truth model, along a sampled trajectory
    times = np.linspace(plan.t0, plan.t1, samples)
    if bp is not None:
        bp_t = bp[~np.isin(bp, times)]
        bp_t = bp_t if bp_t.size else None
    else:
        bp_t = None
    tx0 = np.zeros(truth.n_states)
    tx0[0], tx0[1] = x0[0], x0[1]
    ts = simulate(truth, plan.control, tx0, span, times=times, breakpoints=bp_t)
    tip = _tip_values(truth)
    energy, tip_amp, tip_rms = _residual(truth, ts.x_final, tip)
    v = plan.control(times)
    try:
        peak_tau = float(np.max(np.abs(truth.torque(v, ts.x))))
    except ValueError:
        peak_tau = _NAN
    try:
        peak_m = float(np.max(np.abs(truth.root_moment(ts.x, v))))
    except ValueError:
        peak_m = _NAN
    peak_v, int_v2 = _control_stats(plan, float(np.max(truth.omega)))
    sens, sens_tip, sens_err = _sensitivity(truth, plan, errors, tip)
    return MethodResult(
        method=method,
        status="ok",
        message=plan.message,
        precision=plan.precision,
        t0=plan.t0,
        t1=plan.t1,
        duration=plan.t1 - plan.t0,
        extension=(plan.t1 - plan.t0) - duration,
        terminal_error=term,
        residual_energy=energy,
        residual_tip=tip_amp,
        residual_tip_rms=tip_rms,
        peak_control=peak_v,
        control_energy=int_v2,
        peak_torque=peak_tau,
        peak_root_moment=peak_m,
        plan_time=plan.plan_time,
        simulator_error=max(sim.error_estimate, ts.error_estimate, sens_err),
        sensitivity=tuple(float(x) for x in sens),
        sensitivity_tip=tuple(float(x) for x in sens_tip),
        control=plan.control,
    )


def _models(model_or_beam, n_modes: int, truth_modes: int) -> tuple[HubBeam, HubBeam, str]:
    if isinstance(model_or_beam, Beam):
        beam = model_or_beam
        return HubBeam(beam, n_modes), HubBeam(beam, truth_modes), beam.name
    if isinstance(model_or_beam, HubBeam):
        m = model_or_beam
        if m.beam is not None:
            return HubBeam(m.beam, n_modes), HubBeam(m.beam, truth_modes), m.beam.name
        if truth_modes > m.n_modes:
            raise ValueError(
                f"truth_modes must be <= the {m.n_modes} modes of a model built from modal "
                f"data, got {truth_modes}"
            )
        mk = HubBeam.from_modal
        extra = {"hub_inertia": m.hub_inertia, "rho": m.rho, "hub_friction": m.hub_friction}
        planned = mk(m.omega[:n_modes], m.b[:n_modes], damping=tuple(m.zeta[:n_modes]), **extra)
        truth = mk(
            m.omega[:truth_modes], m.b[:truth_modes], damping=tuple(m.zeta[:truth_modes]), **extra
        )
        return planned, truth, "modal-data"
    raise ValueError(
        f"model_or_beam must be a hubbeam.Beam or HubBeam, got {type(model_or_beam).__name__}"
    )


def compare(
    model_or_beam: Beam | HubBeam,
    angle: float,
    duration: float,
    n_modes: int,
    *,
    truth_modes: int = 60,
    frequency_errors: object = None,
    methods: Sequence[str] = METHODS,
    shaping_profile: str = "smooth",
    t0: float = 0.0,
    samples: int = 4001,
    timing_repeats: int = 1,
    progress: Callable[[float, str], None] | None = None,
) -> Comparison:
    """Plan one rest-to-rest slew with every method and measure them all the same way.

    Parameters
    ----------
    model_or_beam : Beam or HubBeam
        The beam (its first ``n_modes`` modes are planned for, ``truth_modes`` are the
        truth), or a model (its beam is used if it has one; a model from modal data is its
        own truth, truncated to ``truth_modes``).
    angle : float
        Slew angle [rad], from rest at 0 to rest at ``angle``.
    duration : float
        Requested duration, > 0 [s] (the shaped maneuvers last longer by the shaper length).
    n_modes : int
        ``N``, the modes planned for.
    truth_modes : int
        ``M >= N``, the modes of the truth model (default 60).
    frequency_errors : array_like, optional
        Relative frequency errors ``e`` of the sensitivity curves, each in ``(-1, 1)``;
        default ``np.linspace(-0.1, 0.1, 21)``.
    methods : sequence of str
        A subset of :data:`METHODS`.
    shaping_profile : {"smooth", "bang-bang"}
        Rigid-body profile of the ZV/ZVD maneuvers (see :mod:`hubbeam.shaping`). The default
        is the S-curve; "bang-bang" has the lowest peak but excites every unshaped mode, and
        simulating it accurately needs one panel edge per impulse edge (slow for large N).
    t0 : float
        Start time [s].
    samples : int
        Uniform sample times along the truth trajectory for the peak torque and moment.
    timing_repeats : int
        Plan each method this many times and report the shortest plan time (wall-clock
        times on a busy machine are noisy).
    progress : callable, optional
        Called as ``progress(fraction, label)`` before each method is run and with
        ``(1.0, "done")`` at the end (the command line's progress bar).

    Returns
    -------
    Comparison

    Raises
    ------
    ValueError
        For bad arguments; the message names the parameter.
    """
    angle = val.real_float("angle", angle)
    duration = val.positive_float("duration", duration)
    n_modes = val.count("n_modes", n_modes)
    truth_modes = val.count("truth_modes", truth_modes)
    if truth_modes < n_modes:
        raise ValueError(f"truth_modes must be >= n_modes = {n_modes}, got {truth_modes}")
    if frequency_errors is None:
        frequency_errors = np.linspace(-0.1, 0.1, 21)
    errors = val.finite_vector("frequency_errors", frequency_errors)
    if errors.size == 0 or np.any(np.abs(errors) >= 1.0):
        raise ValueError("frequency_errors must be a non-empty list of numbers in (-1, 1)")
    if isinstance(methods, str) or not isinstance(methods, Sequence):
        raise TypeError(f"methods must be a sequence of names from {METHODS}, got {methods!r}")
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable or None, got {type(progress).__name__}")
    methods = tuple(methods)
    bad = [m for m in methods if m not in METHODS]
    if bad or not methods or len(set(methods)) != len(methods):
        raise ValueError(f"methods must be distinct names from {METHODS}, got {methods!r}")
    if shaping_profile not in PROFILES:
        raise ValueError(f"shaping_profile must be one of {PROFILES}, got {shaping_profile!r}")
    t0 = val.real_float("t0", t0)
    samples = val.count("samples", samples, minimum=2, maximum=1_000_000)
    repeats = val.count("timing_repeats", timing_repeats, maximum=1000)
    model, truth, name = _models(model_or_beam, n_modes, truth_modes)

    x0 = np.zeros(model.n_states)
    x1 = np.zeros(model.n_states)
    x1[0] = angle
    t1 = t0 + duration
    rows = []
    todo = [m for m in METHODS if m in methods]
    for k, method in enumerate(todo):
        if progress is not None:
            progress(k / len(todo), method)
        if method == "python-control":
            try:
                import control  # noqa: F401
            except ImportError:
                rows.append(MethodResult(method, "unavailable", "python-control is not installed"))
                continue
        try:
            best = math.inf
            for _ in range(repeats):
                if method.startswith("hubbeam"):
                    plan = _plan_hubbeam(model, angle, duration, t0, method, truth.n_modes)
                elif method == "gramian":
                    plan = _plan_gramian(model, x0, x1, t0, t1)
                elif method in ("zv", "zvd", "zv-fit", "zvd-fit"):
                    plan = _plan_shaped(model, angle, duration, t0, method, shaping_profile)
                else:
                    plan = _plan_python_control(model, x0, x1, t0, t1)
                best = min(best, plan.plan_time)
            plan = _Plan(**{**plan.__dict__, "plan_time": best})
        except Exception as exc:  # report the failure mode, do not hide it
            rows.append(MethodResult(method, "raised", f"{type(exc).__name__}: {exc}"))
            continue
        rows.append(_measure(method, plan, model, truth, x0, x1, duration, errors, samples))
    if progress is not None:
        progress(1.0, "done")
    return Comparison(
        beam=name,
        angle=angle,
        duration=duration,
        n_modes=n_modes,
        truth_modes=truth_modes,
        shaping_profile=shaping_profile,
        frequency_errors=tuple(float(e) for e in errors),
        rows=tuple(rows),
    )


# -- command line ----------------------------------------------------------------------------


def add_compare_parser(subparsers):
    """Register ``compare`` on an ``argparse`` sub-parsers object (see :mod:`hubbeam.cli`)."""
    from .cli import add_compare_parser as add

    return add(subparsers)


def compare_main(argv: Sequence[str] | None = None) -> int:
    """``hubbeam compare ARGS`` (``argv`` excludes the program and command names).

    The command line lives in :mod:`hubbeam.cli`; this is ``hubbeam.cli.main(["compare",
    *argv])``, kept for callers of earlier versions. Returns the exit status.
    """
    from .cli import main

    return main(["compare", *(argv or [])])
