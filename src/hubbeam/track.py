"""Feedback tracking of a plan on an arm that differs from the plan's model.

Every real slew runs under feedback, because the arm is never exactly the model.
:func:`track` runs the plan as the feedforward and closes a discrete-time loop at ``rate``
around it:

- **controller** (``"lqr"``): a discrete-time LQR on the plan's own ``N``-mode model driven
  by the hub torque (:meth:`hubbeam.HubBeam.torque_matrices`, exact zero-order-hold
  discretization), acting on the error from the planned state; it weighs the tip's position
  error against ``band``, the vibration energy and the torque against the plan's peak;
- **observer**: a steady-state Kalman filter (current estimator) on the same model, from a
  hub **encoder** (``counts`` per turn, quantized) and a **root strain** gauge (Gaussian
  noise of ``strain_noise`` times the plan's peak strain);
- optional torque **saturation** (``max_torque``).

It is simulated on a **truth** (:class:`Truth`): the same beam with more modes, its
stiffness scaled (``EI`` by ``stiffness``), a payload at the tip and modal damping where
the beam supports them (``dataclasses.replace`` on the :class:`~hubbeam.Beam` when it has a
``tip_mass`` field), integrated exactly between samples (:mod:`hubbeam.torquesim`). The same
run is repeated without feedback (the feedforward alone) for comparison.

The tip **error** is the tip's position error along its path, ``(l + d)(theta - theta_ref)
+ w(l) - w_ref(l)`` [m]; it has *settled* once it stays within ``+-band``. The report
(:class:`Tracking`) gives the settling time after ``t1``, the peak torque, the vibration
energy left after ``t1 + window``, and the loop's stability margins on the nominal model
(broken at the plant input; python-control, optional).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import _validate as val
from .model import HubBeam
from .torquesim import discretize

__all__ = ["SENSORS", "Run", "Tracking", "Truth", "track", "truth_model"]

#: Sensors a loop can use.
SENSORS = ("encoder", "root_strain")
#: Controllers.
CONTROLLERS = ("lqr",)

# The loop's design weights (measured on the lab arm over EI +-10% and payloads emulated by
# a heavier hub and a softer beam; benchmarks/track_corners.py): the LQR weighs the tip
# position error against TIP_WEIGHT / band^2, the vibration energy against ENERGY_WEIGHT /
# the plan's peak energy and the torque against the plan's peak torque; the Kalman filter
# assumes a torque disturbance of PROCESS_NOISE times the plan's peak torque and trusts the
# strain gauge STRAIN_TRUST times less than its noise says (the model's modes are not the
# arm's: a gauge trusted at its noise level makes the loop fragile to frequency errors).
TIP_WEIGHT = 0.03
ENERGY_WEIGHT = 10.0
PROCESS_NOISE = 0.05
STRAIN_TRUST = 30.0


@dataclass(frozen=True)
class Truth:
    """The arm the loop runs on, relative to the plan's.

    Attributes
    ----------
    modes : int
        Modes of the truth model (default 60).
    stiffness : float
        ``EI`` scale (1.1: 10% stiffer; frequencies scale by its square root).
    payload : float
        Tip mass [kg]; needs a :class:`~hubbeam.Beam` with a ``tip_mass`` field.
    damping : float
        Modal damping ratio of every mode.
    """

    modes: int = 60
    stiffness: float = 1.0
    payload: float = 0.0
    damping: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "modes", val.count("modes", self.modes))
        object.__setattr__(self, "stiffness", val.positive_float("stiffness", self.stiffness))
        object.__setattr__(self, "payload", val.nonnegative_float("payload", self.payload))
        object.__setattr__(self, "damping", val.nonnegative_float("damping", self.damping))
        if not self.damping < 1.0:
            raise ValueError(f"damping must be below 1, got {self.damping!r}")


def truth_model(model: HubBeam, truth: Truth) -> HubBeam:
    """The truth :class:`~hubbeam.HubBeam` for a plan's model."""
    beam = model.beam
    if beam is None:
        raise ValueError("track needs a model built from a Beam (the truth model's modes)")
    changes: dict[str, float] = {"EI": beam.EI * truth.stiffness}
    if truth.payload > 0.0:
        if "tip_mass" not in {f.name for f in dataclasses.fields(beam)}:
            raise ValueError(
                "a payload needs a Beam with a tip mass (Beam.tip_mass); this version of "
                "hubbeam has none"
            )
        changes["tip_mass"] = truth.payload
    return HubBeam(dataclasses.replace(beam, **changes), truth.modes)


@dataclass(frozen=True, eq=False)
class Run:
    """One closed- or open-loop run on the truth.

    Attributes
    ----------
    t : ndarray
        Sample times [s].
    torque : ndarray
        Torque applied over each step [N m].
    deflection_error : ndarray
        ``w(l) - w_ref(l)``, the truth's tip deflection off the planned one [m].
    tip_error : ndarray
        Tip position error along the path [m] (module docstring).
    tip_deflection : ndarray
        ``w(l)`` of the truth [m].
    hub_error : ndarray
        ``theta - theta_ref`` [rad].
    energy : ndarray
        Vibration energy of the truth [J].
    """

    t: np.ndarray
    torque: np.ndarray
    deflection_error: np.ndarray
    tip_error: np.ndarray
    tip_deflection: np.ndarray
    hub_error: np.ndarray
    energy: np.ndarray


@dataclass(frozen=True, eq=False)
class Tracking:
    """The report of :func:`track` (module docstring).

    Attributes
    ----------
    band : float
        The settling band of the tip error [m].
    t1, window : float
        End of the plan and the time after it by which the tip should have settled [s].
    settling_time : float
        Time after ``t1`` from which the tip error stays within ``band`` (closed loop) [s];
        ``inf`` if it never does within the run.
    settled : bool
        ``settling_time <= window``.
    peak_torque : float
        ``max |tau|`` applied [N m] (closed loop).
    residual_energy : float
        Largest vibration energy of the truth after ``t1 + window`` (closed loop) [J].
    peak_tip_error_after : float
        Largest ``|tip error|`` after ``t1 + window`` (closed loop) [m].
    open_loop_settling_time, open_loop_residual_energy, open_loop_peak_tip_error_after
        The same for the feedforward alone.
    margins : dict or None
        ``gain_margin`` (ratio), ``phase_margin`` [deg], ``gain_crossover``,
        ``phase_crossover`` [rad/s] and ``stability_margin`` of the nominal loop broken at the
        plant input (python-control); None without python-control.
    closed, open : Run
        The two runs.
    """

    band: float
    t1: float
    window: float
    settling_time: float
    settled: bool
    peak_torque: float
    residual_energy: float
    peak_tip_error_after: float
    open_loop_settling_time: float
    open_loop_residual_energy: float
    open_loop_peak_tip_error_after: float
    margins: dict | None
    closed: Run
    open: Run


def _settling(t: np.ndarray, err: np.ndarray, t1: float, band: float) -> float:
    out = np.flatnonzero(np.abs(err) > band)
    if out.size == 0:
        return 0.0
    last = int(out[-1])
    if last == t.size - 1:
        return math.inf
    return max(0.0, float(t[last + 1]) - t1)


def track(
    maneuver,
    truth: Truth | HubBeam | None = None,
    rate: float = 1000.0,
    sensors: tuple[str, ...] = ("encoder", "root_strain"),
    controller: str = "lqr",
    *,
    counts: int = 4096,
    strain_noise: float = 0.01,
    thickness: float | None = None,
    max_torque: float | None = None,
    band: float = 1e-3,
    window: float = 0.5,
    duration_after: float = 1.0,
    seed: int = 0,
    margins: bool = True,
    progress: Callable[[float, str], None] | None = None,
) -> Tracking:
    """Track a plan with discrete-time feedback on a truth that differs from its model.

    Parameters
    ----------
    maneuver : hubbeam.plan.Plan
        The plan (the feedforward), on a model built from a Beam with a hub inertia.
    truth : Truth or HubBeam, optional
        The arm simulated (default ``Truth()``: 60 modes, nominal stiffness).
    rate : float
        Loop rate [Hz] (default 1000).
    sensors : tuple of str
        Any of ``"encoder"`` and ``"root_strain"`` (default both).
    controller : {"lqr"}
        The feedback law.
    counts : int
        Encoder counts per turn (default 4096).
    strain_noise : float
        Standard deviation of the strain reading, relative to the plan's peak strain.
    thickness : float, optional
        Section thickness [m], to report the strain itself (default: curvature units; the
        loop is the same).
    max_torque : float, optional
        Torque saturation [N m].
    band, window : float
        Settling band of the tip error [m] (default 1 mm) and the time after ``t1`` by which
        it should be met [s] (default 0.5).
    duration_after : float
        How long the run continues after ``t1`` [s] (at least ``window``; default 1).
    seed : int
        Seed of the strain noise.
    margins : bool
        Compute the loop's stability margins (needs python-control).
    progress : callable, optional
        ``progress(fraction, label)``.
    """
    from scipy.linalg import solve_discrete_are

    from .export import sample
    from .plan import check_plan

    check_plan(maneuver)
    model = maneuver.model
    if model.beam is None or model.rigid_inertia is None:
        raise ValueError("track needs a model built from a Beam with a hub inertia")
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    sensors = tuple(sensors)
    if not sensors or any(s not in SENSORS for s in sensors) or len(set(sensors)) < len(sensors):
        raise ValueError(f"sensors must be distinct names among {SENSORS}, got {sensors!r}")
    hz = val.positive_float("rate", rate)
    n_counts = val.count("counts", counts, minimum=2, maximum=2**40)
    noise = val.nonnegative_float("strain_noise", strain_noise)
    band = val.positive_float("band", band)
    window = val.positive_float("window", window)
    after = max(val.positive_float("duration_after", duration_after), window)
    h = 1.0 if thickness is None else val.positive_float("thickness", thickness)
    sat = None if max_torque is None else val.positive_float("max_torque", max_torque)
    if truth is None:
        truth = Truth()
    if isinstance(truth, Truth):
        zeta = truth.damping
        true = truth_model(model, truth)
    elif isinstance(truth, HubBeam):
        zeta, true = None, truth
        if true.beam is None or true.rigid_inertia is None:
            raise ValueError("truth must be built from a Beam with a hub inertia")
    else:
        raise TypeError(f"truth must be a hubbeam.track.Truth or a HubBeam, got {type(truth)}")

    dt = 1.0 / hz
    t1 = maneuver.t1
    ff = sample(maneuver, hz, "zoh")  # feedforward: the step means of the planned torque
    steps_after = math.ceil(after * hz)
    t = maneuver.t0 + np.arange(ff.t.size + steps_after) / hz
    u_ff = np.concatenate([ff.torque, maneuver.torque(t[ff.t.size :])])
    x_ref = np.asarray(maneuver.state(t))
    if progress is not None:
        progress(0.1, "designing the loop")

    # nominal torque-driven model, its sensors and the loop
    phi, gam, _ = discretize(model, dt)
    gam = gam[:, None]
    lt = model.beam.length + model.beam.offset
    n = model.n_states
    c_tip = np.zeros(n)
    c_tip[0] = lt
    c_tip[2::2] = model.modes.tip / model.omega
    c_strain = np.zeros(n)
    c_strain[2::2] = 0.5 * h * model.modes.root_curvature / model.omega
    rows, var = [], []
    q_enc = 2.0 * math.pi / n_counts
    peak_strain = float(np.max(np.abs(c_strain @ x_ref))) or 1.0
    sigma_strain = max(noise, 1e-6) * peak_strain
    if "encoder" in sensors:
        rows.append(np.eye(1, n)[0])
        var.append(q_enc**2 / 12.0)
    if "root_strain" in sensors:
        rows.append(c_strain)
        var.append((STRAIN_TRUST * sigma_strain) ** 2)
    c = np.array(rows)
    tau_scale = float(np.max(np.abs(u_ff))) or 1.0
    energy_w = np.zeros(n)
    energy_w[2:] = 0.5 * model.rho
    e_scale = max(float(np.max(model.elastic_energy(x_ref))), 1e-12)
    qx = TIP_WEIGHT * np.outer(c_tip, c_tip) / band**2
    qx = qx + ENERGY_WEIGHT * np.diag(energy_w) / e_scale
    r = np.array([[1.0 / tau_scale**2]])
    p = solve_discrete_are(phi, gam, qx, r)
    k_lqr = np.linalg.solve(r + gam.T @ p @ gam, gam.T @ p @ phi)
    # Kalman: torque disturbance (a fraction of the plan's torque) and the sensors' noise
    w_proc = (PROCESS_NOISE * tau_scale) ** 2 * (gam @ gam.T) + 1e-18 * np.eye(n)
    rv = np.diag(var)
    pk = solve_discrete_are(phi.T, c.T, w_proc, rv)
    l_kal = pk @ c.T @ np.linalg.inv(c @ pk @ c.T + rv)
    w_low = 0.1 * float(model.free_hub_frequencies(1)[0])
    loop_margins = _margins(phi, gam, c, k_lqr, l_kal, dt, w_low) if margins else None
    if progress is not None:
        progress(0.3, "simulating the truth with feedback")

    # truth
    phi_t, gam_t, _ = discretize(true, dt, damping=zeta)
    th0, rt0, q0, qd0 = model.physical(np.asarray(maneuver.x0, dtype=float))
    nm = model.n_modes
    q_t = np.zeros(true.n_modes)
    qd_t = np.zeros(true.n_modes)
    q_t[:nm], qd_t[:nm] = q0, qd0
    xt0 = true.state(float(th0), float(rt0), q_t, qd_t)
    tip_ref = c_tip @ x_ref
    w_ref = np.asarray(model.tip_deflection(x_ref))
    strain_t = 0.5 * h * true.modes.root_curvature / true.omega
    rng = np.random.default_rng(seed)
    noise_seq = rng.standard_normal(t.size) * sigma_strain

    def run(feedback: bool) -> Run:
        x = xt0.copy()
        xh = np.asarray(maneuver.x0, dtype=float).copy()
        xs = np.empty((true.n_states, t.size))
        us = np.empty(t.size)
        for k in range(t.size):
            xs[:, k] = x
            u = u_ff[k]
            if feedback:
                y = []
                if "encoder" in sensors:
                    y.append(q_enc * np.round(x[0] / q_enc))
                if "root_strain" in sensors:
                    y.append(strain_t @ x[2::2] + noise_seq[k])
                xh = xh + l_kal @ (np.array(y) - c @ xh)
                u = u - float(k_lqr[0] @ (xh - x_ref[:, k]))
            if sat is not None:
                u = min(max(u, -sat), sat)
            us[k] = u
            x = phi_t @ x + gam_t * u
            if feedback:
                xh = phi @ xh + gam[:, 0] * u
        theta = xs[0]
        tip_w = np.asarray(true.tip_deflection(xs))
        tip_err = lt * theta + tip_w - tip_ref
        return Run(
            deflection_error=tip_w - w_ref,
            t=t,
            torque=us,
            tip_error=tip_err,
            tip_deflection=tip_w,
            hub_error=theta - x_ref[0],
            energy=np.asarray(true.elastic_energy(xs)),
        )

    closed = run(True)
    if progress is not None:
        progress(0.7, "simulating the truth without feedback")
    opened = run(False)
    late = t >= t1 + window - 1e-12

    def figures(rn: Run) -> tuple[float, float, float]:
        return (
            _settling(t, rn.tip_error, t1, band),
            float(np.max(rn.energy[late])),
            float(np.max(np.abs(rn.tip_error[late]))),
        )

    s_c, e_c, p_c = figures(closed)
    s_o, e_o, p_o = figures(opened)
    if progress is not None:
        progress(1.0, "tracked")
    return Tracking(
        band=band,
        t1=t1,
        window=window,
        settling_time=s_c,
        settled=s_c <= window,
        peak_torque=float(np.max(np.abs(closed.torque))),
        residual_energy=e_c,
        peak_tip_error_after=p_c,
        open_loop_settling_time=s_o,
        open_loop_residual_energy=e_o,
        open_loop_peak_tip_error_after=p_o,
        margins=loop_margins,
        closed=closed,
        open=opened,
    )


def _margins(phi, gam, c, k, l, dt, w_low) -> dict | None:
    """Stability margins of the nominal loop broken at the plant input (python-control).

    The loop's frequency response is evaluated from ``w_low`` (below the first vibration
    mode; the rigid body's double integrator makes every loop look marginal at DC) up to
    the Nyquist frequency, on 4000 logarithmic points.
    """
    try:
        import control
    except ImportError:  # pragma: no cover - exercised only without the extra
        return None
    n = phi.shape[0]
    i_lc = np.eye(n) - l @ c
    a_c = (phi - gam @ k) @ i_lc
    b_c = (phi - gam @ k) @ l
    c_c = -k @ i_lc
    d_c = -k @ l
    plant = control.ss(phi, gam, c, np.zeros((c.shape[0], 1)), dt)
    ctrl = control.ss(a_c, b_c, c_c, d_c, dt)
    loop = -ctrl * plant  # u -> y -> u, negative-feedback convention
    w = np.logspace(math.log10(w_low), math.log10(0.999 * math.pi / dt), 4000)
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(control.frd(loop, w))
    closed = control.feedback(plant, ctrl, sign=1)
    return {
        "gain_margin": float(gm),
        "phase_margin": float(pm),
        "stability_margin": float(sm),
        "phase_crossover": float(wpc),
        "gain_crossover": float(wgc),
        "closed_loop_stable": bool(np.max(np.abs(closed.poles())) < 1.0),
    }
